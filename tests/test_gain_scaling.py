"""Gains scaled to a robot of its own (control.gain_scaling), checked against the shape
system's mass matrix from MultibodyPlant's kinetic energy, the closed-form channel poles
and the eigenvalues of the coupled linearised loop."""

import math

import numpy as np
import pytest

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.gain_scaling import (
    ChannelInertias, channel_poles, condition_28, damping_ratio, natural_frequency,
    reference_channels, scaled_gains, shape_mass_matrix)
from drake_aerial.model.layouts import inertial_factors_layout
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.scenario import load_scenario
from drake_aerial.validation import BadInputError
from helpers import random_rotation
from own_robots import kinetic_energy_mass_matrix, paper_start_q, wrist_arm

EPS = np.finfo(float).eps


def paper_config() -> ControllerConfig:
    return load_scenario(scenario_name="paper").controller


def random_q(rng, parameters):
    return StateLayout.make_q(random_rotation(rng) if rng.uniform() < 0.5 else np.eye(3),
                              rng.normal(size=3), rng.uniform(-0.8, 0.8, parameters.n))


def roundoff(M_f) -> float:
    """The relative round-off of inverting M_f and of its blocks' eigenvalues: a few
    eps per unit of condition number."""
    return 10.0 * EPS * np.linalg.cond(M_f)


def test_shape_mass_matrix_is_the_plants_kinetic_energy():
    rng = np.random.default_rng(0)
    for n in (2, 4):
        parameters = wrist_arm(rng, n)
        q = random_q(rng, parameters)
        M_f = shape_mass_matrix(parameters, q)
        M_ke = kinetic_energy_mass_matrix(make_plant(parameters), q, parameters.z1)
        # Polarisation subtracts energies of size |M| to get entries down to the wrist's.
        assert np.abs(M_f - M_ke).max() < 100 * EPS * np.abs(M_f).max()


def test_the_paper_model_keeps_the_papers_gains():
    p, q, config = paper_parameters(), paper_start_q(), paper_config()
    gains = scaled_gains(p, q, p, q, config)
    for name in ("kp", "kv", "ki", "k_r", "k_rdot", "ki_r"):
        np.testing.assert_allclose(getattr(gains, name), getattr(config, name), rtol=1e-12)
    for name in ("k_xi", "k_omega"):
        assert getattr(gains, name) == pytest.approx(getattr(config, name), rel=1e-12)
    assert gains.acceleration_limit == config.acceleration_limit
    assert gains.lag_compensation_lead == config.lag_compensation_lead


@pytest.mark.parametrize("c", [3.0, 0.37])
def test_inertias_scaled_by_c_scale_the_shape_gains_by_c(c):
    rng = np.random.default_rng(1)
    paper, config = paper_parameters(), paper_config()
    for parameters in (paper, wrist_arm(rng, 4)):
        q = paper_start_q() if parameters.n == 2 else random_q(rng, parameters)
        heavier = parameters.scaled([c] * inertial_factors_layout(parameters.n).size)
        base = scaled_gains(parameters, q, paper, paper_start_q(), config)
        gains = scaled_gains(heavier, q, paper, paper_start_q(), config)
        tolerance = roundoff(shape_mass_matrix(parameters, q))
        for name in ("k_r", "k_rdot", "ki_r"):
            np.testing.assert_allclose(getattr(gains, name), c * np.asarray(getattr(base, name)),
                                       rtol=tolerance)
        for name in ("k_xi", "k_omega"):
            assert getattr(gains, name) == pytest.approx(c * getattr(base, name), rel=tolerance)
        # The locked law's gains are per unit mass: they carry over, bit for bit.
        for name in ("kp", "kv", "ki"):
            assert getattr(gains, name) == getattr(config, name)


def _inertias_from_energy(parameters, q) -> ChannelInertias:
    """The channel inertias computed here from the plant's kinetic energy: the attitude
    block's principal ones and 1 / (M_f^-1)_jj."""
    M = kinetic_energy_mass_matrix(make_plant(parameters), q, parameters.z1)
    M_inv = np.linalg.inv(M)
    return ChannelInertias(attitude=np.linalg.eigvalsh(np.linalg.inv(M_inv[:3, :3])),
                           joints=1.0 / np.diag(M_inv)[3:])


@pytest.mark.parametrize("seed, n", [(2, 3), (3, 4), (4, 5)])
def test_every_channel_keeps_the_references_poles(seed, n):
    rng = np.random.default_rng(seed)
    parameters, paper, config = wrist_arm(rng, n), paper_parameters(), paper_config()
    q = random_q(rng, parameters)
    gains = scaled_gains(parameters, q, paper, paper_start_q(), config)
    own = _inertias_from_energy(parameters, q)
    reference = _inertias_from_energy(paper, paper_start_q())
    tolerance = roundoff(kinetic_energy_mass_matrix(make_plant(parameters), q, parameters.z1))
    channels = reference_channels(n, paper.n)
    k_r, k_rdot, ki_r = (np.asarray(getattr(config, name))[channels]
                         for name in ("k_r", "k_rdot", "ki_r"))
    # Natural frequency sqrt(k / I) and damping ratio, channel by channel.
    np.testing.assert_allclose(natural_frequency(own.joints, gains.k_r),
                               natural_frequency(reference.joints[channels], k_r),
                               rtol=tolerance)
    np.testing.assert_allclose(damping_ratio(own.joints, gains.k_r, gains.k_rdot),
                               damping_ratio(reference.joints[channels], k_r, k_rdot),
                               rtol=tolerance)
    for j in range(n):  # the three poles of each joint channel with its integral
        poles = channel_poles(own.joints[j], gains.k_r[j], gains.k_rdot[j], gains.ki_r[j])
        expected = channel_poles(reference.joints[channels[j]], k_r[j], k_rdot[j], ki_r[j])
        # Distinct roots: np.roots is backward stable, the roots' error round-off over
        # their relative separation.
        separation = np.min(np.abs(np.diff(expected))) / np.abs(expected).max()
        np.testing.assert_allclose(poles, expected, rtol=tolerance / separation)
    # The attitude: its fastest axis is the reference's fastest, no axis is faster.
    fastest = channel_poles(reference.attitude[0], config.k_xi, config.k_omega)
    np.testing.assert_allclose(channel_poles(own.attitude[0], gains.k_xi, gains.k_omega),
                               fastest, rtol=tolerance)
    frequencies = natural_frequency(own.attitude, gains.k_xi)
    assert np.all(frequencies <= natural_frequency(reference.attitude[0], config.k_xi)
                  * (1 + tolerance))


