"""The configurations of the sensors and of the state estimator, as typed YAML
dataclasses (``sensors:``): each sensor absent is off, and with every one absent the
controllers read the plant's true state.

(No `from __future__ import annotations`: Drake's yaml_load_typed reads field types at run
time.)
"""


import math
import typing
from dataclasses import dataclass, field, replace

from drake_aerial.validation import BadInputError, check_positive

#: One degree (rad), for the defaults written in the units of the datasheets.
_DEGREE = math.pi / 180.0
#: Standard gravity (m/s^2), the unit of an accelerometer's range and noise.
_G = 9.80665


@dataclass
class ImuConfig:
    """A six-axis MEMS IMU rigidly on the base body, its axes the base frame's, at the
    base frame's origin: a consumer part of the class used on research multirotors (the
    BMI088 / ICM-42688 kind: a gyroscope of about 0.014 deg/s/sqrt(Hz) and an
    accelerometer of about 175 micro-g/sqrt(Hz) noise density, the noisier end of that
    class, +-2000 deg/s and +-16 g full scale, read at a 1 kHz output data rate). Sample k, at t_k = k / rate_hz, of each sensor is

        y_k = clip(truth(t_k) + b_k + constant_bias + sigma n_k, -range, range),
        b_{k+1} = b_k + walk sqrt(1 / rate_hz) m_k,     b_0 = 0,

    n_k, m_k independent standard normal 3-vectors, sigma = density sqrt(rate_hz) (the
    white noise of the density seen through the sensor's band, up to its Nyquist
    frequency). The bias random walks are not in such datasheets (they give a bias
    instability); the defaults are of the size identified for parts of this class."""
    # Output data rate (Hz): one sample of both sensors per period.
    rate_hz: float = 1000.0
    # Gyroscope white-noise density (rad/s/sqrt(Hz)): 0.014 deg/s/sqrt(Hz).
    gyro_noise_density: float = 0.014 * _DEGREE
    # Gyroscope bias random walk (rad/s^2/sqrt(Hz)).
    gyro_bias_random_walk: float = 2.0e-5
    # Accelerometer white-noise density (m/s^2/sqrt(Hz)): 175 micro-g/sqrt(Hz).
    accel_noise_density: float = 175e-6 * _G
    # Accelerometer bias random walk (m/s^3/sqrt(Hz)).
    accel_bias_random_walk: float = 3.0e-4
    # Constant biases (rad/s; m/s^2) in the sensor axes, on top of the walks: what is left
    # of the turn-on offsets after calibration (parts of this class are within
    # +-1 deg/s and +-0.02 g uncalibrated). Zero: a calibrated IMU.
    gyro_constant_bias: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    accel_constant_bias: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Full-scale ranges (rad/s; m/s^2): every axis is clipped to +-range.
    gyro_range: float = 2000.0 * _DEGREE
    accel_range: float = 16.0 * _G

    def validate(self) -> "ImuConfig":
        check_positive("sensors.imu.rate_hz", self.rate_hz)
        for key in ("gyro_noise_density", "gyro_bias_random_walk", "accel_noise_density",
                    "accel_bias_random_walk"):
            _check_non_negative(f"sensors.imu.{key}", getattr(self, key))
        for key in ("gyro_constant_bias", "accel_constant_bias"):
            value = getattr(self, key)
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise BadInputError(f"sensors.imu.{key}={value!r} must be 3 finite numbers")
        check_positive("sensors.imu.gyro_range", self.gyro_range)
        check_positive("sensors.imu.accel_range", self.accel_range)
        return self

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz


@dataclass
class PoseSensorConfig:
    """Motion capture of the base body's pose (the base frame's origin and attitude): an
    optical marker system of the research-lab class, at 100-250 Hz, a few milliseconds
    late, sub-millimetre to millimetre and about 0.1-0.3 deg noisy on a body of this
    size. Sample j is taken at t_j = j / rate_hz and released latency_periods periods
    later:

        p_m = p_WB(t_j) + position_noise_m n_j,
        R_m = R_WB(t_j) exp(hat(attitude_noise_rad m_j)),

    n_j, m_j independent standard normal 3-vectors (the attitude noise in the base frame);
    with probability dropout_probability a sample is lost (released with its valid flag
    0). The default latency is one period, 8.3 ms at 120 Hz (latencies are whole periods:
    a system of about 10 ms at 120 Hz is one period late)."""
    rate_hz: float = 120.0
    latency_periods: int = 1
    position_noise_m: float = 1.0e-3
    attitude_noise_rad: float = 0.2 * _DEGREE
    dropout_probability: float = 0.0

    def validate(self) -> "PoseSensorConfig":
        check_positive("sensors.pose_sensor.rate_hz", self.rate_hz)
        if not (isinstance(self.latency_periods, int) and 0 <= self.latency_periods <= 1000):
            raise BadInputError(f"sensors.pose_sensor.latency_periods="
                                f"{self.latency_periods!r} must be a whole number in [0, 1000]")
        _check_non_negative("sensors.pose_sensor.position_noise_m", self.position_noise_m)
        _check_non_negative("sensors.pose_sensor.attitude_noise_rad", self.attitude_noise_rad)
        if not (0.0 <= self.dropout_probability < 1.0):
            raise BadInputError(f"sensors.pose_sensor.dropout_probability="
                                f"{self.dropout_probability!r} must be in [0, 1)")
        return self

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def latency(self) -> float:
        """The latency (s): latency_periods whole periods."""
        return self.latency_periods / self.rate_hz


