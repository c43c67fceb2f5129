"""Benchmark: the `paper` scenario against its no-Python floor, with a per-block budget.

    .venv/bin/python benchmarks/bench_paper.py [--runs 5] [--duration 10] [--out FILE]

In one process, in interleaved rounds (so that the shared machine's load falls on all
alike): `paper` as shipped (everything on, the block diagram); `paper` on the fused
controller (controller.implementation: fused; its command must be the blocks' bit for
bit, on the same step count); its floor, the identical diagram with every Python system
replaced by Drake's C++ sources (the paper run's command replayed through a zero-order
hold at the control period) on the same integrator and the same step sequence
(fixed-step RK3 cut at the same events: the step counts are printed and must match),
and the floor on the plant registered with its SceneGraph as the closed loop's (the
shipped diagram without its Python systems); the fused run with its tick replaced by
its recorded outcome (`fused_replay`: the diagram, Drake's dispatch of the update, the
witness list and the state writes, without the tick's own work); and `paper` with each
Python block's callbacks timed (exclusive of the blocks they call through ports). Each run's wall
time and CPU time (of this process: what the machine's other load does not inflate) are
kept, both over the same window in every run (the simulator's Initialize and AdvanceTo);
medians are printed. The per-tick budget, in CPU time: trajectory source, flatness inverse, locked law, shape law, the
witness guard, the step monitor (none in `paper`: its shape tick checks divergence), the
integration (the floor) and the framework (what is left of the instrumented run: events,
port evaluations across systems, state copies, loggers, and the timers themselves),
adding up to the instrumented run's CPU time.
Last, the cost of one control tick for arms of n = 1..6 joints and of four empty Python
systems at the control rate. Results also go to a JSON file.
"""

import argparse
import collections
import copy
import functools
import json
import statistics
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource, LogVectorOutput, TrajectorySource, ZeroOrderHold)
from pydrake.trajectories import PiecewisePolynomial

from drake_aerial.model.parameters import (
    AerialManipulatorParameters, LinkParameters, paper_parameters)
from drake_aerial.model.plant import add_plant_with_scene_graph, make_plant
from drake_aerial.planning.trajectories import JointReference
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation import run as run_module
from drake_aerial.simulation.diagram import add_actuation, build_diagram
from drake_aerial.simulation.run import initial_plant_state, simulate
from drake_aerial.systems.flatness_inverse import FlatnessInverse
from drake_aerial.systems.fused_controller import FusedController
from drake_aerial.systems.locked_controller import LockedController
from drake_aerial.systems.shape_controller import ShapeController
from drake_aerial.systems.trajectory_source import FlatOutputTrajectorySource

#: The Python callbacks of each block, as the systems declare them.
BLOCKS = {
    "trajectory_source": (FlatOutputTrajectorySource, ("_calc", "_calc_block")),
    "flatness_inverse": (FlatnessInverse, ("_calc_y2", "_calc_theorem1", "_calc",
                                           "_update_branches")),
    "locked_law": (LockedController, ("_calc_output", "_integrate")),
    "shape_law": (ShapeController, ("_tick", "_initialize", "_jump")),
    "guard": (ShapeController, ("_guard", "DoGetWitnessFunctions")),
}


class _Timers:
    """Exclusive wall time and call counts per block: a callback's time minus the time of
    the callbacks it triggers (through port evaluations) in other blocks."""

    def __init__(self, clock=time.process_time):
        self.clock = clock
        self.seconds = collections.Counter()
        self.calls = collections.Counter()
        self._stack = []

    def wrap(self, block, function):
        @functools.wraps(function)
        def timed(*args, **kwargs):
            start = self.clock()
            self._stack.append(0.0)
            try:
                return function(*args, **kwargs)
            finally:
                elapsed = self.clock() - start
                children = self._stack.pop()
                self.seconds[block] += elapsed - children
                self.calls[block] += 1
                if self._stack:
                    self._stack[-1] += elapsed
        return timed


def _instrumented_paper_run(scenario):
    """One `paper` run with every block's callbacks (and the monitor) timed."""
    timers = _Timers()
    originals = []
    for block, (cls, names) in BLOCKS.items():
        for name in names:
            original = cls.__dict__[name]
            originals.append((cls, name, original))
            setattr(cls, name, timers.wrap(block, original))

    class TimedSimulator(Simulator):
        def set_monitor(self, monitor):
            super().set_monitor(timers.wrap("monitor", monitor))

    run_module.Simulator = TimedSimulator
    try:
        result = _paper_run(scenario)
    finally:
        run_module.Simulator = Simulator
        for cls, name, original in originals:
            setattr(cls, name, original)
    return result, timers


