"""The packed vectors of the sensors and the estimator: the sensors' samples (their
ports), the estimator's nominal state and error state, and the estimator's discrete
state (the filter at the latest IMU tick and its buffer of past ticks)."""

from __future__ import annotations

from functools import lru_cache

from drake_aerial.math.layout import Layout

#: An IMU sample: the gyroscope's w_WB_B (rad/s), the accelerometer's specific force
#: R_WB^T (a_WBo_W - g_W) (m/s^2), both in the base frame, and the time it was taken (s).
IMU_SAMPLE = Layout.of(("w_WB_B", 3), ("specific_force_B", 3), ("sample_time", ()))

#: The IMU's own state beside its held sample: the two bias random walks b_k and the
#: number k of the next sample.
IMU_WALKS = Layout.of(("gyro_bias_walk", 3), ("accel_bias_walk", 3), ("count", ()))

#: A pose measurement: p_WB (m), R_WB as a unit quaternion wxyz, valid (1; 0 when the
#: sample was lost or none has been released yet) and the time it was taken (s).
POSE_MEASUREMENT = Layout.of(("p_WB", 3), ("quaternion_WB", 4), ("valid", ()),
                             ("capture_time", ()))

#: The estimator's nominal base state: p_WB, v_WB_W, R_WB (unit quaternion wxyz) and the
#: estimated IMU biases (the walk plus the constant bias of each sensor).
NOMINAL = Layout.of(("p_WB", 3), ("v_WB_W", 3), ("quaternion_WB", 4), ("gyro_bias", 3),
                    ("accel_bias", 3))

#: The error state of the filter (15): truth = nominal + error, except the attitude,
#: R_WB = R_hat exp(hat(theta_B)) (a rotation vector in the base frame).
ERROR = Layout.of(("p_WB", 3), ("v_WB_W", 3), ("theta_B", 3), ("gyro_bias", 3),
                  ("accel_bias", 3))

#: The input over one IMU interval [t_j, t_j + h]: the samples' values at t_j and their
#: rates, u(t_j + s) = u + s u_rate (the last two samples' line).
INPUT_MODEL = Layout.of(("w_WB_B", 3), ("specific_force_B", 3), ("w_rate", 3),
                        ("specific_force_rate", 3))

#: One tick of the filter: its time, the nominal state and error covariance there, and the
#: input model of the interval that follows it (filled when that interval is propagated).
ENTRY = Layout.of(("time", ()), ("nominal", NOMINAL.size), ("covariance", (15, 15)),
                  ("input", INPUT_MODEL.size))

#: The latest pose innovation: y = (p_m - p_hat, log(R_hat^T R_m)) at its capture time,
#: its normalised squared norm y^T S^-1 y (NIS) and the capture time (s); all zero before
#: the first.
INNOVATION = Layout.of(("p_WB", 3), ("theta_B", 3), ("nis", ()), ("capture_time", ()))


@lru_cache
def filter_layout(entries: int) -> Layout:
    """The estimator's base filter: the IMU sample before the one last used (an
    IMU_SAMPLE; its time -inf before there is one), the capture time of the last pose
    measurement read, the number of measurements too old for the buffer, how many buffer
    entries are filled, and the buffer of the last ``entries`` ticks, oldest first (the
    filled ones at the end; the last is the current estimate)."""
    return Layout.of(("previous_sample", IMU_SAMPLE.size), ("last_capture_time", ()),
                     ("too_old", ()), ("filled", ()), ("entries", (entries, ENTRY.size)))


@lru_cache
def joint_filter_layout(n: int) -> Layout:
    """The alpha-beta filter of n joints: the estimated angles and rates at the time of the
    latest encoder sample used, that time, and whether a sample has been used."""
    return Layout.of(("r", n), ("rdot", n), ("sample_time", ()), ("started", ()))


@lru_cache
def encoder_sample_layout(n: int) -> Layout:
    """A joint-encoder sample: the quantized angles r (rad) and the time it was taken."""
    return Layout.of(("r", n), ("sample_time", ()))


__all__ = ["IMU_SAMPLE", "IMU_WALKS", "POSE_MEASUREMENT", "NOMINAL", "ERROR",
           "INPUT_MODEL", "ENTRY", "INNOVATION", "filter_layout", "joint_filter_layout",
           "encoder_sample_layout"]