@dataclass
class JointEncoderConfig:
    """Absolute encoders on the joints, of the magnetic class of small arms' servos:
    ``bits`` of resolution over one turn, read at the control rate (the controller's
    period). A reading is the angle rounded to the nearest multiple of the least
    significant bit 2 pi / 2^bits (0.38 mrad = 0.022 deg at 14 bits)."""
    bits: int = 14

    def validate(self) -> "JointEncoderConfig":
        if not (isinstance(self.bits, int) and 1 <= self.bits <= 32):
            raise BadInputError(f"sensors.joint_encoders.bits={self.bits!r} must be a whole "
                                "number in [1, 32]")
        return self

    @property
    def resolution(self) -> float:
        """The least significant bit (rad)."""
        return 2.0 * math.pi / 2.0 ** self.bits


@dataclass
class AssumedNoiseConfig:
    """The noise the estimator's model assumes, in place of the configured sensors' own
    (the defaults are ImuConfig's and PoseSensorConfig's): for a filter that over- or
    under-trusts its sensors, or for sensors of no noise (a filter of a noiseless model
    is singular). Every entry must be positive."""
    gyro_noise_density: float = 0.014 * _DEGREE
    gyro_bias_random_walk: float = 2.0e-5
    accel_noise_density: float = 175e-6 * _G
    accel_bias_random_walk: float = 3.0e-4
    position_noise_m: float = 1.0e-3
    attitude_noise_rad: float = 0.2 * _DEGREE

    def validate(self) -> "AssumedNoiseConfig":
        for key in self.__dataclass_fields__:
            check_positive(f"sensors.estimator.assumed_noise.{key}", getattr(self, key))
        return self

    def imu_model(self, imu: ImuConfig) -> ImuConfig:
        """``imu`` (its rate, biases and ranges) with these densities."""
        return replace(imu, gyro_noise_density=self.gyro_noise_density,
                       gyro_bias_random_walk=self.gyro_bias_random_walk,
                       accel_noise_density=self.accel_noise_density,
                       accel_bias_random_walk=self.accel_bias_random_walk)

    def pose_model(self, pose: PoseSensorConfig) -> PoseSensorConfig:
        """``pose`` (its rate and latency) with these standard deviations."""
        return replace(pose, position_noise_m=self.position_noise_m,
                       attitude_noise_rad=self.attitude_noise_rad)


@dataclass
class EstimatorConfig:
    """The state estimator: an error-state Kalman filter of the base (position, velocity,
    attitude, the IMU's two biases) whose noise model is the configured sensors' own,
    and an alpha-beta filter per joint. The initial standard deviations describe how
    well the estimate is known at t = 0 (its initial error covariance)."""
    initial_position_std_m: float = 1.0e-3
    initial_velocity_std_mps: float = 0.01
    initial_attitude_std_rad: float = 0.2 * _DEGREE
    # Of the order of the constant biases left after calibration (see ImuConfig).
    initial_gyro_bias_std: float = 0.005
    initial_accel_bias_std: float = 0.05
    # The joint filter: a critically damped alpha-beta filter with this bandwidth (Hz);
    # its rate estimate lags a constant joint acceleration by 2 / (2 pi bandwidth) s
    # (docs/design.md, "Sensors and the state estimator").
    joint_filter_bandwidth_hz: float = 30.0
    # The noise the filter assumes; null (the default): the configured sensors' own.
    assumed_noise: typing.Optional[AssumedNoiseConfig] = None

    def validate(self) -> "EstimatorConfig":
        for key in ("initial_position_std_m", "initial_velocity_std_mps",
                    "initial_attitude_std_rad", "initial_gyro_bias_std",
                    "initial_accel_bias_std", "joint_filter_bandwidth_hz"):
            check_positive(f"sensors.estimator.{key}", getattr(self, key))
        if self.assumed_noise is not None:
            self.assumed_noise.validate()
        return self

    def imu_model(self, imu: ImuConfig) -> ImuConfig:
        """The IMU the filter assumes."""
        return imu if self.assumed_noise is None else self.assumed_noise.imu_model(imu)

    def pose_model(self, pose):
        """The motion capture the filter assumes (None: none)."""
        if pose is None or self.assumed_noise is None:
            return pose
        return self.assumed_noise.pose_model(pose)


@dataclass
class SensorsConfig:
    """The sensors and the estimator; each absent is off. With an estimator the IMU is
    needed (it propagates the estimate); without the pose sensor the estimate is dead
    reckoning, without the encoders the joints are read exactly."""
    imu: typing.Optional[ImuConfig] = None
    pose_sensor: typing.Optional[PoseSensorConfig] = None
    joint_encoders: typing.Optional[JointEncoderConfig] = None
    estimator: typing.Optional[EstimatorConfig] = None

    @property
    def enabled(self) -> bool:
        return any(part is not None for part in (self.imu, self.pose_sensor,
                                                 self.joint_encoders, self.estimator))

    def validate(self) -> "SensorsConfig":
        for part in (self.imu, self.pose_sensor, self.joint_encoders, self.estimator):
            if part is not None:
                part.validate()
        if self.estimator is not None and self.imu is None:
            raise BadInputError("sensors.estimator needs sensors.imu (the IMU propagates "
                                "the estimate)")
        if self.estimator is not None and self.pose_sensor is not None \
                and not self.pose_sensor.rate_hz < self.imu.rate_hz:
            raise BadInputError(f"sensors.pose_sensor.rate_hz={self.pose_sensor.rate_hz!r} "
                                f"must be below sensors.imu.rate_hz={self.imu.rate_hz!r} "
                                "(each pose sample is fused between two IMU samples)")
        return self


def _check_non_negative(name: str, value) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and value >= 0):
        raise BadInputError(f"{name}={value!r} must be a finite number >= 0")


__all__ = ["ImuConfig", "PoseSensorConfig", "JointEncoderConfig", "AssumedNoiseConfig",
           "EstimatorConfig", "SensorsConfig"]