def _paper_run(scenario, implementation="blocks"):
    """One run of ``scenario``; its wall and CPU time over the floor's window, the
    simulator's Initialize and AdvanceTo (`simulation.run.advance`), not simulate()'s
    checks around them or the logs' collection after."""
    scenario = copy.deepcopy(scenario)
    scenario.controller.implementation = implementation
    closed_loop = build_diagram(scenario)
    cpu = []
    advance = run_module.advance

    def timed_advance(simulator, duration):
        start = time.process_time()
        try:
            advance(simulator, duration)
        finally:
            cpu.append(time.process_time() - start)
    run_module.advance = timed_advance
    try:
        result = simulate(scenario, closed_loop=closed_loop)
    finally:
        run_module.advance = advance
    cpu = cpu[0]
    integrator = result.simulator.get_integrator()
    return {"wall": result.wall_time, "cpu": cpu, "steps": integrator.get_num_steps_taken(),
            "derivatives": integrator.get_num_derivative_evaluations(),
            "sim": result.sim_time, "result": result}


class _FusedReplay:
    """The fused controller's tick replaced by its recorded outcome: a recording run
    keeps, per tick, the state the tick wrote (command, diagnostics, memory); a replay
    run writes those back and does nothing else. What is left over the floor is the
    fused diagram itself (the trajectory source the loggers read, the SceneGraph), Drake's
    dispatch of one unrestricted Python update per tick, its witness list and the state
    writes: the part of the fused run that no faster tick can remove."""

    def __init__(self):
        self.ticks = {}
        self._tick = FusedController.__dict__["_tick"]

    def _key(self, context):
        return round(context.get_time() / self.period)

    def record(self, scenario):
        self.period = scenario.controller.control_period
        tick = self._tick

        def recording(controller, context, state):
            status = tick(controller, context, state)
            discrete = state.get_discrete_state()
            self.ticks[self._key(context)] = tuple(
                discrete.value(index).copy() for index in controller.state_groups())
            return status
        return self._with(recording, scenario)

    def replay(self, scenario):
        def replaying(controller, context, state):
            discrete = state.get_mutable_discrete_state()
            for index, value in zip(controller.state_groups(),
                                    self.ticks[self._key(context)]):
                discrete.set_value(index, value)
        return self._with(replaying, scenario)

    def _with(self, tick, scenario):
        FusedController._tick = tick
        try:
            return _paper_run(scenario, "fused")
        finally:
            FusedController._tick = self._tick


def _floor_run(scenario, paper_result, scene_graph=False, extra=None):
    """The paper diagram with every Python system replaced by C++ sources, on the paper's
    integrator settings (and so, with fixed steps, on its step sequence). With
    ``scene_graph`` the plant is registered with its SceneGraph as the closed loop's is
    (the shipped diagram without its Python systems). ``extra(builder, plant)``, if
    given, adds more C++ systems before the diagram is built."""
    resolved = resolve(scenario)
    parameters = resolved.parameters
    n = parameters.n
    t, command_samples = paper_result.logs["command"]
    q0, v0 = initial_plant_state(resolved)
    builder = DiagramBuilder()
    if scene_graph:
        plant, _ = add_plant_with_scene_graph(builder, parameters, url=resolved.model.url,
                                              model_file=resolved.model.loaded)
    else:
        plant = builder.AddNamedSystem("plant", make_plant(parameters,
                                                           url=resolved.model.url))
    command = builder.AddNamedSystem("command", TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(t, command_samples.T)))
    period = scenario.controller.control_period
    hold = builder.AddNamedSystem("hold", ZeroOrderHold(period, 5 + n))
    builder.Connect(command.get_output_port(), hold.get_input_port())
    actuation = add_actuation(builder, resolved, plant, hold.get_output_port())
    # The same loggers: the paper's Python-computed signals become constants here.
    logged = [plant.get_state_output_port(), hold.get_output_port(),
              actuation.actuators.GetOutputPort("applied"),
              actuation.disturbance.get_output_port()]
    for name in ("shape_diagnostics", "R_WE_desired", "p_WE_desired"):
        size = paper_result.logs[name][1].shape[1]
        logged.append(builder.AddNamedSystem(f"constant_{name}", ConstantVectorSource(
            np.zeros(size))).get_output_port())
    for port in logged:
        LogVectorOutput(port, builder, scenario.log_period)
    if extra is not None:
        extra(builder, plant)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(copy.copy(scenario.simulator_config), simulator)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    actuation.set_trim(context, command_samples[0])
    context.SetAccuracy(scenario.simulator_config.accuracy)
    start, cpu = time.perf_counter(), time.process_time()
    simulator.Initialize()
    simulator.AdvanceTo(min(scenario.duration, t[-1]))
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    integrator = simulator.get_integrator()
    return {"wall": wall, "cpu": cpu, "steps": integrator.get_num_steps_taken(),
            "derivatives": integrator.get_num_derivative_evaluations(),
            "sim": context.get_time()}


