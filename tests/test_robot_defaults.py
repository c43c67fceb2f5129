"""A robot's own defaults: the default screw (planning.default_trajectory), the start on
the reference (planning.start) and the flat-platform line of a plan
(planning.flat_platform), against MultibodyPlant's kinematics and the plan itself."""

import math
import re

import numpy as np
import pytest

from drake_aerial.experiments.plan_outputs import scenario_plan
from drake_aerial.math.jet import rotation_about_axis
from drake_aerial.math.so3 import exp_so3, log_so3
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.model.plant import StateLayout, end_effector_pose, make_plant
from drake_aerial.model.rotors import tilted_rotors
from drake_aerial.planning.branches import Branches, reference_branches
from drake_aerial.planning.default_trajectory import (
    JOINT_MARGIN, arm_length, candidate_axes, default_trajectory, joint_reference_values,
    least_tilt_margin, nearest_phase, period_check, sized_screw, tilted_axis)
from drake_aerial.planning.default_trajectory import end_effector_pose as forward_pose
from drake_aerial.planning.flat_platform import flat_platform_plan_line
from drake_aerial.planning.flatness import initial_branches
from drake_aerial.planning.plan import compute_plan
from drake_aerial.planning.start import start_on_reference
from drake_aerial.planning.trajectories import (
    JointReference, ScrewTrajectory, evaluate_flat_output)
from drake_aerial.scenario import load_scenario
from drake_aerial.validation import BadInputError
from helpers import random_rotation
from own_robots import PAPER_START, wrist_arm

#: Two poses equal to round-off: lengths of order 1 m, a few dozen operations.
POSE_TOLERANCE = 1e-9


def plant_end_effector(parameters, R_WB, p_WB, r):
    """The end effector's pose from MultibodyPlant's kinematics."""
    plant = make_plant(parameters)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, StateLayout.make_q(R_WB, p_WB, r))
    X = end_effector_pose(plant, context)
    return X.rotation().matrix(), X.translation()


def angle_between(R, S) -> float:
    return float(np.linalg.norm(log_so3(R.T @ S)))


def random_robot(seed: int, n: int):
    """A wrist arm, its start (a random base position and yaw, the base within 0.2 rad of
    level on odd seeds, level on even ones; joints inside random limits but for the
    last, which starts outside) and its limits."""
    rng = np.random.default_rng(seed)
    parameters = wrist_arm(rng, n)
    r = rng.uniform(-0.6, 0.6, n)
    limits = [(-2.0, 2.0)] + [(x - 1.2, x + 1.0) for x in r[1:]]
    limits[-1] = (r[-1] + 0.3, r[-1] + 1.0)
    yaw = rotation_about_axis(np.array([0.0, 0.0, 1.0]), rng.uniform(-np.pi, np.pi))
    tilt = rng.normal(size=3)
    tilt *= rng.uniform(0.0, 0.2) / np.linalg.norm(tilt)
    R_WB = yaw @ exp_so3(tilt) if seed % 2 else np.eye(3)
    return parameters, (R_WB, rng.normal(size=3)), r, limits


def test_nearest_phase_is_the_nearest_rotation_about_the_axis():
    rng = np.random.default_rng(0)
    axis = ScrewTrajectory().attitude_axis
    a = np.asarray(axis) / np.linalg.norm(axis)
    for _ in range(5):
        R = random_rotation(rng)
        phase = nearest_phase(R, axis)
        grid = np.linspace(-math.pi, math.pi, 4001)
        # The angle between two rotations grows as tr(R^T S) falls.
        traces = [np.trace(rotation_about_axis(a, t).T @ R) for t in grid]
        best = grid[int(np.argmax(traces))]
        # The grid's step bounds how far its best is from the closed form.
        assert abs(math.remainder(phase - best, 2 * math.pi)) <= grid[1] - grid[0]


