"""Compiling the numba kernels ahead (`drake-aerial compile`, `make setup`), and the lines a
command prints when it has to compile some itself.

The kernels (``*_kernel.py``, ``*_kernels.py``) are compiled by numba on their first call
and cached next to their sources (``__pycache__/*.nbi``, ``*.nbc``); later processes load
them in well under a second. `compile_paths` makes those first calls: it runs code paths
of the commands (a shipped scenario's closed loop for a few control ticks, a Drake
trajectory, plans, the quadrotor baseline) on tiny durations, so that exactly the
signatures the commands use are compiled and cached. `drake-aerial compile` runs the
path of `simulate --scenario_name paper` (what `make run` reaches), `--all` every path
(`make test`); whatever else a command reaches compiles on its first call. While numba
compiles, a line per outermost kernel function says so, with its CPU time (that of the
kernels it compiles on the way included), and the end lists the CPU time per kernel
module (each function's own time: that of the kernels it compiles on the way is theirs).
"""

from __future__ import annotations

import copy
import os
import sys
import time
from collections import defaultdict
from contextlib import contextmanager

from numba.core import event


#: The code paths `drake-aerial compile --all` runs: (what, scenario name, scenario_text).
ALL_PATHS = (
    ("simulate", "paper", ""),               # sampled controllers, actuator chain
    ("simulate", "paper", "{controller: {implementation: fused}}"),  # sweeps' default
    ("simulate", "paper_nominal", ""),       # continuous controllers
    ("simulate", "paper_compensated", ""),   # momentum observers
    ("simulate", "paper_sensed", ""),        # the sensors and the state estimator
    ("simulate", "three_joint", ""),
    ("simulate", "waypoints", ""),           # rest-to-rest waypoint interpolation
    ("simulate", "waypoints", "{controller: {implementation: fused}}"),  # a flat output
                                             # other than the screw's, on the fused tick
    ("simulate", "paper", "{trajectory: !PoseKnots {times: [0, 2], positions: "
                          "[[1.3, 0, 0], [1.4, 0, 0.1]], rpy: [[0, 0, 0], [0, 0, 0.2]]}}"),
    ("plan", "paper", ""),
    ("plan", "waypoints", ""),
    ("optimize", "waypoints", ""),           # plan --optimize's constraints (quaternions)
    ("compare", "paper", ""),                # the quadrotor baseline's reference (jets)
)
#: What `drake-aerial compile` runs: the path of `make run` (simulate paper), on the block
#: diagram and on the fused controller (what a sweep of paper runs).
PAPER_PATHS = ALL_PATHS[:2]
_SHORT = "duration: 0.01, metrics_window_start: 0.0"
#: numba's optimization level (NUMBA_OPT) for what the commands compile, unless NUMBA_OPT is
#: set: at 2 the paper run's kernels compile in about a quarter less CPU time than at
#: numba's default 3, and compute the same bits (every shipped scenario, its plan and
#: compare checked) in the same time within 3 % (a run's time within its noise).
OPT_LEVEL = 2


@contextmanager
def opt_level():
    """Compiles in the block at OPT_LEVEL, unless NUMBA_OPT is set (numba reads its
    environment again before each compile)."""
    if "NUMBA_OPT" in os.environ:
        yield
        return
    os.environ["NUMBA_OPT"] = str(OPT_LEVEL)
    try:
        yield
    finally:
        os.environ.pop("NUMBA_OPT", None)


class CompileTimes:
    """A numba compile-event listener: per kernel module, the CPU seconds spent compiling
    its own functions (a function's time less that of the kernels it compiles on the
    way). ``on_first(dispatcher)`` is called once, when the first compile starts; with
    ``verbose``, each outermost compile prints a line to ``stream``. CPU time (numba
    compiles on one core), so that the time spent waiting for a busy machine's cores does
    not count."""

    def __init__(self, *, verbose: bool = False, stream=None, on_first=None):
        self._listener = _Listener(self)
        self.module_seconds: dict[str, float] = defaultdict(float)
        self.functions = 0
        self._stack: list[list] = []  # [name, start, nested seconds]
        self._verbose, self._stream, self._on_first = verbose, stream or sys.stderr, on_first

    @property
    def seconds(self) -> float:
        """The CPU seconds of every compile so far."""
        return sum(self.module_seconds.values())

    def start(self, dispatcher):
        if self.functions == 0 and self._on_first is not None:
            self._on_first(dispatcher)
        self.functions += 1
        name = f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__name__}"
        if self._verbose and not self._stack:
            print(f"compiling {name} ...", end="", file=self._stream, flush=True)
        self._stack.append([name, time.process_time(), 0.0])

    def end(self, dispatcher):
        name, started, nested = self._stack.pop()
        total = time.process_time() - started
        module = name.rsplit(".", 1)[0]
        if module.split(".")[0] == "numba":  # what numba compiles for itself on the way
            module = "numba's own (array methods, builtins)"
        self.module_seconds[module] += total - nested
        if self._stack:
            self._stack[-1][2] += total
        elif self._verbose:
            print(f" {total:.1f} s", file=self._stream, flush=True)

    @contextmanager
    def listening(self):
        with event.install_listener("numba:compile", self._listener):
            yield self


class _Listener(event.Listener):
    def __init__(self, times: CompileTimes):
        self._times = times

    def on_start(self, ev):
        self._times.start(ev.data["dispatcher"])

    def on_end(self, ev):
        self._times.end(ev.data["dispatcher"])


