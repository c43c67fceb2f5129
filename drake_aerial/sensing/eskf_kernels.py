"""The error-state filter's propagation and pose correction, and the tick of its buffer
(``base_filter``: the propagation to the new tick, the late pose's fusion and the
re-propagation), compiled (numba) on the packed vectors of ``sensing.layouts``.

The readable definitions are in ``eskf.py``; these are the same operations in the same
order: the matrix products and solves through the BLAS and LAPACK routines numpy calls
(numba reaches them through SciPy's), everything else elementwise, with no reassociation
(numba's default, no fast-math). tests/test_eskf_kernels.py checks each kernel against its
definition.
"""

import math

import numpy as np
from numba import njit

from drake_aerial.math.so3_kernels import quaternion_wxyz, rotation_from_quaternion
from drake_aerial.sensing.layouts import (
    ENTRY, ERROR, IMU_SAMPLE, INPUT_MODEL, NOMINAL, POSE_MEASUREMENT, filter_layout)

_OPTIONS = {"cache": True, "nogil": True}
_P, _V, _Q = NOMINAL.offset("p_WB"), NOMINAL.offset("v_WB_W"), NOMINAL.offset("quaternion_WB")
_BG, _BA = NOMINAL.offset("gyro_bias"), NOMINAL.offset("accel_bias")
_EP, _EV, _ET = ERROR.offset("p_WB"), ERROR.offset("v_WB_W"), ERROR.offset("theta_B")
_EBG, _EBA = ERROR.offset("gyro_bias"), ERROR.offset("accel_bias")
_UW, _UF = INPUT_MODEL.offset("w_WB_B"), INPUT_MODEL.offset("specific_force_B")
_UWR, _UFR = INPUT_MODEL.offset("w_rate"), INPUT_MODEL.offset("specific_force_rate")
_ERROR_SIZE, _INPUT_SIZE = ERROR.size, INPUT_MODEL.size
#: The rows of the error state a pose measures: (dp, dtheta) (``eskf._POSE_ROWS``).
_POSE_ROWS = (_EP, _EP + 1, _EP + 2, _ET, _ET + 1, _ET + 2)


@njit(**_OPTIONS)
def hat(w):
    """The skew matrix of the 3-vector w (``math.jet.hat``)."""
    out = np.zeros((3, 3))
    out[0, 1], out[0, 2] = -w[2], w[1]
    out[1, 0], out[1, 2] = w[2], -w[0]
    out[2, 0], out[2, 1] = -w[1], w[0]
    return out


@njit(**_OPTIONS)
def exp_so3(xi):
    """``math.so3.exp_so3``."""
    theta2 = np.dot(xi, xi)
    if theta2 < 1e-8:
        a = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0
        b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0
    else:
        theta = math.sqrt(theta2)
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta2
    K = hat(xi)
    KK = K @ K
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = ((1.0 if i == j else 0.0) + a * K[i, j]) + b * KK[i, j]
    return out


@njit(**_OPTIONS)
def log_so3(R):
    """``math.so3.log_so3``: Shepperd's quaternion, then its exponential coordinates with
    |v| through a BLAS dot, as the definition's ``v @ v`` reads it."""
    q = quaternion_wxyz(R)
    v = q[1:].copy()
    s = math.sqrt(np.dot(v, v))
    if s < 1e-300:
        return np.zeros(3)
    return (2.0 * math.atan2(s, q[0]) / s) * v


