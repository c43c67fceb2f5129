"""A small Drake diagram for the sensors' and the estimator's tests: the closed-form
motion (tests/sensing_motion.py) read by the IMU sampler, the pose sensor and the
encoders, fused by the StateEstimator, every output logged."""

from dataclasses import dataclass, replace

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from drake_aerial.sensing.config import ImuConfig
from drake_aerial.systems.imu import ImuSampler
from drake_aerial.systems.joint_encoders import JointEncoders
from drake_aerial.systems.pose_sensor import PoseSensor
from drake_aerial.systems.state_estimator import StateEstimator
from sensing_loop import Setup
from sensing_motion import N, MotionSource


@dataclass
class Logs:
    """Each logged output: (sample times, data with one column per time)."""
    imu_sample: tuple
    encoder_sample: tuple
    pose_measurement: tuple | None
    estimated_state: tuple | None
    covariance_diagonal: tuple | None
    innovation: tuple | None
    truth: tuple


def run_diagram(setup: Setup, duration: float, *, estimator: bool = True,
                initial_state=None, log_period: float | None = None) -> Logs:
    """Simulates ``setup``'s sensors (and its estimator) on the motion for ``duration``
    s, logging every output at ``log_period`` (default: the IMU's period) and the pose
    measurements at the pose sensor's."""
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("motion", MotionSource())
    motion = source.motion
    imu = builder.AddNamedSystem("imu", ImuSampler(config=setup.imu_sensor, seed=setup.seed))
    encoders = builder.AddNamedSystem("joint_encoders", JointEncoders(
        n=N, config=setup.encoders, period=setup.encoder_period))
    builder.Connect(source.GetOutputPort("w_WB_B"), imu.GetInputPort("w_WB_B"))
    builder.Connect(source.GetOutputPort("specific_force_B"),
                    imu.GetInputPort("specific_force_B"))
    builder.Connect(source.GetOutputPort("plant_state"), encoders.GetInputPort("plant_state"))
    pose = None
    if setup.pose_sensor is not None:
        pose = builder.AddNamedSystem("pose_sensor", PoseSensor(
            n=N, config=setup.pose_sensor, seed=setup.seed))
        builder.Connect(source.GetOutputPort("plant_state"), pose.GetInputPort("plant_state"))
    period = log_period or setup.imu_sensor.period
    loggers = {
        "imu_sample": LogVectorOutput(imu.GetOutputPort("imu_sample"), builder, period),
        "encoder_sample": LogVectorOutput(encoders.GetOutputPort("encoder_sample"), builder,
                                          period),
        "truth": LogVectorOutput(source.GetOutputPort("plant_state"), builder, period)}
    if pose is not None:
        loggers["pose_measurement"] = LogVectorOutput(
            pose.GetOutputPort("pose_measurement"), builder, setup.pose_sensor.period)
    if estimator:
        x0 = motion.state(0.0) if initial_state is None else initial_state
        system = builder.AddNamedSystem("state_estimator", StateEstimator(
            n=N, imu=setup.imu_filter or setup.imu_sensor,
            pose_sensor=setup.pose_filter or setup.pose_sensor,
            encoder_period=setup.encoder_period, config=setup.estimator,
            initial_state=x0, gravity=setup.gravity))
        builder.Connect(imu.GetOutputPort("imu_sample"), system.GetInputPort("imu_sample"))
        builder.Connect(encoders.GetOutputPort("encoder_sample"),
                        system.GetInputPort("encoder_sample"))
        if pose is not None:
            builder.Connect(pose.GetOutputPort("pose_measurement"),
                            system.GetInputPort("pose_measurement"))
        for name in ("estimated_state", "covariance_diagonal", "innovation"):
            loggers[name] = LogVectorOutput(system.GetOutputPort(name), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    found = {name: logger.FindLog(context) for name, logger in loggers.items()}
    read = {name: (log.sample_times().copy(), log.data().copy()) for name, log in found.items()}
    return Logs(**{name: read.get(name) for name in Logs.__dataclass_fields__})


def ideal_imu(rate_hz: float):
    """An IMU of no noise, no bias and a range far beyond the motion's."""
    return ImuConfig(rate_hz=rate_hz, gyro_noise_density=0.0, gyro_bias_random_walk=0.0,
                     accel_noise_density=0.0, accel_bias_random_walk=0.0,
                     gyro_range=1e3, accel_range=1e4)


def exact_pose(config):
    """The pose sensor ``config`` without noise or dropouts (its rate and latency)."""
    return replace(config, position_noise_m=0.0, attitude_noise_rad=0.0,
                   dropout_probability=0.0)


__all__ = ["Logs", "run_diagram", "ideal_imu", "exact_pose"]
