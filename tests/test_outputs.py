"""Outputs as one set: a run killed at any moment of its write phase leaves the previous
complete set or the new one (never a mix, never a temporary file), a second run into a
folder in use is refused, files get the umask's modes, and --out is checked first."""

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drake_aerial import atomic

# A command in miniature: publishes a.txt, sub/c.txt and b.txt (each holding the tag),
# with a test pause between its first and second file.
WRITER = """
import signal, sys
from pathlib import Path
from drake_aerial import atomic
def stop(signum, frame):
    raise KeyboardInterrupt
signal.signal(signal.SIGTERM, stop)
out, tag, *options = sys.argv[1:]
if "no-exchange" in options:  # a file system without RENAME_EXCHANGE
    def unsupported(a, b):
        raise OSError(22, "not supported")
    atomic._exchange = unsupported
with atomic.publish(Path(out), owned={"a.txt", "b.txt", "sub"}) as staging:
    (staging.folder / "a.txt").write_text(tag)
    atomic.pause_point("between")
    (staging.folder / "sub").mkdir()
    (staging.folder / "sub" / "c.txt").write_text(tag)
    (staging.folder / "b.txt").write_text(tag)
"""
CLI = [sys.executable, "-m", "drake_aerial.cli"]


def _environment(point=None, marker=None) -> dict:
    env = dict(os.environ)
    env.pop(atomic._PAUSE_POINT, None)
    if point is not None:
        env.update({atomic._PAUSE_POINT: point, atomic._PAUSE_MARKER: str(marker)})
    return env


