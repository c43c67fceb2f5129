"""The `drake-aerial` command: `plan` a reference along a scenario's trajectory,
`simulate` the closed loop, export the `diagram` graphs, `sweep` a scenario over many
samples (Monte Carlo) or seeds, `compare` the platform with a quadrotor-arm baseline, or
`compile` the numba kernels ahead (the first command compiles them otherwise, once).

Scenarios are read as in Drake's hardware_sim: the named scenario from a YAML file (by
default the shipped one), then --scenario_text on top.

Every command publishes its files in --out as one set: after a kill at any moment the
folder holds the previous complete set or the new one, never a mix and never a temporary
file (the new set is written into a staging folder beside it, then swapped in with one
rename; see drake_aerial/atomic.py). Files of the folder that the command does not write
are kept. A second run into a folder in use is refused. A sweep also appends each
sample's record to --out's records.jsonl as the sample finishes (see README, "sweep").

Exit status (each command's --help lists those it can return):
  0    the run went to the end
  1    the simulation failed (Drake could not go on, e.g. the integrator could not take
       a step; a sweep records such a sample as failed), or the system refused a file
       operation (e.g. the disk is full), or an internal error (a bug: the line names the
       file holding the traceback, in ~/.cache/drake-aerial/): one line; nothing is written
  2    bad input, or an unusable --out (not creatable, not writable, a file in the way,
       or in use by another run): one line naming the flag or field and the value;
       nothing is written
  3    the run diverged (simulate, compare), or some sample of a sweep diverged or
       failed: the outputs are written and say so ("diverged": true, "status");
       plan --optimize: no trajectory meets the scenario's plan_limits (one line;
       nothing is written)
  130  interrupted by SIGINT (Ctrl-C), 143 by SIGTERM: one line; sweep workers are
       ended; the folder keeps its previous set (a sweep: the samples it recorded)
"""

import argparse
import signal
import sys
from pathlib import Path

from drake_aerial.atomic import Staging, atomic_path, check_output_targets, publish

from drake_aerial.validation import (
    MAX_SEED, drake_condition, drake_failure, escaped, one_line)

#: 128 + the signal's number: interrupted. EXIT_NOT_MET: the run went to the end but did not
#: reach its goal (diverged; a sample diverged or failed; plan --optimize: infeasible).
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NOT_MET = 0, 1, 2, 3


class _Interrupted(BaseException):
    """Raised by the SIGINT/SIGTERM handler, so that every cleanup runs on the way out."""


#: The interrupting signals received. A library (numba, pybind11) may wrap the handler's
#: exception in one of its own, so the interruption is read from here, not its type.
_received: list[int] = []


def _on_signal(signum, frame):
    _received.append(signum)
    if len(_received) == 1:  # a second signal lets the first one's cleanup finish
        raise _Interrupted(signum)


def _catch_interrupts() -> dict:
    """Installs the handler for SIGTERM and SIGINT (unless SIGINT is ignored, as for a
    background job); returns the handlers it replaced."""
    _received.clear()
    previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, _on_signal)}
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, _on_signal)
    return previous


def _add_scenario_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario_file", default=None, metavar="FILE",
                        help="YAML file of named scenarios (default: the shipped one)")
    parser.add_argument("--scenario_name", default="paper", metavar="NAME",
                        help="scenario to read from --scenario_file (default: paper)")
    parser.add_argument("--scenario_text", default="{}", metavar="YAML",
                        help="YAML overrides applied on top of the named scenario")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output folder (its set of files is replaced as a whole)")


def _load(args):
    from drake_aerial.scenario import load_scenario
    return load_scenario(filename=args.scenario_file, scenario_name=args.scenario_name,
                         scenario_text=args.scenario_text)


def _wrote(staging: Staging, paths) -> str:
    return ", ".join(str(staging.final(p)) for p in paths)


