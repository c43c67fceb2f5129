"""The quadrotor baseline on a planar arm of one's own (quadrotor/reference.py): along a
trajectory, the end effector and the system COM of its reference, and their rates,
against Drake's kinematics on the model file's own plant (planar files of the real kind,
tests/real_files.py) and on the generated plant of a planar arm of general geometry
given as numbers; its attitude the nearest the base allows; the general kinematics
equal to the closed form on the generated geometry; compare on such a file; the
refusals, one line each."""

import json
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RotationMatrix

from geometry_files import RELATIVE_TOLERANCE, assert_close, file_plant
from helpers import random_general_arm
from real_files import file_state, random_planar_real_file, to_urdf, write_meshes, write_package
from drake_aerial.cli import main
from drake_aerial.math.jet import Jet
from drake_aerial.model import sdf
from drake_aerial.model.chain import ANGLE_TOLERANCE
from drake_aerial.model.model_file import ModelFile, load_model_file
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.trajectories import JointReference, ScrewTrajectory
from drake_aerial.quadrotor.reference import (
    AXIS_TOLERANCE, ArmGeometry, QuadrotorReference, check_planar_arm, joint_signs)
from drake_aerial.validation import BadInputError

U = np.array([0.0, -1.0, 0.0])
#: Seeds of the planar files: 0 (every axis +u, the base frame 8 cm off the COM), 1 and 3
#: (joint 3 flipped to -u; 5 and 11 cm off).
FILE_SEEDS = (0, 1, 3)
TIMES = np.linspace(0.0, 4.0, 9)
#: The nearest-attitude search's grid over one turn.
GRID = 2001


def _planar_numbers():
    """A planar arm of general geometry given as numbers: random joint offsets and 3-D
    COMs, full link inertias, products on the base, a random (out-of-plane) end-effector
    attitude, every joint about U but the second, about -U."""
    parameters = random_general_arm(np.random.default_rng(11), 3)
    for link, sign in zip(parameters.links, (1.0, -1.0, 1.0)):
        link.joint_axis = (sign * U).tolist()
    return parameters.validate()


def _write_file(folder, seed):
    real = random_planar_real_file(seed)
    write_meshes(folder / "meshes")
    path = folder / "uav.urdf"
    path.write_text(to_urdf(real, "meshes"))
    return real, path


def _model(kind, tmp_path):
    """(parameters, plant, end-effector frame name, the plant's (q, v) of the state
    (q_C, v_C) of the controller's base frame C, check_planar_arm's tolerance)."""
    if kind == "numbers":
        parameters = _planar_numbers()
        return (parameters, make_plant(parameters), sdf.END_EFFECTOR_FRAME,
                lambda q, v: (q, v), AXIS_TOLERANCE)
    real, path = _write_file(tmp_path, kind)
    loaded = load_model_file(ModelFile(file=str(path), base_body=real.base_body,
                                       end_effector_frame=real.end_effector_frame))
    assert np.linalg.norm(loaded.p_BC) > 0.01   # the base frame is off the COM
    return (loaded.parameters, file_plant(loaded), loaded.names.end_effector_frame,
            lambda q, v: file_state(loaded, q, v)[:2], ANGLE_TOLERANCE)


def _rotation_about(u, angle):
    return RotationMatrix(AngleAxis(angle, u)).matrix()


def _axis_bound(parameters) -> float:
    """The largest angle between the plant's end-effector attitude and the baseline's
    R_B Rot_u(theta) R_LE: each joint turns about its axis a_i, not s_i u, and
    Rot_a(r) = P Rot_b(r) P^T with P the turn of angle beta from b to a, so the two are
    at most 2 beta apart (the metric is bi-invariant) and the chain at most 2 sum beta_i;
    0 for axes exactly +-u."""
    u, signs = parameters.axes()[0], joint_signs(parameters)
    return sum(2.0 * np.arcsin(min(1.0, np.linalg.norm(a - s * u) / 2.0))
               for a, s in zip(parameters.axes(), signs))


