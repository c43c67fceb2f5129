"""The per-tick cost of a model file as published against the same model written lumped
by hand: the shipped hexarotor xacro (a base link off the COM, ten bodies welded to it or
lumped into it, six rotor joints welded, three damped arm joints) and the same robot as
the !CustomModel of its lumped parameters (one body per link, the base frame at the
COM), run interleaved in one process so that both see the same machine load.

    .venv/bin/python benchmarks/bench_lumped.py [--rounds 5] [--duration 2.0]

Each round simulates both (in alternating order) for ``--duration`` seconds of simulated
time from the same physical start; the cost per control tick is the time of
Simulator.AdvanceTo divided by the ticks, in wall and in this process's CPU time. Prints
the medians and their ratio (file / by hand) and writes them to
benchmarks/results_lumped.json.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from cpu_timing import interleaved_tick_costs
from drake_aerial.model.rotors import PlatformConfig
from drake_aerial.model.spec import CustomModel
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import make_simulator

NAMES = ("file", "by_hand")


def scenarios(duration: float) -> dict:
    """{name: Scenario}: the shipped xacro example and its lumped model by hand, flying
    the same gains, trajectory and rotors (the file's own defaults and its rotor links,
    as resolved) from the same physical pose (the hand-written base frame is the file's
    moved onto the COM, where the resolved rotors already are)."""
    file = load_scenario(scenario_name="hexarotor_arm", scenario_text=(
        f"{{duration: {duration}}}"))
    resolved = resolve(file)
    filled, parameters = resolved.scenario, resolved.parameters
    p_BC = np.zeros(3) if resolved.p_BC is None else resolved.p_BC
    by_hand = dataclasses.replace(
        filled, model=CustomModel(**{f.name: getattr(parameters, f.name)
                                     for f in dataclasses.fields(parameters)}),
        platform=PlatformConfig(rotors=copy.deepcopy(resolved.platform.rotors)),
        initial_base_position=list(np.asarray(filled.initial_base_position)
                                   + filled.initial_rotation() @ p_BC))
    return {"file": file, "by_hand": by_hand}


def tick_cost(scenario) -> tuple[float, float]:
    """(wall, CPU) seconds per control tick of one run (the build not timed)."""
    closed_loop = build_diagram(scenario)
    simulator, _ = make_simulator(closed_loop)
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(scenario.duration)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    ticks = scenario.duration / scenario.controller.control_period
    return wall / ticks, cpu / ticks


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--out", default=str(Path(__file__).with_name("results_lumped.json")))
    args = parser.parse_args(argv)
    for scenario in scenarios(0.05).values():  # warm-up: numba kernels, Drake's parsing
        tick_cost(scenario)
    runs = scenarios(args.duration)
    report = interleaved_tick_costs(NAMES, args.rounds, lambda name: tick_cost(runs[name]),
                                    "file", "by_hand")
    Path(args.out).write_text(json.dumps({
        "rounds": args.rounds, "duration_s": args.duration, **report}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
