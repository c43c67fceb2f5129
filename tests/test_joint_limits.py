"""Joint-limit-aware references: the 2 pi branch of each limited joint's reference
inside its limits (joint 1 through the branch of r1a, joints 2..n by offsets of their
references), the same in the readable inverse and the compiled one, continuous joints
unchanged, the plan's margin columns and summary, and the shipped `inspector` platform
planned inside its limits with its end effector on the flat output."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.common.eigen_geometry import Quaternion
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_aerial.experiments.plan_outputs import scenario_plan, summary_lines
from drake_aerial.model.plant import MODELS_DIR, add_package
from drake_aerial.planning.branches import Branches, limit_turn, reference_branches
from drake_aerial.planning.flatness import flat_output_to_y2, initial_branches
from drake_aerial.planning.trajectories import evaluate_flat_output
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.systems.flatness_inverse import FlatnessInverse, y2_derivatives

from helpers import PACKAGE_GAINS

URDF = (MODELS_DIR / "paper_arm.urdf").read_text()
JOINT1_AXIS = '<axis xyz="0 -1 0"/>\n  </joint>\n\n  <link name="link2">'
TWO_PI = 2.0 * math.pi


def _limited_paper(tmp_path, lower, upper, extra=""):
    """`paper_urdf` with joint 1 limited to [lower, upper]. A gain given (the
    ControllerConfig default; a plan does not read it) keeps the scenario's own screw and
    start, the paper's, not the robot's defaults."""
    text = URDF.replace('<joint name="joint1" type="continuous">',
                        '<joint name="joint1" type="revolute">')
    assert text.count(JOINT1_AXIS) == 1
    text = text.replace(JOINT1_AXIS, JOINT1_AXIS.replace(
        "/>", f'/>\n    <limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/>', 1))
    (tmp_path / "arm.urdf").write_text(text)
    (tmp_path / "s.yaml").write_text(
        "s: {model_file: {file: arm.urdf, base_body: base, end_effector_frame: "
        f"end_effector}}, duration: 3.0, {PACKAGE_GAINS}{extra}}}\n")
    return load_scenario(filename=str(tmp_path / "s.yaml"), scenario_name="s")


@pytest.mark.parametrize("value, lower, upper, near, turns", [
    (-5.9, -1.2, 1.2, -0.5, 1),        # the one branch inside
    (0.3, -1.2, 1.2, 9.0, 0),           # already inside
    (0.3, -10.0, 10.0, 6.0, 1),         # several inside: nearest the initial angle
    (0.3, -10.0, 10.0, 60.0, 1),        # ... within the limits
    (3.0, -0.5, 0.5, 0.0, 0),           # none inside: the least excess (2.5 vs 2.78)
    (3.5, -0.5, 0.5, 0.0, -1),          # (3.0 vs 2.28)
    (7.0, -math.inf, 0.0, 0.0, -2),     # one-sided
    (7.0, -math.inf, math.inf, 0.0, 0),  # continuous
])
def test_limit_turn(value, lower, upper, near, turns):
    assert limit_turn(value, lower, upper, near) == TWO_PI * turns


def test_continuous_joints_keep_the_initial_branches():
    scenario = load_scenario(scenario_name="paper_urdf")
    expected = initial_branches(resolve(scenario).parameters, scenario.initial_rotation(),
                                scenario.initial_joints)
    branches = reference_branches(resolve(scenario).parameters, scenario.initial_rotation(),
                                  scenario.initial_joints, [(-math.inf, math.inf)] * 2,
                                  lambda: pytest.fail("evaluated without limits"))
    assert branches == Branches(*expected) and branches.rest_offsets == ()


def test_a_limited_joint_1_plans_on_the_branch_inside(tmp_path):
    """`paper`'s r1 runs in [-6.49, -5.51]; limited to [-1.2, 1.2] it runs 2 pi higher,
    the same configurations: every other column equal but for the round-off of r1 + 2 pi
    in the plant's kinematics."""
    scenario = load_scenario(scenario_name="paper_urdf")
    scenario.duration = 3.0
    free = scenario_plan(scenario)
    limited = scenario_plan(_limited_paper(tmp_path, -1.2, 1.2))
    assert free.column("r_1").max() < -5.0
    np.testing.assert_allclose(limited.column("r_1"), free.column("r_1") + TWO_PI,
                               rtol=0, atol=1e-12)
    for name in free.columns:
        if name != "r_1":
            np.testing.assert_allclose(limited.column(name), free.column(name), rtol=1e-9,
                                       atol=1e-12, err_msg=name)
    margin = limited.column("margin_limit_r1")
    np.testing.assert_allclose(margin, np.minimum(limited.column("r_1") + 1.2,
                                                  1.2 - limited.column("r_1")))
    assert margin.min() > 0 and "margin_limit_r1" not in free.columns
    assert limited.columns[-2:] == ["margin_limit_r1", "margin_limit_r2"]


