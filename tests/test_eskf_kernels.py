"""The compiled error-state filter (sensing/eskf_kernels.py) against its readable
definitions (sensing/eskf.py, math/so3.py) on random filter states, inputs and poses.

The kernels run the same operations in the same order, the matrix products and solves
through BLAS and LAPACK: where SciPy's libraries (numba's) are numpy's, the results are
the same bits; where they differ, by the round-off of those products. The tolerances are
that round-off's first-order bound: a product of a row and a column of length n
accumulates at most gamma_n = n eps / (1 - n eps) relative to the product of their
magnitudes (Higham, Accuracy and Stability, Sec. 3.5), here bounded through the
operands' largest entries.
"""

import math

import numpy as np
import pytest

from drake_aerial.math.so3 import exp_so3, log_so3, rotation_from_quaternion
from drake_aerial.sensing import eskf, eskf_kernels
from drake_aerial.sensing.layouts import ERROR, IMU_SAMPLE, INPUT_MODEL, NOMINAL

EPS = np.finfo(float).eps
N = ERROR.size
GRAVITY = np.array([0.0, 0.0, -9.81])
NOISE = eskf.ProcessNoise(2e-3, 3e-2, 5e-5, 1e-3)


def gamma(n: int) -> float:
    return n * EPS / (1.0 - n * EPS)


def assert_within(got, expected, bound):
    """|got - expected| <= bound entrywise (bound an array)."""
    excess = np.abs(np.asarray(got) - np.asarray(expected)) - bound
    assert np.all(excess <= 0), f"off by up to {excess.max():.3g} beyond the bound"


def random_rotation_vector(rng, scale=1.0):
    return scale * rng.standard_normal(3)


def random_nominal(rng):
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    return NOMINAL.pack(p_WB=rng.standard_normal(3), v_WB_W=rng.standard_normal(3),
                        quaternion_WB=q if q[0] >= 0 else -q,
                        gyro_bias=1e-3 * rng.standard_normal(3),
                        accel_bias=1e-2 * rng.standard_normal(3))


def random_covariance(rng):
    A = rng.standard_normal((N, N)) * np.logspace(-4, -1, N)
    return A @ A.T + 1e-10 * np.eye(N)


def random_model(rng):
    return INPUT_MODEL.pack(w_WB_B=rng.standard_normal(3),
                            specific_force_B=-GRAVITY + rng.standard_normal(3),
                            w_rate=10 * rng.standard_normal(3),
                            specific_force_rate=10 * rng.standard_normal(3))


CASES = [np.random.default_rng(seed) for seed in range(25)]


@pytest.mark.parametrize("rng", CASES)
def test_the_so3_maps_are_the_definitions(rng):
    xi = random_rotation_vector(rng, scale=rng.choice([1e-5, 0.3, 3.0]))
    # exp: I + a K + b K^2, entries of K up to |xi|: the 3-term products' gamma_3.
    scale = 1.0 + abs(xi).max() + abs(xi).max() ** 2
    np.testing.assert_allclose(eskf_kernels.exp_so3(xi), exp_so3(xi), rtol=0,
                               atol=4 * gamma(3) * scale)
    R = exp_so3(xi)
    # log: Shepperd's quaternion (sums of three entries) then atan2: a few eps of |xi|,
    # amplified by 1 / |v| near the identity (bounded here by the test's smallest angle).
    np.testing.assert_allclose(eskf_kernels.log_so3(R), log_so3(R), rtol=0,
                               atol=64 * EPS * max(1.0, np.linalg.norm(xi)))
    q = rng.standard_normal(4)
    np.testing.assert_array_equal(eskf_kernels.rotation_from_quaternion(q),
                                  rotation_from_quaternion(q))  # scalar arithmetic only
    phi = random_rotation_vector(rng, scale=0.01)
    q /= np.linalg.norm(q)
    np.testing.assert_allclose(eskf_kernels.quaternion_times_rotation(q, phi),
                               eskf.quaternion_times_rotation(q, phi), rtol=0,
                               atol=8 * gamma(4))


