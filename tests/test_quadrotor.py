"""The quadrotor baseline: Lee et al.'s attitude error against closed forms, the
reference against MultibodyPlant's kinematics and finite differences, convergence on a
trajectory it can track, and the compare command."""

import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from drake_aerial.math.so3 import exp_so3
from drake_aerial.model import sdf
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.trajectories import JointReference, ScrewTrajectory
from drake_aerial.quadrotor.geometric import attitude_law, desired_attitude
from drake_aerial.quadrotor.reference import QuadrotorReference, check_planar_arm
from drake_aerial.scenario import load_scenario
from drake_aerial.quadrotor.diagram import build_quadrotor_diagram
from drake_aerial.experiments.compare import COMPARED, compare, error_metrics, run_platform
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate

U = np.array([0.0, -1.0, 0.0])


def test_attitude_error_is_sin_of_the_angle_along_the_axis():
    rng = np.random.default_rng(1)
    R_d = RotationMatrix(exp_so3(rng.normal(size=3))).matrix()
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    for angle in (0.0, 0.3, 2.0):
        R = R_d @ RotationMatrix(exp_so3(angle * axis)).matrix()
        command = attitude_law(R=R, Omega=np.zeros(3), F=np.array([0, 0, 10.0]), R_d=R_d,
                               Omega_d=np.zeros(3), Omega_d_dot=np.zeros(3), k_R=2.0,
                               k_Omega=1.0)
        np.testing.assert_allclose(command.e_R, np.sin(angle) * axis, atol=1e-14)
        np.testing.assert_allclose(command.alpha, -2.0 * np.sin(angle) * axis, atol=1e-13)
        assert command.thrust == pytest.approx(10.0 * R[2, 2])


def test_attitude_law_gives_lees_error_dynamics_on_a_turning_reference():
    """Lee et al.'s law is built so that e_Omega = Omega - R^T R_d Omega_d obeys
    d/dt e_Omega = -k_R e_R - k_Omega e_Omega when the body's angular acceleration is the
    commanded alpha. On a reference turning at Omega_d != 0 (and speeding up), the rate of
    R^T R_d Omega_d is taken by central differences of the motions themselves; its
    -hat(Omega) R^T R_d Omega_d part vanishes for Omega_d = 0, so only such a motion
    tells the law's sign of that term (flipped, d/dt e_Omega is off by
    2 Omega x R^T R_d Omega_d, up to 1.8 rad/s^2 per axis here)."""
    rng = np.random.default_rng(5)
    k_R, k_Omega = 3.0, 1.5
    R0, Omega0 = exp_so3(rng.normal(size=3)), rng.normal(size=3)
    R_d0, axis = exp_so3(rng.normal(size=3)), rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    rate, spin_up = 2.5, 0.8    # R_d(t) = R_d0 exp((rate t + spin_up t^2 / 2) hat(axis))

    def R_d(t):
        return R_d0 @ exp_so3((rate * t + spin_up * t * t / 2) * axis)

    def Omega_d(t):   # about a fixed body axis: the body rate is the angle's rate
        return (rate + spin_up * t) * axis

    def law(R, Omega):
        return attitude_law(R=R, Omega=Omega, F=np.array([0.0, 0.0, 10.0]), R_d=R_d(0.0),
                            Omega_d=Omega_d(0.0), Omega_d_dot=spin_up * axis, k_R=k_R,
                            k_Omega=k_Omega)
    alpha = law(R0, Omega0).alpha

    def R(t):   # body rate Omega0 and body angular acceleration alpha at t = 0
        return R0 @ exp_so3(Omega0 * t + alpha * t * t / 2)

    def rotated_reference_rate(t):
        return R(t).T @ R_d(t) @ Omega_d(t)
    E = R_d0.T @ R0 - R0.T @ R_d0
    e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])   # Lee's eq. 10
    e_Omega = Omega0 - rotated_reference_rate(0.0)
    # Central differences, step 1e-5: truncation step^2 / 6 times the third derivative
    # (about (|Omega| + |Omega_d| + |alpha|^(1/2))^3 |Omega_d| < 1e3 here): < 2e-8;
    # rounding eps |Omega_d| / step: ~1e-10.
    step = 1e-5
    e_Omega_dot = alpha - (rotated_reference_rate(step) - rotated_reference_rate(-step)) / (
        2 * step)
    np.testing.assert_allclose(e_Omega_dot, -k_R * e_R - k_Omega * e_Omega, rtol=0,
                               atol=1e-7)


