"""A force task's time series, metrics and summary lines (control.force_task): the normal
force (MultibodyPlant's contact results and the wrist sensor's reading) against the
desired one, the contact state, the loop's offset and the tangential pose error, over the
press at the full desired force (ForceTaskConfig.press_window)."""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.control.force_task import ForceSource
from drake_aerial.control.layouts import estimate_layout
from drake_aerial.systems.force_loop import DIAGNOSTICS_LAYOUT

#: The series keys this module adds to the log (time_series).
FORCE_KEYS = ("normal_force", "normal_force_sensed", "normal_force_desired",
              "force_offset", "tangential_error", "in_contact", "press_window")


def force_series(config, logs: dict, series: dict) -> dict:
    """The force task's series from the aligned logs (the ``force_loop`` diagnostics and,
    with a tool, ``contact_force_true_W`` and ``contact_force_W``, or ``wrench_estimate``
    with ``force_source: observer``) and the pose series."""
    t = series["t"]
    n_hat = config.unit_normal()
    diagnostics = logs["force_loop"]
    zeros = np.zeros((t.size, 3))
    true_force = logs.get("contact_force_true_W", zeros)
    # What the loop reads: the wrist sensor, or the observer's f_hat (force_source).
    if config.force_source == ForceSource.OBSERVER:
        # (f_hat_W's place does not depend on the arm's n)
        sensed = logs["wrench_estimate"][:, estimate_layout(0).slice("f_hat_W")]
    else:
        sensed = logs.get("contact_force_W", zeros)
    normal_force = true_force @ n_hat
    error = series["p_WE"] - series["p_WE_d"]
    tangential = error - np.outer(error @ n_hat, n_hat)
    return {
        "normal_force": normal_force,
        "normal_force_sensed": sensed @ n_hat,
        "normal_force_desired": DIAGNOSTICS_LAYOUT.block(diagnostics, "f_d"),
        "force_offset": DIAGNOSTICS_LAYOUT.block(diagnostics, "delta")[:, 0],
        "tangential_error": tangential,
        "in_contact": normal_force > config.contact_threshold,
        "press_window": np.array(config.press_window, float),
    }


def contact_losses(t: np.ndarray, in_contact: np.ndarray, window: np.ndarray) -> list:
    """[(lost at, regained at or None), ...]: the intervals out of contact that start
    inside the window after contact was made there (s)."""
    losses, held, lost_at = [], False, None
    for time, inside, touching in zip(t, window, in_contact):
        if not inside:
            continue
        if touching:
            if lost_at is not None:
                losses.append((float(lost_at), float(time)))
                lost_at = None
            held = True
        elif held and lost_at is None:
            lost_at = time
    if lost_at is not None:
        losses.append((float(lost_at), None))
    return losses


def force_metrics(config, series: dict) -> dict:
    """metrics.json's ``force_task`` entry (SI units): over the press window, the RMS and
    peak normal force error (true force), the fraction of samples in contact, the
    tangential end-effector position RMS, the attitude RMS, and every loss of contact."""
    t = series["t"]
    start, end = config.press_window
    window = (t >= start - 1e-9) & (t <= end + 1e-9)
    if not window.any():
        return {"press_window_s": [start, end], "samples": 0}
    error = series["normal_force"] - series["normal_force_desired"]
    tangential = np.linalg.norm(series["tangential_error"], axis=1)
    losses = contact_losses(t, series["in_contact"], window)

    def rms(values):
        return float(np.sqrt(np.mean(values[window] ** 2)))
    return {
        "press_window_s": [float(start), float(end)],
        "samples": int(window.sum()),
        "desired_normal_force_n": float(config.desired_force),
        "normal_force_error_rms_n": rms(error),
        "normal_force_error_max_n": float(np.max(np.abs(error[window]))),
        "normal_force_mean_n": float(np.mean(series["normal_force"][window])),
        "sensed_normal_force_error_rms_n": rms(series["normal_force_sensed"]
                                               - series["normal_force_desired"]),
        "contact_held_fraction": float(np.mean(series["in_contact"][window])),
        "tangential_position_error_rms_m": rms(tangential),
        "tangential_position_error_max_m": float(np.max(tangential[window])),
        "attitude_error_rms_rad": rms(series["ee_attitude_error"]),
        "contact_lost": bool(losses),
        "contact_lost_at_s": [lost for lost, _ in losses],
        "contact_regained_at_s": [regained for _, regained in losses],
        "force_offset_max_m": float(np.max(np.abs(series["force_offset"]))),
    }


def force_summary_rows(values: dict) -> list:
    """The summary table's rows of a force task's metrics."""
    if not values.get("samples"):
        return [("force task", "the press window holds no sample")]
    start, end = values["press_window_s"]
    rows = [
        ("normal force error RMS (press)",
         f"{values['normal_force_error_rms_n']:.3g} N at {values['desired_normal_force_n']:g}"
         f" N desired, window [{start:g}, {end:g}] s"),
        ("contact held (press)", f"{100.0 * values['contact_held_fraction']:.4g} %"),
        ("tangential EE position RMS", f"{100.0 * values['tangential_position_error_rms_m']:.4g}"
                                       " cm"),
        ("EE attitude RMS (press)", f"{math.degrees(values['attitude_error_rms_rad']):.4g} deg"),
    ]
    for lost, regained in zip(values["contact_lost_at_s"], values["contact_regained_at_s"]):
        rows.append(("contact lost", f"at {lost:.4g} s, " + (
            f"regained at {regained:.4g} s" if regained is not None else "not regained")))
    return rows


__all__ = ["FORCE_KEYS", "force_series", "force_metrics", "force_summary_rows",
           "contact_losses"]
