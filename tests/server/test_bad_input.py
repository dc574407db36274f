"""Hostile or broken requests: each gets one clear error (or is dropped by ZMQ for its size),
and the server answers the next request as if nothing happened."""

from __future__ import annotations

import math

import msgpack
import pytest
import zmq
from server_peers import Peer, error_code, packed, status_code

GOAL = {"panda_joint1": 0.3}
DEEP: list = [1]
for _ in range(40):
    DEEP = [DEEP]


def assert_still_serving(server) -> None:
    assert server.ping()["status"] == "ok"


@pytest.mark.parametrize("body, code", [
    (b"\xc1\xc1 not msgpack", "malformed"),
    (b"", "malformed"),
    (packed({"endpoint": "ping"}) + b"trailing", "malformed"),
    (packed([1, 2, 3]), "malformed"),
    (packed("ping"), "malformed"),
    (packed({"data": {}}), "invalid_request"),
    (packed({"endpoint": "teleport"}), "unknown_endpoint"),
    (packed({"endpoint": 3}), "invalid_request"),
    (packed({"endpoint": "ping", "data": [1]}), "invalid_request"),
    (packed({"endpoint": "ping", "api_token": 12}), "invalid_request"),
    (packed({"endpoint": "ping", "request_id": 1.5}), "invalid_request"),
    (msgpack.packb({"endpoint": "ping", 1: 2}), "malformed"),
    (packed({"endpoint": "ping", "data": {"x": DEEP}}), "malformed"),
])
def test_bad_body_gets_an_error_and_the_server_keeps_serving(plansidecar_server, body: bytes, code: str) -> None:
    with Peer(plansidecar_server.endpoint, zmq.REQ) as peer:
        peer.send(body)
        reply = peer.receive()
    assert error_code(reply) == code, reply
    assert ":" in reply["error"] or code == "unauthorized"  # a detail says what was wrong
    assert_still_serving(plansidecar_server)


@pytest.mark.parametrize("data, field", [
    ({"target_joints": {"panda_joint1": math.nan}}, "target_joints"),
    ({"target_joints": {"panda_joint1": math.inf}}, "target_joints"),
    ({"target_joints": GOAL, "joint_state": [0.0, -math.inf]}, "joint_state"),
    ({"target_pose": [0.5, 0.0, 0.5, 1.0, 0.0, 0.0]}, "target_pose"),
    ({"target_pose": [0.5, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0]}, "target_pose"),
    ({"target_joints": GOAL, "planning_group": 5}, "planning_group"),
    ({"target_joints": {"1bad name": 0.1}}, "target_joints"),
    ({"target_joints": GOAL, "allowed_planning_time": "soon"}, "allowed_planning_time"),
    ({"target_joints": GOAL, "world_update": {"collision_objects": [
        {"id": "huge", "primitives": [{"type": "box", "dimensions": [1e9, 1, 1]}]}]}}, "huge"),
    ({"target_joints": GOAL, "world_update": {"collision_objects": [
        {"id": "ball", "primitives": [{"type": "sphere", "dimensions": [-0.1]}]}]}}, "ball"),
])
def test_invalid_plan_data_is_a_plan_outcome_naming_the_field(plansidecar_server, data, field: str) -> None:
    reply = plansidecar_server.request({"endpoint": "plan", "data": data})
    assert reply["success"] is False
    assert status_code(reply) == "invalid_request"
    assert field in reply["status"]
    assert reply["trajectory"] == []
    assert_still_serving(plansidecar_server)


def test_plan_without_goal_is_invalid_goal(plansidecar_server) -> None:
    reply = plansidecar_server.request({"endpoint": "plan", "data": {"joint_state": None}})
    assert reply["success"] is False and status_code(reply) == "invalid_goal"


def test_unknown_planning_group_names_the_groups(plansidecar_server) -> None:
    reply = plansidecar_server.request({"endpoint": "plan", "data": {"target_joints": GOAL,
                                                                     "planning_group": "left_arm"}})
    assert status_code(reply) == "unknown_planning_group" and "arm" in reply["status"]


def test_bad_reset_seed_gets_an_error(plansidecar_server) -> None:
    reply = plansidecar_server.request({"endpoint": "reset", "data": {"options": {"seed": -1}}})
    assert error_code(reply) == "invalid_request" and "seed" in reply["error"]


@pytest.mark.parametrize("frames", [
    [b"", b"one", b"two"],
    [b"one", b"two", b"three"],
    [b""],
    [b"", b"", b""],
    [b"x"] * 200,
])
def test_wrong_frame_count_gets_malformed_in_the_same_envelope(plansidecar_server, frames) -> None:
    with Peer(plansidecar_server.endpoint) as peer:
        peer.send_frames(frames)
        reply_frames = peer.receive_frames()
    assert error_code(msgpack.unpackb(reply_frames[-1])) == "malformed"
    assert_still_serving(plansidecar_server)


def test_oversized_message_is_dropped_and_the_next_request_works(shared_server) -> None:
    server = shared_server("--workers", "1", "--max-message-bytes", "65536")
    big = packed({"endpoint": "ping", "data": {"blob": b"\0" * 200_000}})
    with Peer(server.endpoint) as peer:
        peer.send(big)
        with pytest.raises(TimeoutError):
            peer.receive(timeout_ms=500)  # ZMQ drops it (and the connection) before the server sees it
    with Peer(server.endpoint) as peer:
        assert peer.call({"endpoint": "ping", "request_id": 1})["request_id"] == 1
    assert server.ping()["requests"] >= 1


def test_message_just_under_the_limit_is_served(shared_server) -> None:
    server = shared_server("--workers", "1", "--max-message-bytes", "65536")
    body = packed({"endpoint": "ping", "data": {"padding": [0] * 60_000}})
    assert len(body) < 65536
    with Peer(server.endpoint) as peer:
        assert peer.call(body)["status"] == "ok"
