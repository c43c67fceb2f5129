"""The margins and input limits of `PlanLimits` as constraints g >= 0 on one sample of a
flat output (for the optimizer), and the same quantities read from a `Plan` (the
independent final check on compute_plan's own samples).

The geometric margins are computed without the flatness inverse, so they never raise and
stay smooth through a singularity (where they are 0): with R1 the attitude of link 1, c
the COM and n = (F_d - m g) / |F_d - m g|, F_d - m g = m (c'' + g e_z), the tilt margin is
1 + z1^T R1 z1 (Lemma 1), and since R0l z1 = R1 z1 the force margin |f_perp| / |f| of
Theorem 1 is sqrt(1 - (n . R1 z1)^2). The input limits need the whole reference (the
inverse and the feed-forward of `ReferenceSampler`); where it is singular they read as
violated. So do the base rate |w_WB| and, on a rotor platform, the thrusts' margin
(rotor_envelope: margin_rotor >= min_rotor_margin >= 0, every rotor within its bounds
with headroom for the feedback). The base's rotation between consecutive samples (at
most max_base_rate times their interval) is checked on a Plan only (`plan_checks`): the
optimizer's grid holds the rate itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_aerial.math.jet import Jet
from drake_aerial.planning import drake_trajectory_kernels as kernels
from drake_aerial.math.so3 import SingularConfigurationError
from drake_aerial.planning.flatness import arm_geometry
from drake_aerial.planning.limits import PlanLimits
from drake_aerial.planning.plan import Plan, ReferenceSampler, base_rates, rotation_steps
from drake_aerial.planning.rotor_envelope import RotorEnvelope
from drake_aerial.planning.trajectories import FlatOutput

#: Normalized value given to an input limit where the reference cannot be computed.
UNAVAILABLE = -1.0


@dataclass
class Constraint:
    name: str         # e.g. "margin_tilt", "tau_r_2"
    bound: float
    kind: str         # "min": value >= bound; "max": value <= bound
    scale: float      # g = (value - bound) / scale (min) or (bound - value) / scale (max)
    needs_inputs: bool

    def normalized(self, value: float) -> float:
        if not np.isfinite(value):
            return UNAVAILABLE
        return ((value - self.bound) if self.kind == "min" else (self.bound - value)) \
            / self.scale


def plan_constraints(limits: PlanLimits, n: int, weight: float,
                     envelope: RotorEnvelope | None = None) -> list[Constraint]:
    """The active constraints: the three margins always, each finite input limit (of
    resolved limits: PlanLimits.resolved), the base rate, the rotors' margin on a
    platform."""
    result = [Constraint("margin_tilt", limits.min_tilt_margin, "min", 1.0, False),
              Constraint("margin_force", limits.min_force_margin, "min", 1.0, False),
              Constraint("net_force_fraction", limits.min_net_force_fraction, "min", 1.0,
                         False)]
    if np.isfinite(limits.max_base_force):
        result.append(Constraint("base_force", limits.max_base_force, "max",
                                 weight, False))
    if np.isfinite(limits.max_base_torque):
        result.append(Constraint("base_torque", limits.max_base_torque, "max",
                                 limits.max_base_torque, True))
    for j, bound in enumerate(limits.joint_torque(n)):
        if np.isfinite(bound):
            result.append(Constraint(f"tau_r_{j + 1}", float(bound), "max", float(bound),
                                     True))
    if np.isfinite(limits.max_base_rate):
        result.append(Constraint("base_rate", limits.max_base_rate, "max",
                                 limits.max_base_rate, True))
    if envelope is not None:
        result.append(Constraint("margin_rotor", float(limits.min_rotor_margin or 0.0),
                                 "min", envelope.scale, True))
    return result


def step_constraint(limits: PlanLimits) -> list[Constraint]:
    """The plan-only check: the rotation from the previous sample over the interval."""
    if not np.isfinite(limits.max_base_rate):
        return []
    return [Constraint("base_step_rate", limits.max_base_rate, "max", limits.max_base_rate,
                       True)]


class SampleConstraints:
    """g(sample) for the constraints of a scenario's PlanLimits."""

    def __init__(self, sampler: ReferenceSampler, limits: PlanLimits,
                 envelope: RotorEnvelope | None = None):
        """``limits``: resolved (PlanLimits.resolved); ``envelope``: a rotor platform's."""
        self.sampler = sampler
        self.parameters = p = sampler.parameters
        self.weight = p.total_mass * p.gravity
        self.envelope = envelope
        self.constraints = plan_constraints(limits, p.n, self.weight, envelope)
        #: What a Plan is checked against: the grid's constraints and the rotation step.
        self.plan_checks = self.constraints + step_constraint(limits)
        self.needs_inputs = any(c.needs_inputs for c in self.constraints)

    def values(self, flat: FlatOutput, branches, inputs: bool = True):
        """(raw values, in the order of self.constraints; branches after this sample)."""
        p = self.parameters
        z1 = np.asarray(p.z1, float)
        geometry = arm_geometry(p, flat.r_rest.truncate(2))
        R1 = flat.R_t.truncate(2) @ (geometry.Q[-1] @ geometry.R_LE).T
        com = flat.p_t.truncate(2) - R1 @ geometry.p_ee + R1 @ geometry.p_com
        net = p.total_mass * (com.derivative_value(2) + np.array([0.0, 0.0, p.gravity]))
        axis = R1.value @ z1
        norm = float(np.linalg.norm(net))
        cosine = float(net @ axis) / norm if norm > 0 else 1.0
        values = {"margin_tilt": 1.0 + float(z1 @ axis),
                  "margin_force": float(np.sqrt(max(0.0, 1.0 - cosine**2))),
                  "net_force_fraction": norm / self.weight, "base_force": norm}
        if self.needs_inputs and inputs:
            try:
                reference, F0, tau0, tau_r = self.sampler.sample(flat, branches)
                branches = (float(reference.r1a.value), float(reference.phi.value))
                values["base_torque"] = float(np.linalg.norm(tau0))
                values["base_rate"] = float(np.linalg.norm(reference.w_WB_B))
                if self.envelope is not None:
                    values["margin_rotor"] = self.envelope.margin(np.concatenate([F0, tau0]))
                values.update({f"tau_r_{j + 1}": abs(float(v)) for j, v in enumerate(tau_r)})
            except SingularConfigurationError:
                pass
        return np.array([values.get(c.name, np.nan) for c in self.constraints]), branches

    def normalized(self, raw: np.ndarray) -> np.ndarray:
        return np.array([c.normalized(v) for c, v in zip(self.constraints, raw)])


