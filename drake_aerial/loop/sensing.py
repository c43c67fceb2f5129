"""Feature: the controller flies on what it can measure. An IMU on the base body, motion
capture of the base pose and encoders on the joints, fused by the state estimator, whose
estimate replaces ``controller_state`` (systems.imu, pose_sensor, joint_encoders,
state_estimator; docs/design.md, "Sensors and the state estimator")."""

from __future__ import annotations

import numpy as np

from drake_aerial.loop.step import Step
from drake_aerial.systems.imu import Imu
from drake_aerial.systems.joint_encoders import JointEncoders
from drake_aerial.systems.pose_sensor import PoseSensor
from drake_aerial.systems.state_estimator import StateEstimator
from drake_aerial.validation import BadInputError


def _add(loop, config) -> None:
    """The sensors on the plant (the IMU on its body ports, motion capture and the
    encoders on plant_state, the truth), the estimator on their samples, and its
    estimate (the plant's state layout, base frame B) in place of controller_state.
    Added before the base frame's step, which then shifts the estimate to C. The
    estimator starts at the truth at t = 0 (the scenario's start), so the flatness
    inverse's initial branches, computed from that start, are the estimate's too."""
    resolved, scenario = loop.resolved, loop.scenario
    n, seed, plant = resolved.n, scenario.random_seed, loop.parts["plant"]
    imu = Imu.AddToBuilder(builder=loop.builder, plant=plant,
                           body_name=resolved.names.base_body, config=config.imu, seed=seed)
    loop.parts["imu"] = imu
    period = scenario.controller.control_period
    encoders = loop.add("joint_encoders", JointEncoders(
        n=n, config=config.joint_encoders, period=period))
    loop.connect(loop.port("plant_state"), encoders.GetInputPort("plant_state"))
    q0, v0 = loop.parts["initial_state"]  # the plant's start
    estimator = loop.add("state_estimator", StateEstimator(
        n=n, imu=config.estimator.imu_model(config.imu),
        pose_sensor=config.estimator.pose_model(config.pose_sensor), encoder_period=period,
        config=config.estimator, initial_state=np.concatenate([q0, v0]),
        gravity=resolved.parameters.gravity))
    loop.connect(imu.GetOutputPort("imu_sample"), estimator.GetInputPort("imu_sample"))
    loop.connect(encoders.GetOutputPort("encoder_sample"),
                 estimator.GetInputPort("encoder_sample"))
    if config.pose_sensor is not None:  # without it the base is dead reckoning
        pose = loop.add("pose_sensor", PoseSensor(n=n, config=config.pose_sensor, seed=seed))
        loop.connect(loop.port("plant_state"), pose.GetInputPort("plant_state"))
        loop.connect(pose.GetOutputPort("pose_measurement"),
                     estimator.GetInputPort("pose_measurement"))
    loop.replace("controller_state", estimator.GetOutputPort("estimated_state"))
    loop.log("state_estimate", estimator.GetOutputPort("estimated_state"))
    loop.log("estimator_innovation", estimator.GetOutputPort("innovation"))
    loop.log("estimator_covariance_diagonal", estimator.GetOutputPort("covariance_diagonal"))


def _check(scenario, model) -> None:
    """The loop's sensing needs the IMU (it propagates the estimate), the encoders (the
    estimator reads the joints from them alone: a joint read exactly would be the truth
    again) and the estimator (without it nothing would read the sensors), and a control
    period (the encoders sample at it)."""
    sensors = scenario.sensors
    if sensors is None:
        return
    for part in ("imu", "joint_encoders", "estimator"):
        if getattr(sensors, part) is None:
            raise BadInputError(f"sensors.{part} is null: the loop's sensing needs the IMU, "
                                "the joint encoders and the estimator (sensors: null turns "
                                "sensing off)")
    sensors.validate()
    estimator = sensors.estimator
    imu, pose = estimator.imu_model(sensors.imu), estimator.pose_model(sensors.pose_sensor)
    where = ("sensors.estimator.assumed_noise" if estimator.assumed_noise is not None
             else None)
    assumed = [(f"{where or 'sensors.imu'}.{key}", getattr(imu, key)) for key in (
        "gyro_noise_density", "gyro_bias_random_walk", "accel_noise_density",
        "accel_bias_random_walk")]
    if pose is not None:
        assumed += [(f"{where or 'sensors.pose_sensor'}.{key}", getattr(pose, key))
                    for key in ("position_noise_m", "attitude_noise_rad")]
    for name, value in assumed:
        if not value > 0:
            raise BadInputError(f"{name}={value!r}: the estimator's noise model needs it "
                                "positive (a filter of a noiseless model is singular); give "
                                "sensors.estimator.assumed_noise for sensors of no noise")
    if not scenario.controller.control_period > 0:
        raise BadInputError(f"sensors needs controller.control_period > 0 (got "
                            f"{scenario.controller.control_period!r}): the joint encoders "
                            "sample at the control rate")


#: Absent when the scenario's sensors is null (the default): the laws read the truth.
SENSING = Step("sensing", lambda loop: loop.scenario.sensors, _add, check=_check)
