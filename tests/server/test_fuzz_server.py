"""Hostile input through the real server: arbitrary msgpack, deep nesting, huge arrays, NaN/inf,
unicode names and absurd worlds, sent over a real DEALER socket. Each message gets exactly one
clear reply within a bounded time -- never internal_error, never silence -- and the server
answers ping afterwards. (tests/protocol/test_fuzz.py fuzzes the decoder and validators alone.)
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import msgpack
import pytest
import zmq
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from server_peers import Peer

from plansidecar.protocol import ErrorCode, PlanStatus

REPLY_WITHIN_MS = 15_000
"""Bound on any one reply; the fuzzed plans that reach a worker get at most 0.2 s of budget."""
REFUSALS = {ErrorCode.MALFORMED, ErrorCode.INVALID_REQUEST, ErrorCode.UNKNOWN_ENDPOINT}
PLAN_CODES = {str(s) for s in PlanStatus}
FUZZ = settings(max_examples=120, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

names = st.one_of(st.text(max_size=12), st.sampled_from(
    ["box", "sphere", "panda_joint1", "panda_link0", "", "ロボット", "e\u0301", "\u202egnp", "\x00", "a" * 64]))
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e9, -1e9, -0.1, 0.0, math.nan, -math.inf]),
    names, st.binary(max_size=16))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=6), st.dictionaries(names, inner, max_size=6)), max_leaves=40)
shapes = st.fixed_dictionaries({}, optional={"type": st.sampled_from(["box", "sphere", "cylinder", "cone", "capsule",
                                                                      "torus"]) | names,
                                             "dimensions": st.lists(scalars, max_size=4) | values})
objects = st.fixed_dictionaries({}, optional={
    "id": names, "operation": st.sampled_from(["add", "remove", "move", "append", "explode"]) | names,
    "header": st.fixed_dictionaries({"frame_id": names}) | values, "pose": values,
    "primitives": st.lists(shapes, max_size=3) | values, "primitive_poses": values, "meshes": values})
worlds = st.fixed_dictionaries({}, optional={
    "is_diff": scalars, "collision_objects": st.lists(objects, max_size=4) | values,
    "attached_collision_objects": values, "allowed_collisions": values, "octomap": values})
plan_data = st.fixed_dictionaries({}, optional={
    "joint_state": st.lists(scalars, max_size=8) | values, "planning_group": names | values,
    "target_pose": st.lists(scalars, min_size=7, max_size=7) | values,
    "target_joints": st.dictionaries(names, scalars, max_size=3) | values, "world_update": worlds | values,
    "scene": names, "planner_id": names, "allowed_planning_time": scalars, "sample_dt": scalars,
    "max_velocity_scaling_factor": scalars, "path_type": names, "waypoints": values})
requests = st.fixed_dictionaries(
    {"endpoint": st.sampled_from(["plan", "plan", "plan", "ping", "reset"]) | values},
    optional={"data": plan_data | values, "api_token": scalars, "request_id": scalars | values})


@pytest.fixture(scope="module")
def peer(plansidecar_server) -> Iterator[Peer]:
    with Peer(plansidecar_server.endpoint) as p:
        yield p
    assert plansidecar_server.ping()["status"] == "ok"


def bounded(message: Any) -> Any:
    """Keep a fuzzed plan that happens to be valid from holding a worker for long."""
    if isinstance(message, dict) and isinstance(message.get("data"), dict):
        budget = message["data"].get("allowed_planning_time")
        if not isinstance(budget, int | float) or isinstance(budget, bool) or not budget <= 0.2:
            message["data"]["allowed_planning_time"] = 0.2
    return message


def exchange(peer: Peer, body: bytes) -> dict[str, Any]:
    """Send one body; return its one reply, and check that no second reply follows."""
    peer.send(body)
    reply = peer.receive(REPLY_WITHIN_MS)
    assert not peer.socket.poll(0, zmq.POLLIN), "a second reply to one request"
    return reply


def assert_clear(reply: dict[str, Any]) -> None:
    assert isinstance(reply, dict)
    if "error" in reply:
        code = reply["error"].split(":", 1)[0]
        assert code in REFUSALS, reply
        assert code == ErrorCode.UNKNOWN_ENDPOINT or ":" in reply["error"], "a refusal says why"
        return
    status = str(reply.get("status", ""))
    assert status == "ok" or status.split(":", 1)[0] in PLAN_CODES, reply
    if "success" in reply and not reply["success"]:
        assert reply["trajectory"] == []


@FUZZ
@given(st.binary(max_size=512))
def test_arbitrary_bytes_get_one_clear_reply(peer: Peer, body: bytes) -> None:
    assert_clear(exchange(peer, body))


@FUZZ
@given(values)
def test_arbitrary_msgpack_values_get_one_clear_reply(peer: Peer, value: Any) -> None:
    assert_clear(exchange(peer, msgpack.packb(value, use_bin_type=True)))


@FUZZ
@given(requests)
def test_request_shaped_values_get_one_clear_reply(peer: Peer, message: dict[str, Any]) -> None:
    assert_clear(exchange(peer, msgpack.packb(bounded(message), use_bin_type=True)))


def nested(depth: int) -> Any:
    value: Any = 0
    for _ in range(depth):
        value = {"d": [value]}
    return value


def plan_with(world: dict[str, Any]) -> dict[str, Any]:
    return {"endpoint": "plan", "request_id": "absurd", "data": {
        "target_joints": {"panda_joint1": 0.1}, "scene": "fuzz_absurd", "world_update": world}}


def box(dimensions: list[float], **extra: Any) -> dict[str, Any]:
    return {"collision_objects": [{"id": "b", "primitives": [{"type": "box", "dimensions": dimensions}], **extra}]}


ABSURD = {
    "deep nesting": {"endpoint": "ping", "data": nested(200)},
    "huge array": {"endpoint": "ping", "data": {"x": [None] * 1_500_000}},
    "huge map": {"endpoint": "plan", "data": {f"k{i}": i for i in range(200_000)}},
    "long string": {"endpoint": "ping", "data": {"scene": "s" * 100_000}},
    "10^6 triangles": plan_with({"collision_objects": [{"id": "m", "meshes": [
        {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "triangles": [[0, 1, 2]] * 1_000_000}]}]}),
    "10^9 m box": plan_with(box([1e9, 1e9, 1e9])),
    "negative size box": plan_with(box([-1.0, 0.1, 0.1])),
    "negative radius": plan_with({"collision_objects": [{"id": "s", "primitives": [
        {"type": "sphere", "dimensions": [-0.5]}]}]}),
    "NaN pose": plan_with(box([0.1, 0.1, 0.1], pose={"position": [math.nan, 0, 0]})),
    "inf orientation": plan_with(box([0.1, 0.1, 0.1], pose={"orientation": [math.inf, 0, 0, 1]})),
    "zero quaternion": plan_with(box([0.1, 0.1, 0.1], pose={"orientation": [0, 0, 0, 0]})),
    "triangle index out of range": plan_with({"collision_objects": [{"id": "m", "meshes": [
        {"vertices": [[0, 0, 0]], "triangles": [[0, 1, 2**40]]}]}]}),
    "too many objects": plan_with({"collision_objects": [
        {"id": f"o{i}", "primitives": [{"type": "sphere", "dimensions": [0.01]}]} for i in range(1000)]}),
    "too many octomap points": plan_with({"octomap": {"resolution": 0.01, "points": [[0, 0, 0]] * 300_000}}),
    "unicode object id": plan_with({"collision_objects": [
        {"id": "ロボット\u202e\x00", "primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}]}]}),
    "unicode joint name": {"endpoint": "plan", "data": {"target_joints": {"ジョイント": 0.1}}},
    "path in scene name": {"endpoint": "plan", "data": {"target_joints": {"panda_joint1": 0.1},
                                                        "scene": "../../etc/passwd"}},
    "file URI mesh": plan_with({"collision_objects": [{"id": "m", "meshes": [{"uri": "file:///etc/passwd"}]}]}),
    "frame that is no link": plan_with(box([0.1, 0.1, 0.1], header={"frame_id": "/etc/passwd"})),
    "NaN planning time": {"endpoint": "plan", "data": {"target_joints": {"panda_joint1": 0.1},
                                                       "allowed_planning_time": math.nan}},
    "request_id too large": {"endpoint": "ping", "request_id": "r" * 1000},
}


@pytest.mark.parametrize("message", ABSURD.values(), ids=ABSURD.keys())
def test_absurd_request_gets_one_clear_refusal(peer: Peer, message: dict[str, Any]) -> None:
    reply = exchange(peer, msgpack.packb(message, use_bin_type=True))
    assert_clear(reply)
    assert "error" in reply or (reply["success"] is False and reply["status"].split(":")[0] in (
        PlanStatus.INVALID_REQUEST, PlanStatus.INVALID_GOAL)), reply