def module_table(times: CompileTimes) -> str:
    """The compile CPU seconds per module, the longest first, and their total."""
    rows = sorted(times.module_seconds.items(), key=lambda item: -item[1])
    width = max(len(name) for name, _ in rows)
    lines = [f"  {name:<{width}}  {seconds:6.1f} s" for name, seconds in rows]
    lines.append(f"  {'total (' + str(times.functions) + ' functions)':<{width}}  "
                 f"{times.seconds:6.1f} s")
    return "\n".join(["compile time per module (CPU):"] + lines)


@contextmanager
def compile_notice(command: str, stream=None):
    """While ``command`` runs: when it compiles kernels (their cache is cold: a fresh clone,
    or a kernel `drake-aerial compile` left to its first use), a first line says so, a line
    per outermost kernel function follows on ``stream`` (stderr) with its CPU time, and a
    last one gives the total. Silent when every kernel comes from the cache."""
    stream = stream or sys.stderr

    def first(dispatcher):
        print(f"drake-aerial {command}: numba compiles the kernels this run needs, once "
              "(cached for later runs; `drake-aerial compile --all` compiles every kernel "
              "ahead):", file=stream, flush=True)

    times = CompileTimes(verbose=True, stream=stream, on_first=first)
    with opt_level(), times.listening():
        yield times
    if times.functions:
        print(f"drake-aerial {command}: compiled {times.functions} functions in "
              f"{times.seconds:.1f} s of CPU", file=stream, flush=True)


KERNEL_MODULES = (
    "drake_aerial.math.jet_kernels", "drake_aerial.math.so3_kernels",
    "drake_aerial.model.geometry_kernels",
    "drake_aerial.dynamics.decomposition_kernel", "drake_aerial.planning.flatness_kernels",
    "drake_aerial.planning.trajectory_kernels",
    "drake_aerial.planning.drake_trajectory_kernels",
    "drake_aerial.control.compensation_kernel", "drake_aerial.control.locked_kernel",
    "drake_aerial.control.shape_kernel", "drake_aerial.control.cascade_kernel",
    "drake_aerial.control.hybrid_kernels",
    "drake_aerial.simulation.divergence_kernel", "drake_aerial.sensing.eskf_kernels",
    "drake_aerial.sensing.sensor_kernels")


def kernels(module) -> list:
    """The numba dispatchers defined in ``module``."""
    from numba.core.registry import CPUDispatcher
    return [value for value in vars(module).values()
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ ==
            module.__name__]


def cache_is_cold() -> bool:
    """Whether some kernel has no valid entry in numba's cache (none, or one of an older
    source), so that its first call compiles it. The kernels numba inlines in their
    compiled callers (``inline="always"``) have none until Python calls them, which the
    commands do not: they do not count."""
    import importlib
    for name in KERNEL_MODULES:
        for dispatcher in kernels(importlib.import_module(name)):
            if dispatcher.targetoptions.get("inline") == "always":
                continue
            try:
                if not dispatcher._cache._cache_file._load_index():  # numba's own check
                    return True
            except (AttributeError, OSError):  # another numba version: assume warm
                return False
    return False


def ensure_compiled(scenario=None) -> None:
    """When the cache is cold, compiles in this process the kernels ``scenario`` reaches
    (a few control ticks of it; every kernel without one): before a command starts worker
    processes that would each compile them (inside `compile_notice`, it says so)."""
    if not cache_is_cold():
        return
    if scenario is None:
        compile_paths(ALL_PATHS, verbose=False)
        return
    from drake_aerial.simulation.run import simulate
    short = copy.deepcopy(scenario)
    short.duration = min(short.duration, 0.01)
    try:
        simulate(short)
    except Exception:  # noqa: BLE001 - the workers then compile what they need themselves
        pass


def _run(what: str, name: str, text: str) -> None:
    from drake_aerial.scenario import load_scenario
    overrides = "{" + _SHORT + (", " + text.strip()[1:-1] if text else "") + "}"
    scenario = load_scenario(scenario_name=name, scenario_text=overrides)
    if what == "simulate":
        from drake_aerial.simulation.run import simulate
        simulate(scenario)
    elif what == "compare":
        from drake_aerial.experiments.compare import compare
        compare(scenario)
    elif what == "optimize":
        from drake_aerial.experiments.optimize_outputs import optimize_scenario
        optimize_scenario(scenario)
    else:
        from drake_aerial.experiments.plan_outputs import scenario_plan
        scenario_plan(scenario)


def compile_paths(paths=PAPER_PATHS, stream=None, *, verbose: bool = True) -> CompileTimes:
    """Compiles (or loads from the cache) the kernels of ``paths`` (PAPER_PATHS, ALL_PATHS),
    with a line per outermost kernel on ``stream`` (stdout); returns the compile times per
    module (none when everything was cached)."""
    times = CompileTimes(verbose=verbose, stream=stream or sys.stdout)
    with opt_level(), times.listening():
        for what, name, text in paths:
            _run(what, name, text)
    return times


def compile_all(stream=None, *, verbose: bool = True) -> CompileTimes:
    """Compiles (or loads from the cache) every kernel the commands use (`compile_paths`
    of ALL_PATHS)."""
    return compile_paths(ALL_PATHS, stream, verbose=verbose)
