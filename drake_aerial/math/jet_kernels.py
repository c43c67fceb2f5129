"""Compiled inner loops of the jet arithmetic (numba), on raw Taylor coefficients.

A control tick runs a few hundred jet operations on arrays of 5 x 3 x 3 numbers or
fewer, where numpy's per-call overhead (einsum, gathers, broadcasting) is many times the
arithmetic. These kernels do the same sums in compiled loops. Each takes coefficient
arrays c[k] = x^(k) / k! (leading order axis) and returns a new array; `jet.py` keeps the
semantics, the shapes and the checks. The sums are the textbook recurrences; they agree
with numpy's (whose summation order differs) to rounding.
"""

import math

import numpy as np
from numba import njit

_OPTIONS = {"cache": True, "nogil": True}


@njit(**_OPTIONS)
def cauchy_matmul(a, b):
    """out[k] = sum_{i <= k} a[i] @ b[k - i] for a (K, m, p) and b (K, p, q)."""
    count = min(a.shape[0], b.shape[0])
    m, p, q = a.shape[1], a.shape[2], b.shape[2]
    out = np.zeros((count, m, q))
    for k in range(count):
        for i in range(k + 1):
            j = k - i
            for r in range(m):
                for s in range(p):
                    x = a[i, r, s]
                    for t in range(q):
                        out[k, r, t] += x * b[j, s, t]
    return out


@njit(**_OPTIONS)
def cauchy_multiply(a, b):
    """out[k] = sum_{i <= k} a[i] * b[k - i], elementwise, for b (K, N) and a (K, N), or
    a (K, 1): a scalar jet scaling every entry of b."""
    count = min(a.shape[0], b.shape[0])
    size = b.shape[1]
    stride = 1 if a.shape[1] == size else 0
    out = np.zeros((count, size))
    for k in range(count):
        for i in range(k + 1):
            j = k - i
            for e in range(size):
                out[k, e] += a[i, e * stride] * b[j, e]
    return out


@njit(**_OPTIONS)
def _scale(a, b):
    """The scalar jet a (K,) times b (K, N), as series."""
    return cauchy_multiply(a.reshape(a.shape[0], 1), b)


@njit(**_OPTIONS)
def reciprocal(a):
    """1 / x for a scalar jet (K,): q_k = -(sum_{i=1..k} a_i q_{k-i}) / a_0."""
    count = a.shape[0]
    q = np.zeros(count)
    q[0] = 1.0 / a[0]
    for k in range(1, count):
        s = 0.0
        for i in range(1, k + 1):
            s += a[i] * q[k - i]
        q[k] = -s * q[0]
    return q


@njit(**_OPTIONS)
def square_root(a):
    """sqrt(x) for a scalar jet (K,) with a_0 > 0:
    2 r_0 r_k = a_k - sum_{i=1..k-1} r_i r_{k-i}."""
    count = a.shape[0]
    r = np.zeros(count)
    r[0] = math.sqrt(a[0])
    for k in range(1, count):
        s = 0.0
        for i in range(1, k):
            s += r[i] * r[k - i]
        r[k] = (a[k] - s) / (2.0 * r[0])
    return r


@njit(**_OPTIONS)
def sine_cosine(u):
    """(sin x, cos x) of a scalar jet (K,) by the recurrences
    k s_k = sum_j j u_j c_{k-j} and k c_k = -sum_j j u_j s_{k-j}."""
    count = u.shape[0]
    s = np.zeros(count)
    c = np.zeros(count)
    s[0] = math.sin(u[0])
    c[0] = math.cos(u[0])
    for k in range(1, count):
        ss = 0.0
        cc = 0.0
        for j in range(1, k + 1):
            ss += j * u[j] * c[k - j]
            cc += j * u[j] * s[k - j]
        s[k] = ss / k
        c[k] = -cc / k
    return s, c


