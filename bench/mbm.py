"""The MBM suite: every problem through the real server and client, one client, judged.

Peer (a), the same planning core called in-process, lives in inprocess.py; peer (b), mplib,
in peers/. All three are judged by the same :class:`~bench.judge.Judge`.
"""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from typing import Any

from .client_calls import PLANNING_TIME_S, plan_problem
from .judge import Judge
from .problems import Problem
from .progress import Progress


async def _run(endpoint: str, problems: Sequence[Problem], judge: Judge, planning_time_s: float,
               warmup: Sequence[Problem]) -> tuple[list[dict[str, Any]], list[float]]:
    from plansidecar.client import AsyncPlannerClient

    records: list[dict[str, Any]] = []
    warmup_ms: list[float] = []
    async with AsyncPlannerClient(endpoint) as client:
        for problem in warmup:
            warmup_ms.append((await plan_problem(client, problem, planning_time_s)).latency_ms)
        progress = Progress(len(problems), "server plans")
        for problem in problems:
            call = await plan_problem(client, problem, planning_time_s)
            record = judge.record(problem, "plansidecar", call.success, call.status, call.latency_ms, call.times_s,
                                  call.positions, call.joint_names, call.timings)
            records.append(record)
            progress.step(bool(record["safe"]))
        progress.close()
    return records, warmup_ms


def run_server(endpoint: str, problems: Sequence[Problem], judge: Judge, planning_time_s: float = PLANNING_TIME_S,
               warmup: Sequence[Problem] = ()) -> tuple[list[dict[str, Any]], list[float]]:
    """Judged records of every problem, and the latencies (ms) of the unrecorded warm-up plans.

    The judge runs between plans, outside the timed call, while the server is idle.
    """
    return asyncio.run(_run(endpoint, problems, judge, planning_time_s, warmup))
