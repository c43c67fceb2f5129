"""The state estimator's series and metrics of a run flown on its sensors (the scenario's
``sensors``): the estimate against the truth, its 3-sigma bounds, the innovation, and the
estimation metrics of metrics.json. A run without sensors has none of them."""

from __future__ import annotations

import numpy as np

from drake_aerial.math.so3 import log_so3, rotation_from_quaternion
from drake_aerial.model.plant import StateLayout
from drake_aerial.sensing.layouts import ERROR

#: The error-state blocks the NEES is taken over (the biases' truth is the IMU's hidden
#: state, not logged): 9 dimensions.
NEES_BLOCKS = ("p_WB", "v_WB_W", "theta_B")


def estimation_series(logs: dict, truth: np.ndarray, n: int) -> dict:
    """The estimate's series at the logged samples: its base position, the estimation
    errors (position p - p_hat and velocity v - v_hat in the world frame, attitude
    delta_theta = log(R_hat^T R) in the base frame, as the filter's error state), their
    norms, the filter's standard deviations (the covariance diagonal's square roots, the
    ERROR layout), the innovation (sensing.layouts.INNOVATION) and the NEES over
    NEES_BLOCKS with the logged diagonal (the cross-covariances left out)."""
    layout = StateLayout(n)
    estimate = logs["state_estimate"]
    q_true, v_true = layout.q(truth), layout.v(truth)
    q_est, v_est = layout.q(estimate), layout.v(estimate)

    def position(q, name):
        return layout.positions.block(q, name)
    p_error = position(q_true, "p_WB") - position(q_est, "p_WB")
    v_error = (layout.velocities.block(v_true, "v_WB_W")
               - layout.velocities.block(v_est, "v_WB_W"))
    theta_error = np.array([
        log_so3(rotation_from_quaternion(qe).T @ rotation_from_quaternion(qt))
        for qt, qe in zip(position(q_true, "quaternion_WB"),
                          position(q_est, "quaternion_WB"))]).reshape(-1, 3)
    variance = logs["estimator_covariance_diagonal"]
    errors = {"p_WB": p_error, "v_WB_W": v_error, "theta_B": theta_error}
    with np.errstate(divide="ignore", invalid="ignore"):
        nees = sum(np.sum(errors[name] ** 2 / ERROR.block(variance, name), axis=1)
                   for name in NEES_BLOCKS)
    return {
        "estimate_p_WB": position(q_est, "p_WB"),
        "estimation_position_error": p_error,
        "estimation_velocity_error": v_error,
        "estimation_attitude_error": theta_error,
        "estimation_position_error_norm": np.linalg.norm(p_error, axis=1),
        "estimation_attitude_error_norm": np.linalg.norm(theta_error, axis=1),
        "estimation_std": np.sqrt(np.maximum(variance, 0.0)),
        "estimation_nees": nees,
        "estimator_innovation": logs["estimator_innovation"],
        "estimate_joints": position(q_est, "r"),
    }


def estimation_metrics(series: dict, window) -> dict:
    """RMS over the window of the position and attitude estimation errors (m, rad) and the
    NEES's mean there (len(NEES_BLOCKS) * 3 = 9 when the filter is consistent; None for
    an empty window)."""
    if not window.any():
        return {"estimation_position_error_rms_m": None,
                "estimation_attitude_error_rms_rad": None, "nees_mean": None}

    def rms(values):
        return float(np.sqrt(np.mean(values[window] ** 2)))
    return {
        "estimation_position_error_rms_m": rms(series["estimation_position_error_norm"]),
        "estimation_attitude_error_rms_rad": rms(series["estimation_attitude_error_norm"]),
        "nees_mean": float(np.mean(series["estimation_nees"][window])),
    }


#: The metrics over the window (None when it holds no sample).
ESTIMATION_WINDOW_KEYS = ("estimation_position_error_rms_m",
                          "estimation_attitude_error_rms_rad", "nees_mean")

__all__ = ["NEES_BLOCKS", "estimation_series", "estimation_metrics",
           "ESTIMATION_WINDOW_KEYS"]
