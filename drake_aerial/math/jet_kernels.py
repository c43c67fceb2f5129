"""Compiled inner loops of the jet arithmetic (numba), on raw Taylor coefficients.

Jet operations act on arrays of 5 x 3 x 3 numbers or fewer, where numpy's per-call
overhead (einsum, gathers, broadcasting) is many times the arithmetic. These kernels do
the same sums in compiled loops, and are the building blocks of the compiled paper maps
that live beside their readable versions (`so3_kernels`, `planning/flatness_kernels`,
`control/locked_kernel`, `control/shape_kernel`). Each takes coefficient arrays
c[k] = x^(k) / k! (leading order axis) and returns a new array; `jet.py` keeps the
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
    out = np.empty((count, m, q))
    for k in range(count):
        for r in range(m):
            for t in range(q):
                total = 0.0
                for i in range(k + 1):
                    j = k - i
                    for s in range(p):
                        total += a[i, r, s] * b[j, s, t]
                out[k, r, t] = total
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
def scale(a, b):
    """The scalar jet a (K,) times b (K, N), as series (`cauchy_multiply`'s sums with a
    (K, 1), without its copies)."""
    count = min(a.shape[0], b.shape[0])
    size = b.shape[1]
    out = np.zeros((count, size))
    for k in range(count):
        for i in range(k + 1):
            j = k - i
            for e in range(size):
                out[k, e] += a[i] * b[j, e]
    return out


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
def cross(a, b):
    """a x b of two 3-vectors."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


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
    out = np.empty((angle.shape[0], 3, 3))
    rotation_about_axis_into(axis[0], axis[1], axis[2], angle, out)
    return out


@njit(**_OPTIONS)
def rotation_about_axis_into(x, y, z, angle, out):
    """`rotation_about_axis` of the axis (x, y, z) written into out (at least (K, 3, 3)):
    a work buffer instead of a new array."""
    s, c = sine_cosine(angle)
    # K = hat(axis) row by row, and K K summed over the middle index in order (numba's @
    # would need scipy's BLAS).
    K = ((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0))
    count = angle.shape[0]
    for r in range(3):
        for t in range(3):
            K_rt = K[r][t]
            K2_rt = 0.0 + K[r][0] * K[0][t] + K[r][1] * K[1][t] + K[r][2] * K[2][t]
            for k in range(count):
                out[k, r, t] = s[k] * K_rt - c[k] * K2_rt
            if r == t:
                out[0, r, t] += 1.0
            out[0, r, t] += K2_rt


@njit(**_OPTIONS)
def rotation_product_into(a, b, out):
    """`cauchy_matmul` of two rotation jets a and b (K, 3, 3) written into out (at least
    (count, 3, 3)): the same sums on a work buffer."""
    count = min(a.shape[0], b.shape[0])
    for k in range(count):
        for r in range(3):
            for t in range(3):
                total = 0.0
                for i in range(k + 1):
                    j = k - i
                    for s in range(3):
                        total += a[i, r, s] * b[j, s, t]
                out[k, r, t] = total


@njit(**_OPTIONS)
def transposed_product_entry(a, b, k, r, t):
    """The entry (r, t) of the coefficient k of the series of a^T b for a, b (K, 3, 3), as
    `cauchy_matmul` of a's transpose and b sums it."""
    total = 0.0
    for i in range(k + 1):
        for s in range(3):
            total += a[i, s, r] * b[k - i, s, t]
    return total


@njit(**_OPTIONS)
def cauchy_dot(a, b):
    """out[k] = sum_{i <= k} <a[i], b[k - i]> for vector jets a and b (K, N): each entry's
    series as `cauchy_multiply` sums it, then the entries in order (as its .sum(axis=1)),
    without the (K, N) array between."""
    count = min(a.shape[0], b.shape[0])
    size = b.shape[1]
    stride = 1 if a.shape[1] == size else 0
    out = np.zeros(count)
    for k in range(count):
        total = 0.0
        for e in range(size):
            entry = 0.0
            for i in range(k + 1):
                entry += a[i, e * stride] * b[k - i, e]
            total += entry
        out[k] = total
    return out


@njit(**_OPTIONS)
def cauchy_matvec(A, b):
    """The series of A(t) b(t) for A (K, m, 3) and b (K, 3): `cauchy_matmul`'s sums on b
    as a column, without its copies."""
    count = min(A.shape[0], b.shape[0])
    m, p = A.shape[1], A.shape[2]
    out = np.empty((count, m))
    for k in range(count):
        for r in range(m):
            total = 0.0
            for i in range(k + 1):
                j = k - i
                for s in range(p):
                    total += A[i, r, s] * b[j, s]
            out[k, r] = total
    return out


@njit(**_OPTIONS)
def cauchy_matvec_transposed(A, b):
    """The series of A(t)^T b(t) for A (K, 3, m) and b (K, 3): `cauchy_matvec` of
    A's transpose without the transposed copy."""
    count = min(A.shape[0], b.shape[0])
    m, p = A.shape[2], A.shape[1]
    out = np.empty((count, m))
    for k in range(count):
        for r in range(m):
            total = 0.0
            for i in range(k + 1):
                j = k - i
                for s in range(p):
                    total += A[i, s, r] * b[j, s]
            out[k, r] = total
    return out


@njit(**_OPTIONS)
def rotate(R, x):
    """R x for a 3 x 3 matrix and a 3-vector (numba's @ would need scipy's BLAS)."""
    out = np.zeros(3)
    for r in range(3):
        out[r] = R[r, 0] * x[0] + R[r, 1] * x[1] + R[r, 2] * x[2]
    return out


@njit(**_OPTIONS)
def to_coefficients(derivatives):
    """Taylor coefficients c[k] = x^(k) / k! of stacked derivatives (K, N)."""
    out = derivatives.copy()
    factorial = 1.0
    for k in range(1, out.shape[0]):
        factorial *= k
        for e in range(out.shape[1]):
            out[k, e] /= factorial
    return out


@njit(**_OPTIONS)
def to_derivatives(coefficients):
    """The derivatives x^(k) = k! c[k] of stacked Taylor coefficients (K, N)."""
    out = coefficients.copy()
    factorial = 1.0
    for k in range(1, out.shape[0]):
        factorial *= k
        for e in range(out.shape[1]):
            out[k, e] *= factorial
    return out


@njit(**_OPTIONS)
def matmul(A, B):
    """A @ B for small dense matrices (numba's @ would need scipy's BLAS)."""
    out = np.zeros((A.shape[0], B.shape[1]))
    for r in range(A.shape[0]):
        for e in range(A.shape[1]):
            x = A[r, e]
            for t in range(B.shape[1]):
                out[r, t] += x * B[e, t]
    return out


@njit(**_OPTIONS)
def matvec(A, x):
    """A @ x for a small dense matrix and a vector."""
    out = np.zeros(A.shape[0])
    for r in range(A.shape[0]):
        s = 0.0
        for e in range(A.shape[1]):
            s += A[r, e] * x[e]
        out[r] = s
    return out


@njit(**_OPTIONS)
def inner(a, b):
    """<a, b> of two vectors."""
    s = 0.0
    for e in range(a.shape[0]):
        s += a[e] * b[e]
    return s