def test_the_paper_model_gets_the_papers_screw_started_at_its_end_effector():
    p, (R_WB, p_WB, r) = paper_parameters(), PAPER_START
    screw, references = default_trajectory(p, (R_WB, p_WB), r)
    paper = ScrewTrajectory()
    # The paper's rates and axis; its circle and climb scaled to the arm's reach.
    reach = arm_length(p, r)
    assert 0.3 < reach < 0.4
    for name in ("angular_rate", "handedness", "attitude_rate"):
        assert getattr(screw, name) == pytest.approx(getattr(paper, name), rel=1e-15)
    for name in ("radius", "climb_rate"):
        assert getattr(screw, name) == pytest.approx(getattr(paper, name) * reach
                                                     / paper.radius, rel=1e-15)
    np.testing.assert_allclose(screw.attitude_axis, np.divide(
        paper.attitude_axis, np.linalg.norm(paper.attitude_axis)), rtol=1e-15)
    # What differs: the screw starts at the end effector's start pose (the paper's starts
    # 1.4 m and half a turn away), and joint 2 holds its start (0.5, the paper's 0.2).
    R_E, p_E = plant_end_effector(p, R_WB, p_WB, r)
    R_t, p_t = screw.pose(0.0, 0)
    np.testing.assert_allclose(p_t.value, p_E, atol=POSE_TOLERANCE)
    assert angle_between(R_t.value, R_E) < POSE_TOLERANCE
    assert screw.attitude_phase == 0.0 and paper.attitude_phase == math.pi
    # The paper's axis keeps Lemma 1's tilt margin at 2 sin^2(26.57 deg) = 0.4.
    assert least_tilt_margin(p, screw.attitude_axis, r[1:]) == pytest.approx(0.4, rel=1e-12)
    assert np.linalg.norm(paper.pose(0.0, 0)[1].value - p_E) > 1.0
    assert [j.value for j in references] == [0.5]


@pytest.mark.parametrize("seed, n", [(11, 3), (12, 4), (13, 5)])
def test_the_plan_of_the_default_stays_inside_the_limits(seed, n):
    parameters, start, r, limits = random_robot(seed, n)
    screw, references = default_trajectory(parameters, start, r, limits)
    # Joints 2..n hold their starts, but for the last, outside: the middle of its limits.
    assert [j.value for j in references[:-1]] == pytest.approx(r[1:-1].tolist(), abs=0)
    assert references[-1].value == pytest.approx(0.5 * sum(limits[-1]), rel=1e-15)
    _, p_E = plant_end_effector(parameters, start[0], start[1], r)
    np.testing.assert_allclose(screw.pose(0.0, 0)[1].value, p_E, atol=POSE_TOLERANCE)
    branches = reference_branches(parameters, start[0], r, limits,
                                  lambda: evaluate_flat_output(screw, references, 0.0))
    plan = compute_plan(parameters, screw, references, duration=10.0, time_step=0.05,
                        initial_branches=branches, joint_limits=limits)
    assert np.all(np.isfinite(plan.data))
    margins = plan.block("margin_limit_r")
    assert margins.shape[1] == n and margins.min() >= 0.0
    # PlanLimits' default margins from the singularities.
    assert plan.column("margin_tilt").min() >= 0.1 and plan.column("margin_force").min() >= 0.1
    lower, upper = np.array(limits).T
    joints = plan.block("r_")
    assert np.all((joints >= lower) & (joints <= upper))


def _one_period(parameters, screw, references, start, r, limits=()):
    branches = reference_branches(parameters, start[0], r, limits,
                                  lambda: evaluate_flat_output(screw, references, 0.0))
    return compute_plan(parameters, screw, references, initial_branches=branches,
                        duration=2 * math.pi / screw.angular_rate, time_step=0.01,
                        joint_limits=limits)


@pytest.mark.parametrize("seed, n", [(15, 3), (16, 4)])
def test_the_least_tilt_margin_over_a_turn_is_the_plans(seed, n):
    parameters, start, r, _ = random_robot(seed, n)
    references = [JointReference(value=v) for v in joint_reference_values(r)]
    R_WE, _ = forward_pose(parameters, start[0], start[1], r)
    axis = tilted_axis(1.0, 1.0)
    screw = sized_screw(parameters, start, r, axis, nearest_phase(R_WE, axis))
    plan = _one_period(parameters, screw, references, start, r)
    # The samples miss the least margin by at most its curvature over half a step.
    assert plan.column("margin_tilt").min() == pytest.approx(
        least_tilt_margin(parameters, axis, r[1:]), abs=(0.005 * screw.angular_rate) ** 2)


def test_a_tight_joint_1_takes_another_axis():
    parameters, start, r, _ = random_robot(14, 4)
    rest = joint_reference_values(r)
    references = [JointReference(value=v) for v in rest]
    R_WE, _ = forward_pose(parameters, start[0], start[1], r)
    first_axis, first_phase = candidate_axes(parameters, R_WE, rest)[0]
    first = sized_screw(parameters, start, r, first_axis, first_phase)
    r1 = _one_period(parameters, first, references, start, r).column("r_1")
    low, high = r1.min(), r1.max()
    limits = [(low + 0.3 * (high - low), high + 1.0)] + [(-math.inf, math.inf)] * 3
    assert period_check(parameters, first, references, start, r, limits).startswith("joint 1")
    screw, _ = default_trajectory(parameters, start, r, limits)
    assert screw.attitude_axis != first.attitude_axis
    assert period_check(parameters, screw, references, start, r, limits) is None
    assert _one_period(parameters, screw, references, start, r, limits).block(
        "margin_limit_r").min() >= 0.0
    with pytest.raises(BadInputError, match="no default screw .*joint 1"):
        default_trajectory(parameters, start, r, [(high + 1.0, high + 1.05)] + limits[1:])


