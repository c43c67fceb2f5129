"""Physical limits in `plan` and `plan --optimize`: the rotor thrusts of the reference's
feed-forward and their margin to the bounds (against the rotors' own wrench sum and a
linear program), the derived input limits (against MultibodyPlant's gravity torques),
the plan's verdict where the wrench leaves the envelope, and the acceptance case: a
descent faster than free fall, optimized within the limits on the rotor platform and on
the ideal one, every sample checked and the written scenario simulated."""

import contextlib
import dataclasses
import io
import json
import math

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.common.eigen_geometry import Quaternion

from drake_aerial.cli import main
from drake_aerial.experiments.plan_outputs import (
    scenario_allocator, scenario_plan, summary_lines)
from drake_aerial.math.so3 import SingularConfigurationError
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.constraints import plan_constraints
from drake_aerial.planning.limits import DEFAULT_BASE_RATE, derived_limits
from drake_aerial.validation import BadInputError
from drake_aerial.planning.rotor_envelope import RotorEnvelope
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.outputs import time_series
from drake_aerial.simulation.run import simulate

# The rest-to-rest descent of 3 m in 1.4 s through a waypoint (with a yaw of 0.3 rad
# there): its interpolation accelerates downward faster than gravity.
DESCENT = ("trajectory: !WaypointTrajectory {times: [0, 0.7, 1.4], positions: "
           "[[1.35, 0, 0], [1.35, 0, -1.5], [1.35, 0, -3.0]], rpy: [[0, 0, 0], "
           "[0, 0, 0.3], [0, 0, 0]]}, initial_base_position: [0.9693571211807412, 0.0, "
           "0.03246256865191301], initial_joints: [-0.2, 0.2], disturbance: {enabled: "
           "false}, uncertainty: {enabled: false}, duration: 2.5, metrics_window_start: 2.0")
# The defaults of plan_limits but for the net force's fraction and the stretch.
DEFAULT_LIMITS = ("plan_limits: {min_tilt_margin: 0.1, min_force_margin: 0.1, "
                  "min_net_force_fraction: 0.2, max_base_force: 0, max_base_torque: 0, "
                  "max_joint_torque: [0], max_base_rate: %r, max_time_scale: 4}"
                  % DEFAULT_BASE_RATE)


def rotor_wrench(platform, thrusts) -> np.ndarray:
    """(<F0, z1>, <F0, z1_perp>, tau0) of the thrusts, summed rotor by rotor (the paper
    model: z1 = -y, z1_perp = z in the base frame)."""
    force, torque = np.zeros(3), np.zeros(3)
    for rotor, f in zip(platform.rotors, thrusts):
        d = np.asarray(rotor.direction)
        drag = -rotor.spin * rotor.drag_coefficient / rotor.thrust_coefficient
        force += f * d
        torque += np.cross(rotor.position, f * d) + drag * f * d
    return np.concatenate([[-force[1], force[2]], torque])


@pytest.fixture(scope="module")
def rotors():
    scenario = load_scenario(scenario_name="paper_rotors")
    p = resolve(scenario).parameters
    assert np.allclose(p.z1, [0, -1, 0]) and np.allclose(p.z1_perp, [0, 0, 1])
    return scenario, RotorEnvelope(scenario_allocator(resolve(scenario)))


def test_the_margin_is_the_best_exact_solutions(rotors):
    scenario, envelope = rotors
    rng = np.random.default_rng(5)
    hover = envelope.B @ np.full(6, 5.0)
    inside = outside = 0
    for _ in range(60):
        w = hover + rng.normal(scale=[6.0, 8.0, 1.5, 1.5, 0.3])
        margin, f = envelope.best(w)
        lp_margin, _ = envelope._linear_program(w, envelope.pinv @ w)   # Drake's LP
        assert margin == pytest.approx(lp_margin, abs=1e-7)
        np.testing.assert_allclose(rotor_wrench(scenario.platform, f), w, atol=1e-9)
        exact = envelope.allocator.exact(w)
        if abs(margin) > 1e-9:
            assert (margin > 0) == (exact is not None)
        if exact is not None:       # the allocation's thrusts: no farther inside
            assert np.min(np.minimum(exact - envelope.f_min, envelope.f_max - exact)) \
                <= margin + 1e-9
        inside += margin > 0
        outside += margin < 0
    assert inside > 5 and outside > 5


