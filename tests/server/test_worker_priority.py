"""Workers plan below the server's CPU priority, so the event loop answers while they are busy."""

from __future__ import annotations

import os

from plansidecar.service.server.worker_main import WORKER_NICENESS


def test_workers_run_at_a_lower_priority_than_the_server(plansidecar_server) -> None:
    server_nice = os.getpriority(os.PRIO_PROCESS, plansidecar_server.pid)
    workers = plansidecar_server.worker_pids()
    assert workers
    for pid in workers:
        worker_nice = os.getpriority(os.PRIO_PROCESS, pid)
        assert worker_nice == min(19, server_nice + WORKER_NICENESS) and worker_nice > server_nice
    assert plansidecar_server.ping()["status"] == "ok"
