"""The Drake trajectories of the flat output compiled (numba): a PiecewisePolynomial's
derivatives from its coefficient table, a slerp's and a quaternion spline's attitude
jets, packed as the FlatOutputTrajectorySource's port (`layouts.y1_layout`).

The readable definitions are `drake_trajectories.DrakePoseTrajectory.pose` and
`DrakeJointReference.jet` (which ask Drake); `tests/test_kernels.py` checks these against
them. Tables come from `drake_trajectories.polynomial_table` / `slerp_table`.
"""

import numpy as np
from numba import njit

from drake_aerial.math.jet_kernels import (
    cauchy_matmul, cauchy_multiply, reciprocal, rotation_about_axis, to_coefficients,
    to_derivatives)

_OPTIONS = {"cache": True, "nogil": True}


@njit(**_OPTIONS)
def _segment(t, breaks):
    """Drake's segment of t (a break belongs to the segment it starts; t clamped), the
    clamped t, and whether t was outside [start, end] (held there, at rest)."""
    start, end = breaks[0], breaks[breaks.shape[0] - 1]
    clamped = min(max(t, start), end)
    i = np.searchsorted(breaks, clamped, side="right") - 1
    i = min(max(i, 0), breaks.shape[0] - 2)
    return i, clamped, clamped != t


@njit(**_OPTIONS)
def polynomial_derivatives(t, breaks, coefficients, count):
    """Derivatives 0..count-1 (count, rows) at t of the piecewise polynomial whose
    segment i is sum_j coefficients[i, j, r] (t - breaks[i])^j; held outside its range."""
    i, t, held = _segment(t, breaks)
    s = t - breaks[i]
    degree = coefficients.shape[1] - 1
    rows = coefficients.shape[2]
    out = np.zeros((count, rows))
    for k in range(count if not held else 1):
        for r in range(rows):
            total = 0.0
            for j in range(degree, k - 1, -1):  # Horner on the k-th derivative
                falling = 1.0
                for m in range(k):
                    falling *= j - m
                total = total * s + falling * coefficients[i, j, r]
            out[k, r] = total
    return out


@njit(**_OPTIONS)
def slerp_rotation(t, breaks, rotations, rates, count):
    """R_WE derivatives (count, 9) of a slerp: on segment i, R = exp((t - t_i) hat(w_i))
    R_i with w_i its world-frame rate (rotations (S + 1, 3, 3), rates (S, 3))."""
    i, t, held = _segment(t, breaks)
    w = rates[i]
    rate = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    angle = np.zeros(count)  # Taylor coefficients of rate (t - t_i); at rest when held
    angle[0] = rate * (t - breaks[i])
    if count > 1 and not held:
        angle[1] = rate
    axis = w / rate if rate > 0.0 else np.array([0.0, 0.0, 1.0])
    start = np.zeros((count, 3, 3))
    start[0] = rotations[i]
    E = rotation_about_axis(axis, angle)
    return to_derivatives(cauchy_matmul(E, start).reshape(count, 9))


@njit(**_OPTIONS)
def quaternion_rotation(q_derivatives):
    """R(q / |q|) derivatives (count, 9) from a quaternion's derivatives (count, 4),
    (w, x, y, z): the rational map on series (`drake_trajectories._quaternion_rotation`)."""
    count = q_derivatives.shape[0]
    q = to_coefficients(q_derivatives)
    products = np.zeros((4, 4, count))  # series of q_a q_b
    for a in range(4):
        for b in range(a, 4):
            products[a, b] = cauchy_multiply(q[:, a:a + 1], q[:, b:b + 1])[:, 0]
            products[b, a] = products[a, b]
    w, x, y, z = 0, 1, 2, 3
    P = products
    entries = np.zeros((count, 9))
    entries[:, 0] = P[w, w] + P[x, x] - P[y, y] - P[z, z]
    entries[:, 1] = 2.0 * (P[x, y] - P[w, z])
    entries[:, 2] = 2.0 * (P[x, z] + P[w, y])
    entries[:, 3] = 2.0 * (P[x, y] + P[w, z])
    entries[:, 4] = P[w, w] - P[x, x] + P[y, y] - P[z, z]
    entries[:, 5] = 2.0 * (P[y, z] - P[w, x])
    entries[:, 6] = 2.0 * (P[x, z] - P[w, y])
    entries[:, 7] = 2.0 * (P[y, z] + P[w, x])
    entries[:, 8] = P[w, w] - P[x, x] - P[y, y] + P[z, z]
    norm2 = (P[w, w] + P[x, x] + P[y, y] + P[z, z]).copy()
    inverse = reciprocal(norm2)
    return to_derivatives(cauchy_multiply(inverse.reshape(count, 1), entries))
