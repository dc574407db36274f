"""Workers keep native libraries to one thread each: one worker per core is the parallelism."""

from __future__ import annotations

from pathlib import Path

from plansidecar.service.server.workers import ONE_THREAD_ENV


def test_workers_limit_native_thread_pools_to_one_thread(plansidecar_server) -> None:
    workers = plansidecar_server.worker_pids()
    assert workers
    for pid in workers:
        environ = dict(item.split("=", 1) for item in
                       Path(f"/proc/{pid}/environ").read_bytes().decode().split("\0") if "=" in item)
        for name in ONE_THREAD_ENV:
            assert environ.get(name) == "1", name