def test_the_plans_thrusts_make_the_feedforward_wrench(rotors):
    scenario, envelope = rotors
    plan = scenario_plan(dataclasses.replace(scenario, duration=2.0))
    thrusts = plan.block("thrust_")
    assert thrusts.shape == (len(plan.data), 6)
    w = np.column_stack([plan.column("F0_z1"), plan.column("F0_z1perp"),
                         plan.block("tau0_")])
    assert np.all(plan.column("rotor_outside") == 0.0)
    assert np.all(plan.column("margin_rotor") > 0.0)
    for f, wrench in zip(thrusts, w):
        assert np.all((f >= 0.0) & (f <= 10.0))
        np.testing.assert_allclose(rotor_wrench(scenario.platform, f), wrench, atol=1e-8)


def test_plan_reports_where_the_wrench_leaves_the_envelope(rotors):
    scenario, _ = rotors
    # The screw asks up to 7.5 N of some rotor: with 6.5 N it leaves the envelope.
    platform = dataclasses.replace(scenario.platform, rotors=[
        dataclasses.replace(r, thrust_max=6.5) for r in scenario.platform.rotors])
    low = dataclasses.replace(scenario, platform=platform, duration=5.0).validate()
    plan = scenario_plan(low)
    margin, flag = plan.column("margin_rotor"), plan.column("rotor_outside")
    envelope = RotorEnvelope(scenario_allocator(resolve(low)))
    w = np.column_stack([plan.column("F0_z1"), plan.column("F0_z1perp"),
                         plan.block("tau0_")])
    # The flag is the allocation's own verdict; the margin's sign agrees with it.
    exact = np.array([envelope.allocator.exact(x) is None for x in w])
    np.testing.assert_array_equal(flag == 1.0, exact)
    clear = np.abs(margin) > 1e-9
    np.testing.assert_array_equal((margin < 0)[clear], exact[clear])
    assert exact.any() and not exact.all()
    thrusts = plan.block("thrust_")
    assert np.all((thrusts >= -1e-9) & (thrusts <= 6.5 + 1e-9))
    first = plan.column("t")[np.flatnonzero(margin < 0)[0]]
    (line,) = [x for x in summary_lines(plan) if "leaves the rotor envelope" in x]
    assert f"at t = {first:.3f} s" in line and f"by up to {-margin.min():.4g} N" in line


def test_the_derived_limits_against_the_plants_gravity_torques():
    scenario = load_scenario(scenario_name="paper")
    p = resolve(scenario).parameters
    force, torque, joints = derived_limits(p)
    weight = p.total_mass * p.gravity
    assert force == pytest.approx(2.0 * weight, rel=1e-15)
    # The base's ring radius: sqrt(tr I0 / (2 m0)).
    assert torque == pytest.approx(weight * math.sqrt(sum(p.base.inertia) / 3.0),
                                   rel=1e-15)
    # The arm stretched along the level base's x axis (r = 0: both links along x): the
    # gravity torques MultibodyPlant computes at each joint, at twice the gravity.
    plant = make_plant(p)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, StateLayout.make_q(np.eye(3), np.zeros(3), np.zeros(2)))
    tau_g = plant.CalcGravityGeneralizedForces(context)[-2:]
    np.testing.assert_allclose(joints, 2.0 * np.abs(tau_g), rtol=1e-12)
    # .inf stays off; 0 is derived.
    off = load_scenario(scenario_name="paper", scenario_text=(
        "{plan_limits: {max_base_force: .inf, max_base_torque: 3.0, max_joint_torque: "
        "[0, .inf], max_base_rate: .inf}}")).plan_limits.resolved(p)
    assert off.max_base_force == math.inf and off.max_base_torque == 3.0
    assert off.max_joint_torque == [joints[0], math.inf]
    names = [c.name for c in plan_constraints(off, 2, weight)]
    assert "base_force" not in names and "base_rate" not in names and "tau_r_2" not in names
    on_rotors = load_scenario(scenario_name="paper").plan_limits.resolved(p, rotors=True)
    assert on_rotors.max_base_force == on_rotors.max_base_torque == math.inf


