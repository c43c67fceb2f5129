"""The sensor-free force loop (force_task.force_source: observer): the momentum observer's
estimate of the external force on the COM against MultibodyPlant's contact force in a
static press, a closed-loop press that reaches the desired force by the plant's contact
results, the wiring with and without compensation, and the one-line errors."""

import numpy as np
import pytest

from drake_aerial.scenario import load_scenario
from drake_aerial.validation import BadInputError

#: wall_push without the random disturbance and the model error: in contact, the only
#: external force on the system is the wall's, on the tool.
CLEAN = "disturbance: {enabled: false}, uncertainty: {enabled: false}"


def _logged(result, name):
    times, data = result.logs[name]
    return np.asarray(times), np.asarray(data)


def test_the_observers_estimate_is_the_plants_contact_force_in_a_static_press():
    """The contact force on the tool enters the COM's momentum as the external force:
    f_hat (world frame, wrench_estimate[:3]) follows MultibodyPlant's contact force
    through the observer's first-order filter (time constant T), about two ticks late."""
    from drake_aerial.simulation.run import simulate
    # Logged at every control tick, so the force's slope is that of the ticks.
    scenario = load_scenario(scenario_name="wall_push", scenario_text=(
        "{duration: 5.0, log_period: 0.0009765625, %s}" % CLEAN))
    result = simulate(scenario)
    assert not result.diverged
    t, estimate = _logged(result, "wrench_estimate")
    t_true, force = _logged(result, "contact_force_true_W")
    assert np.array_equal(t, t_true)
    f_hat = estimate[:, :3]
    # The press at the full force, after the ramp (3.5 s) and five of the force loop's
    # lags: the force nearly constant.
    T = scenario.compensation.time_constant
    h = scenario.controller.control_period
    window = t >= scenario.force_task.press_window[0] + 5 * scenario.force_task.time_constant
    assert np.all(force[window] @ scenario.force_task.unit_normal() > 1.5)
    # A first-order filter of time constant T from zero error lags a signal by at most
    # T max |df/dt|; the residual is the mean force over the tick before (h / 2 late),
    # with the model's applied force taken at the tick's start (h / 2 of its change,
    # about the contact force's, which the laws balance), and the estimate is held a
    # tick: |f_hat - f| <= (T + 2 h) max |df/dt|.
    # The filter remembers the slope before the window too: over 7 T before it (what it
    # remembers from earlier is e^-7 < 1e-3 of that lag).
    memory = t[1:] >= t[window][0] - 7 * T
    slope = np.max(np.abs(np.diff(force, axis=0)[memory]) / np.diff(t)[memory, None],
                   axis=0)
    bound = (T + 2 * h) * slope
    error = np.max(np.abs(f_hat[window] - force[window]), axis=0)
    assert np.all(error <= bound), (error, bound)
    # Closer: the observer's own discrete filter (gain 1 - exp(-h / T) per tick) of the
    # plant's force two ticks before (the h / 2 and h / 2 above and the tick held) is
    # f_hat but for the force's change within a tick: within h max |df/dt|.
    alpha = 1.0 - np.exp(-h / T)
    delayed = np.vstack([np.zeros((2, 3)), force[:-2]])
    replica, value = np.zeros_like(force), np.zeros(3)
    for k, sample in enumerate(delayed):
        value = value + alpha * (sample - value)
        replica[k] = value
    assert np.all(np.max(np.abs(f_hat[window] - replica[window]), axis=0) <= h * slope)
    # Not trivially small: the estimate is the 2 N press itself (a wrong frame or sign
    # would be off by about 2 N or 4 N).
    normal = scenario.force_task.unit_normal()
    assert np.mean(f_hat[window] @ normal) == pytest.approx(
        np.mean(force[window] @ normal), abs=float(bound @ np.abs(normal)))


