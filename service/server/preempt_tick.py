"""A scheduling tick on every CPU while the workers plan (``--preempt-tick MS``).

With the workers holding every core, a thread of another process that wakes up (an agent's ZMQ
I/O thread, a health probe) is queued behind a worker, and the fair scheduler often does not
switch to it until its next tick: 4 ms apart on a 250 Hz kernel. A kernel trace of the bench's
prober showed waits of 2-5 ms behind a worker, each ended by the next tick or by a real-time
thread that ran on the core. The worker's nice value or policy did not change it: the server
and an agent run in sessions of their own, so the kernel weighs them as groups (autogroup).

So the server starts one small process whose threads, one per CPU and pinned there, sleep
``period`` at SCHED_FIFO priority 1 in a loop. Each wake-up preempts the worker for a few
microseconds, and when the thread sleeps again the kernel picks afresh: a woken thread that
has waited gets its core. Priority 1 never preempts the server's own real-time event loop.
The ticks run only while the plans in flight fill every CPU (switched on at a dispatch that
makes them, off once fewer have run for ``hold_s``): below that they cost the bench VM's
1-client level ~2 ms per plan, and an idle server would pay ~2 % of each core for nothing
(bench/RESULTS.md, session 16).

The child is this file run as a script: it imports only the standard library, dies with the
server (PR_SET_PDEATHSIG), and reads ``1`` (tick) / ``0`` (pause) from its stdin.
"""

from __future__ import annotations

import asyncio
import ctypes
import logging
import os
import queue
import select
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable

logger = logging.getLogger("plansidecar.server")

TICK_PRIORITY = 1
"""SCHED_FIFO priority of the ticking threads: the lowest, below or equal to the event loop's."""

MIN_PERIOD_MS, MAX_PERIOD_MS = 0.1, 100.0

_REFUSED = "refused"
"""What the ticker reports when the kernel refuses SCHED_FIFO for lack of privilege."""

_PR_SET_PDEATHSIG = 1
_PR_SET_NAME = 15


class PreemptTickError(OSError):
    """The ticker could not start (no real-time privilege, or not Linux)."""


class PreemptTick:
    """The server's handle on the ticker process: :meth:`busy` at each dispatch, :meth:`close` at exit."""

    def __init__(self, process: subprocess.Popen[bytes], running: Callable[[], int], hold_s: float,
                 cpus: int) -> None:
        self._process = process
        self._running = running
        self._hold_s = hold_s
        self._cpus = cpus
        self._last_busy = 0.0
        self._check: asyncio.TimerHandle | None = None
        """The pending look at whether to pause: set exactly while the ticks run."""

    @classmethod
    def start(cls, period_ms: float, running: Callable[[], int], *, hold_s: float = 0.1,
              timeout_s: float = 10.0) -> PreemptTick:
        """Start the ticker (paused) and wait until every CPU's thread runs at SCHED_FIFO.

        ``running`` tells how many plans are in flight; the ticks run while that fills every CPU
        this process may use, and pause once it has read less for ``hold_s``. Raises
        PreemptTickError with the kernel's reason if a thread was refused.
        """
        if not hasattr(os, "sched_setaffinity") or not hasattr(os, "SCHED_FIFO"):
            raise PreemptTickError("real-time scheduling is not available on this platform")
        process = subprocess.Popen(
            [sys.executable, "-I", os.path.abspath(__file__), str(period_ms), str(os.getpid())],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, close_fds=True)
        assert process.stdout is not None and process.stdin is not None
        ready, _, _ = select.select([process.stdout], [], [], timeout_s)
        line = process.stdout.readline().decode(errors="replace").strip() if ready else ""
        if line != "ready":
            process.kill()
            process.wait()
            reason = line.removeprefix("error: ") or f"no answer from the ticker in {timeout_s:g} s"
            if reason == _REFUSED:
                from .realtime import PERMISSION_HINT  # here: the ticker runs this file as a script

                reason = f"SCHED_FIFO priority {TICK_PRIORITY} refused: " + PERMISSION_HINT.format(priority=TICK_PRIORITY)
            raise PreemptTickError(reason)
        os.set_blocking(process.stdin.fileno(), False)
        return cls(process, running, hold_s, len(os.sched_getaffinity(0)))

    def busy(self) -> None:
        """A plan went to a worker: tick if the plans now fill the CPUs (from the event loop)."""
        if self._running() < self._cpus:
            return
        self._last_busy = time.monotonic()
        if self._check is None and self._send(b"1"):
            self._check = asyncio.get_running_loop().call_later(self._hold_s, self._maybe_pause)

    def close(self) -> None:
        if self._check is not None:
            self._check.cancel()
            self._check = None
        if self._process.poll() is None:
            self._process.kill()  # nothing to flush: it only sleeps
            self._process.wait()
        for pipe in (self._process.stdin, self._process.stdout):
            if pipe is not None:
                pipe.close()

    def _maybe_pause(self) -> None:
        now = time.monotonic()
        if self._running() >= self._cpus:
            self._last_busy = now
        idle_for = now - self._last_busy
        if idle_for >= self._hold_s:
            self._check = None
            self._send(b"0")
            return
        self._check = asyncio.get_running_loop().call_later(max(self._hold_s - idle_for, 0.01), self._maybe_pause)

    def _send(self, command: bytes) -> bool:
        assert self._process.stdin is not None
        try:
            os.write(self._process.stdin.fileno(), command)
            return True
        except BlockingIOError:  # a full pipe: the ticker is behind on reading, not gone
            return True
        except OSError as exc:
            logger.warning("preempt tick stopped (%s): serving without it", exc.strerror)
            return False


# -- the ticker process ------------------------------------------------------------------------------


_libc = ctypes.CDLL(None, use_errno=True)


def _die_with(parent: int) -> None:
    _libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the server died before the line above
        os._exit(0)


def _tick(cpu: int, period_s: float, active: threading.Event, started: queue.SimpleQueue[str | None]) -> None:
    reason: str | None = None
    _libc.prctl(_PR_SET_NAME, f"plansidecar-t{cpu}".encode()[:15], 0, 0, 0)  # as top -H shows it
    try:
        os.sched_setaffinity(0, {cpu})  # pid 0: this thread
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(TICK_PRIORITY))
    except PermissionError:
        reason = _REFUSED
    except OSError as exc:
        reason = f"CPU {cpu}: {exc.strerror}"
    started.put(reason)
    if reason is not None:
        return
    while True:
        active.wait()
        time.sleep(period_s)


def main(argv: list[str]) -> int:
    period_ms, parent = float(argv[0]), int(argv[1])
    _die_with(parent)
    cpus = sorted(os.sched_getaffinity(0))
    active = threading.Event()
    started: queue.SimpleQueue[str | None] = queue.SimpleQueue()
    for cpu in cpus:
        threading.Thread(target=_tick, args=(cpu, period_ms / 1000, active, started),
                         name=f"tick-cpu{cpu}", daemon=True).start()
    refused = next((reason for reason in [started.get() for _ in cpus] if reason is not None), None)
    print("ready" if refused is None else f"error: {refused}", flush=True)
    if refused is not None:
        return 1
    while command := os.read(0, 64):
        if command[-1:] == b"1":
            active.set()
        elif command[-1:] == b"0":
            active.clear()
    return 0  # stdin closed: the server is gone


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