@njit(**_OPTIONS)
def cauchy_cross(a, b):
    """out[k] = sum_{i <= k} a[i] x b[k - i] for 3-vector jets a and b (K, 3)."""
    count = min(a.shape[0], b.shape[0])
    out = np.zeros((count, 3))
    for k in range(count):
        for i in range(k + 1):
            j = k - i
            out[k, 0] += a[i, 1] * b[j, 2] - a[i, 2] * b[j, 1]
            out[k, 1] += a[i, 2] * b[j, 0] - a[i, 0] * b[j, 2]
            out[k, 2] += a[i, 0] * b[j, 1] - a[i, 1] * b[j, 0]
    return out


@njit(**_OPTIONS)
def atan2_series(y, x, theta0):
    """atan2(y, x) of scalar jets (K,) with value theta0: the integral of
    (x y' - y x') / (x^2 + y^2), each product and the division as series."""
    count = min(x.shape[0], y.shape[0])
    out = np.zeros(count)
    out[0] = theta0
    if count == 1:
        return out
    # Series of x y' - y x' and of x^2 + y^2, to order count - 2 (the rate's order).
    n = count - 1
    num = np.zeros(n)
    den = np.zeros(n)
    for k in range(n):
        for i in range(k + 1):
            j = k - i
            num[k] += x[i] * (j + 1) * y[j + 1] - y[i] * (j + 1) * x[j + 1]
            den[k] += x[i] * x[j] + y[i] * y[j]
    rate = np.zeros(n)
    for k in range(n):
        s = num[k]
        for i in range(1, k + 1):
            s -= den[i] * rate[k - i]
        rate[k] = s / den[0]
    for k in range(1, count):
        out[k] = rate[k - 1] / k
    return out


@njit(**_OPTIONS)
def rotation_about_axis(axis, angle):
    """exp(angle hat(axis)) for a unit axis (3,) and a scalar angle jet (K,):
    I + sin(angle) K + (1 - cos(angle)) K^2 with the sine and cosine as series."""
    s, c = sine_cosine(angle)
    K = np.zeros((3, 3))
    K[0, 1], K[0, 2] = -axis[2], axis[1]
    K[1, 0], K[1, 2] = axis[2], -axis[0]
    K[2, 0], K[2, 1] = -axis[1], axis[0]
    K2 = np.zeros((3, 3))  # K K (numba's @ would need scipy's BLAS)
    for r in range(3):
        for t in range(3):
            for m in range(3):
                K2[r, t] += K[r, m] * K[m, t]
    count = angle.shape[0]
    out = np.zeros((count, 3, 3))
    for k in range(count):
        for r in range(3):
            for t in range(3):
                out[k, r, t] = s[k] * K[r, t] - c[k] * K2[r, t]
    for r in range(3):
        out[0, r, r] += 1.0
        for t in range(3):
            out[0, r, t] += K2[r, t]
    return out


@njit(**_OPTIONS)
def cauchy_dot(a, b):
    """out[k] = sum_{i <= k} <a[i], b[k - i]> for vector jets a and b (K, N)."""
    return cauchy_multiply(a, b).sum(axis=1)


@njit(**_OPTIONS)
def _transpose(a):
    """The transpose of every coefficient of a matrix jet (K, m, p)."""
    return np.transpose(a, (0, 2, 1))


