"""A server that dies and comes back on the same port: the same client keeps working."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from panda_states import READY

from plansidecar.client import PlannerClient, PlannerTimeoutError


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ServerOnPort:
    """``python -m plansidecar.service serve`` on a port this test chooses, restartable there."""

    def __init__(self, port: int, log: Path) -> None:
        self.port = port
        self.endpoint = f"tcp://127.0.0.1:{port}"
        self._log = log
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("PLANSIDECAR_") and k != "MOVEIT2_API_TOKEN"}
        with open(self._log, "ab") as log:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "plansidecar.service", "serve", "--robot", "panda", "--host", "127.0.0.1",
                 "--port", str(self.port), "--workers", "1"], stdout=log, stderr=log, env=env)
        with PlannerClient(self.endpoint, timeout_ms=500) as probe:
            deadline = time.monotonic() + 90
            while time.monotonic() < deadline:
                assert self.process.poll() is None, self._log.read_text()[-2000:]
                try:
                    probe.ping()
                    return
                except PlannerTimeoutError:
                    continue
        raise RuntimeError(f"server on {self.port} not ready:\n{self._log.read_text()[-2000:]}")

    def kill(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait(30)


@pytest.fixture
def server_on_port(tmp_path: Path) -> Iterator[ServerOnPort]:
    server = ServerOnPort(free_port(), tmp_path / "server.log")
    yield server
    server.kill()


def test_the_same_client_works_after_the_server_is_killed_and_restarted(server_on_port: ServerOnPort) -> None:
    server_on_port.start()
    with PlannerClient(server_on_port.endpoint, timeout_ms=20_000) as client:
        assert client.plan(READY, "arm", target_joints={"panda_joint1": 0.4}).success
        server_on_port.kill()
        with pytest.raises(PlannerTimeoutError):
            client.ping(timeout_ms=300)  # nobody there: a timeout, and the socket is replaced
        server_on_port.start()
        assert client.ping()["status"] == "ok"
        assert client.plan(READY, "arm", target_joints={"panda_joint1": 0.5}).success


def test_a_client_that_saw_no_timeout_reconnects_by_itself_after_a_restart(server_on_port: ServerOnPort) -> None:
    server_on_port.start()
    with PlannerClient(server_on_port.endpoint, timeout_ms=20_000) as client:
        assert client.ping()["status"] == "ok"
        server_on_port.kill()
        server_on_port.start()
        # No call timed out in between: the old socket reconnects on its own (ZMQ) and is reused.
        assert client.ping()["status"] == "ok"
