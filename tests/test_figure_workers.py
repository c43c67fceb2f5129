"""`simulate` draws a long run's figures in a worker process and a fork of it: the same set
of files as when its own process draws them, the figures byte for byte, metrics.json and
log.npz with the same contents; a figure that fails in either fails the command with its
error."""

import json
import math

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.experiments import executors, figure_workers
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation import figures
from drake_aerial.simulation.outputs import time_series
from drake_aerial.simulation.run import simulate

TIMING = ("wall_time_s", "realtime_factor")


def _files(root) -> list[str]:
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())


def _simulate(out, monkeypatch, *, min_duration: float) -> list[int]:
    """`drake-aerial simulate` of 2 s of paper into ``out``; returns the number of
    processes each FigureWorkers drew in (1: this one)."""
    used = []

    class Spy(figure_workers.FigureWorkers):
        def __init__(self, processes):
            used.append(processes)
            super().__init__(processes)

    monkeypatch.setattr(figure_workers, "FigureWorkers", Spy)
    monkeypatch.setattr(figure_workers, "MIN_DURATION", min_duration)
    assert main(["simulate", "--scenario_name", "paper", "--scenario_text",
                 "{duration: 2.0}", "--out", str(out)]) == 0
    return used


def test_simulate_writes_the_same_files_whether_workers_or_its_own_process_draw(
        tmp_path, monkeypatch):
    if executors.local_cores() < figure_workers.PROCESSES:
        pytest.skip("one core: the figures are always drawn in the command's process")
    workers, alone = tmp_path / "workers", tmp_path / "alone"
    assert _simulate(workers, monkeypatch, min_duration=1.0) == [figure_workers.PROCESSES]
    assert _simulate(alone, monkeypatch, min_duration=math.inf) == [1]
    names = ["figures/" + name for name in figures.figure_names({})]
    assert _files(workers) == _files(alone) == sorted(names + ["log.npz", "metrics.json"])
    for name in names:
        assert (workers / name).read_bytes() == (alone / name).read_bytes(), name
    values = [json.loads((root / "metrics.json").read_text()) for root in (workers, alone)]
    for value in values:
        for key in TIMING:
            value.pop(key)
    assert values[0] == values[1]
    with np.load(workers / "log.npz") as first, np.load(alone / "log.npz") as second:
        assert first.files == second.files
        for key in first.files:
            assert first[key].dtype == second[key].dtype, key
            assert np.array_equal(first[key], second[key], equal_nan=True), key


def test_a_figure_that_fails_in_the_worker_or_its_fork_raises_its_error_in_the_command(
        tmp_path):
    if executors.local_cores() < figure_workers.PROCESSES:
        pytest.skip("one core: the figures are always drawn in the command's process")
    result = simulate(load_scenario(scenario_name="paper", scenario_text="{duration: 0.3}"))
    log = time_series(result)
    for missing, drawn_by in (("p_WE", "the worker"), ("joint_positions", "its fork")):
        broken = {key: value for key, value in log.items() if key != missing}
        with figure_workers.figure_workers(10.0) as drawing:
            drawn = drawing.draw(broken, tmp_path / missing, delta=0.1, jumps=())
            with pytest.raises(KeyError, match=missing):
                drawn()  # fig7 (p_WE) is the worker's, fig4 (joint positions) the fork's


def test_a_short_run_draws_in_the_command_s_own_process(tmp_path):
    with figure_workers.figure_workers(figure_workers.MIN_DURATION / 2) as drawing:
        assert drawing._pool is None


def test_a_figure_is_the_bytes_of_a_plain_savefig(tmp_path, monkeypatch):
    """write_figure's savefig without tight_layout's placeholder engine (one layout pass
    less) writes the PNG a plain savefig writes."""
    result = simulate(load_scenario(scenario_name="paper", scenario_text="{duration: 0.3}"))
    log = time_series(result)
    (tmp_path / "plain").mkdir()
    figures.write_figures(log, tmp_path / "written")
    plt = figures._pyplot()

    def plain(fig, path):
        fig.savefig(tmp_path / "plain" / path.name, format="png", dpi=figures.DPI)
        plt.close(fig)

    monkeypatch.setattr(figures, "_save_atomic", plain)
    for name in figures.figure_names(log):
        figures.write_figure(log, tmp_path, name)
        assert ((tmp_path / "written" / name).read_bytes()
                == (tmp_path / "plain" / name).read_bytes()), name


def _series(duration: float) -> dict:
    return time_series(simulate(load_scenario(
        scenario_name="paper", scenario_text=f"{{duration: {duration}}}")))


