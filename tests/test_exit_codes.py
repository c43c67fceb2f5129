"""Exit codes and strict JSON: a diverging run exits 3 with its outputs written, metrics
that cannot be computed are null with the reason printed, and the sweep's seeds and jobs
are checked (exit 2) and its interruption is quiet (exit 130)."""

import contextlib
import glob
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drake_aerial import atomic, cli
from drake_aerial.cli import main
from drake_aerial.scenario import load_scenario
from drake_aerial.experiments import executors, sweep
from drake_aerial.experiments.sampling import seed_samples
from drake_aerial.simulation.outputs import metrics, summary_table, time_series, write_outputs
from drake_aerial.simulation.run import simulate

CLI = [sys.executable, "-m", "drake_aerial.cli"]
# k_omega = 1e4 against the 1024 Hz sampled attitude loop: the base spins up past the
# divergence bound within 2 ms, inside the first log period (one logged sample).
DIVERGING = "{duration: 0.3, controller: {k_omega: 10000.0}}"


def _strict(text: str):
    """json.loads that rejects NaN and Infinity tokens."""
    def reject(token):
        raise ValueError(f"non-strict JSON token {token}")
    return json.loads(text, parse_constant=reject)


def test_a_diverging_run_exits_3_and_its_outputs_say_so(tmp_path):
    out = tmp_path / "out"
    result = subprocess.run([*CLI, "simulate", "--out", str(out), "--scenario_text",
                             DIVERGING], capture_output=True, text=True, timeout=120)
    assert result.returncode == 3, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().startswith("the run diverged at t = ")
    values = _strict((out / "metrics.json").read_text())
    assert values["diverged"] is True and values["sim_time_s"] < 0.01
    # One logged sample: condition (28) cannot be differentiated, and says why.
    assert values["condition_28"]["half_max_eig_M_f_dot"] is None
    assert "too few to differentiate" in values["unavailable"]["condition_28"]
    assert "too few to differentiate" in result.stdout
    assert len(list((out / "figures").iterdir())) == 6 and (out / "log.npz").exists()


def test_an_empty_metrics_window_gives_null_metrics_and_strict_json(tmp_path):
    # hybrid_demo's window starts at 4 s; the run ends before it.
    result = simulate(load_scenario(scenario_name="hybrid_demo",
                                    scenario_text="{duration: 0.2}"))
    series = time_series(result)
    values = metrics(result, series)
    write_outputs(series, values, tmp_path)
    written = _strict((tmp_path / "metrics.json").read_text())
    reason = "metrics window [4, 0.2] s is empty"
    for key in ("ee_position_error_rms_m", "ee_attitude_error_rms_rad",
                "ee_position_error_max_m", "ee_attitude_error_max_rad"):
        assert written[key] is None and written["unavailable"][key] == reason
    assert written["condition_28"]["half_max_eig_M_f_dot_window"] is None
    assert math.isfinite(written["condition_28"]["half_max_eig_M_f_dot"])
    assert written["ee_position_error_final_m"] == values["ee_position_error_final_m"]
    table = summary_table(values)
    assert table.count(f"n/a: {reason}") == 4 and "nan" not in table.lower()


def test_no_nan_slips_into_metrics_json(tmp_path):
    with pytest.raises(ValueError, match="Out of range float values"):
        write_outputs({"t": np.zeros(1)}, {"x": math.nan}, tmp_path)
    assert not (tmp_path / "metrics.json").exists()


@pytest.mark.parametrize("seeds, message", [
    ("5..1", "--seeds='5..1' is an empty range"),
    ("0,x", "--seeds='0,x' must be 'FIRST..LAST' or 'A,B,C' of integers"),
    ("0.5", "--seeds='0.5' must be"),
    ("0,4294967296", "seed 4294967296 is outside [0, 4294967295]"),
    ("=-1..1", "seed -1 is outside"),
])
def test_bad_seeds_exit_2_with_one_line(tmp_path, capsys, seeds, message):
    flag = f"--seeds{seeds}" if seeds.startswith("=") else None
    args = ["sweep", "--out", str(tmp_path / "out")]
    args += [flag] if flag else ["--seeds", seeds]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("drake-aerial sweep: error: ") \
        and message in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_jobs_must_be_positive(tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path / "out"), "--workers", "0"]) == 2
    assert capsys.readouterr().err.strip() == ("drake-aerial sweep: error: "
                                               "--workers=0 must be at least 1")


