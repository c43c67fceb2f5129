"""General arm geometry from model files: random URDF and SDFormat arms (n = 1..5; joint
frames anywhere, 3-D COM offsets, full inertias, the end-effector frame anywhere on the
last link) read as parameters whose kernels, generated plant, plan and closed loop are
the file's."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from geometry_files import (
    assert_close, assert_generated_plant_is_the_files, file_plant, random_arm, random_state,
    to_sdformat, to_urdf)
from drake_aerial.math.jet import rotation_about_axis
from drake_aerial.math.so3 import TILT_MARGIN_MIN, rotation_from_quaternion
from drake_aerial.model.geometry_kernels import (
    arm_geometry, com_and_jacobian, com_state, geometry_constants)
from drake_aerial.model.layouts import positions_layout, unpack_geometry, velocities_layout
from drake_aerial.model.model_file import ModelFile, load_model_file
from drake_aerial.planning import flatness
from drake_aerial.planning.trajectories import (
    JointReference, WaypointTrajectory, evaluate_flat_output)
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.experiments.plan_outputs import scenario_plan

CASES = [(n, kind) for n in range(1, 6) for kind in ("urdf", "sdf")]


def _load(tmp_path, n, kind, seed=None):
    arm = random_arm(np.random.default_rng(100 * n + (seed or 0) + (kind == "sdf")), n)
    path = tmp_path / f"arm.{kind}"
    path.write_text(to_urdf(arm) if kind == "urdf" else to_sdformat(arm))
    spec = ModelFile(file=str(path), base_body="base", end_effector_frame="tool",
                     z1_perp=[float(x) for x in arm.z1_perp])
    return load_model_file(spec)


def _kernel_end_effector(q, constants, n):
    """The end-effector pose of the compiled geometry: R_t = R_WB exp(r1 hat(z1)) Q_n R_LE,
    p_t = p_WB + R1 p_ee (eqs. (12)-(13))."""
    axes, offsets, coms, masses, R_LE, total_mass, z1, _, _, _ = unpack_geometry(
        constants, n)
    layout = positions_layout(n)
    r = layout.block(q, "r")
    Q, p_ee, _ = arm_geometry(r[1:].reshape(1, -1).copy(), axes, offsets, coms, masses,
                              total_mass)
    R1 = rotation_from_quaternion(layout.block(q, "quaternion_WB")) @ rotation_about_axis(
        z1, r[0])
    return R1 @ Q[0] @ R_LE, layout.block(q, "p_WB") + R1 @ p_ee[0]


@pytest.mark.parametrize("n, kind", CASES)
def test_kernels_and_the_generated_plant_are_the_files(tmp_path, n, kind):
    """Forward kinematics, COM, its velocity and its joint Jacobian of the compiled
    geometry against MultibodyPlant on the file itself (RELATIVE_TOLERANCE, from the 15
    digits the chain is read to), the readable geometry against the compiled one, and
    the generated SDFormat's plant against the file's."""
    from pydrake.multibody.tree import JacobianWrtVariable
    loaded = _load(tmp_path, n, kind)
    parameters = loaded.parameters
    assert parameters.n == n and not parameters.is_generated()
    plant = file_plant(loaded, parameters.gravity)
    context = plant.CreateDefaultContext()
    ee = plant.GetFrameByName("tool")
    B = plant.GetBodyByName("base").body_frame()
    constants = geometry_constants(parameters, TILT_MARGIN_MIN)
    rng = np.random.default_rng(n)
    for _ in range(5):
        q, v = random_state(rng, n)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        X = ee.CalcPoseInWorld(context)
        R_t, p_t = _kernel_end_effector(q, constants, n)
        assert_close(R_t, X.rotation().matrix(), "end-effector attitude")
        assert_close(p_t, X.translation(), "end-effector position")
        p, p_dot = com_state(np.concatenate([q, v]), constants)
        assert_close(p, plant.CalcCenterOfMassPositionInWorld(context), "COM")
        assert_close(p_dot, plant.CalcCenterOfMassTranslationalVelocityInWorld(context),
                     "COM velocity")
        p_com, J_c = com_and_jacobian(np.concatenate([q, v]), constants)
        J = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            context, JacobianWrtVariable.kV, B, B)[:, velocities_layout(n).slice("rdot")]
        assert_close(p_com, plant.CalcCenterOfMassPositionInWorld(context), "COM")
        assert_close(J_c, J, "COM Jacobian")
        r_rest = positions_layout(n).block(q, "r")[1:]
        readable = flatness.arm_geometry(parameters, r_rest)
        axes, offsets, coms, masses, _, total_mass, _, _, _, _ = unpack_geometry(constants, n)
        Q, p_ee, p_c = arm_geometry(r_rest.reshape(1, -1).copy(), axes, offsets, coms,
                                    masses, total_mass)
        assert_close(Q[0], readable.Q[-1], "Q_n", 1e-15)
        assert_close(p_ee[0], readable.p_ee, "p_ee", 1e-15)
        assert_close(p_c[0], readable.p_com, "p_com", 1e-15)
    assert_generated_plant_is_the_files(loaded)


def _task(loaded, duration=2.0, move=(0.15, -0.1, 0.1)):
    """A hover task in reach: the end effector where the arm puts it with link 1 level
    (R1 = I) and the base at (0, 0, 1), joints 2..n at their references at t = 0, then
    moved by ``move`` at rest-to-rest while joints 2..n swing by 0.1 rad."""
    parameters = loaded.parameters
    n = parameters.n
    references = [JointReference(value=0.2 * (-1) ** j, amplitude=0.1, frequency=0.3,
                                 phase=np.pi / 2) for j in range(n - 1)]
    r_rest0 = np.array([ref.value + ref.amplitude for ref in references])
    geometry = flatness.arm_geometry(parameters, r_rest0)
    R_t = geometry.Q[-1] @ geometry.R_LE
    p0 = np.array([0.0, 0.0, 1.0]) + geometry.p_ee
    rpy = RollPitchYaw(RotationMatrix(R_t)).vector().tolist()
    trajectory = WaypointTrajectory(times=[0.0, duration],
                                    positions=[p0.tolist(), (p0 + move).tolist()],
                                    rpy=[rpy, rpy])
    return trajectory, references


def _scenario(loaded, trajectory, references, **fields):
    """paper_nominal's law alone (no lag, delay, disturbance or model error) on the task."""
    scenario = load_scenario(scenario_name="paper_nominal")
    fields.setdefault("initial_joints", [0.0] * loaded.parameters.n)
    return dataclasses.replace(scenario, model_file=loaded.model_file, trajectory=trajectory,
                               joint_references=references, **fields).validate()


