"""StateEstimator: the plant's state as the controllers can know it, from the IMU, the
motion capture and the joint encoders (``sensing.base_filter``, ``sensing.joint_filter``).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_aerial.model.plant import StateLayout
from drake_aerial.sensing.base_filter import BaseFilter
from drake_aerial.sensing.config import EstimatorConfig, ImuConfig, PoseSensorConfig
from drake_aerial.sensing.joint_filter import JointFilter
from drake_aerial.sensing.layouts import (
    ENTRY, IMU_SAMPLE, INNOVATION, NOMINAL, POSE_MEASUREMENT, encoder_sample_layout)

_QUATERNION, _POSITION = NOMINAL.slice("quaternion_WB"), NOMINAL.slice("p_WB")
_VELOCITY = NOMINAL.slice("v_WB_W")


class StateEstimator(LeafSystem):
    """The error-state Kalman filter of the base, ticking with the IMU, and alpha-beta
    filters of the joints, ticking with the encoders.

    .. pydrake_system::

        name: StateEstimator
        input_ports:
        - imu_sample
        - (pose_measurement)
        - encoder_sample
        output_ports:
        - estimated_state
        - innovation
        - covariance_diagonal

    The inputs are ImuSampler's, PoseSensor's (only with ``pose_sensor``) and
    JointEncoders' outputs. ``estimated_state`` is in the plant's state layout
    (``model.plant.StateLayout``: the base frame B's pose and velocity, the joints), the
    estimate at the context's time from every sample taken before it: the base's, the
    last tick's nominal state carried on along the held IMU sample; its angular velocity
    R_WB (w_m - b_g) with w_m the held gyroscope sample; the joints', the alpha-beta
    estimate at the latest encoder sample carried on at its rates. ``innovation`` is the
    latest pose innovation (``sensing.layouts.INNOVATION``), ``covariance_diagonal`` the
    error covariance's diagonal at the last tick (``sensing.layouts.ERROR``).

    ``initial_state`` is the estimate at t = 0, a plant state, and ``initial_bias`` the
    IMU biases' (gyroscope, accelerometer; default zero); their uncertainty is
    ``config``'s. The noise model is the configured sensors' (``imu``, ``pose_sensor``).
    ``encoder_period`` is the encoders' (the control period). ``gravity`` (m/s^2) is the
    plant's, along -z.
    """

    def __init__(self, *, n: int, imu: ImuConfig, pose_sensor: PoseSensorConfig | None,
                 encoder_period: float, config: EstimatorConfig, initial_state,
                 gravity: float, initial_bias=None):
        super().__init__()
        if not (encoder_period > 0 and math.isfinite(encoder_period)):
            raise ValueError(f"encoder_period={encoder_period!r} must be positive and finite")
        self.base = BaseFilter(imu=imu, pose=pose_sensor, config=config, gravity=gravity)
        self.joints = JointFilter(n=n, bandwidth_hz=config.joint_filter_bandwidth_hz,
                                  period=encoder_period)
        self._layout = layout = StateLayout(n)
        x0 = np.asarray(initial_state, dtype=float)
        if x0.shape != (layout.size,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_state must be {layout.size} finite numbers")
        q0, v0 = layout.q(x0), layout.v(x0)
        bias = np.zeros(6) if initial_bias is None else np.asarray(initial_bias, float)
        if bias.shape != (6,):
            raise ValueError(f"initial_bias={initial_bias!r} must be 6 numbers")
        self._imu = self.DeclareVectorInputPort("imu_sample", IMU_SAMPLE.size)
        self._pose = (self.DeclareVectorInputPort("pose_measurement", POSE_MEASUREMENT.size)
                      if pose_sensor is not None else None)
        self._encoders = self.DeclareVectorInputPort("encoder_sample",
                                                     encoder_sample_layout(n).size)
        nominal = NOMINAL.pack(
            p_WB=layout.positions.block(q0, "p_WB"), v_WB_W=layout.velocities.block(v0, "v_WB_W"),
            quaternion_WB=layout.positions.block(q0, "quaternion_WB"),
            gyro_bias=bias[:3], accel_bias=bias[3:])
        self._filter = self.DeclareDiscreteState(self.base.initial_state(nominal))
        self._joint_state = self.DeclareDiscreteState(self.joints.initial_state(
            layout.positions.block(q0, "r"), layout.velocities.block(v0, "rdot")))
        self._innovation = self.DeclareDiscreteState(np.zeros(INNOVATION.size))
        self.DeclarePeriodicDiscreteUpdateEvent(imu.period, 0.0, self._base_tick)
        self.DeclarePeriodicDiscreteUpdateEvent(encoder_period, 0.0, self._joint_tick)
        self.DeclareVectorOutputPort(
            "estimated_state", layout.size, self._calc_state,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket(), self._imu.ticket(),
                                   self._encoders.ticket()})
        self.DeclareStateOutputPort("innovation", self._innovation)
        self.DeclareVectorOutputPort("covariance_diagonal", 15, self._calc_covariance,
                                     prerequisites_of_calc={self.xd_ticket()})

    # ----- the ticks ------------------------------------------------------------------------
    def _base_tick(self, context, discrete_state):
        pose = None if self._pose is None else self._pose.Eval(context)
        state, innovation = self.base.tick(
            context.get_discrete_state(self._filter).get_value(), self._imu.Eval(context),
            pose, context.get_time())
        discrete_state.get_mutable_vector(self._filter).SetFromVector(state)
        if innovation is not None:
            discrete_state.get_mutable_vector(self._innovation).SetFromVector(innovation)

    def _joint_tick(self, context, discrete_state):
        state = self._joints_with_latest(context)
        discrete_state.get_mutable_vector(self._joint_state).SetFromVector(state)

    def _joints_with_latest(self, context) -> np.ndarray:
        """The joint filter's state with the held encoder sample in it (if not yet)."""
        return self.joints.read(context.get_discrete_state(self._joint_state).get_value(),
                                self._encoders.Eval(context))

    # ----- the outputs ----------------------------------------------------------------------
    def _calc_state(self, context, output: BasicVector):
        time = context.get_time()
        sample = self._imu.Eval(context)
        filter_state = context.get_discrete_state(self._filter).get_value()
        nominal = self.base.predict(filter_state, sample, time)
        w_WB_W = self.base.angular_velocity_W(nominal, sample)
        r, rdot = self.joints.estimate(self._joints_with_latest(context), time)
        output.SetFromVector(np.concatenate([      # q, then v (StateLayout)
            nominal[_QUATERNION], nominal[_POSITION], r, w_WB_W, nominal[_VELOCITY], rdot]))

    def _calc_covariance(self, context, output: BasicVector):
        entry = self.base.current(context.get_discrete_state(self._filter).get_value())
        output.SetFromVector(np.diag(ENTRY.block(entry, "covariance")))


__all__ = ["StateEstimator"]
