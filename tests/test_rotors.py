"""The rotor platform: the allocation against its closed form and its priority, the rotors'
Propeller wrench against the ideal InputMapping, the closed loop and the bad fields."""

import copy

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.math.allocation import EXACT, SCALED, TORQUE_KEPT, Allocator
from drake_aerial.model.layouts import command_layout, disturbance_layout, velocities_layout
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.model.rotors import (
    PlatformConfig, allocation_matrix, rotor_wrenches, tilted_hexarotor, tilted_rotors)
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram, hover_trim, initial_plant_state
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate
from drake_aerial.systems.input_mapping import InputMapping
from drake_aerial.systems.rotors import RotorInputMapping, make_allocator
from helpers import assert_bad_input, random_rotation

EPS = np.finfo(float).eps


def shipped_platform() -> PlatformConfig:
    return load_scenario(scenario_name="paper_rotors").platform


def allocator_of(platform: PlatformConfig) -> Allocator:
    return make_allocator(platform, paper_parameters())


def exactness_tolerance(allocator: Allocator) -> float:
    """The relative residual of B B^+ w in double precision: a few ulps times the
    condition number of B (and N for the sums)."""
    return 10.0 * allocator.B.shape[1] * allocator.condition * EPS


def admissible_wrenches(allocator: Allocator, rng, count=200):
    """B f of thrusts drawn inside the bounds (some of them at a bound)."""
    for _ in range(count):
        f = rng.uniform(allocator.f_min, allocator.f_max)
        f[rng.random(f.size) < 0.1] = allocator.f_max[0]
        yield allocator.B @ f


def pentarotor() -> PlatformConfig:
    """The shipped hexarotor without its last rotor: N = 5, no null space."""
    platform = copy.deepcopy(shipped_platform())
    platform.rotors.pop()
    return platform


def test_the_shipped_layout_is_in_the_papers_class_with_a_hover_margin():
    p = paper_parameters()
    platform = shipped_platform().validate(p.z1, p.z1_perp)
    B = allocation_matrix(platform, p.z1, p.z1_perp)
    assert B.shape == (5, 6) and np.linalg.matrix_rank(B) == 5
    normal = np.cross(p.z1, p.z1_perp)
    assert np.abs(platform.directions() @ normal).max() < 1e-12
    # The tilt covers the screw's lateral-to-normal force ratio (1.21 over the window).
    tilt = np.arctan2(np.abs(platform.directions()[:, 1]), platform.directions()[:, 2])
    assert np.all(np.tan(tilt) > 1.21)
    # Hover of the scenario's start: every rotor near half of f_max, none at a bound.
    scenario = load_scenario(scenario_name="paper_rotors")
    trim = hover_trim(paper_parameters(), initial_plant_state(resolve(scenario))[0])
    result = allocator_of(platform).allocate(trim[:5])
    assert result.status == EXACT
    share = result.thrusts / platform.thrust_bounds()[1]
    assert np.all((0.3 < share) & (share < 0.7)), share


def test_the_allocation_map_is_the_rotors_own_wrench_of_a_unit_thrust():
    """Each column of B against Drake's Propeller: one newton on one rotor, at the base
    origin (the plant's spatial force, reduced to the base origin)."""
    p = paper_parameters()
    platform = shipped_platform()
    B = allocation_matrix(platform, p.z1, p.z1_perp)
    for i in range(platform.count):
        thrusts = np.zeros(platform.count)
        thrusts[i] = 1.0
        force, torque = _propeller_wrench(platform, thrusts, np.eye(3))
        expected = np.concatenate([[force @ p.z1, force @ p.z1_perp], torque])
        np.testing.assert_allclose(B[:, i], expected, atol=1e-15)
        # The force has no part out of span(z1, z1_perp).
        assert abs(force @ np.cross(p.z1, p.z1_perp)) < 1e-15
    # The drag moment: a counter-clockwise rotor pushes the base about -direction.
    rotor = platform.rotors[0]
    assert rotor.spin == 1 and rotor.moment_ratio < 0
    np.testing.assert_allclose(rotor_wrenches(platform)[0, 3:],
                               np.cross(rotor.position, rotor.direction)
                               - 0.016 * np.asarray(rotor.direction), atol=1e-15)