def run_plan(args) -> int:
    from drake_aerial.experiments.plan_outputs import (
        flat_platform_refusal, scenario_plan, summary_lines, write_plan)
    from drake_aerial.math.so3 import SingularConfigurationError
    from drake_aerial.model.rotors import FlatPlatformError
    from drake_aerial.model.spec import resolve_model
    from drake_aerial.planning.drake_trajectories import PoseKnots
    from drake_aerial.planning.trajectories import WaypointTrajectory
    try:
        scenario = _load(args)
    except FlatPlatformError as flat:  # say what the plan asks of the flat platform
        if flat.scenario is None:
            raise
        raise flat_platform_refusal(flat.scenario, flat, time_step=args.time_step) from None
    if args.optimize:
        return _run_optimize(args, scenario)
    with publish(args.out, owned={"plan.csv", "plan.png"}, command="plan") as staging:
        try:
            plan = scenario_plan(scenario, time_step=args.time_step)
        except SingularConfigurationError as e:
            if not isinstance(scenario.trajectory, (WaypointTrajectory, PoseKnots)):
                raise
            raise SingularConfigurationError(
                f"{e} (plan --optimize searches a feasible trajectory through the same "
                "waypoints)") from None
        paths = write_plan(plan, staging.folder)
    print(f"planned {len(plan.data)} samples of scenario {args.scenario_name!r} "
          f"({resolve_model(scenario.model_spec()).description}, {scenario.duration:g} s)")
    print("\n".join(summary_lines(plan)))
    print(f"wrote {_wrote(staging, paths)}")
    return EXIT_OK


OPTIMIZE_FILES = {"plan.csv", "plan.png", "trajectory.yaml", "scenario.yaml",
                  "optimize.json"}


def _run_optimize(args, scenario) -> int:
    """`plan --optimize`: exit 3 (one line, nothing written) when no trajectory meets the
    scenario's plan_limits within their max_time_scale."""
    from drake_aerial.experiments.optimize_outputs import summary_lines, write_optimized
    from drake_aerial.experiments.plan_outputs import summary_lines as plan_lines
    from drake_aerial.planning.optimize import InfeasibleTrajectoryError
    try:
        with publish(args.out, owned=OPTIMIZE_FILES, command="plan --optimize") as staging:
            result, paths = write_optimized(scenario, args.scenario_name, staging.folder,
                                            time_step=args.time_step)
    except InfeasibleTrajectoryError as e:
        print(f"drake-aerial plan: infeasible: {e}", file=sys.stderr)
        return EXIT_NOT_MET
    print(f"optimized scenario {args.scenario_name!r}: {len(result.trajectory.times)} "
          f"waypoints, {result.duration:g} s, every margin and limit on the plan's "
          f"{len(result.plan.data)} samples:")
    print("\n".join(summary_lines(result)))
    print("\n".join(plan_lines(result.plan)))
    print(f"wrote {_wrote(staging, paths)}")
    return EXIT_OK


