"""Benchmark: the cost of a force task (contact, wrist sensor, the normal force loop)
against the paper's closed loop.

    .venv/bin/python benchmarks/bench_force_task.py [--runs 3] [--duration 10] [--out FILE]

In one process, interleaved (so that the shared machine's load falls on all alike):
`runs` runs of `paper`, of `paper_compensated` (the observers wall_push uses, without
contact) and of `wall_push`, each over `duration` seconds, after one short warm-up run of
each; prints the medians (min-max) of the CPU time of building the diagram and of
simulating, their ratios to `paper`, and writes them to a JSON file.
"""

import argparse
import json
import statistics
import time
from pathlib import Path

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import simulate

CASES = ("paper", "paper_compensated", "wall_push")


def _run(name: str, duration: float) -> dict:
    scenario = load_scenario(scenario_name=name)
    scenario.duration = duration
    start = time.process_time()
    closed_loop = build_diagram(scenario)
    build = time.process_time() - start
    start = time.process_time()
    result = simulate(scenario, closed_loop=closed_loop)
    run = time.process_time() - start
    assert not result.diverged and result.sim_time == duration, name
    return {"build": build, "simulate": run, "total": build + run}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results_force_task.json"))
    args = parser.parse_args()
    for name in CASES:  # warm-up: numba's cache, Drake's first allocations
        _run(name, min(args.duration, 0.1))
    runs = {name: [] for name in CASES}
    for _ in range(args.runs):
        for name in CASES:
            runs[name].append(_run(name, args.duration))
    summary = {}
    for name, values in runs.items():
        summary[name] = {}
        for key in ("build", "simulate", "total"):
            times = [v[key] for v in values]
            summary[name][f"{key}_cpu_median_s"] = statistics.median(times)
            summary[name][f"{key}_cpu_min_s"] = min(times)
            summary[name][f"{key}_cpu_max_s"] = max(times)
    base = summary["paper"]["total_cpu_median_s"]
    for name, values in summary.items():
        values["total_ratio_to_paper"] = values["total_cpu_median_s"] / base
        print(f"{name:18s} build {values['build_cpu_median_s']:.2f} s, simulate "
              f"{values['simulate_cpu_median_s']:.2f} s "
              f"({values['simulate_cpu_min_s']:.2f}-{values['simulate_cpu_max_s']:.2f}), "
              f"total {values['total_cpu_median_s']:.2f} s: "
              f"{values['total_ratio_to_paper']:.2f} x paper")
    args.out.write_text(json.dumps({"runs": args.runs, "duration_s": args.duration,
                                    "cases": list(CASES), "summary": summary},
                                   indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