def _propeller_wrench(platform, thrusts, R_WB):
    """(force, torque about the base origin) in the base frame of the rotors' Propeller
    alone, at a base attitude R_WB."""
    parameters = paper_parameters()
    plant = make_plant(parameters)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, StateLayout.make_q(R_WB, np.zeros(3), np.zeros(2)))
    mapping = RotorInputMapping(plant=plant, parameters=parameters, platform=platform)
    context = mapping.CreateDefaultContext()
    mapping.GetInputPort("thrusts").FixValue(context, thrusts)
    mapping.GetInputPort("tau_r").FixValue(context, np.zeros(2))
    mapping.GetInputPort("disturbance").FixValue(context, np.zeros(disturbance_layout(2).size))
    mapping.GetInputPort("body_poses").FixValue(
        context, plant.get_body_poses_output_port().Eval(plant_context))
    force, torque = np.zeros(3), np.zeros(3)
    for applied in mapping.GetOutputPort("applied_spatial_force").Eval(context):
        f_W = applied.F_Bq_W.translational()
        force += R_WB.T @ f_W
        torque += R_WB.T @ applied.F_Bq_W.rotational() + np.cross(applied.p_BoBq_B,
                                                                   R_WB.T @ f_W)
    return force, torque


def octorotor() -> PlatformConfig:
    """Eight rotors tilted alternately by +-55 degrees: a null space of dimension 3."""
    return tilted_rotors(8, radius=0.3, tilt=np.radians(55.0), thrust_max=8.0)


@pytest.mark.parametrize("platform", [shipped_platform(), pentarotor(), octorotor()],
                         ids=["hexarotor", "pentarotor", "octorotor"])
def test_inside_the_envelope_the_allocation_is_exact_and_within_bounds(platform):
    allocator = allocator_of(platform)
    tolerance = exactness_tolerance(allocator)
    assert tolerance < 1e-9  # the requirement, from the map's conditioning
    rng = np.random.default_rng(3)
    for w in admissible_wrenches(allocator, rng):
        result = allocator.allocate(w)
        assert result.status == EXACT and result.scale == 1.0
        f = result.thrusts
        assert np.all((allocator.f_min <= f) & (f <= allocator.f_max))
        assert np.linalg.norm(allocator.B @ f - w) <= tolerance * np.linalg.norm(w)
        if allocator.null.shape[0] == 1:
            # The admissible point nearest to the minimum-norm solution.
            f0 = allocator.pinv @ w
            lo, hi = allocator.interval(f0)
            c = float(allocator.null[0] @ (f - f0))
            assert abs(c - min(max(0.0, lo), hi)) <= 1e-9 * (1.0 + abs(c))


def test_the_null_space_moves_the_minimum_norm_solution_into_the_bounds():
    """A wrench whose minimum-norm thrusts leave the bounds but that the hexarotor
    makes exactly: the allocation is exact, with a rotor at a bound."""
    allocator = allocator_of(shipped_platform())
    rng = np.random.default_rng(5)
    moved = 0
    for w in admissible_wrenches(allocator, rng, 2000):
        f0 = allocator.pinv @ w
        if np.all((allocator.f_min <= f0) & (f0 <= allocator.f_max)):
            continue
        moved += 1
        result = allocator.allocate(w)
        assert result.status == EXACT
        np.testing.assert_allclose(allocator.B @ result.thrusts, w,
                                   atol=exactness_tolerance(allocator) * np.linalg.norm(w))
    assert moved > 10


def test_the_active_set_projection_is_the_closed_form_on_the_hexarotor():
    """The N >= 7 path (math.projection) on the hexarotor's one null direction gives
    the closed form's thrusts."""
    allocator = allocator_of(shipped_platform())
    rng = np.random.default_rng(8)
    for w in admissible_wrenches(allocator, rng, 300):
        f0 = allocator.pinv @ w
        np.testing.assert_allclose(allocator._exact_polytope(f0), allocator.exact(w),
                                   atol=1e-12 * np.linalg.norm(w))
    outside = allocator.center_wrench + np.array([30.0, 0.0, 0.0, 0.0, 0.0])
    assert allocator._exact_polytope(allocator.pinv @ outside) is None
    assert allocator.exact(outside) is None


