"""The figures of `simulate` drawn beside the command: a worker process started with the run
imports matplotlib while the simulation goes on and draws the figures on a stand-in of the
run's time series (`simulation.stand_in`), on renderers it keeps
(`simulation.figure_renderers`), so that their text is laid out already; handed the time
series when the run ends, it draws half of the figures and a fork of itself the other
half, in parallel, while the command writes the metrics and the logs. The files are those
of `simulation.figures.write_figures`, byte for byte.

The worker is spawned (a fresh interpreter: the command's own process runs Drake and numba
threads, which a fork would not carry); its helper is forked from it, a process that holds
numpy and matplotlib and nothing else, so that the second drawing process costs no second
interpreter and import.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import gc
import os
import pathlib
import pickle
import signal
import time
import traceback

import numpy as np

from drake_aerial.experiments.executors import local_cores
from drake_aerial.experiments.worker_pool import WorkerPool
from drake_aerial.simulation import figure_renderers, figures

#: A run shorter than this (s, simulated) draws its figures in the command's own process:
#: the worker's start (an interpreter and matplotlib, about 0.5 s of CPU) would take longer
#: than such a run, and the figures would wait for it.
MIN_DURATION = 2.0
#: The drawing processes: the worker and its fork.
PROCESSES = 2
#: Each figure's CPU time (s) in a worker that rehearsed it, on `paper` (Figs. 10-12,
#: which `paper` has not: about Fig. 8's); the figures are dealt to the two drawing
#: processes by it (`_deal`).
_COST = {"fig4_snapshots.png": 0.22, "fig7_ee_position.png": 0.13,
         "fig8_ee_attitude_error.png": 0.08, "fig12_estimation.png": 0.08,
         "fig11_force_task.png": 0.08, "fig10_rotor_thrusts.png": 0.08,
         "fig9_base_force.png": 0.065, "fig5_rf_tracking.png": 0.06,
         "fig6_joints.png": 0.045}
#: The share of a core below which a preparation of the worker (`_settled`) says the
#: machine has none to spare: with the simulation on one core of two and the worker
#: alone on the other, the worker's preparations get 0.95-1.0 of it; beside one more busy
#: process, about two thirds.
FREE_CORE = 0.85
#: The shortest preparation judged so (s): a shorter one's clocks say too little.
JUDGED = 0.02
#: (In the worker) whether its preparations had a core to themselves.
_spare_core = True
#: Figures a rehearsal does not speed up: Fig. 4's drawing is its 3-D axes', little of it
#: text (0.19-0.20 s of CPU in the fork either way, on `paper`).
_NOT_REHEARSED = ("fig4_snapshots.png",)
_PR_SET_PDEATHSIG = 1
#: Where this process's open files are listed (Linux), and the font files among them.
_OPEN_FILES = "/proc/self/fd"
_FONT_SUFFIXES = (".ttf", ".otf", ".ttc", ".afm", ".pfa", ".pfb")


#: Fig. 4, which the worker draws during a run that passes its window
#: (`FigureWorkers.early`).
FIG4 = "fig4_snapshots.png"
#: Simulated seconds of the run's logs before Fig. 4's window given to its early drawing,
#: and the least time past the window before it starts.
EARLY_MARGIN = 0.05


def _since(times, data, start: float):
    """A logger's (times, data[k, :]) from ``start`` on."""
    first = int(np.searchsorted(times, start, "left"))
    return times[first:], data[first:]


class FigureError(RuntimeError):
    """A figure failed in the worker's helper (the message holds its traceback)."""


def draw_in_two(log: dict, out_dir: pathlib.Path, names: list[str], *, delta: float,
                jumps) -> list[pathlib.Path]:
    """Writes the figures ``names`` of ``log`` into ``out_dir`` (which exists): some in
    this process, the others in a fork of it, about the same time each (`_deal`);
    returns their paths in the order of ``names``. Where fork is missing, or this
    process's open files cannot be listed (`_own_font_files`), all in this process."""
    mine, theirs = _deal(names)
    kwargs = {"delta": delta, "jumps": jumps}
    if not (mine and theirs) or not hasattr(os, "fork") or not os.path.isdir(_OPEN_FILES):
        mine, theirs = mine + theirs, []
    helper, read = (_fork_helper(log, out_dir, theirs, kwargs) if theirs else (None, None))
    try:
        paths = {name: figures.write_figure(log, out_dir, name, **kwargs) for name in mine}
    finally:
        failure = _join_helper(helper, read)
    if failure is not None:
        raise failure
    paths.update({name: pathlib.Path(out_dir) / name for name in theirs})
    return [paths[name] for name in names]