# ----- composite maps of the control tick (each one call instead of ~10 jet operations) --
@njit(**_OPTIONS)
def base_force(R0l, F_d, z1, z1_perp, gravity_force, margin_min):
    """Eqs. (15)-(16) on series: f = R0l^T (F_d - m g), <F0, z1> = <f, z1>, f_perp = f -
    <f, z1> z1, <F0, z1_perp> = |f_perp| and F0 = <F0, z1> z1 + |f_perp| z1_perp.

    Returns (f_perp, F0_z1, F0_z1perp, F0_B, margin) with margin = |f_perp(0)| / |f(0)|;
    when margin < margin_min (Theorem 1 singular) the last three series are zero."""
    count = min(R0l.shape[0], F_d.shape[0])
    h = F_d[:count].copy()
    for r in range(3):
        h[0, r] -= gravity_force[r]
    f = cauchy_matmul(_transpose(R0l[:count]), h.reshape(count, 3, 1)).reshape(count, 3)
    along = np.zeros(count)
    f_perp = np.zeros((count, 3))
    for k in range(count):
        along[k] = f[k, 0] * z1[0] + f[k, 1] * z1[1] + f[k, 2] * z1[2]
        for r in range(3):
            f_perp[k, r] = f[k, r] - along[k] * z1[r]
    norm_f = math.sqrt(f[0, 0] ** 2 + f[0, 1] ** 2 + f[0, 2] ** 2)
    perp = math.sqrt(f_perp[0, 0] ** 2 + f_perp[0, 1] ** 2 + f_perp[0, 2] ** 2)
    margin = perp / norm_f if norm_f > 0.0 else 0.0
    F0_z1perp = np.zeros(count)
    F0_B = np.zeros((count, 3))
    if margin < margin_min:
        return f_perp, along, F0_z1perp, F0_B, margin
    F0_z1perp = square_root(cauchy_dot(f_perp, f_perp))
    for k in range(count):
        for r in range(3):
            F0_B[k, r] = along[k] * z1[r] + F0_z1perp[k] * z1_perp[r]
    return f_perp, along, F0_z1perp, F0_B, margin


@njit(**_OPTIONS)
def smooth_saturation(a, limit):
    """a / sqrt(1 + |a|^2 / limit^2) for a vector jet a (K, N), on series."""
    d = cauchy_dot(a, a) / (limit * limit)
    d[0] += 1.0
    return _scale(reciprocal(square_root(d)), a)


@njit(**_OPTIONS)
def lemma1_parts(R, z, x, y, margin_min):
    """Lemma 1 (eqs. (6)-(7)) on series: R_l = I + W + W^2 / (1 + z^T R z) with
    W = hat(z x R z), R_p = R_l^T R; returns (R_l, <y, R_p x>, <x, R_p x>, 1 + z^T R z
    at the value), x, y a fixed orthonormal pair perpendicular to z. When the margin is
    below margin_min (R z = -z, singular) the series are zero."""
    count = R.shape[0]
    Rz = np.zeros((count, 3))
    for k in range(count):
        for r in range(3):
            Rz[k, r] = R[k, r, 0] * z[0] + R[k, r, 1] * z[1] + R[k, r, 2] * z[2]
    denominator = np.zeros(count)
    for k in range(count):
        denominator[k] = z[0] * Rz[k, 0] + z[1] * Rz[k, 1] + z[2] * Rz[k, 2]
    denominator[0] += 1.0
    margin = denominator[0]
    R_l = np.zeros((count, 3, 3))
    sin_theta = np.zeros(count)
    cos_theta = np.zeros(count)
    if margin < margin_min:
        return R_l, sin_theta, cos_theta, margin
    W = np.zeros((count, 3, 3))
    for k in range(count):
        c0 = z[1] * Rz[k, 2] - z[2] * Rz[k, 1]
        c1 = z[2] * Rz[k, 0] - z[0] * Rz[k, 2]
        c2 = z[0] * Rz[k, 1] - z[1] * Rz[k, 0]
        W[k, 0, 1], W[k, 0, 2] = -c2, c1
        W[k, 1, 0], W[k, 1, 2] = c2, -c0
        W[k, 2, 0], W[k, 2, 1] = -c1, c0
    WW = cauchy_matmul(W, W)
    quotient = _scale(reciprocal(denominator), WW.reshape(count, 9)).reshape(count, 3, 3)
    for k in range(count):
        for r in range(3):
            for t in range(3):
                R_l[k, r, t] = W[k, r, t] + quotient[k, r, t]
    for r in range(3):
        R_l[0, r, r] += 1.0
    R_p = cauchy_matmul(_transpose(R_l), R)
    for k in range(count):
        for r in range(3):
            v = R_p[k, r, 0] * x[0] + R_p[k, r, 1] * x[1] + R_p[k, r, 2] * x[2]
            sin_theta[k] += y[r] * v
            cos_theta[k] += x[r] * v
    return R_l, sin_theta, cos_theta, margin


