"""Benchmark: the compiled kernels' cost per control tick of `paper`, this tree against
another revision's, in one run.

    .venv/bin/python benchmarks/bench_kernels.py [--against REV] [--rounds 5] [--out FILE]
        [--implementation fused]

A kernel is a numba-compiled function of drake_aerial that Python calls (the kernels the
systems call once per tick; the compiled functions they call in turn are inside them).
For each tree, a child process runs `paper` for 1 s with every kernel wrapped to record
its arguments (copies), then calls each kernel again on the recorded arguments, all of
them, ``--repeat`` times, and takes the median CPU time per pass: the kernel's time per
control tick is that over the run's 1024 ticks. The call goes through numba's dispatcher
as in the closed loop (the dispatch, the argument checks and the arithmetic; not the
systems' own Python around it). The outputs of the replays are compared with the
recorded run's (bit for bit) so that a kernel that computes something else is caught.

With ``--against REV`` the same child runs in a detached git worktree of REV (made in a
temporary folder, removed at the end; its kernels are compiled by a first, untimed
child), alternating with this tree's child for ``--rounds`` rounds: the medians and the
ratio this tree / REV come from one run on the same machine under the same load.
Results also go to a JSON file (benchmarks/results_kernels.json). With
``--implementation fused`` the run is `paper` on the fused controller (its tick's
kernels; default benchmarks/results_kernels_fused.json).
"""

import argparse
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: The control rate of `paper` (ticks per simulated second) and the run's length (s).
TICKS_PER_SECOND, DURATION = 1024, 1.0


def _copy(value):
    import numpy as np
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, tuple):
        return tuple(_copy(v) for v in value)
    return value


def _same(a, b) -> bool:
    import numpy as np
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and np.array_equal(
            a, b, equal_nan=True)
    return a == b or (a != a and b != b)


def _dispatchers() -> dict:
    """Every numba dispatcher among drake_aerial's module attributes: name -> (object,
    the (module, attribute) pairs that hold it)."""
    from numba.core.registry import CPUDispatcher
    found = {}
    for module_name, module in list(sys.modules.items()):
        if not module_name.startswith("drake_aerial") or module is None:
            continue
        for attribute, value in list(vars(module).items()):
            if isinstance(value, CPUDispatcher):
                name = f"{value.py_func.__module__}.{value.py_func.__name__}"
                found.setdefault(name, (value, []))[1].append((module, attribute))
    return found


def child(repeat: int, implementation: str = "blocks") -> dict:
    """In this process's drake_aerial (PYTHONPATH): record a 1 s `paper` run's kernel
    calls (on the controller ``implementation``), replay them; the CPU seconds per tick
    of each kernel (median of ``repeat``)."""
    import dataclasses
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.run import simulate
    scenario = load_scenario(scenario_name="paper")
    scenario = dataclasses.replace(scenario, duration=DURATION, metrics_window_start=0.5)
    scenario.controller.implementation = implementation
    simulate(scenario)  # loads (or compiles) every kernel the run calls
    calls = []

    def recording(name, kernel):
        def record(*args):
            before = _copy(args)  # a kernel may write into its arguments
            result = kernel(*args)
            calls.append((name, before, _copy(result)))
            return result
        return record

    kernels = _dispatchers()
    for name, (kernel, holders) in kernels.items():
        for module, attribute in holders:
            setattr(module, attribute, recording(name, kernel))
    try:
        simulate(scenario)
    finally:
        for name, (kernel, holders) in kernels.items():
            for module, attribute in holders:
                setattr(module, attribute, kernel)
    by_kernel = {}
    for name, args, result in calls:
        by_kernel.setdefault(name, []).append((args, result))
    ticks = TICKS_PER_SECOND * DURATION
    costs = {}
    for name, recorded in by_kernel.items():
        kernel = kernels[name][0]
        for args, result in recorded:  # the replay computes what the run did
            if not _same(kernel(*_copy(args)), result):
                raise SystemExit(f"{name}: a replay differs from the run's result")
        passes = []
        for _ in range(repeat):
            arguments = [_copy(args) for args, _ in recorded]
            start = time.process_time()
            for args in arguments:
                kernel(*args)
            passes.append(time.process_time() - start)
        costs[name] = {"calls_per_tick": len(recorded) / ticks,
                       "cpu_us_per_tick": 1e6 * statistics.median(passes) / ticks}
    return costs


