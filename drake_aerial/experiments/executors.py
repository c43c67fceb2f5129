"""Where a sweep's samples run, behind one ``concurrent.futures.Executor`` interface:
in this process, on local worker processes, or on dask.distributed (a LocalCluster or a
running scheduler; the optional ``dask`` extra).

Python systems hold the GIL and Drake objects do not pickle, so every worker is a process
of its own (one thread) that builds its own diagram from the sample's scenario text. A
local worker that dies costs only the call it was running, and workers end with the
sweep however it ends (see ``worker_pool``); a dask task stops when its client goes (see
``cancellable``).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import ctypes
import logging
import os
import socket
import struct
import threading
import time
from dataclasses import dataclass

from drake_aerial.experiments.worker_pool import WorkerPool
from drake_aerial.validation import BadInputError, one_line


def local_cores() -> int:
    """The cores this process may run on (the default number of workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


@dataclass
class Where:
    """Where to run: ``workers`` local processes (1: in this process), or dask."""
    workers: int = 1
    dask_local: int | None = None       # a LocalCluster of this many worker processes
    dask_scheduler: str | None = None   # the address of a running scheduler

    def capped(self, samples: int) -> "Where":
        """No more local workers than ``samples`` (a running cluster is taken as it is)."""
        return Where(min(self.workers, samples),
                     None if self.dask_local is None else min(self.dask_local, samples),
                     self.dask_scheduler)

    def describe(self) -> str:
        if self.dask_scheduler is not None:
            return f"the dask scheduler at {self.dask_scheduler}"
        if self.dask_local is not None:
            return f"a dask LocalCluster of {self.dask_local} workers"
        return "this process" if self.workers == 1 else f"{self.workers} local processes"


class InlineExecutor(concurrent.futures.Executor):
    """Runs each call at ``submit``, in this process (a serial sweep; an interrupt
    reaches the simulation directly)."""

    def submit(self, fn, /, *args, **kwargs):
        future = concurrent.futures.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as e:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(e)
        return future


#: How long a connection to a running dask scheduler may take before the sweep is
#: refused (s): the check comes before anything is written.
DASK_CONNECT_TIMEOUT_S = 5


@contextlib.contextmanager
def _process_pool(workers: int):
    pool = WorkerPool(workers)
    try:
        yield pool
    except BaseException:
        # Interrupted (or failed): end the running samples now rather than wait for them.
        pool.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _dask():
    try:
        from dask import distributed
    except ImportError:
        raise BadInputError("--dask_local and --dask_scheduler need dask.distributed: "
                            "pip install 'drake-aerial[dask]'") from None
    return distributed


def check_where(where: Where) -> None:
    """What can be checked of ``where`` without starting it (before anything is written):
    dask is installed when asked for, and a scheduler's address answers as one."""
    if where.dask_local is not None or where.dask_scheduler is not None:
        _dask()
    if where.dask_scheduler is not None:
        check_scheduler(where.dask_scheduler)


#: The largest first message of a dask scheduler read (bytes): its handshake (a few
#: hundred bytes of msgpack) is far smaller; a larger length is not a scheduler's.
MAX_HANDSHAKE_BYTES = 64 * 1024
#: A key of every dask handshake (distributed.comm.core: Comm.handshake_info).
_HANDSHAKE_KEY = b"pickle-protocol"


def _tcp_address(address: str) -> tuple[str, int] | None:
    """(host, port) of a tcp:// address (or host:port, which dask reads as one); None
    for another scheme or form (dask checks those itself)."""
    scheme, _, rest = address.rpartition("://")
    if scheme not in ("", "tcp"):
        return None
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        return None  # (dask names what is wrong with it)
    return host, int(port)


def _receive(sock, count: int, deadline: float) -> bytes:
    data = b""
    while len(data) < count:
        sock.settimeout(max(deadline - time.monotonic(), 0.01))
        chunk = sock.recv(count - len(data))
        if not chunk:
            raise ConnectionError("the connection was closed")
        data += chunk
    return data


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """A bounded handshake with the server at ``address`` (tcp): connect, and read the
    first message a dask scheduler sends, all within ``timeout`` s (None:
    DASK_CONNECT_TIMEOUT_S); a BadInputError when nothing answers, or the answer is not
    dask's handshake (a length beyond MAX_HANDSHAKE_BYTES, a frame count or frame sizes
    that do not add up, no handshake key). Nothing read is trusted for a size before it
    is checked."""
    target = _tcp_address(address)
    if target is None:
        return
    timeout = DASK_CONNECT_TIMEOUT_S if timeout is None else timeout
    deadline = time.monotonic() + timeout
    where = f"--dask_scheduler {address}"
    try:
        with socket.create_connection(target, timeout=timeout) as sock:
            try:
                (total,) = struct.unpack("<Q", _receive(sock, 8, deadline))
                if not 16 <= total <= MAX_HANDSHAKE_BYTES:
                    raise ValueError
                message = _receive(sock, total, deadline)
                (frames,) = struct.unpack_from("<Q", message)
                if not 1 <= frames <= 64 or 8 * (frames + 1) > total:
                    raise ValueError
                sizes = struct.unpack_from(f"<{frames}Q", message, 8)
                if 8 * (frames + 1) + sum(sizes) != total or _HANDSHAKE_KEY not in message:
                    raise ValueError
            except (socket.timeout, TimeoutError):
                raise BadInputError(f"{where}: not a dask scheduler (it sent no handshake "
                                    f"within {timeout:g} s)") from None
            except (ValueError, struct.error, ConnectionError):
                raise BadInputError(f"{where}: not a dask scheduler (its first answer is "
                                    "not dask's handshake)") from None
    except OSError as e:
        raise BadInputError(f"{where}: cannot connect ({one_line(e)})") from None


@contextlib.contextmanager
def _dask_client(where: Where):
    distributed = _dask()
    with contextlib.ExitStack() as stack:
        if where.dask_scheduler is not None:
            try:
                client = stack.enter_context(distributed.Client(
                    where.dask_scheduler, timeout=f"{DASK_CONNECT_TIMEOUT_S}s"))
            except (OSError, ValueError, TypeError) as e:
                raise BadInputError(f"--dask_scheduler {where.dask_scheduler}: cannot "
                                    f"connect ({one_line(e)})") from None
            except MemoryError:  # a size in an answer that passed the handshake's check
                raise BadInputError(f"--dask_scheduler {where.dask_scheduler}: not a dask "
                                    "scheduler (an answer announces more bytes than this "
                                    "machine has)") from None
        else:
            # One single-threaded worker process per sample in flight (the GIL), no
            # dashboard (its port may be taken), and only errors in the log.
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=where.dask_local, threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.ERROR))
            client = stack.enter_context(distributed.Client(cluster))
        yield client