def _check_nearest_attitude(R_E_d, R_B, theta, arm):
    """theta maximises tr(R_E,d^T R_B Rot_u(theta) R_LE) (the reachable attitude nearest
    R_E,d), against a grid of Drake rotations: the trace is c cos + s sin + const with
    sqrt(c^2 + s^2) <= 2, so the grid's best is within 2 h^2 / 8 below the maximum (h
    the grid step), and never above it but for round-off (1e-12)."""
    def trace(angle):
        return float(np.trace(R_E_d.T @ R_B @ _rotation_about(arm.u, angle) @ arm.R_LE))
    step = 2 * np.pi / (GRID - 1)
    best = max(trace(angle) for angle in np.linspace(-np.pi, np.pi, GRID))
    ours = trace(theta)
    assert best - 1e-12 <= ours <= best + 2 * step**2 / 8, (ours, best)


@pytest.mark.parametrize("kind", [*FILE_SEEDS, "numbers"])
def test_the_baselines_end_effector_and_com_are_drakes(kind, tmp_path):
    """Along the paper's screw, each reference sample (R_B, r, p_c and their rates) put
    on the plant with the base frame C at p_c - R_B c(r): Drake's end-effector position
    and velocity are the pose trajectory's, its COM and COM velocity the reference's
    (RELATIVE_TOLERANCE: the file's plant against the parameters read from it, round-off
    of composing the poses); Drake's end-effector attitude is R_B Rot_u(theta) R_LE
    within the axes' deviation from +-u (``_axis_bound``); theta the nearest."""
    parameters, plant, ee_name, to_plant, tolerance = _model(kind, tmp_path)
    trajectory = ScrewTrajectory()
    joints = [JointReference(value=0.3, amplitude=0.4, frequency=0.3, phase=float(k))
              for k in range(parameters.n - 1)]
    reference = QuadrotorReference(parameters=parameters, pose_trajectory=trajectory,
                                   joint_references=joints, axis_tolerance=tolerance)
    arm = reference.arm
    context = plant.CreateDefaultContext()
    ee = plant.GetFrameByName(ee_name)
    bound = _axis_bound(parameters)
    for t in TIMES:
        sample = reference.evaluate(t)
        R_B, r, p_c = sample.R_WB, sample.r, sample.p_c
        a, c = arm.offsets(r)
        p_WC = p_c - R_B @ c
        q, v = to_plant(StateLayout.make_q(R_B.value, p_WC.value, r.value),
                        StateLayout.make_v(R_B.value @ sample.w_WB_B,
                                           p_WC.derivative_value(1), r.derivative_value(1)))
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        R_E_d, p_E_d = trajectory.pose(t, 1)
        X_WE = ee.CalcPoseInWorld(context)
        assert_close(X_WE.translation(), p_E_d.value, f"end effector at t={t}")
        assert_close(ee.CalcSpatialVelocityInWorld(context).translational(),
                     p_E_d.derivative_value(1), f"end-effector velocity at t={t}")
        assert_close(plant.CalcCenterOfMassPositionInWorld(context), p_c.value,
                     f"COM at t={t}")
        assert_close(plant.CalcCenterOfMassTranslationalVelocityInWorld(context),
                     p_c.derivative_value(1), f"COM velocity at t={t}")
        theta = float(arm.signs @ r.value)
        R_E = R_B.value @ _rotation_about(arm.u, theta) @ arm.R_LE
        assert_close(X_WE.rotation().matrix(), R_E, f"attitude at t={t}",
                     bound + RELATIVE_TOLERANCE)
        _check_nearest_attitude(R_E_d.value, R_B.value, theta, arm)
        assert np.all(r.value[1:] == [j.jet(t, 0).value for j in joints])


def test_the_general_kinematics_is_the_closed_form_on_the_generated_geometry():
    """The paper's arm with its geometry written out (joint_offset (L, 0, 0), com
    (L/2, 0, 0)) takes the general path (the forward kinematics of eq. (13)); it gives
    the closed form's offsets and their derivatives to round-off: each coefficient is a
    sum of at most 4 n products of a few rounded factors (sin, cos, lengths, masses),
    each off by a few ulps: 64 eps of the largest coefficient bounds the difference."""
    closed = ArmGeometry(paper_parameters())
    written = paper_parameters()
    for link in written.links:
        link.joint_offset, link.com = [link.length, 0.0, 0.0], [link.length / 2, 0.0, 0.0]
    general = ArmGeometry(written.validate())
    assert not written.is_generated()
    rng = np.random.default_rng(2)
    for _ in range(5):
        r = Jet(rng.normal(size=(5, 2)))
        for ours, theirs, what in zip(general.offsets(r), closed.offsets(r), ("a", "c")):
            scale = float(np.max(np.abs(theirs.c)))
            assert np.max(np.abs(ours.c - theirs.c)) <= 64 * np.finfo(float).eps * scale, what


