"""Benchmark: the `paper` scenario against the no-Python floor, in one run.

    .venv/bin/python benchmarks/bench_paper.py [--runs 5] [--duration 10] [--out FILE]

For `paper` and for the floor, it prints the median and min/max wall time of `runs` runs
after a warm-up, the realtime factor, integrator steps, derivative evaluations and the
evaluations per simulated second of each Python block (the shape law, the locked law, the
flatness inverse), then the ratio wall(paper) / wall(floor) and the cost of one control
tick (trajectory source, flatness inverse, locked and shape controllers) for arms of
n = 1..6 joints. Results also go to a JSON file.

The floor is the identical diagram (plant, actuators, input mapping, disturbance, the
same loggers and integrator settings) with every Python system replaced by Drake's C++
sources: the paper run's logged command is replayed through a zero-order hold at the
control period, so the integrator meets the same event grid. Open loop the vehicle is
unstable and the replay drifts off the closed-loop motion, which makes the floor's error
control work far harder than the paper's; `floor_paper_steps` therefore also runs it on
the paper run's own step sequence (fixed-step, one step per control period, cut at the
same events: the paper's error-controlled RK5 takes exactly those steps), which is the
same integration work with no Python.
"""

import argparse
import contextlib
import copy
import importlib
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource, LogVectorOutput, TrajectorySource, ZeroOrderHold)
from pydrake.trajectories import PiecewisePolynomial

from drake_aerial.model.parameters import (
    AerialManipulatorParameters, LinkParameters, paper_parameters)
from drake_aerial.model.plant import make_plant
from drake_aerial.planning.trajectories import JointReference
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import add_actuation, build_diagram
from drake_aerial.simulation.run import initial_plant_state, simulate

#: The Python blocks' per-tick work, counted: (name, module, function it calls).
COUNTED = (("shape_law", "drake_aerial.systems.shape_controller", "shape_law"),
           ("locked_law", "drake_aerial.systems.locked_controller", "locked_force"),
           ("flatness_inverse", "drake_aerial.systems.flatness_inverse", "flat_output_to_y2"),
           ("theorem1_reference", "drake_aerial.systems.flatness_inverse",
            "reference_from_y2"))


@contextlib.contextmanager
def _counting(counts: dict):
    """Counts the calls of each COUNTED function (as the systems look it up)."""
    originals = []
    for name, module_name, function in COUNTED:
        module = importlib.import_module(module_name)
        original = getattr(module, function)
        originals.append((module, function, original))

        def counted(*args, _original=original, _name=name, **kwargs):
            counts[_name] += 1
            return _original(*args, **kwargs)

        setattr(module, function, counted)
    try:
        yield
    finally:
        for module, function, original in originals:
            setattr(module, function, original)


def _paper_run(scenario):
    counts = {name: 0 for name, _, _ in COUNTED}
    closed_loop = build_diagram(scenario)
    with _counting(counts):
        result = simulate(scenario, closed_loop=closed_loop)
    integrator = result.simulator.get_integrator()
    return {"wall": result.wall_time, "steps": integrator.get_num_steps_taken(),
            "derivatives": integrator.get_num_derivative_evaluations(),
            "evaluations": counts, "sim": result.sim_time, "result": result}


