"""Drake trajectories as the flat output: the Hermite builder, the pose and joint jets
checked against the parametric screw and finite differences, the continuity checks, the
scenario form, and the closed loop on a PiecewisePose against the screw's."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.yaml import yaml_load
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.trajectories import PiecewisePolynomial, PiecewisePose, PiecewiseQuaternionSlerp

from drake_aerial.planning.drake_trajectories import (
    ContinuityError, DrakeJointReference, DrakePoseTrajectory, PoseKnots,
    as_joint_references, hermite_spline, knot_continuity)
from drake_aerial.planning.trajectories import JointReference, ScrewTrajectory
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate
from drake_aerial.systems.trajectory_source import FlatOutputTrajectorySource

#: The screw sampled every 0.5 s with its derivatives 0..6 (a degree-13 Hermite): the
#: snap of a spline carries the rounding of its knot values amplified by about 1/h^4, so
#: wide knots with more derivatives beat dense degree-9 ones (docs/design.md §11).
SCREW_KNOT_SPACING = 0.5
SCREW_KNOT_ORDER = 6


def screw_as_piecewise_pose(screw: ScrewTrajectory, duration: float,
                            spacing: float = SCREW_KNOT_SPACING) -> PiecewisePose:
    """The screw's own samples and derivatives: a Hermite position, a slerp attitude (the
    screw turns about one axis at one rate, so the slerp through its samples is exact)."""
    times = np.arange(0.0, duration + spacing / 2, spacing)
    position = hermite_spline(times, [screw.pose(t, SCREW_KNOT_ORDER)[1].derivatives()
                                      for t in times])
    rotation = PiecewiseQuaternionSlerp(
        times.tolist(), [RotationMatrix(screw.pose(t, 0)[0].value) for t in times])
    return PiecewisePose(position, rotation)


def _leaves(tree, prefix=""):
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from _leaves(value, f"{prefix}{key}.")
        elif isinstance(value, float):
            yield f"{prefix}{key}", value


# ----- the Hermite builder --------------------------------------------------------------
def _evaluation_rounding(piece: PiecewisePolynomial, t: float, k: int) -> np.ndarray:
    """Per row, a bound on the rounding of the k-th derivative of a one-segment
    PiecewisePolynomial at t, from the conditioning of evaluating its monomial form there:
    with u = t - start and c_j the stored coefficients, each term c_j j!/(j-k)! u^(j-k)
    carries the rounding of c_j itself (the exact interpolant's coefficient rounded
    once), of the k products forming the derivative's coefficient, of the power and the
    product, and of the sum over at most degree + 1 terms: at most 2 degree + 3 roundings
    of unit roundoff eps / 2 each (k <= degree), relative to sum_j |term_j|. At the end
    of a short segment that sum grows like h^-k (the 4th derivative at the end of a
    0.365 s segment: about 2e-8 relative)."""
    u = t - piece.start_time()
    bounds = []
    for r in range(piece.rows()):
        c = np.asarray(piece.getPolynomial(0, r, 0).GetCoefficients(), float)
        j = np.arange(k, c.size)
        falling = np.array([math.factorial(m) // math.factorial(m - k) for m in j], float)
        terms = np.abs(c[k:] * falling * abs(u) ** (j - k))
        degree = c.size - 1
        bounds.append((2 * degree + 3) * np.finfo(float).eps / 2 * terms.sum())
    return np.array(bounds)


@pytest.mark.parametrize("count", [1, 3, 5])
def test_hermite_spline_takes_every_given_derivative_at_both_sides_of_each_knot(count):
    rng = np.random.default_rng(count)
    times = np.cumsum(rng.uniform(0.3, 1.5, size=5))
    derivatives = rng.normal(size=(5, count, 2))
    spline = hermite_spline(times, derivatives)
    assert spline.getSegmentPolynomialDegree(0, 0, 0) <= 2 * count - 1
    for i, t in enumerate(times):
        for side in {max(i - 1, 0), min(i, len(times) - 2)}:  # the segments meeting there
            piece = spline.slice(side, 1)
            for k in range(count):
                error = np.abs(piece.EvalDerivative(t, k).ravel() - derivatives[i, k])
                bound = _evaluation_rounding(piece, t, k)
                assert np.all(error <= bound), (i, side, k, error, bound)
    assert knot_continuity(spline, max_order=count - 1) == []
    if count < 5:  # the next order jumps (random data): C^(count-1) exactly
        assert {j for _, j in knot_continuity(spline, max_order=count)} == {count - 1}


# ----- the pose and joint jets ----------------------------------------------------------
def test_piecewise_pose_from_the_screws_samples_matches_the_screw_to_order_4():
    screw = ScrewTrajectory()
    pose = DrakePoseTrajectory(screw_as_piecewise_pose(screw, 10.0)).validate()
    worst = np.zeros(5)
    for t in np.random.default_rng(0).uniform(0.0, 10.0, 300):
        (R1, p1), (R2, p2) = screw.pose(t, 4), pose.pose(t, 4)
        for k in range(5):
            worst[k] = max(worst[k], np.abs(R1.derivative_value(k) - R2.derivative_value(k)).max(),
                           np.abs(p1.derivative_value(k) - p2.derivative_value(k)).max())
    assert np.all(worst <= 1e-9), worst


def test_the_source_on_a_piecewise_pose_outputs_the_compiled_screw_source():
    screw = ScrewTrajectory()
    joints = [JointReference(value=0.2, amplitude=0.1, frequency=0.3)]
    compiled = FlatOutputTrajectorySource(pose_trajectory=screw, joint_references=joints)
    drake = FlatOutputTrajectorySource(pose_trajectory=screw_as_piecewise_pose(screw, 4.0),
                                       joint_references=joints)
    port = "y1_derivatives"
    for t in (0.0, 0.37, 1.0, 2.9, 4.0):
        outputs = []
        for source in (compiled, drake):
            context = source.CreateDefaultContext()
            context.SetTime(t)
            outputs.append(source.GetOutputPort(port).Eval(context))
        np.testing.assert_allclose(outputs[1], outputs[0], rtol=0, atol=1e-9)


def _finite_difference_check(pose: DrakePoseTrajectory, t: float, step: float = 1e-5):
    """Each order k of the jets against the central difference of order k - 1."""
    R, p = pose.pose(t, 4)
    np.testing.assert_allclose(R.value @ R.value.T, np.eye(3), atol=1e-12)
    (Ra, pa), (Rb, pb) = pose.pose(t - step, 4), pose.pose(t + step, 4)
    for k in range(1, 5):
        for jet, before, after in ((R, Ra, Rb), (p, pa, pb)):
            difference = (after.derivative_value(k - 1) - before.derivative_value(k - 1)) / (
                2 * step)
            np.testing.assert_allclose(jet.derivative_value(k), difference, rtol=1e-6,
                                       atol=1e-6 * max(1.0, np.abs(difference).max()))


def test_a_quaternion_spline_attitude_agrees_with_finite_differences():
    rng = np.random.default_rng(3)
    times = [0.0, 1.0, 2.5]
    q = np.array([RotationMatrix(RollPitchYaw(rng.uniform(-1, 1, 3))).ToQuaternion().wxyz()
                  for _ in times])
    q *= np.sign(q @ q[0])[:, None]
    rotation = hermite_spline(times, np.concatenate([q[:, None], 0.3 * rng.normal(
        size=(3, 4, 4))], 1))
    position = hermite_spline(times, rng.normal(size=(3, 5, 3)))
    pose = DrakePoseTrajectory(position, rotation, min_continuity=4).validate()
    for t in (0.2, 0.9, 1.7):
        _finite_difference_check(pose, t)
    np.testing.assert_allclose(pose.pose(1.0, 0)[0].value,
                               RotationMatrix(Quaternion(q[1])).matrix(), atol=1e-12)


def test_a_slerp_attitude_agrees_with_finite_differences():
    rotations = [RotationMatrix(RollPitchYaw(1.0, 0.5, -0.7)),  # not the identity: the
                 RotationMatrix(RollPitchYaw(0.4, -0.3, 1.0))]  # world and body rates differ
    pose = DrakePoseTrajectory(PiecewisePolynomial.FirstOrderHold([0, 2], np.zeros((3, 2))),
                               PiecewiseQuaternionSlerp([0, 2], rotations))
    for t in (0.3, 1.1):
        _finite_difference_check(pose, t)


def test_the_pose_is_held_at_rest_outside_its_range():
    pose = DrakePoseTrajectory(screw_as_piecewise_pose(ScrewTrajectory(), 1.0))
    for t, end in ((-0.5, 0.0), (3.0, 1.0)):
        (R, p), (R_end, p_end) = pose.pose(t, 4), pose.pose(end, 0)
        np.testing.assert_array_equal(p.value, p_end.value)
        np.testing.assert_allclose(R.value, R_end.value, atol=1e-15)
        assert np.all(p.derivatives()[1:] == 0) and np.all(R.derivatives()[1:] == 0)


def test_joint_trajectories_match_the_joint_references_they_sample():
    references = [JointReference(value=0.3, amplitude=0.2, frequency=0.25),
                  JointReference(value=-0.2, amplitude=0.1, frequency=0.4, phase=1.0)]
    times = np.arange(0.0, 4.0001, 0.05)
    stacked = hermite_spline(times, [np.stack([r.jet(t, 4).derivatives() for r in references],
                                              axis=-1) for t in times])
    for given in (stacked, [stacked.Block(0, 0, 1, 1), stacked.Block(1, 0, 1, 1)]):
        joints = as_joint_references(given, 2)
        assert all(isinstance(j, DrakeJointReference) for j in joints)
        for t in (0.13, 2.71):
            for joint, reference in zip(joints, references):
                np.testing.assert_allclose(joint.jet(t, 4).derivatives(),
                                           reference.jet(t, 4).derivatives(), atol=1e-7)
    with pytest.raises(ValueError, match="must be \\(n - 1\\) x 1 = 3 x 1"):
        as_joint_references(stacked, 3)


# ----- continuity -----------------------------------------------------------------------
def _positions(kind):
    samples = np.array([[0.0, 1.0, 0.5, 2.0], [0.0, 0.5, 1.0, 1.0], [0.0, 0.2, 0.2, 0.0]])
    times = [0.0, 1.0, 2.0, 3.0]
    return getattr(PiecewisePolynomial, kind)(times, samples, *(
        [np.zeros(3), np.zeros(3)] if kind == "CubicWithContinuousSecondDerivatives" else []))


def _still(times=(0.0, 1.0, 2.0, 3.0)):
    return PiecewiseQuaternionSlerp(list(times), [RotationMatrix()] * len(times))


@pytest.mark.parametrize("kind, smooth_to, message", [
    ("ZeroOrderHold", -1, "discontinuous at its knot t=1 s \\(between segments 0 and 1\\)"),
    ("FirstOrderHold", 0, "only C\\^0 at its knot t=1 s .*the reference velocity would step"),
    ("CubicWithContinuousSecondDerivatives", 2,
     "only C\\^2 at its knot t=1 s .*the desired base rate would step"),
])
def test_a_knot_below_min_continuity_is_named(kind, smooth_to, message):
    position = _positions(kind)
    DrakePoseTrajectory(position, _still(), min_continuity=max(smooth_to, 0)).validate() \
        if smooth_to >= 0 else None
    with pytest.raises(ContinuityError, match="the position trajectory is " + message):
        DrakePoseTrajectory(position, _still(), min_continuity=smooth_to + 1).validate()


def test_a_slerp_whose_rate_changes_is_only_c0_and_refused_by_default():
    rotations = [RotationMatrix(), RotationMatrix.MakeZRotation(0.5),
                 RotationMatrix.MakeXRotation(0.5)]
    pose = PiecewisePose(_positions("CubicWithContinuousSecondDerivatives").slice(0, 2),
                         PiecewiseQuaternionSlerp([0.0, 1.0, 2.0], rotations))
    with pytest.raises(ContinuityError, match="rotation trajectory is only C\\^0 at its knot "
                       "t=1 s .*the reference velocity would step"):
        DrakePoseTrajectory(pose).validate()
    DrakePoseTrajectory(pose, min_continuity=0).validate()
    # One rate throughout (equal steps about one axis): the slerp is smooth at its knots.
    even = [RotationMatrix.MakeZRotation(0.25 * i) for i in range(3)]
    assert knot_continuity(PiecewiseQuaternionSlerp([0.0, 1.0, 2.0], even)) == []


def test_a_run_past_the_end_needs_the_pose_at_rest_there():
    screw = ScrewTrajectory()
    pose = screw_as_piecewise_pose(screw, 2.0)
    scenario = load_scenario(scenario_name="paper_nominal", scenario_text="{duration: 3.0}")
    with pytest.raises(ContinuityError, match="ends at t=2 s, inside the run \\[0, 3\\] s.*"
                       "order 1"):
        resolve(scenario, trajectory=pose).flat_output
    scenario.duration = 2.0
    resolve(scenario, trajectory=pose).flat_output
    # A cubic spline stops with a nonzero acceleration; a Hermite one can stop at rest.
    cubic = PiecewisePose(_positions("CubicWithContinuousSecondDerivatives"), _still())
    scenario.duration = 5.0
    with pytest.raises(ContinuityError, match="ends at t=3 s.*order 2 is"):
        resolve(scenario, trajectory=cubic).flat_output
    knots = np.zeros((4, 3, 3))
    knots[:, 0] = _positions("FirstOrderHold").vector_values([0.0, 1.0, 2.0, 3.0]).T
    knots[1:3, 1] = 0.3  # moving at the interior knots, at rest at the ends
    resolve(scenario, trajectory=PiecewisePose(hermite_spline([0.0, 1.0, 2.0, 3.0], knots),
                                               _still()))


def test_a_quaternion_spline_through_opposite_signs_is_refused():
    q = np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0]])
    with pytest.raises(ValueError, match="norm falls to .* \\(segment 0\\): neighbouring "
                       "knots should be signed alike"):
        DrakePoseTrajectory(_positions("FirstOrderHold").slice(0, 1),
                            PiecewisePolynomial.FirstOrderHold([0.0, 1.0], q.T),
                            min_continuity=0).validate()


def test_wrong_trajectory_types_are_one_line_errors():
    with pytest.raises(ValueError, match="position must be a 3 x 1 pydrake Trajectory"):
        DrakePoseTrajectory(PiecewisePolynomial(np.zeros((2, 1))), _still())
    with pytest.raises(ValueError, match="rotation must be a PiecewiseQuaternionSlerp or a "
                       "4 x 1 Trajectory"):
        DrakePoseTrajectory(_positions("FirstOrderHold"), _positions("FirstOrderHold"))
    with pytest.raises(ValueError, match="must be a !ScrewTrajectory, !WaypointTrajectory"):
        FlatOutputTrajectorySource(pose_trajectory=3.0, joint_references=[])


# ----- the scenario form ----------------------------------------------------------------
KNOTS = """
times: [0.0, 1.5, 3.0]
positions: [[1.3, 0.0, -0.1], [1.5, 0.2, 0.1], [1.4, 0.3, 0.2]]
position_derivatives:
  - [[0, 0, 0], [0, 0, 0]]
  - [[0.1, 0.2, 0.1], [0.0, -0.1, 0.0]]
  - [[0, 0, 0], [0, 0, 0]]
