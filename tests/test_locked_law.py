"""The locked law's building blocks on jets: the smooth saturation and the base force of
eqs. (15)-(16), against closed forms, finite differences and Theorem 1's identity; the
plan's feed-forward F_d = m p_ddot (eq. 14) as the law's output on its reference."""

import math

import numpy as np
import pytest

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.locked import locked_force, saturate
from drake_aerial.math.jet import Jet, rotation_about_axis
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.planning.flatness import base_attitude_from_force, base_force
from helpers import (
    poly_jet, poly_value, random_arm, random_config, random_rotation_jet)

T0 = 0.3
ORDER = 4
RNG = np.random.default_rng(7)
A_POLY = RNG.standard_normal((4, 3)) * 3.0                    # a(t), cubic
F_POLY = RNG.standard_normal((4, 3)) + np.array([[0.0, 0.0, 25.0]] + [[0.0, 0.0, 0.0]] * 3)
AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
ANGLE_POLY = [0.4, 1.3, -0.7, 0.2]
PARAMETERS = paper_parameters()


def central_differences(f, t, h=1e-3):
    """(f', f'') at t by sixth-order central differences."""
    w1 = np.array([-1, 9, -45, 0, 45, -9, 1]) / 60.0
    w2 = np.array([2, -27, 270, -490, 270, -27, 2]) / 180.0
    values = np.array([f(t + k * h) for k in range(-3, 4)])
    return np.tensordot(w1, values, 1) / h, np.tensordot(w2, values, 1) / h**2