def test_joint_references_inside_their_limits():
    assert joint_reference_values([0.0, 0.3, 2.0, -0.95, 5.0],
                                  [(-3, 3), (0, 1), (-1, 1), (-1, 1), (-math.inf, 4.0)]) \
        == [0.3, 0.0, 0.0, 4.0 - JOINT_MARGIN]


def test_bad_input():
    p, (R_WB, p_WB, _) = paper_parameters(), PAPER_START
    with pytest.raises(BadInputError, match="initial_joints"):
        default_trajectory(p, (R_WB, p_WB), [0.1])
    with pytest.raises(BadInputError, match="joint_limits has 1"):
        default_trajectory(p, (R_WB, p_WB), [0.1, 0.2], [(-1, 1)])


@pytest.mark.parametrize("seed, n", [(21, 2), (22, 5)])
def test_the_start_on_the_reference_puts_the_end_effector_on_it(seed, n):
    parameters, start, r, limits = random_robot(seed, n)
    screw, references = default_trajectory(parameters, start, r, limits)
    flat = lambda: evaluate_flat_output(screw, references, 0.0)  # noqa: E731
    for branches in (initial_branches(parameters, start[0], r),
                     reference_branches(parameters, start[0], r, limits, flat)):
        R_WB, p_WB, joints = start_on_reference(parameters, screw, references, branches)
        R_E, p_E = plant_end_effector(parameters, R_WB, p_WB, joints)
        R_t, p_t = screw.pose(0.0, 0)
        np.testing.assert_allclose(p_E, p_t.value, atol=POSE_TOLERANCE)
        assert angle_between(R_E, R_t.value) < POSE_TOLERANCE
        np.testing.assert_allclose(joints[1:], [j.value for j in references], atol=0)
        # The plan's first row is the same configuration.
        plan = compute_plan(parameters, screw, references, duration=0.01, time_step=0.01,
                            initial_branches=branches)
        np.testing.assert_allclose(plan.block("r_")[0], joints, atol=1e-12)
        np.testing.assert_allclose(plan.block("p_WB_")[0], p_WB, atol=1e-12)


def test_the_start_on_the_papers_reference():
    scenario = load_scenario(scenario_name="paper")
    p, (R0, _, r0) = paper_parameters(), PAPER_START
    branches = Branches(*initial_branches(p, R0, r0))
    R_WB, p_WB, r = start_on_reference(p, scenario.trajectory, scenario.joint_references,
                                       branches)
    R_E, p_E = plant_end_effector(p, R_WB, p_WB, r)
    R_t, p_t = scenario.trajectory.pose(0.0, 0)
    np.testing.assert_allclose(p_E, p_t.value, atol=POSE_TOLERANCE)
    assert angle_between(R_E, R_t.value) < POSE_TOLERANCE


def test_the_paper_plan_on_a_flat_platform():
    scenario = load_scenario(scenario_name="paper")
    plan = scenario_plan(scenario)
    p = paper_parameters()
    flat = tilted_rotors(6, radius=0.3, tilt=0.0, thrust_max=10.0)
    line = flat_platform_plan_line(plan, flat, p.z1, p.z1_perp)
    F0_z1, t = plan.column("F0_z1"), plan.column("t")
    peak = int(np.argmax(np.abs(F0_z1)))
    assert "\n" not in line
    numbers = re.search(r"F0_z1 = (\S+) N at t = (\S+) s", line)
    assert float(numbers.group(1)) == F0_z1[peak] and float(numbers.group(2)) == t[peak]
    assert float(re.search(r"largest \|F0_z1\| is (\S+) N", line).group(1)) == \
        np.abs(F0_z1).max()
    # The tilt is the one whose tangent is the plan's largest sideways-to-normal ratio.
    ratio = np.max(np.abs(F0_z1) / plan.column("F0_z1perp"))
    assert f"+-{math.degrees(math.atan(ratio)):.2f} deg" in line
    assert "no base force along z1 (sideways)" in line and line.endswith("gives rank 5")
    # A tilted platform, or a plan that needs no sideways force: nothing to say.
    tilted = tilted_rotors(6, radius=0.3, tilt=0.5, thrust_max=10.0)
    assert flat_platform_plan_line(plan, tilted, p.z1, p.z1_perp) is None
    plan.data[:, plan.columns.index("F0_z1")] = 0.0
    assert flat_platform_plan_line(plan, flat, p.z1, p.z1_perp) is None
