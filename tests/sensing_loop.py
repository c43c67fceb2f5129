"""The sensors and the estimator stepped without Drake, on the pure models the Drake
systems call, in the order of Drake's simulator: at each event time every due update
reads the state before any is applied (the IMU, the pose sensor and the encoders sample;
the estimator's base and joint ticks read the samples held until then). Fast enough for
Monte Carlo runs; tests/test_state_estimator.py checks it against the Drake diagram to the
bit."""

import math
from dataclasses import dataclass, field

import numpy as np

from drake_aerial.math.so3 import quaternion_wxyz, rotation_from_quaternion
from drake_aerial.sensing.base_filter import BaseFilter
from drake_aerial.sensing.config import (
    EstimatorConfig, ImuConfig, JointEncoderConfig, PoseSensorConfig)
from drake_aerial.sensing.joint_filter import JointFilter
from drake_aerial.sensing.layouts import ENTRY, IMU_SAMPLE, encoder_sample_layout
from drake_aerial.sensing.sensor_models import NO_POSE, ImuModel, PoseModel, quantize


@dataclass
class Setup:
    """What a run simulates (the ``*_sensor`` configs) and what its filter assumes (the
    ``*_filter`` configs; by default the same)."""
    imu_sensor: ImuConfig = field(default_factory=ImuConfig)
    pose_sensor: PoseSensorConfig | None = field(default_factory=PoseSensorConfig)
    encoders: JointEncoderConfig = field(default_factory=JointEncoderConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    imu_filter: ImuConfig | None = None
    pose_filter: PoseSensorConfig | None = None
    encoder_period: float = 1.0 / 1024.0
    seed: int = 0
    gravity: float = 9.81


@dataclass
class Log:
    """At each logged IMU tick t_k: what Drake's loggers read there (they publish before
    the updates at t_k): the estimator's predicted NOMINAL state at t_k, its covariance
    diagonal (of the tick before), its w_WB_W and its joints' (r, rdot); and after the updates: the estimate's ENTRY
    at t_k, the true NOMINAL state (with the IMU's true biases at t_k) and the joint
    filter's state. And every innovation."""
    times: list = field(default_factory=list)
    predicted: list = field(default_factory=list)
    covariance_diagonal: list = field(default_factory=list)
    predicted_w_WB_W: list = field(default_factory=list)
    predicted_joints: list = field(default_factory=list)
    entries: list = field(default_factory=list)
    truth: list = field(default_factory=list)
    joints: list = field(default_factory=list)
    innovations: list = field(default_factory=list)


class _Sensors:
    """The IMU, the pose sensor and the encoders: their models and held samples."""

    def __init__(self, motion, setup: Setup, n: int):
        self.motion, self.setup = motion, setup
        self.imu = ImuModel(config=setup.imu_sensor, seed=setup.seed)
        self.pose = (PoseModel(config=setup.pose_sensor, seed=setup.seed)
                     if setup.pose_sensor is not None else None)
        self.sample = np.zeros(IMU_SAMPLE.size)
        self.sample[-1] = -math.inf
        self.walks = self.imu.initial_walks()
        self.released = NO_POSE.copy()
        latency = 0 if self.pose is None else setup.pose_sensor.latency_periods
        self.waiting = [NO_POSE.copy() for _ in range(latency)]
        self.encoder_layout = encoder_sample_layout(n)
        self.encoder = self.encoder_layout.pack(r=np.zeros(n), sample_time=-math.inf)

    def periods(self) -> dict:
        periods = {"imu": self.setup.imu_sensor.period, "encoders": self.setup.encoder_period}
        if self.pose is not None:
            periods["pose"] = self.setup.pose_sensor.period
        return periods

    def take(self, due: set, t: float, pose_index: int) -> None:
        """The samples due at t, from the motion there."""
        motion = self.motion
        if "imu" in due:
            self.sample, self.walks = self.imu.sample(
                self.walks, motion.w_WB_B(t), motion.specific_force_B(t), t)
        if "pose" in due:
            # (R through the plant state's quaternion, as PoseSensor reads it.)
            R_WB = rotation_from_quaternion(quaternion_wxyz(motion.rotation(t)))
            measured = self.pose.measure(pose_index, motion.position(t), R_WB, t)
            if self.waiting:
                self.released = self.waiting.pop()
                self.waiting.insert(0, measured)
            else:
                self.released = measured
        if "encoders" in due:
            self.encoder = self.encoder_layout.pack(
                r=quantize(motion.joints(t)[0], self.setup.encoders.resolution), sample_time=t)


def run(motion, setup: Setup, duration: float, initial_nominal, initial_joints,
        log_every: int = 1) -> Log:
    """Steps the sensors and the estimator from t = 0 to ``duration``, logging every
    ``log_every``-th IMU tick."""
    base = BaseFilter(imu=setup.imu_filter or setup.imu_sensor,
                      pose=setup.pose_filter or setup.pose_sensor, config=setup.estimator,
                      gravity=setup.gravity)
    joints = JointFilter(n=len(initial_joints[0]),
                         bandwidth_hz=setup.estimator.joint_filter_bandwidth_hz,
                         period=setup.encoder_period)
    sensors = _Sensors(motion, setup, joints.n)
    periods = sensors.periods()
    counts = {name: 0 for name in periods}
    filter_state = base.initial_state(initial_nominal)
    joint_state = joints.initial_state(*initial_joints)
    log = Log()
    while True:
        # Drake's periodic event times: k * period.
        times = {name: counts[name] * periods[name] for name in periods}
        t = min(times.values())
        if t > duration:
            return log
        due = {name for name, time in times.items() if time == t}
        logged = "imu" in due and counts["imu"] % log_every == 0
        if logged:
            _log_outputs(log, base, joints, filter_state, joint_state, sensors, t)
        bias = sensors.imu.bias(sensors.walks)
        if "imu" in due:
            pose = sensors.released if sensors.pose is not None else None
            filter_state, innovation = base.tick(filter_state, sensors.sample, pose, t)
            if innovation is not None:
                log.innovations.append(innovation)
        if "encoders" in due:
            joint_state = joints.read(joint_state, sensors.encoder)
        sensors.take(due, t, counts.get("pose", 0))
        for name in due:
            counts[name] += 1
        if logged:
            log.entries.append(base.current(filter_state).copy())
            log.truth.append(motion.nominal(t, bias))
            log.joints.append(joint_state.copy())


def _log_outputs(log, base, joints, filter_state, joint_state, sensors, t):
    """What Drake's loggers read at t, before the updates there."""
    log.times.append(t)
    log.predicted.append(base.predict(filter_state, sensors.sample, t))
    log.covariance_diagonal.append(np.diag(covariance_of(base.current(filter_state))))
    log.predicted_w_WB_W.append(base.angular_velocity_W(log.predicted[-1], sensors.sample))
    log.predicted_joints.append(joints.estimate(joints.read(joint_state, sensors.encoder), t))


def nominal_of(entry) -> np.ndarray:
    return ENTRY.block(entry, "nominal")


def covariance_of(entry) -> np.ndarray:
    return ENTRY.block(entry, "covariance")


__all__ = ["Setup", "Log", "run", "nominal_of", "covariance_of"]
