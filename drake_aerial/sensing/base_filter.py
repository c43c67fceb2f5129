"""The base's filter tick by tick, with late pose measurements fused at the time they were
taken: a buffer of the last ticks (their nominal states, covariances and IMU input
lines) from which a measurement taken at t_m is fused at t_m and the ticks after it are
propagated again. The result is the filter that had every measurement on time, read
later (the same numbers, to round-off of the same operations).

The state is one packed vector (``sensing.layouts.filter_layout``): the Drake system
keeps it as its discrete state, a test can step it directly.
"""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.math.so3 import rotation_from_quaternion
from drake_aerial.sensing import eskf
from drake_aerial.sensing.config import EstimatorConfig, ImuConfig, PoseSensorConfig
from drake_aerial.sensing.layouts import (
    ENTRY, ERROR, IMU_SAMPLE, INNOVATION, INPUT_MODEL, NOMINAL, POSE_MEASUREMENT,
    filter_layout)

_TIME, _NOMINAL = ENTRY.offset("time"), ENTRY.slice("nominal")
_COVARIANCE, _INPUT = ENTRY.slice("covariance"), ENTRY.slice("input")
_SAMPLE_TIME = IMU_SAMPLE.offset("sample_time")
_NOMINAL_Q, _NOMINAL_BG = NOMINAL.slice("quaternion_WB"), NOMINAL.slice("gyro_bias")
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
        self.gravity_W = np.array([0.0, 0.0, -float(gravity)])
        self.entries = buffer_entries(imu, pose)
        self.layout = layout = filter_layout(self.entries)
        self._filled, self._last_capture = layout.offset("filled"), layout.offset(
            "last_capture_time")
        self._previous_sample, self._entries = (layout.slice("previous_sample"),
                                                layout.slice("entries"))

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
        if elapsed <= 0.0 or not self._usable(entry, sample):
            return entry[_NOMINAL].copy()
        model = eskf.input_model(sample, self._previous(state))
        return eskf.propagate_nominal(entry[_NOMINAL], model, elapsed, self.gravity_W)

    @staticmethod
    def angular_velocity_W(nominal, sample) -> np.ndarray:
        """w_WB_W of the NOMINAL estimate ``nominal`` and the held IMU ``sample``:
        R_WB (w_m - b_g), the last gyroscope sample less the estimated bias (zero before
        the first sample)."""
        if sample[_SAMPLE_TIME] == -math.inf:
            return np.zeros(3)
        R_WB = rotation_from_quaternion(nominal[_NOMINAL_Q])
        return R_WB @ (np.asarray(sample[:3], float) - nominal[_NOMINAL_BG])

    # ----- the tick -----------------------------------------------------------------------
    def tick(self, state, sample, pose, time: float):
        """The state after the IMU tick at ``time``: propagated from the current estimate
        (taken at the held ``sample``'s time) to ``time``, then any pose measurement newer
        than the last one read fused at its capture time (``pose``: a POSE_MEASUREMENT, or
        None). Returns (state, the new INNOVATION or None)."""
        state = np.array(state, dtype=float)
        entries = self._buffer(state)   # a view into state
        entry = entries[-1]
        if self._usable(entry, sample) and time > entry[_TIME]:
            entry[_INPUT] = eskf.input_model(sample, self._previous(state))
            nominal, covariance = self._propagate(entry, time - entry[_TIME])
            entries[:-1] = entries[1:].copy()
            entry = entries[-1]                     # the new tick, written in place
            entry[_TIME] = time
            entry[_NOMINAL] = nominal
            entry[_COVARIANCE] = covariance.reshape(-1)
            entry[_INPUT] = 0.0
            state[self._filled] = min(float(state[self._filled]) + 1.0, self.entries)
            state[self._previous_sample] = sample
        innovation = None
        if pose is not None:
            capture = float(pose[_CAPTURE_TIME])
            # (One taken after the current estimate, before the IMU's first sample, waits.)
            if float(state[self._last_capture]) < capture <= entries[-1, _TIME]:
                state[self._last_capture] = capture
                if pose[_VALID] > 0.5:
                    innovation = self._fuse(state, pose, capture)
        return state, innovation

    def _usable(self, entry, sample) -> bool:
        """Whether the held sample was taken at the current estimate's time (it is the one
        that starts the next interval); any other time means the IMU ticks at another
        rate or phase than the filter."""
        taken = float(sample[_SAMPLE_TIME])
        if taken == -math.inf:
            return False
        if taken != entry[_TIME]:
            raise RuntimeError(f"the IMU sample taken at t={taken!r} s does not start the "
                               f"estimator's interval at t={entry[_TIME]!r} s: the IMU and "
                               "the estimator must tick together")
        return True

    def _previous(self, state):
        previous = state[self._previous_sample]
        return None if previous[_SAMPLE_TIME] == -math.inf else previous

    def _propagate(self, entry, dt: float, model=None):
        return eskf.propagate(entry[_NOMINAL], entry[_COVARIANCE].reshape(15, 15),
                              entry[_INPUT] if model is None else model, dt,
                              self.gravity_W, self.noise)

    def _fuse(self, state, pose, capture: float):
        """Fuses the measurement taken at ``capture`` into the buffer (in place): from the
        last tick at or before it, propagated to it, corrected, and every later tick
        propagated again. Returns its INNOVATION, or None when it is older than the
        buffer (counted in ``too_old``)."""
        layout = self.layout
        entries = self._buffer(state)
        first = self.entries - int(state[self._filled])
        times = entries[first:, _TIME]
        j = first + int(np.searchsorted(times, capture, side="right")) - 1
        if j < first:
            state[layout.slice("too_old")] += 1.0
            return None
        entry = entries[j]
        into = capture - entry[_TIME]
        nominal, covariance = entry[_NOMINAL], entry[_COVARIANCE].reshape(15, 15)
        if into > 0.0:
            nominal, covariance = self._propagate(entry, into)
        R_m = rotation_from_quaternion(POSE_MEASUREMENT.block(pose, "quaternion_WB"))
        nominal, covariance, y, nis = eskf.correct_pose(
            nominal, covariance, POSE_MEASUREMENT.block(pose, "p_WB"), R_m,
            self.pose.position_noise_m, self.pose.attitude_noise_rad)
        if into > 0.0:       # the corrected state at t_m, carried to the next tick
            rest = eskf.shift_model(entry[_INPUT], into)
            after = entries[j + 1]
            after[_NOMINAL], covariance = eskf.propagate(
                nominal, covariance, rest, after[_TIME] - capture, self.gravity_W, self.noise)
            after[_COVARIANCE] = covariance.ravel()
            j += 1
        else:
            entry[_NOMINAL], entry[_COVARIANCE] = nominal, covariance.ravel()
        for i in range(j, self.entries - 1):
            nominal, covariance = self._propagate(entries[i], entries[i + 1, _TIME]
                                                  - entries[i, _TIME])
            entries[i + 1, _NOMINAL], entries[i + 1, _COVARIANCE] = nominal, covariance.ravel()
        return INNOVATION.pack(p_WB=y[:3], theta_B=y[3:], nis=nis, capture_time=capture)


__all__ = ["buffer_entries", "BaseFilter"]
