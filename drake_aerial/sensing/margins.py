"""The delay margins of the shape law's channels, in closed form of the linearised loop:
what lag the sensors may add before a channel loses its stability.

A channel of the shape law (its closed loop (29): I e'' = -k e - k_d e') of effective
inertia I (control.gain_scaling.ChannelInertias) and gains (k, k_d) ((k_xi, k_omega) for
the attitude, (k_r, k_rdot) per joint; the integral ki_r, two decades slower, is left
out) is driven through the actuation: the command held over the control period h and
delayed N whole periods (systems.actuators), the actuator's first-order lag tau and the
lag compensator's lead-lag (1 + T_lead s) / (1 + T_pole s). Its open loop, for the
negative feedback of the measured angle and rate, is

    L(i w) = (k H_e(i w) + k_d i w H_r(i w)) G(i w) / (I (i w)^2),
    G(i w) = exp(-i w N h) (1 - exp(-i w h)) / (i w h)
             (1 + i w T_lead) / ((1 + i w T_pole) (1 + i w tau)),

H_e, H_r the responses of the angle and rate the law reads to the true ones (1 and 1 on
the true state). At the crossover w_c (|L| = 1) the phase margin is
PM = pi + arg L(i w_c); a further pure delay d adds -w d to the phase, so the channel
stays stable while d < PM / w_c: the delay margin (the least over the crossovers; <= 0:
unstable as it is). Frequencies are taken below the control rate's Nyquist frequency
pi / h, where the hold's continuous response stands for the sampled loop; a loop whose
gain is still 1 beyond half that frequency is taken as unstable (margin -inf: the
emulation no longer holds there, and gains that high lose the sampled loop; checked
against the exact discretisation in tests/test_sensing_margins.py).

The sensors' responses:

- a joint (sensing.joint_filter): the alpha-beta filter of the encoder samples, T = h
  apart, read one period after the sample and carried on at its rate to the law's tick:
  H_e = z^-1 (X + T V), H_r = z^-1 V / (i w) at z = exp(i w T), X, V the filter's
  angle and rate responses to its samples of the angle;
- the attitude: the angle from the estimator's integration of the gyroscope (H_e = 1,
  its error second order in the IMU period), the rate the gyroscope sample held over the
  IMU period T_g: H_r = (1 - exp(-i w T_g)) / (i w T_g).

Encoder quantization and the sensors' noise do not enter (they are not lags).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Crossovers are searched on this many log-spaced frequencies per decade.
_PER_DECADE = 400


@dataclass(frozen=True)
class Channel:
    """One linearised channel: I e'' = -(k e + k_d e') (kg m^2, N m/rad, N m s/rad)."""
    inertia: float
    stiffness: float
    damping: float


@dataclass(frozen=True)
class Actuation:
    """What lies between the law's command and the torque: the hold over the control
    period, ``delay_steps`` whole periods, the lag compensator (lead None: none) and the
    actuator's lag (0: none)."""
    control_period: float
    delay_steps: int = 0
    lag_time_constant: float = 0.0
    lead: float | None = None
    pole: float = 0.0

    def response(self, w: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(w, dtype=float)
        h = self.control_period
        g = np.exp(-s * self.delay_steps * h) * _hold(s, h)
        if self.lead is not None:
            g = g * (1.0 + s * self.lead) / (1.0 + s * self.pole)
        return g / (1.0 + s * self.lag_time_constant)


def _hold(s: np.ndarray, period: float) -> np.ndarray:
    """The response of a sample held over ``period``, (1 - exp(-s T)) / (s T)."""
    return -np.expm1(-s * period) / (s * period)


@dataclass(frozen=True)
class Margin:
    crossover: float     # rad/s (nan: no crossover, the gain never reaches 1)
    phase_margin: float  # rad
    delay_margin: float  # s (inf without a crossover)

    @property
    def stable(self) -> bool:
        return self.delay_margin > 0.0


def true_state(w):
    """The responses of the true state: (1, 1)."""
    ones = np.ones_like(np.asarray(w, dtype=complex))
    return ones, ones


def joint_filter_response(alpha: float, beta: float, period: float):
    """A function of w giving (H_e, H_r) of a joint read through its alpha-beta filter
    (module docstring)."""
    T = period

    def responses(w):
        z_inv = np.exp(-1j * np.asarray(w, dtype=float) * T)
        # X = (1 - alpha) z^-1 (X + T V) + alpha Y, V = z^-1 V + (beta / T) (Y - z^-1 (X + T V))
        a11, a12 = 1.0 - (1.0 - alpha) * z_inv, -(1.0 - alpha) * z_inv * T
        a21, a22 = (beta / T) * z_inv, 1.0 - z_inv + beta * z_inv
        det = a11 * a22 - a12 * a21
        X = (alpha * a22 - a12 * (beta / T)) / det
        V = (a11 * (beta / T) - a21 * alpha) / det
        return z_inv * (X + T * V), z_inv * V / (1j * np.asarray(w, dtype=float))
    return responses


def gyroscope_response(imu_period: float):
    """A function of w giving (H_e, H_r) of the attitude channel read on the estimate."""
    def responses(w):
        s = 1j * np.asarray(w, dtype=float)
        return np.ones_like(s), _hold(s, imu_period)
    return responses


def open_loop(w, channel: Channel, actuation: Actuation, sensing=true_state) -> np.ndarray:
    """L(i w) of the module docstring."""
    s = 1j * np.asarray(w, dtype=float)
    h_e, h_r = sensing(w)
    return ((channel.stiffness * h_e + channel.damping * s * h_r) * actuation.response(w)
            / (channel.inertia * s * s))


def delay_margin(channel: Channel, actuation: Actuation, sensing=true_state) -> Margin:
    """The least delay margin over the crossovers below pi / h (module docstring)."""
    top = math.pi / actuation.control_period
    low = 1e-3 * math.sqrt(channel.stiffness / channel.inertia)
    w = np.logspace(math.log10(low), math.log10(top), int(_PER_DECADE *
                                                          math.log10(top / low)) + 1)
    excess = np.log(np.abs(open_loop(w, channel, actuation, sensing)))
    crossings = np.flatnonzero(np.sign(excess[:-1]) != np.sign(excess[1:]))
    if excess[-1] >= 0.0 or (crossings.size and w[crossings[-1] + 1] > 0.5 * top):
        # A crossover beyond half the Nyquist frequency: past the hold's emulation.
        return Margin(crossover=top, phase_margin=-math.inf, delay_margin=-math.inf)
    if crossings.size == 0:
        return Margin(crossover=math.nan, phase_margin=math.inf, delay_margin=math.inf)
    worst = None
    for i in crossings:  # bisection on log w between the grid points
        a, b = math.log(w[i]), math.log(w[i + 1])
        sign_a = np.sign(excess[i])
        for _ in range(60):
            mid = 0.5 * (a + b)
            value = math.log(abs(open_loop(np.array([math.exp(mid)]), channel, actuation,
                                           sensing)[0]))
            a, b = (mid, b) if np.sign(value) == sign_a else (a, mid)
        wc = math.exp(0.5 * (a + b))
        phase = float(np.angle(-open_loop(np.array([wc]), channel, actuation, sensing)[0]))
        margin = Margin(crossover=wc, phase_margin=phase, delay_margin=phase / wc)
        if worst is None or margin.delay_margin < worst.delay_margin:
            worst = margin
    return worst


def _stable_edge(stable, inside: float, outside: float, steps: int) -> float:
    """The x nearest ``outside`` with ``stable(x)`` between ``inside`` and ``outside``
    (positive), by bisection in log x, for a ``stable`` that holds on the ``inside`` side
    of one edge: nan when it fails at ``inside``, ``outside`` when it holds there."""
    if not stable(inside):
        return math.nan
    if stable(outside):
        return outside
    for _ in range(steps):
        mid = math.sqrt(inside * outside)
        inside, outside = (mid, outside) if stable(mid) else (inside, mid)
    return inside


def least_stable(stable, low: float, high: float, *, steps: int = 40) -> float:
    """The least x in [low, high] with ``stable(x)``, for a ``stable`` that holds above
    some edge: nan when it fails at ``high``, ``low`` when it holds there."""
    return _stable_edge(stable, high, low, steps)


def greatest_stable(stable, low: float, high: float, *, steps: int = 40) -> float:
    """The greatest x in [low, high] with ``stable(x)``, for a ``stable`` that holds below
    some edge: nan when it fails at ``low``, ``high`` when it holds there."""
    return _stable_edge(stable, low, high, steps)


def scaled(channel: Channel, factor: float) -> Channel:
    """The channel with both its gains times ``factor``."""
    return Channel(channel.inertia, channel.stiffness * factor, channel.damping * factor)


__all__ = ["Channel", "Actuation", "Margin", "true_state", "joint_filter_response",
           "gyroscope_response", "open_loop", "delay_margin", "least_stable",
           "greatest_stable", "scaled"]
