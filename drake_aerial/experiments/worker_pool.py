"""A pool of local worker processes that survives its workers: one that dies (kill -9, a
crash) fails only the call it was running, and another takes its place; every worker
ends when the process that started it does, however that ends.

Workers are spawned (a fresh interpreter each: forking a process that runs Drake and
numba threads is unsafe) and run one call at a time, sent over a pipe.
"""

from __future__ import annotations

import collections
import concurrent.futures
import contextlib
import ctypes
import multiprocessing
import multiprocessing.connection
import multiprocessing.resource_tracker
import os
import signal
import threading
import time

_PR_SET_PDEATHSIG = 1


def _end_with_parent(parent: int) -> None:
    """This process ends when ``parent`` does, however it ends: the kernel sends SIGKILL
    (PR_SET_PDEATHSIG, Linux) when the parent's thread that started us exits; elsewhere a
    thread watches the parent. Either way, a parent gone already ends us now."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):  # not Linux
        armed = False
    if os.getppid() != parent:  # it died before prctl took effect
        os._exit(1)
    if not armed:
        def watch():
            while os.getppid() == parent:
                time.sleep(1.0)
            os._exit(1)
        threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _quiet_worker(parent: int) -> None:
    """Workers leave interrupts to the parent, which ends them (SIGTERM, by default a
    quiet exit) when it is interrupted: Ctrl-C reaches the whole process group. They also
    end with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    _end_with_parent(parent)


class WorkerDiedError(RuntimeError):
    """The worker process running a call died (killed, or crashed)."""


def _worker_main(connection, parent: int) -> None:
    """A worker process: runs the calls it receives, one at a time, until told to stop
    (None) or its parent goes."""
    _quiet_worker(parent)
    while True:
        try:
            job = connection.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        fn, args, kwargs = job
        try:
            reply = ("ok", fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001 - handed to the parent
            reply = ("error", e)
        try:
            connection.send(reply)
        except Exception as e:  # noqa: BLE001 - e.g. an exception that does not pickle
            connection.send(("error", RuntimeError(f"{type(e).__name__}: {e}")))


def _death(process) -> str:
    code = process.exitcode
    if code is not None and code < 0:
        with contextlib.suppress(ValueError):
            return f"killed by {signal.Signals(-code).name}"
    return f"exit status {code}"


class _Worker:
    def __init__(self, context, parent: int):
        self.connection, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, parent),
                                       daemon=True, name="drake-aerial-worker")
        self.process.start()
        child.close()
        self.future = None  # the call it runs


class _Call(concurrent.futures.Future):
    """A submitted call's future; ``handed`` is set once the call is sent to a worker, or
    once the queue reaches it cancelled (or the pool drops it at its end)."""

    def __init__(self):
        super().__init__()
        self.handed = threading.Event()


