"""The hybrid attitude error (22)-(26): one jump where it should be, none on noise, and
the failure the hysteresis delta prevents."""

import math

import numpy as np

from drake_aerial.control import hybrid
from drake_aerial.math.so3 import exp_so3
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate


def test_lifted_quaternion_is_continuous_through_pi_and_jump_is_eq_22():
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    reference = np.array([1.0, 0.0, 0.0, 0.0])
    previous = None
    for angle in np.linspace(2.5, 3.6, 200):  # through |xi| = pi, continuously
        q = hybrid.lifted_quaternion(exp_so3(angle * axis), reference)
        xi = hybrid.exponential_coordinates(q)
        np.testing.assert_allclose(xi, angle * axis, atol=1e-12)
        np.testing.assert_allclose(exp_so3(xi), exp_so3(angle * axis), atol=1e-12)
        assert hybrid.is_extended(q) == (angle > math.pi)
        if previous is not None:
            assert np.linalg.norm(q - previous) < 0.05
        previous = reference = q
    jumped = hybrid.exponential_coordinates(hybrid.jump(reference))
    xi = 3.6 * axis
    np.testing.assert_allclose(jumped, xi - 2 * math.pi * xi / np.linalg.norm(xi), atol=1e-12)


def test_hybrid_demo_jumps_once_at_pi_plus_delta_and_converges():
    scenario = load_scenario(scenario_name="hybrid_demo")
    result = simulate(scenario)
    values = metrics(result, time_series(result))
    delta = scenario.controller.delta
    assert values["hybrid_jumps"] == 1 and not values["diverged"]
    assert abs(values["jump_xi_norms_rad"][0] - (math.pi + delta)) <= 1e-6
    assert values["ee_attitude_error_final_rad"] < 1e-6
    assert values["ee_position_error_final_m"] < 1e-4


def _noisy(amplitude):
    """theta(t) ramping to pi in 0.5 s, then staying at pi with smooth 'measurement
    noise' (a sum of sines) of the given amplitude."""
    def theta(t):
        ramp = math.pi - 0.3 + 0.3 * min(t / 0.5, 1.0)
        noise = (0.6 * math.sin(37.0 * t) + 0.4 * math.sin(91.0 * t + 1.0))
        return ramp + amplitude * noise * min(t / 0.5, 1.0)
    return theta


