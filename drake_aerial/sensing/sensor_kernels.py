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
def joint_filter_step(state, z, sample_time, blocks, alpha, beta):
    """``JointFilter.step``: the filter state after the sample z taken at ``sample_time``;
    ``blocks`` the state's offsets (r, rdot, sample time, started: ``JointFilter.blocks``)."""
    r, rdot, taken, started = blocks
    out = np.empty(state.size)
    out[taken], out[started] = sample_time, 1.0
    n = z.size
    if state[started] == 0.0:
        for i in range(n):
            out[r + i], out[rdot + i] = z[i], state[rdot + i]
        return out
    T = sample_time - state[taken]
    for i in range(n):
        predicted = state[r + i] + T * state[rdot + i]
        innovation = z[i] - predicted
        out[r + i] = predicted + alpha * innovation
        out[rdot + i] = state[rdot + i] + (beta / T) * innovation
    return out


@njit(**_OPTIONS)
def joint_filter_read(state, angles, sample_time, blocks, alpha, beta):
    """``JointFilter.read``: the state with the encoder sample (its ``angles`` and
    ``sample_time``) in it, unless it holds none (time -inf) or one already read."""
    _, _, taken, started = blocks
    if sample_time == -np.inf or (state[started] > 0.0 and sample_time <= state[taken]):
        return state.copy()
    return joint_filter_step(state, angles, sample_time, blocks, alpha, beta)


@njit(**_OPTIONS)
def joint_filter_estimate(state, time, blocks, count):
    """``JointFilter.estimate``: (r, rdot) of the ``count`` joints at ``time``."""
    r, rdot, taken, _ = blocks
    elapsed = time - state[taken]
    angles = np.empty(count)
    rates = np.empty(count)
    for i in range(count):
        angles[i] = state[r + i] + elapsed * state[rdot + i]
        rates[i] = state[rdot + i]
    return angles, rates