def _scenario(folder, seed, start=True) -> str:
    """A scenarios file naming a planar file of the real kind in its own package, the
    robot's own gains and screw, a level start when ``start``."""
    real = random_planar_real_file(seed)
    write_package(folder)
    (folder / "urdf").mkdir()
    (folder / "urdf" / "uav.urdf").write_text(
        to_urdf(real, "package://my_uav_description/meshes"))
    level = ", initial_base_rpy: [0, 0, 0], initial_joints: [0.2, -0.4, 0.3]" if start else ""
    (folder / "scenarios.yaml").write_text(
        "s: {model: !ModelFile {file: urdf/uav.urdf, base_body: base_link, "
        f"end_effector_frame: tool0}}, duration: 1.0, metrics_window_start: 0.5{level}}}\n")
    return str(folder / "scenarios.yaml")


def test_compare_flies_the_baseline_on_a_planar_model_file(tmp_path, capsys):
    """compare on a planar file of the real kind (the base frame off the COM, link frames
    turned and flipped, off-axis COMs, the tool turned in the plane, 4-decimal angles)
    with a level start: both platforms fly to the end (exit 0), both rows written."""
    scenarios = _scenario(tmp_path / "robot", 1)
    out = tmp_path / "out"
    code = main(["compare", "--scenario_file", scenarios, "--scenario_name", "s",
                 "--out", str(out)])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    document = json.loads((out / "compare.json").read_text())
    assert set(document["platforms"]) == {"paper", "quadrotor"}
    for values in document["platforms"].values():
        assert values["diverged"] is False and values["sim_time_s"] == 1.0
        assert np.isfinite(values["ee_position_error_rms_m"])
        assert np.isfinite(values["ee_attitude_error_rms_rad"])
    assert "quadrotor (Lee et al.)" in (out / "compare.md").read_text()


def test_compare_levels_the_robots_own_start_for_both(tmp_path, capsys):
    """The robot's own start (on the paper platform's reference) tilts joint 1's axis a
    little: compare starts both platforms from its level start (the roll set to 0, the
    end effector kept where it was, by Drake's kinematics of the file's plant), says so
    in one line, and both fly to the end."""
    from drake_aerial.experiments.compare import compared_scenario
    from drake_aerial.scenario import load_scenario, resolve
    scenarios = _scenario(tmp_path / "robot", 1, start=False)
    scenario = load_scenario(filename=scenarios, scenario_name="s")
    leveled, note = compared_scenario(scenario)
    own = resolve(scenario).scenario
    assert leveled.initial_base_rpy == [0.0, *own.initial_base_rpy[1:]]
    assert leveled.initial_joints == own.initial_joints
    assert leveled.controller == own.controller and leveled.trajectory == own.trajectory
    assert "\n" not in note and "start level" in note and "deg from horizontal" in note
    loaded = resolve(scenario).model.loaded
    plant = file_plant(loaded)
    context = plant.CreateDefaultContext()
    ee = plant.GetFrameByName(loaded.names.end_effector_frame)
    positions = []
    for start in (own, leveled):
        R = resolve(start).initial_rotation
        q = file_state(loaded, StateLayout.make_q(
            R, np.asarray(start.initial_base_position) + R @ np.asarray(loaded.p_BC),
            start.initial_joints), np.zeros(6 + loaded.parameters.n))[0]
        plant.SetPositions(context, q)
        positions.append(ee.CalcPoseInWorld(context).translation())
    assert_close(positions[1], positions[0], "the end effector at the level start")
    # The base's y axis horizontal (to round-off), so joint 1's axis is within its
    # angle from the base's y (4-decimal angles: a few 1e-6 rad) of horizontal.
    R = resolve(leveled).initial_rotation
    z1 = loaded.parameters.z1
    assert abs(R[2, 1]) <= 1e-15
    assert abs(R[2] @ z1) <= np.linalg.norm(z1 - np.sign(z1[1]) * np.eye(3)[1]) + 1e-15
    out = tmp_path / "out"
    code = main(["compare", "--scenario_file", scenarios, "--scenario_name", "s",
                 "--out", str(out)])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert [line.strip() for line in printed.out.splitlines()
            if "start level" in line] == [note]
    for values in json.loads((out / "compare.json").read_text())["platforms"].values():
        assert values["diverged"] is False and values["sim_time_s"] == 1.0


