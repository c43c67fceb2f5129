"""The normal-force loop: its filter against Drake's exact discretization and the closed
form of its step response, the ForceLoop block's reference derivatives against finite
differences of its simulated offset, and the identity without a force error."""

import math
import re

import numpy as np
import pytest
from pydrake.systems.analysis import DiscreteTimeApproximation, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource, LinearSystem, LogVectorOutput, Sine)

from drake_aerial.control.force_admittance import LAGS, ORDER, ForceAdmittance
from drake_aerial.control.force_task import ForceTaskConfig
from drake_aerial.planning.layouts import y1_layout
from drake_aerial.planning.trajectories import ScrewTrajectory, JointReference
from drake_aerial.systems.force_loop import DIAGNOSTICS_LAYOUT, ForceLoop
from drake_aerial.systems.trajectory_source import FlatOutputTrajectorySource
from drake_aerial.validation import BadInputError

PERIOD = 1.0 / 1024.0
EPS = np.finfo(float).eps


def test_the_transition_is_drakes_exact_zero_order_hold():
    f = ForceAdmittance(gain=0.02, time_constant=0.03)
    system = LinearSystem(f.A, f.B.reshape(-1, 1), f.c.reshape(1, -1), np.zeros((1, 1)))
    for dt in (PERIOD, 0.37 * PERIOD, 0.2):
        drake = DiscreteTimeApproximation(system, dt)
        Phi, Gamma = f.transition(dt)
        # Entries <= 1: the closed form's sums of <= 5 terms, Drake's Pade approximant a
        # few ulps per squaring (||A dt|| <= 2 dt / tau needs at most 5 at dt = 0.2 s).
        np.testing.assert_allclose(Phi, drake.A(), rtol=0, atol=1e-13)
        np.testing.assert_allclose(Gamma, drake.B().ravel(), rtol=0,
                                   atol=1e-13 * f.gain * max(dt, 1.0))


def test_the_step_response_is_the_closed_form_and_the_rate_gain_is_k_i():
    f = ForceAdmittance(gain=0.05, time_constant=0.04)
    z, e, times, got = np.zeros(ORDER), -1.5, [], []
    for k in range(1, 1501):   # 1.46 s = 36 tau, ticks of 1/1024 s
        z = f.advance(z, e, PERIOD)
        times.append(k * PERIOD)
        got.append(f.derivatives(z)[:2])
    expected = f.step_response(np.array(times), e).T
    scale = f.gain * abs(e) * times[-1]
    np.testing.assert_allclose(np.array(got), expected, rtol=0, atol=1e-12 * scale)
    # At steady state the reference moves at k_i e (the integral's rate gain) and lags
    # the ramp by the lags' delay 4 tau.
    t = times[-1]
    rate = f.derivatives(z)[1]
    assert rate == pytest.approx(f.gain * e, rel=1e-6)
    assert f.derivatives(z)[0] == pytest.approx(f.gain * e * (t - LAGS * f.time_constant),
                                                rel=1e-4)
    # Relative degree 5: delta and derivatives 1..4 start at zero after one tick's
    # worth of step, growing as t^(5-k).
    z1 = f.advance(np.zeros(ORDER), 1.0, PERIOD)
    for k, value in enumerate(f.derivatives(z1)):
        leading = f.gain / f.time_constant**LAGS * PERIOD**(ORDER - k) / math.factorial(
            ORDER - k)
        assert value == pytest.approx(leading, rel=10 * PERIOD / f.time_constant)


def _loop_diagram(config, force, n=2, log_period=None, source=None):
    builder = DiagramBuilder()
    loop = builder.AddNamedSystem("force_loop", ForceLoop(config=config, n=n,
                                                          control_period=PERIOD))
    size = y1_layout(n).size
    if source is None:
        source = builder.AddSystem(ConstantVectorSource(np.zeros(size)))
    else:
        source = builder.AddSystem(source)
    port = (source.GetOutputPort("y1_derivatives") if source.num_output_ports() > 1
            else source.get_output_port())
    builder.Connect(port, loop.GetInputPort("y1_derivatives"))
    builder.Connect(builder.AddSystem(force).get_output_port(0),
                    loop.GetInputPort("contact_force_W"))
    loggers = {}
    if log_period is not None:
        loggers["y1"] = LogVectorOutput(loop.GetOutputPort("y1_derivatives"), builder,
                                        log_period)
        loggers["input"] = LogVectorOutput(port, builder, log_period)
    return builder.Build(), loop, loggers


