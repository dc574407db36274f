"""The harness's calls to the server: plan requests built from MBM problems, through the real
client (plansidecar.client), plus a raw readiness ping used only while the server starts."""

from __future__ import annotations

from typing import Any

import msgpack
import zmq

from .problems import Problem
from .verify import ARM_JOINTS

PLANNING_TIME_S = 1.0


def plan_arguments(problem: Problem, planning_time_s: float = PLANNING_TIME_S,
                   scene: str | None = None) -> dict[str, Any]:
    """Keyword arguments of one MBM plan: its world replaces the scene (is_diff false)."""
    world = {"is_diff": False, **problem.world}
    options: dict[str, Any] = {"allowed_planning_time": planning_time_s}
    if scene is not None:
        options["scene"] = scene
    return {
        "joint_state": list(problem.start),
        "planning_group": problem.group,
        "target_joints": dict(zip(ARM_JOINTS, problem.goal, strict=True)),
        "world_update": world,
        "options": options,
    }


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