@pytest.mark.parametrize("rng", CASES)
def test_the_propagation_is_the_definition(rng):
    nominal, covariance, model = random_nominal(rng), random_covariance(rng), random_model(rng)
    dt = float(rng.choice([1e-3, 4e-3, 1.7e-4]))
    expected_nominal, expected_covariance = eskf.propagate(nominal, covariance, model, dt,
                                                           GRAVITY, NOISE)
    got_nominal, got_covariance = eskf_kernels.propagate(
        nominal, covariance, model, dt, GRAVITY, NOISE.covariance(dt))
    # (F P) F^T rounds by at most 2 gamma_15 |F| |P| |F|^T to first order, an entry of
    # which is at most max|P| times the product of two of F's absolute row sums; F is
    # I + O(dt) and its row sums are below 2 at these steps. Then + Q rounds once.
    product = 4 * np.abs(covariance).max()
    bound = 2 * gamma(N) * product + EPS * (product + np.abs(NOISE.covariance(dt)).max())
    np.testing.assert_allclose(got_covariance, expected_covariance, rtol=0, atol=bound)
    # The nominal: a few 3-term products of magnitudes up to |v| + |a| dt.
    magnitude = 1.0 + np.abs(nominal).max() + np.abs(model).max()
    np.testing.assert_allclose(got_nominal, expected_nominal, rtol=0,
                               atol=16 * gamma(3) * magnitude)
    np.testing.assert_allclose(eskf_kernels.propagate_nominal(nominal, model, dt, GRAVITY),
                               eskf.propagate_nominal(nominal, model, dt, GRAVITY), rtol=0,
                               atol=16 * gamma(3) * magnitude)


@pytest.mark.parametrize("rng", CASES)
def test_the_pose_correction_is_the_definition(rng):
    nominal, covariance = random_nominal(rng), random_covariance(rng)
    position_std, attitude_std = 1e-3, 3.5e-3
    R = rotation_from_quaternion(NOMINAL.block(nominal, "quaternion_WB"))
    p_m = NOMINAL.block(nominal, "p_WB") + 1e-3 * rng.standard_normal(3)
    R_m = R @ exp_so3(3e-3 * rng.standard_normal(3))
    expected = eskf.correct_pose(nominal, covariance, p_m, R_m, position_std, attitude_std)
    measured = eskf.pose_noise_covariance(position_std, attitude_std)
    got = eskf_kernels.correct_pose(nominal, covariance, p_m, R_m, measured)
    # S = H P H^T + M is solved (LU): its rounding is kappa(S) gamma_6 relative; every
    # later product is as in the propagation (gamma_15 of the operands' magnitudes).
    S = covariance[np.ix_(eskf._POSE_ROWS, eskf._POSE_ROWS)] + measured
    kappa = np.linalg.cond(S)
    np.testing.assert_allclose(got[2], expected[2], rtol=0, atol=64 * EPS)   # y
    np.testing.assert_allclose(got[3], expected[3], rtol=8 * kappa * gamma(6))  # NIS
    relative = 8 * kappa * gamma(N)
    # The correction dx = K y, K = P H^T S^-1: each entry off by at most `relative` of
    # (|K| |y|)_i, then added to the nominal (one rounding of it); the quaternion is
    # turned by dx's attitude part and normalised (4-term products).
    K = np.linalg.solve(S, covariance[eskf._POSE_ROWS, :]).T
    dx_magnitude = np.abs(K) @ np.abs(expected[2])
    additive = np.ones(NOMINAL.size, bool)
    additive[NOMINAL.slice("quaternion_WB")] = False
    error_index = np.r_[ERROR.slice("p_WB"), ERROR.slice("v_WB_W"),
                        ERROR.slice("gyro_bias"), ERROR.slice("accel_bias")]
    assert_within(got[0][additive], expected[0][additive],
                  2 * EPS * np.abs(nominal[additive]) + relative * dx_magnitude[error_index])
    np.testing.assert_allclose(
        NOMINAL.block(got[0], "quaternion_WB"), NOMINAL.block(expected[0], "quaternion_WB"),
        rtol=0, atol=8 * gamma(4) + relative * dx_magnitude[ERROR.slice("theta_B")].max())
    np.testing.assert_allclose(got[1], expected[1], rtol=0,
                               atol=relative * np.abs(covariance).max())


@pytest.mark.parametrize("rng", CASES[:5])
def test_the_input_line_and_the_rate_are_the_definitions(rng):
    previous = IMU_SAMPLE.pack(w_WB_B=rng.standard_normal(3),
                               specific_force_B=rng.standard_normal(3), sample_time=0.25)
    sample = IMU_SAMPLE.pack(w_WB_B=rng.standard_normal(3),
                             specific_force_B=rng.standard_normal(3), sample_time=0.251)
    # Elementwise differences and quotients: the same bits.
    np.testing.assert_array_equal(eskf_kernels.input_model(sample, previous),
                                  eskf.input_model(sample, previous))
    none = previous.copy()
    none[IMU_SAMPLE.offset("sample_time")] = -math.inf
    np.testing.assert_array_equal(eskf_kernels.input_model(sample, none),
                                  eskf.input_model(sample, None))
    nominal = random_nominal(rng)
    R = rotation_from_quaternion(NOMINAL.block(nominal, "quaternion_WB"))
    expected = R @ (sample[:3] - NOMINAL.block(nominal, "gyro_bias"))
    np.testing.assert_allclose(eskf_kernels.angular_velocity_W(nominal, sample[:3]),
                               expected, rtol=0,
                               atol=2 * gamma(3) * np.abs(sample[:3]).max() * 2)
