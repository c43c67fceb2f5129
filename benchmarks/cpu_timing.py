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


def interleaved_tick_costs(names, rounds: int, measure, numerator: str,
                           denominator: str) -> dict:
    """Per-tick costs of named cases: ``measure(name)`` -> (wall, cpu) seconds per control
    tick, called ``rounds`` times per case, the order reversed every other round (so that
    the shared machine's load falls on all alike). Prints each case's median and runs and
    the ratio ``numerator / denominator``; returns per_tick_s, median_per_tick_s, ratio."""
    costs = {kind: {name: [] for name in names} for kind in ("wall", "cpu")}
    for round_ in range(rounds):
        for name in (names if round_ % 2 == 0 else names[::-1]):
            wall, cpu = measure(name)
            costs["wall"][name].append(wall)
            costs["cpu"][name].append(cpu)
    medians = {kind: {name: statistics.median(v) for name, v in by_name.items()}
               for kind, by_name in costs.items()}
    ratios = {kind: m[numerator] / m[denominator] for kind, m in medians.items()}
    width = max(len(name) for name in names)
    for kind in ("cpu", "wall"):
        for name in names:
            print(f"{kind:<4} {name:<{width}} median {1e6 * medians[kind][name]:8.1f} us per "
                  f"tick ({', '.join(f'{1e6 * v:.1f}' for v in costs[kind][name])})")
        print(f"{kind:<4} ratio {numerator} / {denominator}: {ratios[kind]:.3f}")
    return {"per_tick_s": costs, "median_per_tick_s": medians, "ratio": ratios}
