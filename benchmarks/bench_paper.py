"""Benchmark: the `paper` scenario against the no-Python floor, in one run.

    .venv/bin/python benchmarks/bench_paper.py [--runs 5] [--duration 10] [--out FILE]

For `paper` and for the floor (the same plant, actuators, disturbance, logging and
integrator settings with every Python system replaced by Drake's C++ sources: the command
is the constant hover trim, mapped onto the plant's generalized forces by a constant
MatrixGain), it prints the median and min/max wall time of `runs` runs after a warm-up,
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
from pydrake.systems.primitives import (
    Adder, ConstantVectorSource, LogVectorOutput, MatrixGain)

from drake_aerial.dynamics.decomposition import velocity_map
from drake_aerial.model.parameters import (
    AerialManipulatorParameters, LinkParameters, paper_parameters)
from drake_aerial.model.plant import make_plant
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import initial_plant_state, simulate, trim_input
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
            "controller": counts["controller"], "sim": result.sim_time}


def _floor_run(scenario):
    """Plant + actuators + disturbance + loggers, no Python system in the loop."""
    parameters = scenario.parameters()
    n = parameters.n
    closed_loop = build_diagram(scenario)  # only for the trim on the controller's model
    q0, v0 = initial_plant_state(scenario)
    trim = trim_input(closed_loop, q0, v0)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", make_plant(parameters, url=scenario.model_url()))
    command = builder.AddNamedSystem("command", ConstantVectorSource(trim))
    actuators = builder.AddSystem(Actuators(config=scenario.actuators, size=5 + n,
                                            control_period=scenario.controller.control_period))
    disturbance = builder.AddSystem(DisturbanceSource(config=scenario.disturbance, n=n))
    # u (plane force, torques) and d (base-frame force, torque, joint torques) -> Drake's
    # generalized forces at the initial attitude: tau = T^{-T} (u in paper coordinates).
    R0 = scenario.initial_rotation()
    T_inv_T = np.linalg.inv(velocity_map(R0, n)).T
    plane = np.column_stack([parameters.z1, parameters.z1_perp])
    to_paper_u = np.zeros((6 + n, 5 + n))
    to_paper_u[0:3, 0:2] = plane
    to_paper_u[3:, 2:] = np.eye(3 + n)
    u_map = builder.AddNamedSystem("u_map", MatrixGain(T_inv_T @ to_paper_u))
    d_map = builder.AddNamedSystem("d_map", MatrixGain(T_inv_T))
    adder = builder.AddNamedSystem("adder", Adder(2, 6 + n))
    builder.Connect(command.get_output_port(), actuators.GetInputPort("command"))
    builder.Connect(actuators.GetOutputPort("applied"), u_map.get_input_port())
    builder.Connect(disturbance.get_output_port(), d_map.get_input_port())
    builder.Connect(u_map.get_output_port(), adder.get_input_port(0))
    builder.Connect(d_map.get_output_port(), adder.get_input_port(1))
    builder.Connect(adder.get_output_port(), plant.get_applied_generalized_force_input_port())
    zero = builder.AddNamedSystem("zero_actuation", ConstantVectorSource(np.zeros(n)))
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
    actuators.SetTrim(context, trim)
    context.SetAccuracy(scenario.simulator_config.accuracy)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration)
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
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results.json"))
    args = parser.parse_args()
    scenario = load_scenario(scenario_text=f"{{duration: {args.duration}}}")
    results = {}
    for name, run in (("paper", _paper_run), ("floor", _floor_run)):
        run(load_scenario(scenario_text="{duration: 0.2}"))  # warm-up
        results[name] = _summary([run(scenario) for _ in range(args.runs)])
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
