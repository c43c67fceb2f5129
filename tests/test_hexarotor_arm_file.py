"""The shipped hexarotor arm's xacro (drake_aerial/models/hexarotor_arm): it expands and
parses, joint 1's axis passes through the centre of mass of everything rigidly attached
to the base (MultibodyPlant's composite inertia), the rotors' thrust axes lie in
span(z1, z1_perp), its masses are physical, and its files are what its README says."""

import math
import tomllib
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Mesh
from pydrake.multibody.tree import BodyIndex

import hexarotor_files as hexa
from hexarotor_files import ARM_JOINTS, BASE, FOLDER, ROTOR_LINKS, Z1, Z1_PERP

#: The class's requirement on joint 1's axis: it passes within 1e-9 m of the lumped COM.
#: The file computes the COM from the same parts' numbers (xacro, 17 significant digits),
#: Drake sums the bodies' first moments: the two differ by round-off, ~1e-17 m.
AXIS_TOLERANCE = 1e-9
#: Directions are unit vectors composed from at most two rotations: round-off ~1e-16.
DIRECTION_TOLERANCE = 1e-12

VARIANTS = [{}, {"arm_length": 0.25, "rotor_tilt_deg": 30, "shoulder_offset": -0.03},
            {"link1_length": 0.2, "link2_length": 0.1, "shoulder_offset": 0.0}]


def rigid_bodies(plant):
    """The bodies rigidly attached to the base, the rotors counted (the loader welds
    their joints): base_link's weld group and the rotor links."""
    base = plant.GetBodyByName(BASE)
    return list(plant.GetBodiesWeldedTo(base)) + [plant.GetBodyByName(r)
                                                  for r in ROTOR_LINKS]


def test_the_xacro_expands_and_parses_into_the_described_tree(tmp_path):
    plant, context, _ = hexa.hexarotor_plant(tmp_path)
    names = {plant.get_body(BodyIndex(i)).name() for i in range(plant.num_bodies())}
    assert {BASE, "base_link_inertia", "imu_link", "mounting_plate", "upper_arm",
            "forearm", "wrist", "gripper", "tool0", *ROTOR_LINKS} <= names
    welded = {b.name() for b in plant.GetBodiesWeldedTo(plant.GetBodyByName(BASE))}
    assert welded == {BASE, "base_link_inertia", "imu_link", "mounting_plate"}
    # The rotors spin on continuous joints (revolute, no limits), about their frame's z.
    for rotor in ROTOR_LINKS:
        joint = plant.GetJointByName(f"{rotor}_joint")
        assert joint.type_name() == "revolute" and joint.parent_body().name() == BASE
        assert np.all(np.isinf(joint.position_lower_limits()))
        np.testing.assert_array_equal(joint.revolute_axis(), [0.0, 0.0, 1.0])
    # The arm: three limited, damped revolute joints; tool0 rides on the wrist.
    for name in ARM_JOINTS:
        joint = plant.GetJointByName(name)
        assert joint.type_name() == "revolute"
        assert np.all(np.isfinite(joint.position_lower_limits()))
        assert 0.005 <= joint.default_damping() <= 0.02
    wrist = plant.GetBodyByName("wrist")
    assert plant.GetBodyByName("tool0") in plant.GetBodiesWeldedTo(wrist)
    assert plant.num_positions() == 7 + len(ROTOR_LINKS) + len(ARM_JOINTS)