def test_fig4_draws_only_its_snapshot_of_a_log_which_a_log_cut_past_the_window_has_too(
        tmp_path):
    log = _series(6.3)
    snapshot = figures.snapshot_log(log)
    t = log["t"]
    t0, t1 = figures.SNAPSHOT_WINDOW
    assert snapshot["t"][0] < t0 <= snapshot["t"][1] and snapshot["t"][-2] <= t1 < \
        snapshot["t"][-1]                      # the window and one sample each side
    assert len(snapshot["t"]) < len(t) / 4
    again = figures.snapshot_log(snapshot)
    for key in figures.SNAPSHOT_KEYS:
        assert np.array_equal(again[key], snapshot[key]), key
    # Cut one sample past the window: the same; cut at its end: another window.
    last = int(np.searchsorted(t, t1 + 1e-9, "right"))
    for cut, same in ((last + 1, True), (last, False)):
        part = figures.snapshot_log({key: log[key][:cut] for key in figures.SNAPSHOT_KEYS})
        assert all(np.array_equal(part[key], snapshot[key])
                   for key in figures.SNAPSHOT_KEYS) is same, cut
    for name, source in (("whole", log), ("snapshot", snapshot)):
        (tmp_path / name).mkdir()
        figures.write_figure(source, tmp_path / name, "fig4_snapshots.png")
    assert ((tmp_path / "whole" / "fig4_snapshots.png").read_bytes()
            == (tmp_path / "snapshot" / "fig4_snapshots.png").read_bytes())


def test_simulate_hands_the_run_so_far_to_at_once_and_runs_the_same(tmp_path):
    scenario = load_scenario(scenario_name="paper", scenario_text="{duration: 0.3}")
    seen = []
    result = simulate(scenario, at=(0.12, seen.append))
    plain = simulate(scenario)
    assert len(seen) == 1
    times, _ = seen[0].logs["plant_state"]
    assert 0.12 <= times[-1] < 0.12 + 0.01 and times[-1] < result.sim_time
    for name, (t, data) in result.logs.items():
        assert np.array_equal(t, plain.logs[name][0]), name
        assert np.array_equal(data, plain.logs[name][1], equal_nan=True), name
    assert simulate(scenario, at=(1.0, seen.append)).sim_time == 0.3 and len(seen) == 1


def test_fig4_drawn_during_the_run_is_kept_only_for_the_same_snapshot():
    import concurrent.futures
    log = _series(6.2)
    drawing = figure_workers.FigureWorkers(1)
    done = concurrent.futures.Future()
    done.set_result("fig4_snapshots.png")
    snapshot = figures.snapshot_log(log)
    drawing._early = snapshot, done
    assert drawing._drawn_early(log)
    nudged = dict(snapshot, p_WB=snapshot["p_WB"].copy())
    nudged["p_WB"][3, 1] = np.nextafter(nudged["p_WB"][3, 1], np.inf)
    drawing._early = nudged, done
    assert not drawing._drawn_early(log)
    failed = concurrent.futures.Future()
    failed.set_exception(RuntimeError("a figure failed"))
    drawing._early = snapshot, failed
    assert not drawing._drawn_early(log)
    skipped = concurrent.futures.Future()  # the worker had no core to spare
    skipped.set_result(None)
    drawing._early = snapshot, skipped
    assert not drawing._drawn_early(log)


def test_a_run_past_fig4s_window_has_the_same_files_with_fig4_drawn_during_it(
        tmp_path, monkeypatch):
    if executors.local_cores() < figure_workers.PROCESSES:
        pytest.skip("one core: the figures are always drawn in the command's process")
    kept = []
    drawn_early = figure_workers.FigureWorkers._drawn_early
    monkeypatch.setattr(figure_workers.FigureWorkers, "_drawn_early",
                        lambda self, log: kept.append(drawn_early(self, log)) or kept[-1])
    roots = {}
    for name, min_duration in (("workers", 1.0), ("alone", math.inf)):
        monkeypatch.setattr(figure_workers, "MIN_DURATION", min_duration)
        roots[name] = tmp_path / name
        assert main(["simulate", "--scenario_name", "paper", "--scenario_text",
                     "{duration: 6.3}", "--out", str(roots[name])]) == 0
    assert len(kept) == 1  # (True where the worker had a core to spare for it)
    names = ["figures/" + name for name in figures.figure_names({})]
    assert _files(roots["workers"]) == _files(roots["alone"])
    for name in names + ["log.npz"]:
        assert (roots["workers"] / name).read_bytes() == (roots["alone"] / name).read_bytes(), \
            name


def test_the_worker_draws_during_the_run_only_with_a_core_to_spare(tmp_path, monkeypatch):
    log = _series(6.2)
    snapshot = figures.snapshot_log(log)
    monkeypatch.setattr(figure_workers, "_spare_core", False)
    assert figure_workers._draw_during_run(snapshot, tmp_path, "fig4_snapshots.png") is None
    assert not (tmp_path / "fig4_snapshots.png").exists()
    monkeypatch.setattr(figure_workers, "_spare_core", True)
    path = figure_workers._draw_during_run(snapshot, tmp_path, "fig4_snapshots.png")
    (tmp_path / "whole").mkdir()
    whole = figures.write_figure(log, tmp_path / "whole", "fig4_snapshots.png")
    assert path == tmp_path / "fig4_snapshots.png"
    assert path.read_bytes() == whole.read_bytes()