def _run_child(tree: Path, repeat: int, implementation: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    with tempfile.NamedTemporaryFile(suffix=".pickle") as out:
        subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child",
                        "--repeat", str(repeat), "--child_out", out.name,
                        "--implementation", implementation], cwd=tree, env=env, check=True)
        return pickle.loads(Path(out.name).read_bytes())


def _total(costs: dict) -> float:
    return sum(c["cpu_us_per_tick"] for c in costs.values())


def _table(label: str, rounds: list) -> dict:
    names = sorted(rounds[0], key=lambda n: -rounds[0][n]["cpu_us_per_tick"])
    print(f"{label}: kernel CPU per control tick (median of {len(rounds)} rounds)")
    summary = {}
    for name in names:
        values = [r[name]["cpu_us_per_tick"] for r in rounds if name in r]
        summary[name] = {"calls_per_tick": rounds[0][name]["calls_per_tick"],
                         "cpu_us_per_tick": statistics.median(values)}
        print(f"  {name:60s} {summary[name]['calls_per_tick']:5.2f} calls "
              f"{summary[name]['cpu_us_per_tick']:7.2f} us")
    total = statistics.median(_total(r) for r in rounds)
    print(f"  {'total':60s} {'':11s} {total:7.2f} us")
    return {"kernels": summary, "total_cpu_us_per_tick": total,
            "totals": [_total(r) for r in rounds]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--against", metavar="REV", default=None,
                        help="a git revision to measure in the same run (e.g. a tag)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=5,
                        help="replays per round (their median is the round's number)")
    parser.add_argument("--implementation", choices=("blocks", "fused"), default="blocks",
                        help="the controller of the recorded paper run")
    parser.add_argument("--out", type=Path, default=None,
                        help="JSON file (default benchmarks/results_kernels.json, "
                             "results_kernels_fused.json with --implementation fused)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--child_out", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        Path(args.child_out).write_bytes(pickle.dumps(child(args.repeat,
                                                            args.implementation)))
        return
    if args.out is None:
        args.out = HERE / ("results_kernels.json" if args.implementation == "blocks"
                           else "results_kernels_fused.json")
    trees = {"this tree": ROOT}
    with tempfile.TemporaryDirectory() as folder:
        if args.against is not None:
            other = Path(folder) / "against"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q",
                            str(other), args.against], check=True)
            trees[args.against] = other
        try:
            if args.against is not None:
                _run_child(trees[args.against], 1, args.implementation)  # compiles, untimed
            rounds = {label: [] for label in trees}
            for _ in range(args.rounds):
                for label, tree in trees.items():
                    rounds[label].append(_run_child(tree, args.repeat,
                                                    args.implementation))
        finally:
            if args.against is not None:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                str(trees[args.against])], check=False)
    results = {"implementation": args.implementation, "rounds": args.rounds,
               "repeat": args.repeat, "cores": os.cpu_count(),
               "load_average": os.getloadavg(), "trees": {}}
    for label, measured in rounds.items():
        results["trees"][label] = _table(label, measured)
    if args.against is not None:
        ratios = [_total(a) / _total(b) for a, b in zip(rounds["this tree"],
                                                         rounds[args.against])]
        results["ratio_to_against"] = {"median": statistics.median(ratios),
                                       "min": min(ratios), "max": max(ratios)}
        print(f"this tree / {args.against}: {statistics.median(ratios):.3f} "
              f"({min(ratios):.3f}-{max(ratios):.3f}) of the kernels' CPU per tick")
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