def run_simulate(args) -> int:
    from drake_aerial.experiments.figure_workers import figure_workers
    from drake_aerial.simulation.diagram import build_diagram
    from drake_aerial.simulation.outputs import (
        metrics, overflowed, summary_table, time_series, write_outputs)
    from drake_aerial.simulation.run import simulate
    from drake_aerial.simulation.stand_in import stand_in_series
    from drake_aerial.simulation.divergence import DESCRIPTION as DIVERGED
    scenario = _load(args)
    if args.implementation is not None:  # over the scenario's controller.implementation
        scenario.controller.implementation = args.implementation
        scenario = scenario.validate()  # (the fused controller's refusals)
    owned = {"metrics.json", "log.npz", "figures"}
    # Refused or created before any work; inside --out they join the set.
    targets = check_output_targets(args.out, owned, {"--graphviz": args.graphviz,
                                                     "--meshcat_html": args.meshcat_html})
    graphviz, replay = targets.get("--graphviz"), targets.get("--meshcat_html")
    with publish(args.out, owned=owned, command="simulate") as staging, \
            figure_workers(scenario.duration) as drawing:
        meshcat = _meshcat(args)
        closed_loop = build_diagram(scenario, meshcat=meshcat)
        drawing.rehearse(lambda: stand_in_series(closed_loop),
                         delta=scenario.controller.delta)
        if meshcat is not None:
            closed_loop.visualization.start_recording()
        result = simulate(scenario, closed_loop=closed_loop, progress=True,
                          at=drawing.early(staging.folder / "figures",
                                           log_period=scenario.log_period))
        if meshcat is not None:
            closed_loop.visualization.finish_recording(result.sim_time)
        series = time_series(result)
        # Drawn by the workers while the metrics and the log are computed and written.
        drawn = drawing.draw(series, staging.folder / "figures",
                             delta=scenario.controller.delta, jumps=result.jumps)
        values = metrics(result, series)
        paths = write_outputs(series, values, staging.folder)
        # Each in the set if inside --out, else replaced on its own.
        if graphviz is not None:
            from drake_aerial.simulation.graphs import diagram_dot
            with atomic_path(staging.place(graphviz)) as tmp:
                Path(tmp).write_text(diagram_dot(closed_loop.diagram))
        if replay is not None:
            from drake_aerial.visualization.scene import write_replay
            write_replay(closed_loop.visualization, staging.place(replay))
        figures = drawn()
    print(f"simulated scenario {args.scenario_name!r} for {values['sim_time_s']:g} s")
    for note in closed_loop.resolved.notes():
        print(f"  {note}")
    print(summary_table(values))
    print(f"wrote {_wrote(staging, paths)} and {len(figures)} figures in "
          f"{staging.final(staging.folder / 'figures')}")
    if replay is not None:
        print(f"wrote {args.meshcat_html} (Meshcat replay)")
    if args.meshcat and sys.stdin.isatty():
        input(f"the run's replay is in Meshcat at {meshcat.web_url()}; press Enter to exit")
    if result.diverged:
        print(f"the run diverged at t = {result.sim_time:g} s ({DIVERGED})", file=sys.stderr)
        return EXIT_NOT_MET
    if values["diverged"]:  # (its state stayed finite, a metric did not)
        print(f"the run diverged: {', '.join(overflowed(values['unavailable']))} not finite "
              "(metrics.json: null)", file=sys.stderr)
        return EXIT_NOT_MET
    return EXIT_OK


DIAGRAM_FILES = {f"{stem}.{ext}" for stem in ("paper_closed_loop", "paper_controller",
                                              "quadrotor_closed_loop")
                 for ext in ("dot", "svg")}


def _meshcat(args):
    """A localhost Meshcat when --meshcat or --meshcat_html asks for one, else None."""
    if not args.meshcat and args.meshcat_html is None:
        return None
    from drake_aerial.visualization.scene import start_meshcat
    meshcat = start_meshcat()
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def run_diagram(args) -> int:
    from drake_aerial.simulation.diagram import build_diagram
    from drake_aerial.simulation.graphs import write_paper_graphs
    scenario = _load(args)
    with publish(args.out, owned=DIAGRAM_FILES, command="diagram") as staging:
        written = write_paper_graphs(build_diagram(scenario), staging.folder,
                                     svg=not args.no_svg)
        written += _write_quadrotor_graph(scenario, staging.folder, svg=not args.no_svg)
    print(f"wrote {_wrote(staging, written)}")
    return EXIT_OK


def run_compare(args) -> int:
    from drake_aerial.experiments.compare import COMPARE_FILES, compare, compare_table, \
        write_compare
    scenario = _load(args)
    with publish(args.out, owned=COMPARE_FILES, command="compare") as staging:
        results = compare(scenario)
        written, values = write_compare(results, scenario, staging.folder)
    window = scenario.metrics_window_start
    print(f"compared both platforms on scenario {args.scenario_name!r} "
          f"({scenario.duration:g} s; errors over [{window:g}, {scenario.duration:g}] s)")
    for note in results["quadrotor"].get("notes", ()):
        print(f"  {note}")
    print(compare_table(values))
    print(f"wrote {_wrote(staging, written)}")
    diverged = [name for name, series in results.items() if series["diverged"]]
    if diverged:
        print(f"drake-aerial compare: diverged: {', '.join(diverged)}", file=sys.stderr)
        return EXIT_NOT_MET
    return EXIT_OK


