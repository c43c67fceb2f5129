"""Taylor-mode (jet) arithmetic: a value together with its first K time derivatives.

A `Jet` stores normalised Taylor coefficients c[k] = x^(k)(t) / k! of a scalar, vector
or matrix function of time, so products are Cauchy products and the chain rule never has
to be expanded by hand. Every flatness map in this package is written once, on jets.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from drake_aerial.math import jet_kernels


@lru_cache(maxsize=None)
def _factorials(count: int) -> np.ndarray:
    return np.array([math.factorial(k) for k in range(count)], dtype=float)


@lru_cache(maxsize=None)
def _inverse_factorials(count: int, ndim: int) -> np.ndarray:
    """1 / k! for k < count, shaped to scale coefficient arrays of ``ndim`` dimensions."""
    return (1.0 / _factorials(count)).reshape((-1,) + (1,) * (ndim - 1))


@lru_cache(maxsize=None)
def _shift(count: int) -> tuple[np.ndarray, np.ndarray]:
    """(index, mask) with index[k, i] = k - i where i <= k: b[index] * mask holds
    b[k - i] at (k, i), so a Cauchy product is one contraction over i."""
    k, i = np.indices((count, count))
    return np.where(k >= i, k - i, 0), (k >= i).astype(float)


class Jet:
    """A truncated Taylor series in time with array-valued coefficients.

    ``coefficients`` has shape ``(order + 1, *shape)``; ``coefficients[k]`` is the k-th
    derivative divided by k!.
    """

    __slots__ = ("c",)
    __array_ufunc__ = None  # ndarray (op) Jet defers to Jet's reflected operators

    def __init__(self, coefficients):
        self.c = np.asarray(coefficients, dtype=float)
        if self.c.ndim == 0:
            raise ValueError("Jet coefficients need a leading order axis")

    # ----- construction and read-out -------------------------------------------------
    @staticmethod
    def from_derivatives(derivatives) -> "Jet":
        """Builds a jet from [x, x', x'', ...] (each an array of one shape)."""
        d = np.asarray(derivatives, dtype=float)
        return Jet(d * _inverse_factorials(d.shape[0], d.ndim))

    @staticmethod
    def constant(value, order: int) -> "Jet":
        value = np.asarray(value, dtype=float)
        c = np.zeros((order + 1,) + value.shape)
        c[0] = value
        return Jet(c)

    @property
    def order(self) -> int:
        return self.c.shape[0] - 1

    @property
    def shape(self) -> tuple:
        return self.c.shape[1:]

    @property
    def value(self) -> np.ndarray:
        return self.c[0]

    def derivative_value(self, k: int) -> np.ndarray:
        """The k-th time derivative at the expansion point."""
        return self.c[k] * math.factorial(k)

    def derivatives(self) -> np.ndarray:
        """All derivatives, shape (order + 1, *shape)."""
        scale = _factorials(self.c.shape[0])
        return self.c * scale.reshape((-1,) + (1,) * (self.c.ndim - 1))

    def differentiate(self) -> "Jet":
        """The jet of the time derivative (one order lower)."""
        k = np.arange(1, self.order + 1, dtype=float)
        return Jet(self.c[1:] * k.reshape((-1,) + (1,) * len(self.shape)))

    def truncate(self, order: int) -> "Jet":
        return Jet(self.c[: order + 1])

    def __getitem__(self, index) -> "Jet":
        if not isinstance(index, tuple):
            index = (index,)
        return Jet(self.c[(slice(None),) + index])

    @property
    def T(self) -> "Jet":
        """Transpose of a matrix-valued jet (a vector's transpose is itself, as in numpy)."""
        if len(self.shape) < 2:
            return self
        return Jet(np.swapaxes(self.c, -1, -2))

    def reshape(self, *shape) -> "Jet":
        return Jet(self.c.reshape((self.c.shape[0],) + tuple(shape)))

    def __repr__(self) -> str:
        return f"Jet(order={self.order}, shape={self.shape}, value={self.value!r})"

    # ----- arithmetic ----------------------------------------------------------------
    def _coerce(self, other) -> "Jet":
        if isinstance(other, Jet):
            return other
        return Jet.constant(other, self.order)

    def _common_order(self, other: "Jet") -> int:
        return min(self.order, other.order)

    def __add__(self, other):
        if isinstance(other, Jet):
            if other.c.shape == self.c.shape:
                return Jet(self.c + other.c)
        elif isinstance(other, float) or np.shape(other) == self.c.shape[1:]:
            c = self.c.copy()  # a constant changes the value only
            c[0] += other
            return Jet(c)
        other = self._coerce(other)
        k = self._common_order(other)
        ndim = max(len(self.shape), len(other.shape))
        return Jet(_lift(self.c[: k + 1], ndim) + _lift(other.c[: k + 1], ndim))

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.c)

    def __sub__(self, other):
        if isinstance(other, Jet) and other.c.shape == self.c.shape:
            return Jet(self.c - other.c)
        return self + (-self._coerce(other))

    def __rsub__(self, other):
        return self._coerce(other) - self

    def __mul__(self, other):
        if not isinstance(other, Jet):
            other = np.asarray(other, dtype=float)
            return Jet(_lift(self.c, other.ndim) * other)
        return _cauchy(self, other, np.multiply)

    __rmul__ = __mul__

    def __matmul__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.c @ np.asarray(other, dtype=float))
        return _cauchy(self, other, np.matmul)

    def __rmatmul__(self, other):
        other = np.asarray(other, dtype=float)
        if self.c.ndim == 2:  # a vector-valued jet: matrix times each coefficient
            return Jet((other @ self.c.T).T)
        return Jet(other @ self.c)

    def __truediv__(self, other):
        if not isinstance(other, Jet):
            other = np.asarray(other, dtype=float)
            return Jet(_lift(self.c, other.ndim) / other)
        return other.reciprocal() * self

    def __rtruediv__(self, other):
        return self.reciprocal() * other

    def reciprocal(self) -> "Jet":
        """1 / x, elementwise."""
        a = self.c
        if a.ndim == 1:  # scalar-shaped: the compiled recurrence
            if a[0] == 0.0:
                raise ZeroDivisionError("Jet.reciprocal: value is zero")
            return Jet(jet_kernels.reciprocal(a))
        if np.any(a[0] == 0.0):
            raise ZeroDivisionError("Jet.reciprocal: value is zero")
        q = np.zeros_like(a)
        q[0] = 1.0 / a[0]
        for k in range(1, a.shape[0]):
            s = sum(a[i] * q[k - i] for i in range(1, k + 1))
            q[k] = -s / a[0]
        return Jet(q)

    def sum(self, axis=-1) -> "Jet":
        axis = axis if axis < 0 else axis + 1
        return Jet(self.c.sum(axis=axis))