@pytest.mark.parametrize("n, kind", [(1, "urdf"), (2, "sdf"), (3, "urdf"), (4, "sdf"),
                                     (5, "urdf")])
def test_plan_puts_the_end_effector_on_the_flat_output(tmp_path, n, kind):
    """plan's base pose and joints, put into MultibodyPlant on the file, place the end
    effector on the flat output to 1e-12 (m, rotation entries): the flatness inverse
    composes eqs. (12)-(13) and Lemma 1 on O(1) quantities away from the singularities
    (tilt margin above 1.5, force margin above 0.4: checked), so its round-off, with the
    15-digit file read and the plan's quaternion round trip, is a few 1e-15 (measured
    1.5e-15)."""
    loaded = _load(tmp_path, n, kind)
    trajectory, references = _task(loaded)
    scenario = _scenario(loaded, trajectory, references, duration=3.0)
    plan = scenario_plan(scenario, time_step=0.05)
    plant = file_plant(loaded)
    context = plant.CreateDefaultContext()
    ee = plant.GetFrameByName("tool")
    pose, joints = resolve(scenario).flat_output
    columns = (["q_WB_w", "q_WB_x", "q_WB_y", "q_WB_z", "p_WB_x", "p_WB_y", "p_WB_z"]
               + [f"r_{i}" for i in range(1, n + 1)])
    assert len(plan.data) == 61
    assert plan.column("margin_tilt").min() > 1.5 and plan.column("margin_force").min() > 0.4
    for row in plan.data:
        t = row[0]
        q = row[[plan.columns.index(c) for c in columns]]
        plant.SetPositions(context, q)
        X = ee.CalcPoseInWorld(context)
        target = evaluate_flat_output(pose, joints, t)
        np.testing.assert_allclose(X.translation(), target.p_t.value, atol=1e-12, rtol=0)
        np.testing.assert_allclose(X.rotation().matrix(), target.R_t.value, atol=1e-12,
                                   rtol=0)
        if n > 1:
            np.testing.assert_allclose(positions_layout(n).block(q, "r")[1:],
                                       target.r_rest.value, atol=1e-12, rtol=0)


