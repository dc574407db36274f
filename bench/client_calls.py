"""The harness's calls to the server: plan requests built from MBM problems, through the real
client (plansidecar.client), plus a raw readiness ping used only while the server starts."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import msgpack
import zmq

from .problems import ARM_JOINTS, Problem

PLANNING_TIME_S = 1.0
CALL_TIMEOUT_MS = 30_000
"""Far above the 1 s planning budget: a reply that takes this long is a hang, and is recorded."""


def plan_arguments(problem: Problem, planning_time_s: float = PLANNING_TIME_S,
                   scene: str | None = None, seed: int | None = None) -> dict[str, Any]:
    """Keyword arguments of AsyncPlannerClient.plan for one MBM problem.

    Its world replaces the scene (``is_diff`` false); the start is the 7 arm joints. Without
    ``seed`` the server's episode picks one.
    """
    arguments: dict[str, Any] = {
        "joint_state": list(problem.start),
        "planning_group": problem.group,
        "target_joints": dict(zip(ARM_JOINTS, problem.goal, strict=True)),
        "world_update": {"is_diff": False, **problem.world},
        "allowed_planning_time": planning_time_s,
    }
    if scene is not None:
        arguments["scene"] = scene
    if seed is not None:
        arguments["seed"] = seed
    return arguments


@dataclass(slots=True)
class PlanCall:
    """One plan as the client saw it."""

    latency_ms: float
    success: bool
    status: str
    """The reply's status, or ``error:<code>`` / ``exception:<type>`` when no plan outcome came."""
    times_s: list[float] = field(default_factory=list)
    positions: list[list[float]] = field(default_factory=list)
    joint_names: list[str] = field(default_factory=list)
    timings: dict[str, Any] = field(default_factory=dict)
    reply_keys: list[str] = field(default_factory=list)


async def plan_problem(client: Any, problem: Problem, planning_time_s: float = PLANNING_TIME_S,
                       scene: str | None = None, seed: int | None = None) -> PlanCall:
    """Plan one problem through ``client`` (an AsyncPlannerClient); never raises."""
    from plansidecar.client.errors import PlanSidecarError

    arguments = plan_arguments(problem, planning_time_s, scene, seed)
    t0 = time.perf_counter()
    try:
        result = await client.plan(**arguments, timeout_ms=CALL_TIMEOUT_MS, raise_on_failure=False)
    except PlanSidecarError as exc:
        latency_ms = (time.perf_counter() - t0) * 1000
        return PlanCall(latency_ms, False, f"error:{type(exc).__name__}:{exc}"[:300])
    latency_ms = (time.perf_counter() - t0) * 1000
    return PlanCall(latency_ms, result.success, result.status, result.times_s, result.positions,
                    list(result.joint_names), dict(result.timings), sorted(result.reply))


def ping_once(endpoint: str, timeout_s: float = 2.0) -> dict[str, Any] | None:
    """One ping on a fresh DEALER socket; None when nothing answers in time (server starting)."""
    context = zmq.Context.instance()
    sock = context.socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 0)
    try:
        sock.connect(endpoint)
        sock.send(msgpack.packb({"endpoint": "ping", "data": {}, "request_id": "bench-ready"}))
        if sock.poll(int(timeout_s * 1000)):
            frames = sock.recv_multipart()
            reply = msgpack.unpackb(frames[-1], raw=False)
            return reply if isinstance(reply, dict) else None
        return None
    finally:
        sock.close()
