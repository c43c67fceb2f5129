"""The error-state Kalman filter of the base on SE(3) x velocity x IMU biases: the
nominal state (p, v, R, b_g, b_a) propagated with the IMU's samples, its 15-dimensional
error (dp, dv, dtheta, db_g, db_a) with R_true = R exp(hat(dtheta)), and the correction
by a pose measurement. Pure numpy on the packed vectors of ``sensing.layouts``: these are
the definitions; ``eskf_kernels`` compiles the ones the filter's ticks run.

The input over an interval is the line through the last two IMU samples (INPUT_MODEL),
and the step is the midpoint rule on it: second order in the IMU period h (the global
error is O(h^2); tests/test_state_estimator.py derives its constant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_aerial.math.so3 import exp_so3, hat, log_so3, rotation_from_quaternion
from drake_aerial.sensing.layouts import ERROR, INPUT_MODEL, NOMINAL

_P, _V, _Q = NOMINAL.slice("p_WB"), NOMINAL.slice("v_WB_W"), NOMINAL.slice("quaternion_WB")
_BG, _BA = NOMINAL.slice("gyro_bias"), NOMINAL.slice("accel_bias")
_EP, _EV, _ET = ERROR.slice("p_WB"), ERROR.slice("v_WB_W"), ERROR.slice("theta_B")
_EBG, _EBA = ERROR.slice("gyro_bias"), ERROR.slice("accel_bias")
_UW, _UF = INPUT_MODEL.slice("w_WB_B"), INPUT_MODEL.slice("specific_force_B")
_UWR, _UFR = INPUT_MODEL.slice("w_rate"), INPUT_MODEL.slice("specific_force_rate")
_EYE3 = np.eye(3)
#: The rows of the error state a pose measures: (dp, dtheta).
_POSE_ROWS = np.r_[_EP, _ET]


@dataclass(frozen=True)
class ProcessNoise:
    """The IMU's continuous noise model, as the filter assumes it: white-noise densities
    (rad/s/sqrt(Hz), m/s^2/sqrt(Hz)) and bias random walks (rad/s^2/sqrt(Hz),
    m/s^3/sqrt(Hz))."""
    gyro_noise_density: float
    accel_noise_density: float
    gyro_bias_random_walk: float
    accel_bias_random_walk: float

    def covariance(self, dt: float) -> np.ndarray:
        """Q of one step of dt: each density squared times dt, on (dv, dtheta, db_g,
        db_a); none on dp (it enters through dv, to first order in dt)."""
        diagonal = np.zeros(ERROR.size)
        squared = self.squared_densities()
        for block, value in zip((_EV, _ET, _EBG, _EBA), squared):
            diagonal[block] = value * dt
        return np.diag(diagonal)

    def squared_densities(self) -> np.ndarray:
        """The densities squared, in the order ``covariance`` puts them on (dv, dtheta,
        db_g, db_a): accelerometer, gyroscope, gyroscope walk, accelerometer walk."""
        return np.array([self.accel_noise_density ** 2, self.gyro_noise_density ** 2,
                         self.gyro_bias_random_walk ** 2, self.accel_bias_random_walk ** 2])


def pose_noise_covariance(position_std: float, attitude_std: float) -> np.ndarray:
    """The 6 x 6 covariance of a pose measurement's noise (n_p, n_theta)."""
    return np.diag(np.r_[np.full(3, position_std ** 2), np.full(3, attitude_std ** 2)])


def input_model(sample, previous=None) -> np.ndarray:
    """The line through the IMU samples ``previous`` and ``sample`` (IMU_SAMPLE vectors;
    w_WB_B and specific_force_B first, the time last), from the time of ``sample`` on: its
    value there and its rate. Without a previous sample the rate is 0 (the sample held)."""
    sample = np.asarray(sample, dtype=float)
    model = np.zeros(INPUT_MODEL.size)
    model[:6] = sample[:6]
    if previous is not None:
        elapsed = sample[6] - previous[6]
        model[6:] = (sample[:6] - np.asarray(previous[:6], dtype=float)) / elapsed
    return model


def shift_model(model, dt: float) -> np.ndarray:
    """The same line, read from dt later."""
    shifted = np.array(model, dtype=float)
    shifted[:6] += dt * shifted[6:]
    return shifted


def _midpoint(nominal, model, dt, gravity_W):
    """The step's midpoint quantities: the bias-corrected rate and specific force there
    (the model's line at dt / 2), the rotation vector of the step, R at the start and at
    the midpoint, and the acceleration a = R_mid f_mid + g."""
    half = 0.5 * dt
    w_mid = model[_UW] + half * model[_UWR] - nominal[_BG]
    f_mid = model[_UF] + half * model[_UFR] - nominal[_BA]
    phi = w_mid * dt
    R = rotation_from_quaternion(nominal[_Q])
    R_mid = R @ exp_so3(0.5 * phi)
    return w_mid, f_mid, phi, R, R_mid, R_mid @ f_mid + gravity_W


def propagate_nominal(nominal, model, dt: float, gravity_W) -> np.ndarray:
    """The nominal state dt later (midpoint rule): R' = R exp(hat(w_mid dt)),
    v' = v + a dt, p' = p + v dt + a dt^2 / 2, the biases held."""
    _, _, phi, _, _, a = _midpoint(nominal, model, dt, gravity_W)
    return _advanced(nominal, phi, a, dt)