def _write_quadrotor_graph(scenario, out_dir: Path, *, svg: bool) -> list:
    """The quadrotor baseline's graph as compare builds it, for models it supports."""
    from drake_aerial.validation import BadInputError
    from drake_aerial.experiments.compare import compared_scenario
    from drake_aerial.quadrotor.diagram import build_quadrotor_diagram
    from drake_aerial.simulation.graphs import quadrotor_graphs, write_graphs
    try:
        quadrotor = build_quadrotor_diagram(compared_scenario(scenario)[0])
    except BadInputError:  # e.g. a tilted start given, or z1 not the base's y
        return []
    return write_graphs(quadrotor_graphs(quadrotor), out_dir, svg=svg)


def _seeds(text: str) -> list[int]:
    """'0..9' or '0,3,5': integers in Drake's seed range, at least one."""
    from drake_aerial.bounds import MAX_SWEEP_SAMPLES
    from drake_aerial.validation import BadInputError
    try:
        if ".." in text:
            first, last = (int(part) for part in text.split(".."))
            if last - first + 1 > MAX_SWEEP_SAMPLES:
                raise BadInputError(f"--seeds={text!r} is {last - first + 1} seeds, more than "
                                    f"{MAX_SWEEP_SAMPLES} (drake_aerial.bounds)")
            seeds = list(range(first, last + 1))
        else:
            seeds = [int(part) for part in text.split(",")]
    except BadInputError:
        raise
    except ValueError:
        raise BadInputError(f"--seeds={text!r} must be 'FIRST..LAST' or 'A,B,C' of integers") \
            from None
    if not seeds:
        raise BadInputError(f"--seeds={text!r} is an empty range (FIRST > LAST)")
    if len(seeds) > MAX_SWEEP_SAMPLES:
        raise BadInputError(f"--seeds lists {len(seeds)} seeds, more than {MAX_SWEEP_SAMPLES} "
                            "(drake_aerial.bounds)")
    bad = [seed for seed in seeds if not 0 <= seed <= MAX_SEED]
    if bad:
        raise BadInputError(f"--seeds={text!r}: seed {bad[0]} is outside [0, {MAX_SEED}]")
    return seeds


def _sweep_samples(args, scenario):
    from drake_aerial.experiments.sampling import draw_samples, load_sweep, seed_samples
    from drake_aerial.validation import BadInputError
    if args.samples is not None:
        if args.seeds is not None:
            raise BadInputError("--seeds and --samples exclude each other (--samples draws "
                                "the seeds from the sweep description)")
        if args.samples < 1:
            raise BadInputError(f"--samples={args.samples} must be at least 1")
        from drake_aerial.bounds import MAX_SWEEP_SAMPLES
        if args.samples > MAX_SWEEP_SAMPLES:
            raise BadInputError(f"--samples={args.samples} is more than {MAX_SWEEP_SAMPLES} "
                                "(drake_aerial.bounds)")
        sweep = load_sweep(filename=args.sweep_file, sweep_name=args.sweep_name,
                           sweep_text=args.sweep_text)
        return draw_samples(scenario, sweep, args.samples)
    return seed_samples(scenario, _seeds(args.seeds or "0..9"))


def _where(args):
    from drake_aerial.experiments.executors import Where, local_cores
    from drake_aerial.validation import BadInputError
    if args.workers is not None and args.workers < 1:
        raise BadInputError(f"--workers={args.workers} must be at least 1")
    given = [name for name, value in (("--workers", args.workers),
                                      ("--dask_local", args.dask_local),
                                      ("--dask_scheduler", args.dask_scheduler))
             if value is not None]
    if len(given) > 1:
        raise BadInputError(f"{' and '.join(given)} exclude each other (one place to run)")
    if args.dask_local is not None and args.dask_local < 1:
        raise BadInputError(f"--dask_local={args.dask_local} must be at least 1")
    return Where(workers=local_cores() if args.workers is None else args.workers,
                 dask_local=args.dask_local, dask_scheduler=args.dask_scheduler)


