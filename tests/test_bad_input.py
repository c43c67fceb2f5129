"""Bad input, across the four subcommands and the Python API: one line naming the cause,
exit 2, no traceback, nothing written."""

import copy
import math

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.scenario import Scenario, load_scenario
from drake_aerial.simulation.diagram import build_diagram, scenario_difference
from drake_aerial.simulation.run import simulate
from helpers import assert_bad_input

DROP = ("{trajectory: !WaypointTrajectory {times: [0, 1], positions: [[0.35, 0, 0], "
        "[0.35, 0, -3]], rpy: [[0, 0, 0], [0, 0, 0]]}, initial_base_position: [0, 0, 0], "
        "initial_joints: [-0.2, 0.2], duration: 1.0}")
# The end effector rolled by pi with r2 = 0: link 1's axis points along -z1 (Lemma 1).
TILT = ("{trajectory: !WaypointTrajectory {times: [0, 1], positions: [[0.35, 0, 0], "
        "[0.35, 0, 0]], rpy: [[3.141592653589793, 0, 0], [3.141592653589793, 0, 0]]}, "
        "joint_references: [{value: 0.0}], initial_base_position: [0, 0, 0], duration: 1.0}")

SCENARIO_TEXT = [
    ("{simulator_config: {max_step_size: 0}}", "simulator_config.max_step_size=0.0"),
    ("{simulator_config: {max_step_size: -1}}", "simulator_config.max_step_size=-1.0"),
    ("{simulator_config: {integration_scheme: bogus}}", "integration_scheme='bogus'"),
    ("{simulator_config: {accuracy: -1}}", "simulator_config.accuracy=-1.0"),
    ("{simulator_config: {target_realtime_rate: -1}}", "target_realtime_rate=-1.0"),
    ("{actuators: {delay: .inf}}", "actuators.delay=inf must be finite"),
    ("{actuators: {lag_time_constant: -1}}", "actuators.lag_time_constant=-1.0"),
    ("{disturbance: {amplitude: [.nan, 2, 2, .2, .2, .2, .1]}}",
     "disturbance.amplitude[0] is NaN"),
    ("{disturbance: {amplitude: [1, 2]}}", "disturbance.amplitude=[1.0, 2.0] needs 6 + n"),
    ("{disturbance: {sample_interval: 0}}", "disturbance.sample_interval=0.0"),
    ("{initial_joints: [.nan, 0.5]}", "initial_joints[0] is NaN"),
    ("{initial_joints: [0.5]}", "initial_joints has 1 entries"),
    ("{initial_base_rpy: [0, 0]}", "initial_base_rpy=[0.0, 0.0] must be a 3-vector"),
    ("{random_seed: 4294967296}", "random_seed=4294967296 must be in [0, 2^32 - 1]"),
    ("{random_seed: -1}", "random_seed=-1"),
    ("{random_seed: 1.5}", "random_seed"),
    ("{controller: {kp: [.nan, 1, 1]}}", "controller.kp[0] is NaN"),
    ("{controller: {kv: [1, 1]}}", "controller.kv=[1.0, 1.0] must be 3 positive gains"),
    ("{controller: {kp: abc}}", "scenario_text:1: controller.kp: must be a list"),
    ("{controller: {k_xi: .nan}}", "controller.k_xi is NaN"),
    ("{controller: {control_period: -0.001}}", "controller.control_period=-0.001"),
    ("{controller: {delta: 4}}", "controller.delta=4.0 must be in (0, pi)"),
    ("{controller: {delta: 0.0}}", "controller.delta=0.0 must be in (0, pi)"),
    ("{controller: {k_r: [1, 2, 3]}}", "controller.k_r"),
    ("{controller: {control_period: 0.0}}", "controller.ki_r needs controller.control_period"),
    ("{controller: {control_period: 0.0, ki_r: [0.0]}}", "actuators.delay=0.0015 needs"),
    ("{trajectory: !ScrewTrajectory {radius: .nan}}", "trajectory.radius is NaN"),
    ("{trajectory: !WaypointTrajectory {times: [0, 0]}}", "trajectory.times=[0.0, 0.0]"),
    ("{joint_references: [{value: .nan}]}", "joint_references[0].value is NaN"),
    ("{trajectory: !PoseKnots {positions: [[.nan, 0, 0], [0, 0, 0]], "
     "rpy: [[0, 0, 0], [0, 0, 0]]}}", "trajectory.positions[0][0] is NaN"),
    ("{trajectory: !PoseKnots {rpy: [[0, 0, 0]]}}",
     "trajectory.rpy must hold one finite 3-vector per knot (2)"),
    ("{trajectory: !PoseKnots {times: [0, 1, 2], positions: [[1.3, 0, 0], "
     "[1.4, 0, 0], [1.5, 0, 0]], rpy: [[0, 0, 0], [0, 0, 1], [1, 0, 0]]}}",
     "the rotation trajectory is only C^0 at its knot t=1 s (between segments 0 and 1)"),
    ("{duration: 3.0, trajectory: !PoseKnots {times: [0, 2], positions: [[1.3, 0, 0], "
     "[1.4, 0, 0]], rpy: [[0, 0, 0], [0, 0, 0]]}}", "ends at t=2 s, inside the run [0, 3] s"),
    ("{duration: .inf}", "duration=inf must be finite"),
    ("{duration: 0}", "duration=0.0 must be positive"),
    ("{duration: 1e9}", "duration=1000000000.0 is beyond 100000 s"),
    ("{duration: 1e4, log_period: 1.0, disturbance: {sample_interval: 1e-4}}",
     "disturbance samples"),
    ("{log_period: -1}", "log_period=-1.0"),
    ("{metrics_window_start: -1}", "metrics_window_start=-1.0"),
    ("{uncertainty: {factors: [1, 2]}}", "uncertainty.factors needs 4 (n + 1) = 12"),
    ("{uncertainty: {range: .nan}}", "uncertainty.range is NaN"),
    ("{uncertainty: {range: 1.5}}", "uncertainty.range=1.5"),
    ("{model: nope}", "model='nope' is not a shipped model"),
    ("{bogus_key: 1}", "bogus_key"),
]


