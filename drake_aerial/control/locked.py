"""The locked (COM translation) controller, eq. (39), with the exact time derivatives of
F_d along the closed loop that the shape controller needs for omega_0,d and its rate.

Along the closed loop the COM obeys m p_ddot = R0 F0 + m g (eq. 3) with F0 the commanded
force of eq. (16); so p_ddot and p_dddot follow from the state, F_d and F_d_dot, and the
derivatives of F_d need no numerical differentiation.

These are the definitions; `locked_kernel` compiles the law for the control tick.
"""

from __future__ import annotations

import numpy as np

from drake_aerial.control.config import ControllerConfig
from drake_aerial.math.jet import Jet, dot, hat, sqrt
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.planning.flatness import base_force


def integral_rate(integral, p_e, ki, limit, zone=np.inf) -> np.ndarray:
    """d/dt of the COM-error integral: p_e, except outside the zone |p_e| < zone or where
    the anti-windup clamp holds it."""
    held = ((np.abs(ki * integral) >= limit) & (np.sign(integral) == np.sign(p_e))
            | (np.abs(p_e) >= zone))
    return np.where(held, 0.0, p_e)


def clamp_integral(integral, ki, limit) -> np.ndarray:
    bound = np.where(ki > 0, limit / np.where(ki > 0, ki, 1.0), 0.0)
    return np.clip(integral, -bound, bound)


def saturate(a: Jet, limit: float) -> Jet:
    """The smooth saturation a / sqrt(1 + |a|^2 / limit^2) of a vector jet (|.| < limit)."""
    if not np.isfinite(limit):
        return a
    return a * (1.0 / sqrt(1.0 + dot(a, a) / (limit * limit)))


def feedback_acceleration(config: ControllerConfig, e, e_dot, z) -> np.ndarray:
    """-k_p e - k_v e_dot - k_i z: the feedback of eq. (39) (with the integral's term),
    read from the config's gains. At e = p_e it is the law's acceleration; its time
    derivatives along the closed loop are the same form of the error's derivatives."""
    kp, kv = np.asarray(config.kp, float), np.asarray(config.kv, float)
    return -kp * e - kv * e_dot - np.asarray(config.ki, float) * z


def locked_force(parameters: AerialManipulatorParameters, config: ControllerConfig, *,
                 m: float, p: np.ndarray, p_dot: np.ndarray, R_WB: np.ndarray,
                 w_WB_B: np.ndarray, p_d: np.ndarray, R0l_d: Jet,
                 integral=(0.0, 0.0, 0.0), time=None) -> Jet:
    """F_d of eq. (39) with its first and second time derivatives (a jet of order 2),
    with ``config``'s gains, integral and saturation (ControllerConfig).

    ``p_d`` holds p_d and its derivatives 0..4 (5 x 3); ``R0l_d`` is a jet of order >= 1.
    With ``config.ki`` > 0, -ki (integral of p_e) joins the feedback; with a finite
    ``config.acceleration_limit`` the feedback acceleration is smoothly saturated.
    The derivatives are built order by order: each needs the COM acceleration along the
    closed loop, m p_ddot = R0 F0 + m g, and F0 (eq. 16) needs F_d of the order below.
    """
    ki = np.asarray(config.ki, float)
    integral = np.asarray(integral, float)
    p_e, p_e_dot = p - p_d[0], p_dot - p_d[1]
    z_dot = integral_rate(integral, p_e, ki, config.integral_limit, config.integral_zone)
    z_ddot = np.where(z_dot == 0.0, 0.0, p_e_dot)
    g_W = np.array([0.0, 0.0, -parameters.gravity])
    feedback = [feedback_acceleration(config, p_e, p_e_dot, integral)]

    def force(order: int) -> Jet:
        a = saturate(Jet.from_derivatives(feedback), config.acceleration_limit)
        return m * (a + Jet.from_derivatives(p_d[2:3 + order]))

    def commanded_F0_B(order: int) -> Jet:   # eq. (16) for F_d of this order
        return base_force(parameters, R0l_d.truncate(order), force(order), time=time).F0_B

    F0 = commanded_F0_B(0)
    p_ddot = R_WB @ F0.value / m + g_W
    feedback.append(feedback_acceleration(config, p_e_dot, p_ddot - p_d[2], z_dot))
    F0 = commanded_F0_B(1)
    p_dddot = R_WB @ (hat(w_WB_B) @ F0.value + F0.derivative_value(1)) / m
    feedback.append(feedback_acceleration(config, p_ddot - p_d[2], p_dddot - p_d[3],
                                          z_ddot))
    return force(2)
