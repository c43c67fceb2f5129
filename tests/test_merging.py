"""model.merging: a URDF's run plant with each lumped group merged into one body is the
file's plant with its joints off the arm locked at 0. The file here has what the random
files of tests/real_files.py do not: joint 1 hung from a plate welded to the base, a
camera welded to a link with a Drake <frame> on it and a massless tool link welded to the
camera as the end-effector frame, and a link with only a massless body welded to it
(left as it is)."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

from drake_aerial.model.model_file import ModelFile, load_model_file

#: Relative to each quantity's largest entry: the merged inertials and poses are the
#: composites and compositions of the welded chain written to 17 digits, so the two
#: plants differ by the round-off of a few shifts and products (measured: up to 1e-15).
TOLERANCE = 1e-12


def _inertial(mass, com, moments, products=(0.0, 0.0, 0.0)):
    ixy, ixz, iyz = products
    return (f'<inertial><origin xyz="{com}" rpy="0.1 -0.2 0.3"/><mass value="{mass}"/>'
            f'<inertia ixx="{moments[0]}" ixy="{ixy}" ixz="{ixz}" iyy="{moments[1]}" '
            f'iyz="{iyz}" izz="{moments[2]}"/></inertial>')


def _link(name, inertial="", visual=True):
    shape = ('<visual><origin xyz="0.01 0 0.02" rpy="0 1.5708 0"/><geometry><box '
             'size="0.02 0.03 0.04"/></geometry></visual>') if visual else ""
    return f'<link name="{name}">{inertial}{shape}</link>'


def _joint(name, kind, parent, child, xyz, rpy, axis="0 0 1"):
    extra = f'<axis xyz="{axis}"/>' if kind != "fixed" else ""
    if kind == "revolute":
        extra += '<limit lower="-2" upper="2" effort="5" velocity="5"/>'
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child '
            f'link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>{extra}</joint>')


URDF = "\n".join([
    '<?xml version="1.0"?>', '<robot name="merge">',
    _link("base", _inertial(1.2, "0.01 0.02 0.03", (0.02, 0.03, 0.04), (1e-3, -2e-3, 5e-4))),
    _link("plate", _inertial(0.3, "0.02 0 -0.01", (1e-3, 2e-3, 2.5e-3))),
    _joint("plate_weld", "fixed", "base", "plate", "0.03 -0.01 -0.08", "1.5708 0 -3.1416"),
    _link("rotor", _inertial(0.02, "0 0 0", (1e-5, 1e-5, 2e-5))),
    _joint("rotor_spin", "continuous", "base", "rotor", "0.2 0.1 0.05", "0 0 0.7854"),
    _link("link1", _inertial(0.2, "0.06 0 0", (1e-4, 4e-4, 4e-4))),
    _joint("joint1", "revolute", "plate", "link1", "0.01 0.02 0.03", "-1.5708 0 0"),
    _link("link2", _inertial(0.15, "0.05 0.01 0", (1e-4, 3e-4, 3e-4))),
    _joint("joint2", "revolute", "link1", "link2", "0.14 0 0", "0 0 1.5708", "0 1 0"),
    _link("marker", visual=False),   # massless: link2's group is left as parsed
    _joint("marker_weld", "fixed", "link2", "marker", "0.02 0 0", "0 0 0"),
    _link("link3", _inertial(0.1, "0.04 0 0.01", (5e-5, 2e-4, 2e-4))),
    _joint("joint3", "revolute", "link2", "link3", "0.12 0 0", "1.5708 0 0"),
    _link("camera", _inertial(0.05, "0.01 0.01 0", (1e-5, 1e-5, 1e-5))),
    _joint("camera_weld", "fixed", "link3", "camera", "0.1 0 0.02", "0 -1.5708 0"),
    '<frame name="lens" link="camera" xyz="0 0.01 0.02" rpy="0.3 0 0"/>',
    _link("tool", visual=False),
    _joint("tool_weld", "fixed", "camera", "tool", "0 0 0.05", "0 0 1.5708"),
    "</robot>", ""])


def _close(actual, expected, what):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = float(np.max(np.abs(expected))) or 1.0
    error = float(np.max(np.abs(actual - expected)))
    assert error <= TOLERANCE * scale, f"{what}: off by {error:.3g} (scale {scale:.3g})"


def test_the_merged_plant_is_the_files_with_the_welds(tmp_path):
    path = tmp_path / "merge.urdf"
    path.write_text(URDF)
    loaded = load_model_file(ModelFile(file=str(path), base_body="base",
                                       end_effector_frame="tool", z1_perp=[1.0, 0.0, 0.0]))
    assert loaded.welded_joints == ("rotor_spin",)
    assert {(lump.body, lump.into) for lump in loaded.lumped} == {
        ("plate", "base"), ("rotor", "base"), ("camera", "link3")}
    run = MultibodyPlant(0.0)
    loaded.add_to(run)
    run.Finalize()
    # The world, base, link1..3, and link2's massless marker (its group has no mass).
    assert sorted(run.get_body(BodyIndex(i)).name() for i in range(run.num_bodies())) == [
        "base", "link1", "link2", "link3", "marker", "world"]
    published = MultibodyPlant(0.0)
    Parser(published).AddModels(str(path))
    published.Finalize()
    base = published.GetBodyByName("base")
    joints = [published.GetJointByName(f"joint{i}") for i in (1, 2, 3)]
    arm = (list(range(base.floating_velocities_start_in_v(),
                      base.floating_velocities_start_in_v() + 6))
           + [joint.velocity_start() for joint in joints])
    rng = np.random.default_rng(0)
    for _ in range(4):
        wxyz = rng.normal(size=4)
        wxyz /= np.linalg.norm(wxyz)
        p_WB, r = rng.uniform(-0.1, 0.1, 3), rng.uniform(-math.pi, math.pi, 3)
        w, v, rdot = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        context, run_context = published.CreateDefaultContext(), run.CreateDefaultContext()
        X_WB = RigidTransform(Quaternion(wxyz), p_WB)
        published.SetFreeBodyPose(context, base, X_WB)
        published.SetFreeBodySpatialVelocity(context, base, SpatialVelocity(w, v))
        run.SetFreeBodyPose(run_context, run.GetBodyByName("base"), X_WB)
        run.SetFreeBodySpatialVelocity(run_context, run.GetBodyByName("base"),
                                       SpatialVelocity(w, v))
        for name, joint, angle, rate in zip(("joint1", "joint2", "joint3"), joints, r, rdot):
            joint.set_angle(context, angle)
            joint.set_angular_rate(context, rate)
            run.GetJointByName(name).set_angle(run_context, angle)
            run.GetJointByName(name).set_angular_rate(run_context, rate)
        _close(run.CalcMassMatrix(run_context),
               published.CalcMassMatrix(context)[np.ix_(arm, arm)], "mass matrix")
        _close(run.CalcBiasTerm(run_context), published.CalcBiasTerm(context)[arm], "bias")
        _close(run.CalcGravityGeneralizedForces(run_context),
               published.CalcGravityGeneralizedForces(context)[arm], "gravity")
        for frame in ("tool", "lens", "camera", "plate", "rotor", "marker"):
            X = published.GetFrameByName(frame).CalcPoseInWorld(context)
            X_run = run.GetFrameByName(frame).CalcPoseInWorld(run_context)
            _close(X_run.GetAsMatrix4(), X.GetAsMatrix4(), f"pose of {frame}")


def test_an_sdformat_file_keeps_its_bodies(tmp_path):
    """The same kind of group in SDFormat is lumped for the controller, not merged."""
    from drake_aerial.model import sdf
    from drake_aerial.model.parameters import three_joint_parameters
    plate = ('<link name="plate"><pose relative_to="base">0.02 0 -0.05 0 0 0</pose>'
             '<inertial><mass>0.3</mass><inertia><ixx>1e-3</ixx><iyy>1e-3</iyy><izz>1e-3'
             '</izz></inertia></inertial></link><joint name="plate_weld" type="fixed">'
             '<parent>base</parent><child>plate</child></joint>\n  </model>')
    path = tmp_path / "arm.sdf"
    path.write_text(sdf.to_sdf(three_joint_parameters()).replace("</model>", plate))
    loaded = load_model_file(ModelFile(file=str(path), base_body=sdf.BASE_BODY,
                                       end_effector_frame=sdf.END_EFFECTOR_FRAME))
    assert [tuple(lump) for lump in loaded.lumped] == [("plate", "base", 0.3)]
    run = MultibodyPlant(0.0)
    loaded.add_to(run)
    run.Finalize()
    assert run.HasBodyNamed("plate")


@pytest.mark.parametrize("name", ["inspector", "paper_urdf"])
def test_shipped_files_without_massive_welds_parse_as_prepared(name):
    """Nothing to merge: the run parses the file as prepared (its numbers unchanged)."""
    from drake_aerial.scenario import load_scenario, resolve
    loaded = resolve(load_scenario(scenario_name=name)).model.loaded
    assert loaded.lumped == () and all(
        text is None or "<frame " not in text for text in loaded._texts)
