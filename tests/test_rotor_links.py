"""Rotor geometry read from a model's rotor links (model.rotor_links) and the platform
filled from it (PlatformConfig.rotor_links, with_rotors): positions and thrust
directions against the file's closed form and MultibodyPlant's frame poses, the
allocation's rank, the allocation map against Drake's Propeller on the rotor links
themselves, and the bad inputs."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import Propeller, PropellerInfo

import hexarotor_files as hexa
from drake_aerial.model.rotor_links import platform_from_links, rotor_geometry
from drake_aerial.model.rotors import (
    PlatformConfig, RotorConfig, allocation_matrix, flat_platform_report, rotor_wrenches)
from drake_aerial.validation import BadInputError
from helpers import random_rotation
from hexarotor_files import BASE, ROTOR_LINKS, Z1, Z1_PERP

#: Poses composed from at most three rotations and translations of 0.3 m: the
#: round-off is a few 1e-17 m and 1e-16 in a direction; 1e-14 leaves a factor of 100.
TOLERANCE = 1e-14


def _rpy_matrix(rpy) -> np.ndarray:
    """URDF's rpy: Rz(yaw) Ry(pitch) Rx(roll), written out (not Drake's RollPitchYaw)."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _text(v) -> str:
    return " ".join(repr(float(x)) for x in v)


INERTIAL = ('<inertial><mass value="{m}"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" '
            'iyz="0" izz="{i}"/></inertial>')