def _angle(q0, q1) -> float:
    R0 = RotationMatrix(Quaternion(wxyz=q0 / np.linalg.norm(q0)))
    R1 = RotationMatrix(Quaternion(wxyz=q1 / np.linalg.norm(q1)))
    return R0.inverse().multiply(R1).ToAngleAxis().angle()


@pytest.fixture(scope="module")
def descent(tmp_path_factory):
    """plan --optimize of the descent on each platform, once for the module's tests:
    name -> (the scenario, the output folder, the exit code, stderr)."""
    cache = {}

    def optimized(name):
        if name not in cache:
            text = "{%s, %s}" % (DESCENT, DEFAULT_LIMITS)
            out = tmp_path_factory.mktemp(name) / "opt"
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = main(["plan", "--optimize", "--scenario_name", name,
                             "--scenario_text", text, "--out", str(out)])
            cache[name] = (load_scenario(scenario_name=name, scenario_text=text), out,
                           code, err.getvalue())
        return cache[name]
    return optimized


def _optimized(descent, name):
    scenario, out, code, err = descent(name)
    if code == 3:       # allowed: one line, at the time cap
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "max_time_scale=4" in lines[0]
        pytest.fail(f"infeasible (allowed by the acceptance, but not expected): {lines[0]}")
    assert code == 0, err
    return scenario, out