def _sweep_scenario(args):
    """The scenario to sweep. Its samples say controller.implementation: blocks: the
    sweep builds each sample's controller itself (fused wherever the fused controller
    runs it, the same records; --blocks: the blocks), so that the samples, their digests
    and the records are the same either way. Says so when the fused controller does not
    run the scenario."""
    from drake_aerial.control.config import Implementation
    from drake_aerial.loop.controller import fused_refusal
    scenario = _load(args)
    scenario.controller.implementation = Implementation.BLOCKS
    refused = fused_refusal(scenario)
    if refused is not None and not args.blocks:
        print(f"drake-aerial sweep: the samples run on the block diagram (the fused "
              f"controller does not run {refused})", file=sys.stderr)
    return scenario


def run_sweep(args) -> int:
    import time

    from drake_aerial.atomic import locked_folder
    from drake_aerial.experiments import sweep as engine
    from drake_aerial.experiments.sweep_summary import (
        summarize, summary_lines, sweep_table, write_summary)
    scenario = _sweep_scenario(args)
    samples = _sweep_samples(args, scenario)  # bad input fails here, before any work
    where = _where(args)
    if where.dask_local is not None or where.capped(len(samples)).workers > 1:
        import copy

        from drake_aerial.warmup import ensure_compiled
        run_as = copy.deepcopy(scenario)  # as the samples run: fused, or the blocks
        run_as.controller.implementation = engine.sample_implementation(
            scenario, "blocks" if args.blocks else None)
        ensure_compiled(run_as)  # here once, not by every local worker at the same time
    with locked_folder(args.out, "sweep") as lock:
        start = time.perf_counter()
        try:
            records = engine.run_samples(
                lock, samples, where, resume=args.resume, keep_failed=args.keep_failed,
                implementation="blocks" if args.blocks else None)
        except BaseException:
            if _received:  # keep the one-line contract: the kept records, then the cause
                print(f"drake-aerial sweep: {engine.recorded(lock.out_dir)} of "
                      f"{len(samples)} samples are recorded in "
                      f"{args.out / engine.RECORDS}; --resume continues", file=sys.stderr)
            raise
        summary = summarize(records, out_dir=args.out,
                            where=where.capped(len(samples)).describe(),
                            wall_time_s=time.perf_counter() - start)
        with publish(args.out, owned=engine.SUMMARY_FILES, lock=lock,
                     command="sweep") as staging:
            paths = write_summary(records, summary, staging.folder, lock.out_dir)
    if len(records) <= 20:
        print(sweep_table(records))
    print("\n".join(summary_lines(summary)))
    from drake_aerial.experiments.sensing_summary import factor_table
    from drake_aerial.experiments.sweep_summary import named_series
    if any((r["parameters"] or {}).get("sensor_entries") for r in records):
        for line in factor_table(records, named_series(args.out, records)):
            print(line)
    print(f"wrote {_wrote(staging, paths[:2])}, {len(paths) - 2} figures, and the "
          f"records in {args.out / engine.RECORDS}")
    return _sweep_status(args, records)


def _sweep_status(args, records) -> int:
    """Exit 3 (with one line per kind) when a sample diverged or failed."""
    diverged = [r for r in records if r["status"] == "diverged"]
    failed = [r["name"] for r in records if r["status"] == "failed"]
    if diverged:
        if args.samples is None:  # --seeds
            seeds = [r["parameters"]["random_seed"] for r in diverged]
            print(f"diverged: seeds {seeds}", file=sys.stderr)
        else:
            print(f"diverged: {', '.join(r['name'] for r in diverged)}", file=sys.stderr)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return EXIT_NOT_MET if diverged or failed else EXIT_OK


def run_compile(args) -> int:
    from drake_aerial.warmup import ALL_PATHS, PAPER_PATHS, compile_paths, module_table
    what = ("every kernel the commands use" if args.all else
            "the kernels of `simulate --scenario_name paper` (--all: every kernel)")
    print(f"compiling (or loading from numba's cache) {what}", flush=True)
    times = compile_paths(ALL_PATHS if args.all else PAPER_PATHS)
    if times.functions:
        print(module_table(times))
    else:
        print("they were already compiled (numba's cache is warm)")
    return EXIT_OK


