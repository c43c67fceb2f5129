"""simulate(scenario): build, initialise, run Drake's Simulator, and collect the logs."""

from __future__ import annotations

import time as wallclock
from dataclasses import dataclass

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.scenario import Scenario
from drake_aerial.simulation.diagram import ClosedLoop, build_diagram

#: A run with a continuous state entry beyond this (m, rad/s, N, ...) is stopped as
#: diverged (the paper's trajectory stays within about 10 m and 50 N).
DIVERGENCE_STATE_BOUND = 1e3


def initial_plant_state(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    R_WB = scenario.initial_rotation()
    q = StateLayout.make_q(R_WB, scenario.initial_base_position, scenario.initial_joints)
    n = len(scenario.initial_joints)
    v = StateLayout.make_v(R_WB @ np.asarray(scenario.initial_base_angular_velocity, float),
                           np.zeros(3), np.zeros(n))
    return q, v


def trim_input(closed_loop: ClosedLoop, q, v) -> np.ndarray:
    """Hover trim at the initial state on the controller's model: F0 = the in-plane part of
    R0^T (m g e_z), and the torques that leave the shape at rest under it (eq. 3)."""
    p = closed_loop.controller_parameters
    decomposition = DynamicsDecomposition(make_plant(p), p.n)
    d = decomposition.evaluate(q, np.zeros_like(v))
    weight_B = d.R_WB.T @ np.array([0.0, 0.0, d.m * p.gravity])
    F0 = np.array([weight_B @ p.z1, weight_B @ np.asarray(p.z1_perp)])
    F0_B = F0[0] * p.z1 + F0[1] * np.asarray(p.z1_perp)
    torques = d.shape_torques(np.zeros(3 + p.n), F0_B)
    return np.concatenate([F0, torques])


@dataclass
class SimulationResult:
    closed_loop: ClosedLoop
    logs: dict            # name -> (times, data[k, :])
    jumps: tuple          # ((time, |xi_e| before), ...)
    diverged: bool
    sim_time: float
    wall_time: float
    simulator: Simulator  # holds the final context, for inspection


def simulate(scenario: Scenario, *, closed_loop: ClosedLoop | None = None) -> SimulationResult:
    """Runs the scenario to its duration (or until it diverges)."""
    closed_loop = closed_loop or build_diagram(scenario)
    diagram = closed_loop.diagram
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    # Seed every random source first: SetRandomContext also resets the other states.
    diagram.SetRandomContext(context, RandomGenerator(scenario.random_seed))
    plant = closed_loop.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q0, v0 = initial_plant_state(scenario)
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    closed_loop.actuation.set_trim(context, trim_input(closed_loop, q0, v0))
    # Witness isolation follows the context's accuracy (the integrator is error-controlled).
    context.SetAccuracy(scenario.simulator_config.accuracy)
    diverged = [False]

    succeeded = EventStatus.Succeeded()
    state = context.get_continuous_state_vector()  # the monitor is given this context

    def monitor(root_context):
        # Every step, so as few calls as can be: a non-finite or runaway state means the
        # loop has diverged (a NaN fails both comparisons).
        x = state.CopyToVector()
        if x.max() <= DIVERGENCE_STATE_BOUND and x.min() >= -DIVERGENCE_STATE_BOUND:
            return succeeded
        diverged[0] = True
        return EventStatus.ReachedTermination(diagram, "diverged")

    simulator.set_monitor(monitor)
    start = wallclock.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration)
    wall = wallclock.perf_counter() - start
    logs = {}
    for name, logger in closed_loop.loggers.items():
        log = logger.FindLog(context)
        logs[name] = (log.sample_times().copy(), log.data().T.copy())
    shape = closed_loop.controller.shape
    jumps = shape.jumps(shape.GetMyContextFromRoot(context))
    return SimulationResult(closed_loop=closed_loop, logs=logs, jumps=jumps,
                            diverged=diverged[0], sim_time=context.get_time(), wall_time=wall,
                            simulator=simulator)