def _settled(prepare, *args, rehearsal: bool = False, **kwargs) -> None:
    """``prepare(*args, **kwargs)`` (run in the worker while the run goes on), then the
    worker's objects collected and the survivors frozen (`gc.freeze`): the collections
    the figures' drawing triggers later then leave them alone, in the worker and in its
    fork (where going through them would copy their memory, too).

    A preparation that got less than FREE_CORE of a core (its CPU time over its wall
    time) says that other work keeps the cores busy: the worker then drops its
    rehearsals, which would take their time from the simulation's."""
    global _spare_core
    if rehearsal and not _spare_core:
        return
    wall, cpu = time.perf_counter(), time.process_time()
    prepare(*args, **kwargs)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if wall >= JUDGED:
        _spare_core = _spare_core and cpu >= FREE_CORE * wall
    gc.collect()
    gc.freeze()


def _draw_during_run(log: dict, out_dir: pathlib.Path, name: str):
    """(In the worker, while the run goes on) writes the figure ``name`` of ``log`` and
    returns its path, if the worker's preparations had a core to themselves
    (`_settled`); else nothing (None): the drawing would take its time from the
    simulation's, and the figure is drawn after the run with the others."""
    if not _spare_core:
        return None
    return figures.write_figure(log, out_dir, name)


def _deal(names: list[str]) -> tuple[list[str], list[str]]:
    """``names`` dealt to this process and its fork (the figures of this process, the
    fork's), the longest first, each to the one with the less to draw so far (the first
    to the fork)."""
    shares, loads = ([], []), [0.0, 0.0]  # this process's, the fork's
    for name in sorted(names, key=lambda name: -_COST[name]):
        side = 1 if loads[1] <= loads[0] else 0
        shares[side].append(name)
        loads[side] += _COST[name]
    return shares


def _fork_helper(log, out_dir, names, kwargs) -> tuple[int, int]:
    """Forks the helper that writes ``names``; returns its pid and the pipe it reports on
    (nothing: done; else the pickled error)."""
    read, write = os.pipe()
    ready_read, ready_write = os.pipe()
    gc.freeze()  # (the log and what came with it: see _settled)
    pid = os.fork()
    if pid != 0:
        os.close(write)
        os.close(ready_write)
        try:
            os.read(ready_read, 1)  # the end of the file: the helper has its own fonts
        finally:
            os.close(ready_read)
        return pid, read
    # The helper: it ends with this worker (as the worker ends with the command).
    status = 0
    try:
        os.close(read)
        os.close(ready_read)
        try:
            _own_font_files()
        finally:
            os.close(ready_write)
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0,
                                                     0)
        for name in names:
            figures.write_figure(log, out_dir, name, **kwargs)
    except BaseException as e:  # noqa: BLE001 - reported to the worker
        status = 1
        try:
            message = pickle.dumps(e)
        except Exception:  # noqa: BLE001 - an error that does not pickle
            message = pickle.dumps(FigureError(traceback.format_exc()))
        with contextlib.suppress(OSError):
            os.write(write, message)
    finally:
        os._exit(status)  # no cleanup of the worker's state: it is not the helper's


