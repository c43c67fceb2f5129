"""Monte Carlo sweeps: what is sampled (and written out so that one sample reruns
exactly), the same records wherever the samples run (this process, worker processes,
dask), nothing lost or duplicated across a kill and --resume, failures recorded, and the
summary's quantiles."""

import io
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.scenario import load_scenario
from drake_aerial.experiments import sweep
from drake_aerial.experiments.sampling import Sweep, draw_samples, load_sweep
from drake_aerial.experiments.sweep_summary import flat_metrics, quantiles

CLI = [sys.executable, "-m", "drake_aerial.cli"]
SHORT = "{duration: 0.2, metrics_window_start: 0.1}"
#: Differ between runs of the same sample.
TIMING = ("wall_time_s", "realtime_factor")


def _sweep(out, *flags, samples=3):
    return ["sweep", "--out", str(out), "--samples", str(samples), "--scenario_text", SHORT,
            *flags]


def _records(out) -> list[dict]:
    """The records file's complete lines, in file order."""
    return [json.loads(line) for line in (out / "records.jsonl").read_text().split("\n")[:-1]]


def _comparable(record: dict) -> dict:
    """A record without its timings."""
    record = {k: v for k, v in record.items() if k not in TIMING}
    if record["metrics"] is not None:
        record["metrics"] = {k: v for k, v in record["metrics"].items() if k not in TIMING}
    return record


def _by_index(records) -> dict:
    return {r["index"]: _comparable(r) for r in records}


def test_a_sample_draws_within_its_ranges_and_does_not_depend_on_the_count():
    scenario = load_scenario()
    description = load_sweep(sweep_name="perturbed")
    three, five = draw_samples(scenario, description, 3), draw_samples(scenario,
                                                                       description, 5)
    assert [s.scenario_yaml for s in three] == [s.scenario_yaml for s in five[:3]]
    assert len({s.parameters["random_seed"] for s in five}) == 5
    for sample in five:
        p = sample.parameters
        assert np.all(np.abs(p["base_position_offset_m"]) <= 0.05)
        assert np.all(np.abs(p["base_rpy_offset_rad"]) <= np.radians(3) + 1e-15)
        assert np.all(np.abs(p["joint_offsets_rad"]) <= np.radians(3) + 1e-15)
        assert np.all(np.abs(np.subtract(p["inertia_factors"], 1)) <= 0.2)
        assert f"random_seed: {p['random_seed']}" in sample.scenario_yaml
    grid = load_sweep(sweep_text="{gains: [{name: k_xi, values: [10.0, 20.0]}, "
                                 "{name: kp, low: 30.0, high: 40.0}]}")
    drawn = draw_samples(scenario, grid, 4)
    assert [s.parameters["gains"]["k_xi"] for s in drawn] == [10.0, 20.0, 10.0, 20.0]
    assert all(30 <= s.parameters["gains"]["kp"] <= 40 for s in drawn)
    assert "kp: [%r, %r, %r]" % ((drawn[0].parameters["gains"]["kp"],) * 3) \
        in drawn[0].scenario_yaml


def test_serial_processes_and_dask_give_identical_records_and_a_sample_file_reruns_it(
        tmp_path):
    if not os.environ.get("CI"):  # CI installs the dask extra (.ci/run): it must run there
        pytest.importorskip("distributed")
    runs = {"serial": ["--workers", "1"], "processes": ["--workers", "2"],
            "dask": ["--dask_local", "2"]}
    records = {}
    for name, flags in runs.items():
        out = tmp_path / name
        assert main(_sweep(out, *flags)) == 0
        records[name] = _by_index(_records(out))
        assert sorted(records[name]) == [0, 1, 2]
    assert records["processes"] == records["serial"]
    assert records["dask"] == records["serial"]
    # drake-aerial simulate --scenario_file samples/NAME.yaml --scenario_name NAME:
    # the same run, the same metrics.
    record = records["serial"][2]
    rerun = tmp_path / "rerun"
    assert main(["simulate", "--out", str(rerun), "--scenario_file",
                 str(tmp_path / "serial" / "samples" / f"{record['name']}.yaml"),
                 "--scenario_name", record["name"]]) == 0
    values = json.loads((rerun / "metrics.json").read_text())
    assert _comparable({"metrics": values})["metrics"] == record["metrics"]
    summary = json.loads((tmp_path / "serial" / "summary.json").read_text())
    assert (summary["samples"], summary["ok"], summary["diverged"], summary["failed"]) \
        == (3, 3, 0, 0)
    assert sorted(p.name for p in (tmp_path / "serial" / "figures").iterdir()) == [
        "attitude_rms_vs_factors.png", "error_envelopes.png", "position_rms_vs_factors.png",
        "rms_histograms.png"]


