"""Jet arithmetic against closed-form derivatives of known functions of time."""

import math

import numpy as np
import pytest

from drake_aerial.math.jet import Jet, atan2, cross, hat, rotation_about_axis, sin_cos, sqrt
from drake_aerial.math.so3 import exp_so3
from helpers import poly_jet, poly_value

ORDER = 4
T0 = 0.37


def close(jet, expected, rtol=1e-10):
    """Compare all derivatives of ``jet`` with ``expected`` (list over orders)."""
    expected = np.asarray(expected, dtype=float)
    got = jet.derivatives()
    assert got.shape == expected.shape
    scale = max(1.0, float(np.max(np.abs(expected))))
    np.testing.assert_allclose(got, expected, rtol=rtol, atol=rtol * scale)


def exp_jet(a, t=T0):
    return Jet.from_derivatives([a**k * math.exp(a * t) for k in range(ORDER + 1)])


def sin_jet(b, t=T0):
    return Jet.from_derivatives([b**k * math.sin(b * t + k * math.pi / 2)
                                 for k in range(ORDER + 1)])


def time_jet(t=T0, order=ORDER):
    return Jet.from_derivatives([t, 1.0] + [0.0] * (order - 1))


def exp_sin_derivatives(a, b, t=T0):
    """d^k/dt^k e^{at} sin(bt) = r^k e^{at} sin(bt + k phi), r = |(a, b)|, phi = atan2(b, a)."""
    r, phi = math.hypot(a, b), math.atan2(b, a)
    return [r**k * math.exp(a * t) * math.sin(b * t + k * phi) for k in range(ORDER + 1)]


def evaluate(jet, h):
    """The truncated series sum_k c_k h^k."""
    return sum(jet.c[k] * h**k for k in range(jet.order + 1))


# ----- scalar functions ---------------------------------------------------------------
def test_from_derivatives_round_trip_and_differentiate():
    d = np.random.default_rng(0).standard_normal((ORDER + 1, 3))
    jet = Jet.from_derivatives(d)
    np.testing.assert_allclose(jet.derivatives(), d, rtol=1e-15)
    np.testing.assert_allclose(jet.differentiate().derivatives(), d[1:], rtol=1e-15)
    assert jet.order == ORDER and jet.shape == (3,)


def test_product_of_exp_and_sin():
    close(exp_jet(0.8) * sin_jet(2.3), exp_sin_derivatives(0.8, 2.3))


def test_division_sin_over_exp():
    close(sin_jet(1.7) / exp_jet(0.6), exp_sin_derivatives(-0.6, 1.7))


def test_reciprocal_of_linear_function():
    c = 1.9  # d^k/dt^k 1/(t - c) = (-1)^k k! / (t - c)^(k+1)
    expected = [(-1) ** k * math.factorial(k) / (T0 - c) ** (k + 1) for k in range(ORDER + 1)]
    close(1.0 / (time_jet() - c), expected)
    close((time_jet() - c).reciprocal(), expected)


def test_sqrt_of_exp_and_of_linear_function():
    close(sqrt(exp_jet(1.3)), exp_jet(0.65).derivatives())
    c = 0.5  # d^k (t + c)^(1/2) = (1/2)(1/2 - 1)...(1/2 - k + 1) (t + c)^(1/2 - k)
    expected = [math.prod(0.5 - i for i in range(k)) * (T0 + c) ** (0.5 - k)
                for k in range(ORDER + 1)]
    close(sqrt(time_jet() + c), expected)


def test_sin_cos_of_t_squared():
    t = T0
    s, c = math.sin(t * t), math.cos(t * t)
    expected_sin = [s, 2 * t * c, 2 * c - 4 * t**2 * s, -12 * t * s - 8 * t**3 * c,
                    -12 * s - 48 * t**2 * c + 16 * t**4 * s]
    expected_cos = [c, -2 * t * s, -2 * s - 4 * t**2 * c, -12 * t * c + 8 * t**3 * s,
                    -12 * c + 48 * t**2 * s + 16 * t**4 * c]
    sin_j, cos_j = sin_cos(time_jet() * time_jet())
    close(sin_j, expected_sin)
    close(cos_j, expected_cos)