def test_a_closed_loop_press_on_the_observer_reaches_the_desired_force():
    """force_source: observer, compensation off (the observer only estimates): the
    plant's contact force settles at the desired force."""
    from drake_aerial.simulation.outputs import time_series
    from drake_aerial.simulation.run import simulate
    scenario = load_scenario(scenario_name="wall_push", scenario_text=(
        "{duration: 5.5, %s, force_task: {force_source: observer}}" % CLEAN))
    result = simulate(scenario)
    series = time_series(result)
    t, force = series["t"], series["normal_force"]
    assert not result.diverged
    assert np.all(force[t < 1.9] == 0.0)
    settled = (t > 5.0) & (t < 5.5)
    # The integral drives <n, f_hat> to f_d; the plant's force is within the estimate's
    # lag of it (first test's bound, T + 2 h times the force's slope) plus the loop's
    # own residual, as with the wrist sensor (0.1 N, test_force_loop).
    T = scenario.compensation.time_constant
    h = scenario.controller.control_period
    slope = np.max(np.abs(np.diff(force[settled]) / np.diff(t[settled])))
    bound = 0.1 + (T + 2 * h) * slope
    assert np.all(np.abs(force[settled] - 2.0) < bound), (force[settled], bound)
    # What the loop read was the estimate, not the sensor.
    sensed = series["normal_force_sensed"]
    assert np.all(np.abs(sensed[settled] - 2.0) < 0.1)
    assert np.all(series["in_contact"][(t > 3.5) & (t < 5.5)])


def _connections(diagram):
    return {(system.get_name(), system.get_input_port(i).get_name()):
            (source.get_name(), source.get_output_port(j).get_name())
            for (system, i), (source, j) in diagram.connection_map().items()}


@pytest.mark.parametrize("compensated", [True, False])
def test_the_force_loop_reads_the_observers_force(compensated):
    from drake_aerial.simulation.diagram import build_diagram
    text = "{force_task: {force_source: observer}%s}" % (
        "" if compensated else
        ", compensation: {force_observer: false, torque_observer: false}")
    closed_loop = build_diagram(load_scenario(scenario_name="wall_push", scenario_text=text))
    connections = _connections(closed_loop.diagram)
    assert connections[("force_loop", "contact_force_W")] == ("observer_force", "y0")
    assert connections[("observer_force", "u0")] == ("wrench_observer", "wrench_estimate")
    controller = closed_loop.controller
    # Estimate-only without compensation: the laws have no estimate input.
    assert controller.HasInputPort("wrench_estimate") == compensated
    # The sensor stays in the diagram (its log) but the loop does not read it.
    assert ("force_loop", "contact_force_W") not in {
        key for key, value in connections.items() if value[0] == "wrist_sensor"}


def test_the_sensor_is_the_default_source():
    from drake_aerial.simulation.diagram import build_diagram
    scenario = load_scenario(scenario_name="wall_push")
    assert scenario.force_task.force_source == "sensor"
    connections = _connections(build_diagram(scenario).diagram)
    assert connections[("force_loop", "contact_force_W")] == ("wrist_sensor",
                                                                "contact_force_W")


@pytest.mark.parametrize("text, message", [
    ("{force_task: {force_source: camera}}", "force_task.force_source='camera' must be one of"),
    ("{force_task: {force_source: observer}, compensation: {force_limit: 1.5}}",
     "compensation.force_limit=1.5 must exceed force_task.desired_force=2.0"),
    ("{force_task: {force_source: observer}, compensation: {force_observer: false, "
     "torque_observer: false, time_constant: 0.001}}",
     "force_task.force_source=observer: compensation.time_constant=0.001"),
])
def test_bad_observer_sources_are_one_line_errors(text, message):
    with pytest.raises(BadInputError, match=message.replace("(", r"\(").replace(".", r"\."))\
            as error:
        load_scenario(scenario_name="wall_push", scenario_text=text)
    assert "\n" not in str(error.value)
