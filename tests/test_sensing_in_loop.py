"""Sensing in the closed loop (the scenario's ``sensors``): off, it adds nothing (the
golden graph); on, every law and observer reads the estimate and the truth stays for the
metrics; on ideal sensors the loop tracks as on the truth; the estimation metrics and
figure exist; a bad ``sensors:`` block is one line, exit 2."""

import json
import math
import os

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.figures import write_figures
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate
from helpers import assert_bad_input
from loop_graphs import DATA, build, graph, stored

GOLDEN = json.loads(DATA.read_text())
#: Sensors without noise, latency or bias, and encoders of 32 bits (1.5 nrad): what is
#: left between the estimate and the truth is the filter's discretization and the
#: estimate's own timing (the held gyroscope sample, the joints' filter).
IDEAL = ("{sensors: {imu: {gyro_noise_density: 0.0, gyro_bias_random_walk: 0.0, "
         "accel_noise_density: 0.0, accel_bias_random_walk: 0.0}, pose_sensor: "
         "{latency_periods: 0, position_noise_m: 0.0, attitude_noise_rad: 0.0}, "
         "joint_encoders: {bits: 32}, estimator: {joint_filter_bandwidth_hz: 1000.0, "
         "assumed_noise: {}}}}")
ESTIMATION_KEYS = ("estimation_position_error_rms_m", "estimation_attitude_error_rms_rad",
                   "nees_mean")


def _golden(case: str) -> dict:
    golden = stored(GOLDEN, case)
    return {"systems": golden["systems"], "loggers": golden["loggers"],
            "connections": golden["connections"]}


def _graph(built) -> dict:
    found = graph(built)
    return {**found, "connections": sorted(found["connections"])}


@pytest.mark.parametrize("name", ["paper", "wall_push"])
def test_sensors_null_is_the_golden_graph(name):
    assert _graph(build(name, "{sensors: null}")) == _golden(name)


def test_on_sensors_the_laws_and_observers_read_the_estimate():
    connections = set(graph(build("wall_push_sensed"))["connections"])
    estimate = "state_estimator:estimated_state"
    assert {f"{estimate} -> controller:plant_state",
            f"{estimate} -> wrench_observer:plant_state",
            "plant:state -> log_plant_state:data",
            "plant:state -> pose_sensor:plant_state",
            "plant:state -> joint_encoders:plant_state",
            "imu:imu_sample -> state_estimator:imu_sample"} <= connections
    assert "plant:state -> controller:plant_state" not in connections
    assert "plant:state -> wrench_observer:plant_state" not in connections


def test_on_ideal_sensors_the_loop_tracks_as_on_the_truth():
    """The estimator's discretization error at 1 kHz (test_state_estimator: 0.29 um,
    5.8 um/s, 1.2 urad with exact poses at 120 Hz) is far below what the EE metrics
    resolve; the estimate also carries the base's angular velocity from the gyroscope
    sample held up to one IMU period, and the joints' rates from the encoders' backward
    difference (0.49 ms late), which the true-state loop does not have. No bound on the
    EE error follows from the discretization alone through this loop (its start's
    transient amplifies a timing change), so the comparison is acceptance c's target:
    within 1.5 times the truth's RMS, both ways."""
    truth = simulate(load_scenario(scenario_name="paper"))
    sensed = simulate(load_scenario(scenario_name="paper", scenario_text=IDEAL))
    values = {}
    for name, result in (("truth", truth), ("sensed", sensed)):
        assert not result.diverged and result.sim_time == pytest.approx(10.0)
        values[name] = metrics(result, time_series(result))
    for key in ("ee_position_error_rms_m", "ee_attitude_error_rms_rad"):
        ratio = values["sensed"][key] / values["truth"][key]
        assert 1.0 / 1.5 <= ratio <= 1.5, (key, ratio)
    for key in ESTIMATION_KEYS:
        assert math.isfinite(values["sensed"][key]), key
        assert key not in values["truth"]
    # Exact poses at 120 Hz: the position estimate an order of magnitude finer than the
    # realistic motion capture's 1 mm (measured 24 um on seed 0: more than the smooth
    # motion's 0.29 um of test_state_estimator, for the disturbance's steps, which the
    # IMU's line through two samples cannot follow).
    assert values["sensed"]["estimation_position_error_rms_m"] < 1e-4


def test_the_estimation_metrics_and_figure_of_paper_sensed(tmp_path):
    """Realistic sensors: finite estimation metrics of the order of the motion capture's
    1 mm and 0.2 deg (the filter averages them: below each), the series and the figure."""
    result = simulate(load_scenario(scenario_name="paper_sensed",
                                    scenario_text="{duration: 3.5}"))
    series = time_series(result)
    values = metrics(result, series)
    assert not values["diverged"]
    for key in ESTIMATION_KEYS:
        assert values[key] is not None and math.isfinite(values[key]), key
    assert values["estimation_position_error_rms_m"] < 1e-3
    assert values["estimation_attitude_error_rms_rad"] < math.radians(0.2)
    assert series["estimation_std"].shape == (len(series["t"]), 15)
    assert np.all(np.isfinite(series["estimation_nees"][1:]))
    paths = write_figures(series, tmp_path)
    assert (tmp_path / "fig12_estimation.png") in paths