def test_nominal_closed_loop_on_a_general_three_joint_file(tmp_path):
    """paper_nominal's law on a random three-joint URDF (the run's plant is the file, the
    controllers' the generated model of its parameters): started 2 cm and 0.05 rad off the
    plan's first row, the end effector converges to the flat output by 10 s."""
    from drake_aerial.simulation.outputs import metrics, time_series
    from drake_aerial.simulation.run import simulate
    loaded = _load(tmp_path, 3, "urdf")
    trajectory, references = _task(loaded, duration=3.0)
    scenario = _scenario(loaded, trajectory, references, duration=3.0)
    plan = scenario_plan(scenario, time_step=3.0)
    value = {name: plan.data[0][plan.columns.index(name)] for name in plan.columns}
    R_WB = rotation_from_quaternion(np.array([value[f"q_WB_{c}"] for c in "wxyz"]))
    rpy = RollPitchYaw(RotationMatrix(R_WB)).vector()
    run = _scenario(
        loaded, trajectory, references, duration=10.0, metrics_window_start=8.0,
        initial_base_position=[value[f"p_WB_{c}"] + d
                               for c, d in zip("xyz", (0.02, -0.02, 0.02))],
        initial_base_rpy=(rpy + 0.05).tolist(),
        initial_joints=[value[f"r_{i}"] + 0.05 for i in range(1, 4)])
    result = simulate(run)
    values = metrics(result, time_series(result))
    assert not values["diverged"]
    assert values["ee_position_error_final_m"] <= 1e-4, values
    assert values["ee_attitude_error_final_rad"] <= 1e-4, values


def _flat(parameters) -> np.ndarray:
    """Every number of the geometry and the inertias, as one vector."""
    bodies = [parameters.base] + list(parameters.links)
    values = [parameters.end_effector_rotation().ravel()]
    for body in bodies:
        values += [np.atleast_1d(body.mass), body.inertia, body.inertia_products]
    for link in parameters.links:
        values += [link.joint_axis, link.offset(), link.com_position()]
    return np.concatenate([np.asarray(v, float).ravel() for v in values])


@pytest.mark.parametrize("n", [1, 3, 5])
def test_the_generated_sdformat_of_general_parameters_reads_back(tmp_path, n):
    """to_sdf of general parameters, read as a model file, gives back the parameters
    (1e-15 relative: the 15 digits they are read to, and the rpy round trip)."""
    from helpers import random_general_arm
    from drake_aerial.model import sdf
    parameters = random_general_arm(np.random.default_rng(n), n)
    path = tmp_path / "general.sdf"
    path.write_text(sdf.to_sdf(parameters))
    loaded = load_model_file(ModelFile(file=str(path), base_body=sdf.BASE_BODY,
                                       end_effector_frame=sdf.END_EFFECTOR_FRAME))
    assert_close(_flat(loaded.parameters), _flat(parameters), "parameters", 1e-14)
    assert_generated_plant_is_the_files(loaded)


def test_uncertainty_scales_a_full_inertia_about_its_principal_axes():
    """The three inertia factors scale the principal moments about unchanged principal
    axes (the axes nearest x, y, z), and exactly (Ixx fx, Iyy fy, Izz fz) without
    products."""
    from helpers import random_general_arm
    from drake_aerial.model.inertia import principal_axes
    from drake_aerial.model.layouts import inertial_factors_layout
    from drake_aerial.model.uncertainty import UncertaintyConfig, inertial_factors
    parameters = random_general_arm(np.random.default_rng(4), 3)
    factors = inertial_factors(UncertaintyConfig(), parameters, seed=11)
    assert len(factors) == inertial_factors_layout(3).size
    scaled = parameters.scaled(factors)
    for k, (a, b) in enumerate(zip([parameters.base] + parameters.links,
                                   [scaled.base] + scaled.links)):
        f = factors[4 * k: 4 * k + 4]
        assert b.mass == a.mass * f[0]
        moments, axes = principal_axes(a.inertia, a.inertia_products)
        scaled_moments, scaled_axes = principal_axes(b.inertia, b.inertia_products)
        np.testing.assert_allclose(scaled_moments, moments * f[1:], rtol=1e-12)
        np.testing.assert_allclose(np.abs(scaled_axes.T @ axes), np.eye(3), atol=1e-9)
    paper = resolve(load_scenario(scenario_name="paper")).parameters
    plain = paper.scaled([1.1, 1.05, 1.0, 0.98] * 3)
    assert plain.links[0].inertia == [x * s for x, s in zip(paper.links[0].inertia,
                                                            [1.05, 1.0, 0.98])]
    assert plain.links[0].inertia_products == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("change, expected", [
    (lambda p: setattr(p.links[0], "inertia_products", [0.0, 0.0, 1e-3]),
     "links[0].inertia=[1.992e-05, 0.00022247, 0.0002224] with products [0.0, 0.0, 0.001] "
     "must be positive principal moments"),
    (lambda p: setattr(p.links[1], "joint_offset", [0.1, 0.0]),
     "links[1].joint_offset=[0.1, 0.0] must be a finite 3-vector"),
    (lambda p: setattr(p.links[1], "com", [0.1, 0.0, float("nan")]),
     "links[1].com=[0.1, 0.0, nan] must be a finite 3-vector"),
    (lambda p: setattr(p, "end_effector_rpy", [0.0, 1.0]),
     "end_effector_rpy=[0.0, 1.0] must be a finite 3-vector"),
])
def test_bad_general_geometry_is_refused(change, expected):
    from drake_aerial.model.parameters import paper_parameters
    from drake_aerial.validation import BadInputError
    parameters = paper_parameters()
    change(parameters)
    with pytest.raises(BadInputError) as error:
        parameters.validate()
    assert expected in str(error.value)


