"""The per-tick cost of a model file against the generated model: `paper` (its model
generated from the parameters) and `paper_urdf` (the same model parsed from
drake_aerial/models/paper_arm.urdf), run interleaved in one process so that both see
the same machine load.

    .venv/bin/python benchmarks/bench_model_file.py [--rounds 5] [--duration 2.0]

Each round simulates both scenarios (in alternating order) for ``--duration`` seconds of
simulated time; the cost per control tick is the time of Simulator.AdvanceTo divided by
the ticks (duration x 1024 Hz), in wall and in CPU time (this process's, which the
machine's other load does not inflate). Prints the medians and their ratio
(paper_urdf / paper), and writes them to benchmarks/results_model_file.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from cpu_timing import interleaved_tick_costs
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import make_simulator

NAMES = ("paper", "paper_urdf")


def tick_cost(name: str, duration: float) -> tuple[float, float]:
    """(wall, CPU) seconds per control tick of one run of ``name`` (the build not
    timed)."""
    scenario = load_scenario(scenario_name=name)
    scenario.duration = duration
    closed_loop = build_diagram(scenario)
    simulator, _ = make_simulator(closed_loop)
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(duration)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    ticks = duration / scenario.controller.control_period
    return wall / ticks, cpu / ticks


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--out", default=str(Path(__file__).with_name(
        "results_model_file.json")))
    args = parser.parse_args(argv)
    for name in NAMES:  # warm-up: numba kernels, Drake's parsing
        tick_cost(name, 0.05)
    report = interleaved_tick_costs(NAMES, args.rounds,
                                    lambda name: tick_cost(name, args.duration),
                                    "paper_urdf", "paper")
    Path(args.out).write_text(json.dumps({
        "rounds": args.rounds, "duration_s": args.duration, **report}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