def test_the_fused_controller_and_the_blocks_give_identical_records_and_series(
        tmp_path, capsys):
    """By default the sweep runs its samples on the fused controller; --blocks on the
    block diagram: the same records (but the timings) and the same series, bit for bit,
    and the same sample files (so --resume takes one for the other)."""
    records, series = {}, {}
    for name, flags in (("fused", ()), ("blocks", ("--blocks",))):
        out = tmp_path / name
        assert main(["sweep", "--out", str(out), "--samples", "3", "--workers", "1",
                     "--scenario_text", "{duration: 0.5, metrics_window_start: 0.2}",
                     *flags]) == 0
        records[name] = _by_index(_records(out))
        series[name] = {path.name: dict(np.load(path)) for path in (out / "series").iterdir()}
        assert "block diagram" not in capsys.readouterr().err
    assert sorted(records["fused"]) == [0, 1, 2]
    assert records["fused"] == records["blocks"]
    assert sorted(series["fused"]) == sorted(series["blocks"])
    for name, arrays in series["fused"].items():
        for key, values in arrays.items():
            assert np.array_equal(values, series["blocks"][name][key]), (name, key)
    for sample in (tmp_path / "fused" / "samples").iterdir():
        other = tmp_path / "blocks" / "samples" / sample.name
        assert sample.read_text() == other.read_text()


def test_a_sample_runs_on_the_fused_controller_unless_it_cannot_or_blocks_are_forced():
    paper = load_scenario()
    assert sweep.sample_implementation(paper) == "fused"
    assert sweep.sample_implementation(paper, "blocks") == "blocks"
    assert sweep.sample_implementation(load_scenario(scenario_name="wall_push")) == "blocks"
    (sample,) = draw_samples(paper, load_sweep(), 1)
    assert "implementation: blocks" in sample.scenario_yaml  # what the sample file says
    assert sweep._load_sample(sample.name, sample.scenario_yaml).controller.implementation \
        == "fused"  # what the worker runs
    assert sweep._load_sample(sample.name, sample.scenario_yaml, "blocks").controller \
        .implementation == "blocks"


def test_a_sweep_the_fused_controller_cannot_run_says_so_in_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), "--seeds", "0", "--workers", "1",
                 "--scenario_name", "paper_compensated", "--scenario_text", SHORT]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "block diagram" in line]
    assert lines == ["drake-aerial sweep: the samples run on the block diagram (the fused "
                     "controller does not run compensation (the wrench observer's "
                     "estimate))"]


def test_a_killed_sweep_resumes_with_every_sample_once_as_if_never_killed(tmp_path):
    samples = 8  # 0.2 s each: the kill comes after 2 records, well before the 8th
    reference = tmp_path / "reference"
    assert main(_sweep(reference, "--workers", "1", samples=samples)) == 0
    out = tmp_path / "out"
    process = subprocess.Popen([*CLI, *_sweep(out, "--workers", "1", samples=samples)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               start_new_session=True)
    deadline = time.monotonic() + 120
    while not ((out / "records.jsonl").exists()
               and len((out / "records.jsonl").read_bytes().splitlines()) >= 2):
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=30)
    kept = _records(out)
    assert 2 <= len(kept) < samples  # killed midway
    with open(out / "records.jsonl", "a") as f:  # and as if in mid-write of the next
        f.write('{"index": 5, "name": "sample_00')
    assert not (out / "summary.json").exists()
    # Without --resume the unfinished sweep is not thrown away.
    assert main(_sweep(out, "--workers", "2", samples=samples)) == 2
    assert _records(out)[:len(kept)] == kept
    assert main(_sweep(out, "--workers", "2", "--resume", samples=samples)) == 0
    resumed = _records(out)
    assert resumed[:len(kept)] == kept  # the kept records stay as they were
    assert sorted(r["index"] for r in resumed) == list(range(samples))  # each once
    assert _by_index(resumed) == _by_index(_records(reference))
    assert json.loads((out / "summary.json").read_text())["samples"] == samples
    sweep_json = json.loads((out / "sweep.json").read_text())
    assert [r["index"] for r in sweep_json] == list(range(samples))