@njit(**_OPTIONS)
def _rotate(R, x):
    """R x for a 3 x 3 matrix and a 3-vector (numba's @ would need scipy's BLAS)."""
    out = np.zeros(3)
    for r in range(3):
        out[r] = R[r, 0] * x[0] + R[r, 1] * x[1] + R[r, 2] * x[2]
    return out


@njit(**_OPTIONS)
def _mass_times_acceleration(m, feedback, count, p_d, limit):
    """The series of m (sat(a) + p_d_ddot) from the derivatives 0..count-1 of the
    feedback acceleration a and of p_d_ddot (rows 2.. of p_d)."""
    a = np.zeros((count, 3))
    factorial = 1.0
    for k in range(count):
        if k > 0:
            factorial *= k
        for r in range(3):
            a[k, r] = feedback[k, r] / factorial
    if math.isfinite(limit):
        a = smooth_saturation(a, limit)
    out = np.zeros((count, 3))
    factorial = 1.0
    for k in range(count):
        if k > 0:
            factorial *= k
        for r in range(3):
            out[k, r] = m * (a[k, r] + p_d[2 + k, r] / factorial)
    return out


@njit(**_OPTIONS)
def locked_force(m, kp, kv, ki, p_e, p_e_dot, integral, z_dot, z_ddot, p_d, R0l_d, R_WB,
                 w_WB_B, acceleration_limit, z1, z1_perp, gravity_force, g_W, margin_min):
    """Eq. (39), F_d = m (sat(-k_p p_e - k_v p_e_dot - k_i z) + p_d_ddot), with its first
    two derivatives along the closed loop, order by order: the COM acceleration
    m p_ddot = R0 F0 + m g needs F0 (eq. 16, `base_force`) of F_d one order lower.

    Returns (the series of F_d to order 2, the smaller of the two base-force margins);
    when a margin is below margin_min (Theorem 1 singular) the series is zero.
    gravity_force is the model's weight vector (for eq. 15), g_W the gravity vector."""
    feedback = np.zeros((3, 3))   # derivatives 0..2 of the feedback acceleration
    for r in range(3):
        feedback[0, r] = -kp[r] * p_e[r] - kv[r] * p_e_dot[r] - ki[r] * integral[r]
    F = _mass_times_acceleration(m, feedback, 1, p_d, acceleration_limit)
    result = base_force(R0l_d[:1], F, z1, z1_perp, gravity_force, margin_min)
    F0_B, margin = result[3], result[4]
    if margin < margin_min:
        return np.zeros((3, 3)), margin
    p_ddot = _rotate(R_WB, F0_B[0]) / m + g_W
    for r in range(3):
        feedback[1, r] = (-kp[r] * p_e_dot[r] - kv[r] * (p_ddot[r] - p_d[2, r])
                          - ki[r] * z_dot[r])
    F = _mass_times_acceleration(m, feedback, 2, p_d, acceleration_limit)
    result = base_force(R0l_d[:2], F, z1, z1_perp, gravity_force, margin_min)
    F0_B, margin1 = result[3], result[4]
    if margin1 < margin_min:
        return np.zeros((3, 3)), margin1
    # d/dt (R0 F0) = R0 (w x F0 + F0_dot), w the base's body rate.
    F0, F0_dot = F0_B[0], F0_B[1]
    spin = np.array([w_WB_B[1] * F0[2] - w_WB_B[2] * F0[1],
                     w_WB_B[2] * F0[0] - w_WB_B[0] * F0[2],
                     w_WB_B[0] * F0[1] - w_WB_B[1] * F0[0]])
    p_dddot = _rotate(R_WB, spin + F0_dot) / m
    for r in range(3):
        feedback[2, r] = (-kp[r] * (p_ddot[r] - p_d[2, r]) - kv[r] * (p_dddot[r] - p_d[3, r])
                          - ki[r] * z_ddot[r])
    F_d = _mass_times_acceleration(m, feedback, 3, p_d, acceleration_limit)
    return F_d, min(margin, margin1)


