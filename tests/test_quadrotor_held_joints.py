"""The joints the quadrotor baseline holds (quadrotor/held_joints.py): the locked arm
against MultibodyPlant on the hexarotor's xacro with its wrist welded at that angle, and
against the unlocked plant at that angle on arms of general geometry (kinematics, COM,
mass matrix); which joints are held (out of the plane, as the joints held before them
turn them); the baseline's reference with a held joint against Drake's kinematics of the
whole arm; the one line that names them."""

import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

import hexarotor_files as hexa
from helpers import random_general_arm, random_rotation
from drake_aerial.model import sdf
from drake_aerial.model.model_file import ModelFile, load_model_file
from drake_aerial.model.parameters import paper_parameters, three_joint_parameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.trajectories import JointReference, ScrewTrajectory
from drake_aerial.quadrotor.held_joints import hold_out_of_plane, lock_joint
from drake_aerial.quadrotor.reference import QuadrotorReference, held_arm, held_note

#: The wrist's index (0-based) in the hexarotor's chain.
WRIST = 2
#: Round-off of composing a few poses and inertias of values below 3 (m, kg m^2):
#: each entry a sum of tens of products, a few ulps each, and the loader's 15
#: significant digits (1e-15 relative): 1e-12 is three decades above both.
TOLERANCE = 1e-12


def _welded(path, angle: float):
    """A copy of the hexarotor's URDF with its wrist joint welded at ``angle``: the
    joint's origin turned by Rot_x(angle) (its axis is x)."""
    tree = ElementTree.parse(path)
    for joint in tree.getroot().iter("joint"):
        if joint.get("name") == "wrist_roll":
            joint.set("type", "fixed")
            origin = joint.find("origin")
            assert origin.get("rpy", "0 0 0").split() == ["0", "0", "0"]
            origin.set("rpy", f"{angle!r} 0 0")
            for child in ("axis", "limit", "dynamics"):
                element = joint.find(child)
                if element is not None:
                    joint.remove(element)
    out = path.with_name(f"welded_{abs(angle):.3f}.urdf")
    tree.write(out)
    return out


def _load(path):
    return load_model_file(ModelFile(file=str(path), base_body=hexa.BASE,
                                     end_effector_frame="tool0",
                                     package_paths=[str(hexa.FOLDER)]))


def _set_file_state(plant, context, X_WB, joints: dict):
    plant.SetFreeBodyPose(context, plant.GetBodyByName(hexa.BASE), X_WB)
    for name, value in joints.items():
        plant.GetJointByName(name).set_angle(context, value)


def _world_inertia(plant, context, bodies):
    """The bodies' spatial inertia about the world origin, in the world (6 x 6)."""
    return plant.CalcSpatialInertia(context, plant.world_frame(),
                                    [body.index() for body in bodies]).CopyToFullMatrix6()