@pytest.mark.parametrize("text, message", SCENARIO_TEXT)
def test_bad_scenario_field_in_simulate(tmp_path, capsys, text, message):
    out = tmp_path / "out"
    assert_bad_input(capsys, main, ["simulate", "--out", str(out), "--scenario_text", text],
                     message, out)


@pytest.mark.parametrize("command", ["plan", "diagram", "sweep"])
@pytest.mark.parametrize("text, message", [
    ("{controller: {kp: [.nan, 1, 1]}}", "controller.kp[0] is NaN"),
    ("{simulator_config: {max_step_size: 0}}", "simulator_config.max_step_size=0.0"),
    ("{random_seed: 4294967296}", "random_seed=4294967296"),
])
def test_bad_scenario_field_in_other_commands(tmp_path, capsys, command, text, message):
    out = tmp_path / "out"
    assert_bad_input(capsys, main, [command, "--out", str(out), "--scenario_text", text],
                     message, out)


@pytest.mark.parametrize("argv, message", [
    (["plan", "--time_step", "-1"], "time_step=-1.0"),
    (["plan", "--time_step", "nan"], "time_step=nan"),
    (["plan", "--scenario_text", DROP], "the net force F_d - m g"),
    (["plan", "--scenario_text", TILT], "Lemma 1"),
    (["simulate", "--scenario_name", "nope"], "no scenario 'nope'"),
    (["simulate", "--scenario_file", "/nonexistent.yaml"], "/nonexistent.yaml"),
    (["sweep", "--seeds", "5..1"], "--seeds"),
    (["sweep", "--seeds", "a..b"], "--seeds"),
    (["sweep", "--seeds", "4294967296"], "4294967296"),
    (["sweep", "--seeds", "0..3", "--jobs", "0"], "--workers=0"),  # --jobs: old name
])
def test_bad_flags(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert_bad_input(capsys, main, argv + ["--out", str(out)], message, out)


@pytest.mark.parametrize("command", ["simulate", "plan", "diagram", "sweep"])
def test_unusable_output_folder(tmp_path, capsys, command):
    blocker = tmp_path / "file"
    blocker.write_text("in the way")
    assert main([command, "--out", str(blocker / "out"), "--scenario_text",
                 "{duration: 0.05}"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert blocker.read_text() == "in the way"


def test_python_api_rejects_what_is_not_a_scenario():
    with pytest.raises(TypeError, match="build_diagram needs a Scenario.*got str"):
        build_diagram("paper")
    with pytest.raises(TypeError, match="simulate needs a Scenario"):
        simulate({"duration": 1.0})
    with pytest.raises(ValueError, match="duration is NaN"):
        build_diagram(Scenario(duration=math.nan))
    with pytest.raises(ValueError, match=r"initial_joints\[1\] is NaN"):
        build_diagram(Scenario(initial_joints=np.array([0.1, np.nan])))


def test_simulate_rejects_a_closed_loop_of_another_scenario():
    scenario = load_scenario(scenario_text="{duration: 0.01}")
    other = build_diagram(load_scenario(scenario_text="{duration: 0.01, random_seed: 3}"))
    with pytest.raises(ValueError, match="differs from the one the closed loop was built from "
                       "\\(in random_seed\\)"):
        simulate(scenario, closed_loop=other)
    with pytest.raises(TypeError, match="closed_loop must be a closed loop from build_diagram"):
        simulate(scenario, closed_loop=other.diagram)


def test_a_scenario_changed_after_the_build_is_named_by_its_field_however_small_the_change():
    scenario = load_scenario(scenario_text="{duration: 0.01}")
    built = build_diagram(scenario).resolved.source
    assert scenario_difference(built, copy.deepcopy(scenario)) is None
    scenario.initial_joints[1] = math.nextafter(scenario.initial_joints[1], math.inf)
    assert scenario_difference(built, scenario) == "initial_joints[1]"
    scenario = copy.deepcopy(built)
    scenario.controller.kp[2] *= 1.0 + 2.0 ** -52
    assert scenario_difference(built, scenario) == "controller.kp[2]"


def test_one_seed_range():
    from drake_aerial import cli, scenario
    assert cli.MAX_SEED == scenario.MAX_SEED


def test_a_drake_failure_mid_run_is_one_line(tmp_path, capsys, monkeypatch):
    from drake_aerial.control import shape_kernel

    def fail(*args, **kwargs):   # raised inside the running simulation
        raise RuntimeError("Integrator failed to take a step\n of the minimum size")

    monkeypatch.setattr(shape_kernel, "shape_tick_on_model", fail)
    out = tmp_path / "out"
    assert main(["simulate", "--out", str(out), "--scenario_text", "{duration: 0.05}"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["drake-aerial simulate: failed: Integrator failed to take a step of the "
                   "minimum size"]
    assert not out.exists()
