"""simulate(scenario): build, run Drake's Simulator from the diagram's default context, and
collect the logs."""

from __future__ import annotations

import time as wallclock
from dataclasses import dataclass

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from drake_aerial.scenario import Scenario
from drake_aerial.simulation.diagram import (  # noqa: F401 - initial_plant_state: public
    ClosedLoopBase, build_diagram, initial_plant_state)
from drake_aerial.simulation.divergence import (  # noqa: F401 - the bounds: public
    DIVERGENCE_POSITION_BOUND, DIVERGENCE_STATE_BOUND, DivergenceCheck, DivergenceMonitor)
from drake_aerial.simulation.progress import SimulationProgress


@dataclass
class SimulationResult:
    closed_loop: ClosedLoopBase  # a ClosedLoop (build_diagram) or the quadrotor baseline's
    logs: dict            # name -> (times, data[k, :])
    jumps: tuple          # ((time, |xi_e| before), ...)
    diverged: bool
    sim_time: float
    wall_time: float | None  # None when the caller ran the simulator itself
    simulator: Simulator     # holds the final context, for inspection


def make_simulator(closed_loop) -> tuple[Simulator, DivergenceMonitor | DivergenceCheck]:
    """Drake's Simulator on the diagram, configured as ``simulate`` runs it: the
    scenario's SimulatorConfig, the context's accuracy (witness isolation follows it), the
    initial velocities, and what reports divergence (``simulation.divergence``): a
    DivergenceCheck when the closed loop's controller stops a diverged run itself (the
    paper's shape controller), otherwise (the quadrotor baseline) the per-step
    DivergenceMonitor. Both judge the state against the reference."""
    scenario = closed_loop.scenario
    simulator = Simulator(closed_loop.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    closed_loop.set_initial_velocities(context)
    context.SetAccuracy(scenario.simulator_config.accuracy)
    state = closed_loop.plant.get_state_output_port()
    if closed_loop.stops_diverged_runs:
        return simulator, DivergenceCheck(
            context, state_port=state,
            reference_port=closed_loop.divergence_reference_port())
    monitor = DivergenceMonitor(closed_loop.diagram, context, state_port=state,
                                reference_port=closed_loop.loggers["p_WE_desired"]
                                .get_input_port())
    simulator.set_monitor(monitor)
    return simulator, monitor


def simulate(scenario: Scenario, *, closed_loop: ClosedLoopBase | None = None,
             progress: bool = False, at=None) -> SimulationResult:
    """Runs the scenario to its duration (or until it diverges); ``closed_loop``, when
    given (from build_diagram, or the quadrotor baseline's build_quadrotor_diagram), must
    have been built from this scenario, unchanged since (BadInputError otherwise: the
    diagram holds the values it was built with). With ``progress``, a run that takes more
    than a few seconds reports its progress and ETA on stderr (``simulation.progress``);
    ``at``, a pair (time, callback), has the callback given the run so far (a
    SimulationResult of its logs up to then, from `collect_result`) once, after the first
    step that reaches the simulated time (not at all if the run stops before it). The
    numbers are the same."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"simulate needs a Scenario (see load_scenario), got "
                        f"{type(scenario).__name__}")
    if closed_loop is None:
        closed_loop = build_diagram(scenario)
    elif not isinstance(closed_loop, ClosedLoopBase):
        raise TypeError(f"closed_loop must be a closed loop from build_diagram, got "
                        f"{type(closed_loop).__name__}")
    else:
        closed_loop.check_built_from(scenario)
    simulator, monitor = make_simulator(closed_loop)
    duration = closed_loop.scenario.duration  # validated when the diagram was built
    reporter = None
    if progress:
        reporter = SimulationProgress(duration, then=monitor if isinstance(
            monitor, DivergenceMonitor) else None)
        simulator.set_monitor(reporter)
    if at is not None:
        simulator.set_monitor(_At(*at, closed_loop, simulator, then=reporter or (
            monitor if isinstance(monitor, DivergenceMonitor) else None)))
    start = wallclock.perf_counter()
    try:
        advance(simulator, duration)
    finally:
        if reporter is not None:
            reporter.close()
    wall = wallclock.perf_counter() - start
    # The shape law stops a run whose state it reads left the bounds: on the sensors that
    # is the estimate, and a run it stopped short is diverged even while the truth is not
    # yet out of them.
    stopped = (isinstance(monitor, DivergenceCheck)
               and simulator.get_context().get_time() < duration)
    return collect_result(closed_loop, simulator, wall_time=wall,
                          diverged=monitor.diverged or stopped)


class _At:
    """A monitor: ``callback(the run so far)`` once, after the first step that reaches
    ``time``; then ``then``'s status (another monitor), if given. It reads the logs and
    changes nothing of the run."""

    def __init__(self, time: float, callback, closed_loop, simulator, *, then=None):
        self._time, self._callback, self._then = float(time), callback, then
        self._closed_loop, self._simulator = closed_loop, simulator
        self._succeeded = EventStatus.Succeeded()

    def __call__(self, root_context):
        if self._callback is not None and root_context.get_time() >= self._time:
            callback, self._callback = self._callback, None
            callback(collect_result(self._closed_loop, self._simulator))
        return self._succeeded if self._then is None else self._then(root_context)


def advance(simulator: Simulator, duration: float) -> None:
    """Initialize and AdvanceTo(duration): where Drake's failures mid-run come from (the
    integrator, a system's event). The command line tells them from a bug by this frame
    in the error's traceback (`raised_while_advancing`)."""
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except SystemExit as e:  # a failed assertion inside Drake: not the caller's exit
        raise RuntimeError(" ".join(str(e).split())) from None


def raised_while_advancing(error: BaseException) -> bool:
    """Whether ``error`` came out of `advance` (a simulation that could not go on), not
    out of building or wiring the diagram (a bug)."""
    tb = error.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code is advance.__code__:
            return True
        tb = tb.tb_next
    return False


def collect_result(closed_loop: ClosedLoopBase, simulator: Simulator, *,
                   wall_time: float | None = None, diverged: bool = False) -> SimulationResult:
    """The logs and jumps of a simulator that has run ``closed_loop.diagram``."""
    context = simulator.get_context()
    logs = {}
    for name, logger in closed_loop.loggers.items():
        log = logger.FindLog(context)
        logs[name] = (log.sample_times().copy(), log.data().T.copy())
    return SimulationResult(closed_loop=closed_loop, logs=logs,
                            jumps=closed_loop.jumps(context),
                            diverged=diverged, sim_time=context.get_time(),
                            wall_time=wall_time, simulator=simulator)