def test_the_octorotors_thrusts_are_the_admissible_ones_of_least_norm():
    allocator = allocator_of(octorotor())
    assert allocator.null.shape[0] == 3
    rng = np.random.default_rng(9)
    for w in admissible_wrenches(allocator, rng, 50):
        f = allocator.allocate(w).thrusts
        # Every other admissible solution f + N^T d is no shorter.
        for _ in range(200):
            other = f + allocator.null.T @ rng.normal(scale=0.3, size=3)
            if np.all((allocator.f_min <= other) & (other <= allocator.f_max)):
                assert other @ other >= f @ f - 1e-9


def _plant_accelerations(plant, plant_context, mapping, context):
    plant.get_applied_spatial_force_input_port().FixValue(
        plant_context, mapping.GetOutputPort("applied_spatial_force").Eval(context))
    plant.get_actuation_input_port().FixValue(
        plant_context, mapping.GetOutputPort("actuation").Eval(context))
    return plant.EvalTimeDerivatives(plant_context).CopyToVector()


def test_with_instantaneous_motors_the_rotors_apply_the_ideal_wrench():
    """Same plant state, same u and d: the plant's derivatives under the rotors'
    Propeller (thrusts from the allocation) equal those under InputMapping."""
    parameters = paper_parameters()
    n = parameters.n
    platform = shipped_platform()
    for rotor in platform.rotors:
        rotor.time_constant = 0.0
    allocator = allocator_of(platform)
    plant = make_plant(parameters)
    plant_context = plant.CreateDefaultContext()
    ideal = InputMapping(plant=plant, parameters=parameters)
    rotors = RotorInputMapping(plant=plant, parameters=parameters, platform=platform)
    ideal_context, rotor_context = ideal.CreateDefaultContext(), rotors.CreateDefaultContext()
    rng = np.random.default_rng(11)
    U = command_layout(n)
    for w in admissible_wrenches(allocator, rng, 20):
        R_WB = random_rotation(rng)
        plant.SetPositions(plant_context, StateLayout.make_q(R_WB, rng.normal(size=3),
                                                             rng.normal(size=n)))
        plant.SetVelocities(plant_context, rng.normal(size=velocities_layout(n).size))
        u = np.concatenate([w, rng.normal(size=n)])
        d = rng.normal(size=disturbance_layout(n).size)
        poses = plant.get_body_poses_output_port().Eval(plant_context)
        for port, value in (("u", u), ("disturbance", d), ("body_poses", poses)):
            ideal.GetInputPort(port).FixValue(ideal_context, value)
        result = allocator.allocate(w)
        assert result.status == EXACT
        for port, value in (("thrusts", result.thrusts), ("tau_r", U.block(u, "tau_r")),
                            ("disturbance", d), ("body_poses", poses)):
            rotors.GetInputPort(port).FixValue(rotor_context, value)
        expected = _plant_accelerations(plant, plant_context, ideal, ideal_context)
        actual = _plant_accelerations(plant, plant_context, rotors, rotor_context)
        np.testing.assert_allclose(actual, expected,
                                   atol=1e-12 * max(1.0, np.abs(expected).max()))
        np.testing.assert_array_equal(rotors.GetOutputPort("actuation").Eval(rotor_context),
                                      ideal.GetOutputPort("actuation").Eval(ideal_context))


def _admissible(allocator, w) -> bool:
    return allocator.exact(w) is not None


@pytest.mark.parametrize("platform", [shipped_platform(), octorotor()],
                         ids=["hexarotor", "octorotor"])
