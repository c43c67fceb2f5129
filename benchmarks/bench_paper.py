"""Benchmark: the `paper` scenario against the no-Python floor, in one run.

    .venv/bin/python benchmarks/bench_paper.py [--runs 5] [--duration 10] [--out FILE]

The floor replays an open-loop input on an unstable vehicle: over long runs it drifts off
the closed-loop motion and its integrator works harder than the paper's (see README).

For `paper` and for the floor (the same plant, actuators, disturbance, logging and
integrator settings with every Python system replaced by Drake's C++ trajectory sources
that replay the paper run's command and its total generalized force on the plant), it
prints the median and min/max wall time of `runs` runs after a warm-up,
the realtime factor, integrator steps, derivative evaluations and controller evaluations
per simulated second, the ratio wall(paper) / wall(floor), and the per-tick controller
cost for arms of n = 1..6 joints. Results also go to a JSON file.
"""

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_aerial.model.parameters import (
    AerialManipulatorParameters, LinkParameters, paper_parameters)
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import initial_plant_state, simulate
from drake_aerial.systems.actuators import Actuators
from drake_aerial.systems.disturbance import DisturbanceSource
from drake_aerial.systems.shape_controller import ShapeController


def _paper_run(scenario):
    counts = {"controller": 0}
    closed_loop = build_diagram(scenario)
    shape = closed_loop.controller.shape
    original = shape.Evaluate

    def counted(*args, **kwargs):
        counts["controller"] += 1
        return original(*args, **kwargs)

    shape.Evaluate = counted
    result = simulate(scenario, closed_loop=closed_loop)
    integrator = result.simulator.get_integrator()
    return {"wall": result.wall_time, "steps": integrator.get_num_steps_taken(),
            "derivatives": integrator.get_num_derivative_evaluations(),
            "controller": counts["controller"], "sim": result.sim_time, "result": result}


def _replayed_forces(result):
    """The paper run's total generalized forces on the plant (applied input plus
    disturbance, mapped at the logged attitude), sampled at the log period."""
    parameters = result.closed_loop.parameters
    n = parameters.n
    t, applied = result.logs["applied"]
    _, disturbance = result.logs["disturbance"]
    _, state = result.logs["plant_state"]
    count = min(len(t), len(disturbance), len(state))
    layout = StateLayout(n)
    plane = np.column_stack([parameters.z1, parameters.z1_perp])
    forces = []
    for u, d, x in zip(applied[:count], disturbance[:count], state[:count]):
        R0 = layout.rotation(x[:7])
        forces.append(np.concatenate([R0 @ (u[2:5] + d[3:6]), R0 @ (plane @ u[0:2] + d[0:3]),
                                      u[5:] + d[6:]]))
    return t[:count], np.array(forces), applied[:count]