def test_desired_attitude_points_thrust_along_F_and_keeps_the_heading():
    F = np.array([1.0, -2.0, 9.0])
    heading = np.array([0.3, -1.0, 0.2])
    R_d = desired_attitude(F, heading, U)
    assert RotationMatrix(R_d).IsValid()
    np.testing.assert_allclose(R_d[:, 2], F / np.linalg.norm(F), atol=1e-15)
    projected = heading - (heading @ R_d[:, 2]) * R_d[:, 2]
    np.testing.assert_allclose(R_d @ U, projected / np.linalg.norm(projected), atol=1e-15)


def _reference(trajectory=None):
    return QuadrotorReference(parameters=paper_parameters(),
                              pose_trajectory=trajectory or ScrewTrajectory(),
                              joint_references=[JointReference(value=0.2)])


def test_reference_places_the_end_effector_by_the_plants_kinematics():
    parameters = paper_parameters()
    plant = make_plant(parameters)
    context = plant.CreateDefaultContext()
    trajectory = ScrewTrajectory()
    reference = _reference(trajectory)
    for t in (0.0, 1.3, 4.0):
        sample = reference.evaluate(t)
        R_B, r, p_c = sample.R_WB.value, sample.r.value, sample.p_c.value
        # Base origin: put the plant at p_B = 0, read the COM, shift to p_c.
        plant.SetPositions(context, StateLayout.make_q(R_B, np.zeros(3), r))
        p_B = p_c - plant.CalcCenterOfMassPositionInWorld(context)
        plant.SetPositions(context, StateLayout.make_q(R_B, p_B, r))
        X_WE = plant.GetFrameByName(sdf.END_EFFECTOR_FRAME).CalcPoseInWorld(context)
        R_E_d, p_E_d = trajectory.pose(t, 0)
        np.testing.assert_allclose(X_WE.translation(), p_E_d.value, atol=1e-12)
        assert r[1] == pytest.approx(0.2)
        # The arm's angle is the reachable attitude nearest to R_E,d (brute force).
        R_E = X_WE.rotation().matrix()
        def angle(R):
            return RotationMatrix(R_E_d.value.T @ R).ToAngleAxis().angle()
        search = min(angle(R_B @ RotationMatrix(exp_so3(th * U)).matrix())
                     for th in np.linspace(-np.pi, np.pi, 20001))
        assert angle(R_E) <= search + 1e-6
        np.testing.assert_allclose(R_E @ U, R_B @ U, atol=1e-12)


def test_reference_derivatives_match_finite_differences():
    reference, h, t = _reference(), 1e-5, 2.1
    sample = reference.evaluate(t)
    before, after = reference.evaluate(t - h), reference.evaluate(t + h)
    for name in ("p_c", "R_WB", "r"):
        jet = getattr(sample, name)
        central = (getattr(after, name).value - getattr(before, name).value) / (2 * h)
        second = (getattr(after, name).value - 2 * jet.value
                  + getattr(before, name).value) / h**2
        np.testing.assert_allclose(jet.derivative_value(1), central, atol=1e-6)
        np.testing.assert_allclose(jet.derivative_value(2), second, atol=2e-3)
    R_dot = (after.R_WB.value - before.R_WB.value) / (2 * h)
    np.testing.assert_allclose(sample.w_WB_B, _vee(sample.R_WB.value.T @ R_dot), atol=1e-6)


