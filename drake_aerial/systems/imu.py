"""The IMU on the base: Drake's ideal Gyroscope and Accelerometer on the plant's base body
(sensor frame = base frame) sampled by ``ImuSampler``, which adds the noise, bias walks,
constant biases and saturation of ``sensing.config.ImuConfig`` at the IMU's rate."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.sensors import Accelerometer, Gyroscope

from drake_aerial.sensing.config import ImuConfig
from drake_aerial.sensing.layouts import IMU_SAMPLE
from drake_aerial.sensing.sensor_models import ImuModel


class ImuSampler(LeafSystem):
    """Samples the ideal readings every 1 / rate_hz s (from t = 0) and holds each sample.

    .. pydrake_system::

        name: ImuSampler
        input_ports:
        - w_WB_B
        - specific_force_B
        output_ports:
        - imu_sample

    ``imu_sample`` is an IMU_SAMPLE (``sensing.layouts``): the gyroscope's and the
    accelerometer's readings of sample k, taken at t_k, and t_k; before the first sample
    its time is -inf. The output is a state output (no feedthrough: an estimator that
    reads it makes no algebraic loop with the plant's accelerations). Sample k's noise
    is a function of (seed, name, k) only (``sensing.noise``)."""

    def __init__(self, *, config: ImuConfig, seed: int, name: str = "imu"):
        super().__init__()
        self.model = ImuModel(config=config, seed=seed, name=name)
        self._rate = self.DeclareVectorInputPort("w_WB_B", 3)
        self._force = self.DeclareVectorInputPort("specific_force_B", 3)
        empty = np.zeros(IMU_SAMPLE.size)
        empty[IMU_SAMPLE.offset("sample_time")] = -math.inf
        self._sample = self.DeclareDiscreteState(empty)
        self._walks = self.DeclareDiscreteState(ImuModel.initial_walks())
        self.DeclareStateOutputPort("imu_sample", self._sample)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._tick)

    def _tick(self, context, discrete_state):
        sample, walks = self.model.sample(
            context.get_discrete_state(self._walks).get_value(), self._rate.Eval(context),
            self._force.Eval(context), context.get_time())
        discrete_state.get_mutable_vector(self._sample).SetFromVector(sample)
        discrete_state.get_mutable_vector(self._walks).SetFromVector(walks)

    def total_bias(self, context) -> np.ndarray:
        """The gyroscope's and the accelerometer's biases of the next sample (this system's
        context): the truth the estimator's bias states estimate."""
        return self.model.bias(context.get_discrete_state(self._walks).get_value())


class Imu(Diagram):
    """Gyroscope and Accelerometer (Drake's) on ``body`` of ``plant``, their sensor frame
    the body frame, then an ImuSampler.

    .. pydrake_system::

        name: Imu
        input_ports:
        - body_poses
        - body_spatial_velocities
        - body_spatial_accelerations
        output_ports:
        - imu_sample

    The inputs are the plant's ports of the same names (``AddToBuilder`` connects them).
    """

    def __init__(self, *, plant, body_name: str, config: ImuConfig, seed: int,
                 name: str = "imu"):
        super().__init__()
        body = plant.GetBodyByName(body_name)
        gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        builder = DiagramBuilder()
        gyroscope = builder.AddNamedSystem("gyroscope", Gyroscope(body, RigidTransform()))
        accelerometer = builder.AddNamedSystem(
            "accelerometer", Accelerometer(body, RigidTransform(), gravity))
        self.sampler = builder.AddNamedSystem(
            "sampler", ImuSampler(config=config, seed=seed, name=name))
        poses = builder.ExportInput(gyroscope.get_body_poses_input_port(), "body_poses")
        builder.ConnectInput(poses, accelerometer.get_body_poses_input_port())
        velocities = builder.ExportInput(gyroscope.get_body_velocities_input_port(),
                                         "body_spatial_velocities")
        builder.ConnectInput(velocities, accelerometer.get_body_velocities_input_port())
        builder.ExportInput(accelerometer.get_body_accelerations_input_port(),
                            "body_spatial_accelerations")
        builder.Connect(gyroscope.get_measurement_output_port(),
                        self.sampler.GetInputPort("w_WB_B"))
        builder.Connect(accelerometer.get_measurement_output_port(),
                        self.sampler.GetInputPort("specific_force_B"))
        builder.ExportOutput(self.sampler.GetOutputPort("imu_sample"), "imu_sample")
        builder.BuildInto(self)
        self.set_name(name)

    @staticmethod
    def AddToBuilder(*, builder, plant, body_name: str, config: ImuConfig, seed: int,
                     name: str = "imu") -> "Imu":
        """Adds an Imu named ``name`` reading ``plant``'s base body ``body_name``."""
        imu = builder.AddSystem(Imu(plant=plant, body_name=body_name, config=config,
                                    seed=seed, name=name))
        builder.Connect(plant.get_body_poses_output_port(), imu.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        imu.GetInputPort("body_spatial_velocities"))
        builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                        imu.GetInputPort("body_spatial_accelerations"))
        return imu


__all__ = ["ImuSampler", "Imu"]
