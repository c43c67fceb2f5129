"""The normal-force outer loop's filter: the force error e_F = f_d - <n, F> (N) to the
offset delta (m) of the end-effector position reference into the surface,

    delta(s) = k_i / (s (tau s + 1)^LAGS) e_F(s),      LAGS = 4,

integral action (the force error moves the reference at k_i m/(N s)) through four equal
first-order lags. The filter is of order 5 with relative degree 5, so delta and its
derivatives 1..4 are functions of the filter's state alone: they stay continuous however
e_F jumps, and the flat output p_WE - delta n stays C^4 with its derivatives 0..4 known
exactly (no numerical differentiation).

The realization is the cascade itself (well conditioned, unlike the companion form):
z0' = k_i e_F, z_j' = (z_{j-1} - z_j) / tau (j = 1..4), delta = z4; the derivatives are
delta^(k) = c A^k z (k = 0..4, c A^k B = 0 below the relative degree).

The force error is sampled and held at the control tick (the force is sensed there), so
between ticks the filter is an autonomous linear ODE with a constant input and its exact
solution is the zero-order-hold transition z(t_k + dt) = Phi(dt) z_k + Gamma(dt) e_k, in
closed form (the cascade's exponential: Poisson weights of x = dt / tau, see
`ForceAdmittance.transition`): the state at every tick, and the output at any time
between, are the exact samples of one C^4 function of time, with no integration error.
"""

import math

import numpy as np

#: The number of equal first-order lags after the integrator: delta is C^LAGS.
LAGS = 4
#: The filter's order (its state size): the integrator and the lags.
ORDER = LAGS + 1


class ForceAdmittance:
    """delta = k_i / (s (tau s + 1)^4) e_F as a state-space filter with its exact
    zero-order-hold transition.

    ``gain`` k_i (m/(N s)): the reference's speed into the surface per newton of force
    error at steady state. ``time_constant`` tau (s) of each lag."""

    def __init__(self, gain: float, time_constant: float):
        if not (math.isfinite(gain) and gain > 0):
            raise ValueError(f"gain={gain!r} must be positive and finite")
        if not (math.isfinite(time_constant) and time_constant > 0):
            raise ValueError(f"time_constant={time_constant!r} must be positive and finite")
        self.gain, self.time_constant = float(gain), float(time_constant)
        a = 1.0 / self.time_constant
        A = np.zeros((ORDER, ORDER))
        for j in range(1, ORDER):
            A[j, j - 1], A[j, j] = a, -a
        B = np.zeros(ORDER)
        B[0] = self.gain
        c = np.zeros(ORDER)
        c[-1] = 1.0
        self.A, self.B, self.c = A, B, c
        rows, row = [], c
        for _ in range(ORDER):
            rows.append(row)
            row = row @ A
        #: delta^(k) = derivative_map[k] @ z, k = 0..LAGS.
        self.derivative_map = np.array(rows)
        self._transitions = {}

    def transition(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma) with z(t + dt) = Phi z(t) + Gamma e for an input e held over
        [t, t + dt] (exp([[A, B], [0, 0]] dt)), in closed form with x = dt / tau and the
        Poisson weights p_m = exp(-x) x^m / m!:

            z0 gains k_i e dt;
            lag j from lag i <= j: p_(j-i) (the free cascade);
            lag j from z0: the Erlang-j distribution 1 - sum_{m<j} p_m (a step through j lags);
            lag j from e: k_i (dt - j tau + tau sum_{m<j} (j - m) p_m) (a ramp through j lags).

        Cached per dt (the tick's is reused)."""
        found = self._transitions.get(dt)
        if found is None:
            tau = self.time_constant
            x = dt / tau
            poisson = [math.exp(-x) * x**m / math.factorial(m) for m in range(ORDER)]
            Phi, Gamma = np.zeros((ORDER, ORDER)), np.zeros(ORDER)
            Phi[0, 0], Gamma[0] = 1.0, self.gain * dt
            for j in range(1, ORDER):
                Phi[j, 0] = 1.0 - sum(poisson[:j])
                for i in range(1, j + 1):
                    Phi[j, i] = poisson[j - i]
                Gamma[j] = self.gain * (dt - j * tau + tau * sum(
                    (j - m) * poisson[m] for m in range(j)))
            found = (Phi, Gamma)
            if len(self._transitions) < 64:
                self._transitions[dt] = found
        return found

    def advance(self, z: np.ndarray, e: float, dt: float) -> np.ndarray:
        """The state dt later under the held force error e."""
        if dt == 0.0:
            return np.array(z, dtype=float)
        Phi, Gamma = self.transition(dt)
        return Phi @ z + Gamma * e

    def derivatives(self, z: np.ndarray) -> np.ndarray:
        """[delta, delta', ..., delta''''] of state z."""
        return self.derivative_map @ z

    def step_response(self, t, e: float = 1.0) -> np.ndarray:
        """The closed form of delta and delta' under e_F = e from rest at t = 0 (t >= 0):
        delta = k_i e (t - 4 tau + tau exp(-a) sum_{m<4} (4 - m) a^m / m!), a = t / tau,
        delta' = k_i e (1 - exp(-a) sum_{m<4} a^m / m!) (the Erlang-4 distribution).
        Rows: delta, delta'."""
        t = np.asarray(t, dtype=float)
        tau, a = self.time_constant, t / self.time_constant
        poisson = [np.exp(-a) * a**m / math.factorial(m) for m in range(LAGS)]
        delta = t - LAGS * tau + tau * sum((LAGS - m) * p for m, p in enumerate(poisson))
        rate = 1.0 - sum(poisson)
        return self.gain * e * np.array([delta, rate])


def normal_offset_derivatives(derivatives: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(LAGS + 1, 3): the derivatives 0..4 of the reference's offset -delta n (into the
    surface, against the outward normal n)."""
    return -np.outer(derivatives, normal)


__all__ = ["LAGS", "ORDER", "ForceAdmittance", "normal_offset_derivatives"]
