"""Fixtures: pathkd-server started on a free loopback port, and connected clients.

The executables come from $PATHKD_SERVER and $PATHKD_TRACE (CTest passes the built
targets); without them, build/server/pathkd-server and build/clients/trace/pathkd-trace
of the repository are used. Tests fail, never skip, when they are missing.
"""

from __future__ import annotations

import collections
import os
import re
import signal
import subprocess
import threading
from pathlib import Path
from typing import Iterator, List, Optional

import pytest

import pathkd

REPO = Path(__file__).resolve().parents[2]



def _executable(variable: str, default: str) -> Path:
    value = os.environ.get(variable)
    path = Path(value) if value else REPO / default
    if not path.is_file():
        pytest.fail(
            f"{path} does not exist: set {variable} or build it "
            f"(cmake --build build --target {path.name})",
            pytrace=False,
        )
    return path


class ServerProcess:
    """pathkd-server as a child process on 127.0.0.1 and the port the OS picks."""

    def __init__(self, exe: Path, *args: str, timeout: float = 60.0) -> None:
        self.proc = subprocess.Popen(
            [str(exe), "--listen", "127.0.0.1:0", "--log-level", "warn", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.output: collections.deque = collections.deque(maxlen=200)
        ready = threading.Event()
        self.address: Optional[str] = None

        def drain() -> None:  # keeps the server's stdout from filling up
            for line in self.proc.stdout:
                self.output.append(line.rstrip())
                m = re.match(r"listening on (\S+):(\d+)$", line.strip())
                if m and self.address is None:
                    self.address = f"{m.group(1)}:{m.group(2)}"
                    ready.set()
            ready.set()

        self._drain = threading.Thread(target=drain, daemon=True)
        self._drain.start()
        if not ready.wait(timeout) or self.address is None:
            self.proc.kill()
            raise RuntimeError(
                f"pathkd-server did not print 'listening on': {list(self.output)}"
            )

    def connect(self, **kwargs) -> pathkd.Client:
        kwargs.setdefault("timeout", 120.0)
        return pathkd.connect(self.address, **kwargs)

    def stop(self) -> int:
        """SIGTERM; the server exits 0 (README)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise
        self._drain.join(5)
        return self.proc.returncode


@pytest.fixture(scope="session")
def server_exe() -> Path:
    return _executable("PATHKD_SERVER", "build/server/pathkd-server")


@pytest.fixture(scope="session")
def trace_exe() -> Path:
    return _executable("PATHKD_TRACE", "build/clients/trace/pathkd-trace")


@pytest.fixture(scope="session")
def server(server_exe: Path) -> Iterator[ServerProcess]:
    s = ServerProcess(server_exe)
    yield s
    rc = s.stop()
    assert rc == 0, f"pathkd-server exited {rc}: {list(s.output)[-20:]}"


@pytest.fixture
def client(server: ServerProcess) -> Iterator[pathkd.Client]:
    with server.connect() as c:
        yield c


@pytest.fixture
def start_server(server_exe: Path):
    """Starts a server with extra options; stopped at the end of the test."""
    started: List[ServerProcess] = []

    def start(*args: str) -> ServerProcess:
        s = ServerProcess(server_exe, *args)
        started.append(s)
        return s

    yield start
    for s in started:
        s.stop()