def _scripted_run(theta, delta, duration=2.0):
    """The ShapeController alone, fed a scripted plant state of base attitude
    exp(theta(t) hat(e_y)) on a hover reference (xi_e = theta e_y on the principal
    branch): (its jump record, the times of its commands, their base torques about e_y)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
    from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

    from drake_aerial.control.config import ControllerConfig
    from drake_aerial.math.jet import Jet
    from drake_aerial.model.parameters import paper_parameters
    from drake_aerial.model.plant import StateLayout
    from drake_aerial.systems.shape_controller import ShapeController

    parameters = paper_parameters()

    class ScriptedState(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorOutputPort("state", 17, self._calc,
                                         prerequisites_of_calc={self.time_ticket()})

        def _calc(self, context, output: BasicVector):
            R = exp_so3(theta(context.get_time()) * np.array([0.0, 1.0, 0.0]))
            q = StateLayout.make_q(R, np.zeros(3), [0.0, 0.0])
            output.SetFromVector(np.concatenate([q, np.zeros(8)]))

    builder = DiagramBuilder()
    shape = builder.AddSystem(ShapeController(controller_parameters=parameters,
                                              config=ControllerConfig(delta=delta)))
    state = builder.AddSystem(ScriptedState())
    # Hover reference: R0l,d = I and F_d = 0, so R0,d = I and xi_e = theta e_y.
    y2 = np.concatenate([np.zeros(15), Jet.constant(np.eye(3), 4).derivatives().ravel(),
                         np.zeros(10)])
    builder.Connect(state.get_output_port(), shape.GetInputPort("plant_state"))
    builder.Connect(builder.AddSystem(ConstantVectorSource(y2)).get_output_port(),
                    shape.GetInputPort("y2_derivatives"))
    builder.Connect(builder.AddSystem(ConstantVectorSource(np.zeros(9))).get_output_port(),
                    shape.GetInputPort("F_d_derivatives"))
    command = LogVectorOutput(shape.GetOutputPort("u"), builder)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_context().SetAccuracy(1e-8)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    root = simulator.get_context()
    log = command.FindLog(root)
    # u = (f along z1, f along z1_perp, tau0 in the base frame, tau_r): tau0 about e_y.
    return shape.jumps(shape.GetMyContextFromRoot(root)), log.sample_times(), log.data()[3]


def test_the_jump_record_holds_each_jumps_time_and_norm():
    """theta up from pi - 0.3 to pi + 0.3 over 1 s, then back: the principal branch jumps
    when theta reaches pi + delta, the extended one when 2 pi - theta does (theta back
    at pi - delta); the record holds both, in order, read by ShapeController.jumps."""
    delta, rate = 0.1, 0.6

    def theta(t):
        return math.pi - 0.3 + rate * (t if t <= 1.0 else 2.0 - t)
    jumps, _, _ = _scripted_run(theta, delta)
    assert len(jumps) == 2, jumps
    # The witness isolates each crossing to its window, accuracy (1e-8) times Drake's
    # characteristic time of 1 s; |xi_e| = theta moves by rate times that.
    window = 1e-8
    np.testing.assert_allclose([t for t, _ in jumps], [(0.3 + delta) / rate,
                                                       2.0 - (0.3 - delta) / rate],
                               rtol=0, atol=window)
    np.testing.assert_allclose([norm for _, norm in jumps], math.pi + delta, rtol=0,
                               atol=rate * window)
    # Each record is the state at its own time, to full precision: |xi_e| there is
    # theta (principal branch), then 2 pi - theta (extended), to the rounding of the
    # quaternion's log (a few eps pi).
    (t1, norm1), (t2, norm2) = jumps
    np.testing.assert_allclose([norm1, norm2], [theta(t1), 2 * math.pi - theta(t2)],
                               rtol=0, atol=1e-13)


def test_without_hysteresis_the_law_reverses_its_torque_on_noise_around_pi():
    """The discontinuity the hysteresis removes: with delta -> 0 the branch follows the
    principal log, which flips sign across |xi_e| = pi, so every crossing the noise makes
    reverses the attitude torque (one reversal per jump); with delta above the noise the
    torque keeps its sign."""
    noise = _noisy(0.09)
    for delta, reverses in ((1e-3, True), (0.1, False)):
        jumps, times, torque = _scripted_run(noise, delta)
        held = times >= 0.5   # past the ramp: the noise around pi only
        signs = np.sign(torque[held])
        assert np.all(signs != 0)
        reversals = int(np.count_nonzero(np.diff(signs)))
        assert reversals == len([t for t, _ in jumps if t >= times[held][0]])
        assert (reversals >= 10) if reverses else (reversals == 0), (delta, reversals)


def test_controller_ignores_attitude_noise_below_delta():
    """Noise of amplitude 0.09 < delta = 0.1 around |xi_e| = pi: no jump at all."""
    assert _scripted_run(_noisy(0.09), delta=0.1)[0] == ()


def test_controller_chatters_when_noise_exceeds_delta():
    """The same noise with delta = 0.02: the branch jumps back and forth, each time at
    |xi_e| = pi + delta (isolated by the witness function)."""
    jumps, _, _ = _scripted_run(_noisy(0.09), delta=0.02)
    assert len(jumps) >= 5
    for _, norm in jumps:
        assert abs(norm - (math.pi + 0.02)) <= 1e-6


def test_near_jump_set_is_the_guard_within_its_window():
    """The compiled test of whether a sampled law watches its jump: |xi_e| within
    GUARD_WINDOW_TICKS |omega_e| h + GUARD_WINDOW_MIN of pi + delta (the guard's own
    definition, hybrid.jump_guard), on both sides of the window's edge."""
    from drake_aerial.control.hybrid_kernels import (
        GUARD_WINDOW_MIN, GUARD_WINDOW_TICKS, near_jump_set)
    from drake_aerial.control.layouts import (
        DIAGNOSTICS_OMEGA_E_NORM, DIAGNOSTICS_XI_E, shape_diagnostics_layout)
    rng = np.random.default_rng(3)
    delta, period = 0.1, 1.0 / 1024.0
    size = shape_diagnostics_layout(2).size
    for _ in range(200):
        omega = float(rng.uniform(0.0, 20.0))
        window = GUARD_WINDOW_TICKS * omega * period + GUARD_WINDOW_MIN
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        for offset, expected in ((-1.01 * window, False), (-0.99 * window, True),
                                 (0.5, True), (-2.0, False)):
            diagnostics = np.zeros(size)
            diagnostics[DIAGNOSTICS_XI_E: DIAGNOSTICS_XI_E + 3] = \
                (math.pi + delta + offset) * axis
            diagnostics[DIAGNOSTICS_OMEGA_E_NORM] = omega
            guard = hybrid.jump_guard(diagnostics[DIAGNOSTICS_XI_E: DIAGNOSTICS_XI_E + 3],
                                      delta)
            assert (guard >= -window) == expected
            assert near_jump_set(diagnostics, delta, period) == expected
