"""The compensation blocks (control.compensation): the momentum observers against the
closed form on the free plant, the compiled tick against its readable definition, and
everything off giving the paper's law exactly."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_aerial.control import compensation_kernel
from drake_aerial.control.compensation import (
    CompensationConfig, com_known_force, com_residual, observer_step, shape_known_force,
    shape_residual)
from drake_aerial.control.layouts import (
    estimate_layout, observer_memory_layout, shape_memory_layout)
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.so3 import TILT_MARGIN_MIN
from drake_aerial.model.geometry_kernels import geometry_constants
from drake_aerial.model.layouts import (
    command_layout, disturbance_layout, shape_velocity_layout, velocities_layout)
from drake_aerial.model.plant import StateLayout, add_plant_with_scene_graph, make_plant
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import simulate
from drake_aerial.systems.input_mapping import InputMapping
from drake_aerial.systems.locked_controller import LockedController
from drake_aerial.systems.shape_controller import ShapeController
from drake_aerial.systems.wrench_observer import WrenchObserver
from helpers import MODELS, random_config, random_rotation

PERIOD = 1.0 / 1024.0


def free_plant_run(parameters, wrench, time_constant, duration):
    """The uncontrolled plant under gravity and a constant base-frame wrench (force and
    torque at the base origin, joint torques), observed with a zero applied input.
    Returns (times, estimates, states) at the observer's ticks."""
    n = parameters.n
    builder = DiagramBuilder()
    plant, _ = add_plant_with_scene_graph(builder, parameters)
    mapping = builder.AddSystem(InputMapping(plant=plant, parameters=parameters))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(command_layout(n).size)))
    disturbance = builder.AddSystem(ConstantVectorSource(np.asarray(wrench, float)))
    builder.Connect(zero.get_output_port(), mapping.GetInputPort("u"))
    builder.Connect(disturbance.get_output_port(), mapping.GetInputPort("disturbance"))
    builder.Connect(plant.get_body_poses_output_port(), mapping.GetInputPort("body_poses"))
    builder.Connect(mapping.GetOutputPort("applied_spatial_force"),
                    plant.get_applied_spatial_force_input_port())
    builder.Connect(mapping.GetOutputPort("actuation"), plant.get_actuation_input_port())
    observer = builder.AddSystem(WrenchObserver(
        controller_parameters=parameters, config=CompensationConfig(
            force_observer=True, torque_observer=True, time_constant=time_constant,
            force_limit=100.0, base_torque_limit=100.0, joint_torque_limit=100.0),
        control_period=PERIOD))
    builder.Connect(plant.get_state_output_port(), observer.GetInputPort("plant_state"))
    builder.Connect(zero.get_output_port(), observer.GetInputPort("applied"))
    estimates = LogVectorOutput(observer.GetOutputPort("wrench_estimate"), builder, PERIOD)
    states = LogVectorOutput(plant.get_state_output_port(), builder, PERIOD)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q0 = StateLayout.make_q(random_rotation(np.random.default_rng(3)), [0.0, 0.0, 1.0],
                            0.3 * np.ones(n))
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q0)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    simulator.AdvanceTo(duration)
    log_e, log_x = estimates.FindLog(context), states.FindLog(context)
    return log_e.sample_times(), log_e.data().T, log_x.data().T


def expected_estimate(parameters, x, wrench):
    """The closed form: the external force on the COM, R0 f_B (world), and its shape
    system's share S_E^T f_B + (tau_B, tau_joints) at the state x."""
    n = parameters.n
    decomposition = DynamicsDecomposition(make_plant(parameters), n)
    layout, d_layout = StateLayout(n), disturbance_layout(n)
    d = decomposition.evaluate(layout.q(x), layout.v(x))
    f_B = d_layout.block(wrench, "force_B")
    tau_B = np.concatenate([d_layout.block(wrench, "torque_B"),
                            d_layout.block(wrench, "tau_r")])
    return estimate_layout(n).pack(f_hat_W=d.R_WB @ f_B, tau_hat=d.S_E.T @ f_B + tau_B)