def plan_values(plan: Plan, constraints: list[Constraint], weight: float) -> np.ndarray:
    """The constrained quantities at every sample of a Plan, (samples, constraints)."""
    net = np.hypot(plan.column("F0_z1"), plan.column("F0_z1perp"))
    t = plan.column("t")
    steps = rotation_steps(plan) / np.diff(t) if len(t) > 1 else np.zeros(0)
    columns = {"margin_tilt": plan.column("margin_tilt"),
               "margin_force": plan.column("margin_force"),
               "net_force_fraction": net / weight, "base_force": net,
               "base_torque": np.linalg.norm(plan.block("tau0_"), axis=1),
               "base_rate": base_rates(plan),
               # At each sample, the rotation from the previous one over the interval.
               "base_step_rate": np.concatenate([[0.0], steps])}
    if "margin_rotor" in plan.columns:
        columns["margin_rotor"] = plan.column("margin_rotor")
    return np.stack([columns[c.name] if c.name in columns else np.abs(plan.column(c.name))
                     for c in constraints], axis=1)


def quaternion_rotation(derivatives: np.ndarray) -> Jet:
    """R(q / |q|) as a jet from derivatives 0..k of the quaternion components q(t), shape
    (k + 1, 4): the compiled rational map (`drake_trajectory_kernels`; its readable
    definition is drake_trajectories' on jets)."""
    q = np.ascontiguousarray(derivatives, dtype=float)
    return Jet.from_derivatives(kernels.quaternion_rotation(q).reshape(q.shape[0], 3, 3))


def flat_output(t: float, position: np.ndarray, quaternion: np.ndarray,
                r_rest: Jet) -> FlatOutput:
    """y1 at t from derivatives 0..k of the position and of the quaternion components
    (normalized)."""
    return FlatOutput(t=t, R_t=quaternion_rotation(quaternion),
                      p_t=Jet.from_derivatives(position), r_rest=r_rest)