def _lift(c: np.ndarray, ndim: int) -> np.ndarray:
    """Coefficients with singleton axes inserted after the order axis, so that a jet of
    value shape S broadcasts against arrays of ``ndim`` dimensions as a value would."""
    missing = ndim - (c.ndim - 1)
    if missing <= 0:
        return c
    return c.reshape((c.shape[0],) + (1,) * missing + c.shape[1:])


def _as_matrices(c: np.ndarray, left: bool) -> np.ndarray:
    """Vector jets as (K, 1, n) rows on the left of a product, (K, n, 1) columns on the
    right; matrix jets unchanged."""
    if c.ndim == 3:
        return c
    return c[:, None, :] if left else c[:, :, None]


def _cauchy(a: Jet, b: Jet, op) -> Jet:
    """out[k] = sum_{i <= k} op(a[i], b[k - i]): compiled for the shapes the flatness
    maps use (any matrix/vector product; elementwise products of equal shapes or with a
    scalar jet), one numpy gather and contraction for other elementwise broadcasts."""
    count = min(a.c.shape[0], b.c.shape[0])
    A, B = a.c[:count], b.c[:count]
    if op is np.matmul:
        if not (A.ndim in (2, 3) and B.ndim in (2, 3)):
            raise ValueError(f"Jet @ Jet needs vector or matrix values, got shapes "
                             f"{A.shape[1:]} and {B.shape[1:]}")
        out = jet_kernels.cauchy_matmul(_as_matrices(A, True), _as_matrices(B, False))
        shape = A.shape[1:-1] + B.shape[2:]   # drops the axes a vector does not have
        return Jet(out.reshape((count,) + shape))
    if op is np.multiply:
        if A.shape == B.shape:
            out = jet_kernels.cauchy_multiply(A.reshape(count, -1), B.reshape(count, -1))
            return Jet(out.reshape(A.shape))
        if A.ndim == 1:
            return Jet(jet_kernels.cauchy_multiply(A.reshape(count, 1), B.reshape(count, -1))
                       .reshape(B.shape))
        if B.ndim == 1:
            return Jet(jet_kernels.cauchy_multiply(B.reshape(count, 1), A.reshape(count, -1))
                       .reshape(A.shape))
    index, mask = _shift(count)
    ndim = max(A.ndim, B.ndim) - 1
    A, B = _lift(A, ndim), _lift(B, ndim)
    shifted = B[index] * mask.reshape(mask.shape + (1,) * ndim)
    return Jet(np.einsum("i...,ki...->k...", A, shifted))