#: Each exit status's line in the --help of the subcommands that can return it.
_EXITS = {
    "ok": "  0    the command went to the end",
    "failed": "  1    the simulation failed (Drake could not go on, e.g. the integrator could "
              "not\n       take a step): one line; nothing is written",
    "refused": "  1    the system refused a file operation (e.g. the disk is full): one line;"
               "\n       nothing is written",
    "internal": "  1    internal error (a bug of drake-aerial, not of the input): one line "
                "naming\n       the file that holds the traceback; nothing is written",
    "bad_input": "  2    bad input, or an unusable --out (not creatable, not writable, a "
                 "file in the\n       way, or in use by another run): one line naming the "
                 "flag or field and the\n       value; nothing is written",
    "diverged": "  3    the run diverged: the outputs are written and say so "
                "(\"diverged\": true)",
    "either_diverged": "  3    either platform diverged: the outputs are written and say "
                       "which (\"diverged\")",
    "infeasible": "  3    with --optimize: no trajectory meets the scenario's plan_limits "
                  "within their\n       max_time_scale (one line; nothing is written)",
    "samples": "  3    some sample diverged or failed: the outputs are written and say so "
               "(\"status\")",
    "interrupted": "  130  interrupted by SIGINT (Ctrl-C), 143 by SIGTERM: one line; the "
                   "folder keeps its\n       previous set",
    "sweep_interrupted": "  130  interrupted by SIGINT (Ctrl-C), 143 by SIGTERM: one line; "
                         "the workers are ended;\n       --out keeps the samples recorded "
                         "(--resume continues)",
}
_COMMON_FAILURES = ("refused", "internal", "bad_input")


def _exit_status(*keys: str) -> str:
    return "Exit status:\n" + "\n".join(_EXITS[key] for key in keys)


