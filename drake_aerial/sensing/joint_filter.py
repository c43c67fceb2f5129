"""Joint angles and rates from quantized encoder samples: a critically damped alpha-beta
filter per joint, and its lag in closed form.

Per sample z_k, T apart: predict r- = r + T rdot, innovation i = z_k - r-, correct
r = r- + alpha i, rdot = rdot + (beta / T) i. With alpha = 1 - rho^2, beta = (1 - rho)^2,
rho = exp(-omega T), omega = 2 pi bandwidth, both closed-loop poles sit at rho: the
sampled image of a critically damped second-order tracking loop of natural frequency
omega. It follows a ramp (a constant rate) without error; under a constant acceleration
a its steady errors are (``steady_lag``)

    r - r_hat = (1 - alpha) a T^2 / beta            (-> a / omega^2 as T -> 0),
    rdot - rdot_hat = (alpha - beta / 2) a T / beta  (-> 2 a / omega),

so the rate lags by (alpha - beta / 2) T / beta (-> 2 / omega, 10.6 ms at 30 Hz); the
estimate predicted one period ahead is a T^2 / beta short.
"""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.sensing import sensor_kernels
from drake_aerial.sensing.layouts import encoder_sample_layout, joint_filter_layout


def alpha_beta_gains(bandwidth_hz: float, period: float) -> tuple[float, float]:
    """(alpha, beta) of the critically damped filter of ``bandwidth_hz`` sampled every
    ``period`` s."""
    rho = math.exp(-2.0 * math.pi * bandwidth_hz * period)
    return 1.0 - rho * rho, (1.0 - rho) ** 2


def steady_lag(alpha: float, beta: float, period: float) -> dict:
    """Under a constant acceleration a, the steady errors per unit a: of the angle after a
    sample (``angle``, s^2), of the rate (``rate``, s; the rate's lag in time) and of the
    angle predicted one period on (``predicted_angle``, s^2)."""
    T = period
    return {"angle": (1.0 - alpha) * T * T / beta, "rate": (alpha - 0.5 * beta) * T / beta,
            "predicted_angle": T * T / beta}


class JointFilter:
    """The alpha-beta filters of n joints on a joint_filter_layout(n) state."""

    def __init__(self, *, n: int, bandwidth_hz: float, period: float):
        self.n, self.period = n, period
        self.layout = layout = joint_filter_layout(n)
        self._sample_layout = encoder_sample_layout(n)
        self.alpha, self.beta = alpha_beta_gains(bandwidth_hz, period)
        #: The state's offsets (r, rdot, sample time, started), for the compiled filter.
        self.blocks = tuple(layout.offset(name) for name in ("r", "rdot", "sample_time",
                                                             "started"))
        self._angles = self._sample_layout.slice("r")
        self._taken = self._sample_layout.offset("sample_time")

    def initial_state(self, r, rdot) -> np.ndarray:
        """The prior (the initial estimate, at t = 0) before any sample."""
        return self.layout.pack(r=r, rdot=rdot, sample_time=0.0, started=0.0)

    def step(self, state, z, sample_time: float) -> np.ndarray:
        """The state after the sample z taken at ``sample_time`` (the first sample sets the
        angles and keeps the prior's rates)."""
        return sensor_kernels.joint_filter_step(
            np.array(state, dtype=float), np.array(z, dtype=float), float(sample_time),
            self.blocks, self.alpha, self.beta)

    def read(self, state, encoder_sample) -> np.ndarray:
        """The state with the encoder_sample_layout(n) vector ``encoder_sample`` in it,
        unless it holds no sample (time -inf) or one already read."""
        return sensor_kernels.joint_filter_read(
            np.array(state, dtype=float), np.array(encoder_sample[self._angles], dtype=float),
            float(encoder_sample[self._taken]), self.blocks, self.alpha, self.beta)

    def estimate(self, state, time: float) -> tuple[np.ndarray, np.ndarray]:
        """(r, rdot) at ``time``: the angles carried on from their sample's time at the
        estimated rates."""
        return sensor_kernels.joint_filter_estimate(np.array(state, dtype=float),
                                                    float(time), self.blocks, self.n)


__all__ = ["alpha_beta_gains", "steady_lag", "JointFilter"]