class TaskCancelled(BaseException):
    """Raised in a dask task whose client is gone (not an Exception: nothing records it
    as the sample's failure)."""


#: How often a dask task checks that its result is still wanted (s).
CANCEL_CHECK_PERIOD_S = 1.0


def cancellable(fn, *args):
    """Runs ``fn(*args)``; on a dask worker it is stopped (TaskCancelled raised in its
    thread) once the worker no longer wants the result, as when the client that asked for
    it is gone: a running task of a killed sweep does not run on for minutes."""
    try:
        from distributed import get_worker
        worker = get_worker()
        key = worker.get_current_task()
    except (ImportError, ValueError):  # not on a dask worker
        return fn(*args)
    thread, done = threading.get_ident(), threading.Event()

    def watch():
        while not done.wait(CANCEL_CHECK_PERIOD_S):
            task = worker.state.tasks.get(key)
            if task is None or task.state in ("cancelled", "released", "forgotten"):
                ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread),
                                                           ctypes.py_object(TaskCancelled))
                return

    threading.Thread(target=watch, daemon=True, name="cancel-watch").start()
    try:
        return fn(*args)
    finally:
        done.set()


class _DaskExecutor(concurrent.futures.Executor):
    """A dask client's executor whose calls stop when the client goes (``cancellable``)."""

    def __init__(self, executor):
        self._executor = executor

    def submit(self, fn, /, *args, **kwargs):
        if kwargs:
            raise TypeError("dask calls take positional arguments only")
        return self._executor.submit(cancellable, fn, *args)

    def shutdown(self, wait=True, *, cancel_futures=False):
        self._executor.shutdown(wait=wait)


@contextlib.contextmanager
def open_executor(where: Where):
    """Yields ``(executor, slots)``: a concurrent.futures Executor and how many calls it
    runs at once (the caller keeps that many in flight)."""
    if where.dask_local is not None or where.dask_scheduler is not None:
        with _dask_client(where) as client:
            slots = where.dask_local or max(1, sum(client.nthreads().values()))
            # pure=False: a resubmitted sample runs again rather than reusing a result.
            executor = _DaskExecutor(client.get_executor(pure=False))
            try:
                yield executor, slots
            finally:
                executor.shutdown(wait=False)
    elif where.workers <= 1:
        yield InlineExecutor(), 1
    else:
        with _process_pool(where.workers) as pool:
            yield pool, where.workers