def _command(commands, name: str, help: str, description: str, run, exits,
             *, scenario: bool = True) -> argparse.ArgumentParser:
    """A subcommand: its one-line help (the command list), its description (its --help),
    the scenario flags, and its --help ends in the exit statuses it can return."""
    parser = commands.add_parser(name, help=help, description=description,
                                 epilog=_exit_status(*exits),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    if scenario:
        _add_scenario_flags(parser)
    parser.set_defaults(run=run)
    return parser


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("drake-aerial")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "unknown (not installed)"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="drake-aerial", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    plan = _command(
        commands, "plan", "reference state and feed-forward input along the trajectory",
        "Samples the scenario's end-effector trajectory and computes, by differential "
        "flatness\n(Theorem 1), the reference state of base and arm and the feed-forward "
        "input along it;\nwrites plan.csv and plan.png. With --optimize, first searches a "
        "smooth trajectory\nthrough the scenario's waypoints that meets its plan_limits.",
        run_plan, ("ok", *_COMMON_FAILURES, "infeasible", "interrupted"))
    plan.add_argument("--time_step", type=float, default=None, metavar="SECONDS",
                      help="sample interval; default: the scenario's plan_time_step (0.01)")
    plan.add_argument("--optimize", action="store_true",
                      help="search a smooth trajectory through the scenario's waypoints that "
                           "meets its plan_limits (stretching time if needed); also writes "
                           "trajectory.yaml, scenario.yaml and optimize.json")
    simulate = _command(
        commands, "simulate", "closed-loop simulation, metrics, figures",
        "Simulates the scenario's closed loop (the paper's controller on the aerial "
        "manipulator,\nin Drake) and writes its metrics (metrics.json), its logs (log.npz) "
        "and the paper's\nfigures; prints the end-effector tracking errors.",
        run_simulate, ("ok", "failed", *_COMMON_FAILURES, "diverged", "interrupted"))
    simulate.add_argument("--implementation", choices=("blocks", "fused"), default=None,
                          help="build the controller as one system per block (blocks) or "
                               "as one fused system (the same numbers, faster); default: "
                               "the scenario's controller.implementation")
    simulate.add_argument("--graphviz", type=Path, default=None, metavar="FILE",
                          help="also write the diagram's Graphviz DOT to this file")
    simulate.add_argument("--meshcat", action="store_true",
                          help="show the run live in Meshcat (localhost; the URL is printed)")
    simulate.add_argument("--meshcat_html", type=Path, default=None, metavar="FILE",
                          help="write Meshcat's self-contained HTML replay of the run")
    diagram = _command(
        commands, "diagram", "DOT and SVG graphs of the paper diagram",
        "Builds the scenario's closed loop and writes the Graphviz graphs (DOT, and SVG "
        "with\nGraphviz's dot) of the paper's closed loop, of its controller and, for a "
        "planar arm, of\nthe quadrotor baseline's closed loop.",
        run_diagram, ("ok", *_COMMON_FAILURES, "interrupted"))
    diagram.add_argument("--no_svg", action="store_true", help="write DOT only")
    _command(
        commands, "compare", "the paper platform against a quadrotor baseline",
        "Simulates the paper's platform and a quadrotor-arm baseline (geometric control) "
        "on the\nsame scenario and perturbations; writes the errors of both and their "
        "figures.",
        run_compare, ("ok", "failed", *_COMMON_FAILURES, "either_diverged", "interrupted"))
    sweep = _command(
        commands, "sweep", "Monte Carlo robustness: one scenario over many samples or seeds",
        "Simulates one scenario many times, each with its own random seed (--seeds) or "
        "with\nperturbed gains, model and start drawn from a sweep description "
        "(--samples), in\nparallel; records each sample as it finishes (records.jsonl, "
        "--resume continues) and\nwrites the summary (sweep.json, summary.json, figures).",
        run_sweep, ("ok", *_COMMON_FAILURES, "samples", "sweep_interrupted"))
    sweep.add_argument("--samples", type=int, default=None, metavar="N",
                       help="draw this many samples from the sweep description "
                            "(--sweep_file/--sweep_name/--sweep_text)")
    sweep.add_argument("--seeds", default=None, metavar="SEEDS",
                       help=f"instead of --samples: the scenario once per seed, '0..9' or "
                            f"'0,3,5', each in [0, {MAX_SEED}] (the default: 0..9)")
    sweep.add_argument("--sweep_file", default=None, metavar="FILE",
                       help="YAML file of named sweeps (default: the shipped sweeps.yaml)")
    sweep.add_argument("--sweep_name", default=None, metavar="NAME",
                       help="sweep to read from --sweep_file (default: perturbed)")
    sweep.add_argument("--sweep_text", default="{}", metavar="YAML",
                       help="YAML overrides applied on top of the named sweep")
    sweep.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local worker processes (default: the number of cores; never "
                            "more than the samples left; 1 runs in this process)")
    sweep.add_argument("--jobs", dest="workers", type=int, help=argparse.SUPPRESS)
    for flag in ("--dask_local", "--dask-local"):
        sweep.add_argument(flag, dest="dask_local", type=int, default=None, metavar="N",
                           help=argparse.SUPPRESS if "-" in flag[2:] else
                           "run on a dask LocalCluster of N worker processes "
                           "(pip install 'drake-aerial[dask]')")
    for flag in ("--dask_scheduler", "--dask-scheduler"):
        sweep.add_argument(flag, dest="dask_scheduler", default=None, metavar="ADDRESS",
                           help=argparse.SUPPRESS if "-" in flag[2:] else
                           "run on the running dask cluster at ADDRESS (refused if it "
                           "does not answer within 5 s)")
    sweep.add_argument("--blocks", action="store_true",
                       help="run every sample on the block diagram (by default the fused "
                            "controller runs every sample it can: the same records)")
    sweep.add_argument("--resume", action="store_true",
                       help="keep the samples recorded in --out's records.jsonl and run "
                            "the others (the failed ones again)")
    sweep.add_argument("--keep_failed", action="store_true",
                       help="with --resume: keep the failed samples' records rather than "
                            "run them again")
    compile_kernels = _command(
        commands, "compile", "compile the numba kernels ahead (make setup does it)",
        "Compiles the numba kernels that `simulate --scenario_name paper` uses (with "
        "--all: every\nkernel the commands use), with a line per kernel while it compiles "
        "and its CPU time,\nand caches them beside their sources; a command run later "
        "starts at once. A kernel\nleft out compiles on its first use (the command says "
        "so, a line per kernel).",
        run_compile, ("ok", "refused", "internal", "interrupted"), scenario=False)
    compile_kernels.add_argument("--all", action="store_true",
                                 help="every kernel of every command (make test does it)")
    return parser


#: Where the traceback of an internal error goes: $XDG_CACHE_HOME/drake-aerial/ (by default
#: ~/.cache/drake-aerial/), else the system's temporary folder.
REPORT_TO = "report it with that file and the command line to the maintainers of drake-aerial"


#: The longest line an error prints (characters): a message is never the input echoed.
MAX_ERROR_LINE = 2000


def _line(e: BaseException) -> str:
    """The exception's message as one printable line (control characters escaped), cut
    at MAX_ERROR_LINE."""
    text = escaped(one_line(e))
    return text if len(text) <= MAX_ERROR_LINE else text[:MAX_ERROR_LINE - 3] + "..."


def _bad_input(e: BaseException) -> bool:
    from drake_aerial.atomic import OutputFolderError
    from drake_aerial.validation import BadInputError  # SingularConfigurationError is one
    return isinstance(e, (BadInputError, OutputFolderError))


def _traceback_folder() -> Path:
    import os
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                            ".cache")
    return Path(cache) / "drake-aerial"