def test_outside_the_envelope_tau0_is_kept_and_the_force_moved_toward_the_centre(platform):
    allocator = allocator_of(platform)
    centre_force = allocator.center_wrench[:2]
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(200):
        w = np.concatenate([centre_force + rng.normal(scale=40.0, size=2),
                            rng.normal(scale=0.3, size=3)])
        if _admissible(allocator, w):
            continue
        result = allocator.allocate(w)
        if result.status != TORQUE_KEPT:
            continue
        checked += 1
        f, s = result.thrusts, result.scale
        made = allocator.B @ f
        assert np.all((allocator.f_min <= f) & (f <= allocator.f_max))
        # tau0 exactly; the force on the segment from the centre force to the demand.
        np.testing.assert_allclose(made[2:], w[2:], atol=1e-9 * np.linalg.norm(w))
        np.testing.assert_allclose(made[:2], centre_force + s * (w[:2] - centre_force),
                                   atol=1e-9 * np.linalg.norm(w))
        assert 0.0 <= s < 1.0
        # As little moved as admissible: a little further is outside the envelope.
        further = np.concatenate([centre_force + (s + 1e-6) * (w[:2] - centre_force), w[2:]])
        assert not _admissible(allocator, further)
    assert checked > 50


def test_a_torque_beyond_the_envelope_scales_the_whole_wrench_toward_the_centre():
    allocator = allocator_of(shipped_platform())
    centre = allocator.center_wrench
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(100):
        w = centre + np.concatenate([rng.normal(scale=5.0, size=2),
                                     rng.normal(scale=30.0, size=3)])
        result = allocator.allocate(w)
        assert result.status != EXACT
        if result.status != SCALED:
            continue
        checked += 1
        s = result.scale
        np.testing.assert_allclose(allocator.B @ result.thrusts, centre + s * (w - centre),
                                   atol=1e-9 * np.linalg.norm(w))
        assert not _admissible(allocator, centre + (s + 1e-6) * (w - centre))
        # tau0 alone (with the centre force) was outside.
        assert not _admissible(allocator, np.concatenate([centre[:2], w[2:]]))
    assert checked > 50


def test_the_closed_loop_starts_at_hover_and_matches_the_ideal_wrench_unsaturated():
    """With bounds never reached and motors of the actuators' lag, the rotor platform's
    run is the ideal wrench's (no lead: the platform's lead acts on tau_r only): the
    motors lag the allocated thrusts as the actuators' lag lags F0 and tau0, and the
    allocation is linear inside the envelope."""
    wide = ("{duration: 0.4, controller: {lag_compensation_lead: 0.0}, platform: {rotors: "
            "[%s]}}" % ", ".join(
                "{position: %s, direction: %s, spin: %d, thrust_min: -1e3, thrust_max: 1e3, "
                "time_constant: 0.041}" % (r.position, r.direction, r.spin)
                for r in shipped_platform().rotors))
    rotors = load_scenario(scenario_name="paper_rotors", scenario_text=wide)
    # The same integral zone (paper_rotors' is narrower); the anti-windup holds nothing
    # inside the envelope.
    ideal = load_scenario(scenario_name="paper", scenario_text=(
        "{duration: 0.4, controller: {lag_compensation_lead: 0.0, integral_zone: %r}}"
        % rotors.controller.integral_zone))
    closed_loop = build_diagram(rotors)
    allocation = closed_loop.diagram.GetSubsystemByName("rotor_allocation")
    assert type(allocation).__name__ == "RotorAllocation"
    context = closed_loop.diagram.CreateDefaultContext()
    applied = closed_loop.actuation.applied.Eval(
        closed_loop.diagram.GetSubsystemByName("applied_input").GetMyContextFromRoot(context))
    np.testing.assert_allclose(applied, closed_loop.trim, atol=1e-12)
    a, b = simulate(rotors, closed_loop=closed_loop), simulate(ideal)
    x_a, x_b = a.logs["plant_state"][1], b.logs["plant_state"][1]
    assert x_a.shape == x_b.shape
    np.testing.assert_allclose(x_a, x_b, atol=1e-9)