def test_a_failing_sample_is_recorded_with_its_error_and_the_sweep_goes_on(
        tmp_path, monkeypatch, capsys):
    simulate = sweep._simulate

    def fails_for_seed_1(scenario):
        if scenario.random_seed == 1:
            raise RuntimeError("forced failure")
        return simulate(scenario)

    monkeypatch.setattr(sweep, "_simulate", fails_for_seed_1)
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), "--seeds", "0..2", "--workers", "1",
                 "--scenario_text", SHORT]) == 3
    assert capsys.readouterr().err.strip().splitlines()[-1] == "failed: seed_1"
    records = {r["name"]: r for r in _records(out)}
    assert [records[f"seed_{s}"]["status"] for s in range(3)] == ["ok", "failed", "ok"]
    failed = records["seed_1"]
    assert failed["error"] == "RuntimeError: forced failure" and failed["metrics"] is None
    assert "fails_for_seed_1" in failed["traceback"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] == 1 and summary["ok"] == 2
    assert summary["failed_samples"][0]["error"] == "RuntimeError: forced failure"
    assert summary["quantiles"]["ee_position_error_rms_m"]["count"] == 2
    # --seeds runs the scenario as `random_seed: S` does (its factors drawn from S).
    direct, _ = simulate(load_scenario(scenario_text=SHORT))  # seed 0
    assert _comparable({"metrics": direct})["metrics"] == \
        _comparable(records["seed_0"])["metrics"]


def test_a_sample_whose_worker_dies_is_recorded_as_failed():
    class DyingExecutor:
        def submit(self, fn, *args):
            from concurrent.futures import Future
            future = Future()
            future.set_exception(RuntimeError("worker process died"))
            return future

    samples = draw_samples(load_scenario(), Sweep(), 2)
    outcomes = list(sweep._outcomes(DyingExecutor(), 1, samples))
    assert [s.name for s, _ in outcomes] == ["sample_0000", "sample_0001"]
    assert all(o["status"] == "failed" and "worker process died" in o["error"]
               for _, o in outcomes)


@pytest.mark.parametrize("flags, message", [
    (["--samples", "0"], "--samples=0 must be at least 1"),
    (["--seeds", "3,1,3"], "--seeds lists seed 3 more than once"),
    (["--samples", "2", "--seeds", "0..1"], "--seeds and --samples exclude each other"),
    (["--samples", "2", "--workers", "2", "--dask_local", "2"],
     "--workers and --dask_local exclude each other"),
    (["--samples", "2", "--dask-local", "0"], "--dask_local=0 must be at least 1"),
    (["--samples", "2", "--workers", "0"], "--workers=0 must be at least 1"),
    (["--samples", "2", "--sweep_name", "nope"], "sweep 'nope'"),
    (["--samples", "2", "--sweep_text", "{gains: [{name: bogus}]}"],
     "sweep.gains[0].name='bogus' is not a controller setting"),
    (["--samples", "2", "--sweep_text", "{base_position: -1.0}"],
     "sweep.base_position=-1.0 must be >= 0"),
    (["--samples", "2", "--sweep_text", "{gains: [{name: kp, values: [-1.0]}]}"],
     "sample 'sample_0000'"),
])
def test_bad_sweep_flags_exit_2_with_one_line_and_nothing_written(tmp_path, capsys, flags,
                                                                   message):
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_resuming_another_sweep_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(_sweep(out, "--workers", "1", samples=1)) == 0
    before = (out / "records.jsonl").read_text()
    assert main(_sweep(out, "--workers", "1", "--resume", "--sweep_text", "{seed: 1}",
                       samples=1)) == 2
    assert "holds another sweep (sample sample_0000 differs)" in capsys.readouterr().err
    assert (out / "records.jsonl").read_text() == before


def test_quantiles_leave_out_diverged_and_failed_samples():
    records = [{"status": "ok", "metrics": {"ee_position_error_rms_m": float(v),
                                            "peak_command": {"tau_r_Nm": [v, None]}}}
               for v in range(101)]
    records += [{"status": "diverged", "metrics": {"ee_position_error_rms_m": 1e6}},
                {"status": "failed", "metrics": None}]
    table = quantiles(records)
    assert table["ee_position_error_rms_m"] == {"q05": 5.0, "q50": 50.0, "q95": 95.0,
                                                "max": 100.0, "count": 101}
    assert table["peak_command.tau_r_Nm[0]"]["max"] == 100.0
    assert table["peak_command.tau_r_Nm[1]"]["count"] == 0
    assert "seed" not in flat_metrics({"seed": 3, "hybrid_jumps": 0})


def test_progress_lines_when_not_a_terminal(monkeypatch):
    monkeypatch.setattr(sweep, "PROGRESS_PERIOD", 0.0)
    stream = io.StringIO()
    progress = sweep.Progress(4, 1, stream)
    progress.update({"status": "failed"})
    progress.update({"status": "ok"})
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("sweep: 2/4 samples done, 1 failed, 0 diverged, ")
    assert lines[1].startswith("sweep: 3/4 samples done, 1 failed, 0 diverged, ")
    assert "ETA" in lines[1]