def _write_traceback(argv) -> Path:
    """The current exception's traceback (and the command line) in a new file."""
    import os
    import tempfile
    import time
    import traceback
    text = (f"drake-aerial {_version()}, Python {sys.version.split()[0]}\n"
            f"command: drake-aerial {' '.join(argv)}\n\n{traceback.format_exc()}")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for folder in (_traceback_folder(), Path(tempfile.gettempdir())):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f"traceback-{stamp}-", suffix=".txt",
                                        dir=folder)
            with os.fdopen(fd, "w") as f:
                f.write(text)
            return Path(name)
        except OSError:
            continue
    raise OSError("no writable folder for the traceback")


def _drake_failure_mid_run(error: Exception) -> bool:
    """A RuntimeError out of a running simulation (the integrator could not take a step,
    a system's event failed): the simulation failed. One out of building or wiring the
    diagram is a bug, reported with its traceback."""
    if not isinstance(error, RuntimeError) or isinstance(
            error, (NotImplementedError, RecursionError)):
        return False
    from drake_aerial.simulation.run import raised_while_advancing
    return raised_while_advancing(error)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    previous = _catch_interrupts()
    try:
        if args.command == "compile":
            return args.run(args)
        from drake_aerial.warmup import compile_notice
        with compile_notice(args.command):
            return args.run(args)
    except BaseException as e:
        prefix = f"drake-aerial {args.command}"
        if _received:
            name = signal.Signals(_received[0]).name
            print(f"{prefix}: interrupted ({name})", file=sys.stderr)
            return 128 + _received[0]
        # pydrake raises a failed internal condition of Drake as SystemExit (mid-run, a
        # RuntimeError of its text): a bug here (an input that causes one is refused
        # before Drake sees it; in validation it is a BadInputError).
        failure = drake_failure(e)
        if not isinstance(e, Exception) and failure is None:  # SystemExit, KeyboardInterrupt
            raise
        if _bad_input(e):
            print(f"{prefix}: error: {_line(e)}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if failure is None and _drake_failure_mid_run(e):
            print(f"{prefix}: failed: {_line(e)}", file=sys.stderr)
            return EXIT_FAILED
        if isinstance(e, OSError):  # the system's refusal: disk full, permissions, ...
            print(f"{prefix}: failed: {_line(e)}", file=sys.stderr)
            return EXIT_FAILED
        try:
            where = f"the traceback is in {_write_traceback(argv)}"
        except OSError:
            where = "the traceback could not be written"
        what = (f"Drake's internal condition failed: {drake_condition(failure)}"
                if failure is not None else f"{type(e).__name__}: {_line(e)}")
        print(f"{prefix}: internal error (a bug of drake-aerial, not of the input): "
              f"{what}; {where}; {REPORT_TO}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def command() -> None:
    """The `drake-aerial` script: `main` on the command line, then the end of the process
    without the interpreter's own teardown, which frees numba's and Drake's objects one by
    one (0.2-0.4 s for nothing): the exit handlers run (multiprocessing's end the workers),
    the streams are flushed, and the process exits with main's status."""
    code = main()
    import atexit
    import os
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    command()