def test_atan2_of_arctan_and_of_rotating_vector():
    t = T0  # atan2(t, 1) = arctan t
    u = 1 + t * t
    expected = [math.atan(t), 1 / u, -2 * t / u**2, (6 * t * t - 2) / u**3,
                24 * t * (1 - t * t) / u**4]
    close(atan2(time_jet(), Jet.constant(1.0, ORDER)), expected)
    # atan2(r sin(bt), r cos(bt)) = b t for any r(t) > 0, here r = e^{0.4 t}
    b = 1.1
    cos_jet = Jet.from_derivatives([b**k * math.cos(b * t + k * math.pi / 2)
                                    for k in range(ORDER + 1)])
    r = exp_jet(0.4)
    angle = atan2(r * sin_jet(b), r * cos_jet)
    close(angle, [b * t, b, 0, 0, 0])
    shifted = atan2(r * sin_jet(b), r * cos_jet, value=b * t + 2 * math.pi)
    close(shifted, [b * t + 2 * math.pi, b, 0, 0, 0])


def test_reciprocal_of_zero_raises():
    zero = Jet.from_derivatives([0.0, 1.0, 2.0])
    with pytest.raises(ZeroDivisionError):
        zero.reciprocal()
    with pytest.raises(ZeroDivisionError):
        1.0 / zero
    with pytest.raises(ZeroDivisionError):
        time_jet() / zero
    with pytest.raises(ZeroDivisionError):
        Jet.from_derivatives([[1.0, 0.0], [1.0, 1.0]]).reciprocal()


@pytest.mark.parametrize("value", [0.0, -1e-300, -2.0])
def test_sqrt_of_non_positive_raises(value):
    with pytest.raises(ValueError):
        sqrt(Jet.from_derivatives([value, 1.0, 0.0]))


# ----- matrix jets ----------------------------------------------------------------------
def test_rotation_about_axis_matches_closed_form_derivatives():
    axis = np.array([2.0, -1.0, 2.0]) / 3.0
    p = [0.3, 0.7, -0.4, 0.2, 0.05]  # theta(t) = sum p_j t^j
    d = poly_jet(p, T0, ORDER).derivatives()  # theta, theta', ..., theta''''
    K = hat(axis)
    R = exp_so3(d[0] * axis)
    # Bell polynomials: d^n/dt^n exp(theta K) = B_n(theta' K, theta'' K, ...) exp(theta K)
    x1, x2, x3, x4 = (d[1] * K, d[2] * K, d[3] * K, d[4] * K)
    bell = [np.eye(3), x1, x1 @ x1 + x2, x1 @ x1 @ x1 + 3 * x1 @ x2 + x3,
            np.linalg.matrix_power(x1, 4) + 6 * x1 @ x1 @ x2 + 4 * x1 @ x3 + 3 * x2 @ x2 + x4]
    jet = rotation_about_axis(axis, poly_jet(p, T0, ORDER))
    assert jet.shape == (3, 3) and jet.order == ORDER
    close(jet, [B @ R for B in bell])
    np.testing.assert_allclose(rotation_about_axis(axis, d[0]), R, atol=1e-15)


def test_rotation_about_axis_matches_finite_differences():
    axis = np.array([0.0, 0.6, -0.8])
    p = [-1.1, 0.9, 0.3, -0.25]
    jet = rotation_about_axis(axis, poly_jet(p, T0, 3))

    def R(t):
        return rotation_about_axis(axis, poly_value(p, t))

    h = 1e-4
    d1 = (R(T0 + h) - R(T0 - h)) / (2 * h)
    d2 = (R(T0 + h) - 2 * R(T0) + R(T0 - h)) / h**2
    np.testing.assert_allclose(jet.derivative_value(1), d1, atol=1e-7)
    np.testing.assert_allclose(jet.derivative_value(2), d2, atol=1e-6)


# ----- shapes and broadcasting with arrays ------------------------------------------------
RNG = np.random.default_rng(42)
A = RNG.standard_normal((3, 3))          # constant matrix
b = RNG.standard_normal(3)               # constant vector
MP = RNG.standard_normal((3, 3, 3))      # quadratic matrix polynomial coefficients
VP = RNG.standard_normal((3, 3))         # quadratic vector polynomial coefficients
HS = [-0.3, 0.1, 0.45]


def M(t):
    return poly_value(MP, t)


def v(t):
    return poly_value(VP, t)


