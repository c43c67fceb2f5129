"""A known smooth motion of the base and the joints, in closed form, for the sensors' and
the estimator's tests: its plant state, its ideal IMU readings, its derivatives (by jets)
and a Drake source of all three; and the chi-square quantiles the tests' intervals use."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_aerial.math import jet
from drake_aerial.math.jet import Jet
from drake_aerial.math.so3 import exp_so3, quaternion_wxyz
from drake_aerial.model.plant import StateLayout
from drake_aerial.sensing.layouts import NOMINAL

GRAVITY = 9.81
SQRT2 = math.sqrt(2.0)
#: The paper's end-effector screw axis (Drake's frames), about which the base turns.
AXIS = np.array([0.0, -0.5, -1.0]) / math.hypot(0.5, 1.0)
#: The base nods about its x axis by NOD sin(NOD_RATE t) on top.
NOD, NOD_RATE = 0.3, 3.0
#: Joint j: r_j(t) = JOINT_MEAN[j] + JOINT_AMPLITUDE[j] sin(JOINT_RATE[j] t).
JOINT_MEAN = np.array([-0.5, 0.5])
JOINT_AMPLITUDE = np.array([0.4, 0.3])
JOINT_RATE = np.array([2.0, 3.0])
N = 2


class PaperLikeMotion:
    """The base on the paper's helix, p(t) = (1, 0, 0) + (2 cos(sqrt2 t) - 2,
    -2 sin(sqrt2 t), -t), turning at sqrt2 rad/s about the paper's screw axis and nodding,
    R(t) = exp(sqrt2 t hat(a)) exp(0.3 sin(3 t) hat(x)) (so the body rate turns: the IMU
    sees coning), and two joints on sinusoids."""

    def position(self, t):
        return np.array([2.0 * math.cos(SQRT2 * t) - 1.0, -2.0 * math.sin(SQRT2 * t), -t])

    def velocity(self, t):
        return np.array([-2.0 * SQRT2 * math.sin(SQRT2 * t),
                         -2.0 * SQRT2 * math.cos(SQRT2 * t), -1.0])

    def acceleration(self, t):
        return np.array([-4.0 * math.cos(SQRT2 * t), 4.0 * math.sin(SQRT2 * t), 0.0])

    def rotation(self, t):
        return exp_so3(SQRT2 * t * AXIS) @ exp_so3([NOD * math.sin(NOD_RATE * t), 0.0, 0.0])

    def w_WB_B(self, t):
        """w = sqrt2 exp(-beta hat(x)) a + beta_dot x, beta = 0.3 sin(3 t)."""
        beta = NOD * math.sin(NOD_RATE * t)
        beta_dot = NOD * NOD_RATE * math.cos(NOD_RATE * t)
        return SQRT2 * (exp_so3([-beta, 0.0, 0.0]) @ AXIS) + np.array([beta_dot, 0.0, 0.0])

    def specific_force_B(self, t):
        """R^T (p_ddot - g), g = (0, 0, -9.81)."""
        return self.rotation(t).T @ (self.acceleration(t) + np.array([0.0, 0.0, GRAVITY]))

    def joints(self, t):
        return (JOINT_MEAN + JOINT_AMPLITUDE * np.sin(JOINT_RATE * t),
                JOINT_AMPLITUDE * JOINT_RATE * np.cos(JOINT_RATE * t))

    def state(self, t) -> np.ndarray:
        """The plant state (StateLayout(2)) at t."""
        R = self.rotation(t)
        r, rdot = self.joints(t)
        return np.concatenate([quaternion_wxyz(R), self.position(t), r,
                               R @ self.w_WB_B(t), self.velocity(t), rdot])

    def nominal(self, t, bias=np.zeros(6)) -> np.ndarray:
        """The true NOMINAL state at t, with the IMU's true biases ``bias``."""
        return NOMINAL.pack(p_WB=self.position(t), v_WB_W=self.velocity(t),
                            quaternion_WB=quaternion_wxyz(self.rotation(t)),
                            gyro_bias=bias[:3], accel_bias=bias[3:])

    def jets(self, t, order: int):
        """Jets at t of p (order), R (order - 1), w_WB_B (order - 2) and the specific force
        (order - 2): exact time derivatives by Taylor-mode arithmetic."""
        time = Jet.from_derivatives([t, 1.0] + [0.0] * (order - 1))
        s, c = jet.sin_cos(SQRT2 * time)
        p = _stack([2.0 * c - 1.0, -2.0 * s, -1.0 * time])
        rotation_time = time.truncate(order - 1)
        nod = NOD * jet.sin_cos(NOD_RATE * rotation_time)[0]
        R = (jet.rotation_about_axis(AXIS, SQRT2 * rotation_time)
             @ jet.rotation_about_axis([1.0, 0.0, 0.0], nod))
        w = jet.vee(R.truncate(order - 2).T @ R.differentiate())
        a = p.differentiate().differentiate()
        force = R.truncate(order - 2).T @ (a + np.array([0.0, 0.0, GRAVITY]))
        return p, R, w, force


