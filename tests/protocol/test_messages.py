"""Request envelopes and ``plan`` / ``reset`` payload validation."""

from __future__ import annotations

import math

import pytest

from plansidecar.protocol import (
    ErrorCode,
    PlanStatus,
    ProtocolError,
    error_reply,
    parse_plan,
    parse_request,
    parse_seed,
    plan_failure,
    request_id_of,
)


def test_request_without_data_parses_with_empty_data() -> None:
    request = parse_request({"endpoint": "ping"})
    assert request.endpoint == "ping" and request.data == {} and request.request_id is None


def test_request_id_and_token_are_kept() -> None:
    request = parse_request({"endpoint": "reset", "data": None, "api_token": "t", "request_id": 7})
    assert (request.api_token, request.request_id) == ("t", 7)


@pytest.mark.parametrize(
    ("value", "code"),
    [
        ([1, 2], ErrorCode.MALFORMED),
        ("ping", ErrorCode.MALFORMED),
        ({}, ErrorCode.INVALID_REQUEST),
        ({"endpoint": 3}, ErrorCode.INVALID_REQUEST),
        ({"endpoint": "fly"}, ErrorCode.UNKNOWN_ENDPOINT),
        ({"endpoint": "plan", "data": [1]}, ErrorCode.INVALID_REQUEST),
        ({"endpoint": "ping", "api_token": 5}, ErrorCode.INVALID_REQUEST),
        ({"endpoint": "ping", "request_id": 1.5}, ErrorCode.INVALID_REQUEST),
    ],
)
def test_bad_envelopes_name_their_problem(value: object, code: str) -> None:
    with pytest.raises(ProtocolError) as err:
        parse_request(value)
    assert err.value.code == code


def test_request_id_is_read_even_from_a_refused_request() -> None:
    assert request_id_of({"endpoint": "fly", "request_id": "abc"}) == "abc"
    assert request_id_of({"request_id": True}) is None
    assert request_id_of([1]) is None


def test_plan_with_joint_goal_parses_with_defaults() -> None:
    plan = parse_plan({"joint_state": [0, 1.0], "planning_group": "arm", "target_joints": {"j1": 0.5}})
    assert plan.joint_state == [0.0, 1.0]
    assert plan.target_joints == {"j1": 0.5}
    assert plan.scene == "default" and plan.planner_id == "RRTConnect"
    assert plan.max_velocity_scaling_factor == 1.0 and plan.sample_dt is None


def test_target_pose_quaternion_is_normalized() -> None:
    plan = parse_plan({"target_pose": [0.3, 0, 0.4, 2.0, 0, 0, 0]})
    assert plan.target_pose == (0.3, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"target_pose": [0, 0, 0, 0, 0, 0, 0]}, "target_pose"),
        ({"target_pose": [0, 0, 0, 1, 0, 0]}, "target_pose"),
        ({"target_pose": [0, 0, math.nan, 1, 0, 0, 0]}, "target_pose[2]"),
        ({"target_pose": "up"}, "target_pose"),
        ({"target_joints": {"1bad": 0.0}}, "target_joints key"),
        ({"target_joints": {"j1": math.inf}}, "target_joints[j1]"),
        ({"target_joints": {"j1": True}}, "target_joints[j1]"),
        ({"target_joints": {"j1": 0}, "joint_state": [0, "x"]}, "joint_state[1]"),
        ({"target_joints": {"j1": 0}, "joint_state": 3}, "joint_state"),
        ({"target_joints": {"j1": 0}, "planning_group": "arm; rm -rf"}, "planning_group"),
        ({"target_joints": {"j1": 0}, "planning_group": "a" * 65}, "planning_group"),
        ({"target_joints": {"j1": 0}, "planner_id": "Teleport"}, "planner_id"),
        ({"target_joints": {"j1": 0}, "max_velocity_scaling_factor": 1.5}, "max_velocity_scaling_factor"),
        ({"target_joints": {"j1": 0}, "allowed_planning_time": 0}, "allowed_planning_time"),
        ({"target_joints": {"j1": 0}, "sample_dt": -0.01}, "sample_dt"),
    ],
)
def test_bad_plan_fields_are_refused_naming_the_field(data: dict, field: str) -> None:
    with pytest.raises(ProtocolError) as err:
        parse_plan(data)
    assert err.value.code == PlanStatus.INVALID_REQUEST
    assert err.value.detail.startswith(field)


def test_plan_without_a_goal_is_an_invalid_goal() -> None:
    with pytest.raises(ProtocolError) as err:
        parse_plan({"joint_state": [0.0]})
    assert err.value.code == PlanStatus.INVALID_GOAL


def test_scaling_factor_zero_means_full_speed_as_in_moveit() -> None:
    plan = parse_plan({"target_joints": {"j": 0}, "max_velocity_scaling_factor": 0})
    assert plan.max_velocity_scaling_factor == 1.0


def test_reset_seed_is_read_from_either_shape() -> None:
    assert parse_seed({"options": {"seed": 3}}) == 3
    assert parse_seed({"seed": 4}) == 4
    assert parse_seed({}) is None
    with pytest.raises(ProtocolError):
        parse_seed({"options": {"seed": -1}})


def test_a_plan_may_carry_its_own_seed() -> None:
    assert parse_plan({"target_joints": {"j": 0}}).seed is None
    assert parse_plan({"target_joints": {"j": 0}, "seed": 2**32 - 1}).seed == 2**32 - 1
    for bad in (-1, 2**32, 1.5, True, "7"):
        with pytest.raises(ProtocolError, match="seed: expected an int"):
            parse_plan({"target_joints": {"j": 0}, "seed": bad})


def test_reply_builders_put_the_code_first() -> None:
    assert plan_failure(PlanStatus.NO_IK_SOLUTION, "pose")["status"] == "no_ik_solution:pose"
    assert error_reply(ErrorCode.OVERLOADED, "queue full") == {"error": "overloaded:queue full"}
    assert error_reply(ErrorCode.UNAUTHORIZED) == {"error": "unauthorized"}


def test_an_int_past_floats_range_is_refused_as_invalid_not_raised_as_overflow() -> None:
    # msgpack cannot carry one, but a Python caller of the client can pass it.
    from plansidecar.protocol import ProtocolError, parse_plan
    from plansidecar.protocol.world import parse_collision_object

    with pytest.raises(ProtocolError, match="finite"):
        parse_collision_object({"id": "a", "primitives": [{"type": "sphere", "dimensions": [10**400]}]}, "x")
    with pytest.raises(ProtocolError, match="finite"):
        parse_plan({"joint_state": [0.0] * 7, "target_joints": {"panda_joint1": 10**400}})
