"""Monte Carlo sweeps: many samples of a scenario (see ``sampling``) run on an executor
(see ``executors``), each sample's record appended to ``records.jsonl`` in the output
folder the moment it finishes, so that a killed sweep loses nothing it finished and
``--resume`` goes on where it stopped.

The output folder of a sweep holds:

- ``samples/NAME.yaml``: every sample's full Scenario (``drake-aerial simulate
  --scenario_file samples/NAME.yaml --scenario_name NAME`` reruns it);
- ``records.jsonl``: one JSON record per finished sample, in the order they finished;
- ``series/NAME.npz``: the sample's EE position and attitude errors at the log period;
- the summary set (``sweep.json``, ``summary.json``, ``figures/``), written at the end.

The folder's lock is held for the whole sweep. The samples and a new (or, resuming, the
kept) records file are published as one set before any sample runs, which also drops the
previous summary: at any moment the folder holds a finished sweep, or a sweep in progress
(records without a summary), never a summary beside records it does not describe. While
the sweep runs, records and series are written into the folder directly (a series file
atomically, before its record; a record as one appended, fsynced line, removed again if
it could not be written whole), never through a symbolic link, and the summary set is
published at the end like any command's set.

``--resume`` keeps the recorded samples whose scenario (and the files it reads) is
unchanged, and runs the others and the failed ones again; a records file that holds
samples beyond the count asked for, or another sweep's, is refused; a line of it that is
not a record is reported with its number and skipped.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import errno
import json
import os
import signal
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from drake_aerial.atomic import LockedFolder, publish
from drake_aerial.experiments.executors import Where, check_where, open_executor
from drake_aerial.experiments.sampling import Sample
from drake_aerial.validation import BadInputError, drake_condition, drake_failure

RECORDS, SERIES, SAMPLES = "records.jsonl", "series", "samples"
#: The summary set, published when every sample is recorded.
SUMMARY_FILES = frozenset({"sweep.json", "summary.json", "figures"})
#: Plain progress lines (not a terminal) come at most this often (s).
PROGRESS_PERIOD = 10.0


class UnfinishedSweepError(BadInputError):
    """--out holds a sweep in progress and --resume was not given."""


def _load_sample(name: str, scenario_yaml: str, implementation=None):
    from pydrake.common.yaml import yaml_load_typed

    from drake_aerial.scenario import Scenario
    scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml, child_name=name,
                               defaults=Scenario())
    scenario.controller.implementation = sample_implementation(scenario, implementation)
    return scenario.validate()


def sample_implementation(scenario, implementation=None) -> str:
    """How a sample's controller is built: ``implementation`` when given (``--blocks``:
    blocks), else the fused controller wherever it runs the sample (the same numbers,
    bit for bit: tests/test_fused_controller.py), the blocks where it does not
    (`loop.controller.fused_refusal`)."""
    from drake_aerial.control.config import Implementation
    from drake_aerial.loop.controller import fused_refusal
    if implementation is not None:
        return Implementation.read("implementation", implementation)
    return Implementation.BLOCKS if fused_refusal(scenario) else Implementation.FUSED


def _simulate(scenario) -> tuple[dict, dict]:
    """The metrics and the EE error series of one run."""
    from drake_aerial.simulation.outputs import metrics, time_series
    from drake_aerial.simulation.run import simulate
    result = simulate(scenario)
    series = time_series(result)
    errors = {key: np.asarray(series[key], dtype=np.float32)
              for key in ("t", "ee_position_error", "ee_attitude_error")}
    return metrics(result, series), errors


def _interrupted(error: BaseException) -> bool:
    """Whether an interrupt (a BaseException that is not an Exception) lies in the chain
    of ``error``: a library may wrap the signal handler's exception in its own."""
    seen = set()
    while error is not None and id(error) not in seen:
        if not isinstance(error, Exception):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def run_sample(name: str, scenario_yaml: str, implementation=None) -> dict:
    """A worker's job: builds and runs one sample (its controller built as
    `sample_implementation` says). Never raises for the sample's own failure: the
    outcome says "failed" and carries the error."""
    start = time.perf_counter()
    try:
        values, series = _simulate(_load_sample(name, scenario_yaml, implementation))
    except (Exception, SystemExit) as e:  # noqa: BLE001 - any failure of a sample is recorded
        failure = drake_failure(e)  # (SystemExit, or mid-run a RuntimeError of its text)
        if _interrupted(e) and failure is None:  # (a SystemExit not of Drake's: an exit)
            raise
        error = (f"{type(e).__name__}: {e}" if failure is None else
                 f"Drake's internal condition failed: {drake_condition(failure)}")
        return {"status": "failed", "error": error,
                "traceback": traceback.format_exc(), "metrics": None, "series": None,
                "wall_time_s": time.perf_counter() - start}
    return {"status": "diverged" if values["diverged"] else "ok", "error": None,
            "traceback": None, "metrics": values, "series": series,
            "wall_time_s": time.perf_counter() - start}


