"""The base's filter tick by tick, with late pose measurements fused at the time they were
taken: a buffer of the last ticks (their nominal states, covariances and IMU input
lines) from which a measurement taken at t_m is fused at t_m and the ticks after it are
propagated again. The result is the filter that had every measurement on time, read
later (the same numbers, to round-off of the same operations).

The state is one packed vector (``sensing.layouts.filter_layout``): the Drake system
keeps it as its discrete state, a test can step it directly. The propagations and
corrections are ``eskf``'s, compiled (``eskf_kernels``).
"""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.sensing import eskf, eskf_kernels
from drake_aerial.sensing.config import EstimatorConfig, ImuConfig, PoseSensorConfig
from drake_aerial.sensing.layouts import (
    ENTRY, ERROR, IMU_SAMPLE, INNOVATION, INPUT_MODEL, POSE_MEASUREMENT,
    filter_layout)

_TIME, _NOMINAL = ENTRY.offset("time"), ENTRY.slice("nominal")
_SAMPLE_TIME = IMU_SAMPLE.offset("sample_time")
_CAPTURE_TIME, _VALID = POSE_MEASUREMENT.offset("capture_time"), POSE_MEASUREMENT.offset("valid")


def buffer_entries(imu: ImuConfig, pose: PoseSensorConfig | None) -> int:
    """Ticks kept: enough to reach back to the capture time of a measurement released
    latency_periods pose periods after it and read at the next IMU tick, with one to
    spare."""
    if pose is None:
        return 1
    return int(math.floor(pose.latency * imu.rate_hz)) + 3


