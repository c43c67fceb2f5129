"""The locked law (39) with its closed-loop derivatives and its integral, compiled (numba)
on flat float64 arrays: one call per control tick.

The readable definitions are `locked.py`'s (`locked_force`, `saturate`, `integral_rate`,
`clamp_integral`); `tests/test_kernels.py` checks this kernel against them.
"""

import math

import numpy as np
from numba import njit

from drake_aerial.control.layouts import LOCKED, LOCKED_CONSTANTS
from drake_aerial.math.jet_kernels import (
    cauchy_dot, cross, reciprocal, rotate, scale, square_root)
from drake_aerial.math.so3_kernels import rotation_from_quaternion
from drake_aerial.model.geometry_kernels import com_state
from drake_aerial.model.layouts import ANGULAR_VELOCITY, QUATERNION, joint_count, split_state
from drake_aerial.planning.flatness_kernels import base_force
from drake_aerial.planning.layouts import y2_blocks

_OPTIONS = {"cache": True, "nogil": True}
#: A body that compiled callers share: numba inlines it (its IR) in each, so that it is
#: not also compiled on its own (numba optimizes a callee's code for itself and again in
#: the module of each caller it is linked into). Called from Python, it compiles as any.
_INLINED = dict(_OPTIONS, inline="always")


@njit(**_OPTIONS)
def smooth_saturation(a, limit):
    """a / sqrt(1 + |a|^2 / limit^2) for a vector jet a (K, N), on series (locked.saturate)."""
    d = cauchy_dot(a, a)
    limit_squared = limit * limit
    for k in range(d.shape[0]):
        d[k] = d[k] / limit_squared
    d[0] += 1.0
    return scale(reciprocal(square_root(d)), a)


@njit(**_OPTIONS)
def integral_rate(integral, p_e, ki, limit, zone):
    """d/dt of the COM-error integral (locked.integral_rate): p_e, except outside the zone
    or where the anti-windup clamp holds it."""
    rate = np.zeros(3)
    for r in range(3):
        sign_z = (integral[r] > 0.0) - (integral[r] < 0.0)
        sign_e = (p_e[r] > 0.0) - (p_e[r] < 0.0)
        held = ((abs(ki[r] * integral[r]) >= limit and sign_z == sign_e)
                or abs(p_e[r]) >= zone)
        rate[r] = 0.0 if held else p_e[r]
    return rate


@njit(**_OPTIONS)
def clamp_integral(integral, ki, limit):
    """The integral clipped to |ki z| <= limit (zero where ki = 0; locked.clamp_integral)."""
    out = np.zeros(3)
    for r in range(3):
        bound = limit / ki[r] if ki[r] > 0.0 else 0.0
        out[r] = min(max(integral[r], -bound), bound)
    return out


@njit(**_OPTIONS)
def _mass_times_acceleration(m, feedback, p_d_ddot, limit):
    """The series of m (sat(a) + p_d_ddot) from the derivatives 0..count-1 of the
    feedback acceleration a and of p_d_ddot (the rows 2..count + 1 of p_d's derivatives).
    The count is the rows' (a literal count argument would compile one copy per value).
    The sums of `to_coefficients` without its copies."""
    count = feedback.shape[0]
    a = np.empty((count, 3))
    factorial = 1.0
    for k in range(count):
        if k > 0:
            factorial *= k
        for e in range(3):
            a[k, e] = feedback[k, e] if k == 0 else feedback[k, e] / factorial
    if math.isfinite(limit):
        a = smooth_saturation(a, limit)
    out = np.empty((count, 3))
    factorial = 1.0
    for k in range(count):
        if k > 0:
            factorial *= k
        for e in range(3):
            acceleration = p_d_ddot[k, e] if k == 0 else p_d_ddot[k, e] / factorial
            out[k, e] = m * (a[k, e] + acceleration)
    return out