@pytest.mark.parametrize("model", ["paper", "three_joint"])
def test_a_constant_wrench_on_the_free_plant_is_estimated_within_1_percent(model):
    """After five time constants the first-order observer is within exp(-5) = 0.7 % of
    the constant external wrench (plus its lag behind the slowly turning frame); the
    model's gravity, the free fall's, is not part of the estimate."""
    parameters = MODELS[model]()
    n = parameters.n
    # Small enough that the free plant's configuration (hence the wrench's share on the
    # shape system) changes slowly over the test: the observer's lag behind a moving
    # target stays well below the 0.7 % of its own transient.
    wrench = np.concatenate([[0.15, -0.1, 0.2], [0.005, -0.004, 0.003], 0.002 * np.ones(n)])
    T = 0.01
    times, estimates, states = free_plant_run(parameters, wrench, T, 5 * T + 2 * PERIOD)
    k = int(np.searchsorted(times, 5 * T + PERIOD))
    expected = expected_estimate(parameters, states[k], wrench)
    # the COM force and the shape system's generalized force, each relative to its size
    estimate = estimate_layout(n)
    for part in (estimate.slice("f_hat_W"), estimate.slice("tau_hat")):
        error = np.linalg.norm(estimates[k, part] - expected[part])
        assert error <= 0.01 * np.linalg.norm(expected[part]), (part, error)
    # one time constant in, the closed form exp(-1) of the error is still there
    k1 = int(np.searchsorted(times, T + PERIOD))
    first = expected_estimate(parameters, states[k1], wrench)
    remaining = np.linalg.norm(estimates[k1, :3] - first[:3]) / np.linalg.norm(first[:3])
    assert remaining == pytest.approx(np.exp(-1.0), abs=0.03)


def test_the_compiled_tick_is_the_readable_definition():
    """observer_tick against compensation.py's definitions, with every CompensationConfig
    field drawn (helpers.random_config: the filter's time constant, each bound, the
    torque observer on or off)."""
    rng = np.random.default_rng(11)
    parameters = MODELS["three_joint"]()
    n = parameters.n
    decomposition = DynamicsDecomposition(make_plant(parameters), n)
    g_W = np.array([0.0, 0.0, -parameters.gravity])
    geometry = geometry_constants(parameters, TILT_MARGIN_MIN)
    layout, memory_layout = StateLayout(n), observer_memory_layout(n)
    com, shape_part = estimate_layout(n).slice("f_hat_W"), estimate_layout(n).slice("tau_hat")
    for _ in range(6):
        config = random_config(rng, CompensationConfig, n).validate(PERIOD)
        shape = config.torque_observer
        alpha, limits = config.filter_gain(PERIOD), config.limits(n)
        constants = compensation_kernel.observer_constants(
            config, parameters, decomposition.m, PERIOD)
        memory = np.zeros(memory_layout.size)
        previous = None
        for _ in range(3):
            q = StateLayout.make_q(random_rotation(rng), rng.normal(size=3),
                                   rng.normal(size=n))
            x = np.concatenate([q, 0.3 * rng.normal(size=velocities_layout(n).size)])
            applied = rng.normal(size=command_layout(n).size)
            memory = compensation_kernel.observer_tick(
                x, applied, memory, constants, geometry,
                *decomposition.plant_terms_of_state(x), shape)
            d = decomposition.evaluate(layout.q(x), layout.v(x))
            v_com = decomposition.com_state(layout.q(x), layout.v(x))[1]
            known_com = com_known_force(decomposition.m, d.R_WB, applied, parameters.z1,
                                        parameters.z1_perp, g_W)
            known_shape = shape_known_force(d.S_E, d.C_mu, applied, parameters.z1,
                                            parameters.z1_perp)
            expected = np.zeros(estimate_layout(n).size)   # the first tick only records
            if previous is not None:
                estimate, v_prev, k_com, M_prev, mu_prev, k_shape = previous
                expected[com] = observer_step(
                    estimate[com], com_residual(decomposition.m, v_com, v_prev, k_com,
                                                PERIOD), alpha, limits[com])
                if shape:
                    expected[shape_part] = observer_step(
                        estimate[shape_part],
                        shape_residual(M_prev, d.mu, mu_prev, k_shape, PERIOD), alpha,
                        limits[shape_part])
            np.testing.assert_allclose(memory_layout.block(memory, "estimate"), expected,
                                       rtol=1e-9, atol=1e-9)
            # the rest of the memory, where the next tick reads it (the shape system's
            # only with the torque observer)
            rest = [("v_com", v_com), ("known_com", known_com)]
            if shape:
                rest += [("mu", d.mu), ("known_shape", known_shape), ("M", d.M)]
            for name, value in rest:
                np.testing.assert_allclose(memory_layout.block(memory, name), value,
                                           rtol=1e-9, atol=1e-9, err_msg=name)
            previous = (expected, v_com, known_com, d.M, d.mu, known_shape)