def test_the_summary_reports_a_limit_crossing(tmp_path):
    plan = scenario_plan(_limited_paper(tmp_path, -0.1, 1.2))
    r1, t = plan.column("r_1"), plan.column("t")
    first = t[np.flatnonzero(r1 < -0.1)[0]]
    lines = [line for line in summary_lines(plan) if line.startswith("  r_1 ")]
    assert lines == [f"  r_1 leaves its limits at t = {first:.3f} s, by up to "
                     f"{-0.1 - r1.min():.4g} rad at t = {t[np.argmin(r1)]:.3f} s"]
    assert any(line.startswith("  min margin_limit_r2") for line in summary_lines(plan))


def test_a_limited_joint_2_reference_is_moved_into_its_limits(tmp_path):
    """Joint 2's reference given 2 pi above its limits [-1.5, 1.5]."""
    scenario = _limited_paper(tmp_path, -1.2, 1.2,
                              f", joint_references: [{{value: {0.2 + TWO_PI!r}}}]")
    plan = scenario_plan(scenario)
    np.testing.assert_allclose(plan.column("r_2"), 0.2, atol=1e-12)
    assert plan.column("margin_limit_r2").min() == pytest.approx(1.3)


def test_the_compiled_inverse_applies_the_offsets_as_the_readable_one(tmp_path):
    scenario = load_scenario(scenario_name="three_joint")
    parameters = resolve(scenario).parameters
    pose, references = resolve(scenario).flat_output
    flat = evaluate_flat_output(pose, references, 0.7)
    offsets = (TWO_PI, -2.0 * TWO_PI)
    inverse = FlatnessInverse(parameters=parameters, initial_r1a=0.3, initial_phi=0.1,
                              rest_offsets=offsets)
    context = inverse.CreateDefaultContext()
    inverse.GetInputPort("y1_derivatives").FixValue(context, np.concatenate([
        flat.R_t.derivatives().ravel(), flat.p_t.derivatives().ravel(),
        flat.r_rest.derivatives().ravel()]))
    y2 = flat_output_to_y2(parameters, flat, r1a_branch=0.3, rest_offsets=offsets)
    np.testing.assert_allclose(inverse.GetOutputPort("y2_derivatives").Eval(context),
                               y2_derivatives(y2), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(y2.r_rest.value, flat.r_rest.value + offsets, atol=1e-15)
    np.testing.assert_array_equal(y2.r_rest.c[1:], flat.r_rest.c[1:])


def _end_effector_poses(scenario, plan):
    """The gripper frame's pose by MultibodyPlant forward kinematics on the model file,
    at every row of the plan."""
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    add_package(parser)
    parser.AddModels(resolve(scenario).model.loaded.path)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    names = resolve(scenario).names
    base = plant.GetBodyByName(names.base_body)
    joints = [plant.GetJointByName(name) for name in names.joints]
    frame = plant.GetFrameByName(names.end_effector_frame)
    poses = []
    for row in range(plan.data.shape[0]):
        def column(name, row=row):
            return plan.column(name)[row]
        q = Quaternion(*(column(f"q_WB_{c}") for c in "wxyz"))
        plant.SetFreeBodyPose(context, base, RigidTransform(
            RotationMatrix(q), [column(f"p_WB_{c}") for c in "xyz"]))
        for j, joint in enumerate(joints):
            joint.set_angle(context, column(f"r_{j + 1}"))
        poses.append(frame.CalcPoseInWorld(context))
    return poses


def test_the_inspector_plan_is_inside_its_limits_with_its_end_effector_on_the_task():
    scenario = load_scenario(scenario_name="inspector")
    plan = scenario_plan(scenario)
    limits = resolve(scenario).joint_limits
    assert len(limits) == resolve(scenario).parameters.n == 3
    for j, limit in enumerate(limits):
        assert math.isfinite(limit.lower) and math.isfinite(limit.upper)
        r = plan.column(f"r_{j + 1}")
        assert limit.lower < r.min() and r.max() < limit.upper, limit
        assert plan.column(f"margin_limit_r{j + 1}").min() > 0.5
    pose, references = resolve(scenario).flat_output
    worst = 0.0
    for t, X in zip(plan.column("t"), _end_effector_poses(scenario, plan)):
        flat = evaluate_flat_output(pose, references, float(t))
        worst = max(worst, float(np.max(np.abs(X.translation() - flat.p_t.value))),
                    float(np.max(np.abs(X.rotation().matrix() - flat.R_t.value))))
    assert worst < 1e-9