def test_workers_are_capped_at_the_samples_left(monkeypatch, tmp_path):
    """--jobs/--workers 40 on 1 or 3 seeds asks the executor for 1 or 3 workers (1: no
    worker process at all), and a resumed sweep only for the samples it has left."""
    asked = []

    @contextlib.contextmanager
    def fake_executor(where):
        asked.append(where.workers)
        yield executors.InlineExecutor(), where.workers

    def fake_run(name, scenario_yaml):
        return {"status": "ok", "error": None, "traceback": None, "metrics": {},
                "series": None, "wall_time_s": 0.0}

    monkeypatch.setattr(sweep, "open_executor", fake_executor)
    monkeypatch.setattr(sweep, "run_sample", fake_run)
    monkeypatch.setattr(cli, "write_summary", lambda *args: [Path("a"), Path("b")],
                        raising=False)
    out = tmp_path / "out"
    where = executors.Where(workers=40)
    scenario = load_scenario()
    with atomic.locked_folder(out) as lock:
        records = sweep.run_samples(lock, seed_samples(scenario, [7]), where)
        assert [r["parameters"]["random_seed"] for r in records] == [7]
        (out / "summary.json").write_text("{}")  # finished: a new sweep may replace it
        sweep.run_samples(lock, seed_samples(scenario, [1, 2, 3]), where)
        (out / "summary.json").write_text("{}")  # finished
        sweep.run_samples(lock, seed_samples(scenario, [1, 2, 3, 4]), where, resume=True)
    assert asked == [1, 3, 1]