def test_the_quadrotor_baseline_takes_general_geometry_on_a_planar_arm_only():
    """General geometry (offsets, COMs, products, a turned end-effector frame) is the
    baseline's (tests/test_quadrotor_model_file.py checks it against Drake); joint axes
    that are not all +-z1 are not."""
    from helpers import random_general_arm
    from drake_aerial.quadrotor.reference import check_planar_arm
    from drake_aerial.validation import BadInputError
    parameters = random_general_arm(np.random.default_rng(0), 2)
    with pytest.raises(BadInputError, match="needs a planar arm, every joint about joint "
                                            "1's axis"):
        check_planar_arm(parameters)
    parameters.links[1].joint_axis = [0.0, 1.0, 0.0]
    np.testing.assert_array_equal(check_planar_arm(parameters.validate()), [0.0, -1.0, 0.0])


def test_a_custom_model_of_general_geometry_from_yaml(tmp_path):
    """The new fields in a scenario's custom_model (YAML), planned like a model file."""
    text = ("{custom_model: {links: [{mass: 0.1, inertia: [2e-5, 2.2e-4, 2.2e-4], "
            "inertia_products: [1e-6, 0, 0], joint_offset: [0.15, 0.02, -0.03], "
            "com: [0.07, 0.01, 0.0]}, {mass: 0.1, inertia: [2e-5, 2.2e-4, 2.2e-4], "
            "joint_axis: [0, 0, 1], joint_offset: [0.2, 0.0, 0.05]}], "
            "end_effector_rpy: [0.1, -0.2, 0.3]}}")
    scenario = load_scenario(scenario_name="paper", scenario_text=text)
    parameters = resolve(scenario).parameters
    assert parameters.links[0].joint_offset == [0.15, 0.02, -0.03]
    assert parameters.links[1].com_position().tolist() == [0.1, 0.0, 0.025]
    assert parameters.end_effector_rpy == [0.1, -0.2, 0.3]
    assert not parameters.is_generated()


def test_the_end_effector_triad_is_drawn_in_the_end_effector_frame():
    """The generated model's visuals of general geometry: the triad's z axis sits
    TRIAD_LENGTH / 2 along the end-effector frame's z, whatever its attitude."""
    from pydrake.geometry import Role
    from pydrake.systems.framework import DiagramBuilder
    from helpers import random_general_arm
    from drake_aerial.model import sdf
    from drake_aerial.model.plant import add_plant_with_scene_graph
    parameters = random_general_arm(np.random.default_rng(5), 3)
    plant, scene_graph = add_plant_with_scene_graph(DiagramBuilder(), parameters)
    inspector = scene_graph.model_inspector()
    ee = plant.GetFrameByName(sdf.END_EFFECTOR_FRAME)
    link = ee.body()
    (geometry,) = [g for g in plant.GetVisualGeometriesForBody(link)
                   if inspector.GetName(g).endswith(f"{sdf.END_EFFECTOR_FRAME}_z")]
    X_LG = inspector.GetPoseInFrame(geometry)
    X_LE = ee.GetFixedPoseInBodyFrame()
    expected = X_LE.translation() + X_LE.rotation().matrix() @ [0, 0, sdf.TRIAD_LENGTH / 2]
    assert_close(X_LG.translation(), expected, "triad position", 1e-15)
    assert_close(X_LG.rotation().matrix(), X_LE.rotation().matrix(), "triad attitude", 1e-15)
    assert inspector.GetProperties(geometry, Role.kIllustration) is not None
