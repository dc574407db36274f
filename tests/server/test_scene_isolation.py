"""Scenes are separated by name: a client that does not name another client's scene can neither
change it nor learn anything about it -- not its objects, not its name -- through any endpoint.

Isolation is by name only (there are no per-client sessions): a client that names a scene shares
it. Agents that must not share pick distinct names (a random one, if other agents are untrusted).
"""

from __future__ import annotations

from typing import Any

import msgpack
from server_peers import Peer, status_code
from slow_plans import HOME

GOAL = {"panda_joint1": -2.5}
OVER_GOAL = {"id": "alpha_private_crate", "pose": {"position": [-0.246, -0.184, 0.6]},
             "primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}]}
"""Sits where the hand ends up at GOAL: planning to GOAL in a scene holding it is goal_in_collision."""
ALPHA = "alpha_scene_private_7f3a"


def plan(peer: Peer, scene: str, **data: Any) -> dict[str, Any]:
    return peer.call({"endpoint": "plan", "data": {"joint_state": HOME, "target_joints": GOAL, "scene": scene, **data}})


def test_obstacles_of_one_clients_scene_never_reach_another_clients_plans(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as alpha, Peer(plansidecar_server.endpoint) as beta:
        blocked = plan(alpha, ALPHA, world_update={"is_diff": False, "collision_objects": [OVER_GOAL]})
        assert status_code(blocked) == "goal_in_collision" and OVER_GOAL["id"] in blocked["status"]
        assert plan(beta, "beta_scene")["success"] is True
        # beta rewrites and clears its own world, in every form a world update allows
        assert plan(beta, "beta_scene", world_update={"is_diff": False, "collision_objects": []})["success"] is True
        cleared = plan(beta, "beta_scene", world_update={"collision_objects": [{"id": "", "operation": "remove"}]})
        assert cleared["success"] is True
        assert plan(beta, "default")["success"] is True  # the scene of clients that name none
        assert beta.call({"endpoint": "reset"})["status"] == "ok"  # reset reseeds; it keeps every world
        still = plan(alpha, ALPHA)
    assert status_code(still) == "goal_in_collision" and OVER_GOAL["id"] in still["status"]


def test_objects_of_one_scene_cannot_be_moved_or_removed_from_another(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as alpha, Peer(plansidecar_server.endpoint) as beta:
        scene = ALPHA + "_moves"
        assert status_code(plan(alpha, scene, world_update={"is_diff": False, "collision_objects": [OVER_GOAL]})) \
            == "goal_in_collision"
        moved = plan(beta, "beta_moves", world_update={"collision_objects": [
            {"id": OVER_GOAL["id"], "operation": "move", "pose": {"position": [2.0, 2.0, 2.0]}}]})
        assert status_code(moved) == "invalid_request"  # beta's scene holds no such object to move
        removed = plan(beta, "beta_moves", world_update={"collision_objects": [
            {"id": OVER_GOAL["id"], "operation": "remove"}]})
        assert removed["success"] is True
        assert status_code(plan(alpha, scene)) == "goal_in_collision"


def test_no_endpoint_reveals_other_scenes_names_or_objects(plansidecar_server) -> None:
    with Peer(plansidecar_server.endpoint) as alpha:
        plan(alpha, ALPHA, world_update={"is_diff": False, "collision_objects": [OVER_GOAL]})
    replies = []
    with Peer(plansidecar_server.endpoint) as beta:
        ping = beta.call({"endpoint": "ping"})
        replies += [ping, beta.call({"endpoint": "reset", "data": {"options": {"seed": 3}}})]
        replies.append(plan(beta, "beta_probe"))
        replies.append(plan(beta, "beta_probe", world_update={"collision_objects": [
            {"id": "probe", "operation": "move"}]}))  # an error about beta's own scene
        replies.append(plan(beta, "beta_probe", target_joints={"panda_joint1": 99.0}))
        replies.append(beta.call({"endpoint": "plan", "data": {"scene": "x" * 65, "target_joints": GOAL}}))
        replies.append(beta.call({"endpoint": "teleport", "data": {"scene": ALPHA}}))
    assert isinstance(ping["scenes"], int) and ping["scenes"] >= 2  # a count, nothing more
    wire = b"".join(msgpack.packb(r, use_bin_type=True) for r in replies)
    for secret in (ALPHA, OVER_GOAL["id"], "alpha"):
        assert secret.encode() not in wire, f"{secret!r} leaked in {replies}"