quaternions: [[1, 0, 0, 0], [0.9950041652780258, 0, 0, 0.09983341664682815],
              [0.9800665778412416, 0, 0, 0.19866933079506122]]
quaternion_derivatives:
  - [[0, 0, 0, 0]]
  - [[-0.003, 0, 0, 0.066]]
  - [[0, 0, 0, 0]]
min_continuity: 1
"""


def _inline(text: str) -> str:
    """Knots (YAML) as a scenario_text with a !PoseKnots in flow style."""
    return "{duration: 3.0, trajectory: !PoseKnots {" + ", ".join(
        f"{key}: {value!r}" for key, value in yaml_load(data=text).items()) + "}}"


def test_the_drake_trajectory_knots_build_the_splines_they_describe(tmp_path):
    scenario = load_scenario(scenario_name="paper_nominal", scenario_text=_inline(KNOTS))
    assert isinstance(scenario.trajectory, PoseKnots)
    knots = scenario.trajectory
    position = hermite_spline(knots.times, np.concatenate([
        np.array(knots.positions)[:, None], np.array(knots.position_derivatives)], 1))
    rotation = hermite_spline(knots.times, np.concatenate([
        np.array(knots.quaternions)[:, None], np.array(knots.quaternion_derivatives)], 1))
    expected = DrakePoseTrajectory(position, rotation, min_continuity=1)
    (tmp_path / "knots.yaml").write_text(KNOTS)
    from_file = load_scenario(scenario_name="paper_nominal", scenario_text=(
        "{duration: 3.0, trajectory: !PoseKnots {knots_file: "
        f"'{tmp_path / 'knots.yaml'}'}}}}"))
    for t in (0.4, 1.5, 2.2):
        for pose in (scenario.trajectory, from_file.trajectory):
            for got, want in zip(pose.pose(t, 4), expected.pose(t, 4)):
                np.testing.assert_allclose(got.derivatives(), want.derivatives(), atol=1e-12)


@pytest.mark.parametrize("change, message", [
    ("rpy: [[0, 0, 0], [0, 0, 0], [0, 0, 0]]", "give the attitudes as one of rpy or "
     "quaternions"),
    ("quaternions: [[1, 0, 0, 0], [2, 0, 0, 0], [1, 0, 0, 0]]",
     "trajectory.quaternions\\[1\\] has norm 2, not 1"),
    ("positions: [[0, 0, 0], [0, 0, 0]]", "trajectory.positions must hold one finite 3-vector "
     "per knot \\(3\\)"),
    ("times: [0.0, 2.0, 1.0]", "trajectory.times=.* must be >= 2 strictly increasing"),
    ("min_continuity: 2", "only C\\^1 at its knot t=1.5 s"),
    ("knots_file: nowhere.yaml", "trajectory.knots_file='nowhere.yaml' does not exist"),
])
def test_bad_knots_are_one_line_errors(change, message):
    key = change.split(":")[0]  # the knots with this one field replaced (or added)
    data = yaml_load(data=KNOTS)
    data.update(yaml_load(data=change))
    text = "\n".join(f"{k}: {v}" for k, v in data.items())
    assert key in data
    with pytest.raises(ValueError, match=message) as error:
        load_scenario(scenario_name="paper_nominal", scenario_text=_inline(text))
    assert "\n" not in str(error.value)


# ----- the closed loop ------------------------------------------------------------------
def test_the_closed_loop_on_a_piecewise_pose_of_the_screw_matches_the_screws():
    scenario = load_scenario(scenario_name="paper_nominal",
                             scenario_text="{duration: 2.0, metrics_window_start: 1.0}")
    pose = screw_as_piecewise_pose(scenario.trajectory, scenario.duration)
    screw_run = simulate(scenario)
    drake_run = simulate(scenario, closed_loop=build_diagram(scenario, trajectory=pose))
    screw_values = dict(_leaves(metrics(screw_run, time_series(screw_run))))
    drake_values = dict(_leaves(metrics(drake_run, time_series(drake_run))))
    for key, value in screw_values.items():
        if key not in ("wall_time_s", "realtime_factor"):
            assert drake_values[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


@pytest.mark.parametrize("derivatives, steps", [(None, True), (4, False)])
def test_the_feed_forward_torque_steps_at_a_c2_knot_and_not_at_a_c4_one(derivatives, steps):
    """What the continuity table says: at a cubic spline's knot (C^2) the base torque's
    feed-forward steps; through C^4 knots it is continuous."""
    from drake_aerial.experiments.plan_outputs import scenario_plan
    times = [0.0, 1.0, 2.0]
    positions = [[1.3, 0.0, -0.1], [1.45, 0.15, 0.05], [1.5, 0.3, 0.1]]
    knots = {"times": times, "positions": positions, "rpy": [[0, 0, 0]] * 3}
    if derivatives:  # moving through the middle knot, at rest at the ends
        middle = [[0.1, 0.15, 0.1], [0.05, -0.05, 0.0], [0.0, 0.2, 0.0], [0.3, 0.0, -0.2]]
        knots["position_derivatives"] = [[[0.0] * 3] * 4, middle, [[0.0] * 3] * 4]
    text = ("{duration: 2.0, trajectory: !PoseKnots {" + ", ".join(
        f"{k}: {v}" for k, v in knots.items()) + "}}")
    scenario = load_scenario(scenario_name="paper_nominal", scenario_text=text)
    step = 1.0 / 1024.0
    plan = scenario_plan(scenario, time_step=step)
    t, tau0 = plan.column("t"), plan.block("tau0_")
    change = np.linalg.norm(np.diff(tau0, axis=0), axis=1)
    at_knot = change[int(round(1.0 / step)) - 1]   # between t = 1 - step and t = 1
    elsewhere = np.max(change[np.abs(t[1:] - 1.0) > 0.05])
    assert (at_knot > 10 * elsewhere) == steps, (at_knot, elsewhere)


def test_joint_knots_in_a_scenario_are_the_hermite_spline_of_their_knots():
    text = ("{duration: 3.0, joint_references: [!JointKnots {times: [0, 1.5, 3], "
            "values: [0.2, 0.5, 0.3], derivatives: [[0, 0], [0.1, -0.2], [0, 0]]}]}")
    scenario = load_scenario(scenario_name="paper_nominal", scenario_text=text)
    _, (joint,) = resolve(scenario).flat_output
    spline = hermite_spline([0, 1.5, 3], [[[0.2], [0], [0]], [[0.5], [0.1], [-0.2]],
                                          [[0.3], [0], [0]]])
    for t in (0.3, 1.5, 2.9):
        np.testing.assert_allclose(joint.jet(t, 4).derivatives(),
                                   [spline.EvalDerivative(t, k)[0, 0] for k in range(5)],
                                   atol=1e-12)
    closed_loop = build_diagram(scenario)  # the source takes them (no compiled kernel)
    assert closed_loop.diagram.GetSubsystemByName("flat_output_trajectory") is not None
    with pytest.raises(ContinuityError, match="a joint reference trajectory ends at t=3 s"):
        load_scenario(scenario_name="paper_nominal", scenario_text=text.replace(
            "duration: 3.0", "duration: 4.0").replace("[0, 0]]}", "[0.1, 0]]}"))
    with pytest.raises(ValueError, match="joint knots derivatives must be \\[knot\\]"):
        load_scenario(scenario_name="paper_nominal", scenario_text=text.replace(
            "[0.1, -0.2]", "[0.1]"))


def test_a_bspline_is_as_continuous_as_its_knot_multiplicities_say():
    from pydrake.math import BsplineBasis
    from pydrake.trajectories import BsplineTrajectory
    # Degree 5 (order 6), interior knot 1.0 simple (C^4) and 2.0 doubled (C^3).
    knots = [0.0] * 6 + [1.0, 2.0, 2.0] + [3.0] * 6
    basis = BsplineBasis(6, knots)
    points = [np.array([[np.sin(i)], [np.cos(i)], [0.1 * i]])
              for i in range(basis.num_basis_functions())]
    spline = BsplineTrajectory(basis, points)
    assert knot_continuity(spline) == [(2.0, 3)]
    with pytest.raises(ContinuityError, match="only C\\^3 at its knot t=2 s \\(a repeated knot\\)"):
        DrakePoseTrajectory(spline, _still(), min_continuity=4).validate()
    # The knot test agrees with the derivatives on both sides of the doubled knot.
    left, right = spline.EvalDerivative(2.0 - 1e-9, 4), spline.EvalDerivative(2.0, 4)
    assert np.abs(left - right).max() > 1e-3
    np.testing.assert_allclose(spline.EvalDerivative(2.0 - 1e-9, 3),
                               spline.EvalDerivative(2.0, 3), atol=1e-6)


def test_knots_pickle_without_their_built_trajectories():
    import pickle
    knots = load_scenario(scenario_name="paper_nominal", scenario_text=_inline(KNOTS)).trajectory
    assert hasattr(knots, "_drake")  # built (and kept) by validation
    copy = pickle.loads(pickle.dumps(knots))
    assert copy == knots and not hasattr(copy, "_drake")
    np.testing.assert_array_equal(copy.pose(1.0, 4)[1].c, knots.pose(1.0, 4)[1].c)
