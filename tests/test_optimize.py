"""`plan --optimize`: the shipped steep descent is singular as interpolated, and feasible
as optimized, checked on compute_plan's own samples (not the optimizer's grid); the
trajectory passes the waypoints, is C^4 and at rest at its ends; time scaling against the
closed form of a single rest-to-rest segment; the written scenario simulates; bad limits
and infeasible limits are one line (exit 2, exit 3)."""

import dataclasses
import json
import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RollPitchYaw

from drake_aerial.cli import main
from drake_aerial.math.jet import Jet
from drake_aerial.math.so3 import SingularConfigurationError
from drake_aerial.planning import min_snap
from drake_aerial.planning.constraints import SampleConstraints, quaternion_rotation
from drake_aerial.planning.drake_trajectories import (
    PoseKnots, _quaternion_rotation, hermite_spline, knot_continuity)
from drake_aerial.planning.optimize import InfeasibleTrajectoryError
from drake_aerial.experiments.optimize_outputs import optimize_scenario, optimized_scenario
from drake_aerial.experiments.plan_outputs import plan_arguments, scenario_plan
from drake_aerial.planning.plan import ReferenceSampler
from drake_aerial.planning.trajectories import evaluate_flat_output
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.run import simulate

NAME = "steep_waypoints"
# One rest-to-rest segment (no free shape): a 1.5 m drop in 1 s, level and still.
DROP = ("{trajectory: !WaypointTrajectory {times: [0, 1], positions: [[1.35, 0, 0], "
        "[1.35, 0, -1.5]], rpy: [[0, 0, 0], [0, 0, 0]]}, duration: 3.0, "
        "plan_limits: {min_net_force_fraction: 0.2, max_base_force: .inf, "
        "max_base_torque: .inf, max_joint_torque: [.inf], max_time_scale: %g}}")


@pytest.fixture(scope="module")
def shipped():
    return load_scenario(scenario_name=NAME)


@pytest.fixture(scope="module")
def optimized(shipped):
    return optimize_scenario(shipped)


def test_the_plain_interpolation_is_singular(shipped):
    with pytest.raises(SingularConfigurationError, match="net force F_d - m g"):
        scenario_plan(shipped)


def _limited_quantities(scenario, time_step):
    """margin_tilt, margin_force, |F0| / (m g), |F0|, |tau0|, |tau_r| from compute_plan."""
    plan = scenario_plan(scenario, time_step=time_step)
    p = resolve(scenario).parameters
    net = np.hypot(plan.column("F0_z1"), plan.column("F0_z1perp"))
    return plan, {"margin_tilt": plan.column("margin_tilt"),
                  "margin_force": plan.column("margin_force"),
                  "net_force_fraction": net / (p.total_mass * p.gravity), "base_force": net,
                  "base_torque": np.linalg.norm(plan.block("tau0_"), axis=1),
                  "tau_r": np.abs(plan.block("tau_r_"))}


@pytest.mark.parametrize("time_step", [None, 0.0037])
def test_every_margin_and_limit_holds_on_the_plans_samples(shipped, optimized, time_step):
    scenario = optimized_scenario(shipped, optimized)
    plan, q = _limited_quantities(scenario, time_step)
    assert plan.column("t")[-1] >= optimized.trajectory.times[-1] - 0.01
    limits = shipped.plan_limits
    assert q["margin_tilt"].min() >= limits.min_tilt_margin
    assert q["margin_force"].min() >= limits.min_force_margin
    assert q["net_force_fraction"].min() >= limits.min_net_force_fraction
    assert q["base_force"].max() <= limits.max_base_force
    assert q["base_torque"].max() <= limits.max_base_torque
    assert np.all(q["tau_r"].max(axis=0) <= limits.joint_torque(2))
    reported = {m.name: m for m in optimized.margins}
    assert reported["net_force_fraction"].extreme == pytest.approx(
        q["net_force_fraction"].min(), abs=0.0 if time_step is None else 0.01)
    assert all(m.satisfied for m in optimized.margins)


def test_it_passes_the_waypoints_at_the_scaled_times_and_is_c4(shipped, optimized):
    given = np.diff(shipped.trajectory.times)
    times = np.asarray(optimized.trajectory.times)
    np.testing.assert_allclose(np.diff(times), given * np.array(optimized.time_scale),
                               rtol=1e-12)
    drake = optimized.trajectory.to_drake()
    for t, p, rpy in zip(times, shipped.trajectory.positions, shipped.trajectory.rpy):
        R, position = drake.pose(float(t))
        np.testing.assert_allclose(position.value, p, atol=1e-12)
        np.testing.assert_allclose(R.value, RollPitchYaw(rpy).ToRotationMatrix().matrix(),
                                   atol=1e-12)
    assert knot_continuity(drake.position) == []
    assert knot_continuity(drake.rotation) == []
    for t in (times[0], times[-1]):
        for k in range(1, 5):
            assert np.abs(drake.position.EvalDerivative(float(t), k)).max() < 1e-9
            assert np.abs(drake.rotation.EvalDerivative(float(t), k)).max() < 1e-9


