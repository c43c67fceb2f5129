"""The files of `drake-aerial plan --optimize`: plan.csv and plan.png of the optimized
trajectory, its knots (trajectory.yaml, readable as a !PoseKnots's knots_file), the
whole scenario with the trajectory inline (scenario.yaml, for simulate --scenario_file),
and optimize.json (strict JSON)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from drake_aerial.atomic import atomic_path
from drake_aerial.experiments.plan_outputs import plan_arguments, write_plan
from drake_aerial.planning.optimize import OptimizeResult, optimize_plan
from drake_aerial.scenario import Scenario, joint_reference_list, resolve, scenario_yaml


def optimize_scenario(scenario: Scenario, *, time_step: float | None = None) -> OptimizeResult:
    """optimize_plan of the scenario's waypoints, joint references and plan_limits."""
    resolved = resolve(scenario)
    scenario = resolved.scenario  # (a robot's own defaults filled in)
    return optimize_plan(trajectory=scenario.trajectory,
                         joint_references=joint_reference_list(scenario, resolved.n),
                         limits=scenario.plan_limits, **plan_arguments(resolved, time_step))


def optimized_scenario(scenario: Scenario, result: OptimizeResult) -> Scenario:
    """The scenario with the optimized trajectory and a duration that covers it."""
    return dataclasses.replace(scenario, trajectory=result.trajectory,
                               duration=result.duration).validate()


def write_optimized(scenario: Scenario, name: str, out_dir: Path, *,
                    time_step: float | None = None) -> tuple[OptimizeResult, list[Path]]:
    """Optimizes the scenario's waypoints and writes the five files into ``out_dir``."""
    result = optimize_scenario(scenario, time_step=time_step)
    paths = list(write_plan(result.plan, out_dir))
    files = {
        "trajectory.yaml": yaml_dump_typed(result.trajectory),
        "scenario.yaml": scenario_yaml(optimized_scenario(scenario, result),
                                       child_name=name),
        "optimize.json": json.dumps(dict(result.to_json(), scenario=name), indent=2,
                                    allow_nan=False) + "\n",
    }
    for filename, text in files.items():
        path = out_dir / filename
        with atomic_path(path) as tmp:
            Path(tmp).write_text(text)
        paths.append(path)
    return result, paths


def summary_lines(result: OptimizeResult) -> list[str]:
    lines = []
    for m in result.margins:
        word = "min" if m.kind == "min" else "peak"
        relation = ">=" if m.kind == "min" else "<="
        lines.append(f"  {word} {m.name:<19} {m.extreme:11.6g} {relation} {m.bound:<8g} "
                     f"at t = {m.time_s:.3f} s  {'ok' if m.satisfied else 'VIOLATED'}")
    scale = ", ".join(f"{s:.4g}" for s in result.time_scale)
    lines.append(f"  time scale per segment: [{scale}] (end at "
                 f"{result.trajectory.times[-1]:.4g} s)")
    lines.append(f"  {result.iterations} QP solves ({result.solver}), "
                 f"{result.time_scalings} time scalings, {result.solve_time_s:.2f} s")
    return lines
