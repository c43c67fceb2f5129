"""``drake-aerial compare``: the paper's platform (2-D base force) and the quadrotor
baseline (thrust along body z) on the same 6-D end-effector reference, under the same
conditions (initial state, model error, actuators, lag compensator, disturbance draw);
the EE position and attitude errors and the base attitude of both, side by side.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_aerial.atomic import atomic_path
from drake_aerial.experiments.compare_figures import FIGURES, PLATFORMS, write_compare_figures
from drake_aerial.quadrotor.diagram import axis_tolerance, build_quadrotor_diagram
from drake_aerial.quadrotor.level_start import level_start
from drake_aerial.scenario import Scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.outputs import finite_or_null, metrics, time_series
from drake_aerial.simulation.run import simulate

#: The metrics (simulation.outputs.metrics, SI units) compared per platform.
COMPARED = ("ee_position_error_rms_m", "ee_position_error_max_m",
            "ee_position_error_final_m", "ee_attitude_error_rms_rad",
            "ee_attitude_error_max_rad", "ee_attitude_error_final_rad", "diverged",
            "sim_time_s", "wall_time_s")


def run_platform(closed_loop) -> dict:
    """Simulates a closed loop (paper or quadrotor) to its scenario's duration
    (``simulate``): the time series of its EE errors and base attitude (roll-pitch-yaw,
    yaw unwrapped), whether it diverged, and its ``metrics``."""
    # The scenario as given (a robot's own defaults are filled in closed_loop.scenario).
    result = simulate(closed_loop.resolved.source or closed_loop.scenario,
                      closed_loop=closed_loop)
    series = time_series(result)
    rpy = np.array([RollPitchYaw(RotationMatrix(R)).vector()
                    for R in series["R_WB"]]).reshape(-1, 3)
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    return {"t": series["t"], "ee_position_error": series["ee_position_error"],
            "ee_attitude_error": series["ee_attitude_error"], "base_rpy": rpy,
            "diverged": bool(result.diverged), "metrics": metrics(result, series)}


def error_metrics(series: dict) -> dict:
    """The compared metrics of a platform's run (``run_platform``): RMS and max EE errors
    over the scenario's metrics window (None if empty), final ones, divergence, times."""
    return {key: series["metrics"][key] for key in COMPARED}


#: The start's fields (a robot's own start fills them when the scenario gives none).
START_FIELDS = ("initial_base_position", "initial_base_rpy", "initial_joints")


def compared_scenario(scenario: Scenario) -> tuple[Scenario, str | None]:
    """(the scenario both platforms fly, one line saying what changed or None). A
    robot's own start (a model-file scenario giving no start: on the paper platform's
    reference) whose joint 1's axis is off horizontal beyond the baseline's tolerance
    becomes its level start (quadrotor.level_start: the roll turned out, the end
    effector kept where it was), with the robot's own gains, screw and references as
    they were; any other scenario is flown as it is (a tilted start given is refused by
    the baseline)."""
    resolved = resolve(scenario)
    source, filled = resolved.source, resolved.scenario
    if all(getattr(source, name) == getattr(filled, name) for name in START_FIELDS):
        return scenario, None
    p, R = resolved.parameters, resolved.initial_rotation
    if abs(float(R[2] @ p.z1)) <= axis_tolerance(resolved) * abs(
            float(R[2] @ np.asarray(p.z1_perp, float))):
        return scenario, None
    p_BC = resolved.p_BC if resolved.p_BC is not None else np.zeros(3)
    level = level_start(p, rpy=filled.initial_base_rpy, position=filled.initial_base_position,
                        joints=filled.initial_joints, p_BC=p_BC)
    leveled = copy.deepcopy(filled)   # every default filled: nothing is derived again
    leveled.initial_base_rpy, leveled.initial_base_position = level.rpy, level.position
    note = (f"both platforms start level: the robot's own start (on the paper platform's "
            f"reference) has joint 1's axis {math.degrees(level.tilt):.3g} deg from "
            f"horizontal, which the quadrotor baseline's thrust cannot hold; its roll "
            f"{filled.initial_base_rpy[0]:.4g} rad is set to 0, the end effector kept at "
            f"its start position (base at ({', '.join(f'{x:.4g}' for x in level.position)})"
            f" m), the joints, pitch and yaw as they were")
    return leveled, note


def compare(scenario: Scenario) -> dict:
    """{platform: series} of both platforms on the scenario (``compared_scenario``: a
    robot's own tilted start made level for both). The quadrotor's series also holds
    "notes": one line per change the comparison makes (the level start, the ideal wrench
    for a rotor platform, the joints the baseline holds)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"compare needs a Scenario, got {type(scenario).__name__}")
    scenario, level_note = compared_scenario(scenario)
    quadrotor = build_quadrotor_diagram(scenario)   # bad input fails before any run
    results = {"paper": run_platform(build_diagram(scenario)),
               "quadrotor": run_platform(quadrotor)}
    results["quadrotor"]["notes"] = [note for note in (level_note,) if note is not None] + [
        *quadrotor.notes]
    return results


def compare_table(values: dict) -> str:
    """A Markdown table of the EE errors of both platforms (cm and degrees)."""
    head = ("| platform | EE position RMS (cm) | max (cm) | EE attitude RMS (deg) | max (deg) |"
            " final position (cm) | final attitude (deg) |")
    lines = [head, "|" + "---|" * 7]

    def cm(value):
        return "-" if value is None else f"{100.0 * value:.4g}"

    def degrees(value):
        return "-" if value is None else f"{math.degrees(value):.4g}"
    for name, v in values.items():
        lines.append(f"| {PLATFORMS[name]} | {cm(v['ee_position_error_rms_m'])} | "
                     f"{cm(v['ee_position_error_max_m'])} | "
                     f"{degrees(v['ee_attitude_error_rms_rad'])} | "
                     f"{degrees(v['ee_attitude_error_max_rad'])} | "
                     f"{cm(v['ee_position_error_final_m'])} | "
                     f"{degrees(v['ee_attitude_error_final_rad'])} |")
    return "\n".join(lines)


#: What `compare` writes into its output folder.
COMPARE_FILES = frozenset({"compare.json", "compare.md"} | set(FIGURES))


def write_compare(results: dict, scenario: Scenario, out_dir: Path) -> tuple[list, dict]:
    """compare.json, compare.md (the table, under the lines saying what the comparison
    changed) and the figures, each written atomically; returns their paths and the
    metrics {platform: error_metrics}. compare.json's "notes" are those lines."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    window = scenario.metrics_window_start
    values = {name: error_metrics(series) for name, series in results.items()}
    notes = list(results.get("quadrotor", {}).get("notes", ()))
    document = {"metrics_window_s": [float(window), float(scenario.duration)],
                "seed": int(scenario.random_seed), "platforms": values, "notes": notes}
    json_path, table_path = out_dir / "compare.json", out_dir / "compare.md"
    with atomic_path(json_path) as tmp, open(tmp, "w") as f:
        json.dump(finite_or_null(document), f, indent=2, sort_keys=True, allow_nan=False)
        f.write("\n")
    with atomic_path(table_path) as tmp, open(tmp, "w") as f:
        f.write(f"EE errors over [{window:g}, {scenario.duration:g}] s, seed "
                f"{scenario.random_seed}\n\n" + "".join(f"- {note}\n" for note in notes)
                + ("\n" if notes else "") + f"{compare_table(values)}\n")
    return [json_path, table_path] + write_compare_figures(results, out_dir), values