def test_time_scaling_matches_the_closed_form_of_one_segment():
    # No free derivative: the shape is the degree-9 smoothstep, whose peak |s''| is
    # 9.372 / T^2; the net force keeps min_net_force_fraction of m g while the downward
    # acceleration 9.372 D / T^2 stays below g (1 - 0.2), so the least stretch is known.
    scenario = load_scenario(scenario_name=NAME, scenario_text=DROP % 4.0)
    with pytest.raises(SingularConfigurationError):
        scenario_plan(scenario)
    s = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70]).deriv(2)
    peak = np.abs(s(np.linspace(0.0, 1.0, 200001))).max()
    g = resolve(scenario).parameters.gravity
    needed = math.sqrt(peak * 1.5 / (g * (1.0 - 0.2)))
    expected = 1.25 ** math.ceil(math.log(needed) / math.log(1.25))
    result = optimize_scenario(scenario)
    assert result.time_scale == pytest.approx([expected], rel=1e-12)
    assert result.iterations == 0
    T = result.trajectory.times[-1]
    drake = result.trajectory.to_drake()
    for u in (0.1, 0.37, 0.8):
        z = float(drake.position.value(u * T)[2, 0])
        assert z == pytest.approx(-1.5 * np.polynomial.Polynomial(
            [0, 0, 0, 0, 0, 126, -420, 540, -315, 70])(u), abs=1e-12)


def test_no_feasible_stretch_is_one_line_exit_3(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["plan", "--optimize", "--scenario_name", NAME, "--scenario_text",
                 DROP % 1.2, "--out", str(out)]) == 3
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "infeasible" in lines[0], lines
    assert "min_net_force_fraction" in lines[0] and "max_time_scale=1.2" in lines[0]
    assert not out.exists()
    scenario = load_scenario(scenario_name=NAME, scenario_text=DROP % 1.2)
    with pytest.raises(InfeasibleTrajectoryError):
        optimize_scenario(scenario)


def test_min_snap_pieces_against_drake_and_quadrature():
    rng = np.random.default_rng(3)
    times = np.array([0.0, 1.3, 2.0, 3.5])
    layout = min_snap.knot_layout(times, rng.normal(size=(4, 2)))
    z = rng.normal(size=layout.free)
    data = layout.data(z)
    spline = hermite_spline(times, data)
    for i in range(3):
        tau = 0.37 * (times[i + 1] - times[i])
        ours = min_snap.polynomial_derivatives(layout.segment_coefficients(data, i), tau, 4)
        drake = [spline.EvalDerivative(times[i] + tau, k).ravel() for k in range(5)]
        np.testing.assert_allclose(ours, drake, rtol=1e-8, atol=1e-8)
    H, b, c = min_snap.snap_cost(layout, np.array([1.0, 2.0]))
    quadrature = 0.0
    for i in range(3):
        t = np.linspace(times[i], times[i + 1], 20001)
        snap = np.array([spline.EvalDerivative(x, 4).ravel() for x in t])
        quadrature += np.trapezoid(snap[:, 0]**2 + 2.0 * snap[:, 1]**2, t)
    assert 0.5 * z @ H @ z + b @ z + c == pytest.approx(quadrature, rel=1e-8)
    derivatives = rng.normal(size=(5, 4))
    np.testing.assert_allclose(quaternion_rotation(derivatives).c,
                               _quaternion_rotation(Jet.from_derivatives(derivatives)).c,
                               atol=1e-12)


