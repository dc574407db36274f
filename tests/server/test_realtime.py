"""--realtime-priority: the event loop and ZMQ I/O threads under SCHED_RR, the workers not,
and a clear refusal where the kernel does not allow it. All on the real kernel."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from server_peers import free_port
from unprivileged import run_unprivileged, serve_unprivileged

from plansidecar.service.server import realtime
from plansidecar.service.server.config import ConfigError, ServerConfig

SCHED_OTHER, SCHED_RR = os.SCHED_OTHER, os.SCHED_RR  # as /proc/<pid>/stat's policy field reads them

needs_realtime = pytest.mark.skipif(not realtime.permitted(1), reason="SCHED_RR not permitted here")


def _policy(task: Path) -> int:
    return int((task / "stat").read_text().rsplit(")", 1)[1].split()[38])  # field 41: policy


def _threads(pid: int) -> dict[str, list[int]]:
    """Thread name -> the policies of the threads with that name."""
    threads: dict[str, list[int]] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        threads.setdefault((task / "comm").read_text().strip(), []).append(_policy(task))
    return threads


@needs_realtime
def test_loop_and_io_threads_run_real_time_and_workers_do_not(server_factory) -> None:
    server = server_factory("--workers", "2", "--realtime-priority", "1")
    threads = _threads(server.pid)
    io_threads = [p for name, policies in threads.items() if name.startswith("ZMQbg/IO") for p in policies]
    assert io_threads and set(io_threads) == {SCHED_RR}
    assert _policy(Path(f"/proc/{server.pid}/task/{server.pid}")) == SCHED_RR  # the event loop's thread
    assert os.sched_getparam(server.pid).sched_priority == 1
    workers = server.worker_pids()
    assert len(workers) == 2
    for pid in workers:
        assert set(p for policies in _threads(pid).values() for p in policies) == {SCHED_OTHER}
        assert os.getpriority(os.PRIO_PROCESS, pid) > os.getpriority(os.PRIO_PROCESS, server.pid)
    assert server.ping()["status"] == "ok"
    assert "realtime_priority=1" in server.output()[1]


def test_default_server_stays_at_the_default_policy(plansidecar_server) -> None:
    assert set(p for policies in _threads(plansidecar_server.pid).values() for p in policies) == {SCHED_OTHER}


def test_refused_with_a_clear_message_where_not_permitted() -> None:
    done = serve_unprivileged("--realtime-priority", "1", port=free_port())
    assert done.returncode == 1
    assert "--realtime-priority 1: SCHED_RR priority 1 refused: needs CAP_SYS_NICE or an RLIMIT_RTPRIO" in done.stderr
    assert "Traceback" not in done.stderr


def test_an_rtprio_limit_is_enough_without_the_capability() -> None:
    # What systemd's LimitRTPRIO= and docker's --ulimit rtprio= grant: up to that priority, no higher.
    if resource.getrlimit(resource.RLIMIT_RTPRIO)[1] < 1:
        raising = subprocess.run([sys.executable, "-c", "import resource; "
                                  "resource.setrlimit(resource.RLIMIT_RTPRIO, (1, 1))"], capture_output=True)
        if raising.returncode != 0:
            pytest.skip("RLIMIT_RTPRIO's hard limit is 0 here and cannot be raised (no CAP_SYS_RESOURCE)")
    probe = ("from plansidecar.service.server import realtime; "
             "print(realtime.permitted(1), realtime.permitted(2))")
    done = run_unprivileged([sys.executable, "-c", probe], 1, timeout=60)
    if done.stdout.split() == ["False", "False"]:
        pytest.skip("the kernel or a cgroup here refuses SCHED_RR even within RLIMIT_RTPRIO")
    assert done.stdout.split() == ["True", "False"], done.stderr


@needs_realtime
def test_threads_and_processes_started_later_do_not_inherit_it() -> None:
    # enter(children_inherit=False) sets SCHED_RESET_ON_FORK: the workers the loop spawns later,
    # and any thread it starts, begin at the default policy.
    probe = """
import os, subprocess, sys, threading
from plansidecar.service.server import realtime
realtime.apply_to_threads(1, lambda: None)
seen = []
t = threading.Thread(target=lambda: seen.append(os.sched_getscheduler(0))); t.start(); t.join()
child = subprocess.run([sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"],
                       capture_output=True, text=True).stdout.strip()
print(os.sched_getscheduler(0) & 0xff, seen[0], child)
"""
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == [str(SCHED_RR), str(SCHED_OTHER), str(SCHED_OTHER)], done.stderr


@needs_realtime
def test_a_worker_leaves_a_real_time_policy_it_inherited() -> None:
    # As under systemd's CPUSchedulingPolicy=rr, which every process of the unit inherits.
    probe = """
import os
from plansidecar.service.server import realtime
from plansidecar.service.server.worker_main import _yield_to_server
realtime.enter(1, children_inherit=True)
before = os.sched_getscheduler(0)
_yield_to_server()
print(before, os.sched_getscheduler(0))
"""
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == [str(SCHED_RR), str(SCHED_OTHER)], done.stderr


@pytest.mark.parametrize("priority", [-1, 100])
def test_priorities_outside_1_to_99_are_refused(priority: int) -> None:
    with pytest.raises(ConfigError, match="realtime-priority must be in"):
        ServerConfig(realtime_priority=priority).validate()
