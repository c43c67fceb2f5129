"""The worker's preparation of the figures while the run goes on: the stand-in series has
the run's keys and shapes; figures drawn on the pooled renderers after a rehearsal on the
stand-in are the bytes write_figures writes without either; a fork drawing beside its
parent reads the fonts at its own position in their files; the command's own process does
not import matplotlib for the pool."""

import gc
import os
import pathlib
import subprocess
import sys
import warnings

import numpy as np
import pytest

import drake_aerial
from drake_aerial.experiments import executors, figure_workers
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation import figure_renderers, figures
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.outputs import time_series
from drake_aerial.simulation.run import simulate
from drake_aerial.simulation.stand_in import SAMPLES, stand_in_series


@pytest.fixture(autouse=True)
def close_all():
    yield
    figures._pyplot().close("all")


@pytest.fixture
def pooled(monkeypatch):
    """Renderers pooled for this test only (a fresh pool, dropped after it)."""
    monkeypatch.setattr(figure_renderers, "_renderers", {})
    monkeypatch.setattr(figure_renderers, "_parser", None)
    monkeypatch.setattr(figure_renderers, "_canvas", None)
    monkeypatch.setattr(figures, "_ready", {})
    figure_renderers.pool()


@pytest.mark.parametrize("name", ["paper", "paper_sensed", "wall_push", "hexarotor_arm"])
def test_the_stand_in_has_the_keys_and_shapes_of_the_run_s_series(name):
    scenario = load_scenario(scenario_name=name, scenario_text="{duration: 0.2}")
    series = time_series(simulate(scenario))
    stand_in = stand_in_series(build_diagram(scenario))
    assert sorted(stand_in) == sorted(series)
    assert figures.figure_names(stand_in) == figures.figure_names(series)
    for key, value in series.items():
        assert np.shape(stand_in[key])[1:] == np.shape(value)[1:], key
        if np.shape(value)[:1] == np.shape(series["t"]):  # a time series
            assert len(stand_in[key]) == SAMPLES, key
    assert stand_in["t"][0] == 0.0 and stand_in["t"][-1] == scenario.duration


def test_figures_after_a_rehearsal_on_pooled_renderers_are_write_figures_bytes(
        tmp_path, pooled, monkeypatch):
    scenario = load_scenario(scenario_name="paper_sensed", scenario_text="{duration: 0.6}")
    result = simulate(scenario)
    log = time_series(result)
    canvas = figure_renderers._canvas
    monkeypatch.setattr(figure_renderers, "_canvas", None)  # matplotlib's own renderers
    plain = figures.write_figures(log, tmp_path / "plain", jumps=result.jumps)
    assert figure_renderers._renderers == {}
    monkeypatch.setattr(figure_renderers, "_canvas", canvas)
    stand_in = stand_in_series(result.closed_loop)
    for name in figures.figure_names(stand_in):
        figures.rehearse(stand_in, name)
    assert figure_renderers._renderers  # the rehearsal drew on the pool
    made = sum(len(ready) for ready in figures._ready.values())
    assert made == len(figures.figure_names(log)) - 1  # each figure's axes but Fig. 4's
    assert len(figures._pyplot().get_fignums()) == made  # rehearsals close their own
    rehearsed = figures.write_figures(log, tmp_path / "rehearsed", jumps=result.jumps)
    assert [p.name for p in plain] == [p.name for p in rehearsed]
    for a, b in zip(plain, rehearsed):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert all(ready == [] for ready in figures._ready.values())  # each one taken
    assert figures._pyplot().get_fignums() == []


def test_a_builder_that_fails_on_axes_made_ahead_closes_them(pooled, monkeypatch):
    stand_in = stand_in_series(build_diagram(load_scenario(scenario_name="paper")))
    figures.rehearse(stand_in, "fig6_joints.png")
    figures.rehearse(stand_in, "fig5_rf_tracking.png")
    (fig6,), (fig5,) = figures._ready.values()

    def broken(ax, **kwargs):
        raise RuntimeError("a legend that fails")

    monkeypatch.setattr(figures, "legend_outside", broken)  # after the axes are taken
    with pytest.raises(RuntimeError, match="a legend that fails"):
        figures.write_figure(stand_in, None, "fig6_joints.png")
    assert figures._pyplot().get_fignums() == [fig5[0].number]  # Fig. 5's still ready
    assert not plt_has(fig6[0]) and list(figures._ready.values()) == [[], [fig5]]


def plt_has(fig) -> bool:
    return fig.number in figures._pyplot().get_fignums()


def test_a_rehearsal_writes_nothing_and_keeps_its_warnings(tmp_path, pooled, monkeypatch):
    """What a stand-in's flat lines may make numpy or matplotlib warn of is not the run's
    (the worker's stderr is the command's)."""
    stand_in = stand_in_series(build_diagram(load_scenario(scenario_name="paper")))
    joints = figures._fig_joints

    def warning_joints(log):
        np.log(np.zeros(1))  # numpy: divide by zero
        warnings.warn("a matplotlib-like warning")
        return joints(log)

    monkeypatch.setattr(figures, "_fig_joints", warning_joints)
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for name in figures.figure_names(stand_in):
            figures.rehearse(stand_in, name)
    assert [str(w.message) for w in caught] == []
    assert list(tmp_path.iterdir()) == []