def _short(name, text=""):
    return load_scenario(scenario_name=name, scenario_text="{duration: 0.3, "
                         "metrics_window_start: 0.1%s}" % text)


def _logs(scenario):
    result = simulate(scenario)
    # name -> (times, data): one array of both
    return {name: np.column_stack([value[0], value[1]])
            for name, value in result.logs.items()}


def test_everything_off_is_the_papers_diagram_and_run_bit_for_bit():
    """A `compensation:` section with both observers off builds the same systems and
    gives the same run, to the last bit, as no section at all."""
    plain = _short("paper")
    off = _short("paper", ", compensation: {force_observer: false, torque_observer: false,"
                          " time_constant: 0.2}")
    names = [s.get_name() for s in build_diagram(plain).diagram.GetSystems()]
    assert names == [s.get_name() for s in build_diagram(off).diagram.GetSystems()]
    assert "wrench_observer" not in names and "actuator_model" not in names
    a, b = _logs(plain), _logs(off)
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_the_compensated_diagram_has_its_named_blocks_and_changes_the_run():
    closed_loop = build_diagram(_short("paper_compensated"))
    names = [s.get_name() for s in closed_loop.diagram.GetSystems()]
    assert "wrench_observer" in names and "actuator_model" in names
    on = _logs(_short("paper_compensated"))
    off = _logs(_short("paper_compensated", ", compensation: {force_observer: false, "
                                            "torque_observer: false}"))
    assert not np.array_equal(on["command"], off["command"])
    assert np.any(on["wrench_estimate"] != 0.0)


def _law_at_start(law: str, ports):
    """(scenario, closed loop, the law's context, {port: value}, the root context that
    owns it) of `paper_compensated`'s ``law`` ("locked" or "shape") in the diagram's
    default context."""
    scenario = _short("paper_compensated")
    closed_loop = build_diagram(scenario)
    system = getattr(closed_loop.controller, law)
    root = closed_loop.diagram.CreateDefaultContext()
    context = system.GetMyContextFromRoot(root)
    inputs = {name: system.GetInputPort(name).Eval(context) for name in ports}
    return scenario, closed_loop, context, inputs, root


def test_the_shape_law_cancels_the_estimate():
    """With a wrench estimate (f_hat, tau_hat) the shape law's torques move by -tau_hat
    and its force satisfies R0,d F0 = F_d - m g - f_hat: with f_hat = -delta m g the
    command is that of a model heavier by delta m in its weight."""
    scenario, closed_loop, shape_context, inputs, _root = _law_at_start(
        "shape", ("plant_state", "y2_derivatives", "F_d_derivatives"))
    n = closed_loop.parameters.n
    parameters = closed_loop.controller_parameters

    def command(compensated, estimate=None, weight_scale=1.0):
        p = parameters
        if weight_scale != 1.0:   # a model whose weight (only) is scaled: via gravity
            p = dataclasses.replace(parameters, gravity=parameters.gravity * weight_scale)
        memory = shape_context.get_discrete_state(
            closed_loop.controller.shape.memory_state_index()).value()
        law = ShapeController(
            controller_parameters=p, config=scenario.controller, compensated=compensated,
            initial_phi=float(shape_memory_layout(n).block(memory, "phi_branch")))
        law_context = law.CreateDefaultContext()
        law_context.SetDiscreteState(law.memory_state_index(), memory)
        for name, value in inputs.items():
            law.GetInputPort(name).FixValue(law_context, value)
        if compensated:
            law.GetInputPort("wrench_estimate").FixValue(law_context, estimate)
        return law.Evaluate(law_context).command

    estimate, u = estimate_layout(n), command_layout(n)
    plain = command(False)
    np.testing.assert_array_equal(command(True, np.zeros(estimate.size)), plain)
    tau_hat = np.array([0.1, -0.2, 0.05, 0.03, -0.01])
    mu = shape_velocity_layout(n)
    np.testing.assert_allclose(
        command(True, estimate.pack(f_hat_W=np.zeros(3), tau_hat=tau_hat)),
        u.pack(F0_z1=u.block(plain, "F0_z1"), F0_z1perp=u.block(plain, "F0_z1perp"),
               tau0=u.block(plain, "tau0") - mu.block(tau_hat, "w0"),
               tau_r=u.block(plain, "tau_r") - mu.block(tau_hat, "rdot")), atol=1e-12)
    m_g = parameters.total_mass * parameters.gravity
    f_hat = np.array([0.0, 0.0, -0.1 * m_g])
    np.testing.assert_allclose(command(True, estimate.pack(
        f_hat_W=f_hat, tau_hat=np.zeros(shape_velocity_layout(n).size))),
                               command(False, weight_scale=1.1), rtol=1e-12, atol=1e-12)


