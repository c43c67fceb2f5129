"""--dask_scheduler at an address that answers, but not as a dask scheduler: a bounded
handshake (connect, read dask's first message, within DASK_CONNECT_TIMEOUT_S) refuses it
in one line before anything is written, and nothing the answer holds is trusted for a
size. Each server is this test's own, on 127.0.0.1, answering at most one connection
(the check's) and stopped at the end; a real dask scheduler passes the same check."""

import http.server
import os
import socket
import struct
import subprocess
import sys
import threading
import time

import pytest

from hostile_files import refused
from drake_aerial.experiments import executors

#: The handshake's timeout in these tests (s): what a silent server costs each test.
TIMEOUT_S = 1.0


@pytest.fixture(autouse=True)
def _dask():
    if not os.environ.get("CI"):  # CI installs the dask extra (.ci/run): it must run there
        pytest.importorskip("distributed")


class _Server:
    """A TCP server on 127.0.0.1 that answers its first connection with ``answer`` (then
    holds it open, silent, until stopped), or runs ``handler`` on it."""

    def __init__(self, answer: bytes = b""):
        self._socket = socket.create_server(("127.0.0.1", 0))
        self._socket.settimeout(TIMEOUT_S * 10)
        self.address = "tcp://127.0.0.1:%d" % self._socket.getsockname()[1]
        self._answer, self._stop = answer, threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self):
        try:
            connection, _ = self._socket.accept()
        except OSError:
            return
        with connection:
            connection.sendall(self._answer)
            self._stop.wait(TIMEOUT_S * 10)

    def close(self):
        self._stop.set()
        self._socket.close()
        self._thread.join(TIMEOUT_S * 10)


@pytest.fixture
def short_timeout(monkeypatch):
    monkeypatch.setattr(executors, "DASK_CONNECT_TIMEOUT_S", TIMEOUT_S)


def _sweep(address, out):
    return ["sweep", "--samples", "2", "--scenario_text", "{duration: 0.05}",
            "--dask_scheduler", address, "--out", str(out)]


NOT_DASK = "its first answer is not dask's handshake"
ANSWERS = {
    "silent": (b"", "it sent no handshake within"),
    "garbage": (bytes(range(256)) * 16, NOT_DASK),
    # A length of 2^62 bytes (dask would allocate it: MemoryError, 3 EiB)
    "huge_length": (struct.pack("<Q", 2**62) + b"\0" * 64, NOT_DASK),
    # A length within the bound, but its frames' sizes do not add up to it
    "frame_sizes": (struct.pack("<QQQ", 24, 1, 2**40) + b"\0" * 8, NOT_DASK),
    "http_answer": (b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nhello", NOT_DASK),
}


@pytest.mark.parametrize("case", sorted(ANSWERS))
def test_a_server_that_is_not_a_scheduler_is_refused_in_one_line(tmp_path, capfd,
                                                                   short_timeout, case):
    answer, message = ANSWERS[case]
    server = _Server(answer)
    try:
        start = time.monotonic()
        refused(capfd, _sweep(server.address, tmp_path / "out"), tmp_path,
                message=f"--dask_scheduler {server.address}: not a dask scheduler ({message}")
        assert time.monotonic() - start < TIMEOUT_S + 5.0  # (dask's import, the first time)
    finally:
        server.close()


def test_an_http_server_is_refused_in_one_line(tmp_path, capfd, short_timeout):
    # An HTTP server waits for a request: dask's handshake never comes.
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        address = "tcp://127.0.0.1:%d" % httpd.server_address[1]
        refused(capfd, _sweep(address, tmp_path / "out"), tmp_path,
                message=f"{address}: not a dask scheduler (it sent no handshake within")
    finally:
        httpd.shutdown()
        httpd.server_close()
        thread.join(TIMEOUT_S * 10)


def test_a_closed_port_cannot_connect(tmp_path, capfd, short_timeout):
    with socket.create_server(("127.0.0.1", 0)) as taken:
        address = "tcp://127.0.0.1:%d" % taken.getsockname()[1]
    refused(capfd, _sweep(address, tmp_path / "out"), tmp_path, message="cannot connect")


SCHEDULER = """
import asyncio
from distributed import Scheduler

async def main():
    async with Scheduler(host="127.0.0.1", port=0, dashboard_address=None) as scheduler:
        print(scheduler.address, flush=True)
        await asyncio.sleep(60)

asyncio.run(main())
"""


def test_a_dask_scheduler_passes_the_check(tmp_path):
    pytest.importorskip("distributed")
    process = subprocess.Popen([sys.executable, "-c", SCHEDULER], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True)
    try:
        address = process.stdout.readline().strip()
        assert address.startswith("tcp://127.0.0.1:"), "the scheduler did not start"
        executors.check_scheduler(address, timeout=executors.DASK_CONNECT_TIMEOUT_S)
    finally:
        process.kill()
        process.wait(timeout=30)