class BaseFilter:
    """The error-state filter of the base, ticking with the IMU (``tick``), fusing the
    pose measurements of ``pose`` (None: dead reckoning), its noise model the sensors'
    configured one."""

    def __init__(self, *, imu: ImuConfig, pose: PoseSensorConfig | None,
                 config: EstimatorConfig, gravity: float):
        self.imu, self.pose, self.config = imu.validate(), pose, config.validate()
        densities = (imu.gyro_noise_density, imu.accel_noise_density,
                     imu.gyro_bias_random_walk, imu.accel_bias_random_walk)
        stds = [] if pose is None else [pose.validate().position_noise_m,
                                        pose.attitude_noise_rad]
        if not all(value > 0 for value in (*densities, *stds)):
            raise ValueError(f"the estimator's noise model needs positive densities and "
                             f"pose noise, got {densities + tuple(stds)!r} (a filter of a "
                             "noiseless model is singular)")
        self.noise = eskf.ProcessNoise(*densities)
        #: The pose measurement's noise covariance (``eskf.correct_pose``'s).
        self._measured = None if pose is None else eskf.pose_noise_covariance(
            pose.position_noise_m, pose.attitude_noise_rad)
        self.gravity_W = np.array([0.0, 0.0, -float(gravity)])
        self.entries = buffer_entries(imu, pose)
        self.layout = layout = filter_layout(self.entries)
        self._filled, self._last_capture = layout.offset("filled"), layout.offset(
            "last_capture_time")
        self._previous_sample, self._entries = (layout.slice("previous_sample"),
                                                layout.slice("entries"))
        #: The current estimate's time: the last entry's.
        self._time = layout.offset("entries") + (self.entries - 1) * ENTRY.size + _TIME
        self._squared_densities = self.noise.squared_densities()

    def initial_covariance(self) -> np.ndarray:
        c = self.config
        return np.diag(ERROR.pack(
            p_WB=np.full(3, c.initial_position_std_m), v_WB_W=np.full(3, c.initial_velocity_std_mps),
            theta_B=np.full(3, c.initial_attitude_std_rad),
            gyro_bias=np.full(3, c.initial_gyro_bias_std),
            accel_bias=np.full(3, c.initial_accel_bias_std)) ** 2)

    def initial_state(self, nominal) -> np.ndarray:
        """The filter at t = 0 at the NOMINAL estimate ``nominal``, with the configured
        initial covariance and no IMU sample yet."""
        entry = ENTRY.pack(time=0.0, nominal=nominal, covariance=self.initial_covariance(),
                           input=np.zeros(INPUT_MODEL.size))
        entries = np.zeros((self.entries, ENTRY.size))
        entries[-1] = entry
        previous = np.zeros(IMU_SAMPLE.size)
        previous[_SAMPLE_TIME] = -math.inf
        return self.layout.pack(previous_sample=previous, last_capture_time=-math.inf,
                                too_old=0.0, filled=1.0, entries=entries)

    # ----- reading the state ------------------------------------------------------------
    def current(self, state) -> np.ndarray:
        """The ENTRY of the current estimate."""
        return self._buffer(state)[-1]

    def _buffer(self, state) -> np.ndarray:
        """The entries of ``state`` (a view when it is an array)."""
        return np.asarray(state)[self._entries].reshape(self.entries, ENTRY.size)

    def predict(self, state, sample, time: float) -> np.ndarray:
        """The NOMINAL estimate at ``time``, carried on from the current one along the held
        IMU ``sample`` (no covariance: what the controllers read between ticks)."""
        entry = self.current(state)
        elapsed = time - entry[_TIME]
        if elapsed <= 0.0 or not self._usable(entry[_TIME], sample):
            return entry[_NOMINAL].copy()
        model = eskf_kernels.input_model(sample, state[self._previous_sample])
        return eskf_kernels.propagate_nominal(entry[_NOMINAL], model, elapsed,
                                              self.gravity_W)

    @staticmethod
    def angular_velocity_W(nominal, sample) -> np.ndarray:
        """w_WB_W of the NOMINAL estimate ``nominal`` and the held IMU ``sample``:
        R_WB (w_m - b_g), the last gyroscope sample less the estimated bias (zero before
        the first sample)."""
        if sample[_SAMPLE_TIME] == -math.inf:
            return np.zeros(3)
        return eskf_kernels.angular_velocity_W(nominal, sample[:3])

    # ----- the tick -----------------------------------------------------------------------
    def tick(self, state, sample, pose, time: float):
        """The state after the IMU tick at ``time``: propagated from the current estimate
        (taken at the held ``sample``'s time) to ``time``, then any pose measurement newer
        than the last one read fused at its capture time (``pose``: a POSE_MEASUREMENT, or
        None): from the last tick at or before it, propagated to it, corrected, and every
        later tick propagated again (one older than the buffer is counted in
        ``too_old``). Returns (state, the new INNOVATION or None)."""
        state = np.array(state, dtype=float)
        if self._usable(state[self._time], sample) and time > state[self._time]:
            eskf_kernels.advance(state, self.entries, np.asarray(sample, dtype=float), time,
                                 self.gravity_W, self._squared_densities)
        innovation = None
        if pose is not None:
            capture = float(pose[_CAPTURE_TIME])
            # (One taken after the current estimate, before the IMU's first sample, waits.)
            if float(state[self._last_capture]) < capture <= state[self._time]:
                state[self._last_capture] = capture
                if pose[_VALID] > 0.5:
                    fused, y, nis = eskf_kernels.fuse(
                        state, self.entries, np.asarray(pose, dtype=float), capture,
                        self.gravity_W, self._squared_densities, self._measured)
                    if fused:
                        innovation = INNOVATION.pack(p_WB=y[:3], theta_B=y[3:], nis=nis,
                                                     capture_time=capture)
        return state, innovation

    @staticmethod
    def _usable(current_time, sample) -> bool:
        """Whether the held sample was taken at the current estimate's time (it is the one
        that starts the next interval); any other time means the IMU ticks at another
        rate or phase than the filter."""
        taken = float(sample[_SAMPLE_TIME])
        if taken == -math.inf:
            return False
        if taken != current_time:
            raise RuntimeError(f"the IMU sample taken at t={taken!r} s does not start the "
                               f"estimator's interval at t={float(current_time)!r} s: the "
                               "IMU and the estimator must tick together")
        return True


__all__ = ["buffer_entries", "BaseFilter"]