def test_compare_refuses_a_tilted_start_given(tmp_path, capsys):
    """A start the scenario gives is flown as given: tilted, the baseline refuses it in
    one line with the tilt and the field; nothing is written."""
    scenarios = _scenario(tmp_path / "robot", 1)
    text = Path(scenarios).read_text().replace("initial_base_rpy: [0, 0, 0]",
                                               "initial_base_rpy: [0.05, 0, 0]")
    Path(scenarios).write_text(text)
    code = main(["compare", "--scenario_file", scenarios, "--scenario_name", "s",
                 "--out", str(tmp_path / "out")])
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert "starts level" in line and "2.86 deg from horizontal" in line
    assert "initial_base_rpy must leave it horizontal" in line
    assert not (tmp_path / "out").exists()


def _tilted(parameters, joint, angle):
    """A copy with joint ``joint``'s axis (0-based) turned by ``angle`` about x."""
    axis = _rotation_about([1.0, 0.0, 0.0], angle) @ np.asarray(
        parameters.links[joint].joint_axis)
    parameters.links[joint].joint_axis = axis.tolist()
    return parameters


def test_a_joint_axis_is_taken_within_the_tolerance_and_refused_beyond():
    """Joint 2's axis 5e-5 rad off joint 1's (a 4-decimal angle's error): taken within
    a model file's angle tolerance (1e-4), refused at a model given as numbers' 1e-9,
    with the joint and its axis."""
    parameters = _tilted(paper_parameters(), 1, 5e-5)
    np.testing.assert_array_equal(check_planar_arm(parameters, ANGLE_TOLERANCE), U)
    with pytest.raises(BadInputError, match=r"joint 2's axis is \(0, -1, -5e-05\)"):
        check_planar_arm(parameters)


def _with(change):
    parameters = paper_parameters()
    change(parameters)
    return parameters.validate()


def _axis(parameters, axis):
    for link in parameters.links:
        link.joint_axis = axis


@pytest.mark.parametrize("parameters, expected", [
    (random_general_arm(np.random.default_rng(0), 2),
     "the quadrotor baseline needs a planar arm, every joint about joint 1's axis "
     "(0, -1, 0) or against it (within 1e-09): joint 2's axis is"),
    (_with(lambda p: setattr(p, "z1_perp", [1.0, 0.0, 0.0])),
     "the quadrotor baseline needs z1_perp (1, 0, 0) to be the base's z axis"),
    (_with(lambda p: _axis(p, [1.0, 0.0, 0.0])),
     "the quadrotor baseline needs joint 1's axis (1, 0, 0) perpendicular to the base's x "
     "and z (thrust) axes"),
])
def test_what_the_baseline_cannot_fly_is_one_line_naming_it(parameters, expected):
    with pytest.raises(BadInputError) as error:
        check_planar_arm(parameters)
    assert str(error.value).startswith(expected) and "\n" not in str(error.value)


def test_a_flipped_joint_turns_the_arm_the_other_way():
    """A joint about -u: theta = r1 - r2. The paper's arm with joint 2 about -u and its
    reference at 0.2 is the paper's arm with its reference at -0.2: the same r1 and COM
    reference (and rates) but for round-off of the two paths (the kinematics of eq. (13)
    and the closed form, a few ulps apart, through the fixed point's substitutions):
    1e-13, about 150 ulps of a value of at most 3 m."""
    parameters = paper_parameters()
    parameters.links[1].joint_axis = (-U).tolist()
    assert joint_signs(parameters).tolist() == [1.0, -1.0]
    flipped = QuadrotorReference(parameters=parameters.validate(),
                                 pose_trajectory=ScrewTrajectory(),
                                 joint_references=[JointReference(value=0.2)])
    same = QuadrotorReference(parameters=paper_parameters(),
                              pose_trajectory=ScrewTrajectory(),
                              joint_references=[JointReference(value=-0.2)])
    for t in (0.0, 1.0, 3.0):
        ours, theirs = flipped.evaluate(t), same.evaluate(t)
        assert ours.r.value[1] == 0.2
        np.testing.assert_allclose(ours.r.c[:, 0], theirs.r.c[:, 0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(ours.p_c.c, theirs.p_c.c, rtol=0, atol=1e-13)
