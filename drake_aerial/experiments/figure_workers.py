"""The figures of `simulate` drawn by two worker processes beside the command: started with
the run, each imports matplotlib while the simulation goes on; handed the time series when
it ends, they draw the figures in parallel, the longest first, while the command writes
the metrics and the logs. The files are those of `simulation.figures.write_figures`,
byte for byte.
"""

from __future__ import annotations

import contextlib
import pathlib

from drake_aerial.experiments.executors import local_cores
from drake_aerial.experiments.worker_pool import WorkerPool
from drake_aerial.simulation import figures

#: A run shorter than this (s, simulated) draws its figures in the command's own process:
#: the workers' start (an interpreter and matplotlib each, about 0.5 s of CPU) would take
#: longer than such a run, and the figures would wait for it.
MIN_DURATION = 2.0
#: Two workers: the figures' drawing is the longest part of the command after the run.
WORKERS = 2
#: The order the workers take the figures in, the longest to draw first (on `paper`), so
#: that the last one to finish is short.
_LONGEST_FIRST = ("fig7_ee_position.png", "fig4_snapshots.png", "fig8_ee_attitude_error.png",
                  "fig11_force_task.png", "fig10_rotor_thrusts.png", "fig9_base_force.png",
                  "fig5_rf_tracking.png", "fig6_joints.png")


class FigureWorkers:
    """Draws a run's figures: in ``workers`` worker processes started now (at least 2), or
    in this process (fewer)."""

    def __init__(self, workers: int):
        self._pool = WorkerPool(workers) if workers > 1 else None
        if self._pool is not None:
            for _ in range(workers):  # each starts one: the pool has no idle worker yet
                self._pool.submit(figures.warm)

    def draw(self, log: dict, out_dir: pathlib.Path, *, delta: float, jumps):
        """Starts drawing the figures of ``log`` into ``out_dir`` (created); returns a
        function that waits for them and returns their paths, in `write_figures`' order
        (the first error of a figure is raised there)."""
        out_dir = pathlib.Path(out_dir)
        if self._pool is None:
            paths = figures.write_figures(log, out_dir, delta=delta, jumps=jumps)
            return lambda: paths
        out_dir.mkdir(parents=True, exist_ok=True)
        names = figures.figure_names(log)
        drawn = {name: self._pool.submit(figures.write_figure, log, out_dir, name,
                                         delta=delta, jumps=jumps)
                 for name in sorted(names, key=_LONGEST_FIRST.index)}
        return lambda: [drawn[name].result() for name in names]

    def close(self, *, finished: bool) -> None:
        """Ends the workers: let them exit once idle (``finished``), else now."""
        if self._pool is None:
            return
        if not finished:
            self._pool.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)


@contextlib.contextmanager
def figure_workers(duration: float):
    """`FigureWorkers` for a run of ``duration`` simulated seconds: two worker processes
    when the run is long enough for them to start meanwhile and this process may use two
    cores, else this process alone. The workers end with the block."""
    workers = WORKERS if duration >= MIN_DURATION and local_cores() >= WORKERS else 1
    drawing = FigureWorkers(workers)
    finished = False
    try:
        yield drawing
        finished = True
    finally:
        drawing.close(finished=finished)
