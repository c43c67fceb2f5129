"""The sensors' measurement models, one sample at a time: the IMU's noise, bias walks and
saturation, motion capture's noise on SE(3) and dropouts, the encoders' quantization
(the equations are in ``sensing.config``'s docstrings). The Drake systems call these;
so can a test, sample for sample."""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.math.so3 import exp_so3, quaternion_wxyz
from drake_aerial.sensing import sensor_kernels
from drake_aerial.sensing.config import ImuConfig, PoseSensorConfig
from drake_aerial.sensing.layouts import IMU_WALKS, POSE_MEASUREMENT
from drake_aerial.sensing.noise import SampleDraws

_GYRO_WALK, _ACCEL_WALK = IMU_WALKS.slice("gyro_bias_walk"), IMU_WALKS.slice("accel_bias_walk")
_COUNT = IMU_WALKS.offset("count")


class ImuModel:
    """Sample k of the IMU (``ImuConfig``) from the true rate and specific force at t_k;
    sample k's draws are row k of its SampleDraws: the gyroscope's and the
    accelerometer's white noise, then their walks' steps."""

    def __init__(self, *, config: ImuConfig, seed: int, name: str = "imu"):
        self.config = config.validate()
        self._draws = SampleDraws(seed=seed, name=name, normals=12)
        rate = config.rate_hz
        self._white = np.repeat([config.gyro_noise_density * math.sqrt(rate),
                                 config.accel_noise_density * math.sqrt(rate)], 3)
        self._walk = np.repeat([config.gyro_bias_random_walk,
                                config.accel_bias_random_walk], 3) / math.sqrt(rate)
        self._constant = np.concatenate([config.gyro_constant_bias,
                                         config.accel_constant_bias])
        self._range = np.repeat([config.gyro_range, config.accel_range], 3)
        self._lowest = -self._range

    @staticmethod
    def initial_walks() -> np.ndarray:
        """b_0 = 0, and sample 0 next."""
        return np.zeros(IMU_WALKS.size)

    def sample(self, walks, w_WB_B, specific_force_B, time: float):
        """(the IMU_SAMPLE taken at ``time``, the walks after it): y_k = clip(truth + b_k +
        constant + white noise), b_{k+1} = b_k + step (``sensor_kernels.imu_reading``)."""
        walks = np.array(walks, dtype=float)
        return sensor_kernels.imu_reading(
            walks, np.array(w_WB_B, dtype=float), np.array(specific_force_B, dtype=float),
            float(time), self._draws.row(int(walks[_COUNT])), self._white, self._walk,
            self._constant, self._lowest, self._range)

    def bias(self, walks) -> np.ndarray:
        """The IMU's total biases (gyroscope, accelerometer) of its next sample: the walks
        plus the constant biases (what the estimator's bias states estimate)."""
        walks = np.asarray(walks, dtype=float)
        return np.concatenate([walks[_GYRO_WALK], walks[_ACCEL_WALK]]) + self._constant


class PoseModel:
    """Sample j of motion capture (``PoseSensorConfig``) from the true base pose at t_j;
    sample j's draws are row j: three position normals, three attitude normals, and a
    uniform for the dropout."""

    def __init__(self, *, config: PoseSensorConfig, seed: int, name: str = "pose_sensor"):
        self.config = config.validate()
        self._draws = SampleDraws(seed=seed, name=name, normals=6, uniforms=1)

    def measure(self, j: int, p_WB, R_WB, time: float) -> np.ndarray:
        """The POSE_MEASUREMENT of sample j taken at ``time``."""
        config = self.config
        draws = self._draws.row(j)
        R_m = np.asarray(R_WB, float) @ exp_so3(config.attitude_noise_rad * draws[3:6])
        return POSE_MEASUREMENT.pack(
            p_WB=np.asarray(p_WB, float) + config.position_noise_m * draws[:3],
            quaternion_WB=quaternion_wxyz(R_m),
            valid=0.0 if draws[6] < config.dropout_probability else 1.0,
            capture_time=time)


#: What a pose sensor releases before its first sample: nothing valid.
NO_POSE = POSE_MEASUREMENT.pack(p_WB=np.zeros(3), quaternion_WB=[1.0, 0.0, 0.0, 0.0],
                                valid=0.0, capture_time=-math.inf)


def quantize(r, resolution: float) -> np.ndarray:
    """Each angle rounded to the nearest multiple of ``resolution`` (error <= half of it)."""
    return resolution * np.round(np.asarray(r, dtype=float) / resolution)


__all__ = ["ImuModel", "PoseModel", "NO_POSE", "quantize"]