@njit(**_OPTIONS)
def quaternion_times_rotation(q, phi):
    """``eskf.quaternion_times_rotation``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    px, py, pz = phi[0], phi[1], phi[2]
    angle = math.sqrt(px * px + py * py + pz * pz)
    half = 0.5 * angle
    s = 0.5 - angle * angle / 48.0 if angle < 1e-4 else math.sin(half) / angle
    c = math.cos(half)
    bx, by, bz = s * px, s * py, s * pz
    out = np.empty(4)
    out[0] = w * c - x * bx - y * by - z * bz
    out[1] = w * bx + x * c + y * bz - z * by
    out[2] = w * by - x * bz + y * c + z * bx
    out[3] = w * bz + x * by - y * bx + z * c
    norm = math.sqrt(np.dot(out, out))
    for m in range(4):
        out[m] = out[m] / norm
    return out if out[0] >= 0.0 else -out


@njit(**_OPTIONS)
def input_model(sample, previous):
    """``eskf.input_model`` of the IMU samples ``sample`` and ``previous`` (none when its
    time is -inf)."""
    model = np.zeros(_INPUT_SIZE)
    model[:6] = sample[:6]
    if previous[6] != -np.inf:
        elapsed = sample[6] - previous[6]
        for i in range(6):
            model[6 + i] = (sample[i] - previous[i]) / elapsed
    return model


@njit(**_OPTIONS)
def angular_velocity_W(nominal, w_m):
    """R_WB (w_m - b_g) of the NOMINAL estimate (``base_filter.BaseFilter.angular_velocity_W``)."""
    d = np.empty(3)
    for i in range(3):
        d[i] = w_m[i] - nominal[_BG + i]
    return rotation_from_quaternion(nominal[_Q:_Q + 4]) @ d


@njit(**_OPTIONS)
def _midpoint(nominal, model, dt, gravity_W):
    """``eskf._midpoint`` less its unused rates: (f_mid, phi, R_mid, a)."""
    half = 0.5 * dt
    f_mid = np.empty(3)
    phi = np.empty(3)
    half_phi = np.empty(3)
    for i in range(3):
        w_mid = model[_UW + i] + half * model[_UWR + i] - nominal[_BG + i]
        f_mid[i] = model[_UF + i] + half * model[_UFR + i] - nominal[_BA + i]
        phi[i] = w_mid * dt
        half_phi[i] = 0.5 * phi[i]
    R = rotation_from_quaternion(nominal[_Q:_Q + 4])
    R_mid = R @ exp_so3(half_phi)
    a = R_mid @ f_mid
    for i in range(3):
        a[i] = a[i] + gravity_W[i]
    return f_mid, phi, R_mid, a


@njit(**_OPTIONS)
def _advanced(nominal, phi, a, dt):
    out = nominal.copy()
    c = 0.5 * dt * dt
    for i in range(3):
        out[_P + i] = nominal[_P + i] + nominal[_V + i] * dt + c * a[i]
        out[_V + i] = nominal[_V + i] + a[i] * dt
    out[_Q:_Q + 4] = quaternion_times_rotation(nominal[_Q:_Q + 4], phi)
    return out


@njit(**_OPTIONS)
def propagate_nominal(nominal, model, dt, gravity_W):
    """``eskf.propagate_nominal``."""
    _, phi, _, a = _midpoint(nominal, model, dt, gravity_W)
    return _advanced(nominal, phi, a, dt)


@njit(**_OPTIONS)
def propagate(nominal, covariance, model, dt, gravity_W, process_noise):
    """``eskf.propagate``, the step's process noise Q given (``process_noise``:
    ``eskf.ProcessNoise.covariance(dt)``)."""
    f_mid, phi, R_mid, a = _midpoint(nominal, model, dt, gravity_W)
    F = np.eye(_ERROR_SIZE)
    Rf = R_mid @ hat(f_mid)
    c = -0.5 * dt * dt
    E = exp_so3(-phi)
    for i in range(3):
        for j in range(3):
            eye = 1.0 if i == j else 0.0
            F[_EP + i, _EV + j] = eye * dt
            F[_EP + i, _ET + j] = c * Rf[i, j]
            F[_EP + i, _EBA + j] = c * R_mid[i, j]
            F[_EV + i, _ET + j] = -dt * Rf[i, j]
            F[_EV + i, _EBA + j] = -dt * R_mid[i, j]
            F[_ET + i, _ET + j] = E[i, j]
            F[_ET + i, _EBG + j] = -eye * dt
    covariance = F @ covariance @ F.T + process_noise
    return _advanced(nominal, phi, a, dt), covariance


@njit(**_OPTIONS)
def correct_pose(nominal, covariance, p_m, R_m, measured):
    """``eskf.correct_pose``, the measurement's covariance given (``measured``: the 6 x 6
    diagonal of position_std^2 and attitude_std^2)."""
    R = rotation_from_quaternion(nominal[_Q:_Q + 4])
    y = np.empty(6)
    theta = log_so3(R.T @ R_m)
    for i in range(3):
        y[i] = p_m[i] - nominal[_P + i]
        y[3 + i] = theta[i]
    S = np.empty((6, 6))
    rows = np.empty((6, _ERROR_SIZE))
    for i in range(6):
        for j in range(6):
            S[i, j] = covariance[_POSE_ROWS[i], _POSE_ROWS[j]] + measured[i, j]
        rows[i] = covariance[_POSE_ROWS[i]]
    S_inverse_y = np.linalg.solve(S, y)
    # (numpy's solve returns C order: its transpose, F order, takes the same BLAS paths)
    K = np.ascontiguousarray(np.linalg.solve(S, rows)).T
    dx = K @ y
    I_KH = np.eye(_ERROR_SIZE)
    for j in range(6):
        for i in range(_ERROR_SIZE):
            I_KH[i, _POSE_ROWS[j]] = I_KH[i, _POSE_ROWS[j]] - K[i, j]
    covariance = I_KH @ covariance @ I_KH.T + K @ measured @ K.T
    out = nominal.copy()
    for i in range(3):
        out[_P + i] = out[_P + i] + dx[_EP + i]
        out[_V + i] = out[_V + i] + dx[_EV + i]
        out[_BG + i] = out[_BG + i] + dx[_EBG + i]
        out[_BA + i] = out[_BA + i] + dx[_EBA + i]
    out[_Q:_Q + 4] = quaternion_times_rotation(nominal[_Q:_Q + 4], dx[_ET:_ET + 3].copy())
    G = np.eye(_ERROR_SIZE)
    W = hat(dx[_ET:_ET + 3].copy())
    for i in range(3):
        for j in range(3):
            G[_ET + i, _ET + j] = (1.0 if i == j else 0.0) - 0.5 * W[i, j]
    covariance = G @ covariance @ G.T
    return out, 0.5 * (covariance + covariance.T), y, np.dot(y, S_inverse_y)


# ----- the buffer of ticks (``base_filter.BaseFilter``) -----------------------------------
_FILTER = filter_layout(1)   # (the blocks before the entries do not move with their number)
_PREVIOUS, _LAST_CAPTURE = _FILTER.offset("previous_sample"), _FILTER.offset("last_capture_time")
_TOO_OLD, _FILLED, _ENTRIES = _FILTER.offset("too_old"), _FILTER.offset("filled"), _FILTER.offset(
    "entries")
_TIME, _NOMINAL = ENTRY.offset("time"), ENTRY.offset("nominal")
_COVARIANCE, _INPUT, _ENTRY_SIZE = ENTRY.offset("covariance"), ENTRY.offset("input"), ENTRY.size
_NOMINAL_SIZE, _SAMPLE_SIZE = NOMINAL.size, IMU_SAMPLE.size
_POSE_P, _POSE_Q = POSE_MEASUREMENT.offset("p_WB"), POSE_MEASUREMENT.offset("quaternion_WB")


@njit(**_OPTIONS)
def process_noise(squared_densities, dt):
    """``eskf.ProcessNoise.covariance(dt)`` of its ``squared_densities()``."""
    Q = np.zeros((_ERROR_SIZE, _ERROR_SIZE))
    for i in range(3):
        Q[_EV + i, _EV + i] = squared_densities[0] * dt
        Q[_ET + i, _ET + i] = squared_densities[1] * dt
        Q[_EBG + i, _EBG + i] = squared_densities[2] * dt
        Q[_EBA + i, _EBA + i] = squared_densities[3] * dt
    return Q


@njit(**_OPTIONS)
def _entry_step(entry, model, dt, gravity_W, squared_densities):
    """The nominal state and covariance of ``entry`` (an ENTRY) propagated by dt along
    ``model``."""
    return propagate(entry[_NOMINAL:_NOMINAL + _NOMINAL_SIZE],
                     entry[_COVARIANCE:_COVARIANCE + _ERROR_SIZE * _ERROR_SIZE].reshape(
                         (_ERROR_SIZE, _ERROR_SIZE)),
                     model, dt, gravity_W, process_noise(squared_densities, dt))


@njit(**_OPTIONS)
def _store(entry, nominal, covariance):
    entry[_NOMINAL:_NOMINAL + _NOMINAL_SIZE] = nominal
    entry[_COVARIANCE:_COVARIANCE + _ERROR_SIZE * _ERROR_SIZE] = covariance.ravel()


@njit(**_OPTIONS)
def advance(state, count, sample, time, gravity_W, squared_densities):
    """``BaseFilter.tick``'s propagation, in place on the filter ``state`` of ``count``
    entries: the current entry's input line from the held ``sample`` and the one before,
    the estimate carried to ``time``, the buffer shifted by one and the new tick last."""
    entries = state[_ENTRIES:].reshape((count, _ENTRY_SIZE))
    entry = entries[count - 1]
    model = input_model(sample, state[_PREVIOUS:_PREVIOUS + _SAMPLE_SIZE])
    entry[_INPUT:_INPUT + _INPUT_SIZE] = model
    nominal, covariance = _entry_step(entry, model, time - entry[_TIME], gravity_W,
                                      squared_densities)
    for i in range(count - 1):
        entries[i, :] = entries[i + 1, :]
    entry = entries[count - 1]
    entry[_TIME] = time
    _store(entry, nominal, covariance)
    entry[_INPUT:_INPUT + _INPUT_SIZE] = 0.0
    state[_FILLED] = min(state[_FILLED] + 1.0, float(count))
    state[_PREVIOUS:_PREVIOUS + _SAMPLE_SIZE] = sample


@njit(**_OPTIONS)
def fuse(state, count, pose, capture, gravity_W, squared_densities, measured):
    """``BaseFilter.tick``'s fusion, in place: the pose measurement taken at ``capture`` fused from
    the last tick at or before it (propagated to it, corrected) and every later tick
    propagated again. Returns (whether it was within the buffer, its innovation y, NIS);
    one older than the buffer is counted in too_old."""
    entries = state[_ENTRIES:].reshape((count, _ENTRY_SIZE))
    first = count - int(state[_FILLED])
    j = first - 1
    while j + 1 < count and entries[j + 1, _TIME] <= capture:
        j += 1
    if j < first:
        state[_TOO_OLD] += 1.0
        return False, np.zeros(6), 0.0
    entry = entries[j]
    into = capture - entry[_TIME]
    nominal = entry[_NOMINAL:_NOMINAL + _NOMINAL_SIZE].copy()
    covariance = entry[_COVARIANCE:_COVARIANCE + _ERROR_SIZE * _ERROR_SIZE].reshape(
        (_ERROR_SIZE, _ERROR_SIZE)).copy()
    line = entry[_INPUT:_INPUT + _INPUT_SIZE]
    if into > 0.0:
        nominal, covariance = _entry_step(entry, line, into, gravity_W, squared_densities)
    R_m = rotation_from_quaternion(pose[_POSE_Q:_POSE_Q + 4])
    nominal, covariance, y, nis = correct_pose(nominal, covariance, pose[_POSE_P:_POSE_P + 3],
                                               R_m, measured)
    if into > 0.0:       # the corrected state at t_m, carried to the next tick
        rest = line.copy()
        for i in range(6):
            rest[i] = rest[i] + into * rest[6 + i]
        dt = entries[j + 1, _TIME] - capture
        nominal, covariance = propagate(nominal, covariance, rest, dt, gravity_W,
                                        process_noise(squared_densities, dt))
        j += 1
    _store(entries[j], nominal, covariance)
    for i in range(j, count - 1):
        nominal, covariance = _entry_step(entries[i], entries[i, _INPUT:_INPUT + _INPUT_SIZE],
                                          entries[i + 1, _TIME] - entries[i, _TIME],
                                          gravity_W, squared_densities)
        _store(entries[i + 1], nominal, covariance)
    return True, y, nis
