"""Benchmark: the whole `drake-aerial simulate` command against its simulation's own time.

    .venv/bin/python benchmarks/bench_command.py [--runs 5] [--scenario_name paper] [--out FILE]
                                                 [--bytecode]

Runs the command as a user does (a fresh process: `python -m drake_aerial.cli simulate
--scenario_name NAME --out DIR`) ``--runs`` times after one warm-up run, and times each
from start to exit (wall, and the CPU of the process and its workers); the simulation's
own wall time is its metrics.json's wall_time_s (the simulator's Initialize and
AdvanceTo: numba's one-time start in the process, at the first kernel call, is in it).
The ratio command / simulation is the number to compare: what the command adds around
the run (start-up and imports, the build, the time series and metrics, log.npz, the
figures) relative to the run itself, on the same machine under the same load. The
machine's load average is kept, before and after. Results also go to a JSON file.
"""

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def command_run(scenario_name: str, scenario_text: str, out: Path) -> dict:
    """One `drake-aerial simulate` in a new process: its wall and CPU seconds, and its
    simulation's wall seconds (metrics.json)."""
    command = [sys.executable, "-m", "drake_aerial.cli", "simulate", "--scenario_name",
               scenario_name, "--scenario_text", scenario_text, "--out", str(out)]
    cpu = _children_cpu()
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    cpu = _children_cpu() - cpu
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} exited {done.returncode}:\n{done.stderr}")
    if "compil" in done.stderr:
        raise SystemExit("the command compiled kernels (a cold cache): run `drake-aerial "
                         "compile` first")
    simulation = json.loads((out / "metrics.json").read_text())["wall_time_s"]
    return {"command_wall_s": wall, "command_cpu_s": cpu, "simulation_wall_s": simulation,
            "rest_wall_s": wall - simulation, "ratio": wall / simulation}


def package_folder() -> str:
    """The folder of the package that `python -m drake_aerial.cli` imports (the tree on
    PYTHONPATH, or the installed one)."""
    return subprocess.run(
        [sys.executable, "-c", "import importlib.util; print(importlib.util.find_spec("
         "'drake_aerial').submodule_search_locations[0])"],
        capture_output=True, text=True, check=True).stdout.strip()


def compile_bytecode(folder: str) -> None:
    """Compiles the bytecode of the package in ``folder``, beside its sources."""
    subprocess.run([sys.executable, "-m", "compileall", "-q", folder], check=True)


def _summary(runs: list[dict]) -> dict:
    summary = {}
    for key in runs[0]:
        values = [run[key] for run in runs]
        summary[key] = {"median": statistics.median(values), "min": min(values),
                        "max": max(values)}
    summary["ratio_of_medians"] = (summary["command_wall_s"]["median"]
                                   / summary["simulation_wall_s"]["median"])
    return summary


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--scenario_name", default="paper")
    parser.add_argument("--scenario_text", default="{}")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results_command.json"),
                        help="JSON file (default benchmarks/results_command.json)")
    parser.add_argument("--bytecode", action="store_true",
                        help="compile the package's bytecode ahead (see above)")
    args = parser.parse_args()
    package = package_folder()
    if args.bytecode:
        compile_bytecode(package)
    folder = Path(tempfile.mkdtemp(prefix="bench_command-"))
    try:
        load_before = os.getloadavg()
        command_run(args.scenario_name, args.scenario_text, folder / "warm-up")
        runs = [command_run(args.scenario_name, args.scenario_text, folder / f"run{i}")
                for i in range(args.runs)]
        load_after = os.getloadavg()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    results = {"scenario_name": args.scenario_name, "scenario_text": args.scenario_text,
               "runs": args.runs, "cores": len(os.sched_getaffinity(0)),
               "package": package, "bytecode_compiled_ahead": args.bytecode,
               "python_writes_bytecode": not os.environ.get("PYTHONDONTWRITEBYTECODE"),
               "load_average_before": load_before, "load_average_after": load_after,
               "summary": _summary(runs), "each_run": runs}
    summary = results["summary"]
    for key in ("command_wall_s", "simulation_wall_s", "rest_wall_s", "command_cpu_s",
                "ratio"):
        value = summary[key]
        print(f"{key:18s} median {value['median']:.3f} (min {value['min']:.3f}, max "
              f"{value['max']:.3f})")
    print(f"command / simulation, ratio of the medians: {summary['ratio_of_medians']:.3f}")
    print(f"load average (1, 5, 15 min) before {load_before}, after {load_after}")
    print(f"package {package}" + (" (bytecode compiled ahead)" if args.bytecode else ""))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2, allow_nan=False) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