@pytest.mark.parametrize("text, message", [
    ("{sensors: {imu: {rate: 5}}}", "sensors.imu: the field 'rate' is not one of ImuConfig"),
    ("{sensors: {imu: {rate_hz: -1}, joint_encoders: {}, estimator: {}}}",
     "sensors.imu.rate_hz=-1.0"),
    ("{sensors: {imu: {}}}", "sensors.joint_encoders is null"),
    ("{sensors: {imu: {}, joint_encoders: {}}}", "sensors.estimator is null"),
    ("{sensors: {imu: {gyro_noise_density: 0.0}, joint_encoders: {}, estimator: {}}}",
     "sensors.imu.gyro_noise_density=0.0: the estimator's noise model"),
    ("{sensors: {imu: {}, joint_encoders: {}, estimator: {assumed_noise: "
     "{position_noise_m: 0.0}}}}", "sensors.estimator.assumed_noise.position_noise_m=0.0"),
    ("{sensors: {imu: {}, pose_sensor: {rate_hz: 2000}, joint_encoders: {}, estimator: {}}}",
     "sensors.pose_sensor.rate_hz=2000.0 must be below sensors.imu.rate_hz"),
    ("{sensors: {imu: {}, joint_encoders: {}, estimator: {}}, controller: "
     "{control_period: 0.0, ki_r: [0.0, 0.0]}, actuators: {delay: 0}}",
     "sensors needs controller.control_period > 0"),
])
def test_a_bad_sensors_block_is_one_line_exit_2(tmp_path, capsys, text, message):
    out = tmp_path / "out"
    assert_bad_input(capsys, main, ["simulate", "--out", str(out), "--scenario_text", text],
                     message, out)


def test_a_run_the_shape_law_stops_on_its_estimate_is_diverged():
    """With the joints' filter at the estimator's default 30 Hz (10.6 ms of rate lag) the
    paper's start is lost: the shape law stops the run on the estimate it reads, and the
    run is diverged although the truth may not have left the bounds yet."""
    result = simulate(load_scenario(scenario_name="paper", scenario_text=(
        "{duration: 2.0, sensors: {imu: {}, pose_sensor: {}, joint_encoders: {}, "
        "estimator: {joint_filter_bandwidth_hz: 30.0}}}")))
    assert result.sim_time < 2.0 and result.diverged


def test_the_quadrotor_baseline_flies_on_the_same_sensors():
    """`compare` on a sensed scenario: the baseline's controller reads the estimate too."""
    from drake_aerial.quadrotor.diagram import build_quadrotor_diagram
    built = build_quadrotor_diagram(load_scenario(scenario_name="paper_sensed"))
    connections = set(graph(built)["connections"])
    assert "state_estimator:estimated_state -> geometric_controller:plant_state" in connections
    assert "plant:state -> geometric_controller:plant_state" not in connections


def test_on_a_model_file_with_a_base_frame_off_the_com_the_estimate_is_shifted_to_c():
    """hexarotor_arm's controllers read the state of C: the estimate (of B) goes through
    controller_base_frame, as the true state did, and the IMU reads the file's base
    body."""
    built = build("hexarotor_arm", "{sensors: {imu: {}, pose_sensor: {}, "
                  "joint_encoders: {}, estimator: {joint_filter_bandwidth_hz: 1000.0}}}")
    connections = set(graph(built)["connections"])
    assert {"state_estimator:estimated_state -> controller_base_frame:plant_state",
            "controller_base_frame:state -> controller:plant_state"} <= connections
    assert "plant:state -> controller_base_frame:plant_state" not in connections


SLOW = os.environ.get("DRAKE_AERIAL_SLOW_TESTS") == "1"


def _seed_metrics(name: str, seed: int) -> dict:
    result = simulate(load_scenario(scenario_name=name,
                                    scenario_text="{random_seed: %d}" % seed))
    return metrics(result, time_series(result))


@pytest.mark.skipif(not SLOW, reason="20 runs of 10 s: set DRAKE_AERIAL_SLOW_TESTS=1")
@pytest.mark.parametrize("seed", range(10))
def test_paper_sensed_tracks_within_one_and_a_half_times_paper(seed):
    """Acceptance c: no divergence, and the EE position RMS within 1.5 times `paper`'s on
    the same seed (the same disturbance and model error)."""
    sensed, truth = _seed_metrics("paper_sensed", seed), _seed_metrics("paper", seed)
    assert not sensed["diverged"]
    assert sensed["ee_position_error_rms_m"] <= 1.5 * truth["ee_position_error_rms_m"]


@pytest.mark.skipif(not SLOW, reason="5 runs of 11 s: set DRAKE_AERIAL_SLOW_TESTS=1")
@pytest.mark.parametrize("seed", range(5))
def test_wall_push_sensed_keeps_contact(seed):
    """Acceptance d: the contact kept through the press, no divergence."""
    values = _seed_metrics("wall_push_sensed", seed)
    assert not values["diverged"] and not values["force_task"]["contact_lost"]
