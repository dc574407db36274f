"""Real-time scheduling for the server's event loop and ZMQ I/O threads (``--realtime-priority``).

A ping crosses six thread wake-ups (three in the server: ZMQ's I/O thread in, the event loop,
the I/O thread out). With both cores busy planning, a woken thread of the default policy can
wait a scheduler slice for its core, and at p99 those waits added up to 5-6 ms per ping on the
2-core bench VM. Under SCHED_RR a woken thread preempts every ordinary one at once; the loop
and the I/O threads use ~0.2 of a core under full load, and the kernel's real-time throttling
leaves the rest of the machine at least 5 % regardless (bench/RESULTS.md, session 7).

Only these threads: the workers are spawned from the loop thread after it set
SCHED_RESET_ON_FORK, so they (and any thread the loop starts later) begin at the default
policy, and a worker also drops any real-time policy it inherited from elsewhere (systemd's
CPUSchedulingPolicy=, say) -- a real-time planner would hold a core against everything.
"""

from __future__ import annotations

import os
from collections.abc import Callable

MAX_PRIORITY = 99
"""Linux's highest SCHED_RR priority (``sched_get_priority_max``)."""

PERMISSION_HINT = ("needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at least {priority} "
                   "(systemd: LimitRTPRIO={priority} and RestrictRealtime=no; docker: --ulimit rtprio={priority} "
                   "or --cap-add SYS_NICE)")


class RealtimeError(OSError):
    """The kernel refused the real-time policy (no privilege, or not Linux)."""


def supported() -> bool:
    return hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_RR")


def enter(priority: int, *, children_inherit: bool) -> None:
    """Put the calling thread under SCHED_RR at ``priority``.

    ``children_inherit`` False sets SCHED_RESET_ON_FORK: processes and threads it creates from
    now on start at the default policy. Raises RealtimeError when the kernel refuses.
    """
    if not supported():
        raise RealtimeError("real-time scheduling is not available on this platform")
    policy = os.SCHED_RR if children_inherit else os.SCHED_RR | os.SCHED_RESET_ON_FORK
    try:
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except PermissionError as exc:
        raise RealtimeError(f"SCHED_RR priority {priority} refused: "
                            + PERMISSION_HINT.format(priority=priority)) from exc
    except OSError as exc:
        raise RealtimeError(f"SCHED_RR priority {priority} refused: {exc.strerror}") from exc


def apply_to_threads(priority: int, start_threads: Callable[[], None]) -> None:
    """Run ``start_threads`` (which creates the ZMQ context's I/O threads) so that they inherit
    SCHED_RR at ``priority``, then keep the policy on the calling thread without handing it on."""
    enter(priority, children_inherit=True)
    try:
        start_threads()
    finally:
        enter(priority, children_inherit=False)


def leave() -> None:
    """Back to the default policy, if this thread runs a real-time one (always permitted)."""
    if not supported():
        return
    if os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK in (os.SCHED_RR, os.SCHED_FIFO):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def permitted(priority: int = 1) -> bool:
    """Whether this process may use SCHED_RR at ``priority``: tried on a short-lived thread."""
    import threading

    if not supported():
        return False
    outcome: list[bool] = []

    def attempt() -> None:
        try:
            enter(priority, children_inherit=False)
            outcome.append(True)
        except RealtimeError:
            outcome.append(False)

    probe = threading.Thread(target=attempt, name="plansidecar-rt-probe")
    probe.start()
    probe.join()
    return outcome == [True]
