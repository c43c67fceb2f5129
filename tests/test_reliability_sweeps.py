"""Sweeps and output folders under hostile or careless use: every check that can refuse a
run comes before anything is written (dask, its scheduler, the output folder, the extra
output files, another command's set, a mount point); a dead worker costs only its sample
and the parent's death ends every worker; no write follows a symbolic link inside --out;
a resumed sweep refuses what it cannot continue consistently, reports the lines of its
records file that are not records, and a short write leaves no torn record."""

import contextlib
import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from drake_aerial import atomic
from drake_aerial.cli import main
from drake_aerial.scenario import load_scenario
from drake_aerial.experiments import executors, sweep
from drake_aerial.experiments.executors import Where
from drake_aerial.experiments.worker_pool import WorkerDiedError, WorkerPool
from drake_aerial.experiments.sampling import Sweep, draw_samples, load_sweep

CLI = [sys.executable, "-m", "drake_aerial.cli"]
SHORT = "{duration: 0.05, metrics_window_start: 0.0}"
#: A simulation that would take minutes: a refusal must come before it starts.
LONG = "{duration: 100.0}"
CHECK_TIME_S = 5.0


def _state(folder: Path) -> dict:
    """{relative path: sha256 of a file, the target of a link, or 'dir'} of everything
    under ``folder``, links not followed."""
    state = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            key = str(path.relative_to(folder))
            if path.is_symlink():
                state[key] = f"-> {os.readlink(path)}"
            elif path.is_dir():
                state[key] = "dir"
            else:
                state[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return state


def _refused(argv, capsys, message: str, *, status=2) -> str:
    """Runs the command in this process: it exits ``status`` within CHECK_TIME_S with one
    line holding ``message`` and no traceback."""
    start = time.monotonic()
    assert main(argv) == status
    elapsed = time.monotonic() - start
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert elapsed <= CHECK_TIME_S, f"{elapsed:.1f} s to refuse"
    return err[0]


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished 3-sample sweep (copy it before use)."""
    out = tmp_path_factory.mktemp("finished") / "out"
    assert main(["sweep", "--out", str(out), "--samples", "3", "--workers", "1",
                 "--scenario_text", SHORT]) == 0
    return out


def _copy(finished: Path, tmp_path: Path) -> Path:
    out = tmp_path / "out"
    shutil.copytree(finished, out, symlinks=True)
    return out


def _sweep_args(out, *flags, samples=3):
    return ["sweep", "--out", str(out), "--samples", str(samples), "--scenario_text",
            SHORT, *flags]


# --- 1. every check before anything is written ----------------------------------------

@pytest.mark.parametrize("flags, message", [
    (["--dask_scheduler", "tcp://127.0.0.1:1"], "--dask_scheduler tcp://127.0.0.1:1: "
                                                "cannot connect"),
    (["--dask_scheduler", "foo://nowhere"], "cannot connect (unknown address scheme"),
    (["--dask-scheduler", "tcp://127.0.0.1:1"], "cannot connect"),  # the old spelling
])
def test_a_bad_dask_scheduler_leaves_a_finished_sweep_as_it_was(finished, tmp_path, capsys,
                                                                 flags, message):
    pytest.importorskip("distributed")
    out = _copy(finished, tmp_path)
    before = _state(tmp_path)
    start = time.monotonic()
    assert main(_sweep_args(out, *flags, samples=2)) == 2
    # (the connection's timeout, and dask's import)
    assert time.monotonic() - start <= executors.DASK_CONNECT_TIMEOUT_S + 10
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert _state(tmp_path) == before


@pytest.mark.parametrize("flag", ["--dask_local", "--dask_scheduler"])
def test_without_dask_a_finished_sweep_is_left_as_it_was(finished, tmp_path, capsys,
                                                         monkeypatch, flag):
    monkeypatch.setitem(sys.modules, "dask", None)  # import dask: ImportError
    out = _copy(finished, tmp_path)
    before = _state(tmp_path)
    value = "2" if flag == "--dask_local" else "tcp://127.0.0.1:8786"
    _refused(_sweep_args(out, flag, value, samples=2), capsys, "need dask.distributed")
    assert _state(tmp_path) == before
    assert main(_sweep_args(out, "--workers", "1", "--resume")) == 0  # not "unfinished"


def _fake_simulate_set(out: Path) -> None:
    out.mkdir(parents=True)
    for name in ("metrics.json", "log.npz"):
        (out / name).write_text("old")
    (out / "figures").mkdir()
    (out / "figures" / "a.png").write_text("old")


@pytest.mark.parametrize("target, message", [
    ("out/metrics.json", "would replace metrics.json of the command's own set"),
    ("out/figures/graph.dot", "would replace figures of the command's own set"),
    ("out/log.npz", "would replace log.npz"),
    ("out", "is the --out folder"),
    ("out/", "is the --out folder"),
    ("out/link/graph.dot", "is a symbolic link inside --out"),
    ("out/file/graph.dot", "is a file, not a folder"),
    ("out/sub", "is a folder, not a file"),
    ("elsewhere", "is a folder, not a file"),
    ("plain/graph.dot", "is a file, not a folder"),
])
@pytest.mark.parametrize("flag", ["--graphviz", "--meshcat_html"])
def test_a_bad_extra_output_is_refused_before_any_work(tmp_path, capsys, monkeypatch,
                                                       target, message, flag):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    _fake_simulate_set(out)
    (tmp_path / "elsewhere").mkdir()
    (out / "link").symlink_to(tmp_path / "elsewhere")
    (out / "file").write_text("")
    (out / "sub").mkdir()
    (tmp_path / "plain").write_text("")
    before = _state(tmp_path)
    line = _refused(["simulate", "--out", "out", flag, target, "--scenario_text", LONG],
                    capsys, message)
    assert line.startswith(f"drake-aerial simulate: error: {flag} {Path(target)}: ")
    assert _state(tmp_path) == before


def test_two_flags_naming_one_file_are_refused(tmp_path, capsys):
    same = tmp_path / "x.html"
    _refused(["simulate", "--out", str(tmp_path / "out"), "--graphviz", str(same),
              "--meshcat_html", str(same), "--scenario_text", LONG], capsys,
             "--graphviz names the same file")
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_extra_output_folder_is_refused(tmp_path, capsys, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir()
    # (The tests may run as root, who may write anywhere: the check is os.access.)
    real_access = os.access
    monkeypatch.setattr(atomic.os, "access",
                        lambda path, mode: Path(path) != locked and real_access(path, mode))
    _refused(["simulate", "--out", str(tmp_path / "out"), "--graphviz",
              str(locked / "g.dot"), "--scenario_text", LONG], capsys,
             f"{locked} is not writable")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["locked"]


def test_a_missing_extra_output_folder_is_created_before_the_run(tmp_path, monkeypatch,
                                                                capsys):
    import drake_aerial.simulation.diagram as diagram
    target = tmp_path / "new" / "deeper" / "graph.dot"
    seen = []

    def failing_build(*args, **kwargs):
        seen.append(target.parent.is_dir())
        raise RuntimeError("stop here")

    monkeypatch.setattr(diagram, "build_diagram", failing_build)
    assert main(["simulate", "--out", str(tmp_path / "out"), "--graphviz", str(target),
                 "--scenario_text", SHORT]) == 1
    assert seen == [True]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command, present, refused_by", [
    ("simulate", {"records.jsonl", "summary.json", "figures"}, "sweep"),
    ("simulate", {"records.jsonl", "figures"}, "sweep"),  # a sweep in progress
    ("sweep", {"metrics.json", "log.npz", "figures"}, "simulate"),
    ("plan", {"plan.csv", "optimize.json", "trajectory.yaml"}, "plan --optimize"),
    ("simulate", {"plan.csv", "plan.png"}, None),  # plan and simulate share a folder
    ("plan", {"metrics.json", "figures"}, None),
    ("plan --optimize", {"plan.csv", "plan.png"}, None),  # replaces plan's set whole
    ("diagram", {"records.jsonl", "figures", "metrics.json"}, None),
    ("compare", {"metrics.json", "figures", "plan.csv"}, None),
    ("simulate", {"figures", "notes.txt"}, None),  # a figures folder alone: no set
    ("sweep", {"figures"}, None),
])
def test_a_folder_holding_part_of_another_commands_set_is_refused(tmp_path, command,
                                                                  present, refused_by):
    for name in present:
        (tmp_path / name).mkdir()
    if refused_by is None:
        atomic.check_other_sets(tmp_path, command, tmp_path)
    else:
        with pytest.raises(atomic.OutputFolderError,
                           match=f"holds the outputs of `{refused_by}`"):
            atomic.check_other_sets(tmp_path, command, tmp_path)


def test_simulate_into_a_finished_sweep_keeps_the_sweep(finished, tmp_path, capsys):
    out = _copy(finished, tmp_path)
    before = _state(tmp_path)
    _refused(["simulate", "--out", str(out), "--scenario_text", LONG], capsys,
             "holds the outputs of `sweep`")
    assert _state(tmp_path) == before


def test_a_sweep_into_a_simulate_folder_keeps_its_set(tmp_path, capsys):
    out = tmp_path / "out"
    _fake_simulate_set(out)
    before = _state(tmp_path)
    _refused(_sweep_args(out, "--workers", "1"), capsys, "holds the outputs of `simulate`")
    assert _state(tmp_path) == before


def test_every_command_publishes_only_its_declared_set():
    from drake_aerial import cli
    from drake_aerial.experiments.compare import COMPARE_FILES
    assert atomic.OUTPUT_SETS["plan --optimize"] == cli.OPTIMIZE_FILES
    assert atomic.OUTPUT_SETS["diagram"] == cli.DIAGRAM_FILES
    assert atomic.OUTPUT_SETS["compare"] == COMPARE_FILES
    assert atomic.OUTPUT_SETS["sweep"] == sweep.SUMMARY_FILES | {
        sweep.RECORDS, sweep.SERIES, sweep.SAMPLES}
    with pytest.raises(AssertionError, match="outside its OUTPUT_SETS entry"):
        with atomic.publish(Path("unused"), owned={"x"}, command="plan"):
            pass


# --- mount points -----------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["simulate", "--scenario_text", LONG],
    ["sweep", "--samples", "2", "--scenario_text", LONG],
    ["plan", "--scenario_text", LONG],
    ["diagram"],
    ["compare", "--scenario_text", LONG],
])
def test_an_out_that_is_a_mount_point_is_refused_before_any_work(tmp_path, capsys,
                                                                 monkeypatch, argv):
    out = tmp_path / "volume"
    out.mkdir()
    (out / "data.txt").write_text("kept")
    monkeypatch.setattr(atomic, "is_mount_point", lambda path: path == out)
    before = _state(tmp_path)
    line = _refused([*argv, "--out", str(out)], capsys, "is a mount point")
    assert f"--out {out / 'run'}" in line  # what to do
    assert _state(tmp_path) == before


@pytest.fixture
def bind_mount(tmp_path):
    """tmp_path/volume: a bind mount of tmp_path/source (root and mount(8) needed)."""
    source, volume = tmp_path / "source", tmp_path / "volume"
    source.mkdir()
    volume.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None or subprocess.run(
            ["mount", "--bind", str(source), str(volume)], capture_output=True).returncode:
        pytest.skip("no bind mount here (needs root)")
    yield volume
    subprocess.run(["umount", str(volume)], check=True)


def test_a_real_bind_mount_is_detected_and_refused(bind_mount, tmp_path, capsys):
    assert atomic.is_mount_point(bind_mount) and not os.path.ismount(bind_mount)
    (bind_mount / "data.txt").write_text("kept")
    before = _state(tmp_path)
    _refused(["simulate", "--out", str(bind_mount), "--scenario_text", LONG], capsys,
             "is a mount point")
    assert _state(tmp_path) == before
    # A folder inside it works as usual.
    assert main(["diagram", "--out", str(bind_mount / "run"), "--no_svg"]) == 0
    assert (bind_mount / "run" / "paper_closed_loop.dot").is_file()
    assert (bind_mount / "data.txt").read_text() == "kept"


# --- 3. no write through a symbolic link inside --out -----------------------------------

@pytest.mark.parametrize("name", [sweep.RECORDS, sweep.SERIES])
@pytest.mark.parametrize("resume", [True, False])
def test_a_planted_link_in_a_sweep_folder_is_never_written_through(finished, tmp_path,
                                                                    capsys, name, resume):
    out = _copy(finished, tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    target = elsewhere / name
    if name == sweep.RECORDS:
        target.write_bytes((out / name).read_bytes())
        (out / name).unlink()
    else:
        shutil.copytree(out / name, target)
        shutil.rmtree(out / name)
    (out / name).symlink_to(target)
    untouched = _state(elsewhere)
    if resume:
        before = _state(tmp_path)
        _refused(_sweep_args(out, "--workers", "1", "--resume", samples=4), capsys,
                 f"{name} is a symbolic link")
        assert _state(tmp_path) == before
    else:  # a new sweep replaces the link with its own file
        assert main(_sweep_args(out, "--workers", "1", samples=1)) == 0
        assert not (out / name).is_symlink()
        assert len(sweep.read_records(out / sweep.RECORDS)) == 1
    assert _state(elsewhere) == untouched


def test_a_link_inside_the_series_folder_is_replaced_not_followed(tmp_path):
    series = tmp_path / "series"
    series.mkdir()
    victim = tmp_path / "victim.npz"
    victim.write_bytes(b"precious")
    (series / "s.npz").symlink_to(victim)
    fd = os.open(series, os.O_RDONLY | os.O_DIRECTORY)
    try:
        sweep._write_series(fd, "s", {"t": [0.0, 1.0]})
    finally:
        os.close(fd)
    assert victim.read_bytes() == b"precious"
    assert not (series / "s.npz").is_symlink()
    assert sorted(p.name for p in series.iterdir()) == ["s.npz"]


def test_out_itself_may_be_a_link(tmp_path):
    real = tmp_path / "real"
    (tmp_path / "link").symlink_to(real, target_is_directory=True)
    real.mkdir()
    samples = draw_samples(load_scenario(scenario_text=SHORT), Sweep(), 2)
    with _fake_runs(), atomic.locked_folder(tmp_path / "link", "sweep") as lock:
        sweep.run_samples(lock, samples, Where(workers=1))
    assert len(sweep.read_records(real / sweep.RECORDS)) == 2
    assert (tmp_path / "link").is_symlink()


# --- resume -------------------------------------------------------------------------------

@contextlib.contextmanager
def _fake_runs(status="ok"):
    """Samples 'run' instantly (the records machinery is under test, not the physics)."""
    ran = []

    def fake(name, scenario_yaml):
        ran.append(name)
        return {"status": status, "error": None, "traceback": None, "metrics": {},
                "series": {"t": [0.0]}, "wall_time_s": 0.0}

    real = sweep.run_sample
    sweep.run_sample = fake
    try:
        yield ran
    finally:
        sweep.run_sample = real


def _run(out, samples, **kwargs):
    with _fake_runs() as ran, atomic.locked_folder(out, "sweep") as lock:
        sweep.run_samples(lock, samples, Where(workers=1), **kwargs)
    return ran


@pytest.fixture(scope="module")
def drawn():
    """Samples 0..7 of a Sweep() (seeds and inertia factors drawn)."""
    return draw_samples(load_scenario(scenario_text=SHORT), Sweep(), 8)


def test_a_smaller_count_on_resume_is_refused_and_a_larger_one_extends(tmp_path, drawn,
                                                                       capsys):
    out = tmp_path / "out"
    _run(out, drawn[:6])
    (out / "summary.json").write_text("{}")
    before = _state(tmp_path)
    with pytest.raises(ValueError, match="holds 6 samples, up to sample_0005, beyond the "
                                         "2 asked for"):
        _run(out, drawn[:2], resume=True)
    assert _state(tmp_path) == before  # the samples and summary are all still there
    assert _run(out, drawn, resume=True) == ["sample_0006", "sample_0007"]
    assert sorted(sweep.read_records(out / sweep.RECORDS)) == list(range(8))


@pytest.mark.parametrize("bad", [b"[1]", b'{"foo": 1}', b"garbage", b'"text"', b"null",
                                 b'{"index": -1, "name": "x"}', b"\x00\xff"])
def test_a_foreign_line_is_reported_with_its_number_and_the_records_around_it_kept(
        tmp_path, drawn, bad):
    out = tmp_path / "out"
    _run(out, drawn[:4])
    lines = (out / sweep.RECORDS).read_bytes().splitlines(keepends=True)
    (out / sweep.RECORDS).write_bytes(b"".join(lines[:2] + [bad + b"\n"] + lines[2:3]))
    stream = _Stream()
    with _fake_runs() as ran, atomic.locked_folder(out, "sweep") as lock:
        records = sweep.run_samples(lock, drawn[:4], Where(workers=1), resume=True,
                                    stream=stream)
    assert ran == ["sample_0003"]  # the good records after the bad line are kept too
    assert [r["index"] for r in records] == [0, 1, 2, 3]
    report = [line for line in stream.text.splitlines() if "line 3" in line]
    assert len(report) == 1 and "skipped (3 records kept)" in report[0], stream.text


class _Stream:
    def __init__(self):
        self.text = ""

    def write(self, text):
        self.text += text

    def flush(self):
        pass

    def isatty(self):
        return False


def test_a_torn_last_record_is_cut_off_and_said(tmp_path, drawn):
    out = tmp_path / "out"
    _run(out, drawn[:3])
    with open(out / sweep.RECORDS, "ab") as f:
        f.write(b'{"index": 3, "na')
    stream = _Stream()
    with _fake_runs() as ran, atomic.locked_folder(out, "sweep") as lock:
        sweep.run_samples(lock, drawn[:4], Where(workers=1), resume=True, stream=stream)
    assert ran == ["sample_0003"]
    assert "line 4: an incomplete last record" in stream.text
    assert all(line.endswith(b"}") for line in
               (out / sweep.RECORDS).read_bytes().split(b"\n")[:-1])


@pytest.mark.parametrize("keep_failed, rerun", [(False, ["sample_0001"]), (True, [])])
def test_resume_runs_failed_samples_again_unless_kept(tmp_path, drawn, keep_failed, rerun):
    out = tmp_path / "out"
    with _fake_runs("failed"), atomic.locked_folder(out, "sweep") as lock:
        sweep.run_samples(lock, drawn[1:2], Where(workers=1))  # index 1 failed ...
    (out / "summary.json").unlink(missing_ok=True)
    ran = _run(out, drawn[:2], resume=True, keep_failed=keep_failed)
    assert ran == ["sample_0000"] + rerun
    statuses = {i: r["status"] for i, r in sweep.read_records(out / sweep.RECORDS).items()}
    assert statuses == {0: "ok", 1: "failed" if keep_failed else "ok"}


KNOTS = """
times: [0.0, 1.5, 3.0]
positions: [[1.3, 0.0, -0.1], [1.5, 0.2, 0.1], [1.4, 0.3, 0.2]]
rpy: [[0, 0, 0], [0, 0, 0.1], [0, 0, 0.2]]
"""


def test_the_digest_covers_the_contents_of_a_knots_file(tmp_path):
    knots = tmp_path / "knots.yaml"
    knots.write_text(KNOTS)
    text = ("{duration: 0.05, trajectory: !PoseKnots {knots_file: "
            f"'{knots}'}}}}")
    first = draw_samples(load_scenario(scenario_text=text), Sweep(), 2)
    out = tmp_path / "out"
    _run(out, first)
    knots.write_text(KNOTS.replace("1.4, 0.3", "1.45, 0.3"))  # edited: other samples
    second = draw_samples(load_scenario(scenario_text=text), Sweep(), 2)
    assert [s.scenario_yaml for s in first] == [s.scenario_yaml for s in second]
    assert all(a.digest != b.digest for a, b in zip(first, second))
    with pytest.raises(ValueError, match="holds another sweep"):
        _run(out, second, resume=True)
    # Without files read, the digest is that of the scenario text alone (old sweeps
    # resume as before).
    plain = draw_samples(load_scenario(scenario_text=SHORT), Sweep(), 1)[0]
    assert plain.digest == hashlib.sha256(plain.scenario_yaml.encode()).hexdigest()[:16]


# --- short writes -------------------------------------------------------------------------

@pytest.mark.parametrize("how", ["partial then ENOSPC", "ENOSPC", "zero bytes"])
def test_a_short_record_write_leaves_no_torn_record_and_says_what_is_kept(
        tmp_path, drawn, monkeypatch, how):
    out = tmp_path / "out"
    _run(out, drawn[:2])
    (out / "summary.json").unlink(missing_ok=True)
    real_write = os.write
    full = set()  # the descriptors of the records file once the disk is "full"

    def failing(fd, data):
        if fd in full or data.startswith(b'{"digest"'):  # a record line
            full.add(fd)
            if how == "partial then ENOSPC" and len(data) > 10:
                return real_write(fd, data[:len(data) // 2])
            if how == "zero bytes":
                return 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)

    before = (out / sweep.RECORDS).read_bytes()
    monkeypatch.setattr(sweep.os, "write", failing)
    with pytest.raises(sweep.SweepWriteError,
                       match=r"No space left on device\): 2 samples kept; --resume "
                             "continues"):
        _run(out, drawn[:4], resume=True)
    monkeypatch.setattr(sweep.os, "write", real_write)
    assert (out / sweep.RECORDS).read_bytes() == before  # nothing torn
    assert _run(out, drawn[:4], resume=True) == ["sample_0002", "sample_0003"]


def test_a_file_size_limit_mid_sweep_is_reported_through_the_cli(tmp_path):
    out = tmp_path / "out"
    _run(out, draw_samples(load_scenario(scenario_text=SHORT), load_sweep(), 2))  # as CLI
    (out / "summary.json").unlink(missing_ok=True)
    size = (out / sweep.RECORDS).stat().st_size
    script = textwrap.dedent(f"""
        import resource, sys
        from drake_aerial import cli
        from drake_aerial.experiments import sweep
        def fake(name, scenario_yaml):
            # The samples' scenarios are written: from now on, room for 100 more bytes
            # in the records file, not for one more record.
            resource.setrlimit(resource.RLIMIT_FSIZE, ({size + 100}, {size + 100}))
            return {{"status": "ok", "error": None, "traceback": None, "metrics": {{}},
                    "series": None, "wall_time_s": 0.0}}
        sweep.run_sample = fake
        sys.exit(cli.main(["sweep", "--out", {str(out)!r}, "--samples", "4",
                           "--workers", "1", "--resume", "--scenario_text", {SHORT!r}]))
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode != 0, result.stderr  # (the CLI maps OS refusals to 1 or 2)
    line = result.stderr.strip().splitlines()[-1]
    assert "2 samples kept; --resume continues" in line and "Traceback" not in \
        result.stderr, result.stderr
    assert len(sweep.read_records(out / sweep.RECORDS)) == 2
    assert (out / sweep.RECORDS).read_bytes().endswith(b"}\n")


# --- 2. workers ---------------------------------------------------------------------------

def test_a_dead_worker_fails_only_its_call_and_is_replaced():
    pool = WorkerPool(2)
    try:
        first = [pool.submit(os.getpid) for _ in range(2)]
        pids = {f.result(timeout=120) for f in first}
        killed = pool.submit(signal.raise_signal, signal.SIGKILL)
        exited = pool.submit(os._exit, 3)
        after = [pool.submit(os.getpid) for _ in range(4)]
        with pytest.raises(WorkerDiedError, match="killed by SIGKILL"):
            killed.result(timeout=120)
        with pytest.raises(WorkerDiedError, match="exit status 3"):
            exited.result(timeout=120)
        new_pids = {f.result(timeout=120) for f in after}
        assert len(pids) == 2 and not new_pids & pids  # both replaced, the pool goes on
        assert pool.submit(divmod, 7, 2).result(timeout=60) == (3, 1)
        with pytest.raises(ZeroDivisionError):  # a call's own error is just its error
            pool.submit(divmod, 1, 0).result(timeout=60)
    finally:
        pool.shutdown()
    assert pool.pids() == [] or all(not _alive(pid) for pid in pool.pids())


def test_a_call_is_handed_to_its_worker_whole_before_wait_handed_returns():
    pool = WorkerPool(1)
    try:
        assert pool.submit(os.getpid).result(timeout=120)  # the worker is up
        blocker = pool.submit(time.sleep, 1.5)
        big = np.arange(2_000_000, dtype=float)  # 16 MB: many times a pipe's buffer
        summed = pool.submit(np.sum, big)
        dropped = pool.submit(os.getpid)
        assert dropped.cancel()                  # queued: it will not be handed
        pool.wait_handed(blocker)
        assert blocker.running() and not summed.running()  # one call at a time
        pool.wait_handed(summed)                 # after the sleep, the 16 MB sent
        assert blocker.done() and (summed.running() or summed.done())
        pool.wait_handed(dropped)                # (passed over once it came up)
        assert summed.result(timeout=60) == big.sum()
    finally:
        pool.shutdown()


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _workers_of(pid: int) -> list[int]:
    """The sweep worker processes whose parent is ``pid``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                cmdline = f.read()
        except (FileNotFoundError, ProcessLookupError, IndexError):
            continue
        if ppid == pid and b"spawn_main" in cmdline:
            found.append(int(entry))
    return found


def _wait_for_workers(process, count: int, timeout=120.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while len(workers := _workers_of(process.pid)) < count:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the workers never started"
        time.sleep(0.05)
    return workers


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_worker_killed_mid_sweep_costs_its_sample_only_and_resume_retries_it(tmp_path):
    out = tmp_path / "out"
    samples = 4
    process = subprocess.Popen([*CLI, *_sweep_args(out, "--workers", "2", samples=samples)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim = _wait_for_workers(process, 2)[0]
    time.sleep(0.5)  # (it has its sample by now)
    os.kill(victim, signal.SIGKILL)
    _, err = process.communicate(timeout=300)
    assert process.returncode == 3, err  # finished, one sample failed
    records = sweep.read_records(out / sweep.RECORDS)
    assert sorted(records) == list(range(samples))  # every sample ran
    failed = [r for r in records.values() if r["status"] == "failed"]
    assert len(failed) == 1, [r["status"] for r in records.values()]
    assert f"(pid {victim}) died: killed by SIGKILL" in failed[0]["error"]
    assert json.loads((out / "summary.json").read_text())["failed"] == 1
    assert main(_sweep_args(out, "--workers", "1", "--resume", samples=samples)) == 0
    records = sweep.read_records(out / sweep.RECORDS)
    assert [records[i]["status"] for i in range(samples)] == ["ok"] * samples


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_workers_end_when_the_sweep_is_killed(tmp_path):
    out = tmp_path / "out"
    process = subprocess.Popen(
        [*CLI, "sweep", "--out", str(out), "--samples", "6", "--workers", "2",
         "--scenario_text", "{duration: 30.0}"], stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    workers = _wait_for_workers(process, 2)
    time.sleep(1.0)  # into their samples
    process.kill()  # SIGKILL of the parent alone (not its process group)
    process.wait(timeout=30)
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)


def test_a_worker_whose_parent_is_gone_ends_at_once():
    # The parent it expects is not its parent: it ends before running anything.
    script = ("from drake_aerial.experiments import worker_pool; "
              "worker_pool._end_with_parent(1); print('alive')")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 1 and "alive" not in result.stdout


CLUSTER = """
import logging, sys, time
from dask.distributed import LocalCluster
if __name__ == "__main__":
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    print(cluster.scheduler_address, flush=True)
    time.sleep(600)
"""


@pytest.fixture
def dask_cluster(tmp_path):
    """The address of a running one-worker dask cluster (another process)."""
    pytest.importorskip("distributed")
    script = tmp_path / "cluster.py"
    script.write_text(CLUSTER)
    process = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True,
                               start_new_session=True)
    try:
        address = process.stdout.readline().strip()
        assert address.startswith("tcp://"), "the cluster did not start"
        yield address
    finally:
        os.killpg(process.pid, signal.SIGTERM)
        process.wait(timeout=60)


def _executing(client) -> int:
    return sum(client.run(lambda dask_worker: len(dask_worker.state.executing)).values())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_dask_task_stops_when_its_sweep_is_killed(tmp_path, dask_cluster):
    from distributed import Client
    out = tmp_path / "out"
    process = subprocess.Popen(
        [*CLI, "sweep", "--out", str(out), "--samples", "1", "--dask_scheduler",
         dask_cluster, "--scenario_text", "{duration: 150.0}"], stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    with Client(dask_cluster, timeout="30s") as client:
        deadline = time.monotonic() + 180
        while _executing(client) == 0:
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        process.kill()
        process.wait(timeout=30)
        # The sample alone runs for many minutes (150 s of simulated time, about 10 min
        # of CPU); the task stops within seconds of the scheduler seeing its client go (a
        # CANCEL_CHECK_PERIOD_S poll), which took over 30 s on a machine loaded 3 times
        # over: 120 s still tells the two apart.
        deadline = time.monotonic() + 120
        while _executing(client) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert _executing(client) == 0  # not minutes of a sample nobody waits for


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_dask_local_workers_end_when_the_sweep_is_killed(tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    process = subprocess.Popen(
        [*CLI, "sweep", "--out", str(out), "--samples", "2", "--dask_local", "2",
         "--scenario_text", "{duration: 60.0}"], stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    workers = _wait_for_workers(process, 2, timeout=180)
    time.sleep(1.0)
    process.kill()
    process.wait(timeout=30)
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)


@pytest.mark.parametrize("planted", ["link", "garbage", "missing"])
def test_a_foreign_series_file_is_left_out_of_the_envelopes(tmp_path, planted):
    from drake_aerial.experiments.sweep_summary import _series
    folder = tmp_path / "series"
    folder.mkdir()
    good = {"t": [0.0, 1.0], "ee_position_error": [0.1, 0.2]}
    import numpy as np
    np.savez(folder / "a.npz", **good)
    np.savez(tmp_path / "elsewhere.npz", **good)
    if planted == "link":
        (folder / "b.npz").symlink_to(tmp_path / "elsewhere.npz")
    elif planted == "garbage":
        (folder / "b.npz").write_bytes(b"not a zip")
    records = [{"series": "series/a.npz"}, {"series": "series/b.npz"}, {"series": None}]
    loaded = _series(tmp_path, records)
    assert len(loaded) == 1 and list(loaded[0]["t"]) == [0.0, 1.0]


def test_a_planted_link_as_the_lock_file_is_refused_and_not_followed(tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (tmp_path / ".out.lock").symlink_to(victim)
    _refused(["simulate", "--out", str(tmp_path / "out"), "--scenario_text", LONG], capsys,
             "is a symbolic link; remove it")
    assert victim.read_text() == "precious" and not (tmp_path / "out").exists()
