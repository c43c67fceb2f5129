"""Benchmark: the time build_diagram takes for `paper` and `wall_push` (the diagram only:
no simulation).

    .venv/bin/python benchmarks/bench_build.py [--runs 31] [--label NAME] [--out FILE]

In one process: one warm-up build of each scenario (numba's cache, Drake's and the
parser's first allocations), then `runs` interleaved builds of each, the scenario loaded
once outside the timing. Prints the median (min-max) CPU time (of this process: what the
shared machine's other load does not inflate) and wall time per build, and records them
under ``--label`` in a JSON file, beside earlier labels (the builder before and after a
change cannot be timed in one run: the earlier label is the number to compare with,
measured the same way on the same machine).
"""

import argparse
import json
import statistics
import time
from pathlib import Path

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram

SCENARIOS = ("paper", "wall_push")


def timed_build(scenario) -> tuple[float, float]:
    """(CPU, wall) seconds of one build_diagram."""
    cpu, wall = time.process_time(), time.perf_counter()
    build_diagram(scenario)
    return time.process_time() - cpu, time.perf_counter() - wall


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=31)
    parser.add_argument("--label", default="current")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results_build.json"))
    args = parser.parse_args()
    scenarios = {name: load_scenario(scenario_name=name) for name in SCENARIOS}
    for scenario in scenarios.values():
        timed_build(scenario)
    times = {name: [] for name in SCENARIOS}
    for _ in range(args.runs):
        for name, scenario in scenarios.items():
            times[name].append(timed_build(scenario))
    row = {}
    for name, samples in times.items():
        cpu = [c for c, _ in samples]
        wall = [w for _, w in samples]
        row[name] = {"build_cpu_median_s": statistics.median(cpu),
                     "build_cpu_min_s": min(cpu), "build_cpu_max_s": max(cpu),
                     "build_wall_median_s": statistics.median(wall)}
        print(f"{name:10s} build {1e3 * row[name]['build_cpu_median_s']:.1f} ms CPU "
              f"({1e3 * min(cpu):.1f}-{1e3 * max(cpu):.1f}), "
              f"{1e3 * row[name]['build_wall_median_s']:.1f} ms wall")
    results = json.loads(args.out.read_text()) if args.out.exists() else {}
    results[args.label] = {"runs": args.runs, "summary": row}
    args.out.write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {args.label} to {args.out}")


if __name__ == "__main__":
    main()