def _stack(components) -> Jet:
    return Jet(np.stack([component.c for component in components], axis=-1))


class MotionSource(LeafSystem):
    """The motion's plant state and ideal IMU readings at the context's time.

    .. pydrake_system::

        name: MotionSource
        output_ports:
        - plant_state
        - w_WB_B
        - specific_force_B
    """

    def __init__(self, motion: PaperLikeMotion | None = None):
        super().__init__()
        self.motion = motion or PaperLikeMotion()
        time = {self.time_ticket()}
        self.DeclareVectorOutputPort("plant_state", StateLayout(N).size, self._state,
                                     prerequisites_of_calc=time)
        self.DeclareVectorOutputPort("w_WB_B", 3, self._rate, prerequisites_of_calc=time)
        self.DeclareVectorOutputPort("specific_force_B", 3, self._force,
                                     prerequisites_of_calc=time)

    def _state(self, context, output: BasicVector):
        output.SetFromVector(self.motion.state(context.get_time()))

    def _rate(self, context, output: BasicVector):
        output.SetFromVector(self.motion.w_WB_B(context.get_time()))

    def _force(self, context, output: BasicVector):
        output.SetFromVector(self.motion.specific_force_B(context.get_time()))


# ----- chi-square quantiles (no scipy here) ---------------------------------------------
def _lower_regularized_gamma(a: float, x: float) -> float:
    """P(a, x), by its series below a + 1 and Lentz's continued fraction of Q above."""
    if x <= 0.0:
        return 0.0
    log_prefix = a * math.log(x) - x - math.lgamma(a)
    if x < a + 1.0:
        term = total = 1.0 / a
        k = a
        while abs(term) > 1e-17 * abs(total):
            k += 1.0
            term *= x / k
            total += term
        return total * math.exp(log_prefix)
    tiny = 1e-300
    b = x + 1.0 - a
    c, d = 1.0 / tiny, 1.0 / b
    h = d
    for i in range(1, 100000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    return 1.0 - math.exp(log_prefix) * h


def chi2_cdf(x: float, dof: float) -> float:
    return _lower_regularized_gamma(0.5 * dof, 0.5 * x)


def chi2_quantile(p: float, dof: float) -> float:
    """The p-quantile of chi-square(dof), by bisection on the CDF."""
    low, high = 0.0, max(1.0, dof)
    while chi2_cdf(high, dof) < p:
        high *= 2.0
    for _ in range(200):
        middle = 0.5 * (low + high)
        if chi2_cdf(middle, dof) < p:
            low = middle
        else:
            high = middle
    return 0.5 * (low + high)


def chi2_interval(dof: float, level: float = 0.95) -> tuple[float, float]:
    """The central ``level`` interval of chi-square(dof)."""
    tail = 0.5 * (1.0 - level)
    return chi2_quantile(tail, dof), chi2_quantile(1.0 - tail, dof)


def binomial_interval(count: int, p: float, level: float = 0.95) -> tuple[int, int]:
    """The central ``level`` interval [lo, hi] of Binomial(count, p): P(X < lo) <= tail and
    P(X > hi) <= tail."""
    tail = 0.5 * (1.0 - level)
    log_p, log_q = math.log(p), math.log1p(-p)
    pmf = [math.exp(math.lgamma(count + 1) - math.lgamma(k + 1) - math.lgamma(count - k + 1)
                    + k * log_p + (count - k) * log_q) for k in range(count + 1)]
    cdf = np.cumsum(pmf)
    lo = int(np.searchsorted(cdf, tail, side="right"))
    hi = int(np.searchsorted(cdf, 1.0 - tail, side="left"))
    return lo, hi


__all__ = ["PaperLikeMotion", "MotionSource", "chi2_interval", "chi2_quantile",
           "binomial_interval"]