def _vee(W):
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def test_arm_with_non_parallel_joints_is_refused():
    from drake_aerial.model.parameters import three_joint_parameters
    with pytest.raises(ValueError, match="every joint about joint 1's axis"):
        check_planar_arm(three_joint_parameters())


# A hover-to-hover move whose end-effector attitudes a level base allows (pitch about the
# joint axis and heading only); nothing but the law: no lag, delay, disturbance or error.
HOVER_TO_HOVER = """{
  trajectory: !WaypointTrajectory {times: [0.0, 2.5],
    positions: [[1.3639, 0.0, -0.0783], [1.6, 0.3, 0.2]],
    rpy: [[0.0, 0.0, 0.0], [0.0, 0.3, 0.5]]},
  joint_references: [{value: 0.5}],
  actuators: {lag_enabled: false, delay_enabled: false},
  disturbance: {enabled: false}, uncertainty: {enabled: false},
  controller: {ki: [0.0, 0.0, 0.0], lag_compensation_lead: 0.0},
  duration: 4.0, metrics_window_start: 3.5}"""


def test_quadrotor_converges_on_a_move_its_base_allows():
    series = run_platform(build_quadrotor_diagram(load_scenario(scenario_text=HOVER_TO_HOVER)))
    assert not series["diverged"]
    # It was driven: the base turned to the end effector's final heading (yaw 0.5 rad).
    assert series["base_rpy"][0, 2] == pytest.approx(0.0, abs=1e-9)
    assert series["base_rpy"][-1, 2] == pytest.approx(0.5, abs=1e-4)
    assert series["ee_position_error"].max() < 5e-3      # tracked along the move
    assert series["ee_attitude_error"].max() < 0.05
    assert series["ee_position_error"][-1] < 1e-4
    assert series["ee_attitude_error"][-1] < 1e-4
    values = error_metrics(series)  # over the scenario's window [3.5, 4] s
    assert values["ee_position_error_max_m"] < 1e-3


def test_compare_runs_each_platform_through_simulate_and_metrics():
    """compare's numbers are simulate's metrics of each platform's own closed loop (the
    same run, bit for bit); the quadrotor's run has no shape-law diagnostics, jumps or
    condition (28), and says why."""
    scenario = load_scenario(scenario_text="{duration: 0.5, metrics_window_start: 0.2}")
    results = compare(scenario)
    for name, closed_loop in (("paper", build_diagram(scenario)),
                              ("quadrotor", build_quadrotor_diagram(scenario))):
        result = simulate(scenario, closed_loop=closed_loop)
        series = time_series(result)
        values = metrics(result, series)
        mine = error_metrics(results[name])
        for key in COMPARED:
            if key != "wall_time_s":
                assert mine[key] == values[key], (name, key)
        np.testing.assert_array_equal(results[name]["ee_position_error"],
                                      series["ee_position_error"])
        assert ("xi_e" in series) == (name == "paper")
    quadrotor = results["quadrotor"]["metrics"]
    assert quadrotor["hybrid_jumps"] == 0 and quadrotor["condition_28"]["holds"] is None
    assert "shape law" in quadrotor["unavailable"]["condition_28"]
    assert results["paper"]["metrics"]["condition_28"]["holds"] is not None


