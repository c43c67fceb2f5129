"""Sweeps over sensor quality (Sweep.sensors): the factors' parsing and its one-line
refusals, every sample's scenario carrying its factor values (read back from the built
diagram's sensors), and a tiny sweep that runs and reports them."""

import json
import math

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.experiments.sampling import draw_samples, load_sweep
from drake_aerial.experiments.sensor_factors import read_value
from drake_aerial.experiments.sweep import _load_sample
from drake_aerial.scenario import load_scenario
from drake_aerial.sensing.joint_filter import alpha_beta_gains
from drake_aerial.simulation.diagram import build_diagram, scenario_difference
from drake_aerial.validation import BadInputError


def _sensing(text: str):
    return load_sweep(sweep_name="sensing", sweep_text=text)


def test_the_shipped_sensing_sweep_sets_one_factor_per_sample_and_nothing_else():
    scenario = load_scenario(scenario_name="paper_sensed")
    sweep = load_sweep(sweep_name="sensing")
    count = sum(len(s.values) for s in sweep.sensors)
    samples = draw_samples(scenario, sweep, count + 1)
    assert samples[count].scenario_yaml.replace(samples[count].name, "x") == \
        samples[0].scenario_yaml.replace(samples[0].name, "x")  # the grid cycles
    expected = [(s, v) for s in sweep.sensors for v in s.values]
    for sample, (sampling, entry) in zip(samples, expected):
        run = _load_sample(sample.name, sample.scenario_yaml)
        assert sample.parameters["sensor_entries"] == {sampling.name: entry}
        own = read_value(scenario.sensors, sampling.name)
        want = entry * own if sampling.scale else entry
        assert read_value(run.sensors, sampling.name) == want
        assert sample.parameters["sensors"] == {sampling.name: want}
        # Everything else is the scenario's: its seed, its model error, its start.
        setback = _load_sample(sample.name, sample.scenario_yaml)
        parent, leaf = sampling.name.rsplit(".", 1) if "." in sampling.name else ("", "")
        node = setback.sensors
        for part in parent.split("."):
            node = getattr(node, part)
        setattr(node, leaf, read_value(scenario.sensors, sampling.name))
        setback.uncertainty.factors = []  # paper_sensed draws them from its seed
        # The sweep runs a sample on the fused controller where it can (test_sweep.py).
        setback.controller.implementation = scenario.controller.implementation
        assert scenario_difference(scenario, setback) is None, sampling.name


@pytest.mark.parametrize("text, message", [
    ("{sensors: [{name: pose_sensor.bogus, values: [1.0]}]}",
     "sweep.sensors[0].name='pose_sensor.bogus': 'bogus' is not a field of "
     "sensors.pose_sensor"),
    ("{sensors: [{name: lidar.rate_hz, values: [1.0]}]}",
     "'lidar' is not a field of sensors"),
    ("{sensors: [{name: estimator.assumed_noise, values: [1.0]}]}",
     "is not a number of the sensors"),
    ("{sensors: [{name: imu.rate_hz.x, values: [1.0]}]}", "is a number, it has no fields"),
    ("{sensors: [{name: joint_encoders.bits, values: [6.5]}]}",
     "value 6.5 is not a whole number"),
    ("{sensors: [{name: joint_encoders.bits, scale: true, values: [2.0]}]}",
     "a whole-number field takes values, not scale: true"),
    ("{sensors: [{name: imu.rate_hz, values: []}]}", "values must list at least one value"),
    ("{sensors: [{name: imu.rate_hz, values: [.nan]}]}", "sweep.sensors[0].values[0] is NaN"),
    ("{sensors: [{name: imu.rate_hz, values: [100.0, 100.0]}]}", "repeat an entry"),
    ("{sensor_design: random}", "sweep.sensor_design='random' is not one of product, "
     "one_at_a_time"),
])
def test_bad_sensor_factors_are_refused_in_one_line(text, message):
    with pytest.raises(BadInputError) as caught:
        _sensing(text)
    assert message in str(caught.value) and "\n" not in str(caught.value)