def test_bad_settings_name_the_field():
    with pytest.raises(ValueError, match="compensation.time_constant"):
        _short("paper", ", compensation: {force_observer: true, time_constant: 0.001}")
    with pytest.raises(ValueError, match="compensation.force_limit"):
        _short("paper", ", compensation: {force_observer: true, force_limit: -1.0}")


def test_the_locked_law_takes_the_estimate_as_weight():
    """(39)'s derivatives with f_hat = -delta m g are those of a model of delta m more
    weight (in the base force and in the closed-loop COM acceleration)."""
    scenario, closed_loop, _, inputs, _root = _law_at_start(
        "locked", ("plant_state", "y2_derivatives"))
    parameters = closed_loop.controller_parameters
    n = parameters.n

    def force(compensated, estimate=None, weight_scale=1.0):
        p = dataclasses.replace(parameters, gravity=parameters.gravity * weight_scale)
        law = LockedController(controller_parameters=p, config=scenario.controller,
                               compensated=compensated)
        law_context = law.CreateDefaultContext()
        for name, value in inputs.items():
            law.GetInputPort(name).FixValue(law_context, value)
        if compensated:
            law.GetInputPort("wrench_estimate").FixValue(law_context, estimate)
        return law.GetOutputPort("F_d_derivatives").Eval(law_context)

    estimate = estimate_layout(n)
    np.testing.assert_array_equal(force(True, np.zeros(estimate.size)), force(False))
    f_hat = np.array([0.0, 0.0, -0.1 * parameters.total_mass * parameters.gravity])
    heavier = force(False, weight_scale=1.1)
    assert not np.allclose(heavier, force(False))
    np.testing.assert_allclose(force(True, estimate.pack(
        f_hat_W=f_hat, tau_hat=np.zeros(shape_velocity_layout(n).size))),
                               heavier, rtol=1e-12, atol=1e-12)


def test_the_torque_observer_alone_leaves_the_force_estimate_out_of_both_laws():
    """`force_observer: false` with the torque observer on: the observer still estimates
    f_hat (it is logged), but neither law cancels it. Both laws, given the estimate with
    its f_hat, compute what they compute with f_hat zeroed; with the force observer named
    too, the locked law's F_d moves with f_hat."""
    scenario = _short("paper_compensated", ", compensation: {force_observer: false}")
    closed_loop = build_diagram(scenario)
    n = closed_loop.parameters.n
    estimate = estimate_layout(n)
    tau_hat = np.array([0.1, -0.2, 0.05, 0.03, -0.01])
    with_force = estimate.pack(f_hat_W=np.array([0.5, -0.3, 1.0]), tau_hat=tau_hat)
    without_force = estimate.pack(f_hat_W=np.zeros(3), tau_hat=tau_hat)
    root = closed_loop.diagram.CreateDefaultContext()
    outputs = {}
    for law, port in ((closed_loop.controller.locked, "F_d_derivatives"),
                      (closed_loop.controller.shape, "u")):
        context = law.GetMyContextFromRoot(root)
        inputs = {p.get_name(): p.Eval(context) for p in
                  (law.get_input_port(i) for i in range(law.num_input_ports()))}
        for value in (with_force, without_force):
            copy = law.CreateDefaultContext()
            copy.SetStateAndParametersFrom(context)
            for name, fixed in inputs.items():
                law.GetInputPort(name).FixValue(copy, value if name == "wrench_estimate"
                                                else fixed)
            outputs.setdefault(port, []).append(law.GetOutputPort(port).Eval(copy).copy())
    for port, (a, b) in outputs.items():
        np.testing.assert_array_equal(a, b, err_msg=port)
    named = build_diagram(_short("paper_compensated"))
    locked = named.controller.locked
    context = locked.GetMyContextFromRoot(named.diagram.CreateDefaultContext())
    forces = []
    for value in (with_force, without_force):
        locked.GetInputPort("wrench_estimate").FixValue(context, value)
        forces.append(locked.GetOutputPort("F_d_derivatives").Eval(context).copy())
    assert not np.array_equal(*forces)
    logs = _logs(scenario)
    assert np.any(logs["wrench_estimate"][:, 1:4] != 0.0)
