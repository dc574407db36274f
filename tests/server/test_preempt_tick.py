"""--preempt-tick: one SCHED_FIFO thread per CPU that ticks only while the plans in flight fill
every CPU, dies with the server, and a clear refusal without the privilege. On the real kernel,
with real plans keeping the workers busy."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from server_peers import Peer, free_port, status_code, wait_until
from slow_plans import caged_goal
from unprivileged import serve_unprivileged

from plansidecar.service.server import realtime
from plansidecar.service.server.config import ConfigError, ServerConfig

SCHED_FIFO = os.SCHED_FIFO
CPUS = sorted(os.sched_getaffinity(0))
needs_realtime = pytest.mark.skipif(not realtime.permitted(1), reason="real-time scheduling not permitted here")
small_machine = pytest.mark.skipif(len(CPUS) > 8, reason="one worker per CPU is too many to load here")


def _ticker(server_pid: int) -> int:
    for task in Path(f"/proc/{server_pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            if b"preempt_tick.py" in Path(f"/proc/{child}/cmdline").read_bytes():
                return int(child)
    raise AssertionError("the server started no ticker")


def _tick_threads(pid: int) -> dict[str, Path]:
    return {(t / "comm").read_text().strip(): t for t in Path(f"/proc/{pid}/task").iterdir()
            if (t / "comm").read_text().startswith("plansidecar-t")}


def _wake_ups(pid: int) -> int:
    """Voluntary context switches of the ticking threads so far: one per tick."""
    total = 0
    for task in _tick_threads(pid).values():
        line = next(x for x in (task / "status").read_text().splitlines() if x.startswith("voluntary_ctxt_switches"))
        total += int(line.split()[1])
    return total


def _ticks_over(pid: int, seconds: float = 0.3) -> int:
    before = _wake_ups(pid)
    time.sleep(seconds)
    return _wake_ups(pid) - before


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # killed; reaped or not by whoever adopted it


@needs_realtime
@small_machine
def test_ticks_only_while_the_plans_fill_every_cpu(server_factory) -> None:
    server = server_factory("--workers", str(len(CPUS)), "--preempt-tick", "1")
    ticker = _ticker(server.pid)
    threads = _tick_threads(ticker)
    assert sorted(threads) == sorted(f"plansidecar-t{cpu}" for cpu in CPUS)
    for cpu in CPUS:
        task = threads[f"plansidecar-t{cpu}"]
        fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        assert (int(fields[38]), int(fields[37])) == (SCHED_FIFO, 1)  # policy, rt_priority
        assert os.sched_getaffinity(int(task.name)) == {cpu}
    assert _ticks_over(ticker) <= 2  # idle server: paused
    with Peer(server.endpoint) as peer:
        for i in range(len(CPUS)):
            peer.send({"endpoint": "plan", "request_id": i, "data": caged_goal(2.0, scene=f"fill{i}")})
            wait_until(lambda n=i + 1: server.ping()["in_flight"] == n, what=f"{i + 1} plans running")
            if i + 1 < len(CPUS):
                assert _ticks_over(ticker) <= 2, "a CPU is still free: no ticks"
        assert _ticks_over(ticker) > 10 * len(CPUS)  # ~300 per CPU at 1 ms
        answers = [peer.receive(30_000) for _ in CPUS]
    assert all(status_code(a) == "timed_out" for a in answers)
    time.sleep(0.3)  # past the 0.1 s hold
    assert _ticks_over(ticker) <= 2
    assert server.stop() == 0
    assert _gone(ticker)


@needs_realtime
def test_the_ticker_dies_with_a_killed_server(server_factory) -> None:
    server = server_factory("--workers", "1", "--preempt-tick", "1")
    ticker = _ticker(server.pid)
    os.kill(server.pid, signal.SIGKILL)
    wait_until(lambda: _gone(ticker), what="the ticker gone after its server")


def test_refused_with_a_clear_message_where_not_permitted() -> None:
    done = serve_unprivileged("--preempt-tick", "1", port=free_port())
    assert done.returncode == 1
    assert "--preempt-tick 1: SCHED_FIFO priority 1 refused: needs CAP_SYS_NICE or an RLIMIT_RTPRIO" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("period_ms", [0.05, 101.0, -1.0])
def test_periods_outside_the_range_are_refused(period_ms: float) -> None:
    with pytest.raises(ConfigError, match="preempt-tick must be 0"):
        ServerConfig(preempt_tick_ms=period_ms).validate()


def test_off_by_default() -> None:
    assert ServerConfig().preempt_tick_ms == 0
    ServerConfig(preempt_tick_ms=0.5).validate()