@pytest.mark.parametrize("scenario_name, text, message", [
    ("paper", "{sensors: [{name: imu.rate_hz, values: [500.0]}]}",
     "the scenario has no sensors"),
    ("paper_sensed",
     "{sensors: [{name: estimator.assumed_noise.gyro_noise_density, values: [1.0]}]}",
     "the scenario has no sensors.estimator.assumed_noise"),
    # A value the scenario refuses names the sample and the field.
    ("paper_sensed", "{sensors: [{name: imu.rate_hz, values: [100.0]}]}",
     "sample 'sample_0000': sensors.pose_sensor.rate_hz=120.0 must be below "
     "sensors.imu.rate_hz=100.0"),
    ("paper_sensed", "{sensors: [{name: pose_sensor.latency_periods, values: [-1]}]}",
     "sensors.pose_sensor.latency_periods=-1 must be a whole number"),
])
def test_factors_the_scenario_cannot_take_are_refused(scenario_name, text, message):
    with pytest.raises(BadInputError) as caught:
        draw_samples(load_scenario(scenario_name=scenario_name),
                     load_sweep(sweep_name="seeds_and_factors", sweep_text=text), 1)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_a_samples_diagram_carries_its_factor_values():
    """A product point of five factors, read back from the systems built from the
    sample's YAML file: the IMU's sampling period as Drake declares it, the motion
    capture's latency and noise, the encoders' resolution, the joint filter's gains."""
    scenario = load_scenario(scenario_name="paper_sensed")
    sweep = load_sweep(sweep_name="seeds_and_factors", sweep_text=(
        "{sensors: [{name: imu.rate_hz, values: [500.0]}, "
        "{name: pose_sensor.latency_periods, values: [3]}, "
        "{name: pose_sensor.position_noise_m, scale: true, values: [10.0]}, "
        "{name: joint_encoders.bits, values: [10]}, "
        "{name: estimator.joint_filter_bandwidth_hz, values: [200.0]}]}"))
    sample, = draw_samples(scenario, sweep, 1)
    assert sample.parameters["sensors"] == {
        "imu.rate_hz": 500.0, "pose_sensor.latency_periods": 3,
        "pose_sensor.position_noise_m": 10.0 * scenario.sensors.pose_sensor.position_noise_m,
        "joint_encoders.bits": 10, "estimator.joint_filter_bandwidth_hz": 200.0}
    diagram = build_diagram(_load_sample(sample.name, sample.scenario_yaml)).diagram
    imu = diagram.GetSubsystemByName("imu").GetSubsystemByName("sampler")
    assert imu.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 1.0 / 500.0
    pose = diagram.GetSubsystemByName("pose_sensor")
    assert pose.model.config.latency_periods == 3
    assert pose.model.config.position_noise_m == 10.0 * 1e-3
    encoders = diagram.GetSubsystemByName("joint_encoders")
    assert encoders.resolution == 2.0 * math.pi / 2.0**10
    joints = diagram.GetSubsystemByName("state_estimator").joints
    assert (joints.alpha, joints.beta) == alpha_beta_gains(
        200.0, scenario.controller.control_period)


