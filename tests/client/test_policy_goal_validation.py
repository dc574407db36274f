"""Goal kwargs and validation: a bad request is refused with ValueError before a byte is sent."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from client_peers import ScriptedPeer

from plansidecar.client import InvalidRequestError, PlannerPolicy

MakePolicy = Callable[..., PlannerPolicy]
OBS = {"observation.state": [0.0] * 7}
JOINTS = {"panda_joint1": 0.1}


@pytest.fixture
def policy(make_policy: MakePolicy, recorder: ScriptedPeer) -> PlannerPolicy:
    return make_policy(port=recorder.port, timeout_ms=2000, planning_group="panda_arm")


def test_neither_target_pose_nor_target_joints_is_a_value_error(policy: PlannerPolicy, recorder: ScriptedPeer) -> None:
    with pytest.raises(ValueError, match="target_pose"):
        policy.get_actions_sync(OBS, "reach", world_update={"collision_objects": []})
    assert recorder.requests == []


@pytest.mark.parametrize(
    "target_pose",
    [[0.3, 0.0, 0.4, 1.0, 0.0, 0.0], [0.3, 0.0, math.nan, 1.0, 0.0, 0.0, 0.0],
     [0.3, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0], [0.3, 0.0, 0.4, 1.0, 0.0, 0.0, "0"], "0.3,0,0.4,1,0,0,0",
     [0.3, 0.0, 0.4, True, 0.0, 0.0, 0.0], [math.inf, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0]],
)
def test_malformed_target_pose_is_refused_before_sending(
    policy: PlannerPolicy, recorder: ScriptedPeer, target_pose: object
) -> None:
    with pytest.raises(ValueError, match="target_pose"):
        policy.get_actions_sync(OBS, "", target_pose=target_pose)
    assert recorder.requests == []


@pytest.mark.parametrize(
    "target_joints",
    [{"panda joint1": 0.1}, {"1abc": 0.1}, {"panda_joint1": math.nan}, {"panda_joint1": "0.1"}, {},
     [("panda_joint1", 0.1)], {"panda_joint1": None}],
)
def test_malformed_target_joints_are_refused_before_sending(
    policy: PlannerPolicy, recorder: ScriptedPeer, target_joints: object
) -> None:
    with pytest.raises(ValueError, match="target_joints"):
        policy.get_actions_sync(OBS, "", target_joints=target_joints)
    assert recorder.requests == []


@pytest.mark.parametrize("group", ["", "arm;rm -rf", "a" * 65, 3, None, "../arm"])
def test_malformed_planning_group_is_refused_before_sending(
    policy: PlannerPolicy, recorder: ScriptedPeer, group: object
) -> None:
    with pytest.raises(ValueError, match="planning_group"):
        policy.get_actions_sync(OBS, "", target_joints=JOINTS, planning_group=group)
    assert recorder.requests == []


def test_a_bad_target_pose_is_refused_even_when_target_joints_wins(
    policy: PlannerPolicy, recorder: ScriptedPeer
) -> None:
    with pytest.raises(ValueError, match="target_pose"):
        policy.get_actions_sync(OBS, "", target_joints=JOINTS, target_pose=[1, 2, 3])
    assert recorder.requests == []


def test_malformed_world_update_is_refused_before_sending(policy: PlannerPolicy, recorder: ScriptedPeer) -> None:
    world = {"collision_objects": [{"id": "box", "primitives": [{"type": "box", "dimensions": [0.1, -1, 0.1]}]}]}
    with pytest.raises(InvalidRequestError, match="dimensions"):
        policy.get_actions_sync(OBS, "", target_joints=JOINTS, world_update=world)
    assert recorder.requests == []


def test_out_of_range_planner_options_are_refused_before_sending(
    policy: PlannerPolicy, recorder: ScriptedPeer
) -> None:
    for options in ({"allowed_planning_time": 0}, {"max_velocity_scaling_factor": 1.5},
                    {"planner_id": "NotAPlanner"}, {"sample_dt": -0.01}):
        with pytest.raises(ValueError):
            policy.get_actions_sync(OBS, "", target_joints=JOINTS, **options)
    assert recorder.requests == []


def test_non_finite_start_state_is_refused_before_sending(policy: PlannerPolicy, recorder: ScriptedPeer) -> None:
    with pytest.raises(ValueError, match="joint_state"):
        policy.get_actions_sync({"observation.state": [0.0, math.nan]}, "", target_joints=JOINTS)
    assert recorder.requests == []


def sent_plan(recorder: ScriptedPeer) -> dict:
    (request,) = recorder.requests
    assert request["endpoint"] == "plan"
    return request["data"]


def test_both_goals_send_only_target_joints(policy: PlannerPolicy, recorder: ScriptedPeer) -> None:
    with pytest.raises(RuntimeError):  # the recorder's reply is no plan outcome
        policy.get_actions_sync(OBS, "", target_joints=JOINTS, target_pose=[0.3, 0, 0.4, 1, 0, 0, 0])
    data = sent_plan(recorder)
    assert data["target_joints"] == JOINTS and "target_pose" not in data


def test_planner_options_are_forwarded_and_unknown_kwargs_dropped(policy: PlannerPolicy, recorder: ScriptedPeer) -> None:
    options = {"allowed_planning_time": 2.5, "planner_id": "RRTstar", "max_velocity_scaling_factor": 0.5,
               "max_acceleration_scaling_factor": 0.25, "sample_dt": 0.02, "scene": "bench",
               "pose_link": "panda_hand", "position_tolerance": 0.002, "orientation_tolerance": 0.05}
    with pytest.raises(RuntimeError):
        policy.get_actions_sync(OBS, "", target_pose=[0.3, 0, 0.4, 1, 0, 0, 0], camera="wrist",
                                episode=3, **options)
    data = sent_plan(recorder)
    assert {k: data[k] for k in options} == options
    assert "camera" not in data and "episode" not in data


def test_per_call_planning_group_overrides_the_default(policy: PlannerPolicy, recorder: ScriptedPeer) -> None:
    with pytest.raises(RuntimeError):
        policy.get_actions_sync(OBS, "", target_joints=JOINTS, planning_group="arm")
    assert sent_plan(recorder)["planning_group"] == "arm"


def test_numpy_goals_and_state_are_sent_as_plain_lists(policy: PlannerPolicy, recorder: ScriptedPeer) -> None:
    with pytest.raises(RuntimeError):
        policy.get_actions_sync({"observation.state": np.zeros(7, dtype=np.float32)}, "",
                                target_pose=np.array([0.3, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0]))
    data = sent_plan(recorder)
    assert data["joint_state"] == [0.0] * 7
    assert data["target_pose"] == [0.3, 0.0, 0.4, 1.0, 0.0, 0.0, 0.0]


def test_an_unreadable_start_state_degrades_to_the_servers_last_known_state(
    policy: PlannerPolicy, recorder: ScriptedPeer
) -> None:
    with pytest.raises(RuntimeError):
        policy.get_actions_sync({"observation.state": "0,0,0"}, "", target_joints=JOINTS)
    assert sent_plan(recorder)["joint_state"] is None