def test_with_a_platform_the_lead_acts_on_the_joint_torques_only():
    closed_loop = build_diagram(load_scenario(scenario_name="paper_rotors",
                                              scenario_text="{duration: 0.1}"))
    compensator = closed_loop.diagram.GetSubsystemByName("lag_compensator")
    np.testing.assert_array_equal(np.diag(compensator.D()), [1.0] * 5 + [4.1] * 2)
    np.testing.assert_array_equal(compensator.C()[:5], 0.0)
    names = [s.get_name() for s in closed_loop.diagram.GetSystems()]
    for name in ("rotor_allocation", "motors", "joint_lag", "input_mapping"):
        assert name in names
    actuators = closed_loop.diagram.GetSubsystemByName("actuators")
    assert actuators.lag is None and actuators.delay is not None


def test_the_metrics_count_the_saturated_samples(tmp_path):
    scenario = load_scenario(scenario_name="paper_rotors",
                             scenario_text="{duration: 0.8, metrics_window_start: 0.5}")
    result = simulate(scenario)
    series = time_series(result)
    values = metrics(result, series)
    report = values["rotors"]
    commands = series["rotor_thrust_commands"]
    assert commands.shape == (len(series["t"]), 6)
    at_bound = np.any((commands <= 1e-8) | (commands >= 10.0 - 1e-8), axis=1)
    assert report["run"]["at_bound_fraction"] == pytest.approx(at_bound.mean())
    assert report["run"]["at_bound_fraction"] > 0  # the start near the singularity
    assert 0 <= report["run"]["worst_rotor"] < 6
    assert report["peak_thrust_N"] <= 10.0 + 1e-9
    assert report["lowest_thrust_N"] >= -1e-9
    from drake_aerial.simulation.figures import write_figures
    paths = write_figures(series, tmp_path / "figures")
    assert paths[-1].name == "fig10_rotor_thrusts.png" and paths[-1].stat().st_size > 0


ROTOR = "{position: [0.25, 0.0, 0.0], direction: [0.0, 0.0, 1.0]}"


def _rotors(*entries):
    return "{platform: {rotors: [%s]}}" % ", ".join(entries)


BAD_PLATFORMS = [
    (_rotors(*[ROTOR] * 4), "platform.rotors has 4 entries"),
    (_rotors(*[ROTOR] * 33), "platform.rotors has 33 entries"),
    (_rotors("{direction: [1.0, 0.0, 0.0]}", *[ROTOR] * 5),
     "platform.rotors[0].direction=[1.0, 0.0, 0.0] must lie in span(z1, z1_perp)"),
    (_rotors("{direction: [0.0, 0.0, 2.0]}", *[ROTOR] * 5),
     "platform.rotors[0].direction=[0.0, 0.0, 2.0] must be a unit vector"),
    (_rotors("{position: [1.0, 2.0]}", *[ROTOR] * 5), "platform.rotors[0].position"),
    (_rotors("{spin: 2}", *[ROTOR] * 5), "platform.rotors[0].spin=2"),
    (_rotors("{thrust_min: 5.0, thrust_max: 1.0}", *[ROTOR] * 5),
     "platform.rotors[0].thrust_min=5.0 must be below"),
    (_rotors("{thrust_coefficient: 0.0}", *[ROTOR] * 5),
     "platform.rotors[0].thrust_coefficient=0.0"),
    (_rotors("{drag_coefficient: -1.0}", *[ROTOR] * 5), "platform.rotors[0].drag_coefficient"),
    (_rotors("{time_constant: -0.1}", *[ROTOR] * 5), "platform.rotors[0].time_constant"),
    (_rotors("{time_constant: 0.0}", *[ROTOR] * 5), "platform.rotors[*].time_constant"),
    (_rotors("{thrust_max: .nan}", *[ROTOR] * 5), "platform.rotors[0].thrust_max is NaN"),
    (_rotors(*[ROTOR] * 6), "has rank"),
]


@pytest.mark.parametrize("text, message", BAD_PLATFORMS)
def test_bad_platform_fields_are_one_line_errors(tmp_path, capsys, text, message):
    out = tmp_path / "out"
    assert_bad_input(capsys, main, ["simulate", "--out", str(out), "--scenario_text", text],
                     message, out)


