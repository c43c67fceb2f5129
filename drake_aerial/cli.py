"""The `drake-aerial` command: `plan` a reference along a scenario's trajectory,
`simulate` the closed loop, export the `diagram` graphs, `sweep` seeds, or `compare` the
platform with a quadrotor-arm baseline.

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


def run_simulate(args) -> int:
    from drake_aerial.simulation.diagram import build_diagram
    from drake_aerial.simulation.outputs import (
        metrics, summary_table, time_series, write_outputs)
    from drake_aerial.simulation.run import simulate
    scenario = _load(args)
    meshcat = _meshcat(args)
    closed_loop = build_diagram(scenario, meshcat=meshcat)
    if meshcat is not None:
        closed_loop.visualization.start_recording()
    if args.graphviz is not None:
        from drake_aerial.simulation.graphs import write_graph
        write_graph(closed_loop.diagram, args.graphviz)
    result = simulate(scenario, closed_loop=closed_loop)
    if meshcat is not None:
        closed_loop.visualization.finish_recording(result.sim_time)
    series = time_series(result)
    values = metrics(result, series)
    paths = write_outputs(series, values, args.out)
    try:
        from drake_aerial.simulation.figures import write_figures
    except ImportError:  # figures not available in this build
        figures = []
    else:
        figures = write_figures(series, args.out / "figures",
                                delta=scenario.controller.delta, jumps=result.jumps)
    print(f"simulated scenario {args.scenario_name!r} for {values['sim_time_s']:g} s")
    print(summary_table(values))
    print(f"wrote {', '.join(str(p) for p in paths)} and {len(figures)} figures in "
          f"{args.out / 'figures'}")
    if meshcat is not None:
        _finish_meshcat(args, closed_loop.visualization)
    return 0


def _meshcat(args):
    """A localhost Meshcat when --meshcat or --meshcat_html asks for one, else None."""
    if not args.meshcat and args.meshcat_html is None:
        return None
    if args.meshcat_html is not None and args.meshcat_html.is_dir():
        raise ValueError(f"--meshcat_html={str(args.meshcat_html)!r} is a directory")
    from drake_aerial.visualization.scene import start_meshcat
    meshcat = start_meshcat()
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def _finish_meshcat(args, visualization) -> None:
    from drake_aerial.visualization.scene import write_replay
    if args.meshcat_html is not None:
        print(f"wrote {write_replay(visualization, args.meshcat_html)} (Meshcat replay)")
    if args.meshcat and sys.stdin.isatty():
        input(f"the run's replay is in Meshcat at {visualization.meshcat.web_url()}; "
              "press Enter to exit")


def run_diagram(args) -> int:
    from drake_aerial.simulation.diagram import build_diagram
    from drake_aerial.simulation.graphs import write_paper_graphs
    scenario = _load(args)
    closed_loop = build_diagram(scenario)
    written = write_paper_graphs(closed_loop, args.out, svg=not args.no_svg)
    written += _write_quadrotor_graph(scenario, args)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def run_compare(args) -> int:
    from drake_aerial.simulation.compare import compare, compare_table, write_compare
    scenario = _load(args)
    results = compare(scenario)
    written, values = write_compare(results, scenario, args.out)
    window = scenario.metrics_window_start
    print(f"compared both platforms on scenario {args.scenario_name!r} "
          f"({scenario.duration:g} s; errors over [{window:g}, {scenario.duration:g}] s)")
    print(compare_table(values))
    print("wrote " + ", ".join(str(p) for p in written))
    diverged = [name for name, series in results.items() if series["diverged"]]
    if diverged:
        print(f"drake-aerial compare: diverged: {', '.join(diverged)}", file=sys.stderr)
        return 3
    return 0


def _write_quadrotor_graph(scenario, args) -> list:
    """The quadrotor baseline's graph, for models it supports (a planar arm)."""
    from drake_aerial.quadrotor.diagram import build_quadrotor_diagram
    from drake_aerial.quadrotor.reference import check_planar_arm
    from drake_aerial.simulation.graphs import quadrotor_graphs, write_graphs
    try:
        check_planar_arm(scenario.parameters())
        quadrotor = build_quadrotor_diagram(scenario)
    except ValueError:  # e.g. three_joint's non-parallel axes, or a tilted start
        return []
    return write_graphs(quadrotor_graphs(quadrotor), args.out, svg=not args.no_svg)


def _seeds(text: str) -> list[int]:
    """'0..9' or '0,3,5'."""
    if ".." in text:
        first, last = text.split("..")
        return list(range(int(first), int(last) + 1))
    return [int(part) for part in text.split(",")]


def run_sweep(args) -> int:
    from drake_aerial.simulation.sweep import run_sweep as sweep, sweep_table, write_sweep
    _load(args)  # bad input fails here, before any worker starts
    rows = sweep(filename=args.scenario_file, scenario_name=args.scenario_name,
                 scenario_text=args.scenario_text, seeds=_seeds(args.seeds), jobs=args.jobs)
    print(sweep_table(rows))
    print(f"wrote {write_sweep(rows, args.out / 'sweep.json')}")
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
    simulate = commands.add_parser("simulate", help="closed-loop simulation, metrics, figures")
    _add_scenario_flags(simulate)
    simulate.add_argument("--graphviz", type=Path, default=None,
                          help="also write the diagram's Graphviz DOT to this file")
    simulate.add_argument("--meshcat", action="store_true",
                          help="show the run live in Meshcat (localhost; the URL is printed)")
    simulate.add_argument("--meshcat_html", type=Path, default=None, metavar="FILE",
                          help="write Meshcat's self-contained HTML replay of the run")
    simulate.set_defaults(run=run_simulate)
    diagram = commands.add_parser("diagram", help="DOT and SVG graphs of the paper diagram")
    _add_scenario_flags(diagram)
    diagram.add_argument("--no_svg", action="store_true", help="write DOT only")
    diagram.set_defaults(run=run_diagram)
    compare = commands.add_parser(
        "compare", help="the paper platform against a quadrotor baseline, same conditions")
    _add_scenario_flags(compare)
    compare.set_defaults(run=run_compare)
    sweep = commands.add_parser("sweep", help="one scenario over many seeds (robustness)")
    _add_scenario_flags(sweep)
    sweep.add_argument("--seeds", default="0..9", help="'0..9' or '0,3,5' (default 0..9)")
    sweep.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    sweep.set_defaults(run=run_sweep)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except (ValueError, OSError) as e:  # SingularConfigurationError is a ValueError
        print(f"drake-aerial {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
