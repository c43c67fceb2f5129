"""Degree-9 polynomial segments through knots given with derivatives 0..4 (the quintic
Hermite data of `drake_trajectories.hermite_spline`), their exact minimum-snap cost, and
the affine map from free knot derivatives to every segment's coefficients.

A component (x, y, z or a quaternion component) is fixed at every knot by its waypoint
value; its derivatives 1..4 are zero (at rest) at the first and last knot and free at the
interior knots. The free derivatives are scaled, z = d h^k with h the shorter of the
knot's two segments, so that one trust region fits every order (docs/design.md §12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_aerial.planning.drake_trajectory_kernels import (
    polynomial_derivatives as polynomial_kernel)

ORDERS = 5            # derivatives 0..4 at every knot
DEGREE = 2 * ORDERS - 1
_ONE_SEGMENT = np.array([0.0, np.inf])  # breaks: tau >= 0, never held
_FACTORIALS = np.array([math.factorial(k) for k in range(DEGREE + 1)], float)


def _unit_hermite() -> np.ndarray:
    """A^-1 of the conditions in u in [0, 1]: derivatives 0..4 at u = 0, then at u = 1."""
    A = np.zeros((2 * ORDERS, DEGREE + 1))
    for k in range(ORDERS):
        A[k, k] = _FACTORIALS[k]
        for j in range(k, DEGREE + 1):
            A[ORDERS + k, j] = _FACTORIALS[j] / _FACTORIALS[j - k]
    return np.linalg.inv(A)


_UNIT_HERMITE = _unit_hermite()


def hermite_matrix(h: float) -> np.ndarray:
    """B(h): coefficients c_j of p(tau) = sum_j c_j tau^j, tau in [0, h], from the data
    (p^(k)(0), k = 0..4; p^(k)(h), k = 0..4)."""
    powers = h ** np.arange(ORDERS)
    return (_UNIT_HERMITE * np.concatenate([powers, powers])[None, :]) \
        / (h ** np.arange(DEGREE + 1))[:, None]


def snap_gram(h: float) -> np.ndarray:
    """Q(h): integral over [0, h] of p''''(tau)^2 = c^T Q c (exact)."""
    Q = np.zeros((DEGREE + 1, DEGREE + 1))
    for j in range(4, DEGREE + 1):
        for m in range(4, DEGREE + 1):
            e = j + m - 7
            Q[j, m] = (_FACTORIALS[j] / _FACTORIALS[j - 4]) \
                * (_FACTORIALS[m] / _FACTORIALS[m - 4]) * h**e / e
    return Q


def polynomial_derivatives(coefficients: np.ndarray, tau: float, order: int) -> np.ndarray:
    """Derivatives 0..order at tau of the polynomials whose coefficients are the columns
    of ``coefficients`` (shape (DEGREE + 1, components)): shape (order + 1, components).
    The compiled piecewise-polynomial evaluation, on one segment starting at 0."""
    table = np.ascontiguousarray(coefficients, dtype=float)[np.newaxis]
    return polynomial_kernel(float(tau), _ONE_SEGMENT, table, order + 1)


@dataclass
class KnotLayout:
    """Where every knot derivative comes from: ``data = M z + v``, indexed
    data[knot, order, component]; z holds the scaled free derivatives."""
    times: np.ndarray      # knot times
    values: np.ndarray     # (knots, components) waypoint values
    M: np.ndarray          # (knots * ORDERS * components, free)
    v: np.ndarray          # (knots * ORDERS * components,)

    @property
    def free(self) -> int:
        return self.M.shape[1]

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.times), ORDERS, self.values.shape[1])

    def data(self, z: np.ndarray) -> np.ndarray:
        return (self.M @ z + self.v).reshape(self.shape)

    def free_of_segment(self, i: int) -> np.ndarray:
        """Indices of the free variables that segment i (knots i, i + 1) depends on."""
        rows = np.zeros(self.shape, bool)
        rows[i:i + 2] = True
        return np.flatnonzero(np.any(self.M[rows.ravel()] != 0, axis=0))

    def segment_coefficients(self, data: np.ndarray, i: int) -> np.ndarray:
        """(DEGREE + 1, components) coefficients of segment i in tau = t - t_i."""
        h = self.times[i + 1] - self.times[i]
        return hermite_matrix(h) @ np.concatenate([data[i], data[i + 1]])


def knot_layout(times, values) -> KnotLayout:
    """Values fixed at every knot, at rest at both ends, derivatives 1..4 free inside."""
    times, values = np.asarray(times, float), np.asarray(values, float)
    count, components = values.shape
    shape = (count, ORDERS, components)
    v = np.zeros(shape)
    v[:, 0, :] = values
    columns = []
    for i in range(1, count - 1):
        h = min(times[i] - times[i - 1], times[i + 1] - times[i])
        for k in range(1, ORDERS):
            for c in range(components):
                column = np.zeros(shape)
                column[i, k, c] = h ** -k   # d = z / h^k
                columns.append(column.ravel())
    M = np.array(columns).T if columns else np.zeros((v.size, 0))
    return KnotLayout(times=times, values=values, M=M, v=v.ravel())


def snap_cost(layout: KnotLayout, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                float]:
    """(H, b, c) with sum over segments and components of weight * integral of the
    snap squared = 1/2 z^T H z + b^T z + c, exactly."""
    count, _, components = layout.shape
    H = np.zeros((layout.free, layout.free))
    b = np.zeros(layout.free)
    c = 0.0
    M = layout.M.reshape(layout.shape + (layout.free,))
    v = layout.v.reshape(layout.shape)
    for i in range(count - 1):
        h = layout.times[i + 1] - layout.times[i]
        B = hermite_matrix(h)
        P = B.T @ snap_gram(h) @ B
        for comp in range(components):
            Ms = np.concatenate([M[i, :, comp], M[i + 1, :, comp]])      # (10, free)
            vs = np.concatenate([v[i, :, comp], v[i + 1, :, comp]])
            w = weights[comp]
            H += 2.0 * w * Ms.T @ P @ Ms
            b += 2.0 * w * Ms.T @ P @ vs
            c += w * vs @ P @ vs
    return H, b, c
