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


def run(motion, setup: Setup, duration: float, initial_nominal, initial_joints,
        log_every: int = 1) -> Log:
    imu = ImuModel(config=setup.imu_sensor, seed=setup.seed)
    pose = (PoseModel(config=setup.pose_sensor, seed=setup.seed)
            if setup.pose_sensor is not None else None)
    pose_filter = setup.pose_filter or setup.pose_sensor
    base = BaseFilter(imu=setup.imu_filter or setup.imu_sensor, pose=pose_filter,
                      config=setup.estimator, gravity=setup.gravity)
    joints = JointFilter(n=len(initial_joints[0]),
                         bandwidth_hz=setup.estimator.joint_filter_bandwidth_hz,
                         period=setup.encoder_period)
    encoder_layout = encoder_sample_layout(joints.n)
    periods = {"imu": setup.imu_sensor.period, "encoders": setup.encoder_period}
    if pose is not None:
        periods["pose"] = setup.pose_sensor.period
    counts = {name: 0 for name in periods}
    filter_state = base.initial_state(initial_nominal)
    joint_state = joints.initial_state(*initial_joints)
    sample = np.zeros(IMU_SAMPLE.size)
    sample[-1] = -math.inf
    walks = imu.initial_walks()
    released = NO_POSE.copy()
    latency = 0 if pose is None else setup.pose_sensor.latency_periods
    waiting = [NO_POSE.copy() for _ in range(latency)]
    encoder = encoder_layout.pack(r=np.zeros(joints.n), sample_time=-math.inf)
    log = Log()
    while True:
        # Drake's periodic event times: k * period.
        times = {name: counts[name] * periods[name] for name in periods}
        t = min(times.values())
        if t > duration:
            return log
        due = {name for name, time in times.items() if time == t}
        for name in due:
            counts[name] += 1
        logged = "imu" in due and (counts["imu"] - 1) % log_every == 0
        if logged:
            log.times.append(t)
            log.predicted.append(base.predict(filter_state, sample, t))
            log.covariance_diagonal.append(np.diag(covariance_of(base.current(filter_state))))
            log.predicted_w_WB_W.append(base.angular_velocity_W(log.predicted[-1], sample))
            log.predicted_joints.append(joints.estimate(joints.read(joint_state, encoder), t))
        new_filter, new_joints = filter_state, joint_state
        if "imu" in due:
            new_filter, innovation = base.tick(filter_state, sample,
                                               released if pose is not None else None, t)
            if innovation is not None:
                log.innovations.append(innovation)
        if "encoders" in due:
            new_joints = joints.read(joint_state, encoder)
        bias = imu.bias(walks)
        if "imu" in due:
            sample, walks = imu.sample(walks, motion.w_WB_B(t), motion.specific_force_B(t), t)
        if "pose" in due:
            # (R through the plant state's quaternion, as PoseSensor reads it.)
            R_WB = rotation_from_quaternion(quaternion_wxyz(motion.rotation(t)))
            measured = pose.measure(counts["pose"] - 1, motion.position(t), R_WB, t)
            if latency:
                released = waiting.pop()
                waiting.insert(0, measured)
            else:
                released = measured
        if "encoders" in due:
            encoder = encoder_layout.pack(
                r=quantize(motion.joints(t)[0], setup.encoders.resolution), sample_time=t)
        filter_state, joint_state = new_filter, new_joints
        if logged:
            log.entries.append(base.current(filter_state).copy())
            log.truth.append(motion.nominal(t, bias))
            log.joints.append(joint_state.copy())


def nominal_of(entry) -> np.ndarray:
    return ENTRY.block(entry, "nominal")


def covariance_of(entry) -> np.ndarray:
    return ENTRY.block(entry, "covariance")


__all__ = ["Setup", "Log", "run", "nominal_of", "covariance_of"]