def _summary(runs):
    walls = [r["wall"] for r in runs]
    median = statistics.median(walls)
    return {"wall_median_s": median, "wall_min_s": min(walls), "wall_max_s": max(walls),
            "cpu_median_s": statistics.median(r["cpu"] for r in runs),
            "realtime_factor": runs[0]["sim"] / median, "steps": runs[0]["steps"],
            "derivative_evaluations": runs[0]["derivatives"], "sim_time_s": runs[0]["sim"]}


def budget(instrumented_cpu, floor_cpu, block_seconds, ticks):
    """µs of CPU per control tick of each part; the framework is what the parts leave of
    the instrumented run, so that they add up to it."""
    parts = dict(block_seconds)
    parts["integration (floor)"] = floor_cpu
    parts["framework"] = instrumented_cpu - sum(parts.values())
    return {name: seconds / ticks * 1e6 for name, seconds in parts.items()}


def _arm(n: int) -> AerialManipulatorParameters:
    base = paper_parameters()
    links = [LinkParameters(mass=0.1, inertia=[2e-5, 2.2e-4, 2.2e-4], length=0.15,
                            joint_axis=[0.0, -1.0, 0.0] if i % 2 == 0 else [0.0, 0.0, 1.0])
             for i in range(n)]
    return AerialManipulatorParameters(base=base.base, links=links).validate()


def _tick_timer(n: int):
    """A function timing one control tick's Python work for an n-joint arm: the
    trajectory source, the flatness inverse, the locked and the shape law, as the
    simulator runs them (a new time invalidates every cache)."""
    scenario = load_scenario(scenario_name="paper")
    scenario.custom_model = _arm(n)
    scenario.joint_references = [JointReference(value=0.2)] * (n - 1)
    scenario.initial_joints = [-0.5] + [0.2] * (n - 1)
    scenario.uncertainty = None
    scenario.controller.k_r = [1.0] * n
    scenario.controller.k_rdot = [0.1] * n
    scenario.controller.ki_r = [2.0] * n
    scenario.disturbance.amplitude = [2.0, 2.0, 2.0, 0.2, 0.2, 0.2] + [0.1] * n
    closed_loop = build_diagram(scenario)
    context = closed_loop.diagram.CreateDefaultContext()
    plant = closed_loop.plant
    q0, v0 = closed_loop.initial_state
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    shape = closed_loop.controller.shape
    shape_context = shape.GetMyContextFromRoot(context)
    period = scenario.controller.control_period
    tick = [0]

    def one_tick() -> float:
        tick[0] += 1
        context.SetTime(tick[0] * period)
        start = time.process_time()
        shape.Evaluate(shape_context)
        return time.process_time() - start

    return one_tick


def control_tick_costs(arms=range(1, 7), rounds: int = 5, ticks: int = 100) -> dict:
    """Median CPU seconds of one control tick per arm size n, in interleaved rounds."""
    timers = {n: _tick_timer(n) for n in arms}
    for timer in timers.values():
        for _ in range(20):  # warm-up (loads the kernels for this arm's shapes)
            timer()
    samples = {n: [] for n in arms}
    for _ in range(rounds):
        for n, timer in timers.items():
            samples[n].extend(timer() for _ in range(ticks))
    return {n: statistics.median(values) for n, values in samples.items()}


class _EmptyTick(LeafSystem):
    """A Python system that does nothing but a periodic update: the framework's cost."""

    def __init__(self, period: float):
        super().__init__()
        self.DeclareStateOutputPort("u", self.DeclareDiscreteState(7))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._tick)

    def _tick(self, context, state):
        state.get_mutable_discrete_state(0).set_value(np.zeros(7))


