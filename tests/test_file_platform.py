"""A platform read from a model file's rotor links, end to end: the closed loop's rotor
mapping pushes the base as Drake's Propeller on the file's own rotor links does, with
the base frame off the COM and rotor joints welded in the run's plant."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import Propeller, PropellerInfo

import hexarotor_files as hexa
from drake_aerial.model.file_platform import in_plane
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.systems.rotors import rotor_frame
from drake_aerial.validation import BadInputError

ROTORS = "[" + ", ".join(hexa.ROTOR_LINKS) + "]"
MODEL = (f"model: !ModelFile {{file: {hexa.XACRO}, base_body: {hexa.BASE}, "
         "end_effector_frame: tool0}, initial_joints: [-0.5, 0.5, 0.0], "
         "controller: {k_r: [2.0], k_rdot: [0.1], ki_r: [0.0]}, duration: 0.1")
#: Poses composed of a few rotations and 0.3 m translations: 1e-13 leaves a wide margin
#: over their round-off (1e-16 per operation).
TOLERANCE = 1e-13


def _wrench_about_base(plant, context, forces) -> np.ndarray:
    """The total (torque, force) in the world about the base origin of a list of
    ExternallyAppliedSpatialForce."""
    base = plant.GetBodyByName(hexa.BASE)
    p_WBo = base.EvalPoseInWorld(context).translation()
    total = np.zeros(6)
    for force in forces:
        X_WB = plant.get_body(force.body_index).EvalPoseInWorld(context)
        p_WQ = X_WB @ force.p_BoBq_B
        F = force.F_Bq_W
        total[:3] += F.rotational() + np.cross(p_WQ - p_WBo, F.translational())
        total[3:] += F.translational()
    return total


def test_the_rotor_links_push_the_base_as_drakes_propeller_on_them(tmp_path):
    scenario = load_scenario(scenario_text="{" + MODEL + f", platform: {{rotor_links: "
                             f"{ROTORS}, rotor_defaults: {{time_constant: 0.0}}}}}}")
    resolved = resolve(scenario)
    assert resolved.p_BC is not None and np.linalg.norm(resolved.p_BC) > 0.02
    assert resolved.platform.count == 6 and resolved.scenario.platform.rotors == []
    closed_loop = build_diagram(scenario)
    context = closed_loop.diagram.CreateDefaultContext()
    plant = closed_loop.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    X_WB = RigidTransform(RollPitchYaw(0.3, -0.2, 0.7), [0.4, -0.1, 1.2])
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName(hexa.BASE), X_WB)
    mapping = closed_loop.actuation.mapping
    mapping_context = mapping.GetMyMutableContextFromRoot(context)
    for name, size in (("tau_r", 3), ("disturbance", 9)):
        mapping.GetInputPort(name).FixValue(mapping_context, np.zeros(size))
    # The reference: Drake's Propeller on the rotor links of the file as written.
    raw, raw_context = hexa.hexarotor_plant(tmp_path)[:2]
    raw.SetFreeBodyPose(raw_context, raw.GetBodyByName(hexa.BASE), X_WB)
    infos = [PropellerInfo(raw.GetBodyByName(link).index(), rotor_frame(
        np.zeros(3), raw.GetJointByName(f"{link}_joint").revolute_axis()), 1.0, 0.0)
        for link in hexa.ROTOR_LINKS]
    propeller = Propeller(infos)
    propeller_context = propeller.CreateDefaultContext()
    poses = raw.get_body_poses_output_port().Eval(raw_context)
    propeller.get_body_poses_input_port().FixValue(propeller_context, poses)
    for i in range(6):
        thrusts = np.zeros(6)
        thrusts[i] = 1.0
        mapping.GetInputPort("thrusts").FixValue(mapping_context, thrusts)
        ours = _wrench_about_base(plant, plant_context, mapping.GetOutputPort(
            "applied_spatial_force").Eval(mapping_context))
        propeller.get_command_input_port().FixValue(propeller_context, thrusts)
        theirs = _wrench_about_base(raw, raw_context, propeller.get_spatial_forces_output_port(
        ).Eval(propeller_context))
        np.testing.assert_allclose(ours[3:], theirs[3:], atol=TOLERANCE)
        # (The rotors' drag moments are the mapping's; the Propeller here has none.)
        drag = resolved.platform.rotors[i].moment_ratio * X_WB.rotation().matrix() @ np.asarray(
            resolved.platform.rotors[i].direction)
        np.testing.assert_allclose(ours[:3] - drag, theirs[:3], atol=TOLERANCE)


def test_thrust_axes_within_the_angle_tolerance_are_moved_into_the_plane():
    z1, z1_perp = np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    tilt = 4e-5  # a 4-decimal angle's error
    d = np.array([[np.sin(tilt), 0.6, 0.8]])
    moved = in_plane(d, z1, z1_perp, 1e-4)
    np.testing.assert_allclose(moved, [[0.0, 0.6, 0.8]], atol=1e-15)
    with pytest.raises(BadInputError, match=r"rotor_links\[0\].*out of span"):
        in_plane(np.array([[np.sin(2e-4), 0.6, 0.8]]), z1, z1_perp, 1e-4)


def test_rotor_links_need_a_model_file():
    with pytest.raises(BadInputError, match="rotor_links needs a model file"):
        load_scenario(scenario_text="{platform: {rotor_links: " + ROTORS + "}}")