def _task(**kwargs):
    base = dict(normal=[0.0, 0.6, -0.8], approach_end=1.0, press_end=2.0, slide_end=3.0,
                retreat_end=4.0, force_ramp=0.5, desired_force=2.0, gain=0.05,
                time_constant=0.04, slide=[1.0, 0.0, 0.0])
    base.update(kwargs)
    return ForceTaskConfig(**base).validate()


def _p_block(log, n=2):
    layout = y1_layout(n)
    return log[layout.slice("p_WE")].reshape(ORDER, 3, -1)   # (order, xyz, time)


def test_the_simulated_offset_is_the_step_response_along_the_normal():
    config = _task()
    n_hat = config.unit_normal()
    force = ConstantVectorSource(1.5 * n_hat)   # e_F = 0 - 1.5 N before the press
    diagram, loop, loggers = _loop_diagram(config, force, log_period=1.0 / 64.0)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.75)
    log = loggers["y1"].FindLog(simulator.get_context())
    t, p = log.sample_times(), _p_block(log.data())
    # The reference moves along -n by delta: out of the surface under too much force.
    delta = -np.einsum("j,kjt->kt", n_hat, p)
    expected = loop.admittance.step_response(t, -1.5)
    np.testing.assert_allclose(delta[:2], expected, rtol=0, atol=1e-12)
    tangential = p - np.einsum("j,kt->kjt", n_hat, -delta)
    diagnostics = loop.GetOutputPort("force_diagnostics").Eval(
        loop.GetMyContextFromRoot(simulator.get_context()))
    assert DIAGNOSTICS_LAYOUT.block(diagnostics, "f_d") == 0.0
    assert DIAGNOSTICS_LAYOUT.block(diagnostics, "sensed") == pytest.approx(1.5, rel=1e-15)
    # Nothing but rounding off the normal (per derivative order: their scales differ).
    for k in range(ORDER):
        assert np.max(np.abs(tangential[k])) <= 8 * EPS * np.max(np.abs(p[k]))


def test_the_integral_stops_at_max_offset_when_the_error_keeps_pushing():
    config = _task(max_offset=0.02)
    n_hat = config.unit_normal()
    # A force pulling the tool off the surface: e_F = +1.5 N before the press, for ever.
    diagram, loop, loggers = _loop_diagram(config, ConstantVectorSource(-1.5 * n_hat),
                                           log_period=1.0 / 64.0)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.5)
    log = loggers["y1"].FindLog(simulator.get_context())
    delta = -np.einsum("j,kjt->kt", n_hat, _p_block(log.data()))
    # Unbounded it would be k_i e (t - 4 tau) = 0.1 m at 1.5 s; it stops within one
    # tick's increment above the bound, and the lags (a positive impulse response) do not
    # overshoot it.
    step = config.gain * 1.5 * PERIOD
    assert 0.02 <= delta[0, -1] <= 0.02 + step
    assert np.all(delta[0] <= 0.02 + step)
    assert abs(delta[1, -1]) < 1e-6   # at rest (the lags' tail, a = 27 time constants)


def test_on_the_observers_reading_the_integral_is_held_while_no_force_is_asked_for():
    # The same 1.5 N reading before the press (desired force 0): the sensor's loop moves
    # the reference by the step response, the observer's (a reading that is not zero out
    # of contact) holds it at exactly zero; in the press both integrate.
    offsets = {}
    for source in ("sensor", "observer"):
        config = _task(force_source=source)
        n_hat = config.unit_normal()
        diagram, loop, loggers = _loop_diagram(config, ConstantVectorSource(1.5 * n_hat),
                                               log_period=1.0 / 64.0)
        simulator = Simulator(diagram)
        simulator.AdvanceTo(2.5)
        log = loggers["y1"].FindLog(simulator.get_context())
        delta = -np.einsum("j,kjt->kt", n_hat, _p_block(log.data()))
        offsets[source] = (log.sample_times(), delta[0])
    t, sensor = offsets["sensor"]
    _, observer = offsets["observer"]
    before = t < 1.0   # desired force 0 until approach_end
    assert np.all(observer[before] == 0.0)
    assert np.min(sensor[before]) < -0.01
    # From the ramp on (1 s) it integrates f_d - 1.5 N: over [1, 2.5] s 2 N x (0.25 + 1) s
    # (the smoothstep ramp's mean is half) less 1.5 N x 1.5 s = 0.25 N s; the four lags
    # (settled: 25 tau after the ramp) trail the 0.5 N ramp by 4 tau. The held samples'
    # left sum is off by h/2 x 2 N = 1e-3 N s, under 1 % of what the offset holds.
    gain, tau = 0.05, 0.04
    assert observer[-1] == pytest.approx(gain * (0.25 - 0.5 * 4 * tau), rel=0.01)


