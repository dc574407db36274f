"""Peer (a): the same planning core, called in this process without server or sockets.

The difference between its latency and the server's is what the server adds: the socket
round trip, msgpack, scene bookkeeping and the hop to a worker process.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from .client_calls import PLANNING_TIME_S, plan_arguments
from .judge import Judge
from .problems import Problem
from .progress import Progress
from .server import ROBOT_CONFIG


def load() -> Any:
    from plansidecar.service.planning import load_core
    from plansidecar.service.planning.api import RobotSpec

    return load_core(RobotSpec(name=None, config=str(ROBOT_CONFIG)))


def plan_once(core: Any, problem: Problem, seed: int, planning_time_s: float) -> tuple[float, dict[str, Any]]:
    """(milliseconds, reply) of one in-process plan, world and request parsed as the server would."""
    from plansidecar.protocol import parse_plan
    from plansidecar.service.planning.api import PlanJob
    from plansidecar.service.scenes import SceneSnapshot, apply_update

    arguments = plan_arguments(problem, planning_time_s)
    data = {k: v for k, v in arguments.items()}
    t0 = time.perf_counter()
    request = parse_plan(data)
    scene = apply_update(SceneSnapshot("default", 0), request.world_update, core.info.link_names)
    outcome = core.plan(PlanJob(request=request, scene=scene, start_state=None, seed=seed,
                                time_budget_s=planning_time_s))
    return (time.perf_counter() - t0) * 1000, outcome.reply


def run(problems: Sequence[Problem], judge: Judge, planning_time_s: float = PLANNING_TIME_S,
        warmup: Sequence[Problem] = ()) -> tuple[list[dict[str, Any]], list[float]]:
    """Judged records (planned back to back, judged afterwards, as the server's), warm-up latencies."""
    core = load()
    warmup_ms = [plan_once(core, p, i, planning_time_s)[0] for i, p in enumerate(warmup)]
    replies = []
    progress = Progress(len(problems), "in-process core")
    for i, problem in enumerate(problems):
        replies.append(plan_once(core, problem, i, planning_time_s))
        progress.step(bool(replies[-1][1].get("success")))
    progress.close()
    records = []
    progress = Progress(len(problems), "judging core-in-process")
    for problem, (elapsed_ms, reply) in zip(problems, replies, strict=True):
        rows = reply.get("trajectory") or []
        record = judge.record(problem, "core-in-process", bool(reply.get("success")), str(reply.get("status")),
                              elapsed_ms, [r[0] for r in rows], [r[1:] for r in rows],
                              reply.get("joint_names") or [], reply.get("timings") or {})
        records.append(record)
        progress.step(bool(record["safe"]))
    progress.close()
    return records, warmup_ms
