"""A worker polls for its next job only briefly after answering, then sleeps: an idle server
burns no CPU (its workers' CPU time stays flat once they have answered)."""

from __future__ import annotations

import os
import time
from pathlib import Path

from panda_states import READY

TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S  # utime + stime


def test_workers_sleep_once_their_linger_is_over(server_factory) -> None:
    server = server_factory("--workers", "2", "--worker-linger", "20")
    for k in range(4):  # both workers answer at least once
        reply = server.request({"endpoint": "plan", "data": {"joint_state": READY,
                                                             "target_joints": {"panda_joint1": 0.1 * (k + 1)}}})
        assert reply["success"], reply
    workers = server.worker_pids()
    assert len(workers) == 2
    time.sleep(0.2)  # past any linger
    before = [_cpu_s(pid) for pid in workers]
    time.sleep(1.5)
    used = [_cpu_s(pid) - b for pid, b in zip(workers, before, strict=True)]
    assert max(used) < 0.5, used  # a worker still polling would have used ~1.5 s