def test_cli_writes_the_set_and_simulate_runs_it(tmp_path, capsys):
    out = tmp_path / "opt"
    assert main(["plan", "--optimize", "--scenario_name", NAME, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "min margin_force" in printed and "time scale per segment" in printed
    assert {p.name for p in out.iterdir()} == {"plan.csv", "plan.png", "trajectory.yaml",
                                                "scenario.yaml", "optimize.json"}

    def no_constant(name):
        raise AssertionError(f"optimize.json holds {name}")
    values = json.loads((out / "optimize.json").read_text(), parse_constant=no_constant)
    assert all(m["satisfied"] for m in values["margins"])
    # Each margin's extreme value over the plan: its least (kind "min") or its peak ("max").
    assert all(set(m) == {"name", "extreme", "kind", "bound", "time_s", "satisfied"}
               for m in values["margins"])
    assert {m["kind"] for m in values["margins"]} == {"min", "max"}
    inline = load_scenario(filename=out / "scenario.yaml", scenario_name=NAME)
    assert isinstance(inline.trajectory, PoseKnots)
    assert inline.duration >= values["times_s"][-1] and inline.duration >= 9.0
    knots = yaml_load_typed(schema=PoseKnots, filename=str(out / "trajectory.yaml"),
                            defaults=PoseKnots())
    assert knots == inline.trajectory
    assert PoseKnots(knots_file=str(out / "trajectory.yaml")).knots() == knots
    # A !PoseKnots's knots are waypoints too: the written one needs no stretch.
    again = optimize_scenario(inline)
    assert again.trajectory.times == inline.trajectory.times
    assert again.time_scale == [1.0] * (len(knots.times) - 1)
    assert all(m.satisfied for m in again.margins)
    # The whole written run (9 s, ~7 s of CPU): nominal tracking from the reference's
    # start, through the descent, to rest.
    assert main(["simulate", "--scenario_file", str(out / "scenario.yaml"),
                 "--scenario_name", NAME, "--out", str(tmp_path / "sim")]) == 0
    sim = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert sim["diverged"] is False and sim["sim_time_s"] == inline.duration
    assert sim["ee_position_error_max_m"] < 1e-6
    assert sim["ee_position_error_final_m"] < 1e-6
    assert sim["ee_attitude_error_final_rad"] < 1e-6


@pytest.mark.parametrize("text, message", [
    ("{plan_limits: {min_force_margin: 1.5}}", "plan_limits.min_force_margin=1.5 must be"),
    ("{plan_limits: {min_tilt_margin: 0.0}}", "plan_limits.min_tilt_margin=0.0 must be"),
    ("{plan_limits: {min_net_force_fraction: .nan}}",
     "plan_limits.min_net_force_fraction is NaN"),
    ("{plan_limits: {max_base_force: -1}}", "plan_limits.max_base_force=-1.0 must be"),
    ("{plan_limits: {max_joint_torque: [1, 2, 3]}}", "plan_limits.max_joint_torque"),
    ("{plan_limits: {max_time_scale: 0.5}}", "plan_limits.max_time_scale=0.5"),
    ("{plan_limits: {max_time_scale: .inf}}", "plan_limits.max_time_scale=inf must be"),
    ("{trajectory: !ScrewTrajectory {}}", "plan --optimize needs waypoints"),
])
def test_bad_limits_exit_2_with_one_line(tmp_path, capsys, text, message):
    out = tmp_path / "out"
    assert main(["plan", "--optimize", "--scenario_name", NAME, "--scenario_text", text,
                 "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], captured.err
    assert not out.exists()


def test_the_plain_interpolations_closed_loop_diverges():
    # The reason to optimize: tracking the interpolated descent, the base attitude flips
    # with the net force before the plan's singularity (2.9 s) is even reached.
    result = simulate(load_scenario(scenario_name=NAME, scenario_text="{duration: 2.5}"))
    assert result.diverged and result.sim_time < 2.5


def test_the_optimizers_margins_are_the_inverses(shipped):
    # The optimizer computes the margins without the flatness inverse (so they exist
    # through a singularity); where the inverse is defined they are its values.
    arguments = plan_arguments(resolve(shipped))
    sampler = ReferenceSampler(arguments["parameters"], arguments["initial_branches"],
                               model_url=arguments["model_url"])
    constraints = SampleConstraints(sampler, shipped.plan_limits)
    plan = scenario_plan(dataclasses.replace(shipped, duration=2.9))
    pose, references = resolve(shipped).flat_output
    ours = np.array([constraints.values(evaluate_flat_output(pose, references, t),
                                        sampler.initial_branches, inputs=False)[0][:4]
                     for t in plan.column("t")])
    net = np.hypot(plan.column("F0_z1"), plan.column("F0_z1perp"))
    np.testing.assert_allclose(ours[:, 0], plan.column("margin_tilt"), atol=1e-12)
    np.testing.assert_allclose(ours[:, 1], plan.column("margin_force"), atol=1e-12)
    np.testing.assert_allclose(ours[:, 3], net, rtol=1e-12)
    assert ours[:, 1].min() < shipped.plan_limits.min_force_margin + 0.05


def test_a_limit_broken_at_rest_at_a_waypoint_fails_at_once(shipped):
    # At the first waypoint the reference is at rest, whatever the shape: its hover torque
    # (from compute_plan) is fixed, so a joint limit below it cannot be met.
    hover = abs(float(scenario_plan(dataclasses.replace(shipped, duration=0.01)).column(
        "tau_r_1")[0]))
    scenario = load_scenario(scenario_name=NAME, scenario_text=(
        "{plan_limits: {max_joint_torque: [%r, 1.0]}}" % (0.9 * hover)))
    with pytest.raises(InfeasibleTrajectoryError,
                       match="at the first waypoint, at rest, tau_r_1 is"):
        optimize_scenario(scenario)
