"""The CPU-time loop the build-and-simulate benchmarks share: interleaved runs of named
cases after one short warm-up each, summarized as medians (min-max) and ratios to a base
case."""

import statistics
import time

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import simulate

KEYS = ("build", "simulate", "total")


def timed_run(scenario_name: str | None, scenario_text: str, duration: float) -> dict:
    """CPU seconds of building the diagram and of simulating ``duration`` seconds."""
    scenario = load_scenario(scenario_name=scenario_name, scenario_text=scenario_text)
    scenario.duration = duration
    start = time.process_time()
    closed_loop = build_diagram(scenario)
    build = time.process_time() - start
    start = time.process_time()
    result = simulate(scenario, closed_loop=closed_loop)
    run = time.process_time() - start
    assert not result.diverged and result.sim_time == duration, (scenario_name, scenario_text)
    return {"build": build, "simulate": run, "total": build + run}


def interleaved_summary(cases: dict, runs: int, duration: float, base: str) -> dict:
    """``cases``: name -> (scenario_name, scenario_text). Runs every case ``runs`` times,
    interleaved (so that the shared machine's load falls on all alike), and returns per
    case the median, min and max of each of KEYS and ``total_ratio_to_<base>``."""
    for name, text in cases.values():  # warm-up: numba's cache, Drake's first allocations
        timed_run(name, text, min(duration, 0.1))
    values = {case: [] for case in cases}
    for _ in range(runs):
        for case, (name, text) in cases.items():
            values[case].append(timed_run(name, text, duration))
    summary = {}
    for case, runs_of_case in values.items():
        summary[case] = {}
        for key in KEYS:
            times = [v[key] for v in runs_of_case]
            summary[case][f"{key}_cpu_median_s"] = statistics.median(times)
            summary[case][f"{key}_cpu_min_s"] = min(times)
            summary[case][f"{key}_cpu_max_s"] = max(times)
    reference = summary[base]["total_cpu_median_s"]
    for case, row in summary.items():
        row[f"total_ratio_to_{base}"] = row["total_cpu_median_s"] / reference
        print(f"{case:18s} build {row['build_cpu_median_s']:.2f} s, simulate "
              f"{row['simulate_cpu_median_s']:.2f} s "
              f"({row['simulate_cpu_min_s']:.2f}-{row['simulate_cpu_max_s']:.2f}), "
              f"total {row['total_cpu_median_s']:.2f} s: "
              f"{row[f'total_ratio_to_{base}']:.2f} x {base}")
    return summary
