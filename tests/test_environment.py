"""The environment (walls, pipes, a tool) and the wrist force sensor, against
MultibodyPlant's contact results and closed forms: a static balance on a floor, the
sensor's meaning for a tool with mass in motion, a short closed-loop push, bad input."""

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from drake_aerial.cli import main
from drake_aerial.experiments.sampling import draw_samples, load_sweep
from drake_aerial.model.environment import (
    EnvironmentConfig, PipeConfig, ToolConfig, WallConfig, tool_tip_position)
from drake_aerial.model.parameters import SHIPPED_MODELS
from drake_aerial.model.plant import add_plant_with_scene_graph, shipped_model_url
from drake_aerial.scenario import Scenario, load_named, load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import simulate
from drake_aerial.systems.wrist_sensor import ToolContactForce, WristReading
from helpers import assert_bad_input

K_TOOL, K_FLOOR = 3.0e4, 1.0e4          # N/m; the pair's: in series
K_PAIR = K_TOOL * K_FLOOR / (K_TOOL + K_FLOOR)
TOOL_MASS = 0.05                         # kg
# Arm straight down (joint axes -y: r1 = -pi/2 turns link 1's x onto -z): every centre
# of mass on the vertical through joint 1 (the base's centre of mass), so gravity and a
# vertical force at the tip make no torque about any joint.
HANGING = (-np.pi / 2, 0.0)
TOOL_OFFSET = 0.05                       # m, along the end effector's x (down)
TOOL_RADIUS = 0.01


