"""Gains and settings of the paper's cascade controller (typed, for the Scenario)."""

import math
import typing
from dataclasses import dataclass, field

import numpy as np

from drake_aerial.validation import BadInputError, Choice, check_fields

#: Settings where +inf means no limit (the paper's law), as dotted scenario paths.
INFINITE_OK = frozenset({"controller.acceleration_limit", "controller.desired_rate_limit",
                         "controller.desired_acceleration_limit"})


class Implementation(Choice):
    """How the cascade is built in the diagram (ControllerConfig.implementation)."""
    #: One Drake system per block: the trajectory source, the flatness inverse, the
    #: locked and the shape law (the paper's Fig. 3 as drawn).
    BLOCKS = "blocks"
    #: One system, ``controller``, whose periodic update runs the whole tick on the same
    #: kernels (systems.fused_controller): the same numbers, fewer Python callbacks.
    FUSED = "fused"


#: The implementations' YAML spellings.
IMPLEMENTATIONS = tuple(choice.value for choice in Implementation)


@dataclass
class ControllerConfig:
    # The defaults are the paper's printed laws (every addition below off) with modest
    # gains of our own; they are not the paper example's gains, which the shipped
    # scenarios merge from scenarios.yaml's `_paper_gains` (docs/results.md).
    # Locked controller (39): F_d = m (-kp p_e - kv p_e_dot + p_d_ddot); per world axis,
    # in 1/s^2 and 1/s.
    kp: list[float] = field(default_factory=lambda: [16.0, 16.0, 16.0])
    kv: list[float] = field(default_factory=lambda: [8.0, 8.0, 8.0])
    # Integral gain on the COM error (1/s^3), an addition to (39) (the paper's Remark 8
    # leaves robustness to such extensions): it removes the steady error that a wrong
    # model mass leaves under gravity. Zero gives the paper's law exactly.
    ki: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Anti-windup: |ki_j * integral_j| is held below this (m/s^2), and the integral only
    # runs while |p_e_j| is below integral_zone (m), so a large initial error (the
    # paper's example starts 1.4 m off) does not wind it up.
    integral_limit: float = 3.0
    integral_zone: float = 0.3
    # Safeguard (not in the paper): the feedback acceleration of (39) is smoothly
    # saturated below this norm (m/s^2), so a large initial error cannot tilt F_d - m g
    # onto R0 z1 (Theorem 1's singularity). Infinite: the paper's law.
    acceleration_limit: float = math.inf
    # Safeguard (not in the paper): near Theorem 1's singularity phi_d turns fast and
    # omega0,d, omega0,d_dot blow up; their norms are capped here (rad/s, rad/s^2) so the
    # feed-forward cannot command unphysical torques. Infinite: the paper's law.
    desired_rate_limit: float = math.inf
    desired_acceleration_limit: float = math.inf
    # Shape controller (27): k_gamma = blockdiag(k_xi I3, diag(k_r)),
    # k_mu = blockdiag(k_omega I3, diag(k_rdot)). The attitude block must be a scalar
    # (the Lyapunov argument of Theorem 2 uses J_a(xi)^T xi = xi); the joint channels
    # (r1a, r2..rn) have one gain each, or one value for all. Units: N m/rad, N m s/rad.
    k_xi: float = 4.0
    k_omega: float = 1.0
    k_r: list[float] = field(default_factory=lambda: [1.0])
    k_rdot: list[float] = field(default_factory=lambda: [0.1])
    # Integral gain on the joint-channel errors r_f - r_f,d (N m/(rad s)), an addition
    # to (27) like ki: it removes the steady joint error that a wrong model inertia
    # leaves in the feed-forward torques. Clamped at |k_i,r * integral| <= 0.5 N m.
    # Zero (the default) gives the paper's law; needs a control period > 0.
    ki_r: list[float] = field(default_factory=lambda: [0.0])
    joint_integral_limit: float = 0.5
    # Lag compensation (not in the paper): a lead-lag (1 + T_lead s) / (1 + T_pole s) on
    # every commanded channel, ahead of the actuators. With T_lead equal to the actuator
    # lag it turns the 41 ms lag into T_pole; the high-frequency gain is T_lead / T_pole.
    # T_lead null (the default): no compensator, the paper's law (0, its former
    # spelling, still reads so).
    lag_compensation_lead: typing.Optional[float] = None
    lag_compensation_pole: float = 0.01
    # Hysteresis delta of (25)-(26) (rad), > 0.
    delta: float = 0.1
    # Control period (s): the controllers are sampled and held at this rate (1024 Hz, a
    # binary-exact period). 0 runs them continuously (only without the actuator delay).
    control_period: float = 1.0 / 1024.0
    # How the cascade is built (an Implementation): "blocks", one Drake system per block
    # of Fig. 3, or "fused", one system running the same tick (bit-identical results,
    # fewer Python callbacks; docs/design.md, "The fused controller").
    implementation: str = Implementation.BLOCKS

    def validate(self, n: int) -> "ControllerConfig":
        check_fields(self, "controller.", infinite_ok=INFINITE_OK)
        self.implementation = Implementation.read("controller.implementation",
                                                  self.implementation)
        if not self.control_period >= 0:
            raise BadInputError(f"controller.control_period={self.control_period!r} must be "
                                ">= 0 (0: continuous)")
        for name in ("kp", "kv"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or np.any(value <= 0):
                raise BadInputError(f"controller.{name}={getattr(self, name)!r} must be 3 "
                                    "positive gains")
        ki = np.asarray(self.ki, dtype=float)
        if ki.shape != (3,) or np.any(ki < 0):
            raise BadInputError(f"controller.ki={self.ki!r} must be 3 non-negative gains")
        if not (self.desired_rate_limit > 0 and self.desired_acceleration_limit > 0):
            raise BadInputError("controller.desired_rate_limit and desired_acceleration_limit "
                                "must be positive")
        if not self.acceleration_limit > 0:
            raise BadInputError(f"controller.acceleration_limit={self.acceleration_limit!r} "
                                "must be positive")
        if not (self.integral_limit > 0 and self.integral_zone > 0):
            raise BadInputError(f"controller.integral_limit={self.integral_limit!r} and "
                                f"integral_zone={self.integral_zone!r} must be positive")
        ki_r = np.asarray(self.ki_r, dtype=float)
        if ki_r.shape not in ((n,), (1,)) or np.any(ki_r < 0):
            raise BadInputError(f"controller.ki_r={self.ki_r!r} must be {n} non-negative "
                                "gains or one")
        if np.any(ki_r > 0) and self.control_period <= 0:
            raise BadInputError("controller.ki_r needs controller.control_period > 0")
        for name in ("k_r", "k_rdot"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape not in ((n,), (1,)) or np.any(value <= 0):
                raise BadInputError(f"controller.{name}={getattr(self, name)!r} must be "
                                    f"{n} positive gains (one per joint channel) or one")
        for name in ("k_xi", "k_omega"):
            if not getattr(self, name) > 0:
                raise BadInputError(
                    f"controller.{name}={getattr(self, name)!r} must be positive")
        self.read_former_spellings()
        lead = self.lag_compensation_lead
        if lead is not None and not lead > 0:
            raise BadInputError(f"controller.lag_compensation_lead={lead!r} must be "
                                "positive (null: no compensator)")
        if lead is not None and not self.lag_compensation_pole > 0:
            raise BadInputError(f"controller.lag_compensation_pole="
                                f"{self.lag_compensation_pole!r} must be positive")
        if not (0 < self.delta < math.pi):
            raise BadInputError(f"controller.delta={self.delta!r} must be in (0, pi)")
        return self

    def read_former_spellings(self) -> "ControllerConfig":
        """lag_compensation_lead: 0 becomes null (no compensator), in place."""
        if self.lag_compensation_lead == 0:
            self.lag_compensation_lead = None
        return self

    def k_gamma(self, n: int) -> np.ndarray:
        """blockdiag(k_xi I3, diag(k_r)) for an n-joint arm."""
        return np.diag(np.concatenate([[self.k_xi] * 3, _per_joint(self.k_r, n)]))

    def k_i_r(self, n: int) -> np.ndarray:
        return _per_joint(self.ki_r, n)

    def k_mu(self, n: int) -> np.ndarray:
        """blockdiag(k_omega I3, diag(k_rdot)) for an n-joint arm."""
        return np.diag(np.concatenate([[self.k_omega] * 3, _per_joint(self.k_rdot, n)]))


def _per_joint(values, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(values, dtype=float), (n,))