@njit(**_OPTIONS)
def arm_geometry(r_rest, axes, lengths, masses, total_mass):
    """Eq. (12) and the positions behind eq. (13) on series: Q_i = Q_{i-1} exp(r_i
    hat(axis_i)) (link i relative to link 1), the end effector and the system COM from
    joint 1, for joint angles r2..rn as series r_rest (K, n - 1) and n links (axes (n, 3),
    lengths, masses). Returns (Q (n, K, 3, 3), p_ee (K, 3), p_com (K, 3))."""
    count = r_rest.shape[0]
    n = axes.shape[0]
    Q = np.zeros((n, count, 3, 3))
    for r in range(3):
        Q[0, 0, r, r] = 1.0
    joint = np.zeros((count, 3))
    weighted = np.zeros((count, 3))
    for i in range(n):
        if i > 0:
            Q[i] = cauchy_matmul(Q[i - 1], rotation_about_axis(axes[i], r_rest[:, i - 1]))
        for k in range(count):
            for r in range(3):
                # Q_i [L/2, 0, 0] is the link's COM and Q_i [L, 0, 0] its tip, from its joint.
                weighted[k, r] += masses[i] * (joint[k, r] + 0.5 * lengths[i] * Q[i, k, r, 0])
        for k in range(count):
            for r in range(3):
                joint[k, r] += lengths[i] * Q[i, k, r, 0]
    return Q, joint, weighted / total_mass


@njit(**_OPTIONS)
def base_attitude(R0l, f_perp, z1, z1_perp, phi0):
    """Eqs. (17)-(18) on series: phi = atan2(<z1, z1_perp x f_perp>, <z1_perp, f_perp>)
    with value phi0 (its branch), R0 = R0l exp(phi hat(z1)) and the body rate
    omega0 = vee(R0^T R0_dot). Returns (R0, phi, omega0), omega0 one order lower."""
    count = min(R0l.shape[0], f_perp.shape[0])
    # <z1, z1_perp x f> = <f, z1 x z1_perp>
    normal = np.array([z1[1] * z1_perp[2] - z1[2] * z1_perp[1],
                       z1[2] * z1_perp[0] - z1[0] * z1_perp[2],
                       z1[0] * z1_perp[1] - z1[1] * z1_perp[0]])
    sine = np.zeros(count)
    cosine = np.zeros(count)
    for k in range(count):
        for r in range(3):
            sine[k] += f_perp[k, r] * normal[r]
            cosine[k] += f_perp[k, r] * z1_perp[r]
    phi = atan2_series(sine, cosine, phi0)
    R0 = cauchy_matmul(R0l[:count], rotation_about_axis(z1, phi))
    omega = np.zeros((max(count - 1, 0), 3))
    if count > 1:
        R0_dot = R0[1:] * np.arange(1.0, count).reshape(count - 1, 1, 1)
        W = cauchy_matmul(_transpose(R0[:count - 1]), R0_dot)
        for k in range(count - 1):   # vee of the antisymmetric part
            omega[k, 0] = 0.5 * (W[k, 2, 1] - W[k, 1, 2])
            omega[k, 1] = 0.5 * (W[k, 0, 2] - W[k, 2, 0])
            omega[k, 2] = 0.5 * (W[k, 1, 0] - W[k, 0, 1])
    return R0, phi, omega
