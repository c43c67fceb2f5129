"""The bounds `drake-aerial plan --optimize` keeps the reference within (typed, for the
Scenario): singularity margins with a safety distance, input limits and a base rate.

The optimizer keeps them; `plan` reports them (a verdict per limit), and `plan` and
`simulate` refuse a trajectory only at the singularities themselves (TILT_MARGIN_MIN,
FORCE_MARGIN_MIN, NET_FORCE_MIN_FRACTION). `simulate` never reads them.

The input limits' default, 0, stands for a bound derived from the model's size
(`resolved`; docs/design.md §12): on the ideal platform, a thrust-to-weight ratio of
THRUST_TO_WEIGHT for |F0|; for |tau0| the thrust beyond hover, (THRUST_TO_WEIGHT - 1) m g,
at an arm of the base's size (the radius sqrt(tr I0 / (2 m0)) of the planar ring with the
base's inertia); per joint, the static torque of the links outboard of it stretched
straight out at THRUST_TO_WEIGHT g. On a rotor platform the rotors' thrust bounds replace
the base force and torque limits (0 there means off). .inf: off.

On a rotor platform the reference's margin_rotor (planning.rotor_envelope) stays at or
above min_rotor_margin (N), the headroom the feedback has on top of the feed-forward
before the allocation saturates; unset, it is ROTOR_MARGIN_FRACTION of the narrowest
rotor's thrust range (docs/design.md §12).
"""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from drake_aerial.math.so3 import TILT_MARGIN_MIN
from drake_aerial.planning.flatness import FORCE_MARGIN_MIN, NET_FORCE_MIN_FRACTION
from drake_aerial.validation import BadInputError

#: Limits where +inf means "off", as dotted scenario paths.
INFINITE_OK = frozenset({"plan_limits.max_base_force", "plan_limits.max_base_torque",
                         "plan_limits.max_joint_torque", "plan_limits.max_base_rate"})
#: The derived input limits' thrust-to-weight ratio.
THRUST_TO_WEIGHT = 2.0
#: The default base rate bound (rad/s): one turn per second.
DEFAULT_BASE_RATE = 2.0 * math.pi
#: The default min_rotor_margin as a fraction of the narrowest rotor's thrust range
#: (f_max - f_min): 10 %, 1 N on the shipped rotors, about seven times the largest
#: thrust the feedback adds to the feed-forward on the descent faster than free fall
#: of the tests (docs/design.md §12).
ROTOR_MARGIN_FRACTION = 0.1