def test_the_reference_derivatives_are_the_finite_differences_of_the_offset():
    config = _task()   # the filter alone (the feed-forward: the next test)
    n_hat = config.unit_normal()
    # A force that varies within and across ticks: e_F is sampled and held.
    force = Sine(amplitudes=1.2 * n_hat, frequencies=2 * math.pi * 3.0 * np.ones(3),
                 phases=np.zeros(3))
    step = PERIOD / 8.0
    diagram, loop, loggers = _loop_diagram(config, force, log_period=step)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    log = loggers["y1"].FindLog(simulator.get_context())
    t = log.sample_times()
    delta = -np.einsum("j,kjt->kt", n_hat, _p_block(log.data()))
    # Central differences at samples whose stencil [t - s, t + s] lies inside one tick's
    # interval (where delta is analytic; delta^(5) jumps at the ticks).
    phase = np.round(t / step).astype(int) % 8
    inside = np.flatnonzero((phase >= 1) & (phase <= 6))
    inside = inside[(inside >= 1) & (inside < t.size - 1)]
    assert inside.size > 2000
    assert np.max(np.abs(delta[4])) > 1e-3   # the chain is exercised to the 4th
    for k in range(LAGS):
        fd = (delta[k, inside + 1] - delta[k, inside - 1]) / (2.0 * step)
        # Truncation s^2/6 |delta^(k+3)|, delta^(k+3) bounded by third differences of
        # delta^(k+1) inside the intervals; rounding 2 eps |delta^(k)| / (2 s).
        d3 = np.max(np.abs(np.diff(delta[k + 1], 2)[inside[:-2]])) / step**2
        tolerance = (step**2 / 6.0 * d3 * 2.0
                     + 4.0 * EPS * np.max(np.abs(delta[k])) / step)
        error = np.max(np.abs(fd - delta[k + 1, inside]))
        assert error < tolerance, (k, error, tolerance)
    # delta and derivatives 1..4 are continuous across the ticks (the state carries
    # them; only delta^(5) jumps with the held force error): the steps over a tick are
    # like those inside, and delta..delta^(3) have no kink there.
    at_ticks = np.flatnonzero(phase == 0)[1:-1]
    for k in range(ORDER):
        across = np.abs(delta[k, at_ticks + 1] - delta[k, at_ticks])
        within = np.abs(np.diff(delta[k]))[inside]
        assert np.max(across) < 1.5 * np.max(within)
        if k < LAGS:
            kink = np.abs(np.diff(delta[k], 2))[at_ticks - 1]
            smooth = np.abs(np.diff(delta[k], 2))[inside[1:-1] - 1]
            assert np.max(kink) < 1.5 * np.max(smooth)


def test_the_feed_forward_adds_f_d_over_k_and_its_derivatives():
    """With contact_stiffness, delta is the filter's plus f_d(t) / k with f_d's
    derivatives 0..4 (checked by finite differences in the phases' test)."""
    ramp = dict(approach_end=0.125, press_end=1.0, force_ramp=0.25)
    runs = {}
    for k in (0.0, 50.0):
        config = _task(contact_stiffness=k, **ramp)
        force = ConstantVectorSource(np.array([0.0, 0.3, -0.4]))   # <n, F> = 0.5 N
        diagram, _, loggers = _loop_diagram(config, force, log_period=1.0 / 256.0)
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.5)
        log = loggers["y1"].FindLog(simulator.get_context())
        runs[k] = (log.sample_times(),
                   -np.einsum("j,kjt->kt", config.unit_normal(), _p_block(log.data())))
    t, with_ff = runs[50.0]
    expected = np.array([config.desired_force_derivatives(x) for x in t]).T / 50.0
    difference = with_ff - runs[0.0][1]
    for k in range(ORDER):
        scale = np.max(np.abs(expected[k]))
        assert scale > 0
        np.testing.assert_allclose(difference[k], expected[k], rtol=0, atol=1e-12 * scale)