@pytest.mark.parametrize("limit", [2.0, 8.0, 50.0])
def test_saturation_matches_its_closed_form_and_finite_differences(limit):
    def closed_form(t):
        a = poly_value(A_POLY, t)
        return a / math.sqrt(1.0 + float(a @ a) / limit**2)

    got = saturate(poly_jet(A_POLY, T0, ORDER), limit)
    assert got.shape == (3,) and got.order == ORDER
    np.testing.assert_allclose(got.value, closed_form(T0), rtol=1e-14)
    assert float(np.linalg.norm(got.value)) < limit
    d1, d2 = central_differences(closed_form, T0)
    np.testing.assert_allclose(got.derivative_value(1), d1, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(got.derivative_value(2), d2, rtol=1e-6, atol=1e-7)


def test_saturation_with_infinite_limit_is_the_identity():
    a = poly_jet(A_POLY, T0, ORDER)
    assert saturate(a, math.inf) is a


def _R0l_jet(order):
    return rotation_about_axis(AXIS, poly_jet(ANGLE_POLY, T0, order))


def test_base_force_realises_F_d_minus_m_g_to_every_order():
    # Theorem 1: R0 F0 = F_d - m g, with R0 = R0l exp(phi hat(z1)); as series, order 2.
    F_d = poly_jet(F_POLY, T0, 2)
    base = base_attitude_from_force(PARAMETERS, _R0l_jet(2), F_d)
    gravity_force = np.array([0.0, 0.0, -PARAMETERS.total_mass * PARAMETERS.gravity])
    realised = base.R0 @ base.F0_B
    np.testing.assert_allclose(realised.c, (F_d - gravity_force).c, rtol=0, atol=1e-11)
    # F0 lies in span(z1, z1_perp), with the positive root along z1_perp.
    z1, z1_perp = PARAMETERS.z1, np.asarray(PARAMETERS.z1_perp, float)
    normal = np.cross(z1, z1_perp)
    np.testing.assert_allclose(base.F0_B.c @ normal, 0.0, atol=1e-12)
    assert float(base.F0_z1perp.value) > 0.0


def test_base_force_derivatives_match_finite_differences():
    def F0_B(t):
        R0l = rotation_about_axis(AXIS, Jet.constant(poly_value(ANGLE_POLY, t), 0))
        return base_force(PARAMETERS, R0l, Jet.constant(poly_value(F_POLY, t), 0)).F0_B.value

    got = base_force(PARAMETERS, _R0l_jet(ORDER), poly_jet(F_POLY, T0, ORDER))
    np.testing.assert_allclose(got.F0_B.value, F0_B(T0), rtol=1e-14)
    d1, d2 = central_differences(F0_B, T0)
    np.testing.assert_allclose(got.F0_B.derivative_value(1), d1, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(got.F0_B.derivative_value(2), d2, rtol=1e-6, atol=1e-6)


# ----- eq. (39)'s derivatives along the closed loop ---------------------------------------
P_D_POLY = np.array([[0.2, -0.1, 1.0], [0.5, 0.3, -0.2], [-0.4, 0.2, 0.1], [0.05, -0.1, 0.02],
                     [0.01, 0.02, -0.03]])
KP, KV, KI = np.array([36.0, 30.0, 25.0]), np.array([12.0, 11.0, 10.0]), np.array([20, 15, 10.0])
W_BODY = np.array([0.4, -0.7, 0.9])   # the base's constant body rate
R_START = rotation_about_axis([0.0, 0.6, 0.8], Jet.constant(0.3, 0)).value


def _locked(t, p, p_dot, integral, limit):
    R_WB = R_START @ rotation_about_axis(W_BODY / np.linalg.norm(W_BODY),
                                         Jet.constant(np.linalg.norm(W_BODY) * t, 0)).value
    p_d = poly_jet(P_D_POLY, t, ORDER).derivatives()
    R0l_d = rotation_about_axis(AXIS, poly_jet(ANGLE_POLY, t, 2))
    config = ControllerConfig(kp=KP.tolist(), kv=KV.tolist(), ki=KI.tolist(),
                              integral_limit=math.inf, integral_zone=math.inf,
                              acceleration_limit=limit)
    F_d = locked_force(PARAMETERS, config, m=PARAMETERS.total_mass, p=p, p_dot=p_dot,
                       R_WB=R_WB, w_WB_B=W_BODY, p_d=p_d, R0l_d=R0l_d, integral=integral,
                       time=t)
    return F_d, R_WB, p_d


def _closed_loop_rate(t, x, limit):
    """d/dt (p, p_dot, integral) when the commanded F0 acts: m p_ddot = R0 F0 + m g."""
    p, p_dot, integral = x[0:3], x[3:6], x[6:9]
    F_d, R_WB, p_d = _locked(t, p, p_dot, integral, limit)
    R0l_d = rotation_about_axis(AXIS, Jet.constant(poly_value(ANGLE_POLY, t), 0))
    F0_B = base_force(PARAMETERS, R0l_d, F_d.truncate(0)).F0_B.value
    p_ddot = R_WB @ F0_B / PARAMETERS.total_mass + [0.0, 0.0, -PARAMETERS.gravity]
    return np.concatenate([p_dot, p_ddot, p - p_d[0]])


def _flow(t0, x0, t1, limit, steps=40):
    """x(t1) from x(t0) by classical RK4 (steps of (t1 - t0) / steps)."""
    x, t, h = np.array(x0, float), t0, (t1 - t0) / steps
    for _ in range(steps):
        k1 = _closed_loop_rate(t, x, limit)
        k2 = _closed_loop_rate(t + h / 2, x + h / 2 * k1, limit)
        k3 = _closed_loop_rate(t + h / 2, x + h / 2 * k2, limit)
        k4 = _closed_loop_rate(t + h, x + h * k3, limit)
        x, t = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
    return x


@pytest.mark.parametrize("limit", [8.0, math.inf])
def test_locked_force_derivatives_follow_the_closed_loop(limit):
    # F_d's jet predicts F_d_dot and F_d_ddot along m p_ddot = R0 F0 + m g (eq. 3) with the
    # commanded F0 of eq. (16): check them against F_d on the integrated closed loop.
    x0 = np.concatenate([[0.5, -0.3, 1.2], [0.4, 0.1, -0.6], [0.02, -0.01, 0.03]])
    h = 2e-3
    states = {k: _flow(T0, x0, T0 + k * h, limit) if k else x0 for k in range(-3, 4)}

    def F_d_along(t):
        k = int(round((t - T0) / h))
        x = states[k]
        return _locked(t, x[0:3], x[3:6], x[6:9], limit)[0].value

    got = _locked(T0, x0[0:3], x0[3:6], x0[6:9], limit)[0]
    assert got.order == 2
    d1, d2 = central_differences(F_d_along, T0, h)
    np.testing.assert_allclose(got.derivative_value(1), d1, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got.derivative_value(2), d2, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_the_plans_force_is_the_locked_law_on_its_reference(n):
    """The plan's F_d = m p_ddot (eq. 14, planning.flatness.reference_from_y2) is what
    the locked law (39) commands on the plan's own reference: zero error, zero integral,
    the base at the plan's attitude and body rate, with every ControllerConfig field
    drawn. The value against the plan's R0 F0 + m g (Theorem 1), the derivatives
    along the closed loop against m p^(3), m p^(4) of the plan's COM: a feed-forward term
    the law gains and the plan does not (or the converse) fails here. Tolerance: the
    law's feedback of the round-off of p_ddot (|kp| ~ 1e2 times 1e-15 relative)."""
    from drake_aerial.planning.flatness import flat_output_to_y2, reference_from_y2
    from drake_aerial.planning.trajectories import FlatOutput
    rng = np.random.default_rng(900 + n)
    parameters = random_arm(rng, n)
    m, g_W = parameters.total_mass, np.array([0.0, 0.0, -parameters.gravity])
    for _ in range(10):
        flat = FlatOutput(t=0.3, R_t=random_rotation_jet(rng, order=4),
                          p_t=Jet.from_derivatives(rng.normal(size=(5, 3))),
                          r_rest=Jet.from_derivatives(0.3 * rng.normal(size=(5, n - 1))))
        y2 = flat_output_to_y2(parameters, flat)
        reference = reference_from_y2(parameters, y2, time=flat.t)
        p_d = reference.p_com.derivatives()
        config = random_config(rng, ControllerConfig, n)
        F_d = locked_force(parameters, config, m=m, p=p_d[0], p_dot=p_d[1],
                           R_WB=reference.R_WB, w_WB_B=reference.w_WB_B, p_d=p_d,
                           R0l_d=reference.R0l)
        scale = m * float(np.abs(p_d).max()) + 1.0
        np.testing.assert_allclose(F_d.value, reference.R_WB @ reference.F0_B + m * g_W,
                                   rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(F_d.derivative_value(1), m * p_d[3], rtol=0,
                                   atol=1e-11 * scale)
        np.testing.assert_allclose(F_d.derivative_value(2), m * p_d[4], rtol=0,
                                   atol=1e-11 * scale)
