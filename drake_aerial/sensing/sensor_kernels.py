"""The IMU's reading and the joints' alpha-beta filter, compiled (numba): the
elementwise formulas of ``sensor_models.ImuModel.sample`` and ``joint_filter.JointFilter``
(their docstrings give the equations), which call these."""

import numpy as np
from numba import njit

from drake_aerial.sensing.layouts import IMU_SAMPLE, IMU_WALKS

_OPTIONS = {"cache": True, "nogil": True}
_SAMPLE_SIZE, _SAMPLE_TIME = IMU_SAMPLE.size, IMU_SAMPLE.offset("sample_time")
_WALKS_SIZE, _COUNT = IMU_WALKS.size, IMU_WALKS.offset("count")
_GYRO_WALK, _ACCEL_WALK = IMU_WALKS.offset("gyro_bias_walk"), IMU_WALKS.offset("accel_bias_walk")


@njit(**_OPTIONS)
def imu_reading(walks, w_WB_B, specific_force_B, time, draws, white, walk, constant, lowest,
                highest):
    """(the IMU_SAMPLE at ``time``, the walks after it): y = clip(truth + b + constant +
    white draws[:6], lowest, highest), b' = b + walk draws[6:], the count on by one."""
    sample = np.empty(_SAMPLE_SIZE)
    after = np.empty(_WALKS_SIZE)
    for i in range(6):
        truth = w_WB_B[i] if i < 3 else specific_force_B[i - 3]
        bias = walks[_GYRO_WALK + i] if i < 3 else walks[_ACCEL_WALK + i - 3]
        value = truth + bias + constant[i] + white[i] * draws[i]
        value = value if value > lowest[i] else lowest[i]   # numpy's clip: max, then min
        sample[i] = value if value < highest[i] else highest[i]
        after[i] = bias + walk[i] * draws[6 + i]
    sample[_SAMPLE_TIME] = time
    after[_COUNT] = walks[_COUNT] + 1.0
    return sample, after


@njit(**_OPTIONS)
def joint_filter_step(state, z, sample_time, n, alpha, beta):
    """``JointFilter.step``: the filter state (r, rdot, sample time, started) after the
    sample z taken at ``sample_time``."""
    out = np.empty(2 * n + 2)
    out[2 * n], out[2 * n + 1] = sample_time, 1.0
    if state[2 * n + 1] == 0.0:
        out[:n] = z
        out[n:2 * n] = state[n:2 * n]
        return out
    T = sample_time - state[2 * n]
    for i in range(n):
        r, rdot = state[i], state[n + i]
        predicted = r + T * rdot
        innovation = z[i] - predicted
        out[i] = predicted + alpha * innovation
        out[n + i] = rdot + (beta / T) * innovation
    return out


@njit(**_OPTIONS)
def joint_filter_read(state, encoder_sample, n, alpha, beta):
    """``JointFilter.read``: the state with the encoder sample (r, sample time) in it,
    unless it holds none (time -inf) or one already read."""
    taken = encoder_sample[n]
    if taken == -np.inf or (state[2 * n + 1] > 0.0 and taken <= state[2 * n]):
        return state.copy()
    return joint_filter_step(state, encoder_sample[:n], taken, n, alpha, beta)


@njit(**_OPTIONS)
def joint_filter_estimate(state, time, n):
    """``JointFilter.estimate``: (r, rdot) at ``time``."""
    elapsed = time - state[2 * n]
    r = np.empty(n)
    for i in range(n):
        r[i] = state[i] + elapsed * state[n + i]
    return r, state[n:2 * n].copy()