#: The keys of a record (what read_records accepts as one).
RECORD_KEYS = frozenset({"index", "name", "digest", "status", "error", "traceback",
                         "wall_time_s", "parameters", "metrics", "series"})
STATUSES = ("ok", "diverged", "failed")


class SweepWriteError(OSError):
    """A record or series could not be written (disk full, file-size limit): says how
    many samples the records file keeps."""


def _not_a_record(line: bytes) -> str | None:
    """Why ``line`` (with its newline) is not a record, or None if it is one."""
    try:
        record = json.loads(line)
    except ValueError:
        return "not JSON"
    if not isinstance(record, dict):
        return f"a JSON {type(record).__name__}, not a record"
    missing = RECORD_KEYS - set(record)
    if missing:
        return f"a JSON object without {', '.join(sorted(missing))}"
    index = record["index"]
    if not isinstance(index, int) or isinstance(index, bool) or index < 0:
        return "its index is not a sample index"
    if record["status"] not in STATUSES or not isinstance(record["name"], str) \
            or not isinstance(record["digest"], str):
        return "its status, name or digest is not one of a record"
    return None


def scan_records(path: Path) -> tuple[dict[int, dict], list[str], int]:
    """The records of a records file by sample index (the last of an index wins), the
    lines that are not records ("line N: why"; the records around them are kept), and the
    length of the file up to its last complete line (a torn last line, from a kill or a
    disk full in mid-write, lies after it)."""
    records, problems, good = {}, [], 0
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    with os.fdopen(fd, "rb") as f:
        data = f.read()
    for number, line in enumerate(data.splitlines(keepends=True), start=1):
        if not line.endswith(b"\n"):
            problems.append(f"line {number}: an incomplete last record (cut off in "
                            "mid-write); dropped")
            break
        good += len(line)
        why = _not_a_record(line)
        if why is not None:
            problems.append(f"line {number}: {why}; skipped")
            continue
        record = json.loads(line)
        records[record["index"]] = record
    return records, problems, good


def read_records(path: Path, *, repair: bool = False, stream=None) -> dict[int, dict]:
    """The records of a records file by sample index (see scan_records); the lines that
    are not records are reported on ``stream``, if given. With ``repair`` (the caller
    holds the folder's lock) a torn last line is cut off, so that the next record starts
    on a line of its own."""
    path = Path(path)
    if not os.path.lexists(path):
        return {}
    records, problems, good = scan_records(path)
    if stream is not None:
        for problem in problems:
            print(f"drake-aerial sweep: {path.name} {problem} ({len(records)} records "
                  "kept)", file=stream)
    if repair and good < path.stat().st_size:
        fd = os.open(path, os.O_WRONLY | os.O_NOFOLLOW)
        try:
            os.ftruncate(fd, good)
        finally:
            os.close(fd)
    return records


class RecordsFile:
    """Appends records to the records file, one line each, durably: the line is written
    whole (a short write is completed or undone), fsynced, and interrupts wait until it
    is (no torn line). The file is never reached through a symbolic link."""

    def __init__(self, path: Path):
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW,
                           0o666)

    def append(self, record: dict) -> None:
        """Raises OSError with nothing of the line left in the file when it cannot be
        written whole."""
        line = (json.dumps(record, allow_nan=False, sort_keys=True) + "\n").encode()
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            end = os.lseek(self._fd, 0, os.SEEK_END)
            try:
                written = 0
                while written < len(line):
                    count = os.write(self._fd, line[written:])
                    if count <= 0:
                        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                    written += count
                os.fsync(self._fd)
            except OSError:
                with contextlib.suppress(OSError):
                    os.ftruncate(self._fd, end)
                raise
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)

    def close(self) -> None:
        os.close(self._fd)


