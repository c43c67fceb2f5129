"""Benchmark: the cost of a long actuator delay (the delay line is O(N) in its length).

    .venv/bin/python benchmarks/bench_delay.py [--runs 5] [--duration 1] [--out FILE]

In one process, interleaved (so that the shared machine's load falls on all alike):
`runs` runs of `paper` without the delay, with the shipped delay (1.5 ms: one control
period) and with `actuators: {delay: 1.0}` (1024 periods), after one warm-up run of each;
prints the medians (min-max) of the CPU time of building the diagram and of simulating,
their ratios to the run without delay, and writes them to a JSON file.
"""

import argparse
import json
from pathlib import Path

from cpu_timing import interleaved_summary

CASES = {"no_delay": (None, "{actuators: {delay: 0.0}}"),
         "shipped_delay": (None, "{}"),
         "delay_1s": (None, "{actuators: {delay: 1.0}}")}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).with_name("results_delay.json"))
    args = parser.parse_args()
    summary = interleaved_summary(CASES, args.runs, args.duration, base="no_delay")
    args.out.write_text(json.dumps({"runs": args.runs, "duration_s": args.duration,
                                    "cases": CASES, "summary": summary}, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