def test_a_sweep_with_a_diverging_seed_writes_its_table_and_exits_3(tmp_path):
    out = tmp_path / "out"
    result = subprocess.run([*CLI, "sweep", "--out", str(out), "--seeds", "4", "--jobs",
                             "3", "--scenario_text", DIVERGING],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 3, result.stderr
    assert result.stderr.strip() == "diverged: seeds [4]"
    (row,) = _strict((out / "sweep.json").read_text())
    assert row["parameters"]["random_seed"] == 4 and row["status"] == "diverged"
    assert row["metrics"]["diverged"] is True
    assert row["metrics"]["ee_position_error_rms_m"] is None and "n/a" in result.stdout


@pytest.mark.parametrize("signum, group, status", [
    (signal.SIGINT, True, 130),  # Ctrl-C: the whole process group
    (signal.SIGTERM, False, 143),  # kill PID: the parent only
])
def test_an_interrupted_sweep_ends_its_workers_quietly(tmp_path, signum, group, status):
    out = tmp_path / "out"
    process = subprocess.Popen(
        [*CLI, "sweep", "--out", str(out), "--seeds", "0..1", "--jobs", "2",
         "--scenario_text", "{duration: 60.0}"], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while not (out / "records.jsonl").exists():  # the sweep's start set is in place
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    while len(workers := _live_processes_in_group(process.pid, "spawn_main")) < 2:
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(2.0)  # the workers are simulating
    if group:  # the workers may see Ctrl-C first: they leave it to the parent
        for pid in workers:
            os.kill(pid, signum)
        time.sleep(1.0)
        assert process.poll() is None
    os.killpg(process.pid, signum) if group else process.send_signal(signum)
    _, stderr = process.communicate(timeout=30)  # also waits for the workers' stderr
    assert process.returncode == status
    # No worker traceback, no leaked-semaphore warning; the folder holds the sweep in
    # progress (no sample finished: no record) and nothing half-written.
    assert stderr.splitlines() == [
        f"drake-aerial sweep: 0 of 2 samples are recorded in {out}/records.jsonl; "
        "--resume continues",
        f"drake-aerial sweep: interrupted ({signal.Signals(signum).name})"], stderr
    assert list(tmp_path.iterdir()) == [out]
    assert sorted(p.name for p in out.iterdir()) == ["records.jsonl", "samples", "series"]
    assert (out / "records.jsonl").read_text() == ""
    deadline = time.monotonic() + 10  # multiprocessing's resource tracker exits last
    while _live_processes_in_group(process.pid):
        assert time.monotonic() < deadline, _live_processes_in_group(process.pid)
        time.sleep(0.1)


def _live_processes_in_group(group: int, command: str = "") -> list[int]:
    """The processes of a process group that are neither gone nor zombies, and whose
    command line holds ``command`` (Linux)."""
    live = []
    for folder in glob.glob("/proc/[0-9]*"):
        try:
            fields = Path(folder, "stat").read_text().rsplit(")", 1)[1].split()
            command_line = Path(folder, "cmdline").read_bytes().decode(errors="replace")
        except OSError:  # gone meanwhile
            continue
        if int(fields[2]) == group and fields[0] != "Z" and command in command_line:
            live.append(int(Path(folder).name))
    return live


def test_an_interrupt_wrapped_by_a_library_still_exits_130_or_143(tmp_path, monkeypatch,
                                                                  capsys):
    """numba (and other C extensions) may turn the handler's exception into their own."""
    def run_wrapped(args):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        except BaseException as e:
            raise SystemError("returned a result with an exception set") from e

    monkeypatch.setattr(cli, "run_plan", run_wrapped)
    assert cli.main(["plan", "--out", str(tmp_path)]) == 143
    assert capsys.readouterr().err == "drake-aerial plan: interrupted (SIGTERM)\n"


@pytest.mark.parametrize("error", [
    TypeError("unsupported operand type(s) for +: 'float' and 'NoneType'"),
    ValueError("operands could not be broadcast together with shapes (3,) (4,)"),
])
def test_a_bug_inside_a_blocks_tick_is_an_internal_error_not_bad_input(
        tmp_path, monkeypatch, capsys, error):
    """An exception that is not bad input, raised by the shape controller's tick in the
    middle of Drake's simulation: exit 1, one line saying it is an internal error and
    naming the file that holds its traceback; nothing is written to --out."""
    from drake_aerial.control import shape_kernel

    def broken_tick(*args):
        raise error

    monkeypatch.setattr(shape_kernel, "shape_tick_on_model", broken_tick)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    out = tmp_path / "out"
    assert main(["simulate", "--out", str(out), "--scenario_text", "{duration: 0.05}"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        f"drake-aerial simulate: internal error (a bug of drake-aerial, not of the input): "
        f"{type(error).__name__}: {error}; the traceback is in "), err
    (traceback,) = (tmp_path / "cache" / "drake-aerial").iterdir()
    assert str(traceback) in err[0] and "report it" in err[0]
    text = traceback.read_text()
    assert "broken_tick" in text and f"{type(error).__name__}: {error}" in text
    assert "command: drake-aerial simulate --out" in text
    assert not out.exists()


def test_a_runtime_error_building_the_diagram_is_an_internal_error(
        tmp_path, monkeypatch, capsys):
    """A RuntimeError out of building or wiring the diagram (Drake's DiagramBuilder
    refuses a connection: a bug) is not "the simulation failed": exit 1 as an internal
    error, its traceback saved; nothing is written to --out."""
    from drake_aerial.simulation import diagram

    def miswired(*args, **kwargs):
        raise RuntimeError("DiagramBuilder::Connect: input port u of shape_controller is "
                           "already connected")

    monkeypatch.setattr(diagram, "build_diagram", miswired)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    out = tmp_path / "out"
    assert main(["simulate", "--out", str(out), "--scenario_text", "{duration: 0.05}"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "drake-aerial simulate: internal error (a bug of drake-aerial, not of the input): "
        "RuntimeError: DiagramBuilder::Connect"), err
    (traceback,) = (tmp_path / "cache" / "drake-aerial").iterdir()
    assert "miswired" in traceback.read_text() and not out.exists()


def test_bad_input_is_exit_2_and_drakes_failure_mid_run_is_exit_1_failed(
        tmp_path, monkeypatch, capsys):
    """The other two classes through the same path: a BadInputError from validation (the
    SingularConfigurationError is one), and a RuntimeError (as Drake raises) in a tick."""
    from drake_aerial.control import shape_kernel
    from drake_aerial.math.so3 import SingularConfigurationError
    from drake_aerial.validation import BadInputError
    assert issubclass(SingularConfigurationError, BadInputError)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    out = tmp_path / "out"
    assert main(["simulate", "--out", str(out), "--scenario_text",
                 "{controller: {kp: [1, 2]}}"]) == 2
    assert capsys.readouterr().err.startswith("drake-aerial simulate: error: controller.kp")

    def failing_tick(*args):
        raise RuntimeError("Error control wants to select step smaller than minimum allowed")

    monkeypatch.setattr(shape_kernel, "shape_tick_on_model", failing_tick)
    assert main(["simulate", "--out", str(out), "--scenario_text", "{duration: 0.05}"]) == 1
    assert capsys.readouterr().err == ("drake-aerial simulate: failed: Error control wants "
                                       "to select step smaller than minimum allowed\n")
    assert not out.exists() and not (tmp_path / "cache").exists()
