"""The loop a worker process runs: load the robot once, then plan one job at a time.

Messages on the pipe (pickled tuples; the pipe joins two of our own processes only, nothing
from the network is unpickled):

* worker -> server: ``("ready", RobotInfo)`` once loaded, or ``("failed", detail)`` and exit;
  then per job ``("done", job_id, summary, body, end_state, log)`` -- ``body`` the packed wire
  reply (:mod:`.reply_body`), ``summary`` its ``success``/``status``/``error`` for the server --
  or ``("error", job_id, detail)`` when the core raised.
* server -> worker: ``("plan", job_id, epoch, PlanJob)``; ``("stop",)``.

A worker ignores SIGINT and SIGTERM: the server decides when it stops (after draining) and
kills it outright when a plan overruns. It dies with the server (PR_SET_PDEATHSIG) and leaves
through ``os._exit`` so native libraries print nothing at interpreter exit.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import time
import traceback
from multiprocessing.connection import Connection
from typing import Any

from ..planning.api import PlanningCore, RobotSpec
from . import log, realtime
from .reply_body import pack_reply, plain

logger = logging.getLogger("plansidecar.worker")

WORKER_NICENESS = 10
"""Added to a worker's nice value: the scheduler then favours the event loop ~9:1 over it."""

SUMMARY_KEYS = ("success", "status", "error")
"""The reply fields the server reads (episode state, counters, log line)."""


def run(conn: Connection, spec: RobotSpec, index: int, log_level: str, linger_s: float = 0.0) -> None:
    """Entry point of a worker process (multiprocessing spawn target)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _die_with_parent()
    _yield_to_server()
    log.setup(log_level)
    code = 0
    try:
        _serve(conn, spec, index, linger_s)
    except BaseException:  # noqa: BLE001 - the process ends here either way; say why
        logger.exception("worker %d stopped by an error", index)
        code = 1
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def _serve(conn: Connection, spec: RobotSpec, index: int, linger_s: float = 0.0) -> None:
    try:
        from plansidecar.service.planning import load_core

        core: PlanningCore = load_core(spec)
    except Exception as exc:  # noqa: BLE001 - reported to the server, which refuses to start
        conn.send(("failed", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", core.info))
    epoch: int | None = None
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return  # the server is gone
        if message[0] == "stop":
            return
        _, job_id, job_epoch, job = message
        if epoch is not None and job_epoch != epoch:
            core.reset()
        epoch = job_epoch
        try:
            outcome = core.plan(job)
            body = pack_reply(outcome.reply)  # fails here, not in the server, if not wire-safe
            summary = plain({k: outcome.reply[k] for k in SUMMARY_KEYS if k in outcome.reply})
            end_state = None if outcome.end_state is None else tuple(float(v) for v in outcome.end_state)
            answer: tuple[Any, ...] = ("done", job_id, summary, body, end_state, plain(outcome.log))
        except Exception as exc:  # noqa: BLE001 - one bad plan must not take the worker down
            logger.error("worker %d: plan job %d raised\n%s", index, job_id, traceback.format_exc())
            answer = ("error", job_id, type(exc).__name__)
        conn.send(answer)
        core.release()
        _linger(conn, linger_s)


def _linger(conn: Connection, linger_s: float) -> None:
    """Poll the pipe for up to ``linger_s`` before going back to a blocking ``recv``.

    The next job of a busy server (or of an agent planning in a loop) often arrives within a
    millisecond or two; finding it awake saves the worker's wake-up, which on a VM without
    guest halt polling costs a host round trip (see ``ServerConfig.worker_linger_ms``).
    """
    if linger_s <= 0:
        return
    end = time.monotonic() + linger_s
    while not conn.poll(0):
        if time.monotonic() >= end:
            return


def _yield_to_server() -> None:
    """Run below the server's priority, so ``ping`` and replies never wait behind busy workers.

    With as many workers as cores, a busy worker otherwise holds the core the event loop needs
    for its next wake-up (ping p99 was ~12-29 ms with two busy workers on two cores).
    """
    realtime.leave()  # inherited from a real-time service manager, say: a planner must not hold a core
    try:
        os.nice(WORKER_NICENESS)
    except OSError:
        pass
    _own_autogroup()


def _own_autogroup() -> None:
    """Leave the server's session for one whose scheduling group has the workers' niceness.

    Under autogroup scheduling (Linux with ``kernel.sched_autogroup_enabled``, for processes
    outside any cgroup) the CPU is shared between sessions first and nice orders tasks only
    within one. A server whose session is not its clients' (another terminal, a daemon, the
    benchmark) with two busy workers then held the cores against every client at full weight:
    bench ping p99 31.7 / 34.2 ms at 8 / 16 clients, against 7.9 / 13.6 ms with each worker
    in its own session at group nice 10 (bench/RESULTS.md, session 4). Raising a
    group's nice needs no privilege. Where autogroup is off or a cgroup (systemd, a container)
    holds the server, the file is absent or ignored and the per-process nice above still orders
    the workers below the event loop.
    """
    try:
        os.setsid()  # the workers ignore terminal signals anyway; the server stops them
    except OSError:
        return
    for _attempt in range(3):
        try:
            with open("/proc/self/autogroup", "w") as group:
                group.write(str(WORKER_NICENESS))
            return
        except BlockingIOError:  # unprivileged changes are rate-limited to one per 0.1 s
            time.sleep(0.11)
        except OSError:
            return


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when the server process dies."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL)
    except (OSError, AttributeError):
        return
    import multiprocessing

    parent = multiprocessing.parent_process()
    if parent is not None and os.getppid() != parent.pid:  # the server died before prctl took effect
        os._exit(1)
