"""Robustness sweeps: one scenario over many seeds, in worker processes (Python systems
hold the GIL, and Drake objects do not pickle: each worker builds its own diagram)."""

from __future__ import annotations

import json
import math
import multiprocessing
import signal
from pathlib import Path

from drake_aerial.atomic import atomic_path

SWEEP_KEYS = ("seed", "ee_position_error_rms_m", "ee_attitude_error_rms_rad",
              "ee_position_error_max_m", "ee_attitude_error_max_rad",
              "ee_position_error_final_m", "ee_attitude_error_final_rad", "hybrid_jumps",
              "diverged", "inertia_factors", "peak_command", "wall_time_s", "unavailable")


def _run_one(job) -> dict:
    filename, scenario_name, scenario_text, seed = job
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.outputs import metrics, time_series
    from drake_aerial.simulation.run import simulate
    scenario = load_scenario(filename=filename, scenario_name=scenario_name,
                             scenario_text=scenario_text)
    scenario.random_seed = int(seed)
    result = simulate(scenario)
    values = metrics(result, time_series(result))
    return {key: values[key] for key in SWEEP_KEYS}


def _quiet_worker() -> None:
    """Workers leave interrupts to the parent, which ends them (SIGTERM, by default a
    quiet exit) when it is interrupted: Ctrl-C reaches the whole process group."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def run_sweep(*, filename, scenario_name, scenario_text="{}", seeds, jobs=2) -> list[dict]:
    """Metrics of every seed (same order as ``seeds``), in at most one worker per seed."""
    work = [(filename, scenario_name, scenario_text, seed) for seed in seeds]
    jobs = min(jobs, len(work))
    if jobs <= 1:
        return [_run_one(job) for job in work]
    # Leaving the block (also by an interrupt) terminates and joins the workers.
    with multiprocessing.get_context("spawn").Pool(jobs, initializer=_quiet_worker) as pool:
        return pool.map(_run_one, work)


def _cell(value, width: int, spec: str, scale=lambda v: v) -> str:
    return f"{'n/a':>{width}}" if value is None else f"{scale(value):{width}{spec}}"


def sweep_table(rows: list[dict]) -> str:
    lines = ["  seed  pos RMS (m)  att RMS (deg)  pos max (m)  att max (deg)  jumps  diverged"
             "  peak |tau0| (N m)"]
    for row in rows:
        lines.append(
            f"  {row['seed']:>4}  {_cell(row['ee_position_error_rms_m'], 11, '.4f')}  "
            f"{_cell(row['ee_attitude_error_rms_rad'], 13, '.3f', math.degrees)}  "
            f"{_cell(row['ee_position_error_max_m'], 11, '.4f')}  "
            f"{_cell(row['ee_attitude_error_max_rad'], 13, '.3f', math.degrees)}  "
            f"{row['hybrid_jumps']:>5}  {str(row['diverged']):>8}  "
            f"{_cell(row['peak_command']['tau0_Nm'], 17, '.3g')}")
    return "\n".join(lines)


def write_sweep(rows: list[dict], path: Path) -> Path:
    """sweep.json, strict JSON (a NaN raises rather than being written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(rows, indent=2, allow_nan=False) + "\n")
    return path
