"""The compile is visible: a command that compiles a kernel says so, a line per outermost
kernel and a total (and only then), `CompileTimes` gives each module its own functions'
time, `drake-aerial compile --all` reaches a kernel of every kernel module, and
`drake-aerial compile` compiles what `simulate --scenario_name paper` reaches and no more."""

import importlib
import io
import json
import os
import pathlib
import subprocess
import sys

from numba import njit

from drake_aerial import warmup
from drake_aerial.cli import main


def _fresh_kernels():
    """Two new (never cached) kernels, one calling the other."""
    @njit
    def inner(x):
        return 2.0 * x

    @njit
    def outer(x):
        return inner(x) + 1.0

    return inner, outer


def test_a_command_that_compiles_says_so_a_line_per_kernel_and_one_that_does_not_is_silent():
    inner, outer = _fresh_kernels()
    stream = io.StringIO()
    with warmup.compile_notice("simulate", stream):
        assert outer(1.0) == 3.0   # compiles outer and inner
        assert outer(2.0) == 5.0   # compiled
    first, kernel, total = stream.getvalue().splitlines()
    assert first.startswith("drake-aerial simulate: numba compiles the kernels this run needs")
    assert "`drake-aerial compile --all` compiles every kernel ahead" in first
    assert kernel.startswith(f"compiling {__name__}.outer ... ") and kernel.endswith(" s")
    assert total.startswith("drake-aerial simulate: compiled 2 functions in ")
    assert total.endswith(" s of CPU")
    quiet = io.StringIO()
    with warmup.compile_notice("simulate", quiet):
        assert outer(3.0) == 7.0
    assert quiet.getvalue() == ""


def test_a_command_compiles_at_its_optimization_level_unless_numba_opt_is_set(monkeypatch):
    from numba.core import config
    monkeypatch.delenv("NUMBA_OPT", raising=False)
    with warmup.compile_notice("simulate", io.StringIO()):
        _fresh_kernels()[1](1.0)
        assert config.OPT == warmup.OPT_LEVEL
    _fresh_kernels()[1](1.0)
    assert config.OPT == 3 and "NUMBA_OPT" not in os.environ  # numba's own default again
    monkeypatch.setenv("NUMBA_OPT", "1")
    with warmup.compile_notice("simulate", io.StringIO()):
        _fresh_kernels()[1](1.0)
        assert config.OPT == 1


def test_compile_times_print_a_line_per_outermost_kernel_and_split_nested_time():
    inner, outer = _fresh_kernels()
    stream = io.StringIO()
    times = warmup.CompileTimes(verbose=True, stream=stream)
    with times.listening():
        outer(1.0)
    (line,) = stream.getvalue().splitlines()
    assert line.startswith(f"compiling {__name__}.outer ... ") and line.endswith(" s")
    assert times.functions == 2  # outer, and inner compiled on the way
    assert list(times.module_seconds) == [__name__]
    total = float(line.split(" ... ")[1].removesuffix(" s"))
    assert 0 < times.module_seconds[__name__] <= total + 0.05
    assert __name__ in warmup.module_table(times)


def test_compile_reaches_every_kernel(capsys):
    """After `drake-aerial compile`, every kernel of every kernel module has an entry of
    its current source in numba's cache (cache_is_cold reads numba's index files)."""
    assert main(["compile", "--all"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("compiling (or loading from numba's cache) every kernel")
    found = {path.stem for path in pathlib.Path(warmup.__file__).parent.rglob("*_kernel*.py")}
    assert {name.rsplit(".", 1)[1] for name in warmup.KERNEL_MODULES} == found
    for name in warmup.KERNEL_MODULES:
        assert warmup.kernels(importlib.import_module(name)), name
    assert not warmup.cache_is_cold()


#: Runs `drake-aerial ARGS` and writes the functions numba compiled to $COMPILED_TO (JSON).
_COUNTING = """
import json, os, sys
from numba.core import event
from drake_aerial.cli import main
compiled = []
class Listener(event.Listener):
    def on_start(self, ev):
        function = ev.data["dispatcher"].py_func
        compiled.append(function.__module__ + "." + function.__name__)
    def on_end(self, ev):
        pass
with event.install_listener("numba:compile", Listener()):
    code = main(sys.argv[1:])
with open(os.environ["COMPILED_TO"], "w") as f:
    json.dump({"code": code, "compiled": compiled}, f)
"""


def _counted(tmp_path, *args) -> tuple[list[str], subprocess.CompletedProcess]:
    """The functions numba compiles in a fresh process running `drake-aerial ARGS` on the
    kernel cache in tmp_path/cache (not the package's), and what the process printed."""
    record = tmp_path / "compiled.json"
    root = pathlib.Path(warmup.__file__).resolve().parent.parent
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), COMPILED_TO=str(record),
               PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", _COUNTING, *args], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr
    result = json.loads(record.read_text())
    assert result["code"] == 0, done.stderr
    return result["compiled"], done


def test_compile_compiles_the_paper_run_and_no_more(tmp_path):
    """On an empty cache, `drake-aerial compile` compiles the paper run's kernels only (none
    of the observers', of a Drake trajectory's, of the waypoints'), and `simulate
    --scenario_name paper` (what `make run` runs) then compiles nothing and says nothing
    of compiling."""
    compiled, done = _counted(tmp_path, "compile")
    assert "--all: every kernel" in done.stdout.splitlines()[0]
    assert len(compiled) > 20, compiled  # the cache was empty
    left_out = [name for name in compiled
                if name.startswith(("drake_aerial.control.compensation_kernel.",
                                    "drake_aerial.planning.drake_trajectory_kernels."))
                or name.endswith(".waypoint_flat_output")]
    assert left_out == []
    outermost = [line for line in done.stdout.splitlines() if line.startswith("compiling ")]
    assert outermost[1:] and all(line.endswith(" s") for line in outermost[1:])
    assert "total (" + str(len(compiled)) + " functions)" in done.stdout
    compiled, done = _counted(tmp_path, "simulate", "--scenario_name", "paper", "--out",
                              str(tmp_path / "out"))
    assert compiled == []
    assert "compil" not in done.stderr


def test_a_cold_cache_before_a_sweep_compiles_that_scenario_s_kernels(monkeypatch):
    """ensure_compiled(scenario) runs a few ticks of the sweep's own scenario (not every
    code path) when the cache is cold, and nothing when it is warm."""
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation import run
    ran = []
    monkeypatch.setattr(run, "simulate", lambda scenario: ran.append(scenario))
    monkeypatch.setattr(warmup, "compile_paths", lambda *a, **k: ran.append("every path"))
    scenario = load_scenario(scenario_name="wall_push")
    monkeypatch.setattr(warmup, "cache_is_cold", lambda: False)
    warmup.ensure_compiled(scenario)
    assert ran == []
    monkeypatch.setattr(warmup, "cache_is_cold", lambda: True)
    warmup.ensure_compiled(scenario)
    (short,) = ran
    assert short.duration == 0.01 and short.force_task == scenario.force_task
    assert scenario.duration == 11.0  # the sweep's own scenario is left as it is