def test_without_a_force_error_the_loop_is_the_identity_bit_for_bit():
    config = _task()
    source = FlatOutputTrajectorySource(pose_trajectory=ScrewTrajectory(),
                                        joint_references=[JointReference(value=0.2)])
    # No contact and no desired force before approach_end: e_F = 0 exactly.
    diagram, loop, loggers = _loop_diagram(config, ConstantVectorSource(np.zeros(3)),
                                           log_period=1.0 / 128.0, source=source)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.9)
    context = simulator.get_context()
    out = loggers["y1"].FindLog(context).data()
    given = loggers["input"].FindLog(context).data()
    assert out.shape[1] > 100 and np.array_equal(out, given)
    assert np.array_equal(np.signbit(out), np.signbit(given))


@pytest.mark.parametrize("change, message", [
    (dict(normal=[0.0, 0.0, 0.0]), "force_task.normal"),
    (dict(slide=[0.0, 0.6, -0.8]), "force_task.slide"),
    (dict(press_end=0.5), "force_task.press_end"),
    (dict(force_ramp=2.0), "force_task.force_ramp"),
    (dict(gain=-1.0), "force_task.gain"),
    (dict(desired_force=float("nan")), "force_task.desired_force"),
    (dict(retreat_end=3.2), "force_task.force_ramp"),
    (dict(slide_end=-1.0), "force_task.slide_end"),
    (dict(start_position=[1.0, 2.0]), "force_task.start_position"),
])
def test_bad_force_tasks_are_one_line_errors_naming_the_field(change, message):
    with pytest.raises(BadInputError, match=message) as error:
        _task(**change)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("text, message", [
    ("{environment: {tool: null}}", "force_task.desired_force > 0 needs environment.tool"),
    ("{controller: {control_period: 0.0}}", "force_task needs controller.control_period"),
    ("{force_task: {slide: [0.1, 0.2, 0.0]}}", "force_task.slide"),
])
def test_a_scenario_with_a_bad_force_task_is_a_one_line_error(text, message):
    from drake_aerial.scenario import load_scenario
    with pytest.raises(BadInputError, match=message) as error:
        load_scenario(scenario_name="wall_push", scenario_text=text)
    assert "\n" not in str(error.value)


def test_the_phases_pose_reference_and_force_profile():
    config = _task(start_position=[0.0, 0.0, 0.0], contact_position=[0.0, 0.3, -0.4],
                   standoff=0.1)
    n_hat = config.unit_normal()
    contact = np.array([0.0, 0.3, -0.4])
    slid = contact + [1.0, 0.0, 0.0]
    for t, expected in ((0.0, [0.0, 0.0, 0.0]), (1.0, contact), (1.7, contact),
                        (2.0, contact), (3.0, slid), (3.5, slid),
                        (4.0, slid + 0.1 * n_hat), (9.0, slid + 0.1 * n_hat)):
        np.testing.assert_allclose(config.reference_position(t), expected, atol=1e-12)
    for t, expected in ((0.5, 0.0), (1.0, 0.0), (1.25, 1.0), (1.5, 2.0), (2.9, 2.0),
                        (3.25, 1.0), (3.5, 0.0), (5.0, 0.0)):
        assert config.desired_normal_force(t) == pytest.approx(expected, abs=1e-12)
    assert config.press_window == (1.5, 3.0)   # at the full desired force
    # f_d's derivatives 1..4 are the central differences of the orders below.
    step = 1e-4
    smoothstep = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
    x = np.linspace(0.0, 1.0, 10001)
    for t in np.linspace(1.02, 1.48, 7):
        d = config.desired_force_derivatives(t)
        for k in range(4):
            fd = (config.desired_force_derivatives(t + step)[k]
                  - config.desired_force_derivatives(t - step)[k]) / (2 * step)
            # Truncation s^2/6 |f_d^(k+3)| (f_d = 2 N s((t - 1) / 0.5)), rounding.
            bound = 2.0 * np.max(np.abs(smoothstep.deriv(k + 3)(x))) / 0.5**(k + 3)
            assert fd == pytest.approx(d[k + 1], abs=2 * step**2 / 6 * bound
                                       + 1e-12 * abs(d[k]) / step)