class Progress:
    """Samples done, failures and the ETA: a tqdm bar on a terminal, else a plain line
    every PROGRESS_PERIOD seconds."""

    def __init__(self, total: int, done: int, stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.total, self.done, self.failed, self.diverged = total, done, 0, 0
        self._start, self._ran, self._last = time.monotonic(), 0, time.monotonic()
        self._bar = None
        if self.stream.isatty():
            from tqdm import tqdm
            self._bar = tqdm(total=total, initial=done, unit="sample", file=self.stream,
                             dynamic_ncols=True, desc="sweep")

    def update(self, record: dict) -> None:
        self.done += 1
        self._ran += 1
        self.failed += record["status"] == "failed"
        self.diverged += record["status"] == "diverged"
        if self._bar is not None:
            self._bar.set_postfix(failed=self.failed, diverged=self.diverged, refresh=False)
            self._bar.update(1)
        elif time.monotonic() - self._last >= PROGRESS_PERIOD:
            self._last = time.monotonic()
            print(self.line(), file=self.stream, flush=True)

    def line(self) -> str:
        elapsed = time.monotonic() - self._start
        rate = self._ran / elapsed * 60 if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = f"{left / rate:.1f} min" if rate > 0 else "?"
        return (f"sweep: {self.done}/{self.total} samples done, {self.failed} failed, "
                f"{self.diverged} diverged, {rate:.1f} samples/min, ETA {eta}")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _record(sample: Sample, outcome: dict) -> dict:
    return {"index": sample.index, "name": sample.name, "digest": sample.digest,
            "status": outcome["status"], "error": outcome["error"],
            "traceback": outcome["traceback"], "wall_time_s": outcome["wall_time_s"],
            "parameters": sample.parameters, "metrics": outcome["metrics"],
            "series": None if outcome["series"] is None else f"{SERIES}/{sample.name}.npz"}


def _lost_worker(error: BaseException) -> dict:
    """The outcome of a sample whose worker died (or whose executor failed it)."""
    return {"status": "failed", "error": f"the worker failed: {type(error).__name__}: "
            f"{error}", "traceback": None, "metrics": None, "series": None,
            "wall_time_s": None}


def _outcomes(executor, slots: int, samples: list[Sample], implementation=None):
    """Yields (sample, outcome) as samples finish, keeping ``slots`` of them in flight."""
    waiting = iter(samples)
    running = {}
    forced = () if implementation is None else (implementation,)
    while True:
        while len(running) < slots and (sample := next(waiting, None)) is not None:
            running[executor.submit(run_sample, sample.name, sample.scenario_yaml,
                                    *forced)] = sample
        if not running:
            return
        done, _ = concurrent.futures.wait(running, timeout=PROGRESS_PERIOD,
                                          return_when=concurrent.futures.FIRST_COMPLETED)
        for future in done:
            sample = running.pop(future)
            try:
                outcome = future.result()
            except (Exception, SystemExit) as e:  # noqa: BLE001 - a dead worker fails its
                if not isinstance(e, Exception) and drake_failure(e) is None:  # sample only
                    raise
                outcome = _lost_worker(e)
            yield sample, outcome


def _write_series(folder_fd: int, name: str, series: dict) -> None:
    """SERIES/NAME.npz, atomically, inside the series folder held open as ``folder_fd``
    (no link on the way is followed)."""
    final, tmp = f"{name}.npz", f".tmp-{name}-{os.getpid()}.npz"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o666,
                 dir_fd=folder_fd)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **series)
        os.replace(tmp, final, src_dir_fd=folder_fd, dst_dir_fd=folder_fd)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp, dir_fd=folder_fd)
        raise