# ----- elementary functions (scalar-shaped or elementwise) -----------------------------
def sqrt(x: Jet) -> Jet:
    a = x.c
    if not (a[0] > 0.0 if a.ndim == 1 else np.all(a[0] > 0.0)):
        raise ValueError("jet sqrt needs a positive value (its derivative is singular at 0)")
    if a.ndim == 1:  # scalar-shaped: the compiled recurrence
        return Jet(jet_kernels.square_root(a))
    s = np.zeros_like(a)
    s[0] = np.sqrt(a[0])
    for k in range(1, a.shape[0]):
        acc = sum(s[i] * s[k - i] for i in range(1, k))
        s[k] = (a[k] - acc) / (2.0 * s[0])
    return Jet(s)


def sin_cos(x: Jet) -> tuple[Jet, Jet]:
    """sin and cos of a jet by the recurrences k s_k = sum j u_j c_{k-j}, etc."""
    u = x.c
    if u.ndim == 1:  # scalar-shaped: the compiled recurrence
        s, c = jet_kernels.sine_cosine(u)
        return Jet(s), Jet(c)
    s = np.zeros_like(u)
    c = np.zeros_like(u)
    s[0], c[0] = np.sin(u[0]), np.cos(u[0])
    for k in range(1, u.shape[0]):
        s[k] = sum(j * u[j] * c[k - j] for j in range(1, k + 1)) / k
        c[k] = -sum(j * u[j] * s[k - j] for j in range(1, k + 1)) / k
    return Jet(s), Jet(c)


def integrate(rate: Jet, initial) -> Jet:
    """The jet whose derivative is ``rate`` and whose value is ``initial``."""
    r = rate.c
    out = np.zeros((r.shape[0] + 1,) + r.shape[1:])
    out[0] = initial
    for k in range(1, r.shape[0] + 1):
        out[k] = r[k - 1] / k
    return Jet(out)


def atan2(y: Jet, x: Jet, value=None) -> Jet:
    """atan2 of jets; ``value`` overrides the zeroth coefficient (to pick a branch)."""
    theta0 = np.arctan2(y.value, x.value) if value is None else value
    if min(x.order, y.order) == 0:
        return Jet(np.asarray(theta0, dtype=float)[None])
    if x.c.ndim == 1 and y.c.ndim == 1:  # scalar-shaped: the compiled series
        return Jet(jet_kernels.atan2_series(y.c, x.c, float(theta0)))
    rate = (x * y.differentiate() - y * x.differentiate()) / (x * x + y * y)
    return integrate(rate, theta0)


# ----- polymorphic helpers: the same formula on floats and on jets ---------------------
def dot(a, b):
    """Inner product over the last axis, for arrays or jets."""
    if isinstance(a, Jet) or isinstance(b, Jet):
        if not isinstance(b, Jet) and a.c.ndim == 2 and np.ndim(b) == 1:
            return Jet(a.c @ b)  # vector jet . constant vector
        if not isinstance(a, Jet) and b.c.ndim == 2 and np.ndim(a) == 1:
            return Jet(b.c @ a)
        prod = a * b if isinstance(a, Jet) else b * a
        return prod.sum(-1)
    return np.dot(a, b)


def hat(w):
    """The skew matrix of a 3-vector (array or jet)."""
    if isinstance(w, Jet):
        c = w.c
        out = np.zeros((c.shape[0], 3, 3))
        out[:, 0, 1], out[:, 0, 2] = -c[:, 2], c[:, 1]
        out[:, 1, 0], out[:, 1, 2] = c[:, 2], -c[:, 0]
        out[:, 2, 0], out[:, 2, 1] = -c[:, 1], c[:, 0]
        return Jet(out)
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(W):
    """The 3-vector of a skew matrix (array or jet); uses the antisymmetric part."""
    if isinstance(W, Jet):
        c = W.c
        return Jet(0.5 * np.stack(
            [c[:, 2, 1] - c[:, 1, 2], c[:, 0, 2] - c[:, 2, 0], c[:, 1, 0] - c[:, 0, 1]],
            axis=-1))
    return 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])


def cross(a, b):
    """a x b for 3-vectors (arrays or jets); plain arrays skip numpy's general np.cross."""
    if isinstance(a, Jet) and isinstance(b, Jet):
        return Jet(jet_kernels.cauchy_cross(a.c, b.c))
    if isinstance(a, Jet) or isinstance(b, Jet):
        return hat(a) @ b
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def rotation_about_axis(axis, angle) -> Jet | np.ndarray:
    """exp(angle * hat(axis)) for a fixed unit axis and a scalar angle (array or jet)."""
    axis = np.asarray(axis, dtype=float)
    if isinstance(angle, Jet):  # I + K^2 is constant: it lives in the value only
        return Jet(jet_kernels.rotation_about_axis(axis, angle.c))
    K = hat(axis)
    K2 = K @ K
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K2