def _start(args, *, point=None, marker=None, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(args, env=_environment(point, marker), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def _wait_for(marker: Path, process: subprocess.Popen, timeout=60.0) -> None:
    deadline = time.monotonic() + timeout
    while not marker.exists():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the run never reached its pause"
        time.sleep(0.02)


def _tree(folder: Path) -> dict:
    """{relative path: bytes} of every file, and every folder as None."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


def _write(out: Path, tag: str, *options, **kwargs) -> subprocess.Popen:
    return _start([sys.executable, "-c", WRITER, str(out), tag, *options], **kwargs)


def _set(tag: str) -> dict:
    data = tag.encode()
    return {"a.txt": data, "b.txt": data, "sub": None, "sub/c.txt": data,
            "user.txt": b"kept"}


@pytest.mark.parametrize("point, published", [
    ("staged", False), ("between", False), ("written", False), ("exchanged", True)])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_a_kill_in_the_write_phase_leaves_one_complete_set(tmp_path, point, published,
                                                          signum):
    out, marker = tmp_path / "out", tmp_path / "marker"
    assert _write(out, "old").wait(timeout=30) == 0
    (out / "user.txt").write_text("kept")  # not the command's: carried over
    (out / ".tmp-stray.txt").write_text("")  # an older version's leftover: dropped
    process = _write(out, "new", point=point, marker=marker)
    _wait_for(marker, process)
    process.send_signal(signum)
    process.communicate(timeout=30)
    expected = _set("new" if published else "old")
    if not published:
        expected[".tmp-stray.txt"] = b""
    assert _tree(out) == expected
    leftovers = sorted(p.name for p in tmp_path.iterdir())
    if signum != signal.SIGKILL:  # cleaned up on the way out
        assert leftovers == ["marker", "out"]
    # The next run removes what a killed one left beside the folder, and publishes.
    assert _write(out, "next").wait(timeout=30) == 0
    assert _tree(out) == _set("next")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["marker", "out"]


def test_publish_makes_the_folder_and_its_parents_only_on_success(tmp_path):
    out = tmp_path / "a" / "b" / "out"
    with pytest.raises(RuntimeError):
        with atomic.publish(out, owned={"x"}) as staging:
            (staging.folder / "x").write_text("1")
            raise RuntimeError("failed")
    assert list(tmp_path.iterdir()) == []
    with atomic.publish(out, owned={"x"}) as staging:
        (staging.folder / "x").write_text("1")
    assert _tree(out) == {"x": b"1"}
    assert sorted(p.name for p in out.parent.iterdir()) == ["out"]


def test_the_lock_refuses_a_second_run_while_the_first_runs(tmp_path):
    out, marker = tmp_path / "out", tmp_path / "marker"
    first = _write(out, "first", point="written", marker=marker)
    _wait_for(marker, first)
    with pytest.raises(atomic.OutputFolderError, match="in use by another drake-aerial run"):
        with atomic.publish(out, owned={"a.txt"}):
            pass
    marker.unlink()  # lets the first run go on
    assert first.wait(timeout=30) == 0
    assert _tree(out) == {k: v for k, v in _set("first").items() if k != "user.txt"}
    with atomic.publish(out, owned={"a.txt"}) as staging:  # free again
        (staging.folder / "a.txt").write_text("second")
    assert (out / "a.txt").read_text() == "second"


def test_two_plan_commands_at_once_the_second_exits_2_the_first_completes(tmp_path):
    out, marker = tmp_path / "out", tmp_path / "marker"
    plan = [*CLI, "plan", "--out", str(out), "--scenario_text", "{duration: 0.2}"]
    first = _start(plan, point="written", marker=marker, umask=0o022)
    _wait_for(marker, first)
    second = subprocess.run(plan, env=_environment(), capture_output=True, text=True,
                            timeout=60)
    assert second.returncode == 2, second.stderr
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and "in use by another drake-aerial run" in lines[0], lines
    marker.unlink()
    stdout, stderr = first.communicate(timeout=60)
    assert first.returncode == 0, stderr
    assert f"wrote {out / 'plan.csv'}, {out / 'plan.png'}" in stdout
    assert sorted(p.name for p in out.iterdir()) == ["plan.csv", "plan.png"]
    # The umask's modes, not mkstemp's 0600.
    assert {oct(p.stat().st_mode & 0o777) for p in out.iterdir()} == {"0o644"}
    assert oct(out.stat().st_mode & 0o777) == "0o755"


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_plan_prints_one_line_and_keeps_the_previous_set(tmp_path, signum,
                                                                        status):
    out, marker = tmp_path / "out", tmp_path / "marker"
    out.mkdir()
    (out / "plan.csv").write_text("previous")
    (out / "plan.png").write_text("previous")
    process = _start([*CLI, "plan", "--out", str(out), "--scenario_text", "{duration: 0.2}"],
                     point="written", marker=marker)
    _wait_for(marker, process)
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == status
    assert stderr.splitlines() == [f"drake-aerial plan: interrupted "
                                   f"({signal.Signals(signum).name})"]
    assert _tree(out) == {"plan.csv": b"previous", "plan.png": b"previous"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["marker", "out"]


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_simulation_interrupted_mid_run_prints_one_line(tmp_path, signum, status):
    out = tmp_path / "out"
    process = _start([*CLI, "simulate", "--out", str(out), "--scenario_text",
                      "{duration: 60.0}"])
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(".out.new-") for p in tmp_path.iterdir()):
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(2.0)  # into building and simulating
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=30)
    assert process.returncode == status, stderr
    assert stderr.splitlines() == [f"drake-aerial simulate: interrupted "
                                   f"({signal.Signals(signum).name})"]
    assert stdout == ""
    assert list(tmp_path.iterdir()) == []


def _usage_error(args, timeout=30):
    """Runs the command; returns its one stderr line after checking exit 2."""
    result = subprocess.run([*CLI, *args], env=_environment(), capture_output=True,
                            text=True, timeout=timeout)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


@pytest.mark.parametrize("command", ["simulate", "sweep"])
def test_an_unusable_out_exits_2_before_any_work(tmp_path, command):
    in_the_way = tmp_path / "file"
    in_the_way.write_text("")
    # A 100 s simulation would take minutes: the check comes first.
    text = ["--scenario_text", "{duration: 100.0}"]
    line = _usage_error([command, "--out", str(in_the_way), *text])
    assert f"drake-aerial {command}: error: --out {in_the_way}: a file is in the way" in line
    line = _usage_error([command, "--out", str(in_the_way / "sub"), *text])
    assert f"{in_the_way} is a file, not a folder" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_graphviz_into_a_folder_and_unwritable_out_exit_2(tmp_path, monkeypatch):
    line = _usage_error(["simulate", "--out", str(tmp_path / "out"), "--graphviz",
                         str(tmp_path), "--scenario_text", "{duration: 100.0}"])
    assert f"--graphviz {tmp_path}: is a folder, not a file" in line
    # (The tests may run as root, who may write anywhere: the check is os.access.)
    monkeypatch.setattr(atomic.os, "access", lambda path, mode: Path(path) != tmp_path)
    with pytest.raises(atomic.OutputFolderError, match=f"{tmp_path} is not writable"):
        atomic.check_output_folder(tmp_path / "out")
    with pytest.raises(atomic.OutputFolderError, match="holds the current folder"):
        atomic.check_output_folder(Path.cwd().parent)


def test_without_the_exchange_two_renames_and_a_kill_between_them_are_recovered(
        tmp_path, monkeypatch):
    out = tmp_path / "out"
    for tag in ("old", "new"):
        with atomic.publish(out, owned={"a.txt"}) as staging:
            (staging.folder / "a.txt").write_text(tag)
        if tag == "old":  # a file system without RENAME_EXCHANGE
            monkeypatch.setattr(atomic, "_exchange", lambda a, b: (_ for _ in ()).throw(
                OSError(errno.EINVAL, "not supported")))
    assert _tree(out) == {"a.txt": b"new"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    # A kill after the fallback's first rename leaves DIR as .DIR.old-*: put back.
    out.rename(tmp_path / ".out.old-killed")
    with atomic.publish(out, owned={"b.txt"}) as staging:
        (staging.folder / "b.txt").write_text("b")
    assert _tree(out) == {"a.txt": b"new", "b.txt": b"b"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_file_placed_inside_the_folder_joins_the_set_and_a_symlinked_folder_stays(
        tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (real / "old.txt").write_text("kept")
    link = tmp_path / "link"
    link.symlink_to(real)
    outside = tmp_path / "graph.dot"
    with atomic.publish(link, owned={"x"}) as staging:
        (staging.folder / "x").write_text("1")
        inside = staging.place(link / "sub" / "graph.dot")
        assert staging.folder in inside.parents  # written with the set, not before it
        inside.write_text("g")
        assert staging.place(outside) == outside
    assert link.is_symlink() and link.resolve() == real
    assert _tree(real) == {"old.txt": b"kept", "sub": None, "sub/graph.dot": b"g",
                           "x": b"1"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_an_interrupt_between_the_fallbacks_renames_waits_for_the_second(tmp_path):
    out, marker = tmp_path / "out", tmp_path / "marker"
    assert _write(out, "old").wait(timeout=30) == 0
    process = _write(out, "new", "no-exchange", point="renamed", marker=marker)
    _wait_for(marker, process)
    assert not out.exists()  # between the renames
    process.send_signal(signal.SIGINT)
    time.sleep(0.3)
    marker.unlink()
    process.communicate(timeout=30)
    assert process.returncode != 0  # interrupted, but after the set was in place
    assert _tree(out) == {k: v for k, v in _set("new").items() if k != "user.txt"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
