"""The locked law (39) with its closed-loop derivatives and its integral, compiled (numba)
on flat float64 arrays: one call per control tick.

The readable definitions are `locked.py`'s (`locked_force`, `saturate`, `integral_rate`,
`clamp_integral`); `tests/test_kernels.py` checks this kernel against them.
"""

import math

import numpy as np
from numba import njit

from drake_aerial.control.layouts import LOCKED, LOCKED_CONSTANTS
from drake_aerial.math.jet_kernels import rotate
from drake_aerial.math.so3_kernels import rotation_from_quaternion
from drake_aerial.model.geometry_kernels import com_state
from drake_aerial.model.layouts import ANGULAR_VELOCITY, QUATERNION, joint_count, split_state
from drake_aerial.planning.layouts import y2_blocks

_OPTIONS = {"cache": True, "nogil": True}
#: A body that compiled callers share: numba inlines it (its IR) in each, so that it is
#: not also compiled on its own (numba optimizes a callee's code for itself and again in
#: the module of each caller it is linked into). Called from Python, it compiles as any.
_INLINED = dict(_OPTIONS, inline="always")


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


@njit(**_INLINED)
def _force_coefficient(k, feedback, p_d_ddot, m, limit, a, series, F):
    """Coefficient k of the series of m (sat(a) + p_d_ddot), sat(a) = a / sqrt(1 + |a|^2 /
    limit^2) (locked.saturate), from row k of the feedback acceleration's derivatives and
    of p_d_ddot's (the rows 2.. of p_d's), the lower coefficients being in ``a`` (the
    feedback's coefficients), ``series`` (rows: 1 + |a|^2 / limit^2, its square root and
    the reciprocal of that) and ``F``: each coefficient of a series is a sum over the
    lower ones only, so that computing them one order at a time gives the same sums as
    the whole series at once (jet_kernels' cauchy_dot, square_root, reciprocal and scale,
    in their order)."""
    factorial = 2.0 if k == 2 else 1.0     # k! for k = 0..2
    for e in range(3):
        a[k, e] = feedback[e] if k == 0 else feedback[e] / factorial
    finite = math.isfinite(limit)
    if finite:
        total = 0.0                         # cauchy_dot(a, a)[k]
        for e in range(3):
            entry = 0.0
            for i in range(k + 1):
                entry += a[i, e] * a[k - i, e]
            total += entry
        series[0, k] = total / (limit * limit)
        if k == 0:
            series[0, 0] += 1.0
            series[1, 0] = math.sqrt(series[0, 0])
            series[2, 0] = 1.0 / series[1, 0]
        else:
            s = 0.0                         # square_root
            for i in range(1, k):
                s += series[1, i] * series[1, k - i]
            series[1, k] = (series[0, k] - s) / (2.0 * series[1, 0])
            s = 0.0                         # reciprocal
            for i in range(1, k + 1):
                s += series[1, i] * series[2, k - i]
            series[2, k] = -s * series[2, 0]
    for e in range(3):
        if finite:
            saturated = 0.0                 # scale(reciprocal, a)[k]
            for i in range(k + 1):
                saturated += series[2, i] * a[k - i, e]
        else:
            saturated = a[k, e]
        acceleration = p_d_ddot[e] if k == 0 else p_d_ddot[e] / factorial
        F[k, e] = m * (saturated + acceleration)


@njit(**_INLINED)
def _base_force_coefficient(k, R0l_d, F, gravity_force, z1, f_perp, along):
    """Coefficient k of f_perp and <f, z1> of `flatness_kernels.base_force` (eqs.
    (15)-(16): f = R0l^T (F_d - m g), f_perp = f - <f, z1> z1) from the coefficients 0..k
    of F_d and R0l,d (the same sums as base_force's at every count). Returns the margin
    |f_perp(0)| / |f(0)| at k = 0, 1.0 above; `_base_force_rows` then gives F0."""
    for r in range(3):                      # f = R0l^T (F_d - m g), cauchy_matvec_transposed
        total = 0.0
        for i in range(k + 1):
            j = k - i
            for s in range(3):
                h = F[j, s] - gravity_force[s] if j == 0 else F[j, s]
                total += R0l_d[i, s, r] * h
        f_perp[k, r] = total
    along[k] = f_perp[k, 0] * z1[0] + f_perp[k, 1] * z1[1] + f_perp[k, 2] * z1[2]
    margin = 1.0
    norm_f = 0.0
    if k == 0:
        norm_f = math.sqrt(f_perp[0, 0] ** 2 + f_perp[0, 1] ** 2 + f_perp[0, 2] ** 2)
    for r in range(3):
        f_perp[k, r] = f_perp[k, r] - along[k] * z1[r]
    if k == 0:
        perp = math.sqrt(f_perp[0, 0] ** 2 + f_perp[0, 1] ** 2 + f_perp[0, 2] ** 2)
        margin = perp / norm_f if norm_f > 0.0 else 0.0
    return margin