class WorkerPool(concurrent.futures.Executor):
    """``workers`` local worker processes (spawned: a fresh interpreter each, as forking a
    process that runs Drake and numba threads is unsafe). A worker that dies fails only
    the call it was running (WorkerDiedError, with the cause) and is replaced; the other
    calls go on. Workers end with this process, however it ends (see _end_with_parent).

    ``submit`` starts the workers (a replacement too), with SIGINT blocked: the calling
    thread's mask survives spawn's exec (a thread's other than the main one does not), so
    that a Ctrl-C reaching the process group while a worker is still importing cannot
    kill it with a traceback; a SIGINT meant for this process waits until ``submit``
    returns. A thread of this process hands out the calls and collects their results; it
    starts a worker only when calls wait and no other is coming."""

    def __init__(self, workers: int):
        self._size, self._parent = workers, os.getpid()
        self._context = multiprocessing.get_context("spawn")
        self._queue: collections.deque = collections.deque()
        self._workers: list[_Worker] = []
        self._lock = threading.Lock()
        self._starting = 0  # workers being started by submit
        self._closing = False
        self._wake_read, self._wake_write = self._context.Pipe(duplex=False)
        # Started now, not at the first worker's start: starting it unblocks SIGINT.
        multiprocessing.resource_tracker.ensure_running()
        self._thread = threading.Thread(target=self._run, daemon=True,
                                        name="drake-aerial-pool")
        self._thread.start()

    def submit(self, fn, /, *args, **kwargs):
        future = _Call()
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            with self._lock:
                if self._closing:
                    raise RuntimeError("the worker pool is shut down")
                self._queue.append((future, (fn, args, kwargs)))
                start = self._room()
                self._starting += start
            if start:
                self._add_worker()
            self._wake()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        return future

    @staticmethod
    def wait_handed(future) -> None:
        """Waits until the call of ``future`` (from ``submit``) is sent to a worker, or will
        not be. The pool's thread sends it (pickled, through a pipe a worker reads as it
        comes): a caller that would compute meanwhile holds the GIL, which the thread then
        takes back only at each switch interval (5 ms), a large call taking tens of
        milliseconds so."""
        future.handed.wait()

    def _room(self) -> bool:
        """Under the lock: whether a queued call finds no idle worker, and one more may
        start."""
        idle = sum(w.future is None for w in self._workers)
        return len(self._queue) > idle and len(self._workers) + self._starting < self._size

    def _add_worker(self) -> None:
        """Starts a worker (counted in _starting by the caller)."""
        try:
            worker = _Worker(self._context, self._parent)
        finally:
            with self._lock:
                self._starting -= 1
        with self._lock:
            self._workers.append(worker)

    def _wake(self) -> None:
        with contextlib.suppress(OSError, ValueError):  # (closed once the pool ended)
            self._wake_write.send(None)

    def pids(self) -> list[int]:
        """The worker processes' ids (tests)."""
        return [w.process.pid for w in list(self._workers)]

    def _assign(self) -> None:
        with self._lock:
            # Calls wait, and no submit starts a worker for them (e.g. the workers died).
            fallback = self._room() and self._starting == 0 and not any(
                w.future is None for w in self._workers)
            if fallback:
                self._starting += 1
        if fallback:
            self._add_worker()
        with self._lock:
            while self._queue:
                if self._queue[0][0].cancelled():
                    self._queue.popleft()[0].handed.set()
                    continue
                idle = next((w for w in self._workers if w.future is None), None)
                if idle is None:
                    return
                future, job = self._queue.popleft()
                if not future.set_running_or_notify_cancel():
                    future.handed.set()
                    continue
                try:
                    idle.connection.send(job)
                except OSError as e:  # it died meanwhile: its sentinel says so next
                    future.set_exception(WorkerDiedError(f"the worker process "
                                                         f"(pid {idle.process.pid}) is gone "
                                                         f"({e})"))
                    continue
                finally:
                    future.handed.set()
                idle.future = future

    def _finished(self, worker: _Worker) -> None:
        try:
            status, value = worker.connection.recv()
        except (EOFError, OSError):
            return  # died: its sentinel reports it
        future, worker.future = worker.future, None
        if future is None:
            return
        if status == "ok":
            future.set_result(value)
        else:
            future.set_exception(value)

    def _died(self, worker: _Worker) -> None:
        worker.process.join()
        if worker.connection.poll():  # it finished its call before it died
            with contextlib.suppress(EOFError, OSError):
                self._finished(worker)
        with self._lock:
            self._workers.remove(worker)
        worker.connection.close()
        if worker.future is not None:
            worker.future.set_exception(WorkerDiedError(
                f"the worker process (pid {worker.process.pid}) died: "
                f"{_death(worker.process)}"))

    def _run(self) -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        while True:
            self._assign()
            with self._lock:
                busy = [w for w in self._workers if w.future is not None]
                if self._closing and not busy and not self._queue:
                    break
                workers = list(self._workers)
            ready = multiprocessing.connection.wait(
                [self._wake_read] + [w.connection for w in busy]
                + [w.process.sentinel for w in workers])
            if self._wake_read in ready:
                while self._wake_read.poll():
                    self._wake_read.recv()
            for worker in workers:
                if worker.future is not None and worker.connection in ready:
                    self._finished(worker)
                if worker.process.sentinel in ready:
                    self._died(worker)
        for worker in list(self._workers):
            with contextlib.suppress(OSError):
                worker.connection.send(None)
        for worker in list(self._workers):
            worker.process.join(timeout=10)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join()
            worker.connection.close()
        self._wake_read.close()

    def terminate(self) -> None:
        """Ends the workers now (SIGTERM): their calls fail."""
        for worker in list(self._workers):
            with contextlib.suppress(OSError):
                worker.process.terminate()

    def shutdown(self, wait=True, *, cancel_futures=False):
        with self._lock:
            self._closing = True
            if cancel_futures:
                while self._queue:
                    future = self._queue.popleft()[0]
                    future.cancel()
                    future.handed.set()
        self._wake()
        if wait:
            self._thread.join()
            self._wake_write.close()