def _floor_run(scenario, paper_result, *, paper_steps: bool = False):
    """The paper diagram with every Python system replaced by C++ sources.

    With ``paper_steps`` the integrator takes the paper run's step sequence (fixed-step,
    one step per control period, cut at the same events) instead of its error control:
    open loop the vehicle is unstable, and the drifting replay makes error control work
    far harder than in the closed loop."""
    parameters = scenario.parameters()
    n = parameters.n
    t, command_samples = paper_result.logs["command"]
    q0, v0 = initial_plant_state(scenario)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", make_plant(parameters, url=scenario.model_url()))
    command = builder.AddNamedSystem("command", TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(t, command_samples.T)))
    period = scenario.controller.control_period
    hold = builder.AddNamedSystem("hold", ZeroOrderHold(period, 5 + n))
    builder.Connect(command.get_output_port(), hold.get_input_port())
    actuation = add_actuation(builder, scenario, plant, parameters, hold.get_output_port())
    # The same loggers: the paper's Python-computed signals become constants here.
    logged = [plant.get_state_output_port(), hold.get_output_port(),
              actuation.actuators.GetOutputPort("applied"),
              actuation.disturbance.get_output_port()]
    for name in ("attitude_error", "R_WE_desired", "p_WE_desired"):
        size = paper_result.logs[name][1].shape[1]
        logged.append(builder.AddNamedSystem(f"constant_{name}", ConstantVectorSource(
            np.zeros(size))).get_output_port())
    for port in logged:
        LogVectorOutput(port, builder, scenario.log_period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    config = copy.copy(scenario.simulator_config)
    if paper_steps:
        config.use_error_control = False
        config.max_step_size = period
    ApplySimulatorConfig(config, simulator)
    context = simulator.get_mutable_context()
    diagram.SetRandomContext(context, RandomGenerator(scenario.random_seed))
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    actuation.set_trim(context, command_samples[0])
    context.SetAccuracy(scenario.simulator_config.accuracy)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(min(scenario.duration, t[-1]))
    wall = time.perf_counter() - start
    integrator = simulator.get_integrator()
    return {"wall": wall, "steps": integrator.get_num_steps_taken(),
            "derivatives": integrator.get_num_derivative_evaluations(),
            "evaluations": {name: 0 for name, _, _ in COUNTED}, "sim": context.get_time()}


def _summary(runs):
    walls = [r["wall"] for r in runs]
    sim = runs[0]["sim"]
    median = statistics.median(walls)
    return {"wall_median_s": median, "wall_min_s": min(walls), "wall_max_s": max(walls),
            "realtime_factor": sim / median, "steps": runs[0]["steps"],
            "derivative_evaluations": runs[0]["derivatives"],
            "evaluations_per_sim_s": {name: count / sim
                                      for name, count in runs[0]["evaluations"].items()},
            "sim_time_s": sim}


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
    scenario.uncertainty.enabled = False
    scenario.controller.k_r = [1.0] * n
    scenario.controller.k_rdot = [0.1] * n
    scenario.controller.ki_r = [2.0] * n
    scenario.disturbance.amplitude = [2.0, 2.0, 2.0, 0.2, 0.2, 0.2] + [0.1] * n
    closed_loop = build_diagram(scenario)
    context = closed_loop.diagram.CreateDefaultContext()
    plant = closed_loop.plant
    q0, v0 = initial_plant_state(scenario)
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
        start = time.perf_counter()
        shape.Evaluate(shape_context)
        return time.perf_counter() - start

    return one_tick


def control_tick_costs(arms=range(1, 7), rounds: int = 5, ticks: int = 100) -> dict:
    """Median seconds of one control tick per arm size n. The arms are timed in
    interleaved rounds, so that the machine's drifting load falls on all of them alike."""
    timers = {n: _tick_timer(n) for n in arms}
    for timer in timers.values():
        for _ in range(20):  # warm-up (compiles the kernels for this arm's shapes)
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
    """Wall seconds of `count` empty Python systems ticking at 1/period for `duration`."""
    builder = DiagramBuilder()
    for _ in range(count):
        builder.AddSystem(_EmptyTick(period))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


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
    paper_runs = [_paper_run(scenario) for _ in range(args.runs)]
    reference = paper_runs[0]["result"]
    _floor_run(scenario, reference)  # warm-up
    floor_runs = [_floor_run(scenario, reference) for _ in range(args.runs)]
    same_step_runs = [_floor_run(scenario, reference, paper_steps=True)
                      for _ in range(args.runs)]
    results = {"paper": _summary(paper_runs), "floor": _summary(floor_runs),
               "floor_paper_steps": _summary(same_step_runs)}
    for name in ("floor", "floor_paper_steps"):
        results[f"ratio_wall_paper_over_{name}"] = (results["paper"]["wall_median_s"]
                                                    / results[name]["wall_median_s"])
    results["control_tick_cost_s"] = control_tick_costs()
    results["control_rate_hz"] = 1.0 / scenario.controller.control_period
    results["four_empty_python_systems_s"] = empty_python_systems_cost(
        scenario.controller.control_period, args.duration)
    results["integrator"] = {"scheme": scenario.simulator_config.integration_scheme,
                             "accuracy": scenario.simulator_config.accuracy}
    for name in ("paper", "floor", "floor_paper_steps"):
        r = results[name]
        rates = ", ".join(f"{key} {value:.0f}/s"
                          for key, value in r["evaluations_per_sim_s"].items())
        print(f"{name:17s} wall median {r['wall_median_s']:.3f} s (min {r['wall_min_s']:.3f}, "
              f"max {r['wall_max_s']:.3f}), realtime x{r['realtime_factor']:.2f}, "
              f"steps {r['steps']}, derivative evaluations {r['derivative_evaluations']}, "
              f"evaluations: {rates}")
    print(f"ratio wall(paper)/wall(floor) = {results['ratio_wall_paper_over_floor']:.2f}, "
          f"/wall(floor_paper_steps) = "
          f"{results['ratio_wall_paper_over_floor_paper_steps']:.2f}; "
          f"control rate {results['control_rate_hz']:.0f} Hz")
    print(f"four empty Python systems at the control rate: "
          f"{results['four_empty_python_systems_s']:.3f} s")
    for n, cost in results["control_tick_cost_s"].items():
        print(f"control tick, n = {n}: {cost * 1e3:.3f} ms")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2, allow_nan=False) + "\n")
    print(f"wrote {args.out}")
    assert math.isfinite(results["ratio_wall_paper_over_floor"])


if __name__ == "__main__":
    main()
