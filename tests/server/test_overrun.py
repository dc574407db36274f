"""A plan that overruns on its own -- no signal, no test hook: a world within the protocol limits
whose collision geometry takes the worker far longer to build than the request's deadline.

The core checks its budget while planning, not while building the scene, so only the server's
deadline (budget + --deadline-margin) bounds such a request. It must answer ``timed_out`` at
that deadline, kill the worker that is still building, start a replacement, and serve on.
"""

from __future__ import annotations

import random
from typing import Any

from server_peers import Peer, status_code, wait_until
from slow_plans import HOME, quick_goal

from plansidecar.protocol.limits import MAX_SHAPES_PER_OBJECT, MAX_SHAPES_PER_SCENE


def largest_primitive_world(seed: int = 11) -> dict[str, Any]:
    """Objects of 64 small boxes high above the robot: every shape a scene may hold.

    Building its geometry takes the worker about a second (collision pairs grow with robot
    shapes x world shapes), ten times the 0.1 s deadline below.
    """
    rnd = random.Random(seed)
    objects = []
    for i in range(MAX_SHAPES_PER_SCENE // MAX_SHAPES_PER_OBJECT):
        poses = [{"position": [rnd.uniform(-1.5, 1.5), rnd.uniform(-1.5, 1.5), rnd.uniform(1.6, 2.5)]}
                 for _ in range(MAX_SHAPES_PER_OBJECT)]
        objects.append({"id": f"crate{i}", "primitives": [{"type": "box", "dimensions": [0.02, 0.02, 0.02]}]
                        * MAX_SHAPES_PER_OBJECT, "primitive_poses": poses})
    return {"is_diff": False, "collision_objects": objects}


def test_plan_that_outlasts_its_deadline_is_answered_timed_out_and_its_worker_replaced(server_factory) -> None:
    server = server_factory("--workers", "1", "--deadline-margin", "0.05")
    (worker,) = server.worker_pids()
    with Peer(server.endpoint) as peer:
        peer.send({"endpoint": "plan", "request_id": "heavy", "data": {
            "joint_state": HOME, "target_joints": {"panda_joint1": 0.4}, "allowed_planning_time": 0.05,
            "scene": "warehouse", "world_update": largest_primitive_world()}})
        reply = peer.receive(30_000)
    assert reply["request_id"] == "heavy" and reply["success"] is False
    assert status_code(reply) == "timed_out" and "worker replaced" in reply["status"], reply["status"]
    wait_until(lambda: worker not in server.worker_pids(), what="the overrunning worker killed")
    after = server.request({"endpoint": "plan", "data": quick_goal()}, timeout_ms=60_000)
    assert after["success"] is True
    assert server.ping()["workers"] == {"alive": 1, "total": 1}
    assert "overran plan job" in server.output()[1]