def test_the_hexarotor_helper_is_the_shipped_layout():
    p = paper_parameters()
    helper = tilted_hexarotor(radius=0.3, tilt=np.radians(55.0), thrust_max=10.0)
    np.testing.assert_allclose(allocation_matrix(helper, p.z1, p.z1_perp),
                               allocation_matrix(shipped_platform(), p.z1, p.z1_perp),
                               atol=1e-11)


def _locked_at_com_error(anti_windup: bool, error, integral):
    """A LockedController (the paper's model, paper_rotors' gains) at the scenario's start
    with the desired COM ``error`` away from the COM (MultibodyPlant's
    CalcCenterOfMassPositionInWorld) and its integral at ``integral``."""
    from pydrake.systems.analysis import Simulator
    from drake_aerial.planning.layouts import y2_layout
    from drake_aerial.systems.locked_controller import LockedController
    scenario = load_scenario(scenario_name="paper_rotors")
    parameters = paper_parameters()
    locked = LockedController(controller_parameters=parameters, config=scenario.controller,
                              anti_windup=anti_windup)
    q, v = initial_plant_state(resolve(scenario))
    plant = make_plant(parameters)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q)
    p = plant.CalcCenterOfMassPositionInWorld(plant_context)
    layout = y2_layout(parameters.n)
    R0l = np.zeros((layout.count, 3, 3))
    R0l[0] = np.eye(3)
    p_d = np.zeros((layout.count, 3))
    p_d[0] = p - np.asarray(error)
    simulator = Simulator(locked)
    context = simulator.get_mutable_context()
    locked.GetInputPort("plant_state").FixValue(context, np.concatenate([q, v]))
    locked.GetInputPort("y2_derivatives").FixValue(
        context, layout.pack(p_d, R0l, np.zeros((layout.count, parameters.n))))
    context.SetDiscreteState(np.asarray(integral, dtype=float))
    return locked, simulator


@pytest.mark.parametrize("status", [EXACT, TORQUE_KEPT, SCALED])
def test_the_com_integral_is_held_while_the_allocation_is_outside_its_envelope(status):
    """Conditional integration: one control tick moves the integral z by h p_e (the
    closed form of the tick, p_e inside the integral's zone and z far below its clamp)
    when the allocation is exact, and leaves it bit-identical when it is not."""
    error, integral = np.array([0.03, -0.02, 0.01]), np.array([0.01, 0.02, -0.03])
    locked, simulator = _locked_at_com_error(True, error, integral)
    context = simulator.get_mutable_context()
    locked.GetInputPort("allocation_status").FixValue(context, [float(status), 0.5])
    h = locked._config.control_period
    assert np.max(np.abs(error)) < locked._config.integral_zone
    simulator.AdvanceTo(0.5 * h)  # the tick at t = 0 only
    actual = context.get_discrete_state(0).value()
    if status == EXACT:
        # The COM of the plant against the controller's: a few ulps of its metres.
        np.testing.assert_allclose(actual, integral + h * error, rtol=0, atol=1e-12)
    else:
        np.testing.assert_array_equal(actual, integral)


def test_without_a_platform_the_integral_has_no_saturation_input():
    """The ideal-wrench path keeps its LockedController: no allocation_status port, and
    the integral moves as without anti-windup."""
    error, integral = np.array([0.03, -0.02, 0.01]), np.zeros(3)
    locked, simulator = _locked_at_com_error(False, error, integral)
    assert not locked.HasInputPort("allocation_status")
    simulator.AdvanceTo(0.5 * locked._config.control_period)
    assert np.any(simulator.get_context().get_discrete_state(0).value() != 0.0)
    paper = build_diagram(load_scenario(scenario_name="paper"))
    assert not paper.controller.HasInputPort("allocation_status")
    rotors = build_diagram(load_scenario(scenario_name="paper_rotors"))
    assert rotors.controller.HasInputPort("allocation_status")