def simple_urdf(folder, rng):
    """A hub with three rotors on continuous joints of random axes and poses, two more on
    a welded boom, one welded to the hub and an arm link on a revolute joint; returns the
    file and the closed form {link: (p_B, joint axis in B or None, R_BL)}."""
    links = [f'<link name="hub">{INERTIAL.format(m=1.0, i=0.01)}</link>']
    boom_xyz, boom_rpy = rng.uniform(-0.2, 0.2, 3), rng.uniform(-np.pi, np.pi, 3)
    links.append(f'<link name="boom">{INERTIAL.format(m=0.1, i=1e-4)}</link>'
                 f'<joint name="boom_weld" type="fixed"><parent link="hub"/>'
                 f'<child link="boom"/><origin xyz="{_text(boom_xyz)}" '
                 f'rpy="{_text(boom_rpy)}"/></joint>')
    expected = {}
    for k, (parent, kind) in enumerate([("hub", "continuous")] * 3 + [("boom", "continuous")]
                                       * 2 + [("hub", "fixed")]):
        xyz, rpy = rng.uniform(-0.3, 0.3, 3), rng.uniform(-np.pi, np.pi, 3)
        axis = rng.normal(size=3) * 2.0  # not a unit vector: Drake normalizes it
        axis_xml = f'<axis xyz="{_text(axis)}"/>' if kind == "continuous" else ""
        links.append(f'<link name="prop_{k}">{INERTIAL.format(m=0.005, i=1e-6)}</link>'
                     f'<joint name="prop_{k}_joint" type="{kind}"><parent link="{parent}"/>'
                     f'<child link="prop_{k}"/><origin xyz="{_text(xyz)}" '
                     f'rpy="{_text(rpy)}"/>{axis_xml}</joint>')
        R_PL, p_PL = _rpy_matrix(rpy), xyz
        if parent == "boom":
            R_BP = _rpy_matrix(boom_rpy)
            R_PL, p_PL = R_BP @ R_PL, boom_xyz + R_BP @ p_PL
        direction = (R_PL @ axis / np.linalg.norm(axis)) if kind == "continuous" else None
        expected[f"prop_{k}"] = (p_PL, direction, R_PL)
    links.append(f'<link name="arm">{INERTIAL.format(m=0.1, i=1e-4)}</link>'
                 '<joint name="arm_joint" type="revolute"><parent link="hub"/>'
                 '<child link="arm"/><axis xyz="0 1 0"/>'
                 '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
                 f'<link name="hand">{INERTIAL.format(m=0.05, i=1e-5)}</link>'
                 '<joint name="hand_joint" type="revolute"><parent link="arm"/>'
                 '<child link="hand"/><origin xyz="0.1 0 0"/><axis xyz="0 1 0"/>'
                 '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    path = folder / "simple.urdf"
    path.write_text('<?xml version="1.0"?><robot name="simple">' + "".join(links)
                    + "</robot>")
    return path, expected


def _randomize(plant, context, rng, base=BASE):
    """A random base pose and random angles on every revolute joint."""
    plant.SetFreeBodyPose(context, plant.GetBodyByName(base),
                          RigidTransform(RollPitchYaw(rng.uniform(-3, 3, 3)),
                                         rng.uniform(-1, 1, 3)))
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.type_name() == "revolute":
            joint.set_angle(context, rng.uniform(-math.pi, math.pi))


def test_a_simple_file_s_rotors_are_its_closed_form_and_the_plant_s_frames(tmp_path):
    rng = np.random.default_rng(11)
    path, expected = simple_urdf(tmp_path, rng)
    plant, context = hexa.plant_of(path)
    jointed = [name for name, (_, d, _) in expected.items() if d is not None]
    positions, directions = rotor_geometry(plant, context, "hub", jointed)
    for name, p, d in zip(jointed, positions, directions):
        np.testing.assert_allclose(p, expected[name][0], atol=TOLERANCE)
        np.testing.assert_allclose(d, expected[name][1], atol=TOLERANCE)
    # At any base pose and spin angles: the hub frame's poses of the links' frames, the
    # directions unchanged (a rotor frame turns about its own joint axis).
    _randomize(plant, context, rng, base="hub")
    moved_p, moved_d = rotor_geometry(plant, context, "hub", jointed)
    hub = plant.GetBodyByName("hub").body_frame()
    for name, p, d in zip(jointed, moved_p, moved_d):
        X_BL = plant.CalcRelativeTransform(context, hub, plant.GetFrameByName(name))
        np.testing.assert_allclose(p, X_BL.translation(), atol=TOLERANCE)
    np.testing.assert_allclose(moved_p, positions, atol=TOLERANCE)
    np.testing.assert_allclose(moved_d, directions, atol=TOLERANCE)
    # An explicit axis in the rotor link's frame, the welded rotor included.
    everyone = list(expected)
    axis = [0.3, -1.2, 0.4]
    _, given = rotor_geometry(plant, plant.CreateDefaultContext(), "hub", everyone, axis)
    for name, d in zip(everyone, given):
        np.testing.assert_allclose(d, expected[name][2] @ axis / np.linalg.norm(axis),
                                   atol=TOLERANCE)


def test_the_geometry_in_another_frame_is_shifted_and_turned(tmp_path):
    rng = np.random.default_rng(12)
    path, expected = simple_urdf(tmp_path, rng)
    plant, context = hexa.plant_of(path)
    names = [n for n, (_, d, _) in expected.items() if d is not None]
    R_BF, p_BF = random_rotation(rng), rng.normal(size=3)
    X_BF = RigidTransform(RotationMatrix(R_BF), p_BF)
    p_F, d_F = rotor_geometry(plant, context, "hub", names, X_BF=X_BF)
    p_B, d_B = rotor_geometry(plant, context, "hub", names)
    np.testing.assert_allclose(p_F, (p_B - p_BF) @ R_BF, atol=TOLERANCE)
    np.testing.assert_allclose(d_F, d_B @ R_BF, atol=TOLERANCE)


def hexarotor_platform(tmp_path, **defaults):
    plant, context, _ = hexa.hexarotor_plant(tmp_path)
    platform = PlatformConfig(rotor_links=list(ROTOR_LINKS),
                              rotor_defaults=RotorConfig(**defaults))
    return plant, context, platform_from_links(platform, plant, context, BASE)


def test_the_hexarotor_s_rotors_are_its_xacro_s_layout_and_have_rank_5(tmp_path):
    plant, context, platform = hexarotor_platform(tmp_path, thrust_max=10.0,
                                                  time_constant=0.01)
    tilt, radius = math.radians(55.0), 0.3
    for k, rotor in enumerate(platform.rotors):
        angle, sign = k * math.pi / 3, (-1.0) ** k
        np.testing.assert_allclose(rotor.position, [radius * math.cos(angle),
                                                    radius * math.sin(angle), 0.035],
                                   atol=TOLERANCE)
        np.testing.assert_allclose(rotor.direction,
                                   [0.0, -sign * math.sin(tilt), math.cos(tilt)],
                                   atol=TOLERANCE)
        assert rotor.spin == int(sign) and rotor.thrust_max == 10.0
        X_BR = plant.CalcRelativeTransform(context, plant.GetFrameByName(BASE),
                                           plant.GetFrameByName(ROTOR_LINKS[k]))
        np.testing.assert_allclose(rotor.position, X_BR.translation(), atol=TOLERANCE)
    assert platform.rotor_links == [] and platform.count == 6
    B = allocation_matrix(platform, Z1, Z1_PERP)
    assert np.linalg.matrix_rank(B) == 5
    platform.validate(Z1, Z1_PERP)
    assert flat_platform_report(platform, Z1, Z1_PERP) is None


def _propeller_wrench_on_base(plant, context, thrusts, moment_ratios):
    """(force, torque about base_link's origin) in base_link's frame of Drake's
    Propeller on the rotor links' own frames (thrust along each one's z: its joint
    axis in the file), summed over the links it pushes."""
    infos = [PropellerInfo(plant.GetBodyByName(name).index(), RigidTransform(), 1.0, m)
             for name, m in zip(ROTOR_LINKS, moment_ratios)]
    propeller = Propeller(infos)
    propeller_context = propeller.CreateDefaultContext()
    propeller.get_command_input_port().FixValue(propeller_context, thrusts)
    propeller.get_body_poses_input_port().FixValue(
        propeller_context, plant.get_body_poses_output_port().Eval(context))
    X_WB = plant.GetBodyByName(BASE).EvalPoseInWorld(context)
    force, torque = np.zeros(3), np.zeros(3)
    for applied in propeller.get_spatial_forces_output_port().Eval(propeller_context):
        X_WL = plant.get_body(applied.body_index).EvalPoseInWorld(context)
        f_W = applied.F_Bq_W.translational()
        arm_W = X_WL.multiply(applied.p_BoBq_B) - X_WB.translation()
        force += f_W
        torque += applied.F_Bq_W.rotational() + np.cross(arm_W, f_W)
    R_BW = X_WB.rotation().inverse()
    return R_BW @ force, R_BW @ torque


def test_the_allocation_of_rotors_read_from_links_is_drake_s_propeller(tmp_path):
    """Each column of B against Drake's Propeller on the rotor links (not on the base):
    one newton on one rotor, at a random base pose and random rotor and arm angles."""
    plant, context, platform = hexarotor_platform(tmp_path, drag_coefficient=2.0e-7)
    _randomize(plant, context, np.random.default_rng(13))
    wrenches = rotor_wrenches(platform)
    B = allocation_matrix(platform, Z1, Z1_PERP)
    ratios = [r.moment_ratio for r in platform.rotors]
    for i in range(platform.count):
        thrusts = np.zeros(platform.count)
        thrusts[i] = 1.0
        force, torque = _propeller_wrench_on_base(plant, context, thrusts, ratios)
        np.testing.assert_allclose(np.concatenate([force, torque]), wrenches[i],
                                   atol=TOLERANCE)
        np.testing.assert_allclose(B[:, i], np.concatenate(
            [[force @ Z1, force @ Z1_PERP], torque]), atol=TOLERANCE)
    # The drag moment is there: a counter-clockwise rotor pushes about -direction.
    assert ratios[0] == pytest.approx(-2.0e-7 / 8.5e-6) and ratios[1] == -ratios[0]


def test_the_spins_alternate_from_the_defaults_or_are_given():
    links = [f"r{i}" for i in range(5)]
    positions, directions = np.eye(5, 3), np.tile([0.0, 0.0, 1.0], (5, 1))
    alternating = PlatformConfig(rotor_links=links, rotor_defaults=RotorConfig(spin=-1))
    assert [r.spin for r in alternating.with_rotors(positions, directions).rotors] == [
        -1, 1, -1, 1, -1]
    given = PlatformConfig(rotor_links=links, rotor_spins=[1, 1, -1, -1, 1])
    filled = given.with_rotors(positions, directions)
    assert [r.spin for r in filled.rotors] == [1, 1, -1, -1, 1]
    assert filled.rotor_spins == [] and given.rotor_spins == [1, 1, -1, -1, 1]
    np.testing.assert_array_equal(filled.positions(), positions)


def test_a_platform_of_rotor_links_is_read_from_yaml():
    platform = yaml_load_typed(schema=PlatformConfig, data="""
rotor_links: [rotor_0, rotor_1, rotor_2, rotor_3, rotor_4, rotor_5]
rotor_axis: [0.0, 0.0, 1.0]
rotor_defaults: {thrust_max: 8.0, time_constant: 0.02}
rotor_spins: [1, -1, 1, -1, 1, -1]
""")
    assert platform.check_links() is platform and platform.rotors == []
    assert platform.rotor_defaults.thrust_max == 8.0 and platform.rotor_axis == [0, 0, 1]


def _one_line_error(call, message):
    with pytest.raises(BadInputError) as error:
        call()
    text = str(error.value)
    assert message in text and "\n" not in text, text


BAD_LINKS = [
    (["rotor_9"], "joint", "platform.rotor_links[0]='rotor_9': no such link"),
    (["forearm"], "joint", "is neither rigidly attached to the base 'base_link' nor held"),
    (["upper_arm"], "joint", "'upper_arm' is not a rotor: joint 'elbow' (revolute) moves"),
    (["imu_link"], "joint", "is welded to the base 'base_link': it has no joint axis"),
    (["base_link"], "joint", "is the base body itself"),
    (ROTOR_LINKS, [0.0, 0.0, 0.0], "platform.rotor_axis=[0.0, 0.0, 0.0] is a zero axis"),
    (ROTOR_LINKS, [0.0, 1.0], "must be a finite 3-vector"),
    (ROTOR_LINKS, "z", "axis='z' must be 'joint'"),
]


@pytest.mark.parametrize("links, axis, message", BAD_LINKS)
def test_bad_rotor_links_are_one_line_errors(tmp_path, links, axis, message):
    plant, context, _ = hexa.hexarotor_plant(tmp_path)
    _one_line_error(lambda: rotor_geometry(plant, context, BASE, links, axis), message)


def test_a_bad_base_and_an_unfinalized_plant_are_one_line_errors(tmp_path):
    from pydrake.multibody.plant import MultibodyPlant
    plant, context, _ = hexa.hexarotor_plant(tmp_path)
    _one_line_error(lambda: rotor_geometry(plant, context, "hull", ROTOR_LINKS),
                    "base_body='hull': no such link")
    _one_line_error(lambda: rotor_geometry(MultibodyPlant(0.0), None, BASE, ROTOR_LINKS),
                    "needs a finalized MultibodyPlant")


SIX = [f"r{i}" for i in range(6)]
BAD_PLATFORMS = [
    (dict(rotor_links=SIX[:4]), "platform.rotor_links has 4 entries"),
    (dict(rotor_links=SIX[:5] + ["r0"]), "platform.rotor_links names 'r0' twice"),
    (dict(rotor_links=SIX, rotor_spins=[1, -1]), "platform.rotor_spins has 2 entries"),
    (dict(rotor_links=SIX, rotor_spins=[1, -1, 1, -1, 1, 0]), "platform.rotor_spins[5]=0"),
    (dict(rotor_links=SIX, rotor_axis=[0.0, 0.0]), "platform.rotor_axis=[0.0, 0.0]"),
    (dict(rotor_links=SIX, rotor_defaults=RotorConfig(thrust_min=3.0, thrust_max=1.0)),
     "platform.rotor_defaults.thrust_min=3.0 must be below"),
    (dict(rotor_links=SIX), "the rotors are read from the model file's links"),
    (dict(rotor_links=SIX, rotors=[RotorConfig()] * 6), "give either rotors or rotor_links"),
    (dict(), "platform.rotors has 0 entries"),
]


@pytest.mark.parametrize("fields, message", BAD_PLATFORMS)
def test_bad_rotor_link_fields_are_one_line_errors(fields, message):
    _one_line_error(lambda: PlatformConfig(**fields).validate(Z1, Z1_PERP), message)


def test_with_rotors_refuses_rotors_and_a_wrong_shape():
    both = PlatformConfig(rotor_links=SIX, rotors=[RotorConfig()] * 6)
    _one_line_error(lambda: both.with_rotors(np.zeros((6, 3)), np.zeros((6, 3))),
                    "give either rotors or rotor_links")
    links = PlatformConfig(rotor_links=SIX)
    _one_line_error(lambda: links.with_rotors(np.zeros((5, 3)), np.zeros((6, 3))),
                    "positions has shape (5, 3); the 6 rotor links need (6, 3)")