def test_paper_with_an_idle_force_loop_is_bit_identical():
    """The block in the paper's loop (no desired force, no contact) changes nothing."""
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.run import simulate
    text = "{duration: 0.5}"
    idle = ("{duration: 0.5, force_task: {pose_from_phases: false, desired_force: 0.0, "
            "approach_end: 0.1, press_end: 0.2, slide_end: 0.3, retreat_end: 0.5, "
            "force_ramp: 0.05}}")
    plain = simulate(load_scenario(scenario_name="paper", scenario_text=text))
    looped = simulate(load_scenario(scenario_name="paper", scenario_text=idle))
    assert looped.closed_loop.force_loop is not None
    assert plain.closed_loop.force_loop is None
    for name, (times, data) in plain.logs.items():
        assert np.array_equal(times, looped.logs[name][0]), name
        assert np.array_equal(data, looped.logs[name][1]), name


def test_contact_losses_and_the_press_metrics_on_a_known_series():
    from drake_aerial.simulation.force_outputs import contact_losses, force_metrics
    config = _task()   # press window [1.5, 3.0] s at 2 N
    t = np.arange(0.0, 4.0, 0.01)
    desired = np.array([config.desired_normal_force(x) for x in t])
    force = desired + 0.3 * np.where(np.arange(t.size) % 2, 1.0, -1.0)  # RMS 0.3 N
    lost = (t > 2.0 - 1e-9) & (t < 2.2 - 1e-9)
    force[lost] = 0.0
    in_contact = force > config.contact_threshold
    series = {"t": t, "normal_force": force, "normal_force_desired": desired,
              "normal_force_sensed": force, "force_offset": np.zeros(t.size),
              "tangential_error": np.tile([0.0, 0.003, -0.004], (t.size, 1)),
              "in_contact": in_contact, "ee_attitude_error": np.full(t.size, 0.01)}
    window = (t >= 1.5 - 1e-9) & (t <= 3.0 + 1e-9)
    values = force_metrics(config, series)
    expected_rms = np.sqrt(np.mean((force - desired)[window] ** 2))
    assert values["normal_force_error_rms_n"] == pytest.approx(expected_rms, rel=1e-12)
    assert values["samples"] == window.sum() == 151
    assert values["contact_held_fraction"] == pytest.approx(1.0 - 20 / 151)
    assert values["tangential_position_error_rms_m"] == pytest.approx(0.005)
    assert values["attitude_error_rms_rad"] == pytest.approx(0.01)
    assert values["contact_lost_at_s"] == pytest.approx([2.0])
    assert values["contact_regained_at_s"] == pytest.approx([2.2])
    # Out of contact before the window (approach) is no loss; a loss to the end is open.
    assert contact_losses(t, t < 2.5, window) == [(pytest.approx(2.5), None)]
    assert contact_losses(t, t > 1.0, window) == []


def test_wall_push_without_perturbations_settles_at_the_desired_force():
    """The closed loop on the wall: MultibodyPlant's contact force (not the loop's own
    reading) reaches the desired 2 N, with the reference pushed by the loop."""
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.outputs import time_series
    from drake_aerial.simulation.run import simulate
    result = simulate(load_scenario(scenario_name="wall_push", scenario_text=(
        "{duration: 5.5, disturbance: {enabled: false}, uncertainty: {enabled: false}}")))
    series = time_series(result)
    t, force = series["t"], series["normal_force"]
    assert not result.diverged
    assert np.all(force[t < 1.9] == 0.0)                  # the approach is free
    settled = (t > 5.0) & (t < 5.5)
    assert np.all(np.abs(force[settled] - 2.0) < 0.1)
    assert np.all(series["in_contact"][(t > 3.5) & (t < 5.5)])
    # The tool tip presses f / k_c into the 150 N/m probe: the end effector is beyond
    # the contact position along -n by about that.
    depth = series["p_WE"][settled, 0] - 1.39
    assert np.mean(depth) == pytest.approx(2.0 / 150.0, rel=0.1)


