"""The cost of the rotor platform: `paper` (the ideal wrench) and `paper_rotors` (the
same law through rotor_allocation, the motors and Drake's Propeller), run interleaved in
one process so that both see the same machine load.

    .venv/bin/python benchmarks/bench_rotors.py [--rounds 5] [--duration 10] [--out FILE]

Each round builds and simulates both scenarios (in alternating order) for
``--duration`` seconds of simulated time, after one short warm-up run of each (numba's
cache, Drake's first allocations). Prints the medians (min-max) of the CPU time (this
process's) and the wall time of building the diagram and of simulating it
(Simulator.AdvanceTo), the integrator's steps, and the ratios paper_rotors / paper;
writes them to benchmarks/results_rotors.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import make_simulator

NAMES = ("paper", "paper_rotors")
KEYS = ("build_cpu", "build_wall", "simulate_cpu", "simulate_wall")


def run(name: str, duration: float) -> dict:
    """The build and simulate times (s) of one run of ``name`` and its steps."""
    scenario = load_scenario(scenario_name=name)
    scenario.duration = duration
    wall, cpu = time.perf_counter(), time.process_time()
    closed_loop = build_diagram(scenario)
    build_wall, build_cpu = time.perf_counter() - wall, time.process_time() - cpu
    simulator, _ = make_simulator(closed_loop)
    simulator.Initialize()
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(duration)
    simulate_wall, simulate_cpu = time.perf_counter() - wall, time.process_time() - cpu
    assert simulator.get_context().get_time() == duration, name
    return {"build_cpu": build_cpu, "build_wall": build_wall, "simulate_cpu": simulate_cpu,
            "simulate_wall": simulate_wall, "steps": simulator.get_num_steps_taken()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", default=str(Path(__file__).with_name(
        "results_rotors.json")))
    args = parser.parse_args(argv)
    for name in NAMES:  # warm-up
        run(name, 0.05)
    runs = {name: [] for name in NAMES}
    for round_ in range(args.rounds):
        for name in (NAMES if round_ % 2 == 0 else NAMES[::-1]):
            runs[name].append(run(name, args.duration))
    summary = {}
    for name, values in runs.items():
        summary[name] = {"steps": values[0]["steps"]}
        for key in KEYS:
            times = [v[key] for v in values]
            summary[name].update({f"{key}_median_s": statistics.median(times),
                                  f"{key}_min_s": min(times), f"{key}_max_s": max(times)})
    ratios = {key: summary["paper_rotors"][f"{key}_median_s"]
              / summary["paper"][f"{key}_median_s"] for key in KEYS}
    for name in NAMES:
        s = summary[name]
        print(f"{name:<13} build {s['build_cpu_median_s']:.2f} s CPU, simulate "
              f"{s['simulate_cpu_median_s']:.2f} s CPU ({s['simulate_cpu_min_s']:.2f}-"
              f"{s['simulate_cpu_max_s']:.2f}), {s['simulate_wall_median_s']:.2f} s wall, "
              f"{s['steps']} steps")
    print(f"paper_rotors / paper: simulate {ratios['simulate_cpu']:.2f} x CPU, "
          f"{ratios['simulate_wall']:.2f} x wall; build {ratios['build_cpu']:.2f} x CPU")
    Path(args.out).write_text(json.dumps({
        "rounds": args.rounds, "duration_s": args.duration, "runs": runs,
        "summary": summary, "ratio_paper_rotors_to_paper": ratios}, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
