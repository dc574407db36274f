"""Workers plan below the server's CPU priority, so the event loop answers while they are busy."""

from __future__ import annotations

import os
from pathlib import Path

from plansidecar.service.server.worker_main import WORKER_NICENESS


def test_workers_run_at_a_lower_priority_than_the_server(plansidecar_server) -> None:
    server_nice = os.getpriority(os.PRIO_PROCESS, plansidecar_server.pid)
    workers = plansidecar_server.worker_pids()
    assert workers
    for pid in workers:
        worker_nice = os.getpriority(os.PRIO_PROCESS, pid)
        assert worker_nice == min(19, server_nice + WORKER_NICENESS) and worker_nice > server_nice
    assert plansidecar_server.ping()["status"] == "ok"


def _autogroup(pid: int) -> tuple[str, int] | None:
    """The task's autogroup name and nice; None where autogroup does not schedule it.

    The file is absent on kernels without autogroup and empty for a task a cgroup holds
    (a container, a systemd unit): CI runs in one.
    """
    try:
        fields = Path(f"/proc/{pid}/autogroup").read_text().split()
    except OSError:
        return None
    if len(fields) != 3:
        return None
    name, _, nice = fields
    return name, int(nice)


def test_each_worker_has_its_own_session_and_a_nicer_scheduling_group(plansidecar_server) -> None:
    # Under autogroup scheduling nice orders tasks only within a session: a worker sharing the
    # server's session would compete at full weight with every client in another session.
    server = plansidecar_server.pid
    workers = plansidecar_server.worker_pids()
    assert workers
    sessions = {os.getsid(pid) for pid in workers}
    assert os.getsid(server) not in sessions and sessions == set(workers)
    if _autogroup(server) is None:
        return  # no autogroup here: the per-process nice is all there is
    groups = [_autogroup(pid) for pid in workers]
    assert all(g is not None and g[1] == WORKER_NICENESS for g in groups)
    assert len({g[0] for g in groups}) == len(workers) and _autogroup(server)[0] not in {g[0] for g in groups}
    assert plansidecar_server.ping()["status"] == "ok"