def _own_font_files() -> None:
    """Gives this process (a fork) its own reading position in each font file it holds
    open: matplotlib keeps a font's file open and FreeType reads a glyph from it when it
    draws one, by a seek and a read; a fork shares the file's position with its parent, so
    that the two drawing at once would read each other's glyphs. Each such file is opened
    again and put in place of the shared one, at its position (the parent waits
    meanwhile)."""
    for name in os.listdir(_OPEN_FILES):
        fd = int(name)
        try:
            target = os.readlink(os.path.join(_OPEN_FILES, name))
        except OSError:  # closed meanwhile (the listing's own)
            continue
        if not target.lower().endswith(_FONT_SUFFIXES):
            continue
        fresh = os.open(target, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
        try:
            os.lseek(fresh, os.lseek(fd, 0, os.SEEK_CUR), os.SEEK_SET)
            os.dup2(fresh, fd, inheritable=False)
        finally:
            os.close(fresh)


def _join_helper(pid, read) -> BaseException | None:
    """Waits for the helper; returns its error, if it failed."""
    if pid is None:
        return None
    chunks = []
    with os.fdopen(read, "rb") as pipe:
        while chunk := pipe.read(65536):
            chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    if chunks:
        return pickle.loads(b"".join(chunks))
    if status != 0:
        return FigureError(f"the process drawing half of the figures (pid {pid}) ended "
                           f"with status {status}")
    return None


class FigureWorkers:
    """Draws a run's figures: in a worker process started now and a fork of it
    (``processes`` 2), or in this process (1)."""

    def __init__(self, processes: int):
        self._pool = WorkerPool(1) if processes > 1 else None
        self._rehearsals = []
        self._early = None  # (Fig. 4's snapshot_log, the future of its drawing)
        if self._pool is not None:
            self._pool.submit(figure_renderers.pool)
            self._pool.submit(_settled, figures.warm)

    def rehearse(self, stand_in, *, delta: float) -> None:
        """Has the worker draw the figures (but `_NOT_REHEARSED`) on ``stand_in()`` (a
        stand-in of the run's series: `simulation.stand_in`), one call a figure, while
        the run goes on and while the worker has a core to itself (`_settled`); those
        not begun when the real series comes (`draw`) are dropped. Nothing without a
        worker (``stand_in`` is not called)."""
        if self._pool is None:
            return
        log = stand_in()
        names = sorted(set(figures.figure_names(log)) - set(_NOT_REHEARSED),
                       key=lambda name: -_COST[name])
        self._rehearsals = [self._pool.submit(_settled, figures.rehearse, log, name,
                                              delta=delta, rehearsal=True)
                            for name in names]

    def early(self, out_dir: pathlib.Path, *, log_period: float):
        """For `simulate`'s ``at``: (a simulated time, a callback) that has the worker
        draw Fig. 4 into ``out_dir`` while the run goes on, from the run's series so far
        once it has passed Fig. 4's window (`figures.snapshot_log`: what Fig. 4 draws of
        the whole run's series too), if it has a core to spare (`_draw_during_run`);
        `draw` keeps that file if the whole run's series has the same window, else draws
        it again. None without a worker."""
        if self._pool is None:
            return None
        out_dir = pathlib.Path(out_dir)
        window = figures.SNAPSHOT_WINDOW

        def draw_fig4(so_far) -> None:
            from drake_aerial.simulation.outputs import time_series
            logs = {name: _since(times, data, window[0] - EARLY_MARGIN)
                    for name, (times, data) in so_far.logs.items()}
            try:
                snapshot = figures.snapshot_log(time_series(dataclasses.replace(
                    so_far, logs=logs)))
            except Exception:  # noqa: BLE001 - drawn with the others after the run
                return
            out_dir.mkdir(parents=True, exist_ok=True)
            future = self._pool.submit(_draw_during_run, snapshot, out_dir, FIG4)
            self._pool.wait_handed(future)
            self._early = snapshot, future

        return window[1] + max(EARLY_MARGIN, 5.0 * log_period), draw_fig4

    def draw(self, log: dict, out_dir: pathlib.Path, *, delta: float, jumps):
        """Starts drawing the figures of ``log`` into ``out_dir`` (created); returns a
        function that waits for them and returns their paths, in `write_figures`' order
        (a figure's error is raised there)."""
        out_dir = pathlib.Path(out_dir)
        for rehearsal in self._rehearsals:  # (their outcome is of no use to the figures)
            rehearsal.cancel()
        if self._pool is None:
            paths = figures.write_figures(log, out_dir, delta=delta, jumps=jumps)
            return lambda: paths
        out_dir.mkdir(parents=True, exist_ok=True)
        names = figures.figure_names(log)
        drawn_early = self._drawn_early(log)
        if drawn_early:
            names = [name for name in names if name != FIG4]
        drawn = self._pool.submit(draw_in_two, log, out_dir, names, delta=delta,
                                  jumps=jumps)
        # The series is sent before this process goes on (to the metrics and the log),
        # which would hold the GIL against the sending (`WorkerPool.wait_handed`).
        self._pool.wait_handed(drawn)
        if not drawn_early:
            return drawn.result
        return lambda: sorted(drawn.result() + [out_dir / FIG4],
                              key=lambda path: figures.figure_names(log).index(path.name))

    def _drawn_early(self, log: dict) -> bool:
        """Whether the worker drew Fig. 4 of ``log`` during the run: it had a core to
        spare for it, its drawing succeeded, on the same window of the series as
        ``log``'s, sample for sample."""
        if self._early is None or FIG4 not in figures.figure_names(log):
            return False
        snapshot, future = self._early
        # (Waits for it: the worker's next call anyway.)
        if future.exception() is not None or future.result() is None:
            return False
        whole = figures.snapshot_log(log)
        return all(snapshot[key].dtype == whole[key].dtype
                   and snapshot[key].shape == whole[key].shape
                   and snapshot[key].tobytes() == whole[key].tobytes() for key in whole)

    def close(self, *, finished: bool) -> None:
        """Ends the worker: let it exit once idle (``finished``), else now."""
        if self._pool is None:
            return
        if not finished:
            self._pool.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)


@contextlib.contextmanager
def figure_workers(duration: float):
    """`FigureWorkers` for a run of ``duration`` simulated seconds: a worker and its fork
    when the run is long enough for the worker to start meanwhile and this process may use
    two cores, else this process alone. The worker ends with the block."""
    processes = (PROCESSES if duration >= MIN_DURATION and local_cores() >= PROCESSES
                 else 1)
    drawing = FigureWorkers(processes)
    finished = False
    try:
        yield drawing
        finished = True
    finally:
        drawing.close(finished=finished)