@njit(**_INLINED)
def _base_force_rows(k, along, f_perp, series, z1, z1_perp, F0_B):
    """Row k of F0_B = <f, z1> z1 + |f_perp| z1_perp once the margin is known to hold
    (square_root(cauchy_dot(f_perp, f_perp)), one order at a time)."""
    total = 0.0
    for e in range(3):
        entry = 0.0
        for i in range(k + 1):
            entry += f_perp[i, e] * f_perp[k - i, e]
        total += entry
    series[0, k] = total
    if k == 0:
        series[1, 0] = math.sqrt(series[0, 0])
    else:
        s = 0.0
        for i in range(1, k):
            s += series[1, i] * series[1, k - i]
        series[1, k] = (series[0, k] - s) / (2.0 * series[1, 0])
    for r in range(3):
        F0_B[k, r] = along[k] * z1[r] + series[1, k] * z1_perp[r]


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
    singular) F_d is zero. Each order's coefficients are computed once, on work arrays
    (`_force_coefficient`, `_base_force_coefficient`): the sums of the whole series'
    kernels (smooth saturation, base_force) at each count, in their order."""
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
    # Work arrays: the rows of the feedback acceleration's derivatives and of p_ddot and
    # p_dddot; a's coefficients; the saturation's series; f_perp; <f, z1>; |f_perp|'s
    # series; F0's coefficients 0 and 1; F_d's.
    feedback = np.empty((3, 3))
    a = np.empty((3, 3))
    series = np.empty((3, 3))
    f_perp = np.empty((2, 3))
    along = np.empty(2)
    norm_series = np.empty((2, 2))
    F0_B = np.empty((2, 3))
    F_d = np.empty((3, 3))
    for r in range(3):
        feedback[0, r] = -kp[r] * p_e[r] - kv[r] * p_e_dot[r] - ki[r] * integral[r]
    _force_coefficient(0, feedback[0], p_d[2], m, limit, a, series, F_d)
    margin = _base_force_coefficient(0, R0l_d, F_d, gravity_force, z1, f_perp, along)
    if margin < margin_min:
        return np.zeros((3, 3)), margin, z_dot
    _base_force_rows(0, along, f_perp, norm_series, z1, z1_perp, F0_B)
    p_ddot = np.empty(3)
    for r in range(3):          # R0 F0 / m + g, rotate's sums
        p_ddot[r] = (R_WB[r, 0] * F0_B[0, 0] + R_WB[r, 1] * F0_B[0, 1]
                     + R_WB[r, 2] * F0_B[0, 2]) / m + g_W[r]
    for r in range(3):
        feedback[1, r] = (-kp[r] * p_e_dot[r] - kv[r] * (p_ddot[r] - p_d[2, r])
                          - ki[r] * z_dot[r])
    _force_coefficient(1, feedback[1], p_d[3], m, limit, a, series, F_d)
    _base_force_coefficient(1, R0l_d, F_d, gravity_force, z1, f_perp, along)
    _base_force_rows(1, along, f_perp, norm_series, z1, z1_perp, F0_B)
    # d/dt (R0 F0) = R0 (w x F0 + F0_dot), w the base's body rate (cross's sums).
    w0, w1, w2 = w_WB_B[0], w_WB_B[1], w_WB_B[2]
    F0x, F0y, F0z = F0_B[0, 0], F0_B[0, 1], F0_B[0, 2]
    v0 = (w1 * F0z - w2 * F0y) + F0_B[1, 0]
    v1 = (w2 * F0x - w0 * F0z) + F0_B[1, 1]
    v2 = (w0 * F0y - w1 * F0x) + F0_B[1, 2]
    for r in range(3):
        p_dddot = (R_WB[r, 0] * v0 + R_WB[r, 1] * v1 + R_WB[r, 2] * v2) / m
        z_ddot = 0.0 if z_dot[r] == 0.0 else p_e_dot[r]
        feedback[2, r] = (-kp[r] * (p_ddot[r] - p_d[2, r]) - kv[r] * (p_dddot - p_d[3, r])
                          - ki[r] * z_ddot)
    _force_coefficient(2, feedback[2], p_d[4], m, limit, a, series, F_d)
    for r in range(3):
        F_d[2, r] *= 2.0    # the derivatives 0..2: 0! and 1! are 1
    return F_d, margin, z_dot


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
