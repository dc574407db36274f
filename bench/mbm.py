"""The MBM suite: every problem through the real server and client, one client, judged.

Peer (a), the same planning core called in-process, lives in inprocess.py; peer (b), mplib,
in peers/. All three are judged by the same :class:`~bench.judge.Judge`, and all three are
timed back to back and judged afterwards: the referee is heavy Pinocchio + coal work on the
same two cores, and run between plans it both competes with and cools down what is measured.
What an idle gap before a request costs is measured on its own (:func:`idle_latency_ms`).
"""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from typing import Any

from .client_calls import PLANNING_TIME_S, PlanCall, plan_problem
from .judge import Judge
from .problems import Problem
from .progress import Progress

IDLE_GAP_S = 0.1
"""Idle time before each request of the idle-latency measurement (an agent acting between plans)."""
IDLE_EVERY = 5
"""Every this many-th problem is planned again after the idle gap."""


async def _run(endpoint: str, problems: Sequence[Problem], planning_time_s: float,
               warmup: Sequence[Problem]) -> tuple[list[PlanCall], list[float]]:
    from plansidecar.client import AsyncPlannerClient

    calls: list[PlanCall] = []
    warmup_ms: list[float] = []
    async with AsyncPlannerClient(endpoint) as client:
        for problem in warmup:
            warmup_ms.append((await plan_problem(client, problem, planning_time_s)).latency_ms)
        progress = Progress(len(problems), "server plans")
        for problem in problems:
            calls.append(await plan_problem(client, problem, planning_time_s))
            progress.step(calls[-1].success)
        progress.close()
    return calls, warmup_ms


def judge_calls(judge: Judge, problems: Sequence[Problem], calls: Sequence[PlanCall], planner: str
                ) -> list[dict[str, Any]]:
    records = []
    progress = Progress(len(problems), f"judging {planner}")
    for problem, call in zip(problems, calls, strict=True):
        record = judge.record(problem, planner, call.success, call.status, call.latency_ms, call.times_s,
                              call.positions, call.joint_names, call.timings)
        records.append(record)
        progress.step(bool(record["safe"]))
    progress.close()
    return records


def run_server(endpoint: str, problems: Sequence[Problem], judge: Judge, planning_time_s: float = PLANNING_TIME_S,
               warmup: Sequence[Problem] = ()) -> tuple[list[dict[str, Any]], list[float]]:
    """Judged records of every problem, and the latencies (ms) of the unrecorded warm-up plans."""
    calls, warmup_ms = asyncio.run(_run(endpoint, problems, planning_time_s, warmup))
    return judge_calls(judge, problems, calls, "plansidecar"), warmup_ms


async def _idle(endpoint: str, problems: Sequence[Problem], planning_time_s: float, gap_s: float) -> list[float]:
    from plansidecar.client import AsyncPlannerClient

    latencies = []
    async with AsyncPlannerClient(endpoint) as client:
        progress = Progress(len(problems), f"server plans after {gap_s:g} s idle")
        for problem in problems:
            await asyncio.sleep(gap_s)
            call = await plan_problem(client, problem, planning_time_s)
            latencies.append(call.latency_ms)
            progress.step(call.success)
        progress.close()
    return latencies


def idle_latency_ms(endpoint: str, problems: Sequence[Problem], planning_time_s: float = PLANNING_TIME_S,
                    gap_s: float = IDLE_GAP_S) -> list[float]:
    """Client-observed latency (ms) of each problem planned after ``gap_s`` of idleness (not judged:
    the same problems' trajectories are judged in the main pass)."""
    return asyncio.run(_idle(endpoint, problems, planning_time_s, gap_s))
