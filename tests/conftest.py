"""Real plansidecar servers for tests: subprocesses on free loopback ports.

Fixtures (use these from any test folder):

``plansidecar_server`` (session) -> RunningServer
    One shared ``serve --robot panda --workers 2`` without a token. Don't stop it; name your
    own ``scene`` if you change the world, and don't rely on its last known robot state.

``shared_server`` (session) -> ``(*args: str, token: str | None = None) -> RunningServer``
    A server with extra ``serve`` options, started once per distinct (args, token) and kept for
    the whole session (e.g. ``shared_server("--workers", "1", "--max-queue", "1")``).

``server_factory`` (function) -> ``(*args: str, token: str | None = None, env: dict | None = None)
-> RunningServer``
    A server of the test's own, which it may signal or stop; whatever is left is stopped at
    the end of the test.

RunningServer:
    ``endpoint`` ("tcp://127.0.0.1:PORT"), ``host``, ``port``, ``token``, ``pid``, ``process``
    (subprocess.Popen); ``request(message, timeout_ms=10000, delimiter=True) -> dict`` (one
    DEALER round trip; adds ``api_token`` when the server has one and the message has none);
    ``ping() -> dict``; ``worker_pids() -> list[int]``; ``stop(timeout_s=30) -> int`` (SIGTERM,
    then SIGKILL; returns the exit code); ``output() -> tuple[str, str]`` (stdout, stderr so far);
    ``curve_public_key`` (Z85 str, or None): set when ``args`` (``--curve-secret-key``) or ``env``
    (``PLANSIDECAR_CURVE_SECRET_KEY[_FILE]``) give the server a key; ``request`` then talks CURVE.

Every server runs ``python -m plansidecar.service serve --robot panda --host 127.0.0.1
--port <free> <args>`` with the PLANSIDECAR_* / MOVEIT2_API_TOKEN environment cleared, waits
(bounded) until ping answers, and logs to files rather than pipes, so a chatty server can never
block on a full pipe.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zmq

READY_TIMEOUT_S = 90.0
"""Generous: on a loaded 2-core machine several servers may load their robots at once."""


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _clean_env(extra: dict[str, str] | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("PLANSIDECAR_") and k != "MOVEIT2_API_TOKEN"}
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra or {})
    return env


class RunningServer:
    def __init__(self, args: tuple[str, ...], token: str | None = None, env: dict[str, str] | None = None) -> None:
        self.host = "127.0.0.1"
        self.port = free_port()
        self.token = token
        self.endpoint = f"tcp://{self.host}:{self.port}"
        self.curve_public_key = _curve_public_key(args, env)
        self._logdir = Path(tempfile.mkdtemp(prefix="plansidecar-test-"))
        self._stdout = open(self._logdir / "stdout", "w+b")  # noqa: SIM115 - closed in stop()
        self._stderr = open(self._logdir / "stderr", "w+b")  # noqa: SIM115
        command = [sys.executable, "-m", "plansidecar.service", "serve", "--robot", "panda",
                   "--host", self.host, "--port", str(self.port), *args]
        if token is not None:
            command += ["--api-token", token]
        self.process = subprocess.Popen(command, stdout=self._stdout, stderr=self._stderr, env=_clean_env(env))
        self.pid = self.process.pid
        try:
            self._wait_ready()
        except BaseException:
            self.stop(5.0)
            raise

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited with {self.process.returncode}:\n{self.output()[1][-3000:]}")
            try:
                reply = self.request({"endpoint": "ping"}, timeout_ms=500)
            except TimeoutError:
                continue
            if reply.get("status") == "ok" or reply.get("error") == "unauthorized":
                return  # answering (the second: a token came from env the test set on purpose)
            raise RuntimeError(f"server answered ping with {reply}")
        raise RuntimeError(f"server not ready within {READY_TIMEOUT_S} s:\n{self.output()[1][-3000:]}")

    def request(self, message: dict[str, Any], timeout_ms: int = 10_000, delimiter: bool = True) -> dict[str, Any]:
        """One request on a fresh DEALER socket; TimeoutError when no reply comes in time."""
        message = dict(message)
        if self.token is not None and "api_token" not in message:
            message["api_token"] = self.token
        message.setdefault("request_id", uuid.uuid4().hex)
        context = zmq.Context.instance()
        sock = context.socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        if self.curve_public_key is not None:
            sock.curve_serverkey = self.curve_public_key.encode()
            sock.curve_publickey, sock.curve_secretkey = zmq.curve_keypair()
        try:
            sock.connect(self.endpoint)
            body = msgpack.packb(message, use_bin_type=True)
            sock.send_multipart([b"", body] if delimiter else [body])
            if not sock.poll(timeout_ms, zmq.POLLIN):
                raise TimeoutError(f"no reply to {message.get('endpoint')} within {timeout_ms} ms")
            return msgpack.unpackb(sock.recv_multipart()[-1], raw=False)
        finally:
            sock.close(0)

    def ping(self) -> dict[str, Any]:
        return self.request({"endpoint": "ping"})

    def worker_pids(self) -> list[int]:
        """The server's worker processes (spawned children, not multiprocessing's resource tracker)."""
        pids = []
        for task in Path(f"/proc/{self.pid}/task").iterdir():
            for child in (task / "children").read_text().split():
                cmdline = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ")
                if b"multiprocessing.spawn" in cmdline and b"resource_tracker" not in cmdline:
                    pids.append(int(child))
        return pids

    def stop(self, timeout_s: float = 30.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
        for f in (self._stdout, self._stderr):
            if not f.closed:
                f.flush()
        return self.process.returncode

    def close(self) -> None:
        """Stop it and delete its log files."""
        self.stop()
        for f in (self._stdout, self._stderr):
            f.close()
        shutil.rmtree(self._logdir, ignore_errors=True)

    def output(self) -> tuple[str, str]:
        return ((self._logdir / "stdout").read_text(errors="replace"),
                (self._logdir / "stderr").read_text(errors="replace"))


def _curve_public_key(args: tuple[str, ...], env: dict[str, str] | None) -> str | None:
    """The server's CURVE public key when ``args`` or ``env`` give it a secret key (inline or a file)."""
    from plansidecar.service.cli.keygen import public_of, read_key

    env = env or {}
    if "--curve-secret-key" in args:
        value = args[args.index("--curve-secret-key") + 1]
    else:
        value = env.get("PLANSIDECAR_CURVE_SECRET_KEY_FILE") or env.get("PLANSIDECAR_CURVE_SECRET_KEY")
    return public_of(read_key(value, "test server key", secret=True)) if value else None


ServerFactory = Callable[..., RunningServer]


@pytest.fixture(scope="session")
def shared_server() -> Iterator[ServerFactory]:
    servers: dict[tuple[tuple[str, ...], str | None], RunningServer] = {}

    def get(*args: str, token: str | None = None) -> RunningServer:
        key = (args, token)
        if key not in servers:
            servers[key] = RunningServer(args, token)
        return servers[key]

    yield get
    for server in servers.values():
        server.close()


@pytest.fixture(scope="session")
def plansidecar_server(shared_server: ServerFactory) -> RunningServer:
    return shared_server("--workers", "2")


@pytest.fixture
def server_factory() -> Iterator[ServerFactory]:
    servers: list[RunningServer] = []

    def start(*args: str, token: str | None = None, env: dict[str, str] | None = None) -> RunningServer:
        server = RunningServer(args, token, env)
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.close()