@pytest.mark.parametrize("steps", [1, 3])
def test_the_sampled_allocation_is_the_allocation_of_the_delayed_command(steps):
    """RotorAllocation with delay_steps = N, fed the command before the delay, against the
    feedthrough RotorAllocation after the actuators' delay line of N periods: the same
    thrusts and status to the bit at every time (a static map commutes with a pure
    delay), through wrenches inside and outside the envelope."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Sine
    from drake_aerial.systems.actuators import delay_line
    from drake_aerial.systems.rotors import RotorAllocation
    allocator = allocator_of(shipped_platform())
    h = 1.0 / 1024.0
    builder = DiagramBuilder()
    # Around hover, swinging beyond the envelope on every channel.
    hover = allocator.B @ allocator.center
    source = builder.AddSystem(Sine(amplitudes=np.array([8.0, 12.0, 3.0, 4.0, 2.0]),
                                    frequencies=np.array([7.0, 11.0, 13.0, 17.0, 19.0]),
                                    phases=np.zeros(5)))
    offset = builder.AddSystem(ConstantOffset(hover))
    builder.Connect(source.get_output_port(0), offset.get_input_port())
    delay = builder.AddSystem(delay_line(steps=steps, size=5, period=h, trim=hover))
    after = builder.AddSystem(RotorAllocation(allocator))
    sampled = builder.AddSystem(RotorAllocation(allocator, period=h, delay_steps=steps,
                                                start=hover))
    builder.Connect(offset.get_output_port(), delay.get_input_port())
    builder.Connect(delay.get_output_port(), after.get_input_port())
    builder.Connect(offset.get_output_port(), sampled.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    statuses = set()
    for t in np.arange(0.3 * h, 0.4, 0.37 * h):
        simulator.AdvanceTo(t)
        context = simulator.get_context()
        for port in ("thrusts", "status"):
            expected = after.GetOutputPort(port).Eval(after.GetMyContextFromRoot(context))
            actual = sampled.GetOutputPort(port).Eval(sampled.GetMyContextFromRoot(context))
            np.testing.assert_array_equal(actual, expected)
        statuses.add(int(expected[0]))  # the status port's, checked last
    assert statuses >= {EXACT, TORQUE_KEPT}


class ConstantOffset:
    """y = u + offset (Drake's Adder of the input and a ConstantVectorSource)."""

    def __new__(cls, offset):
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import Adder, ConstantVectorSource
        builder = DiagramBuilder()
        adder = builder.AddSystem(Adder(2, len(offset)))
        constant = builder.AddSystem(ConstantVectorSource(np.asarray(offset, float)))
        builder.Connect(constant.get_output_port(), adder.get_input_port(1))
        builder.ExportInput(adder.get_input_port(0), "u")
        builder.ExportOutput(adder.get_output_port(), "y")
        return builder.Build()


def test_the_null_space_interval_is_the_intersection_of_the_rotors_intervals():
    """Allocator.interval (N = 6, Python floats over the precomputed bounds) against the
    intersection of the per-rotor intervals {c : lo_i <= f0_i + c n_i <= hi_i} computed
    here by numpy on the whole arrays, inside and outside the envelope (empty
    intersections included); the flat rotors of the hexarotor's null vector are held
    to their bounds."""
    allocator = allocator_of(shipped_platform())
    n = allocator.null[0]
    lo, hi = allocator.f_min - allocator.slack, allocator.f_max + allocator.slack
    flat = np.abs(n) <= 1e-12 * np.abs(n).max()
    assert flat.any() and not flat.all()  # both kinds of rotor are exercised
    rng = np.random.default_rng(5)
    empty = 0
    for _ in range(500):
        f0 = allocator.pinv @ (allocator.B @ rng.uniform(-5.0, 15.0, 6))
        bounds = np.sort(np.stack([(lo - f0)[~flat] / n[~flat], (hi - f0)[~flat] / n[~flat]]),
                         axis=0)
        c_lo, c_hi = bounds[0].max(), bounds[1].min()
        inside = np.all((lo[flat] <= f0[flat]) & (f0[flat] <= hi[flat])) and c_lo <= c_hi
        actual = allocator.interval(f0)
        if inside:
            assert actual == (c_lo, c_hi)
        else:
            assert actual is None
            empty += 1
    assert 50 < empty < 450