def _advanced(nominal, phi, a, dt) -> np.ndarray:
    out = np.array(nominal, dtype=float)
    out[_P] = nominal[_P] + nominal[_V] * dt + (0.5 * dt * dt) * a
    out[_V] = nominal[_V] + a * dt
    out[_Q] = quaternion_times_rotation(nominal[_Q], phi)
    return out


def propagate(nominal, covariance, model, dt: float, gravity_W, noise: ProcessNoise):
    """(nominal, covariance) dt later: the nominal by ``propagate_nominal``, the error
    covariance by P' = F P F^T + Q with F the error dynamics' transition over the step
    (first order in dt, the linearisation at the midpoint)."""
    w_mid, f_mid, phi, _, R_mid, a = _midpoint(nominal, model, dt, gravity_W)
    F = np.eye(ERROR.size)
    Rf = R_mid @ hat(f_mid)
    F[_EP, _EV] = _EYE3 * dt
    F[_EP, _ET] = -0.5 * dt * dt * Rf
    F[_EP, _EBA] = -0.5 * dt * dt * R_mid
    F[_EV, _ET] = -dt * Rf
    F[_EV, _EBA] = -dt * R_mid
    F[_ET, _ET] = exp_so3(-phi)
    F[_ET, _EBG] = -_EYE3 * dt
    covariance = F @ covariance @ F.T + noise.covariance(dt)
    return _advanced(nominal, phi, a, dt), covariance


def correct_pose(nominal, covariance, p_m, R_m, position_std: float,
                 attitude_std: float):
    """The Kalman correction by a pose measurement (p_m, R_m) = (p + n_p, R exp(hat(n_theta)))
    with n_p, n_theta of standard deviations ``position_std``, ``attitude_std``: the
    innovation y = (p_m - p, log(R^T R_m)), the gain K = P H^T S^-1, the error estimate
    K y injected into the nominal state and the covariance updated in Joseph's form, then
    reset to the new nominal (dtheta's frame turned by the injected rotation). Returns
    (nominal, covariance, y, y^T S^-1 y)."""
    R = rotation_from_quaternion(nominal[_Q])
    y = np.concatenate([np.asarray(p_m, float) - nominal[_P], log_so3(R.T @ R_m)])
    measured = pose_noise_covariance(position_std, attitude_std)
    S = covariance[np.ix_(_POSE_ROWS, _POSE_ROWS)] + measured
    S_inverse_y = np.linalg.solve(S, y)
    K = np.linalg.solve(S, covariance[_POSE_ROWS, :]).T    # P H^T S^-1 (S symmetric)
    dx = K @ y
    I_KH = np.eye(ERROR.size)
    I_KH[:, _POSE_ROWS] -= K
    covariance = I_KH @ covariance @ I_KH.T + K @ measured @ K.T
    out = np.array(nominal, dtype=float)
    out[_P] += dx[_EP]
    out[_V] += dx[_EV]
    out[_Q] = quaternion_times_rotation(nominal[_Q], dx[_ET])
    out[_BG] += dx[_EBG]
    out[_BA] += dx[_EBA]
    G = np.eye(ERROR.size)
    G[_ET, _ET] = _EYE3 - 0.5 * hat(dx[_ET])
    covariance = G @ covariance @ G.T
    return out, 0.5 * (covariance + covariance.T), y, float(y @ S_inverse_y)


def error_state(truth, estimate) -> np.ndarray:
    """truth - estimate as an ERROR vector (the attitude's log(R_est^T R_true)), both
    NOMINAL vectors."""
    truth, estimate = np.asarray(truth, float), np.asarray(estimate, float)
    error = np.empty(ERROR.size)
    error[_EP] = truth[_P] - estimate[_P]
    error[_EV] = truth[_V] - estimate[_V]
    error[_ET] = log_so3(rotation_from_quaternion(estimate[_Q]).T
                         @ rotation_from_quaternion(truth[_Q]))
    error[_EBG] = truth[_BG] - estimate[_BG]
    error[_EBA] = truth[_BA] - estimate[_BA]
    return error


def quaternion_times_rotation(q, phi) -> np.ndarray:
    """The unit quaternion of R(q) exp(hat(phi)) (q wxyz), normalised, w >= 0."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    px, py, pz = np.asarray(phi, dtype=float).tolist()
    angle = math.sqrt(px * px + py * py + pz * pz)
    half = 0.5 * angle
    # sin(angle / 2) / angle, accurate as angle -> 0.
    s = 0.5 - angle * angle / 48.0 if angle < 1e-4 else math.sin(half) / angle
    c = math.cos(half)
    bx, by, bz = s * px, s * py, s * pz
    out = np.array([w * c - x * bx - y * by - z * bz, w * bx + x * c + y * bz - z * by,
                    w * by - x * bz + y * c + z * bx, w * bz + x * by - y * bx + z * c])
    out /= math.sqrt(float(out @ out))
    return out if out[0] >= 0.0 else -out


__all__ = ["ProcessNoise", "input_model", "shift_model", "propagate_nominal", "propagate",
           "correct_pose", "pose_noise_covariance", "error_state", "quaternion_times_rotation"]
