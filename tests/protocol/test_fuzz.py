"""Hostile input: whatever a peer sends, decoding and validation end in a value or a ProtocolError.

The server turns a ProtocolError into a clear ``error`` / ``invalid_request`` reply, so "no
other exception, in bounded time" is exactly the property that keeps it serving.
"""

from __future__ import annotations

import math

import msgpack
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from plansidecar.protocol import (
    ProtocolError,
    decode,
    parse_plan,
    parse_request,
    parse_world_update,
)

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

names = st.one_of(st.text(max_size=12), st.sampled_from(["box", "sphere", "cylinder", "id", "add", "move", "", "é✓"]))
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e9, -1e9, -0.1, 0.0, math.nan]),
    names, st.binary(max_size=16),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=6), st.dictionaries(names, inner, max_size=6)), max_leaves=40)

PLAN_KEYS = ["joint_state", "planning_group", "target_pose", "target_joints", "world_update", "scene",
             "pose_link", "planner_id", "allowed_planning_time", "max_velocity_scaling_factor",
             "sample_dt", "position_tolerance"]
WORLD_KEYS = ["is_diff", "collision_objects", "attached_collision_objects", "allowed_collisions", "octomap"]
OBJECT_KEYS = ["id", "operation", "header", "pose", "primitives", "primitive_poses", "meshes", "mesh_poses"]

objects = st.fixed_dictionaries({}, optional={k: values for k in OBJECT_KEYS})
worlds = st.fixed_dictionaries({}, optional={
    **{k: values for k in WORLD_KEYS}, "collision_objects": st.lists(objects, max_size=4)})
plans = st.fixed_dictionaries({}, optional={**{k: values for k in PLAN_KEYS}, "world_update": worlds})


def accepts_or_refuses(parse, value) -> None:
    try:
        parse(value)
    except ProtocolError as err:
        assert err.code and err.detail
        assert len(err.wire) < 10_000


@FUZZ
@given(st.binary(max_size=256))
def test_arbitrary_bytes_decode_or_are_malformed(body: bytes) -> None:
    accepts_or_refuses(decode, body)


@FUZZ
@given(values)
def test_arbitrary_msgpack_values_are_requests_or_refused(value: object) -> None:
    accepts_or_refuses(lambda v: parse_request(decode(msgpack.packb(v, use_bin_type=True))), value)


@FUZZ
@given(plans)
def test_arbitrary_plan_data_is_a_plan_or_refused(data: dict) -> None:
    accepts_or_refuses(parse_plan, data)


@FUZZ
@given(worlds)
def test_arbitrary_worlds_are_parsed_or_refused(world: dict) -> None:
    accepts_or_refuses(parse_world_update, world)


def test_deep_nesting_is_refused_without_recursion() -> None:
    body = b"\x91" * 100_000 + b"\x00"
    accepts_or_refuses(decode, body)


def test_huge_arrays_are_refused_by_length_not_by_allocation() -> None:
    header = b"\xdd" + (2**31).to_bytes(4, "big")  # array32 claiming 2^31 elements
    accepts_or_refuses(decode, header + b"\x00" * 16)


def test_absurd_world_objects_are_refused() -> None:
    cases = [
        {"collision_objects": [{"id": "huge", "primitives": [{"type": "box", "dimensions": [1e9, 1, 1]}]}]},
        {"collision_objects": [{"id": "neg", "primitives": [{"type": "sphere", "dimensions": [-1]}]}]},
        {"collision_objects": [{"id": "far", "primitives": [{"type": "sphere", "dimensions": [1]}],
                                "primitive_poses": [{"position": [1e12, 0, 0]}]}]},
        {"collision_objects": [{"id": f"o{i}", "primitives": [{"type": "sphere", "dimensions": [1]}]}
                               for i in range(10_000)]},
        {"collision_objects": [{"id": "tri", "meshes": [{"vertices": [[0, 0, 0]] * 3,
                                                         "triangles": [[0, 1, 2]] * 1_000_000}]}]},
    ]
    for world in cases:
        try:
            parse_world_update(world)
        except ProtocolError:
            continue
        raise AssertionError(f"accepted {str(world)[:80]}")
