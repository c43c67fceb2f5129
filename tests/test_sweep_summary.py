"""The printed sweep summary: a force task's quantile rows (normal force error, contact
held, tangential end-effector error) appear when the records carry the force metrics, in
the units a reader expects (N, %, cm, deg), and not otherwise."""

import math

import pytest

from drake_aerial.experiments.sweep_summary import summarize, summary_lines

FORCE_LABELS = ("force error RMS", "force error max", "contact held", "tangential pos RMS",
                "tangential pos max", "press attitude RMS")


def _record(i: int, force: bool, status: str = "ok") -> dict:
    """Sample i of 101: every metric is i times a unit, so the 5/50/95 % quantiles and the
    max are 5, 50, 95 and 100 units (numpy's linear interpolation lands on samples)."""
    metrics = {"ee_position_error_rms_m": 0.001 * i, "ee_attitude_error_rms_rad": 0.0,
               "hybrid_jumps": 0}
    if force:
        metrics["force_task"] = {
            "press_window_s": [4.0, 10.0], "samples": 600, "desired_normal_force_n": 2.0,
            "normal_force_error_rms_n": 0.01 * i, "normal_force_error_max_n": 0.02 * i,
            "contact_held_fraction": 0.01 * i,
            "tangential_position_error_rms_m": 0.0001 * i,
            "tangential_position_error_max_m": 0.0002 * i,
            "attitude_error_rms_rad": math.radians(0.1 * i), "contact_lost": False,
            "contact_lost_at_s": [], "contact_regained_at_s": []}
    return {"name": f"sample_{i:04d}", "status": status, "metrics": metrics,
            "wall_time_s": 1.0, "error": None if status != "failed" else "boom"}


def _lines(records, tmp_path) -> dict:
    """The printed quantile rows by label: [q05, q50, q95, max, unit]."""
    summary = summarize(records, out_dir=tmp_path, where="1 process", wall_time_s=1.0)
    rows = {}
    for line in summary_lines(summary)[2:]:
        for label in FORCE_LABELS + ("EE position RMS",):
            if line.startswith(f"  {label}  ") or line.startswith(f"  {label:<20}  "):
                rows[label] = line[22:].split()
    return rows


def test_force_rows_are_printed_with_their_quantiles_in_n_percent_cm_and_deg(tmp_path):
    rows = _lines([_record(i, force=True) for i in range(101)], tmp_path)
    # (q05, q50, q95, max) of i * unit for i = 0..100, in the printed unit
    expected = {"force error RMS": ((0.05, 0.5, 0.95, 1.0), "N"),
                "force error max": ((0.1, 1.0, 1.9, 2.0), "N"),
                "contact held": ((5.0, 50.0, 95.0, 100.0), "%"),
                "tangential pos RMS": ((0.05, 0.5, 0.95, 1.0), "cm"),
                "tangential pos max": ((0.1, 1.0, 1.9, 2.0), "cm"),
                "press attitude RMS": ((0.5, 5.0, 9.5, 10.0), "deg"),
                "EE position RMS": ((0.5, 5.0, 9.5, 10.0), "cm")}
    assert set(rows) == set(expected)
    for label, (values, unit) in expected.items():
        *cells, printed_unit = rows[label]
        assert printed_unit == unit, label
        # printed with 3 significant digits
        assert [float(c) for c in cells] == pytest.approx(values, rel=5e-3), label


def test_no_force_rows_without_force_metrics(tmp_path):
    rows = _lines([_record(i, force=False) for i in range(101)], tmp_path)
    assert set(rows) == {"EE position RMS"}


def test_no_force_rows_when_only_failed_or_diverged_samples_carry_them(tmp_path):
    records = [_record(i, force=False) for i in range(10)]
    records += [_record(10, force=True, status="diverged"),
                _record(11, force=True, status="failed")]
    rows = _lines(records, tmp_path)
    assert set(rows) == {"EE position RMS"}