def test_the_force_figure_draws_the_series_it_is_given():
    from drake_aerial.simulation.figures import _fig_force_task, _pyplot
    t = np.linspace(0.0, 4.0, 41)
    log = {"t": t, "normal_force": np.sin(t), "normal_force_sensed": np.cos(t),
           "normal_force_desired": np.full(t.size, 2.0), "force_offset": 0.01 * t,
           "tangential_error": np.tile([0.0, 0.003, 0.004], (t.size, 1)),
           "in_contact": t > 1.0, "press_window": np.array([1.5, 3.0])}
    fig = _fig_force_task(log)
    try:
        force_axes, pose_axes, contact_axes = fig.axes[:3]
        lines = force_axes.get_lines()
        np.testing.assert_array_equal(lines[0].get_ydata(), np.sin(t))
        np.testing.assert_array_equal(lines[2].get_ydata(), np.full(t.size, 2.0))
        np.testing.assert_allclose(pose_axes.get_lines()[0].get_ydata(), 0.5)  # cm
        np.testing.assert_allclose(pose_axes.get_lines()[1].get_ydata(), t)     # cm
        np.testing.assert_array_equal(contact_axes.get_lines()[0].get_ydata(), t > 1.0)
    finally:
        _pyplot().close(fig)


def test_sliding_off_the_walls_edge_is_a_loss_of_contact_with_its_time(tmp_path, capsys):
    """A wall that ends 15 cm along the slide: the 3 cm tool leaves it when its centre
    passes the edge by less than its radius; metrics.json and the summary say when."""
    import json
    from drake_aerial.cli import main
    from drake_aerial.scenario import load_scenario
    text = ("{duration: 7.0, environment: {walls: [{position: [1.52, 0.0, 0.0], "
            "size: [0.1, 0.3, 1.0], static_friction: 0.1, dynamic_friction: 0.1}]}}")
    assert main(["simulate", "--scenario_name", "wall_push", "--scenario_text", text,
                 "--out", str(tmp_path / "edge")]) == 0
    printed = capsys.readouterr().out
    values = json.loads((tmp_path / "edge" / "metrics.json").read_text())["force_task"]
    assert values["contact_lost"] and len(values["contact_lost_at_s"]) == 1
    lost = values["contact_lost_at_s"][0]
    assert values["contact_regained_at_s"] == [None]
    task = load_scenario(scenario_name="wall_push").force_task
    edge, radius = 0.15, 0.03
    y = task.reference_position(lost)[1]
    assert edge < y < edge + radius, (lost, y)
    assert re.search(rf"contact lost\s+at {lost:.4g} s, not regained", printed)
    assert values["contact_held_fraction"] < 1.0
    # Out of contact the integral stops at max_offset: the offset is that plus the
    # feed-forward f_d / k.
    bound = task.max_offset + task.desired_force / task.contact_stiffness
    assert values["force_offset_max_m"] <= bound + task.gain * task.desired_force * PERIOD


def test_the_force_loop_sits_between_the_source_and_the_inverse():
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.diagram import build_diagram
    closed_loop = build_diagram(load_scenario(scenario_name="wall_push"))
    diagram = closed_loop.diagram
    connections = {(system.get_name(), system.get_input_port(i).get_name()):
                   (source.get_name(), source.get_output_port(j).get_name())
                   for (system, i), (source, j) in diagram.connection_map().items()}
    assert connections[("flatness_inverse", "y1_derivatives")] == (
        "force_loop", "y1_derivatives")
    assert connections[("force_loop", "y1_derivatives")] == (
        "flat_output_trajectory", "y1_derivatives")
    assert connections[("force_loop", "contact_force_W")] == (
        "wrist_sensor", "contact_force_W")


@pytest.mark.skipif(__import__("os").environ.get("DRAKE_AERIAL_SLOW_TESTS") != "1",
                    reason="11 s runs: set DRAKE_AERIAL_SLOW_TESTS=1")
@pytest.mark.parametrize("seed", [0, 3])
def test_wall_push_meets_its_targets_under_the_papers_perturbations(seed):
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.outputs import metrics, time_series
    from drake_aerial.simulation.run import simulate
    result = simulate(load_scenario(scenario_name="wall_push",
                                    scenario_text="{random_seed: %d}" % seed))
    values = metrics(result, time_series(result))
    task = values["force_task"]
    assert not values["diverged"]
    assert task["normal_force_error_rms_n"] <= 0.3
    assert task["contact_held_fraction"] >= 0.99
    assert task["tangential_position_error_rms_m"] <= 0.01
    assert task["attitude_error_rms_rad"] <= math.radians(2.0)
