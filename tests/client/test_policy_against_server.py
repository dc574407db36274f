"""PlannerPolicy against a real plansidecar server: the MoveIt2Policy contract end to end."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable

import numpy as np
import pytest
from panda_states import READY

from plansidecar.client import PlannerPolicy, create_policy

PANDA = [f"panda_joint{i}" for i in range(1, 8)]
MakePolicy = Callable[..., PlannerPolicy]


@pytest.fixture
def policy(make_policy: MakePolicy, plansidecar_server) -> PlannerPolicy:  # noqa: ANN001
    return make_policy(port=plansidecar_server.port)


def test_get_actions_sync_returns_one_action_per_row_keyed_by_joint_name(policy: PlannerPolicy) -> None:
    actions = policy.get_actions_sync({"observation.state": READY}, "reach", target_joints={"panda_joint1": 0.5})
    assert len(actions) >= 2
    assert all(list(a) == PANDA for a in actions)
    assert actions[-1]["panda_joint1"] == pytest.approx(0.5, abs=1e-3)


async def test_get_actions_is_awaitable(policy: PlannerPolicy) -> None:
    actions = await policy.get_actions({"observation.state": READY}, "", target_joints={"panda_joint1": -0.5})
    assert actions[-1]["panda_joint1"] == pytest.approx(-0.5, abs=1e-3)


async def test_get_actions_sync_works_inside_a_running_event_loop(policy: PlannerPolicy) -> None:
    asyncio.get_running_loop()  # this test body runs on pytest-asyncio's loop
    actions = policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.25})
    assert actions[-1]["panda_joint1"] == pytest.approx(0.25, abs=1e-3)


def test_target_pose_goal_reaches_a_reachable_pose(policy: PlannerPolicy) -> None:
    actions = policy.get_actions_sync({"observation.state": READY}, "", target_pose=[0.4, 0.2, 0.5, 0, 1, 0, 0])
    assert len(actions) >= 2 and list(actions[0]) == PANDA


@pytest.mark.parametrize("state", [READY, tuple(READY), np.array(READY)])
def test_observation_state_is_the_start_of_the_plan(policy: PlannerPolicy, state: object) -> None:
    actions = policy.get_actions_sync({"observation.state": state}, "", target_joints={"panda_joint1": 0.3})
    assert [actions[0][j] for j in PANDA] == pytest.approx(READY)


def test_per_joint_scalars_are_the_start_when_there_is_no_state_vector(policy: PlannerPolicy) -> None:
    start = [0.1, -0.6, 0.1, -2.2, 0.1, 1.6, 0.7]
    observation: dict[str, float] = {}
    for name, value in zip(PANDA, start, strict=True):
        observation[name] = value
        observation[f"{name}.vel"] = 9.0  # velocity companions must not end up in the state
    actions = policy.get_actions_sync(observation, "", target_joints={"panda_joint1": 0.5})
    assert [actions[0][j] for j in PANDA] == pytest.approx(start)


def test_robot_state_keys_as_wide_as_the_rows_key_the_actions(policy: PlannerPolicy) -> None:
    keys = [f"joint{i}" for i in range(1, 8)]
    policy.set_robot_state_keys(keys)
    actions = policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.4})
    assert list(actions[-1]) == keys and actions[-1]["joint1"] == pytest.approx(0.4, abs=1e-3)


def test_joint_name_map_renames_the_planned_joints(make_policy: MakePolicy, plansidecar_server) -> None:  # noqa: ANN001
    mapping = {f"panda_joint{i}": f"joint{i}" for i in range(1, 8)}
    policy = make_policy(port=plansidecar_server.port, joint_name_map=mapping)
    policy.set_robot_state_keys([*mapping.values(), "gripper"])  # 8 keys: rows of 7 use the map
    actions = policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.4})
    assert list(actions[-1]) == list(mapping.values())


def test_a_failed_plan_is_a_runtime_error_naming_status_and_goal(policy: PlannerPolicy) -> None:
    with pytest.raises(RuntimeError, match="goal_out_of_bounds") as caught:
        policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 5.0})
    assert "target_joints={'panda_joint1': 5.0}" in str(caught.value)


def test_an_unknown_group_is_a_runtime_error_from_the_server(policy: PlannerPolicy) -> None:
    with pytest.raises(RuntimeError, match="unknown_planning_group"):
        policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.1},
                                planning_group="wings")


def test_an_unauthorized_request_is_a_runtime_error(make_policy: MakePolicy, shared_server) -> None:  # noqa: ANN001
    server = shared_server("--workers", "1", token="client-test-token")
    policy = make_policy(port=server.port, api_token="wrong")
    with pytest.raises(RuntimeError, match="unauthorized"):
        policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.1})


def test_without_any_state_the_server_plans_from_its_last_known_state(policy: PlannerPolicy) -> None:
    policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.45})
    actions = policy.get_actions_sync({}, "", target_joints={"panda_joint1": 0.1})
    assert actions[0]["panda_joint1"] == pytest.approx(0.45, abs=1e-3)


async def test_concurrent_get_actions_from_one_policy_each_get_their_own_plan(policy: PlannerPolicy) -> None:
    targets = [-0.6, -0.3, 0.3, 0.6, 0.9]
    plans = await asyncio.gather(*(policy.get_actions({"observation.state": READY}, "",
                                                      target_joints={"panda_joint1": t}) for t in targets))
    assert [round(p[-1]["panda_joint1"], 3) for p in plans] == targets


def test_concurrent_get_actions_sync_from_many_policies_each_get_their_own_plan(plansidecar_server) -> None:  # noqa: ANN001
    targets = [-0.8, -0.4, 0.2, 0.4, 0.8, 1.1]
    finals: dict[float, float] = {}

    def agent(target: float) -> None:
        with create_policy(f"zmq://127.0.0.1:{plansidecar_server.port}") as own:
            actions = own.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": target})
            finals[target] = round(actions[-1]["panda_joint1"], 3)

    threads = [threading.Thread(target=agent, args=(t,)) for t in targets]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert finals == {t: t for t in targets}


def test_reset_with_the_same_seed_makes_a_randomized_plan_repeat(policy: PlannerPolicy) -> None:
    world = {"collision_objects": [{"id": "post", "primitives": [{"type": "box", "dimensions": [0.12, 0.12, 0.12]}],
                                    "pose": {"position": [0.22, 0.22, 0.6]}}]}
    runs = []
    for _ in range(2):
        policy.reset(seed=1234)
        runs.append(policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 1.57},
                                            world_update=world, scene="client_seed"))
    assert runs[0] == runs[1]


def test_a_timeout_is_a_timeout_error_and_the_next_get_actions_works(make_policy: MakePolicy, plansidecar_server) -> None:  # noqa: ANN001
    policy = make_policy(port=plansidecar_server.port, timeout_ms=1500)
    world = {"collision_objects": [{"id": "post", "primitives": [{"type": "box", "dimensions": [0.12, 0.12, 0.12]}],
                                    "pose": {"position": [0.22, 0.22, 0.6]}}]}
    with pytest.raises(TimeoutError):
        policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 1.57},
                                world_update=world, scene="client_post", planner_id="RRTstar",
                                allowed_planning_time=4.0)  # RRT* refines for most of its budget
    policy.client.ping()  # the next call works; a plan may still queue behind the slow one
    actions = policy.get_actions_sync({"observation.state": READY}, "", target_joints={"panda_joint1": 0.2})
    assert actions[-1]["panda_joint1"] == pytest.approx(0.2, abs=1e-3)
