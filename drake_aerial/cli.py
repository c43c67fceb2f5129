"""The `drake-aerial` command: plan a reference along a scenario's trajectory.

Scenarios are read as in Drake's hardware_sim: the named scenario from a YAML file (by
default the shipped one), then --scenario_text on top. Errors print one line and exit 2.
"""

import argparse
import sys
from pathlib import Path

from drake_aerial.scenario import SCENARIOS_FILE, load_scenario


def _add_scenario_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario_file", default=str(SCENARIOS_FILE),
                        help="YAML file of named scenarios (default: the shipped one)")
    parser.add_argument("--scenario_name", default="paper",
                        help="scenario to read from --scenario_file (default: paper)")
    parser.add_argument("--scenario_text", default="{}",
                        help="YAML overrides applied on top of the named scenario")
    parser.add_argument("--out", type=Path, required=True, help="output directory")


def _load(args):
    return load_scenario(filename=args.scenario_file, scenario_name=args.scenario_name,
                         scenario_text=args.scenario_text)


def run_plan(args) -> int:
    from drake_aerial.planning.plan import compute_plan, summary_lines, write_plan
    scenario = _load(args)
    plan = compute_plan(scenario, time_step=args.time_step)
    csv_path, png_path = write_plan(plan, args.out)
    model = "custom" if scenario.custom_model is not None else scenario.model
    print(f"planned {len(plan.data)} samples of scenario {args.scenario_name!r} "
          f"(model {model!r}, {scenario.duration:g} s)")
    print("\n".join(summary_lines(plan)))
    print(f"wrote {csv_path} and {png_path}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="drake-aerial", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    plan = commands.add_parser("plan", help="reference state and feed-forward input")
    _add_scenario_flags(plan)
    plan.add_argument("--time_step", type=float, default=None,
                      help="sample interval (s); default: the scenario's plan_time_step "
                           "(0.01)")
    plan.set_defaults(run=run_plan)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except (ValueError, OSError) as e:  # SingularConfigurationError is a ValueError
        print(f"drake-aerial {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
