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
from pathlib import Path

from cpu_timing import interleaved_summary

CASES = {name: (name, "{}") for name in ("paper", "paper_compensated", "wall_push")}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results_force_task.json"))
    args = parser.parse_args()
    summary = interleaved_summary(CASES, args.runs, args.duration, base="paper")
    args.out.write_text(json.dumps({"runs": args.runs, "duration_s": args.duration,
                                    "cases": list(CASES), "summary": summary},
                                   indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