@njit(**_OPTIONS)
def locked_force(constants, p, p_dot, p_d, R0l_d, R_WB, w_WB_B, integral):
    """Eq. (39), F_d = m (sat(-k_p p_e - k_v p_e_dot - k_i z) + p_d_ddot), with its first
    two derivatives along the closed loop, order by order: the COM acceleration
    m p_ddot = R0 F0 + m g needs F0 (eq. 16, `base_force`) of F_d one order lower.

    ``constants`` are `locked_constants`' (control.layouts.LOCKED_CONSTANTS: the gains,
    the model's mass m, weight m g (eq. 15) and gravity vector g, ...). p_d holds the
    derivatives 0..4 of p_d (5, 3), R0l_d the series of R0l,d (>= 2, 3, 3). Returns (the
    derivatives 0..2 of F_d (3, 3), the smaller of the two base-force margins, the
    integral's rate z_dot); when a margin is below the constants' margin_min (Theorem 1
    singular) F_d is zero."""
    c = constants
    m, limit = c[LOCKED.m], c[LOCKED.acceleration_limit]
    kp, kv = c[LOCKED.kp: LOCKED.kp + 3], c[LOCKED.kv: LOCKED.kv + 3]
    ki = c[LOCKED.ki: LOCKED.ki + 3]
    z1, z1_perp = c[LOCKED.z1: LOCKED.z1 + 3], c[LOCKED.z1_perp: LOCKED.z1_perp + 3]
    gravity_force = c[LOCKED.gravity_force: LOCKED.gravity_force + 3]
    g_W, margin_min = c[LOCKED.g_W: LOCKED.g_W + 3], c[LOCKED.margin_min]
    p_e = p - p_d[0]
    p_e_dot = p_dot - p_d[1]
    z_dot = integral_rate(integral, p_e, ki, c[LOCKED.integral_limit],
                          c[LOCKED.integral_zone])
    feedback = np.zeros((3, 3))   # derivatives 0..2 of the feedback acceleration
    for r in range(3):
        feedback[0, r] = -kp[r] * p_e[r] - kv[r] * p_e_dot[r] - ki[r] * integral[r]
    F = _mass_times_acceleration(m, feedback[:1], p_d[2:3], limit)
    result = base_force(R0l_d[:1], F, z1, z1_perp, gravity_force, margin_min)
    F0_B, margin = result[3], result[4]
    if margin < margin_min:
        return np.zeros((3, 3)), margin, z_dot
    p_ddot = rotate(R_WB, F0_B[0]) / m + g_W
    for r in range(3):
        feedback[1, r] = (-kp[r] * p_e_dot[r] - kv[r] * (p_ddot[r] - p_d[2, r])
                          - ki[r] * z_dot[r])
    F = _mass_times_acceleration(m, feedback[:2], p_d[2:4], limit)
    result = base_force(R0l_d[:2], F, z1, z1_perp, gravity_force, margin_min)
    F0_B, margin1 = result[3], result[4]
    if margin1 < margin_min:
        return np.zeros((3, 3)), margin1, z_dot
    # d/dt (R0 F0) = R0 (w x F0 + F0_dot), w the base's body rate.
    F0, F0_dot = F0_B[0], F0_B[1]
    spin = cross(w_WB_B, F0)
    p_dddot = rotate(R_WB, spin + F0_dot) / m
    for r in range(3):
        z_ddot = 0.0 if z_dot[r] == 0.0 else p_e_dot[r]
        feedback[2, r] = (-kp[r] * (p_ddot[r] - p_d[2, r]) - kv[r] * (p_dddot[r] - p_d[3, r])
                          - ki[r] * z_ddot)
    F_d = _mass_times_acceleration(m, feedback[:3], p_d[2:5], limit)
    for r in range(3):
        F_d[2, r] *= 2.0    # the derivatives 0..2: 0! and 1! are 1
    return F_d, min(margin, margin1), z_dot


def locked_constants(config, parameters, m: float, margin_min: float) -> np.ndarray:
    """The constants of `locked_tick` as one float64 array
    (`control.layouts.LOCKED_CONSTANTS`): the blocks named as ControllerConfig fields
    from ``config``, the model's from ``parameters`` (z1, z1_perp, the weight
    m_total g, gravity) and the controller model's mass ``m``."""
    return LOCKED_CONSTANTS.pack_from(
        config, m=m, z1=parameters.z1, z1_perp=parameters.z1_perp,
        gravity_force=[0.0, 0.0, -parameters.total_mass * parameters.gravity],
        g_W=[0.0, 0.0, -parameters.gravity], margin_min=margin_min)


@njit(**_OPTIONS)
def locked_tick(x, y2, integral, constants, geometry):
    """`locked_force` at the plant state x = (q, v) of an n-joint arm, with the
    FlatnessInverse's y2 derivatives (its port's layout) and the integral; ``constants``
    are `locked_constants`', ``geometry`` the model's `geometry_constants` (for the
    COM). Returns (F_d derivatives (3, 3), margin, z_dot) as `locked_force`."""
    p, p_dot = com_state(x, geometry)
    p_d, R0l_t, _ = y2_blocks(y2, joint_count(x.shape[0]))
    return locked_tick_at(x, p, p_dot, p_d, R0l_t, integral, constants)


@njit(**_INLINED)
def locked_tick_at(x, p, p_dot, p_d, R0l_t, integral, constants):
    """`locked_tick` with the COM p and its velocity p_dot at x (`com_state`) and y2's
    blocks p_d and R0l (`y2_blocks`) given: one COM for the law and its integral."""
    v = split_state(x)[1]
    R_WB = rotation_from_quaternion(x[QUATERNION: QUATERNION + 4])
    w_WB_B = rotate(R_WB.T.copy(), v[ANGULAR_VELOCITY: ANGULAR_VELOCITY + 3].copy())
    # The series of R0l,d to order 1: its coefficients are the derivatives 0 and 1.
    R0l_d = R0l_t[:2].copy().reshape(2, 3, 3)
    return locked_force(constants, p, p_dot, p_d, R0l_d, R_WB, w_WB_B, integral)


@njit(**_OPTIONS)
def integral_step(x, y2, integral, constants, geometry, period):
    """(the integral's rate, the integral one control period on, clamped) at the state x:
    the integral of the locked law (locked.integral_rate, clamp_integral)."""
    p, _ = com_state(x, geometry)
    p_e = p - y2_blocks(y2, joint_count(x.shape[0]))[0][0]
    return integral_step_at(p_e, integral, constants, period)


@njit(**_INLINED)
def integral_step_at(p_e, integral, constants, period):
    """`integral_step` with the COM error p_e = p - p_d given."""
    c = constants
    ki, limit = c[LOCKED.ki: LOCKED.ki + 3], c[LOCKED.integral_limit]
    rate = integral_rate(integral, p_e, ki, limit, c[LOCKED.integral_zone])
    return rate, clamp_integral(integral + period * rate, ki, limit)
