"""Can a rotor platform make the base wrench that a law asks on the ideal wrench?

Simulates a scenario on the ideal wrench (no `platform:`) and checks every logged
command's base part w = (<F0, z1>, <F0, z1_perp>, tau0) against the thrust envelope of
another scenario's rotor platform: w is inside when some thrusts within the bounds make
it exactly (math.allocation's `Allocator.exact`). Reported over the metrics window, for
the platform's thrust_max scaled by each --thrust_scales factor (thrust_min kept), and
with tau0 cut to one base axis at a time (the others set to 0), to name the axis that
leaves the envelope. A command outside the envelope cannot be made by any allocation: the law
run on the rotors then flies on a different wrench than the one that gave its ideal
numbers.

    .venv/bin/python examples/wrench_envelope.py                       # paper_compensated
    .venv/bin/python examples/wrench_envelope.py --scenario_name paper --seeds 0 1 2 3 4
"""

import argparse
import dataclasses

import numpy as np

from drake_aerial import load_scenario, simulate, time_series
from drake_aerial.math.allocation import Allocator
from drake_aerial.model.rotors import allocation_matrix
from drake_aerial.scenario import resolve

#: tau0's rows in the command's base part, by the base axis they turn about.
TORQUE_AXES = {"x": 2, "y": 3, "z": 4}


def outside_fraction(allocator: Allocator, wrenches: np.ndarray) -> float:
    """The fraction of the wrenches (rows) that no admissible thrusts make."""
    return float(np.mean([allocator.exact(w) is None for w in wrenches]))


def envelope_rows(wrenches, B, f_min, f_max, scales) -> list[dict]:
    """For each thrust_max scale: the fraction outside, as asked and per torque axis."""
    rows = []
    for scale in scales:
        allocator = Allocator(B, f_min, f_max * scale)
        row = {"thrust_max_scale": scale, "as_asked": outside_fraction(allocator, wrenches)}
        for name, index in TORQUE_AXES.items():
            one_axis = wrenches.copy()
            one_axis[:, [i for i in TORQUE_AXES.values() if i != index]] = 0.0
            row[f"about_{name}_only"] = outside_fraction(allocator, one_axis)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario_name", default="paper_compensated",
                        help="the law, flown on the ideal wrench (default: paper_compensated)")
    parser.add_argument("--platform_scenario", default="paper_rotors",
                        help="the scenario whose rotor platform is checked (default: "
                             "paper_rotors)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--thrust_scales", type=float, nargs="+", default=[1.0, 2.0, 1000.0])
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="length of the runs (default: the scenario's); a run shorter "
                             "than the metrics window's start is checked over its second half")
    args = parser.parse_args()
    platform_run = resolve(load_scenario(scenario_name=args.platform_scenario))
    if platform_run.platform is None:
        parser.error(f"--platform_scenario {args.platform_scenario} has no rotor platform")
    model = platform_run.controller_parameters
    B = allocation_matrix(platform_run.platform, model.z1, model.z1_perp)
    f_min, f_max = (np.asarray(b, float) for b in platform_run.platform.thrust_bounds())
    print("| seed | thrust_max x | outside, as asked | tau0 about x only | about y only | "
          "about z only | tau0 RMS about x, y, z (N m) |")
    print("|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        scenario = load_scenario(scenario_name=args.scenario_name,
                                 scenario_text=f"{{random_seed: {seed}}}")
        if scenario.platform is not None:
            scenario = dataclasses.replace(scenario, platform=None)
        if args.duration is not None:
            scenario = dataclasses.replace(scenario, duration=args.duration,
                                           metrics_window_start=min(
                                               scenario.metrics_window_start,
                                               args.duration / 2))
        series = time_series(simulate(scenario))
        window = series["t"] >= scenario.metrics_window_start - 1e-12
        wrenches = np.asarray(series["command"])[window, :5]
        rms = np.sqrt(np.mean(wrenches[:, 2:5] ** 2, axis=0))
        for row in envelope_rows(wrenches, B, f_min, f_max, args.thrust_scales):
            print(f"| {seed} | {row['thrust_max_scale']:g} | {100 * row['as_asked']:.1f} % | "
                  f"{100 * row['about_x_only']:.1f} % | {100 * row['about_y_only']:.1f} % | "
                  f"{100 * row['about_z_only']:.1f} % | "
                  + ", ".join(f"{x:.2f}" for x in rms) + " |")


if __name__ == "__main__":
    main()