@pytest.mark.parametrize("name", ["paper_rotors", "steep_waypoints"])
def test_a_descent_faster_than_free_fall_is_optimized_within_the_limits(
        name, tmp_path, descent):
    scenario = load_scenario(scenario_name=name, scenario_text="{%s, %s}" % (
        DESCENT, DEFAULT_LIMITS))
    p = resolve(scenario).parameters
    # As interpolated (at rest at the waypoint), the descent accelerates downward beyond
    # gravity: the net force reverses.
    with pytest.raises(SingularConfigurationError, match="net force F_d - m g"):
        scenario_plan(scenario)
    scenario, out = _optimized(descent, name)
    columns = (out / "plan.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(out / "plan.csv", delimiter=",", skiprows=1)
    col = {c: data[:, i] for i, c in enumerate(columns)}
    t = col["t"]
    w = np.column_stack([col["F0_z1"], col["F0_z1perp"], col["tau0_x"], col["tau0_y"],
                         col["tau0_z"]])
    weight = p.total_mass * p.gravity
    if scenario.platform is not None:
        thrusts = np.column_stack([col[f"thrust_{i}"] for i in range(1, 7)])
        f_min = np.array([r.thrust_min for r in scenario.platform.rotors])
        f_max = np.array([r.thrust_max for r in scenario.platform.rotors])
        # The default headroom: a tenth of the 0..10 N range, on every sample (with it
        # the descent stretches; without it the thrusts end at their bounds).
        headroom = 0.1 * 10.0
        assert np.all(col["rotor_outside"] == 0.0)
        assert np.all(col["margin_rotor"] >= headroom)
        assert np.all((thrusts >= f_min + headroom) & (thrusts <= f_max - headroom))
        assert max(json.loads((out / "optimize.json").read_text())["time_scale"]) > 1.0
        for f, wrench in zip(thrusts, w):   # the thrusts make the feed-forward exactly
            np.testing.assert_allclose(rotor_wrench(scenario.platform, f), wrench,
                                       atol=1e-8)
    else:
        force, torque, joints = derived_limits(p)
        assert np.hypot(w[:, 0], w[:, 1]).max() <= force
        assert np.linalg.norm(w[:, 2:], axis=1).max() <= torque
        for j in (1, 2):
            assert np.abs(col[f"tau_r_{j}"]).max() <= joints[j - 1]
    rates = np.linalg.norm(np.column_stack([col["w_WB_B_x"], col["w_WB_B_y"],
                                            col["w_WB_B_z"]]), axis=1)
    assert rates.max() <= DEFAULT_BASE_RATE
    q = np.column_stack([col[f"q_WB_{c}"] for c in "wxyz"])
    steps = np.array([_angle(q[k], q[k + 1]) for k in range(len(q) - 1)])
    assert np.all(steps <= DEFAULT_BASE_RATE * np.diff(t) + 1e-12)
    result = json.loads((out / "optimize.json").read_text())
    assert all(m["satisfied"] for m in result["margins"])
    if scenario.platform is not None:
        (rotor,) = [m for m in result["margins"] if m["name"] == "margin_rotor"]
        assert rotor["bound"] == headroom and rotor["extreme"] >= headroom
        print(f"{name}: time scale {result['time_scale']}, peak thrust {thrusts.max():.4g} "
              f"N, min margin_rotor {col['margin_rotor'].min():.4g} N, peak rate "
              f"{rates.max():.4g} rad/s")
        return      # its closed loop: the next test
    # The written scenario tracks nominally (disturbance and uncertainty off).
    sim = tmp_path / "sim"
    assert main(["simulate", "--scenario_file", str(out / "scenario.yaml"),
                 "--scenario_name", name, "--out", str(sim)]) == 0
    metrics = json.loads((sim / "metrics.json").read_text())
    print(f"{name}: time scale {result['time_scale']}, peak rate {rates.max():.4g} rad/s, "
          f"peak step {steps.max():.4g} rad, peak |tau0| "
          f"{np.linalg.norm(w[:, 2:], axis=1).max():.4g} N m, final EE error "
          f"{metrics['ee_position_error_final_m']:.3g} m")
    assert metrics["diverged"] is False
    assert metrics["ee_position_error_final_m"] < 1e-3
    assert metrics["ee_attitude_error_final_rad"] < 1e-3


#: The rotor platform's run: long enough for its slowest mode to settle, logged at every
#: control tick (the allocation's input changes at ticks only).
SETTLE_DURATION = 20.0


def test_the_optimized_rotor_descent_converges_without_saturating(descent):
    """The optimized descent simulated on the rotor platform: the allocation exact on
    every control tick, and the EE error decaying, once the trajectory is at rest, at
    the rate of the slowest root of the position loop with integral action,
    s^3 + kv s^2 + kp s + ki (the motors' and the joints' lags and the integral state
    leave a transient that the ideal platform, without them, does not have)."""
    name = "paper_rotors"
    scenario, out = _optimized(descent, name)
    period = scenario.controller.control_period
    run = load_scenario(filename=out / "scenario.yaml", scenario_name=name, scenario_text=(
        "{duration: %r, log_period: %r, metrics_window_start: %r}"
        % (SETTLE_DURATION, period, SETTLE_DURATION - 1.0)))
    sim = simulate(run)
    assert not sim.diverged and sim.sim_time == pytest.approx(SETTLE_DURATION)
    times, status = sim.logs["allocation_status"]
    assert len(times) >= SETTLE_DURATION / period
    assert np.all(status[:, 0] == 0.0) and np.all(status[:, 1] == 1.0)   # exact, s = 1
    # The EE error every 8th tick (1/128 s; the plant's pose at each is costly).
    series = time_series(dataclasses.replace(sim, logs={
        key: (when[::8], data[::8]) for key, (when, data) in sim.logs.items()}))
    t, e_p, e_R = series["t"], series["ee_position_error"], series["ee_attitude_error"]
    c = scenario.controller
    assert len(set(c.kp)) == len(set(c.kv)) == len(set(c.ki)) == 1
    slowest = -max(np.roots([1.0, c.kv[0], c.kp[0], c.ki[0]]).real)
    # The tail's decay rate: a least-squares line through log e over the last 10 s.
    late = t >= SETTLE_DURATION - 10.0
    rate = -np.polyfit(t[late], np.log(e_p[late]), 1)[0]
    print(f"{name}: EE error {e_p[np.searchsorted(t, 2.5)]:.3g} m at 2.5 s, final "
          f"{e_p[-1]:.3g} m and {e_R[-1]:.3g} rad at {SETTLE_DURATION:g} s, decaying at "
          f"{rate:.4g}/s (slowest root {slowest:.4g}/s)")
    assert rate == pytest.approx(slowest, rel=0.1)
    assert e_p[-1] < 1e-8 and e_R[-1] < 1e-8


def test_the_rotor_headroom_default_validation_and_verdict(rotors):
    scenario, envelope = rotors
    # Unset: a tenth of the narrowest range (every shipped rotor: 0..10 N); 0 is kept.
    assert scenario.plan_limits.min_rotor_margin is None
    f_min, f_max = scenario.platform.thrust_bounds()
    ranges = f_max - f_min
    assert scenario.plan_limits.resolved(resolve(scenario).parameters, thrust_ranges=ranges) \
        .min_rotor_margin == pytest.approx(0.1 * 10.0)
    narrow = dataclasses.replace(scenario.platform, rotors=[
        dataclasses.replace(r, thrust_min=2.0, thrust_max=2.0 + 3.0 + i)
        for i, r in enumerate(scenario.platform.rotors)])
    f_min, f_max = narrow.thrust_bounds()
    assert scenario.plan_limits.resolved(resolve(scenario).parameters, thrust_ranges=f_max - f_min) \
        .min_rotor_margin == pytest.approx(0.3)
    none = load_scenario(scenario_name="paper_rotors",
                         scenario_text="{plan_limits: {min_rotor_margin: 0}}")
    assert none.plan_limits.resolved(resolve(none).parameters, thrust_ranges=ranges) \
        .min_rotor_margin == 0.0
    # On the ideal platform it stays unset and constrains nothing.
    ideal = load_scenario(scenario_name="paper").plan_limits.resolved(
        resolve(load_scenario(scenario_name="paper")).parameters)
    assert ideal.min_rotor_margin is None
    for text, words in [("-0.5", "must be >= 0"), ("5.0", "below half the narrowest"),
                        (".inf", "must be finite"), ("abc", "must be a number")]:
        with pytest.raises(BadInputError) as error:
            load_scenario(scenario_name="paper_rotors",
                          scenario_text="{plan_limits: {min_rotor_margin: %s}}" % text)
        assert "\n" not in str(error.value)
        assert "min_rotor_margin" in str(error.value) and words in str(error.value)
    # The plan's verdict: the shipped screw's least margin (0.33 N, accelerating from
    # rest at the start) is below the default 1 N, from the first sample under it, and
    # above 0.3 N.
    short = dataclasses.replace(scenario, duration=2.0)
    plan = scenario_plan(short)
    margin, t = plan.column("margin_rotor"), plan.column("t")
    assert 0.3 < margin.min() < 1.0
    (line,) = [x for x in summary_lines(plan) if "plan_limits.min_rotor_margin" in x]
    below = np.flatnonzero(margin < 1.0)
    assert "= 1 N" in line
    assert f"BELOW plan_limits.min_rotor_margin from t = {t[below[0]]:.3f} s" in line
    assert f"({below.size} of {len(t)} samples)" in line
    loose = dataclasses.replace(short, plan_limits=dataclasses.replace(
        scenario.plan_limits, min_rotor_margin=0.3)).validate()
    (line,) = [x for x in summary_lines(scenario_plan(loose))
               if "plan_limits.min_rotor_margin" in x]
    assert line.endswith("ok") and "= 0.3 N" in line


def test_thrust_bounds_broken_at_rest_fail_at_once_in_one_line(rotors):
    # Hover needs 4.85 N per rotor (the paper model on the shipped layout): with 4 N
    # the reference at rest at the first waypoint is outside the envelope.
    from drake_aerial.experiments.optimize_outputs import optimize_scenario
    from drake_aerial.planning.optimize import InfeasibleTrajectoryError
    scenario = load_scenario(scenario_name="paper_rotors", scenario_text="{%s}" % DESCENT)
    platform = dataclasses.replace(scenario.platform, rotors=[
        dataclasses.replace(r, thrust_max=4.0) for r in scenario.platform.rotors])
    low = dataclasses.replace(scenario, platform=platform).validate()
    with pytest.raises(InfeasibleTrajectoryError) as error:
        optimize_scenario(low)
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith("at the first waypoint, at rest, margin_rotor is -")
    assert "the rotors' thrust bounds" in message


def test_thrust_bounds_unmet_at_the_time_cap_exit_3_with_one_line(tmp_path, capsys):
    # With 7 N per rotor the rest at both ends fits (6.25 N at most) but the braking at
    # the bottom does not, even stretched 1.25 times.
    from pydrake.common.yaml import yaml_dump_typed
    scenario = load_scenario(scenario_name="paper_rotors", scenario_text=(
        "{%s, plan_limits: {min_net_force_fraction: 0.2, max_time_scale: 1.25}}"
        % DESCENT))
    platform = dataclasses.replace(scenario.platform, rotors=[
        dataclasses.replace(r, thrust_max=7.0) for r in scenario.platform.rotors])
    path = tmp_path / "low.yaml"
    path.write_text(yaml_dump_typed(dataclasses.replace(scenario, platform=platform),
                                    child_name="low"))
    out = tmp_path / "out"
    assert main(["plan", "--optimize", "--scenario_file", str(path), "--scenario_name",
                 "low", "--out", str(out)]) == 3
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert "the rotors' thrust bounds" in lines[0] and "max_time_scale=1.25" in lines[0]
    assert "margin_rotor reaches -" in lines[0]
    assert not out.exists()


def test_the_verdicts_catch_a_flip_between_samples_that_the_rates_miss():
    # A synthetic plan, level and still but for a 165 deg turn about x between the
    # samples at 0.03 and 0.04 s (its sampled rates all zero).
    from drake_aerial.planning.limits import PlanLimits
    from drake_aerial.planning.plan import Plan, plan_columns, rotation_steps
    from drake_aerial.experiments.plan_outputs import plan_limit_lines
    columns = plan_columns(2)
    data = np.zeros((8, len(columns)))
    data[:, 0] = 0.01 * np.arange(8)
    angle = math.radians(165.0)
    turned = RotationMatrix.MakeXRotation(angle).ToQuaternion().wxyz()
    q = columns.index("q_WB_w")
    data[:, q] = 1.0
    data[4:, q:q + 4] = turned
    data[:, columns.index("F0_z1perp")] = 16.0
    limits = PlanLimits().resolved(resolve(load_scenario(scenario_name="paper")).parameters)
    plan = Plan(columns=columns, data=data, limits=limits)
    steps = rotation_steps(plan)
    np.testing.assert_allclose(steps, [0, 0, 0, angle, 0, 0, 0], atol=1e-12)
    lines = plan_limit_lines(plan)
    (rate,) = [x for x in lines if "|w_WB|" in x]
    (step,) = [x for x in lines if "step/dt" in x]
    assert rate.endswith("ok")
    assert "EXCEEDS plan_limits.max_base_rate from t = 0.040 s" in step
    assert f"{angle / 0.01:.4g}" in step