def test_drake_cannot_use_the_rotors_collision_meshes(tmp_path):
    """Why a loader leaves the rotors' Collada collisions out: Drake's proximity
    geometry reads .obj (and .vtk, .gltf) meshes only."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder
    path = hexa.expand(tmp_path)
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), DiagramBuilder())
    with pytest.raises(RuntimeError, match=r"\.dae"):
        Parser(plant).AddModels(str(path))


@pytest.mark.parametrize("args", VARIANTS, ids=["defaults", "short_arms", "long_arm"])
def test_joint_1_axis_passes_through_the_lumped_com(tmp_path, args):
    plant, context, _ = hexa.hexarotor_plant(tmp_path, **args)
    base = plant.GetBodyByName(BASE)
    for rotor in ROTOR_LINKS:  # the rotors' angles do not move the COM (on their axes)
        plant.GetJointByName(f"{rotor}_joint").set_angle(context, 0.0)
    inertia = plant.CalcSpatialInertia(context, base.body_frame(),
                                       [b.index() for b in rigid_bodies(plant)])
    com = np.asarray(inertia.get_com())
    shoulder = plant.GetJointByName("shoulder")
    X_BF = shoulder.frame_on_parent().CalcPose(context, base.body_frame())
    axis = X_BF.rotation() @ shoulder.revolute_axis()
    np.testing.assert_allclose(axis, Z1, atol=DIRECTION_TOLERANCE)
    distance = np.linalg.norm(np.cross(com - X_BF.translation(), axis))
    assert distance < AXIS_TOLERANCE, distance
    # base_link's origin is not the COM (2.2 cm off with the defaults)...
    assert np.linalg.norm(com) > 0.015
    # ...and the shoulder sits shoulder_offset along the axis from it.
    offset = args.get("shoulder_offset", hexa.DEFAULTS["shoulder_offset"])
    assert (X_BF.translation() - com) @ axis == pytest.approx(offset, abs=1e-15)


@pytest.mark.parametrize("args", VARIANTS[:2], ids=["defaults", "short_arms"])
def test_the_rotor_axes_lie_in_span_z1_z1_perp_tilted_alternately(tmp_path, args):
    plant, context, _ = hexa.hexarotor_plant(tmp_path, **args)
    base = plant.GetBodyByName(BASE)
    normal = np.cross(Z1, Z1_PERP)
    tilt = math.radians(args.get("rotor_tilt_deg", hexa.DEFAULTS["rotor_tilt_deg"]))
    radius = args.get("arm_length", hexa.DEFAULTS["arm_length"])
    for k, rotor in enumerate(ROTOR_LINKS):
        joint = plant.GetJointByName(f"{rotor}_joint")
        X_BF = joint.frame_on_parent().CalcPose(context, base.body_frame())
        axis = X_BF.rotation() @ joint.revolute_axis()
        assert abs(axis @ normal) < DIRECTION_TOLERANCE
        # (0, -+sin(tilt), cos(tilt)), rotor 0 on +x at arm_length, 60 degree steps.
        sign = (-1.0) ** k
        np.testing.assert_allclose(axis, [0.0, -sign * math.sin(tilt), math.cos(tilt)],
                                   atol=DIRECTION_TOLERANCE)
        angle = k * math.pi / 3
        np.testing.assert_allclose(X_BF.translation()[:2],
                                   radius * np.array([math.cos(angle), math.sin(angle)]),
                                   atol=1e-15)


def test_the_masses_and_inertias_are_physical(tmp_path):
    plant, context, _ = hexa.hexarotor_plant(tmp_path)
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        inertia = body.default_spatial_inertia()
        # Drake's check includes the principal moments' triangle inequality.
        assert inertia.IsPhysicallyValid(), body.name()
        if body.default_mass() > 0:
            moments = np.linalg.eigvalsh(
                inertia.Shift(inertia.get_com()).CalcRotationalInertia().CopyToFullMatrix3())
            assert moments.min() > 0 and 2 * moments.max() <= moments.sum(), body.name()
    platform = sum(b.default_mass() for b in rigid_bodies(plant))
    arm = sum(plant.GetBodyByName(n).default_mass()
              for n in ("upper_arm", "forearm", "wrist", "gripper", "tool0"))
    assert 1.8 < platform < 2.1 and 0.25 < arm < 0.35, (platform, arm)
    assert all(plant.GetBodyByName(r).default_mass() == 0.005 for r in ROTOR_LINKS)
    plate = plant.GetBodyByName("mounting_plate").default_mass()
    assert 0.2 <= plate <= 0.3
    assert plant.GetBodyByName("base_link_inertia").default_mass() > 0.5 * platform


def _mesh_files(path: Path):
    """(role, link, filename) of every mesh of the expanded URDF."""
    for link in ElementTree.parse(path).getroot().iter("link"):
        for role in ("visual", "collision"):
            for element in link.findall(role):
                for mesh in element.iter("mesh"):
                    yield role, link.get("name"), Path(mesh.get("filename"))


def test_the_meshes_are_the_package_s_small_files(tmp_path):
    path = hexa.expand(tmp_path)
    meshes = list(_mesh_files(path))
    assert {role for role, _, _ in meshes} == {"visual", "collision"}
    for role, link, file in meshes:
        assert file.parent == FOLDER / "meshes" and file.is_file(), file
        assert file.stat().st_size < 4096, file
        assert file.suffix == (".dae" if role == "collision" else ".obj"), (link, file)
        assert role == "visual" or link in ROTOR_LINKS
    # The other links' collisions are primitives.
    root = ElementTree.parse(path).getroot()
    for link in root.iter("link"):
        for collision in link.findall("collision"):
            shape = collision.find("geometry")[0].tag
            assert (shape == "mesh") == (link.get("name") in ROTOR_LINKS), link.get("name")
    # Drake reads every OBJ: the central body's hull is its 0.2 x 0.2 x 0.07 m box.
    hull = Mesh(str(FOLDER / "meshes" / "central_body.obj")).GetConvexHull()
    vertices = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
    np.testing.assert_allclose(vertices.max(axis=0) - vertices.min(axis=0),
                               [0.2, 0.2, 0.07], rtol=1e-12)
    for obj in (FOLDER / "meshes").glob("*.obj"):
        assert Mesh(str(obj)).GetConvexHull().num_vertices() >= 8, obj


def test_the_collada_box_is_consistent():
    ns = {"c": "http://www.collada.org/2005/11/COLLADASchema"}
    root = ElementTree.parse(FOLDER / "meshes" / "propeller_collision.dae").getroot()
    assert root.tag.endswith("COLLADA") and root.get("version") == "1.4.1"
    array = root.find(".//c:float_array", ns)
    values = np.array(array.text.split(), dtype=float).reshape(-1, 3)
    assert int(array.get("count")) == values.size
    np.testing.assert_allclose(values.max(axis=0) - values.min(axis=0), [0.2, 0.2, 0.004])
    triangles = root.find(".//c:triangles", ns)
    indices = np.array(triangles.find("c:p", ns).text.split(), dtype=int)
    assert indices.size == 3 * int(triangles.get("count")) and indices.max() < len(values)
    # Every face outward: the signed volume of the closed box is positive.
    corners = values[indices.reshape(-1, 3)]
    volume = np.einsum("ij,ij->i", corners[:, 0],
                       np.cross(corners[:, 1], corners[:, 2])).sum() / 6
    assert volume == pytest.approx(0.2 * 0.2 * 0.004)


def test_the_xacro_is_written_the_way_robot_descriptions_are():
    text = (FOLDER / "urdf" / "hexarotor_arm.urdf.xacro").read_text()
    macros = (FOLDER / "urdf" / "macros.xacro").read_text()
    assert '<xacro:macro name="rotor"' in macros and "$(find drake_aerial_hexarotor_arm)" in (
        text + macros)
    for name, value in hexa.DEFAULTS.items():
        assert f'<xacro:arg name="{name}" default="{value:g}"/>' in text, name
    package = ElementTree.parse(FOLDER / "package.xml").getroot()
    assert package.findtext("name") == hexa.PACKAGE
    readme = (FOLDER / "README.md").read_text()
    for word in ("base_link", "base_link_inertia", "imu_link", "mounting_plate", "tool0",
                 "rotor_0", ".dae"):
        assert word in readme, word


def test_pyproject_ships_every_file_of_the_folder():
    root = FOLDER.parents[1]  # the package folder, drake_aerial/
    config = tomllib.loads((root.parent / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["drake_aerial"]
    shipped = {path for pattern in patterns for path in root.glob(pattern)}  # setuptools'
    files = [path for path in FOLDER.rglob("*") if path.is_file()]
    assert len(files) >= 10
    for file in files:
        assert file in shipped, file