def _state_matrix(M, k_gamma, k_mu):
    """The linearised closed loop (29), M x'' + k_mu x' + k_gamma x = 0, first order."""
    size = len(M)
    return np.block([[np.zeros((size, size)), np.eye(size)],
                     [-np.linalg.solve(M, k_gamma), -np.linalg.solve(M, k_mu)]])


def test_the_coupled_loop_matches_the_channels_on_average():
    """With 1 / (M_f^-1)_ii as the channels' inertias, the coupled loop's poles sum to
    the channels' (-sum k_mu,i / I_i), its undamped frequencies squared to theirs;
    M_f's diagonal would not."""
    rng = np.random.default_rng(5)
    parameters = wrist_arm(rng, 5)
    q = random_q(rng, parameters)
    gains = scaled_gains(parameters, q, paper_parameters(), paper_start_q(), paper_config())
    n = parameters.n
    M = kinetic_energy_mass_matrix(make_plant(parameters), q, parameters.z1)
    k_gamma, k_mu = gains.k_gamma(n), gains.k_mu(n)
    own = _inertias_from_energy(parameters, q)
    inertias = np.concatenate([own.attitude, own.joints])
    stiffness = np.concatenate([[gains.k_xi] * 3, gains.k_r])
    damping = np.concatenate([[gains.k_omega] * 3, gains.k_rdot])
    A = _state_matrix(M, k_gamma, k_mu)
    poles = np.linalg.eigvals(A)
    squared = np.linalg.eigvals(np.linalg.solve(M, k_gamma))
    # A backward-stable eigen solve moves each eigenvalue by about eps |A|; the channels'
    # sums come from inverting M (its condition number).
    def within(value, expected, matrix):
        error = 10.0 * len(matrix) * EPS * np.linalg.norm(matrix)
        return abs(value - expected) <= error + roundoff(M) * abs(expected)
    assert within(poles.sum().real, -np.sum(damping / inertias), A)
    assert within(squared.sum().real, np.sum(stiffness / inertias), np.linalg.solve(M, k_gamma))
    diagonal = np.concatenate([np.linalg.eigvalsh(M[:3, :3]), np.diag(M)[3:]])
    assert np.sum(damping / diagonal) < 0.9 * np.sum(damping / inertias)


def test_condition_28_is_invariant_under_uniform_scaling():
    rng = np.random.default_rng(6)
    parameters, paper, config = wrist_arm(rng, 3), paper_parameters(), paper_config()
    q0 = random_q(rng, parameters)
    times = np.linspace(0.0, 1.0, 21)
    rows = np.tile(q0, (len(times), 1))
    rows[:, 7:] += 0.5 * np.sin(2.0 * math.pi * times)[:, None] * rng.normal(size=3)
    gains = scaled_gains(parameters, q0, paper, paper_start_q(), config)
    at_rest = condition_28(parameters, gains, times, np.tile(q0, (len(times), 1)))
    # At rest M_f_dot is the round-off of M_f (eps |M_f|) over the time step.
    resting = 10.0 * EPS * np.abs(shape_mass_matrix(parameters, q0)).max() / times[1]
    assert abs(at_rest["half_max_eig_M_f_dot"]) <= resting and at_rest["holds"]
    moving = condition_28(parameters, gains, times, rows)
    c = 2.5
    heavier = parameters.scaled([c] * inertial_factors_layout(3).size)
    heavier_gains = scaled_gains(heavier, q0, paper, paper_start_q(), config)
    scaled = condition_28(heavier, heavier_gains, times, rows)
    tolerance = roundoff(shape_mass_matrix(parameters, q0))
    assert moving["half_max_eig_M_f_dot"] > 0
    assert scaled["half_max_eig_M_f_dot"] == pytest.approx(
        c * moving["half_max_eig_M_f_dot"], rel=tolerance)
    assert scaled["k_mu_min"] == pytest.approx(c * moving["k_mu_min"], rel=tolerance)


def test_bad_input():
    p = paper_parameters()
    with pytest.raises(BadInputError, match="q has shape"):
        scaled_gains(p, np.zeros(3), p, paper_start_q(), paper_config())
    with pytest.raises(BadInputError, match="k_r"):
        scaled_gains(p, paper_start_q(), p, paper_start_q(), ControllerConfig(k_r=[1, 2, 3]))