@dataclass
class PlanLimits:
    # Lemma 1: 1 + z1^T R1 z1 (0 where singular, at most 2) stays at or above this.
    min_tilt_margin: float = 0.1
    # Theorem 1: |(F_d - m g) x R0 z1| / |F_d - m g| (0 where singular, at most 1) stays
    # at or above this.
    min_force_margin: float = 0.1
    # |F_d - m g| stays at or above this fraction of the weight m |g| (below it the base
    # attitude turns fast; at 0 it is undefined: a fall at gravity).
    min_net_force_fraction: float = 0.2
    # Input limits: |F0| (N), |tau0| (N m), and |tau_r,j| per joint (N m; one value for
    # all joints, or one per joint). 0 (the default): derived from the model's size
    # (thrust-to-weight 2; this module's docstring); on a rotor platform the base's
    # limits are its rotors' thrust bounds instead. +inf (.inf in YAML): off.
    max_base_force: float = 0.0
    max_base_torque: float = 0.0
    max_joint_torque: list[float] = field(default_factory=lambda: [0.0])
    # |w_WB| of the reference's base (rad/s), and its rotation between consecutive plan
    # samples at most this times their interval. +inf: off.
    max_base_rate: float = DEFAULT_BASE_RATE
    # On a rotor platform: margin_rotor (N; the best exact thrusts' least distance to a
    # bound) stays at or above this on every sample, headroom for the feedback. None
    # (unset): ROTOR_MARGIN_FRACTION of the narrowest rotor's thrust range; 0: none.
    min_rotor_margin: float | None = None
    # When no trajectory meets these at the waypoint times, segments are stretched; no
    # segment becomes longer than this factor times its given duration.
    max_time_scale: float = 4.0

    def validate(self, n: int, thrust_ranges=None) -> "PlanLimits":
        """Raises a one-line BadInputError naming the field (check_fields ran before);
        ``thrust_ranges``: a rotor platform's f_max - f_min per rotor (N)."""
        bounds = (("min_tilt_margin", TILT_MARGIN_MIN, 2.0),
                  ("min_force_margin", FORCE_MARGIN_MIN, 1.0),
                  ("min_net_force_fraction", NET_FORCE_MIN_FRACTION, math.inf))
        for name, low, high in bounds:
            value = getattr(self, name)
            if not low <= value < high:
                raise BadInputError(f"plan_limits.{name}={value!r} must be in [{low:g}, "
                                    f"{high:g}) (the singularity itself is at {low:g})")
        for name in ("max_base_force", "max_base_torque"):
            if not getattr(self, name) >= 0:
                raise BadInputError(f"plan_limits.{name}={getattr(self, name)!r} must be "
                                    "positive (0: derived from the model, .inf: off)")
        if not self.max_base_rate > 0:
            raise BadInputError(f"plan_limits.max_base_rate={self.max_base_rate!r} must be "
                                "positive (rad/s; .inf: off)")
        if self.min_rotor_margin is not None:
            if not self.min_rotor_margin >= 0:
                raise BadInputError(f"plan_limits.min_rotor_margin={self.min_rotor_margin!r} "
                                    "must be >= 0 (N; unset: a tenth of the thrust range)")
            if thrust_ranges is not None and \
                    not self.min_rotor_margin < 0.5 * float(np.min(thrust_ranges)):
                raise BadInputError(
                    f"plan_limits.min_rotor_margin={self.min_rotor_margin!r} must be below "
                    f"half the narrowest rotor's thrust range, "
                    f"{0.5 * float(np.min(thrust_ranges)):g} N (no thrust is that far from "
                    "both bounds)")
        torque = np.asarray(self.max_joint_torque, float)
        if torque.shape not in ((n,), (1,)) or np.any(~(torque >= 0)):
            raise BadInputError(f"plan_limits.max_joint_torque={self.max_joint_torque!r} must "
                                f"be {n} positive limits (one per joint) or one (0: derived "
                                "from the model, .inf: off)")
        if not (math.isfinite(self.max_time_scale) and self.max_time_scale >= 1.0):
            raise BadInputError(f"plan_limits.max_time_scale={self.max_time_scale!r} must be "
                                "a finite factor >= 1 (1: no time scaling)")
        return self

    def joint_torque(self, n: int) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.max_joint_torque, float), (n,)).copy()

    def resolved(self, parameters, *, rotors: bool = False,
                 thrust_ranges=None) -> "PlanLimits":
        """A copy with each 0 (derived) input limit replaced by the model's bound
        (derived_limits); ``rotors`` (or ``thrust_ranges``, a rotor platform's
        f_max - f_min per rotor, N): on a rotor platform, whose thrust bounds replace
        the base force and torque limits (a 0 there: off), and an unset
        min_rotor_margin becomes ROTOR_MARGIN_FRACTION of the narrowest range (0
        without ``thrust_ranges``)."""
        force, torque, joints = derived_limits(parameters)
        margin = self.min_rotor_margin
        if rotors or thrust_ranges is not None:
            force = torque = math.inf
            if margin is None:
                margin = (0.0 if thrust_ranges is None else
                          ROTOR_MARGIN_FRACTION * float(np.min(thrust_ranges)))
        given = self.joint_torque(parameters.n)
        return dataclasses.replace(
            self, max_base_force=self.max_base_force or force,
            max_base_torque=self.max_base_torque or torque,
            max_joint_torque=np.where(given == 0.0, joints, given).tolist(),
            min_rotor_margin=margin)


def derived_limits(parameters) -> tuple[float, float, np.ndarray]:
    """(|F0|, |tau0|, |tau_r| per joint) of a platform of the model's size: thrust to
    weight THRUST_TO_WEIGHT; the thrust beyond hover at an arm of the base's size; each
    joint's outboard links stretched straight out at THRUST_TO_WEIGHT g."""
    weight = parameters.total_mass * parameters.gravity
    base = parameters.base
    arm = math.sqrt(float(np.sum(base.inertia)) / (2.0 * base.mass))
    force = THRUST_TO_WEIGHT * weight
    torque = (THRUST_TO_WEIGHT - 1.0) * weight * arm
    links = parameters.links
    joints = np.zeros(len(links))
    for j in range(len(links)):
        reach = 0.0      # joint j to link k's joint, stretched out
        for k in range(j, len(links)):
            lever = reach + float(np.linalg.norm(links[k].com_position()))
            joints[j] += links[k].mass * lever
            reach += float(np.linalg.norm(links[k].offset()))
    return force, torque, THRUST_TO_WEIGHT * parameters.gravity * joints
