"""Sweep scaling: samples per minute on 1 and 2 local worker processes and on a dask
LocalCluster of 2, against the ideal ``samples x one run / workers``.

    .venv/bin/python benchmarks/bench_sweep.py --samples 8 --duration 10

The same samples (the `perturbed` sweep of `paper`) run on each executor in turn, through
the sweep's own scheduling (one sample per worker in flight), on the fused controller
(the sweep's default for paper), and once more on 2 workers on the block diagram (what
`sweep --blocks` runs: the same records). "one run" is the median
wall time of a sample in the 1-worker run (build, simulate, metrics). Two rates per
executor: over the whole run (the worker start-up included: spawning, imports, dask's
cluster) and steady (from the first round of completions to the last). Writes
benchmarks/results_sweep.json. Without dask.distributed (the optional ``dask`` extra) the
dask row says it is skipped.
"""

import argparse
import importlib.util
import json
import statistics
import time
from pathlib import Path

from drake_aerial.scenario import load_scenario
from drake_aerial.experiments import sweep
from drake_aerial.experiments.executors import Where, open_executor
from drake_aerial.experiments.sampling import draw_samples, load_sweep

#: name -> (where, implementation): None is the sweep's own choice (the fused controller
#: for paper); the blocks' row on 2 workers is what a sweep ran before (or with --blocks).
CONFIGS = {"1 worker": (Where(workers=1), None), "2 workers": (Where(workers=2), None),
           "2 workers blocks": (Where(workers=2), "blocks"),
           "dask-local 2": (Where(dask_local=2), None)}


def dask_missing() -> str | None:
    """Why the dask row cannot run (None: it can)."""
    if importlib.util.find_spec("dask") is None or importlib.util.find_spec(
            "dask.distributed") is None:
        return "dask.distributed is not installed (pip install 'drake-aerial[dask]')"
    return None


def run(where: Where, samples, implementation=None) -> dict:
    start = time.perf_counter()
    stamps, walls = [], []
    with open_executor(where) as (executor, slots):
        for _, outcome in sweep._outcomes(executor, slots, samples, implementation):
            assert outcome["status"] == "ok", outcome["error"]
            stamps.append(time.perf_counter() - start)
            walls.append(outcome["wall_time_s"])
    steady = (len(stamps) - slots) / (stamps[-1] - stamps[slots - 1]) * 60 \
        if len(stamps) > slots else None
    return {"workers": slots, "wall_s": stamps[-1], "first_done_s": stamps[0],
            "samples_per_min": len(stamps) / stamps[-1] * 60,
            "steady_samples_per_min": steady, "median_sample_wall_s": statistics.median(walls)}


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parent / "results_sweep.json")
    args = parser.parse_args()
    scenario = load_scenario(scenario_name="paper",
                             scenario_text=f"{{duration: {args.duration}}}")
    samples = draw_samples(scenario, load_sweep(sweep_name="perturbed"), args.samples)
    results, skipped = {}, {}
    for name, (where, implementation) in CONFIGS.items():
        reason = dask_missing() if where.dask_local is not None else None
        if reason is not None:
            skipped[name] = reason
            print(f"{name}: skipped: {reason}", flush=True)
            continue
        results[name] = run(where, samples, implementation)
        print(name, json.dumps(results[name]), flush=True)
    one_run = results["1 worker"]["median_sample_wall_s"]
    base = results["1 worker"]
    print(f"\n{args.samples} samples of paper, {args.duration:g} s each; one run "
          f"(median, 1 worker) {one_run:.2f} s")
    print(f"{'':>16}  {'wall (s)':>8}  {'samples/min':>11}  {'steady/min':>10}  "
          f"{'wall / ideal':>12}  {'x 1 worker':>10}  {'steady x':>8}")
    for name, r in results.items():
        ideal = args.samples * one_run / r["workers"]
        r["ideal_wall_s"] = ideal
        r["wall_over_ideal"] = r["wall_s"] / ideal
        r["throughput_vs_1"] = r["samples_per_min"] / base["samples_per_min"]
        r["steady_throughput_vs_1"] = (
            None if r["steady_samples_per_min"] is None or not base["steady_samples_per_min"]
            else r["steady_samples_per_min"] / base["steady_samples_per_min"])
        steady = r["steady_samples_per_min"]
        steady_x = r["steady_throughput_vs_1"]
        print(f"{name:>16}  {r['wall_s']:8.1f}  {r['samples_per_min']:11.2f}  "
              f"{'n/a' if steady is None else format(steady, '10.2f'):>10}  "
              f"{r['wall_over_ideal']:12.2f}  {r['throughput_vs_1']:10.2f}  "
              f"{'n/a' if steady_x is None else format(steady_x, '8.2f'):>8}")
    for name, reason in skipped.items():
        print(f"{name:>16}  skipped: {reason}")
    fused_over_blocks = (results["2 workers"]["samples_per_min"]
                         / results["2 workers blocks"]["samples_per_min"])
    print(f"2 workers, fused over blocks: x{fused_over_blocks:.2f} samples per minute")
    args.out.write_text(json.dumps({"samples": args.samples, "duration_s": args.duration,
                                    "one_run_s": one_run, "results": results,
                                    "fused_over_blocks_2_workers": fused_over_blocks,
                                    "skipped": skipped},
                                   indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