def test_a_tiny_sensing_sweep_runs_and_reports_its_factors(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["sweep", "--out", str(out), "--samples", "2", "--workers", "1",
                   "--scenario_name", "paper_sensed",
                   "--scenario_text", "{duration: 1.0, metrics_window_start: 0.5}",
                   "--sweep_name", "sensing", "--sweep_text",
                   "{sensors: [{name: pose_sensor.latency_periods, values: [1, 4]}]}"])
    assert status == 0
    printed = capsys.readouterr().out
    rows = [line for line in printed.splitlines()
            if line.startswith("| pose_sensor.latency_periods |")]
    assert [row.split("|")[2].strip() for row in rows] == ["1", "4"]
    assert all(row.rstrip().endswith("| no |") for row in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sensor_factors"]["edges"] == {"pose_sensor.latency_periods": None}
    records = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    assert sorted(r["parameters"]["sensors"]["pose_sensor.latency_periods"]
                  for r in records) == [1, 4]
    for record in records:
        assert np.isfinite(record["metrics"]["nees_mean"])
    assert (out / "figures" / "error_vs_sensor_factors.png").stat().st_size > 0


def test_a_sensing_samples_file_reruns_it(tmp_path):
    """A sample's YAML file, run by `simulate`, gives its record's metrics."""
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), "--samples", "2", "--workers", "1",
                 "--scenario_name", "paper_sensed",
                 "--scenario_text", "{duration: 0.5, metrics_window_start: 0.25}",
                 "--sweep_name", "sensing", "--sweep_text",
                 "{sensors: [{name: estimator.joint_filter_bandwidth_hz, "
                 "values: [1000.0, 200.0]}]}"]) == 0
    record = [json.loads(line) for line in
              (out / "records.jsonl").read_text().splitlines()
              if json.loads(line)["name"] == "sample_0001"][0]
    assert record["parameters"]["sensors"] == {"estimator.joint_filter_bandwidth_hz": 200.0}
    rerun = tmp_path / "rerun"
    assert main(["simulate", "--scenario_file", str(out / "samples" / "sample_0001.yaml"),
                 "--scenario_name", "sample_0001", "--out", str(rerun)]) == 0
    metrics = json.loads((rerun / "metrics.json").read_text())
    for key in ("ee_position_error_rms_m", "ee_attitude_error_rms_rad", "nees_mean"):
        assert metrics[key] == record["metrics"][key], key


def test_plan_names_the_gains_the_sensors_limit_only_with_sensors(tmp_path, capsys):
    assert main(["plan", "--scenario_name", "paper_sensed", "--out",
                 str(tmp_path / "sensed")]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if "sensors" in line]
    assert len(lines) == 2
    assert lines[0].startswith("  sensors limit the joint 2 gains most (k_r 2, k_rdot 0.08")
    assert "joint_filter_bandwidth_hz >= " in lines[0]
    assert lines[1].startswith("  sensors: the attitude gains (k_xi 20, k_omega 3")
    assert "sensors.imu.rate_hz >= " in lines[1]
    assert main(["plan", "--scenario_name", "paper", "--out", str(tmp_path / "truth")]) == 0
    assert "sensors" not in capsys.readouterr().out


def test_the_spectral_line_of_a_sinusoid_is_its_frequency_and_rms():
    """A 21 Hz sinusoid of amplitude 0.1 rad on a slow drift, 1 kHz over whole periods:
    the line is 21 Hz (to the 1/T = 0.1 Hz resolution) and its RMS 0.1 / sqrt(2)."""
    from drake_aerial.experiments.sensing_summary import spectral_line
    t = np.arange(0.0, 13.0, 1e-3)
    error = 0.1 * np.sin(2 * np.pi * 21.0 * t) + 0.01 * t
    line, rms = spectral_line({"t": t, "ee_attitude_error": error}, [3.0, 13.0 - 1e-3])
    assert abs(line - 21.0) <= 0.1
    assert rms == pytest.approx(0.1 / math.sqrt(2.0), rel=0.02)


def test_the_edge_is_the_first_diverged_value_in_the_sweeps_order():
    from drake_aerial.experiments.sensing_summary import edges, factor_table

    def record(name, value, status):
        return {"name": name, "status": status, "metrics": None if status != "ok" else {
            "ee_position_error_rms_m": 0.02, "ee_attitude_error_rms_rad": 0.02},
            "parameters": {"sensor_entries": {"joint_encoders.bits": value},
                           "sensors": {"joint_encoders.bits": value}}}
    records = [record("a", 10, "ok"), record("b", 6, "ok"), record("c", 5, "diverged"),
               record("d", 4, "diverged")]
    assert edges(records) == {"joint_encoders.bits": 5}
    table = factor_table(records)
    assert len(table) == 2 + 4 and table[4].startswith("| joint_encoders.bits | 5 | n/a")