def _start_set(lock: LockedFolder, samples: list[Sample], resume: bool) -> None:
    """Publishes the samples' scenarios with the records file (new, or kept when
    resuming) and drops the previous summary."""
    out = lock.out_dir
    owned = SUMMARY_FILES | {SAMPLES} | (set() if resume else {RECORDS, SERIES})
    with publish(lock.user_out_dir, owned=owned, lock=lock) as staging:
        folder = staging.folder / SAMPLES
        folder.mkdir()
        for sample in samples:
            (folder / f"{sample.name}.yaml").write_text(sample.scenario_yaml)
        if not (resume and (out / RECORDS).exists()):
            (staging.folder / RECORDS).touch()
        if not (resume and (out / SERIES).is_dir()):
            (staging.folder / SERIES).mkdir()


def _refuse_links(lock: LockedFolder) -> None:
    """A resumed sweep writes into its records file and series folder in place: neither
    may be a symbolic link (a write would land wherever it points)."""
    for name in (RECORDS, SERIES):
        if os.path.islink(lock.out_dir / name):
            raise BadInputError(
                f"--out {lock.user_out_dir}: {name} is a symbolic link; a sweep writes "
                f"only into its own files (replace the link with the {name} it names, or "
                "give another --out)")


def _previous_records(lock: LockedFolder, samples: list[Sample], resume: bool,
                      stream) -> dict:
    path = lock.out_dir / RECORDS
    if not resume:
        if os.path.lexists(path) and not (lock.out_dir / "summary.json").exists():
            raise UnfinishedSweepError(
                f"--out {lock.user_out_dir} holds an unfinished sweep ({path.name}): "
                "--resume continues it; delete the folder to start over")
        return {}
    _refuse_links(lock)
    records = read_records(path, repair=True, stream=stream)
    beyond = sorted(index for index in records if index >= len(samples))
    if beyond:
        raise BadInputError(
            f"--resume: {path.name} holds {len(records)} samples, up to "
            f"{records[beyond[-1]]['name']}, beyond the {len(samples)} asked for; give "
            "the same or a larger count (--samples, --seeds), or another --out")
    for sample in samples:
        record = records.get(sample.index)
        if record is not None and record["digest"] != sample.digest:
            raise BadInputError(f"--resume: {path} holds another sweep (sample "
                                f"{sample.name} differs); give another --out")
    return records


def run_samples(lock: LockedFolder, samples: list[Sample], where: Where, *,
                resume: bool = False, keep_failed: bool = False,
                stream=None, implementation=None) -> list[dict]:
    """Runs the samples not yet recorded (all of them unless ``resume``; resuming, the
    failed ones again unless ``keep_failed``) into the locked output folder; returns the
    records of ``samples``, in their order. Each sample's controller is built as
    `sample_implementation` says (``implementation``: that one for every sample).
    Everything that can be refused (the records, the executor: dask installed, its
    scheduler reachable) is checked before anything in the folder changes."""
    stream = sys.stderr if stream is None else stream
    check_where(where)
    records = _previous_records(lock, samples, resume, stream)
    records = {s.index: records[s.index] for s in samples if s.index in records}
    todo = [s for s in samples if s.index not in records
            or (not keep_failed and records[s.index]["status"] == "failed")]
    with contextlib.ExitStack() as stack:
        if todo:
            executor, slots = stack.enter_context(open_executor(where.capped(len(todo))))
        _start_set(lock, samples, resume)
        progress = Progress(len(samples), len(samples) - len(todo), stream)
        stack.callback(progress.close)
        appender = RecordsFile(lock.out_dir / RECORDS)
        stack.callback(appender.close)
        series_fd = os.open(lock.out_dir / SERIES,
                            os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
        stack.callback(os.close, series_fd)
        for sample, outcome in (_outcomes(executor, slots, todo, implementation)
                                if todo else ()):
            record = _record(sample, outcome)
            try:
                if outcome["series"] is not None:
                    _write_series(series_fd, sample.name, outcome["series"])
                appender.append(record)
            except OSError as e:
                raise SweepWriteError(
                    f"cannot write the record of {sample.name} in "
                    f"{lock.user_out_dir / RECORDS} ({e.strerror or e}): {len(records)} "
                    f"samples kept; --resume continues") from None
            records[sample.index] = record
            progress.update(record)
    return [records[s.index] for s in samples]


def recorded(out_dir: Path) -> int:
    """How many samples the records file of ``out_dir`` holds."""
    path = Path(out_dir) / RECORDS
    try:
        return len(read_records(path))
    except OSError:  # e.g. a symbolic link
        return 0
