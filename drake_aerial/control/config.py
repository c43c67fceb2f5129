"""Gains and settings of the paper's cascade controller (typed, for the Scenario)."""

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class ControllerConfig:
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
    integral_zone: float = 0.1
    # Shape controller (27): k_gamma = blockdiag(k_xi I3, diag(k_r)),
    # k_mu = blockdiag(k_omega I3, diag(k_rdot)). The attitude block must be a scalar
    # (the Lyapunov argument of Theorem 2 uses J_a(xi)^T xi = xi); the joint channels
    # (r1a, r2..rn) have one gain each. Units: N m/rad and N m s/rad.
    k_xi: float = 4.0
    k_omega: float = 1.0
    k_r: list[float] = field(default_factory=lambda: [1.0, 1.0])
    k_rdot: list[float] = field(default_factory=lambda: [0.1, 0.1])
    # Hysteresis delta of (25)-(26) (rad), > 0.
    delta: float = 0.1
    # Control period (s): the controllers are sampled and held at this rate (1024 Hz, a
    # binary-exact period). 0 runs them continuously (only without the actuator delay).
    control_period: float = 1.0 / 1024.0

    def validate(self, n: int) -> "ControllerConfig":
        for name in ("kp", "kv"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or np.any(value <= 0):
                raise ValueError(f"controller.{name}={getattr(self, name)!r} must be 3 "
                                 "positive gains")
        ki = np.asarray(self.ki, dtype=float)
        if ki.shape != (3,) or np.any(ki < 0):
            raise ValueError(f"controller.ki={self.ki!r} must be 3 non-negative gains")
        if not (self.integral_limit > 0 and self.integral_zone > 0):
            raise ValueError(f"controller.integral_limit={self.integral_limit!r} and "
                             f"integral_zone={self.integral_zone!r} must be positive")
        for name in ("k_r", "k_rdot"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n,) or np.any(value <= 0):
                raise ValueError(f"controller.{name}={getattr(self, name)!r} must be "
                                 f"{n} positive gains (one per joint channel)")
        for name in ("k_xi", "k_omega"):
            if not getattr(self, name) > 0:
                raise ValueError(f"controller.{name}={getattr(self, name)!r} must be positive")
        if not self.control_period >= 0:
            raise ValueError(f"controller.control_period={self.control_period!r} must be "
                             ">= 0 (0: continuous)")
        if not (0 < self.delta < math.pi):
            raise ValueError(f"controller.delta={self.delta!r} must be in (0, pi)")
        return self

    def k_gamma(self) -> np.ndarray:
        return np.diag(np.concatenate([[self.k_xi] * 3, self.k_r]))

    def k_mu(self) -> np.ndarray:
        return np.diag(np.concatenate([[self.k_omega] * 3, self.k_rdot]))
