"""The shape law (27): the closed-loop identity (29) against MultibodyPlant's forward
dynamics, and its ingredients (P from the tangent map (10), the rate of omega_e)."""

import numpy as np
import pytest

from drake_aerial.control import hybrid
from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.shape import desired_attitude, shape_law
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.jet import Jet, hat
from drake_aerial.math.so3 import (
    exp_so3, f_theta_dot, lemma1_decompose, lemma1_rate_gradient,
    lemma1_rate_gradient_dot)
from drake_aerial.model.plant import StateLayout, make_plant
from helpers import MODELS, plant_acceleration, random_rotation


def _random_rotation_jet(rng, order=2):
    """R exp(hat(w(t))) with w(0) = 0, a valid rotation jet (series of the exponential)."""
    w = Jet.from_derivatives(np.vstack([np.zeros(3), rng.normal(size=(order, 3))]))
    E = term = Jet.constant(np.eye(3), order)
    for k in range(1, order + 1):
        term = term @ hat(w) / k
        E = E + term
    return random_rotation(rng) @ E


@pytest.mark.parametrize("model", sorted(MODELS))
def test_closed_loop_identity_29(model):
    """M_f mu_f_e_dot = -k_gamma gamma_e - k_mu mu_f_e, mu_dot from the plant."""
    parameters = MODELS[model]()
    n = parameters.n
    config = ControllerConfig(k_r=[1.0 + i for i in range(n)],
                              k_rdot=[0.1 * (i + 1) for i in range(n)])
    plant = make_plant(parameters)
    decomposition = DynamicsDecomposition(plant, n)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(100):
        R_WB = random_rotation(rng)
        q = StateLayout.make_q(R_WB, rng.normal(size=3), rng.normal(size=n))
        v = rng.normal(size=6 + n)
        d = decomposition.evaluate(q, v)
        F_d = Jet.from_derivatives(rng.normal(size=(3, 3)) * 5 + [0, 0, 20])
        desired = desired_attitude(parameters, _random_rotation_jet(rng), F_d)
        _, phi = lemma1_decompose(R_WB, parameters.z1)
        q_e = hybrid.lifted_quaternion(desired.R0_d.T @ R_WB, rng.normal(size=4))
        base = desired.base
        F0_B = (float(base.F0_z1.value) * parameters.z1
                + float(base.F0_z1perp.value) * np.asarray(parameters.z1_perp))
        law = shape_law(parameters, config, d, r=q[7:], rdot=v[6:], phi=phi, q_e=q_e,
                        desired=desired, r_f_d=rng.normal(size=(3, n)), F0_B=F0_B)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        vdot = plant_acceleration(plant, context, R_WB, F0_B, law.tau0, law.tau_r)
        mu_dot = np.concatenate([R_WB.T @ vdot[0:3], vdot[6:]])
        mu_f_dot = np.linalg.solve(law.P, mu_dot - law.P_dot_mu_f)
        mu_f_e_dot = mu_f_dot + law.feedforward_rate
        right = -config.k_gamma(n) @ law.gamma_e - config.k_mu(n) @ law.mu_f_e
        residual = law.M_f @ mu_f_e_dot - right
        worst = max(worst, np.abs(residual).max() / max(1.0, np.abs(right).max()))
    assert worst <= 1e-9


def test_P_is_the_tangent_map_10_and_its_rate():
    """phi_dot = a(R0)^T w0 equals eq. (10); a_dot matches a finite difference."""
    rng = np.random.default_rng(8)
    z = np.array([0.0, -1.0, 0.0])
    for _ in range(50):
        R, w = random_rotation(rng), rng.normal(size=3)
        assert lemma1_rate_gradient(R, z) @ w == pytest.approx(
            f_theta_dot(R @ hat(w), R, z), rel=1e-10, abs=1e-12)
        h = 1e-6
        fd = (lemma1_rate_gradient(R @ exp_so3(h * w), z)
              - lemma1_rate_gradient(R @ exp_so3(-h * w), z)) / (2 * h)
        np.testing.assert_allclose(lemma1_rate_gradient_dot(R, w, z), fd, rtol=1e-6,
                                   atol=1e-8)


def test_feedforward_rate_is_the_derivative_of_omega_e():
    """w_e = w0 - R_e^T w0_d has rate mu_f_dot[:3] + w (the w of eq. 27): FD along
    smooth R0(t), R0,d(t)."""
    rng = np.random.default_rng(9)
    for _ in range(20):
        R0, Rd = random_rotation(rng), random_rotation(rng)
        w0, w0_dot, wd, wd_dot = rng.normal(size=(4, 3))

        def at(t):
            R0_t = R0 @ exp_so3(t * w0 + 0.5 * t * t * w0_dot)
            Rd_t = Rd @ exp_so3(t * wd + 0.5 * t * t * wd_dot)
            w0_t = w0 + t * w0_dot  # body rates of these curves to first order in t
            wd_t = wd + t * wd_dot
            return R0_t, Rd_t, w0_t, wd_t

        def omega_e(t):
            R0_t, Rd_t, w0_t, wd_t = at(t)
            return w0_t - (Rd_t.T @ R0_t).T @ wd_t

        h = 1e-5
        numeric = (omega_e(h) - omega_e(-h)) / (2 * h)
        R_e = Rd.T @ R0
        exact = w0_dot + hat(w0) @ R_e.T @ wd - R_e.T @ wd_dot
        np.testing.assert_allclose(numeric, exact, rtol=1e-6, atol=1e-7)