def _floor_run(scenario, paper_result):
    """Plant + actuators + disturbance + loggers with every Python system replaced by
    Drake's C++ trajectory sources: the paper run's command and its total generalized
    force on the plant are replayed (first-order hold of the logged samples)."""
    parameters = scenario.parameters()
    n = parameters.n
    t, forces, command_samples = _replayed_forces(paper_result)
    q0, v0 = initial_plant_state(scenario)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", make_plant(parameters, url=scenario.model_url()))
    command = builder.AddNamedSystem("command", TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(t, command_samples.T)))
    generalized = builder.AddNamedSystem("generalized_force", TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(t, forces.T)))
    actuators = builder.AddSystem(Actuators(config=scenario.actuators, size=5 + n,
                                            control_period=scenario.controller.control_period))
    disturbance = builder.AddSystem(DisturbanceSource(config=scenario.disturbance, n=n))
    zero = builder.AddNamedSystem("zero_actuation", ConstantVectorSource(np.zeros(n)))
    builder.Connect(command.get_output_port(), actuators.GetInputPort("command"))
    builder.Connect(generalized.get_output_port(),
                    plant.get_applied_generalized_force_input_port())
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    for port in (plant.get_state_output_port(), command.get_output_port(),
                 actuators.GetOutputPort("applied"), disturbance.get_output_port()):
        LogVectorOutput(port, builder, scenario.log_period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    diagram.SetRandomContext(context, RandomGenerator(scenario.random_seed))
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    actuators.SetTrim(context, command_samples[0])
    context.SetAccuracy(scenario.simulator_config.accuracy)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(min(scenario.duration, t[-1]))
    wall = time.perf_counter() - start
    integrator = simulator.get_integrator()
    return {"wall": wall, "steps": integrator.get_num_steps_taken(),
            "derivatives": integrator.get_num_derivative_evaluations(), "controller": 0,
            "sim": context.get_time()}


def _summary(runs):
    walls = [r["wall"] for r in runs]
    sim = runs[0]["sim"]
    median = statistics.median(walls)
    return {"wall_median_s": median, "wall_min_s": min(walls), "wall_max_s": max(walls),
            "realtime_factor": sim / median, "steps": runs[0]["steps"],
            "derivative_evaluations": runs[0]["derivatives"],
            "controller_evaluations_per_sim_s": runs[0]["controller"] / sim,
            "sim_time_s": sim}


def _arm(n: int) -> AerialManipulatorParameters:
    base = paper_parameters()
    links = [LinkParameters(mass=0.1, inertia=[2e-5, 2.2e-4, 2.2e-4], length=0.15,
                            joint_axis=[0.0, -1.0, 0.0] if i % 2 == 0 else [0.0, 0.0, 1.0])
             for i in range(n)]
    return AerialManipulatorParameters(base=base.base, links=links).validate()


def controller_tick_cost(n: int, repeats: int = 200) -> float:
    """Median seconds of one ShapeController evaluation (decomposition + law) for n joints."""
    from drake_aerial.control.config import ControllerConfig
    from drake_aerial.math.jet import Jet
    parameters = _arm(n)
    system = ShapeController(controller_parameters=parameters, config=ControllerConfig())
    context = system.CreateDefaultContext()
    rng = np.random.default_rng(0)
    q = np.concatenate([[1.0, 0, 0, 0], rng.normal(size=3), rng.normal(size=n) * 0.3])
    system.GetInputPort("plant_state").FixValue(context, np.concatenate([q, rng.normal(
        size=6 + n) * 0.1]))
    y2 = np.concatenate([rng.normal(size=15), Jet.constant(np.eye(3), 4).derivatives().ravel(),
                         rng.normal(size=5 * n) * 0.1])
    system.GetInputPort("y2_derivatives").FixValue(context, y2)
    system.GetInputPort("F_d_derivatives").FixValue(context, [0, 0, 20.0, 0, 0, 0, 0, 0, 0])
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        system.Evaluate(context)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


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
    results = {"paper": _summary(paper_runs), "floor": _summary(floor_runs)}
    results["ratio_wall_paper_over_floor"] = (results["paper"]["wall_median_s"]
                                              / results["floor"]["wall_median_s"])
    results["controller_tick_cost_s"] = {n: controller_tick_cost(n) for n in range(1, 7)}
    for name in ("paper", "floor"):
        r = results[name]
        print(f"{name:6s} wall median {r['wall_median_s']:.3f} s (min {r['wall_min_s']:.3f}, "
              f"max {r['wall_max_s']:.3f}), realtime x{r['realtime_factor']:.2f}, "
              f"steps {r['steps']}, derivative evaluations {r['derivative_evaluations']}, "
              f"controller evaluations/s {r['controller_evaluations_per_sim_s']:.0f}")
    print(f"ratio wall(paper)/wall(floor) = {results['ratio_wall_paper_over_floor']:.1f}")
    for n, cost in results["controller_tick_cost_s"].items():
        print(f"controller tick, n = {n}: {cost * 1e3:.2f} ms")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")
    assert math.isfinite(results["ratio_wall_paper_over_floor"])


if __name__ == "__main__":
    main()
