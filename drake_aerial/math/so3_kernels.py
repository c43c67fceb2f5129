"""Lemma 1 and the SO(3) maps of the control tick, compiled (numba) on flat float64 arrays.

The readable definitions are in `so3.py` (and `control/hybrid.py` for the lifted
quaternion); `tests/test_kernels.py` checks each kernel against them.
"""

import math

import numpy as np
from numba import njit

from drake_aerial.math.jet_kernels import (
    reciprocal, rotation_product_into, transposed_product_entry)

_OPTIONS = {"cache": True, "nogil": True}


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
    WW = np.empty((count, 3, 3))
    rotation_product_into(W, W, WW)
    inverse = reciprocal(denominator)
    for k in range(count):
        for r in range(3):
            for t in range(3):
                quotient = 0.0      # the series of WW / denominator, as `scale`
                for i in range(k + 1):
                    quotient += inverse[i] * WW[k - i, r, t]
                R_l[k, r, t] = W[k, r, t] + quotient
    for r in range(3):
        R_l[0, r, r] += 1.0
    for k in range(count):
        for r in range(3):
            # The row r of R_p = R_l^T R (`cauchy_matmul` of R_l's transpose and R).
            # (R_p[r, 0] x[0] + R_p[r, 1] x[1]) + R_p[r, 2] x[2], the column a run-time
            # index (literal ones would compile transposed_product_entry once for each)
            v = 0.0
            for t in range(3):
                term = transposed_product_entry(R_l, R, k, r, t) * x[t]
                v = term if t == 0 else v + term
            sin_theta[k] += y[r] * v
            cos_theta[k] += x[r] * v
    return R_l, sin_theta, cos_theta, margin


@njit(**_OPTIONS)
def nearest_branch(angle, near):
    """The representative angle + 2 pi k nearest ``near`` (so3._nearest_branch)."""
    return angle + 2.0 * math.pi * round((near - angle) / (2.0 * math.pi))


@njit(**_OPTIONS)
def lemma1_angle(R, z, x, y, branch, margin_min):
    """theta of Lemma 1, R = R_l exp(theta hat(z)), for one rotation R (3, 3), on the
    branch nearest ``branch``; returns (theta, 1 + z^T R z). so3.lemma1_decompose.
    `lemma1_parts`' sums at order 0, on a few 3 x 3 arrays."""
    Rz = np.empty(3)
    for r in range(3):
        Rz[r] = R[r, 0] * z[0] + R[r, 1] * z[1] + R[r, 2] * z[2]
    margin = (z[0] * Rz[0] + z[1] * Rz[1] + z[2] * Rz[2]) + 1.0
    if margin < margin_min:
        return 0.0, margin
    c0 = z[1] * Rz[2] - z[2] * Rz[1]
    c1 = z[2] * Rz[0] - z[0] * Rz[2]
    c2 = z[0] * Rz[1] - z[1] * Rz[0]
    W = np.zeros((3, 3))
    W[0, 1], W[0, 2] = -c2, c1
    W[1, 0], W[1, 2] = c2, -c0
    W[2, 0], W[2, 1] = -c1, c0
    inverse = 1.0 / margin
    R_l = np.empty((3, 3))
    for r in range(3):
        for t in range(3):
            WW = 0.0 + W[r, 0] * W[0, t] + W[r, 1] * W[1, t] + W[r, 2] * W[2, t]
            R_l[r, t] = W[r, t] + (0.0 + inverse * WW)
        R_l[r, r] += 1.0
    sin_theta = 0.0
    cos_theta = 0.0
    for r in range(3):
        # The row r of R_p = R_l^T R.
        row0 = 0.0 + R_l[0, r] * R[0, 0] + R_l[1, r] * R[1, 0] + R_l[2, r] * R[2, 0]
        row1 = 0.0 + R_l[0, r] * R[0, 1] + R_l[1, r] * R[1, 1] + R_l[2, r] * R[2, 1]
        row2 = 0.0 + R_l[0, r] * R[0, 2] + R_l[1, r] * R[1, 2] + R_l[2, r] * R[2, 2]
        v = row0 * x[0] + row1 * x[1] + row2 * x[2]
        sin_theta += y[r] * v
        cos_theta += x[r] * v
    return nearest_branch(math.atan2(sin_theta, cos_theta), branch), margin


@njit(**_OPTIONS)
def rotation_from_quaternion(q):
    """R of the quaternion (w, x, y, z), normalised (so3.rotation_from_quaternion)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    R = np.empty((3, 3))
    R[0, 0] = 1.0 - s * (y * y + z * z)
    R[0, 1] = s * (x * y - w * z)
    R[0, 2] = s * (x * z + w * y)
    R[1, 0] = s * (x * y + w * z)
    R[1, 1] = 1.0 - s * (x * x + z * z)
    R[1, 2] = s * (y * z - w * x)
    R[2, 0] = s * (x * z - w * y)
    R[2, 1] = s * (y * z + w * x)
    R[2, 2] = 1.0 - s * (x * x + y * y)
    return R


@njit(**_OPTIONS)
def quaternion_wxyz(R):
    """(w, x, y, z) with w >= 0 by Shepperd's method (so3.quaternion_wxyz)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    i = 0
    largest = t
    for j in range(3):
        if R[j, j] > largest:
            largest = R[j, j]
            i = j + 1
    q = np.empty(4)
    if i == 0:
        w = 0.5 * math.sqrt(1.0 + t)
        q[0] = w
        q[1] = (R[2, 1] - R[1, 2]) / (4 * w)
        q[2] = (R[0, 2] - R[2, 0]) / (4 * w)
        q[3] = (R[1, 0] - R[0, 1]) / (4 * w)
    else:
        j, k = (i % 3) + 1, ((i + 1) % 3) + 1
        a, b, c = i - 1, j - 1, k - 1
        s = 0.5 * math.sqrt(max(1.0 + 2.0 * R[a, a] - t, 0.0))
        q[i] = s
        q[0] = (R[c, b] - R[b, c]) / (4 * s)
        q[j] = (R[b, a] + R[a, b]) / (4 * s)
        q[k] = (R[c, a] + R[a, c]) / (4 * s)
    if q[0] < 0.0:
        for e in range(4):
            q[e] = -q[e]
    return q


@njit(**_OPTIONS)
def lifted_quaternion(R_e, reference):
    """The unit quaternion of R_e with the sign nearest ``reference`` (the hybrid
    branch; control.hybrid.lifted_quaternion)."""
    q = quaternion_wxyz(R_e)
    if q[0] * reference[0] + q[1] * reference[1] + q[2] * reference[2] \
            + q[3] * reference[3] < 0.0:
        for e in range(4):
            q[e] = -q[e]
    return q


@njit(**_OPTIONS)
def exponential_coordinates(q):
    """xi with exp(hat(xi)) = R(q), |xi| = 2 atan2(|v|, w) (hybrid.exponential_coordinates)."""
    s = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    xi = np.zeros(3)
    if s < 1e-300:
        return xi
    gain = 2.0 * math.atan2(s, q[0]) / s
    for r in range(3):
        xi[r] = gain * q[1 + r]
    return xi
