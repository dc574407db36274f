"""How PlannerPolicy turns a plan reply into action dicts, including replies our server never sends."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest
from client_peers import ScriptedPeer, echoing

from plansidecar.client import PlannerPolicy, UnusablePlanError

MakePolicy = Callable[..., PlannerPolicy]
OBS = {"observation.state": [0.0, 0.0]}
GOAL = {"target_joints": {"a": 0.1}}


@pytest.fixture
def answer(make_policy: MakePolicy) -> Iterator[Callable[..., PlannerPolicy]]:
    """A policy whose server answers every plan with the given reply fields."""
    peers: list[ScriptedPeer] = []

    def make(reply: dict[str, Any], **policy_kwargs: Any) -> PlannerPolicy:
        peer = ScriptedPeer(echoing(reply))
        peers.append(peer)
        return make_policy(port=peer.port, timeout_ms=3000, **policy_kwargs)

    yield make
    for peer in peers:
        peer.close()


def test_success_with_an_empty_trajectory_is_a_runtime_error(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": True, "status": "success", "trajectory": [], "joint_names": ["a", "b"]})
    with pytest.raises(RuntimeError, match="no waypoint") as caught:
        policy.get_actions_sync(OBS, "", **GOAL)
    assert isinstance(caught.value, UnusablePlanError)


def test_a_row_without_joint_values_is_a_runtime_error(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": True, "trajectory": [[0.0, 1.0, 2.0], [0.5]], "joint_names": ["a", "b"]})
    with pytest.raises(RuntimeError, match="row 1 carries no joint value"):
        policy.get_actions_sync(OBS, "", **GOAL)


def test_failure_is_a_runtime_error_naming_status_and_goal(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": False, "status": "no_ik_solution:unreachable", "trajectory": []})
    with pytest.raises(RuntimeError, match="no_ik_solution:unreachable") as caught:
        policy.get_actions_sync(OBS, "", **GOAL)
    assert "target_joints={'a': 0.1}" in str(caught.value)


def test_a_reply_without_success_counts_as_a_failure(answer: Callable[..., PlannerPolicy]) -> None:
    with pytest.raises(RuntimeError, match="planning failed"):
        answer({"status": "weird"}).get_actions_sync(OBS, "", **GOAL)


def test_an_error_reply_is_a_runtime_error(answer: Callable[..., PlannerPolicy]) -> None:
    with pytest.raises(RuntimeError, match="overloaded"):
        answer({"error": "overloaded:queue full"}).get_actions_sync(OBS, "", **GOAL)


def test_the_time_column_is_dropped_and_joint_names_key_the_actions(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": True, "trajectory": [[0.0, 1.0, 2.0], [0.1, 3.0, 4.0]], "joint_names": ["a", "b"]})
    assert policy.get_actions_sync(OBS, "", **GOAL) == [{"a": 1.0, "b": 2.0}, {"a": 3.0, "b": 4.0}]


def test_robot_state_keys_key_the_actions_when_rows_are_as_wide(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": True, "trajectory": [[0.0, 1.0, 2.0]], "joint_names": ["a", "b"]})
    policy.set_robot_state_keys(["left", "right"])
    assert policy.get_actions_sync(OBS, "", **GOAL) == [{"left": 1.0, "right": 2.0}]


def test_robot_state_keys_of_another_width_fall_back_to_mapped_joint_names(
    answer: Callable[..., PlannerPolicy]
) -> None:
    policy = answer({"success": True, "trajectory": [[0.0, 1.0, 2.0]], "joint_names": ["panda_a", "b"]},
                    joint_name_map={"panda_a": "a"})
    policy.set_robot_state_keys(["a", "b", "gripper"])
    assert policy.get_actions_sync(OBS, "", **GOAL) == [{"a": 1.0, "b": 2.0}]


def test_without_joint_names_columns_are_keyed_joint_i(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": True, "trajectory": [[0.0, 1.0, 2.0]]})
    assert policy.get_actions_sync(OBS, "", **GOAL) == [{"joint_0": 1.0, "joint_1": 2.0}]


def test_two_columns_mapped_onto_one_key_is_a_runtime_error(answer: Callable[..., PlannerPolicy]) -> None:
    # The map is injective; the collision comes from a mapped name landing on a passthrough.
    policy = answer({"success": True, "trajectory": [[0.0, 1.0, 2.0]], "joint_names": ["panda_a", "a"]},
                    joint_name_map={"panda_a": "a"})
    with pytest.raises(RuntimeError, match="one action key 'a'"):
        policy.get_actions_sync(OBS, "", **GOAL)


def test_joint_names_of_another_width_than_the_rows_is_a_runtime_error(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": True, "trajectory": [[0.0, 1.0, 2.0]], "joint_names": ["a"]})
    with pytest.raises(RuntimeError, match="names 1 joints"):
        policy.get_actions_sync(OBS, "", **GOAL)


def test_action_values_are_python_floats(answer: Callable[..., PlannerPolicy]) -> None:
    policy = answer({"success": True, "trajectory": [[0, 1, 2]], "joint_names": ["a", "b"]})
    (action,) = policy.get_actions_sync(OBS, "", **GOAL)
    assert all(type(v) is float for v in action.values())