@pytest.mark.parametrize("angle", [0.0, 0.7, -2.1])
def test_the_locked_arm_is_the_file_with_that_joint_welded(angle, tmp_path):
    """The hexarotor's parameters with the wrist locked at ``angle`` against the xacro
    with the wrist welded there: the loader's parameters of the welded file, and
    MultibodyPlant's mass, COM, end-effector pose and the forearm group's spatial
    inertia (forearm, wrist, gripper) on the welded file's own plant against the
    generated plant of the locked parameters, at random base poses and joints."""
    path = hexa.expand(tmp_path, rotor_tilt_deg=65)
    loaded = _load(path)
    locked = lock_joint(loaded.parameters, WRIST, angle)
    welded_path = _welded(path, angle)
    welded = _load(welded_path)
    assert locked.n == welded.parameters.n == 2
    for ours, theirs in zip(locked.links, welded.parameters.links):
        assert ours.mass == pytest.approx(theirs.mass, rel=1e-15)
        np.testing.assert_allclose(ours.com_position(), theirs.com_position(), rtol=0,
                                   atol=TOLERANCE)
        np.testing.assert_allclose(ours.offset(), theirs.offset(), rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(ours.inertia_matrix(), theirs.inertia_matrix(), rtol=0,
                                   atol=TOLERANCE)
        np.testing.assert_allclose(ours.joint_axis, theirs.joint_axis, rtol=0,
                                   atol=TOLERANCE)
    np.testing.assert_allclose(locked.end_effector_rotation(),
                               welded.parameters.end_effector_rotation(), rtol=0,
                               atol=TOLERANCE)
    # MultibodyPlant: the welded file's own plant against the locked parameters' plant.
    file_plant, file_context = hexa.plant_of(hexa.without_collisions(welded_path))
    ours = make_plant(locked)
    context = ours.CreateDefaultContext()
    assert ours.CalcTotalMass(context) == pytest.approx(
        file_plant.CalcTotalMass(file_context), rel=1e-14)
    p_BC = np.asarray(loaded.p_BC)
    rng = np.random.default_rng(3)
    forearm_group = [file_plant.GetBodyByName(name) for name in ("forearm", "wrist",
                                                                 "gripper")]
    for _ in range(3):
        R, p = random_rotation(rng), rng.normal(size=3)
        r = rng.uniform(-1.5, 1.5, size=2)
        _set_file_state(file_plant, file_context, RigidTransform(RotationMatrix(R), p),
                        {"shoulder": r[0], "elbow": r[1]})
        ours.SetPositions(context, StateLayout.make_q(R, p + R @ p_BC, r))
        X_file = file_plant.GetFrameByName("tool0").CalcPoseInWorld(file_context)
        X_ours = ours.GetFrameByName(sdf.END_EFFECTOR_FRAME).CalcPoseInWorld(context)
        np.testing.assert_allclose(X_ours.GetAsMatrix4(), X_file.GetAsMatrix4(), rtol=0,
                                   atol=TOLERANCE)
        np.testing.assert_allclose(ours.CalcCenterOfMassPositionInWorld(context),
                                   file_plant.CalcCenterOfMassPositionInWorld(file_context),
                                   rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(
            _world_inertia(ours, context, [ours.GetBodyByName(sdf.link_body_name(2))]),
            _world_inertia(file_plant, file_context, forearm_group), rtol=0,
            atol=TOLERANCE)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_locking_keeps_the_plant_at_that_angle(seed):
    """An arm of general geometry (random axes, offsets, COMs, products of inertia, tool
    frame) with joint k locked at a: Drake's end-effector pose and COM are the unlocked
    plant's at r_k = a, and its mass matrix is the unlocked one's without joint k's row
    and column (a locked joint removes its velocity), at random states."""
    rng = np.random.default_rng(seed)
    parameters = random_general_arm(rng, 4)
    k, angle = int(rng.integers(1, 4)), float(rng.uniform(-3, 3))
    locked = lock_joint(parameters, k, angle)
    full, ours = make_plant(parameters), make_plant(locked)
    full_context, context = full.CreateDefaultContext(), ours.CreateDefaultContext()
    for _ in range(3):
        R, p = random_rotation(rng), rng.normal(size=3)
        r = rng.uniform(-3, 3, size=4)
        r[k] = angle
        full.SetPositions(full_context, StateLayout.make_q(R, p, r))
        ours.SetPositions(context, StateLayout.make_q(R, p, np.delete(r, k)))
        np.testing.assert_allclose(
            ours.GetFrameByName(sdf.END_EFFECTOR_FRAME).CalcPoseInWorld(context)
            .GetAsMatrix4(),
            full.GetFrameByName(sdf.END_EFFECTOR_FRAME).CalcPoseInWorld(full_context)
            .GetAsMatrix4(), rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(ours.CalcCenterOfMassPositionInWorld(context),
                                   full.CalcCenterOfMassPositionInWorld(full_context),
                                   rtol=0, atol=TOLERANCE)
        kept = [i for i in range(6 + 4) if i != 6 + k]
        M = full.CalcMassMatrix(full_context)
        np.testing.assert_allclose(ours.CalcMassMatrix(context), M[np.ix_(kept, kept)],
                                   rtol=0, atol=TOLERANCE * np.abs(M).max())


def _roll_between(angle):
    """The paper's arm with a roll joint (about the arm's x) between its two joints."""
    parameters = paper_parameters()
    roll = paper_parameters().links[1]
    roll.joint_axis, roll.length = [1.0, 0.0, 0.0], 0.05
    parameters.links.insert(1, roll)
    return hold_out_of_plane(parameters.validate(), [0.0, angle, 0.2], 1e-9)


def test_which_joints_are_held():
    """A joint is held when its axis, as the joints held before it leave it, is off
    +-u: a roll held at 0 leaves the next pitch joint in the plane, held at 0.3 it turns
    it out (Rot_x(0.3) (0, -1, 0) is not +-u) and that joint is held too; three_joint's
    joints 2 (about z) and 3 are both held; the paper's arm holds none."""
    at_zero = _roll_between(0.0)
    assert [j.index for j in at_zero.held] == [1] and at_zero.flown == (0, 2)
    turned = _roll_between(0.3)
    assert [j.index for j in turned.held] == [1, 2] and turned.flown == (0,)
    np.testing.assert_allclose(turned.held[1].axis, [0.0, -np.cos(0.3), -np.sin(0.3)],
                               atol=1e-15)
    three = hold_out_of_plane(three_joint_parameters(), [0.0, 0.4, -0.2], 1e-9)
    assert [(j.index, j.angle) for j in three.held] == [(1, 0.4), (2, -0.2)]
    assert three.parameters.n == 1
    paper = paper_parameters()
    none = hold_out_of_plane(paper, [0.0, 0.2], 1e-9)
    assert none.held == () and none.parameters is paper


def test_the_reference_holds_the_joint_and_drake_puts_the_end_effector_on_it(tmp_path):
    """The baseline's reference on the hexarotor (its wrist held at its reference's
    value at t = 0, here 0.4): r has the wrist constant at 0.4 with zero rates; put on
    the whole arm's plant (every joint, the wrist at 0.4), Drake's end effector is the
    screw's position and its COM the reference's p_c."""
    loaded = _load(hexa.expand(tmp_path, rotor_tilt_deg=65))
    parameters = loaded.parameters
    joints = [JointReference(value=0.2, amplitude=0.3, frequency=0.4),
              JointReference(value=0.4, amplitude=0.0)]
    trajectory = ScrewTrajectory(radius=0.3, offset=[1.0, 0.0, 0.0])
    reference = QuadrotorReference(parameters=parameters, pose_trajectory=trajectory,
                                   joint_references=joints, axis_tolerance=1e-4)
    assert [j.index for j in reference.held.held] == [WRIST]
    plant = make_plant(parameters)
    context = plant.CreateDefaultContext()
    for t in (0.0, 1.1, 2.7):
        sample = reference.evaluate(t)
        r = sample.r
        assert r.value[WRIST] == 0.4
        assert r.derivative_value(1)[WRIST] == 0.0 and r.derivative_value(2)[WRIST] == 0.0
        assert r.value[1] == pytest.approx(joints[0].jet(t, 0).value, abs=1e-15)
        R_B = sample.R_WB.value
        plant.SetPositions(context, StateLayout.make_q(R_B, np.zeros(3), r.value))
        p_B = sample.p_c.value - plant.CalcCenterOfMassPositionInWorld(context)
        plant.SetPositions(context, StateLayout.make_q(R_B, p_B, r.value))
        X_WE = plant.GetFrameByName(sdf.END_EFFECTOR_FRAME).CalcPoseInWorld(context)
        np.testing.assert_allclose(X_WE.translation(), trajectory.pose(t, 0)[1].value,
                                   rtol=0, atol=TOLERANCE)


def test_the_note_names_each_held_joint_in_one_line():
    arm = held_arm(three_joint_parameters(), [JointReference(value=0.3),
                                              JointReference(value=-0.2)])
    note = held_note(arm, ("j1", "j2", "j3"))
    assert "\n" not in note
    assert "joint 2 (j2) at 0.3 rad (axis (0, 0, 1))" in note
    assert "joint 3 (j3) at -0.2 rad" in note
    assert held_note(held_arm(paper_parameters(), [JointReference(value=0.2)])) is None