def test_the_real_series_drops_the_rehearsals_not_begun_and_draws_the_same_bytes(tmp_path):
    if executors.local_cores() < figure_workers.PROCESSES:
        pytest.skip("one core: the figures are always drawn in the command's process")
    result = simulate(load_scenario(scenario_name="paper", scenario_text="{duration: 0.3}"))
    log = time_series(result)
    asked = []

    def stand_in():
        asked.append(True)
        return stand_in_series(result.closed_loop)

    with figure_workers.figure_workers(1.0) as alone:  # this process: no rehearsal
        alone.rehearse(stand_in, delta=0.1)
        plain = alone.draw(log, tmp_path / "alone", delta=0.1, jumps=())()
    assert asked == [] and alone._rehearsals == []
    with figure_workers.figure_workers(10.0) as drawing:
        drawing.rehearse(stand_in, delta=0.1)
        rehearsals = list(drawing._rehearsals)
        assert len(rehearsals) == len(figures.figure_names(log)) - 1  # all but Fig. 4
        drawn = drawing.draw(log, tmp_path / "workers", delta=0.1, jumps=())()
    # The worker was still starting when the series came: no rehearsal had begun.
    assert all(rehearsal.cancelled() for rehearsal in rehearsals)
    assert [p.name for p in plain] == [p.name for p in drawn]
    for a, b in zip(plain, drawn):
        assert a.read_bytes() == b.read_bytes(), a.name


class _Clocks:
    """The wall and CPU clocks `_settled` reads, moved by the preparations."""

    def __init__(self):
        self.wall = self.cpu = 0.0

    def perf_counter(self):
        return self.wall

    def process_time(self):
        return self.cpu

    def spend(self, wall, cpu):
        self.wall += wall
        self.cpu += cpu


def test_a_worker_without_a_core_of_its_own_drops_its_rehearsals(monkeypatch):
    """A preparation that got less than FREE_CORE of a core stops the rehearsals after
    it; one that got a core, or too short to say, lets them run."""
    clocks = _Clocks()
    monkeypatch.setattr(figure_workers, "time", clocks)
    monkeypatch.setattr(figure_workers, "_spare_core", True)
    done = []

    def rehearsal(name, wall, cpu):
        done.append(name)
        clocks.spend(wall, cpu)

    full, short = figure_workers.FREE_CORE, figure_workers.JUDGED / 2
    try:
        figure_workers._settled(clocks.spend, 0.3, 0.3)  # the warm-up: a whole core
        figure_workers._settled(rehearsal, "whole", 0.1, 0.1, rehearsal=True)
        figure_workers._settled(rehearsal, "short", short, 0.0, rehearsal=True)
        figure_workers._settled(rehearsal, "shared", 0.1, 0.99 * full * 0.1,
                                rehearsal=True)
        figure_workers._settled(rehearsal, "dropped", 0.1, 0.1, rehearsal=True)
        figure_workers._settled(clocks.spend, 0.1, 0.1)  # not a rehearsal: runs
    finally:
        gc.unfreeze()  # (this process is not a worker)
    assert done == ["whole", "short", "shared"]
    assert not figure_workers._spare_core
    assert clocks.wall == pytest.approx(0.3 + 0.1 + short + 0.1 + 0.1)


@pytest.mark.skipif(not hasattr(os, "fork") or not os.path.isdir("/proc/self/fd"),
                    reason="no fork, or no listing of the open files")
def test_a_fork_reads_its_fonts_at_its_own_position_in_their_files():
    figures.warm()  # opens the fonts (matplotlib keeps them open)
    fonts = [fd for fd in map(int, os.listdir("/proc/self/fd"))
             if _target(fd).lower().endswith(figure_workers._FONT_SUFFIXES)]
    assert fonts, "matplotlib holds no font file open"
    before = {fd: os.lseek(fd, 0, os.SEEK_CUR) for fd in fonts}
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the fork: its own positions, then it moves every one of them
        status = 1
        try:
            figure_workers._own_font_files()
            same = all(os.lseek(fd, 0, os.SEEK_CUR) == before[fd] for fd in fonts)
            for fd in fonts:
                os.lseek(fd, 12345, os.SEEK_SET)
            status = 0 if same else 2
        finally:
            os.write(write, bytes([status]))
            os._exit(0)
    os.close(write)
    status = os.read(read, 1)
    os.close(read)
    os.waitpid(pid, 0)
    assert status == b"\x00", "the fork's positions were not its parent's at the fork"
    assert {fd: os.lseek(fd, 0, os.SEEK_CUR) for fd in fonts} == before


def _target(fd: int) -> str:
    try:
        return os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        return ""


def test_the_command_s_process_imports_no_matplotlib_for_the_figure_workers():
    code = ("import sys, drake_aerial.experiments.figure_workers, "
            "drake_aerial.simulation.stand_in; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))")
    root = pathlib.Path(drake_aerial.__file__).parents[1]  # this tree's package
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env=dict(os.environ, PYTHONPATH=str(root)))
    assert done.stdout.strip() == "[]"


def test_the_figures_are_dealt_to_the_two_processes_by_their_times():
    """Each to the one with the less so far, the longest first: the two shares' times
    differ by no more than the shortest figure's."""
    for log in ({}, {"rotor_thrusts": 1, "normal_force": 1, "estimation_nees": 1}):
        names = figures.figure_names(log)
        mine, theirs = figure_workers._deal(names)
        assert sorted(mine + theirs) == sorted(names)
        assert "fig4_snapshots.png" in theirs  # the longest: the fork's
        times = [sum(figure_workers._COST[name] for name in share)
                 for share in (mine, theirs)]
        assert abs(times[0] - times[1]) <= min(figure_workers._COST.values()) + 1e-12