def test_compare_command_writes_table_json_figures_and_refuses_bad_input(tmp_path):
    out = tmp_path / "out"
    run = subprocess.run(
        [sys.executable, "-m", "drake_aerial.cli", "compare", "--out", str(out),
         "--scenario_text", "{duration: 0.2, metrics_window_start: 0.1}"],
        capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    document = json.loads((out / "compare.json").read_text())
    assert set(document["platforms"]) == {"paper", "quadrotor"}
    for values in document["platforms"].values():
        assert values["ee_position_error_rms_m"] > 0 and values["sim_time_s"] == 0.2
    assert "quadrotor (Lee et al.)" in (out / "compare.md").read_text()
    for name in ("compare_ee_position_error.png", "compare_ee_attitude_error.png",
                 "compare_base_attitude.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    # A start given with joint 1's axis tilted (a roll): the thrust cannot hold it.
    bad = subprocess.run(
        [sys.executable, "-m", "drake_aerial.cli", "compare", "--out", str(tmp_path / "b"),
         "--scenario_text", "{initial_base_rpy: [0.1, 0.0, 0.0]}"], capture_output=True,
        text=True, timeout=120)
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "the quadrotor baseline starts level" in lines[0]
    assert "5.73 deg from horizontal" in lines[0] and "initial_base_rpy" in lines[0]
    assert not (tmp_path / "b").exists()


def test_the_thrust_force_is_the_locked_laws():
    """The baseline's translational feedback is the paper platform's locked law (39):
    its thrust force F = F_d - m g with F_d `locked_force`'s value at the same COM
    error, rate, integral and feed-forward, for configs with every ControllerConfig
    field drawn (a gain the law gains and the baseline does not read fails here)."""
    from drake_aerial.control.config import ControllerConfig
    from drake_aerial.control.locked import locked_force
    from drake_aerial.math.jet import Jet, rotation_about_axis
    from drake_aerial.model.layouts import command_layout
    from drake_aerial.quadrotor.config import QuadrotorConfig
    from drake_aerial.quadrotor.systems import GeometricController
    from helpers import random_config
    rng = np.random.default_rng(5)
    parameters = paper_parameters()
    m, g_W = parameters.total_mass, np.array([0.0, 0.0, -parameters.gravity])
    for _ in range(20):
        config = random_config(rng, ControllerConfig, parameters.n)
        controller = GeometricController(
            controller_parameters=parameters, config=config, quadrotor=QuadrotorConfig(),
            trim=np.zeros(command_layout(parameters.n).size))
        p_d = rng.normal(size=(5, 3))
        p_d[2, 2] += 5.0   # F_d - m g upward, away from Theorem 1's singularity
        p, p_dot, integral = rng.normal(size=3), rng.normal(size=3), 0.1 * rng.normal(size=3)
        R0l_d = rotation_about_axis([0.0, -1.0, 0.0], Jet.from_derivatives(
            [0.2, 0.3, -0.1]))
        F_d = locked_force(parameters, config, m=m, p=p, p_dot=p_dot, R_WB=np.eye(3),
                           w_WB_B=np.zeros(3), p_d=p_d, R0l_d=R0l_d, integral=integral)
        F = controller.thrust_force(p - p_d[0], p_dot - p_d[1], integral, p_d[2])
        # The same operations but the jet's saturation (series products): round-off.
        np.testing.assert_allclose(F, F_d.value - m * g_W, rtol=1e-14, atol=1e-12)


def test_the_baseline_flies_the_ideal_wrench_on_a_rotor_platform():
    """A rotor platform's rotors are tilted to make the paper platform's 2-D force; the
    baseline (one thrust along its z, full torque) flies the ideal wrench behind the
    scenario's actuators instead, and says so in one line: its diagram has no rotor
    systems where the paper platform's has them, and its plant is the same robot."""
    scenario = load_scenario(scenario_name="paper_rotors")
    quadrotor, paper = build_quadrotor_diagram(scenario), build_diagram(scenario)

    def names(closed_loop):
        return {system.get_name() for system in closed_loop.diagram.GetSystems()}
    assert "rotor_allocation" in names(paper)
    assert not {"rotor_allocation", "motors"} & names(quadrotor)
    assert quadrotor.resolved.platform is None and paper.resolved.platform is not None
    assert quadrotor.plant.num_positions() == paper.plant.num_positions()
    (note,) = quadrotor.notes
    assert "ideal wrench" in note and "6 rotors" in note and "\n" not in note
    assert build_quadrotor_diagram(load_scenario(scenario_name="paper")).notes == ()
