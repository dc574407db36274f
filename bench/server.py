"""A real ``plansidecar serve`` subprocess on a free loopback port, and its memory.

The harness talks to it only through the real client, exactly as an agent would.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .verify import PANDA_DIR

ROBOT_CONFIG = PANDA_DIR / "robot.yaml"
"""The MBM panda as a custom robot: URDF, SRDF, meshes and the acceleration limits."""


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class ServerOptions:
    workers: int | None = None
    """None: the server's default (one per core)."""
    realtime_priority: int = 0
    """The server's --realtime-priority (0: not passed)."""
    preempt_tick_ms: float = 0.0
    """The server's --preempt-tick (0: not passed)."""
    extra_args: Sequence[str] = field(default_factory=tuple)
    log_path: Path | None = None
    startup_timeout_s: float = 120.0


def realtime_permitted() -> bool:
    """Whether this machine lets the bench's processes use SCHED_RR priority 1."""
    from plansidecar.service.server.realtime import permitted

    return permitted(1)


def realtime_priority(choice: str) -> int:
    """The --realtime-priority to serve with: ``on`` 1, ``off`` 0, ``auto`` 1 where the kernel permits it."""
    if choice == "auto":
        return 1 if realtime_permitted() else 0
    return 1 if choice == "on" else 0


def serve_command(port: int, options: ServerOptions) -> list[str]:
    command = [sys.executable, "-m", "plansidecar.service", "serve", "--robot-config", str(ROBOT_CONFIG),
               "--host", "127.0.0.1", "--port", str(port), "--log-level", "WARNING"]
    if options.workers is not None:
        command += ["--workers", str(options.workers)]
    if options.realtime_priority:
        command += ["--realtime-priority", str(options.realtime_priority)]
    if options.preempt_tick_ms:
        command += ["--preempt-tick", f"{options.preempt_tick_ms:g}"]
    return command + list(options.extra_args)


class ServerProcess:
    """Start on enter (waiting until it answers ping), SIGTERM on exit (SIGKILL if it lingers)."""

    def __init__(self, options: ServerOptions | None = None) -> None:
        self.options = options or ServerOptions()
        self.port = free_port()
        self.endpoint = f"tcp://127.0.0.1:{self.port}"
        self.command = serve_command(self.port, self.options)
        self.process: subprocess.Popen[bytes] | None = None
        self.ping_reply: dict | None = None

    def __enter__(self) -> ServerProcess:
        log = open(self.options.log_path, "wb") if self.options.log_path else subprocess.DEVNULL
        self.process = subprocess.Popen(self.command, stdout=log, stderr=subprocess.STDOUT,
                                        start_new_session=True)
        self.ping_reply = self._wait_ready()
        return self

    def _wait_ready(self) -> dict:
        from .client_calls import ping_once

        deadline = time.monotonic() + self.options.startup_timeout_s
        while time.monotonic() < deadline:
            if self.process is not None and self.process.poll() is not None:
                raise RuntimeError(f"server exited with {self.process.returncode} before answering ping: "
                                   f"{' '.join(self.command)}{self._log_tail()}")
            reply = ping_once(self.endpoint, timeout_s=2.0)
            if reply is not None and not reply.get("error") and _workers_up(reply):
                return reply
            time.sleep(0.25)
        self.__exit__(None, None, None)
        raise TimeoutError(f"server did not answer ping within {self.options.startup_timeout_s} s")

    def _log_tail(self, lines: int = 5) -> str:
        """The end of the server's log, where it says why it stopped (a redirected log only)."""
        path = self.options.log_path
        if path is None:
            return ""
        try:
            tail = path.read_text(errors="replace").strip().splitlines()[-lines:]
        except OSError:
            return f" (log: {path})"
        return f" (log: {path}); it ends:\n" + "\n".join(tail)

    def __exit__(self, *exc: object) -> None:
        if self.process is None or self.process.poll() is not None:
            return
        self.process.send_signal(signal.SIGTERM)
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=10)

    @property
    def pid(self) -> int:
        assert self.process is not None
        return self.process.pid

    def rss_kib(self) -> dict[str, int]:
        """VmRSS (KiB) of the server process and of each of its descendants (the workers)."""
        return tree_rss_kib(self.pid)


def _workers_up(ping: dict) -> bool:
    """Every worker has loaded the robot (a ping without worker counts is taken as ready)."""
    workers = ping.get("workers")
    if isinstance(workers, dict) and isinstance(workers.get("alive"), int) and isinstance(workers.get("total"), int):
        return workers["total"] > 0 and workers["alive"] >= workers["total"]
    return True


def _children(pid: int) -> list[int]:
    kids: list[int] = []
    task_dir = Path(f"/proc/{pid}/task")
    try:
        for task in task_dir.iterdir():
            text = (task / "children").read_text().split()
            kids += [int(k) for k in text]
    except OSError:
        pass
    return kids


def vm_rss_kib(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def tree_rss_kib(pid: int) -> dict[str, int]:
    """{"server": KiB, "<child pid>": KiB, ..., "total": KiB} over the process tree of ``pid``."""
    result: dict[str, int] = {}
    stack = [(pid, "server")]
    while stack:
        current, label = stack.pop()
        rss = vm_rss_kib(current)
        if rss is not None:
            result[label] = rss
        stack += [(child, str(child)) for child in _children(current)]
    result["total"] = sum(v for k, v in result.items())
    return result