def _rig(environment: EnvironmentConfig):
    """The paper's plant with ``environment`` and the two readings, in one diagram."""
    parameters = SHIPPED_MODELS["paper"]()
    builder = DiagramBuilder()
    plant, _ = add_plant_with_scene_graph(builder, parameters,
                                          url=shipped_model_url("paper"),
                                          environment=environment)
    reading = builder.AddSystem(WristReading(plant))
    true = builder.AddSystem(ToolContactForce(plant))
    builder.Connect(plant.get_reaction_forces_output_port(),
                    reading.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), reading.GetInputPort("body_poses"))
    builder.Connect(plant.get_contact_results_output_port(),
                    true.GetInputPort("contact_results"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return parameters, diagram, plant, reading, true, context


def _tool(mass=TOOL_MASS):
    return ToolConfig(radius=TOOL_RADIUS, offset=[TOOL_OFFSET, 0.0, 0.0], mass=mass,
                      stiffness=K_TOOL, dissipation=2.0)


def _hanging_q(plant, context):
    q = plant.GetPositions(plant.GetMyContextFromRoot(context)).copy()
    q[:4], q[4:7], q[7:] = [1, 0, 0, 0], [0.0, 0.0, 1.0], HANGING
    return q


def test_static_balance_on_a_floor():
    """The vehicle held up by a vertical base force, the floor carrying the share W of
    the weight: at the penetration W / k_pair (k_pair the series stiffness) the system
    is at rest, the contact results give W, and the sensor reads W."""
    share = 4.0  # N carried by the floor
    environment = EnvironmentConfig(tool=_tool(), walls=[WallConfig(
        position=[0.0, 0.0, 0.0], size=[1.0, 1.0, 0.2], stiffness=K_FLOOR,
        dissipation=3.0)])
    parameters, diagram, plant, reading, true, context = _rig(environment)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q = _hanging_q(plant, context)
    plant.SetPositions(plant_context, q)
    tip = tool_tip_position(plant, plant_context, environment.tool)
    # The tip hangs straight below the base, the arm's and the tool's length down; read
    # from the plant's geometry without the ToolConfig, the same point.
    length = sum(link.length for link in parameters.links) + TOOL_OFFSET + TOOL_RADIUS
    np.testing.assert_allclose(tip, [0.0, 0.0, 1.0 - length], atol=1e-12)
    np.testing.assert_allclose(tool_tip_position(plant, plant_context), tip, atol=1e-15)
    penetration = share / K_PAIR
    q[6] += -penetration - (tip[2] - 0.1)   # the floor's top face is at z = 0.1
    plant.SetPositions(plant_context, q)
    total_mass = plant.CalcTotalMass(plant_context)
    g = parameters.gravity
    assert total_mass == pytest.approx(parameters.base.mass + sum(
        link.mass for link in parameters.links) + TOOL_MASS, rel=1e-14)
    tau = np.zeros(plant.num_velocities())
    tau[5] = total_mass * g - share        # world z force at the base's origin (its COM)
    plant.get_applied_generalized_force_input_port().FixValue(plant_context, tau)
    plant.get_actuation_input_port().FixValue(plant_context, np.zeros(2))
    vdot = plant.get_generalized_acceleration_output_port().Eval(plant_context)
    # Conditioning: the forces are O(20 N) and the penetration O(1e-4 m) is found from
    # coordinates O(1 m) to ~1e-16 m, i.e. k_pair 1e-16 ~ 1e-12 N; the accelerations come
    # from the mass matrix (condition ~1e4) at ~eps cond |tau| / m_min ~ 1e-9 m/s^2, and
    # the reaction force inherits m_tool times that. 1e-9 N and 1e-7 m/s^2 leave margin.
    assert np.max(np.abs(vdot)) < 1e-7
    contact = true.GetOutputPort("force_W").Eval(true.GetMyContextFromRoot(context))
    sensed = reading.GetOutputPort("force_W").Eval(reading.GetMyContextFromRoot(context))
    np.testing.assert_allclose(contact, [0.0, 0.0, share], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sensed, contact, rtol=0, atol=1e-9)
    # The raw weld force includes the tool's weight: the sensor subtracts it.
    F = plant.get_reaction_forces_output_port().Eval(plant_context)
    joint = plant.GetJointByName("tool_weld")
    R_WJ = joint.frame_on_child().CalcPoseInWorld(plant_context).rotation().matrix()
    transmitted = -(R_WJ @ F[joint.index()].translational())
    np.testing.assert_allclose(transmitted, [0.0, 0.0, share - TOOL_MASS * g], atol=1e-9)


@pytest.mark.parametrize("mass", [0.0, TOOL_MASS])
def test_sensor_in_motion_reads_the_contact_force_less_the_tools_inertia(mass):
    """Pressed into a wall and moving (friction sliding): the reading is the contact
    force minus m a (a: the tool's centre-of-mass acceleration from the plant), exactly
    the contact force for a massless tool."""
    environment = EnvironmentConfig(tool=_tool(mass), walls=[WallConfig(
        position=[0.0, 0.0, 0.0], size=[1.0, 1.0, 0.2], stiffness=K_FLOOR)])
    _, diagram, plant, reading, true, context = _rig(environment)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q = _hanging_q(plant, context)
    q[7:] += [0.1, -0.2]
    plant.SetPositions(plant_context, q)
    tip = tool_tip_position(plant, plant_context, environment.tool)
    q[6] += -2e-3 - (tip[2] - 0.1)
    plant.SetPositions(plant_context, q)
    rng = np.random.default_rng(3)
    plant.SetVelocities(plant_context, rng.normal(size=plant.num_velocities()) * 0.3)
    plant.get_applied_generalized_force_input_port().FixValue(
        plant_context, rng.normal(size=plant.num_velocities()))
    plant.get_actuation_input_port().FixValue(plant_context, rng.normal(size=2) * 0.1)
    contact = true.GetOutputPort("force_W").Eval(true.GetMyContextFromRoot(context))
    sensed = reading.GetOutputPort("force_W").Eval(reading.GetMyContextFromRoot(context))
    assert np.linalg.norm(contact) > 10.0 and abs(contact[0]) + abs(contact[1]) > 1e-3
    tool = plant.GetBodyByName("tool")
    A_WT = plant.get_body_spatial_accelerations_output_port().Eval(plant_context)[
        int(tool.index())]
    # The centre of mass is at the tool frame's offset: a = a_To + alpha x p + w x (w x p).
    X_WT = tool.EvalPoseInWorld(plant_context)
    p = X_WT.rotation().matrix() @ np.array([TOOL_OFFSET, 0.0, 0.0])
    w = tool.EvalSpatialVelocityInWorld(plant_context).rotational()
    a = A_WT.translational() + np.cross(A_WT.rotational(), p) + np.cross(w, np.cross(w, p))
    np.testing.assert_allclose(sensed, contact - mass * a, rtol=0, atol=1e-9)
    # compensate_inertia adds m a back: the contact force, with the plant's own ports.
    compensated = WristReading(plant, compensate_inertia=True)
    compensated_context = compensated.CreateDefaultContext()
    for name, port in (
            ("reaction_forces", plant.get_reaction_forces_output_port()),
            ("body_poses", plant.get_body_poses_output_port()),
            ("body_spatial_velocities", plant.get_body_spatial_velocities_output_port()),
            ("body_spatial_accelerations",
             plant.get_body_spatial_accelerations_output_port())):
        compensated.GetInputPort(name).FixValue(compensated_context, port.Eval(plant_context))
    np.testing.assert_allclose(
        compensated.GetOutputPort("force_W").Eval(compensated_context), contact, rtol=0,
        atol=1e-9)


def test_no_environment_adds_nothing():
    closed_loop = build_diagram(load_scenario(scenario_text="{duration: 0.1}"))
    assert closed_loop.ports == {}
    assert not closed_loop.plant.HasBodyNamed("tool")
    assert closed_loop.plant.num_collision_geometries() == 0


PUSH = """{trajectory: !WaypointTrajectory {times: [0, 1], positions: [[1.35, 0, 0],
  [1.38, 0, 0]], rpy: [[0, 0, 0], [0, 0, 0]]},
initial_base_position: [0.9693571211807412, 0.0, 0.03246256865191301],
initial_joints: [-0.2, 0.2], disturbance: {enabled: false}, duration: 1.5,
metrics_window_start: 1.0, log_period: 0.0009765625,
controller: {ki: [0.0, 0.0, 0.0], ki_r: [0.0, 0.0]},
environment: {walls: [{position: [1.47, 0, 0], size: [0.1, 1, 1]}],
  tool: {radius: 0.01, offset: [0.05, 0, 0]}}}"""


def test_closed_loop_push_on_a_wall():
    """The paper's law moves the tip 1 cm into a wall (face at x = 1.42 m): the tip stops
    at the face, the wall pushes back along -x, and the sensor equals the contact
    results at every logged sample (a massless tool)."""
    scenario = load_scenario(scenario_name="paper", scenario_text=PUSH)
    result = simulate(scenario)
    assert not result.diverged
    t, sensed = result.logs["contact_force_W"]
    _, true = result.logs["contact_force_true_W"]
    _, tip = result.logs["tool_tip_W"]
    np.testing.assert_allclose(sensed, true, rtol=0, atol=1e-9)
    late = t > 1.2
    assert np.all(sensed[late, 0] < -0.05)           # pushed back
    k_pair = 2.0e4 / 2                                 # default materials, in series
    # The tip's sphere surface sits at the face less the penetration F / k_pair.
    np.testing.assert_allclose(tip[late, 0], 1.42 - sensed[late, 0] / k_pair, atol=2e-5)


@pytest.mark.parametrize("text, message", [
    ("{environment: {contact_model: soft}}", "environment.contact_model='soft'"),
    ("{environment: {stiction_tolerance: 0}}", "environment.stiction_tolerance=0.0"),
    ("{environment: {walls: [{size: [0.1, -1, 1]}]}}", "environment.walls[0].size"),
    ("{environment: {walls: [{rpy: [0, 0]}]}}", "environment.walls[0].rpy"),
    ("{environment: {walls: [{stiffness: .nan}]}}", "environment.walls[0].stiffness is NaN"),
    ("{environment: {walls: [{stiffness: 0}]}}", "environment.walls[0].stiffness=0.0"),
    ("{environment: {pipes: [{radius: 0}]}}", "environment.pipes[0].radius=0.0"),
    ("{environment: {pipes: [{static_friction: 0.2, dynamic_friction: 0.3}]}}",
     "environment.pipes[0].dynamic_friction=0.3"),
    ("{environment: {tool: {radius: -0.01}}}", "environment.tool.radius=-0.01"),
    ("{environment: {tool: {mass: -1}}}", "environment.tool.mass=-1.0"),
    ("{environment: {tool: {offset: [0, 0]}}}", "environment.tool.offset"),
    ("{environment: {tool: {dissipation: -1}}}", "environment.tool.dissipation=-1.0"),
    ("{environment: {contact_model: hydroelastic, tool: {hydroelastic_modulus: 0}, "
     "walls: [{hydroelastic_modulus: 0}]}}", "environment.walls[0].hydroelastic_modulus"),
    ("{environment: {sensor: {filter_time_constant: -1}}}",
     "environment.sensor.filter_time_constant=-1.0"),
    ("{environment: {tool: {bogus: 1}}}", "bogus"),
])
def test_bad_environment(tmp_path, capsys, text, message):
    out = tmp_path / "out"
    assert_bad_input(capsys, main, ["simulate", "--out", str(out), "--scenario_text", text],
                     message, out)


def test_meshcat_draws_the_environment_and_the_contact_forces():
    from drake_aerial.visualization.scene import start_meshcat
    meshcat = start_meshcat()
    text = PUSH.replace("duration: 1.5", "duration: 1.2")
    scenario = load_scenario(scenario_name="paper", scenario_text=text)
    closed_loop = build_diagram(scenario, meshcat=meshcat)
    names = {system.get_name() for system in closed_loop.diagram.GetSystems()}
    assert {"contact_visualizer", "wrist_sensor", "contact_force", "tool_tip"} <= names
    simulate(scenario, closed_loop=closed_loop)
    assert meshcat.HasPath("/drake/visualizer/aerial_manipulator/tool")
    assert meshcat.HasPath("/drake/visualizer/wall_0_visual")
    assert meshcat.HasPath("/drake/contact_forces/point")  # drawn once in contact


def test_the_walls_sweep_moves_walls_along_their_normals_and_scales_their_stiffness(
        tmp_path):
    text = ("{environment: {walls: [{position: [1.5, 0, 0], rpy: [0, 0, 0.5], stiffness: "
            "3.0e4}, {position: [0, 0, -1], rpy: [0, 1.5707963267948966, 0]}]}}")
    scenario = load_scenario(scenario_text=text)
    sweep = load_sweep(sweep_name="walls_perturbed")
    samples = draw_samples(scenario, sweep, 40)
    offsets, factors = [], []
    for sample in samples:
        path = tmp_path / f"{sample.name}.yaml"
        path.write_text(sample.scenario_yaml)
        run = load_named(Scenario, "scenario", path, sample.name).validate()
        for i, (wall, base) in enumerate(zip(run.environment.walls,
                                             scenario.environment.walls)):
            normal = RollPitchYaw(base.rpy).ToRotationMatrix().matrix()[:, 0]
            offset = sample.parameters["wall_offsets_m"][i]
            factor = sample.parameters["wall_stiffness_factors"][i]
            np.testing.assert_allclose(wall.position, np.add(base.position, offset * normal),
                                       atol=1e-15)
            assert wall.stiffness == pytest.approx(base.stiffness * factor, rel=1e-15)
            offsets.append(offset)
            factors.append(factor)
        assert run.trajectory == scenario.trajectory  # the controller's task: unchanged
    assert max(np.abs(offsets)) <= 0.02 and max(np.abs(offsets)) > 0.015
    assert 0.5 <= min(factors) < 0.6 and 1.4 < max(factors) <= 1.5
    # Without walls (and in the other sweeps) nothing of the environment is drawn.
    plain = draw_samples(load_scenario(), sweep, 2)
    assert "wall_offsets_m" not in plain[0].parameters


def test_sensor_noise_and_filter():
    """Noise: the reading less the contact results is the seeded draw, sample by sample
    (noise_samples, held per period). Filter: the reading obeys tau y' = u - y, checked
    by the trapezoidal rule on the logged (1024 Hz) samples."""
    from drake_aerial.systems.wrist_sensor import noise_samples
    text = PUSH.replace("tool: {", "sensor: {noise_standard_deviation: 0.2}, tool: {")
    scenario = load_scenario(scenario_name="paper", scenario_text=text)
    result = simulate(scenario)
    t, sensed = result.logs["contact_force_W"]
    _, true = result.logs["contact_force_true_W"]
    config = scenario.environment.sensor
    draw = noise_samples(config, scenario.random_seed, scenario.duration)
    index = np.floor(t / config.noise_sample_period + 1e-9).astype(int)
    np.testing.assert_allclose(sensed - true, draw[index], rtol=0, atol=1e-9)
    assert np.std(draw) == pytest.approx(0.2, rel=0.05)
    tau = 0.02
    text = PUSH.replace("tool: {", f"sensor: {{filter_time_constant: {tau}}}, tool: {{")
    result = simulate(load_scenario(scenario_name="paper", scenario_text=text))
    t, y = result.logs["contact_force_W"]
    _, u = result.logs["contact_force_true_W"]
    late = t > 1.1   # in contact: the force is smooth (no impact)
    dt = np.diff(t[late])
    y, u = y[late], u[late]
    dy = np.diff(y, axis=0).ravel()
    rhs = (0.5 * dt[:, None] * (u[1:] + u[:-1] - y[1:] - y[:-1])).ravel()
    tau_fit = float(dy @ rhs / (dy @ dy))  # least squares of tau dy = rhs
    assert tau_fit == pytest.approx(tau, rel=1e-3)
    assert np.max(np.abs(y - u)) > 1e-3  # the filter is there


def _set_tool_centre(plant, plant_context, q, target):
    """Moves the base so that the tool's sphere centre is at ``target``."""
    plant.SetPositions(plant_context, q)
    centre = plant.GetBodyByName("tool").EvalPoseInWorld(plant_context) @ np.array(
        [TOOL_OFFSET, 0.0, 0.0])
    q = q.copy()
    q[4:7] += np.asarray(target) - centre
    plant.SetPositions(plant_context, q)


def test_a_pipe_pushes_along_the_line_from_its_axis():
    """The tool's sphere on a horizontal pipe (axis along world y: rpy roll pi/2), off
    the top: the contact results give k_pair (r_pipe + r_tool - d) along the line from
    the axis to the sphere's centre (d its distance), and the massless tool's reading
    equals them."""
    radius, depth, angle = 0.05, 3e-4, 0.4
    environment = EnvironmentConfig(tool=_tool(mass=0.0), pipes=[PipeConfig(
        position=[0.2, 0.0, 0.0], rpy=[np.pi / 2, 0.0, 0.0], radius=radius, length=1.0,
        stiffness=K_FLOOR)])
    _, diagram, plant, reading, true, context = _rig(environment)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    normal = np.array([np.sin(angle), 0.0, np.cos(angle)])
    centre = np.array([0.2, 0.1, 0.0]) + (radius + TOOL_RADIUS - depth) * normal
    _set_tool_centre(plant, plant_context, _hanging_q(plant, context), centre)
    plant.get_actuation_input_port().FixValue(plant_context, np.zeros(2))
    contact = true.GetOutputPort("force_W").Eval(true.GetMyContextFromRoot(context))
    sensed = reading.GetOutputPort("force_W").Eval(reading.GetMyContextFromRoot(context))
    # k_pair depth ~ 3 N from coordinates O(1 m): ~1e4 * 1e-16 m of rounding.
    np.testing.assert_allclose(contact, K_PAIR * depth * normal, rtol=0, atol=1e-9)
    np.testing.assert_allclose(sensed, contact, rtol=0, atol=1e-9)


def test_hydroelastic_contact_reads_the_same_on_both_ports():
    """Hydroelastic contact (a compliant tool on a rigid floor): the massless tool's
    reading equals the contact results' surface force, which pushes up."""
    tool = _tool(mass=0.0)
    tool.hydroelastic_modulus = 1e6
    environment = EnvironmentConfig(contact_model="hydroelastic", tool=tool, walls=[
        WallConfig(position=[0.0, 0.0, 0.0], size=[1.0, 1.0, 0.2],
                   hydroelastic_modulus=0.0)])
    _, diagram, plant, reading, true, context = _rig(environment)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    _set_tool_centre(plant, plant_context, _hanging_q(plant, context),
                     [0.0, 0.0, 0.1 + TOOL_RADIUS - 1e-3])
    plant.get_actuation_input_port().FixValue(plant_context, np.zeros(2))
    results = plant.get_contact_results_output_port().Eval(plant_context)
    assert results.num_hydroelastic_contacts() == 1
    contact = true.GetOutputPort("force_W").Eval(true.GetMyContextFromRoot(context))
    sensed = reading.GetOutputPort("force_W").Eval(reading.GetMyContextFromRoot(context))
    assert contact[2] > 1.0 and abs(contact[0]) < 1e-6 * contact[2]
    np.testing.assert_allclose(sensed, contact, rtol=0, atol=1e-9)


@pytest.mark.parametrize("compensate", [False, True])
def test_closed_loop_tool_with_mass(compensate):
    """A 50 g tool on the closed-loop push: the reading equals the contact results
    throughout with compensate_inertia, and misses them by the tool's m a without."""
    text = PUSH.replace("tool: {", f"sensor: {{compensate_inertia: {str(compensate).lower()}}}"
                        ", tool: {mass: 0.05, ").replace("duration: 1.5", "duration: 1.2")
    result = simulate(load_scenario(scenario_name="paper", scenario_text=text))
    _, sensed = result.logs["contact_force_W"]
    _, true = result.logs["contact_force_true_W"]
    gap = np.max(np.abs(sensed - true))
    if compensate:
        assert gap < 1e-9
    else:
        assert gap > 1e-3