def empty_python_systems_cost(period: float, duration: float, count: int = 4) -> float:
    """CPU seconds of `count` empty Python systems ticking at 1/period for `duration`."""
    builder = DiagramBuilder()
    for _ in range(count):
        builder.AddSystem(_EmptyTick(period))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    return time.process_time() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=None,
                        help="JSON file (default benchmarks/results_<duration>s.json)")
    args = parser.parse_args()
    if args.out is None:
        args.out = Path(f"benchmarks/results_{args.duration:g}s.json")
    scenario = load_scenario(scenario_text=f"{{duration: {args.duration}}}")
    _paper_run(load_scenario(scenario_text="{duration: 0.2}"))  # warm-up
    reference = _paper_run(scenario)
    _floor_run(scenario, reference["result"])  # warm-up
    _paper_run(load_scenario(scenario_text="{duration: 0.2}"), "fused")  # warm-up
    replay = _FusedReplay()
    replay.record(scenario)
    paper_runs, fused_runs, floor_runs, instrumented_runs = [], [], [], []
    scene_graph_runs, replay_runs = [], []
    for _ in range(args.runs):  # interleaved
        paper_runs.append(_paper_run(scenario))
        fused_runs.append(_paper_run(scenario, "fused"))
        replay_runs.append(replay.replay(scenario))
        floor_runs.append(_floor_run(scenario, reference["result"]))
        scene_graph_runs.append(_floor_run(scenario, reference["result"], scene_graph=True))
        instrumented_runs.append(_instrumented_paper_run(scenario))
    for run in fused_runs + replay_runs:  # the same run: the same command and steps
        assert np.array_equal(run["result"].logs["command"][1],
                              reference["result"].logs["command"][1])
        assert run["steps"] == reference["steps"]
    results = {"paper": _summary(paper_runs), "fused": _summary(fused_runs),
               "fused_replay": _summary(replay_runs),
               "floor": _summary(floor_runs),
               "floor_with_scene_graph": _summary(scene_graph_runs),
               "instrumented": _summary([run for run, _ in instrumented_runs])}
    for clock in ("wall", "cpu"):
        for name in ("paper", "fused", "fused_replay", "floor_with_scene_graph"):
            results[f"ratio_{clock}_{name}_over_floor"] = (
                results[name][f"{clock}_median_s"] / results["floor"][f"{clock}_median_s"])
    period = scenario.controller.control_period
    ticks = round(args.duration / period)
    names = (*BLOCKS, "monitor")
    block_seconds = {name: statistics.median(timers.seconds[name]
                                             for _, timers in instrumented_runs)
                     for name in names}
    results["fused_controller_cpu_us_per_tick"] = (
        results["fused"]["cpu_median_s"] - results["floor"]["cpu_median_s"]) / ticks * 1e6
    results["fused_replay_cpu_us_per_tick"] = (
        results["fused_replay"]["cpu_median_s"] - results["floor"]["cpu_median_s"]
    ) / ticks * 1e6
    results["budget_cpu_us_per_tick"] = budget(
        results["instrumented"]["cpu_median_s"], results["floor"]["cpu_median_s"],
        block_seconds, ticks)
    timers = instrumented_runs[0][1]
    results["python_callbacks_per_tick"] = {name: timers.calls[name] / ticks
                                            for name in names}
    results["control_tick_cost_s"] = control_tick_costs()
    results["control_rate_hz"] = 1.0 / period
    results["four_empty_python_systems_s"] = empty_python_systems_cost(period, args.duration)
    config = scenario.simulator_config
    results["integrator"] = {"scheme": config.integration_scheme,
                             "error_control": config.use_error_control,
                             "max_step_size": config.max_step_size}
    _print(results)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2, allow_nan=False) + "\n")
    print(f"wrote {args.out}")


def _print(results):
    integrator = results["integrator"]
    print(f"integrator {integrator['scheme']}, error control {integrator['error_control']}, "
          f"max step {integrator['max_step_size']:.6g} s; control rate "
          f"{results['control_rate_hz']:.0f} Hz")
    for name in ("paper", "fused", "fused_replay", "floor", "floor_with_scene_graph",
                 "instrumented"):
        r = results[name]
        print(f"{name:22s} wall median {r['wall_median_s']:.3f} s (min {r['wall_min_s']:.3f}, "
              f"max {r['wall_max_s']:.3f}), CPU median {r['cpu_median_s']:.3f} s, "
              f"realtime x{r['realtime_factor']:.2f}, steps {r['steps']}, "
              f"derivative evaluations {r['derivative_evaluations']}")
    for name in ("paper", "fused", "fused_replay", "floor_with_scene_graph"):
        print(f"ratio {name} / floor: wall {results[f'ratio_wall_{name}_over_floor']:.2f}, "
              f"CPU {results[f'ratio_cpu_{name}_over_floor']:.2f}")
    print(f"fused controller over the floor: {results['fused_controller_cpu_us_per_tick']:.1f}"
          " CPU us per control tick, of which the replayed tick (no work of its own) "
          f"{results['fused_replay_cpu_us_per_tick']:.1f}")
    print("budget, CPU us per control tick (adds up to the instrumented run's CPU time):")
    for name, us in results["budget_cpu_us_per_tick"].items():
        calls = results["python_callbacks_per_tick"].get(name)
        extra = f"   ({calls:.2f} Python calls per tick)" if calls is not None else ""
        print(f"  {name:22s} {us:7.1f}{extra}")
    print(f"  {'total':22s} {sum(results['budget_cpu_us_per_tick'].values()):7.1f}")
    print(f"four empty Python systems at the control rate (CPU): "
          f"{results['four_empty_python_systems_s']:.3f} s")
    for n, cost in results["control_tick_cost_s"].items():
        print(f"control tick (CPU), n = {n}: {cost * 1e6:.0f} us")


if __name__ == "__main__":
    main()