OPERATIONS = [
    ("ndarray @ vector jet", lambda M, v: A @ v, (3,)),
    ("ndarray @ matrix jet", lambda M, v: A @ M, (3, 3)),
    ("matrix jet @ ndarray matrix", lambda M, v: M @ A, (3, 3)),
    ("matrix jet @ ndarray vector", lambda M, v: M @ b, (3,)),
    ("vector jet @ ndarray matrix", lambda M, v: v @ A, (3,)),
    ("vector jet @ ndarray vector", lambda M, v: v @ b, ()),
    ("matrix jet @ vector jet", lambda M, v: M @ v, (3,)),
    ("matrix jet @ matrix jet", lambda M, v: M @ M.T, (3, 3)),
    ("vector jet @ vector jet", lambda M, v: v @ v, ()),
    ("ndarray + vector jet", lambda M, v: b + v, (3,)),
    ("ndarray + matrix jet", lambda M, v: A + M, (3, 3)),
    ("matrix jet - ndarray", lambda M, v: M - A, (3, 3)),
    ("ndarray - vector jet", lambda M, v: b - v, (3,)),
    ("scalar * vector jet", lambda M, v: 2.5 * v, (3,)),
    ("matrix jet * scalar", lambda M, v: M * -1.5, (3, 3)),
    ("ndarray * matrix jet", lambda M, v: A * M, (3, 3)),
    ("vector jet * vector jet", lambda M, v: v * v, (3,)),
    ("matrix jet / scalar", lambda M, v: M / 4.0, (3, 3)),
    ("scalar jet * vector jet", lambda M, v: v[0] * v, (3,)),
    ("matrix jet * scalar jet", lambda M, v: M * v[1], (3, 3)),
    ("scalar jet * scalar jet", lambda M, v: v[2] * v[0], ()),
    ("cross(vector jet, vector jet)", lambda M, v: cross(v, M @ b), (3,)),
    ("transposed matrix jet @ vector jet", lambda M, v: M.T @ v, (3,)),
]


@pytest.mark.parametrize("name, combine, shape", OPERATIONS,
                         ids=[op[0].replace(" ", "_") for op in OPERATIONS])
def test_array_and_jet_operations(name, combine, shape):
    # Quadratic polynomials: an order-4 jet of any product of two of them is exact,
    # so summing its series at T0 + h must reproduce the direct evaluation.
    got = combine(poly_jet(MP, T0, ORDER), poly_jet(VP, T0, ORDER))
    assert isinstance(got, Jet) and got.shape == shape, name
    for h in HS:
        expected = combine(M(T0 + h), v(T0 + h))
        np.testing.assert_allclose(evaluate(got, h), expected, rtol=1e-12, atol=1e-12)


def test_scalar_over_vector_jet():
    got = 2.0 / poly_jet(VP, T0, ORDER)
    assert got.shape == (3,)
    d = poly_jet(VP, T0, ORDER).derivatives()  # 2/v: v^2 (2/v)' = -2 v'
    np.testing.assert_allclose(got.value, 2.0 / d[0], rtol=1e-14)
    np.testing.assert_allclose(got.derivative_value(1), -2.0 * d[1] / d[0] ** 2, rtol=1e-12)
    close(got * poly_jet(VP, T0, ORDER), [[2.0] * 3] + [[0.0] * 3] * ORDER)


SCALAR_WITH_VECTOR = {
    "scalar_jet*ndarray": lambda s: s * b, "ndarray*scalar_jet": lambda s: b * s,
    "scalar_jet+ndarray": lambda s: s + b, "ndarray-scalar_jet": lambda s: b - s,
}


@pytest.mark.parametrize("order", [2, 4])
@pytest.mark.parametrize("name", list(SCALAR_WITH_VECTOR))
def test_scalar_jet_with_constant_vector_broadcasts(name, order):
    # A scalar function combined with a constant vector is a vector function, e.g. s(t) b.
    p, combine = [0.5, -1.0, 2.0], SCALAR_WITH_VECTOR[name]
    got = combine(poly_jet(p, T0, order))
    assert got.shape == (3,), name
    for h in HS:
        expected = combine(poly_value(p, T0 + h))
        np.testing.assert_allclose(evaluate(got, h), expected, rtol=1e-12, err_msg=name)


@pytest.mark.parametrize("combine", [lambda a, c: a @ c, lambda a, c: a * c,
                                     lambda a, c: cross(a[0], c[1])])
def test_products_of_jets_of_different_orders_keep_the_lower_order(combine):
    # The product is known only to the lower order; its coefficients there are exact.
    high, low = poly_jet(MP, T0, ORDER), poly_jet(MP, T0, 2)
    got, full = combine(high, low), combine(high, high)
    assert got.order == 2
    np.testing.assert_allclose(got.c, full.c[:3], rtol=1e-13, atol=1e-13)
