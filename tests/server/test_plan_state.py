"""What the server keeps between plans: named scenes, the robot's last known state, the seed."""

from __future__ import annotations

from server_peers import status_code
from slow_plans import HOME

POST = {"id": "post", "pose": {"position": [0.0, -0.3, 0.55]},
        "primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}]}
"""A box in the way of turning joint 1 from 0 to -2.5: the planner has to find a detour."""


def plan(server, **data):
    return server.request({"endpoint": "plan", "data": data})


def test_same_seed_after_reset_gives_the_same_trajectory(plansidecar_server) -> None:
    server = plansidecar_server
    request = {"joint_state": HOME, "target_joints": {"panda_joint1": -2.5}, "scene": "seeded",
               "world_update": {"is_diff": False, "collision_objects": [POST]}}
    trajectories = []
    for seed in (7, 7, 8):
        assert server.request({"endpoint": "reset", "data": {"options": {"seed": seed}}})["status"] == "ok"
        reply = plan(server, **request)
        assert reply["success"] is True, reply["status"]
        trajectories.append(reply["trajectory"])
    assert trajectories[0] == trajectories[1]
    assert trajectories[0] != trajectories[2]


def test_a_plan_with_its_own_seed_repeats_whatever_was_planned_in_between(plansidecar_server) -> None:
    # Agents sharing a server interleave their plans: the episode's seed sequence then depends on
    # the others, a request's own seed does not.
    server = plansidecar_server
    request = {"joint_state": HOME, "target_joints": {"panda_joint1": -2.5}, "scene": "own-seed",
               "world_update": {"is_diff": False, "collision_objects": [POST]}}
    first = plan(server, **request, seed=11)
    assert first["success"] is True, first["status"]
    assert first["seed"] == 11
    other = plan(server, **request)  # another agent's plan, on the episode's sequence
    assert other["success"] is True and other["seed"] != 11
    again = plan(server, **request, seed=11)
    assert again["trajectory"] == first["trajectory"]
    # the reply's seed, sent back, plans that trajectory again
    assert plan(server, **request, seed=other["seed"])["trajectory"] == other["trajectory"]


def test_a_plan_with_its_own_seed_leaves_the_episodes_sequence_alone(plansidecar_server) -> None:
    server = plansidecar_server
    request = {"joint_state": HOME, "target_joints": {"panda_joint1": -2.5}, "scene": "sequence",
               "world_update": {"is_diff": False, "collision_objects": [POST]}}
    seeds = []
    for own in (None, 5):
        assert server.request({"endpoint": "reset", "data": {"options": {"seed": 3}}})["status"] == "ok"
        if own is not None:
            assert plan(server, **request, seed=own)["seed"] == own
        seeds.append(plan(server, **request)["seed"])
    assert seeds[0] == seeds[1]


def test_plan_without_joint_state_starts_where_the_last_plan_ended(plansidecar_server) -> None:
    first = plan(plansidecar_server, joint_state=HOME, target_joints={"panda_joint1": 0.6}, scene="follow")
    assert first["success"] is True
    second = plan(plansidecar_server, target_joints={"panda_joint1": 0.2}, scene="follow")
    assert second["success"] is True
    assert second["trajectory"][0][1:] == first["trajectory"][-1][1:]


def test_joint_state_of_a_refused_plan_is_still_remembered(plansidecar_server) -> None:
    state = [0.3, *HOME[1:]]
    blocked = plan(plansidecar_server, joint_state=state, target_joints={"panda_joint1": -2.5}, scene="remember",
                   world_update={"is_diff": False, "collision_objects": [
                       {**POST, "pose": {"position": [-0.246, -0.184, 0.6]}}]})
    assert status_code(blocked) == "goal_in_collision"
    moved = plan(plansidecar_server, target_joints={"panda_joint1": 0.5}, scene="remember")
    assert moved["success"] is True
    assert moved["trajectory"][0][1:] == state


def test_world_update_persists_in_its_named_scene_only(plansidecar_server) -> None:
    goal = {"panda_joint1": -2.5}
    over_goal = {**POST, "id": "over_goal", "pose": {"position": [-0.246, -0.184, 0.6]}}
    added = plan(plansidecar_server, joint_state=HOME, target_joints=goal, scene="kept",
                 world_update={"is_diff": False, "collision_objects": [over_goal]})
    assert status_code(added) == "goal_in_collision"
    again = plan(plansidecar_server, joint_state=HOME, target_joints=goal, scene="kept")
    assert status_code(again) == "goal_in_collision"
    elsewhere = plan(plansidecar_server, joint_state=HOME, target_joints=goal, scene="other_scene")
    assert elsewhere["success"] is True


def test_bad_world_update_changes_nothing(plansidecar_server) -> None:
    goal = {"panda_joint1": -2.5}
    bad = plan(plansidecar_server, joint_state=HOME, target_joints=goal, scene="atomic",
               world_update={"collision_objects": [
                   {**POST, "id": "fine", "pose": {"position": [-0.246, -0.184, 0.6]}},
                   {**POST, "id": "broken", "header": {"frame_id": "no_such_link"}}]})
    assert status_code(bad) == "invalid_request" and "no_such_link" in bad["status"]
    after = plan(plansidecar_server, joint_state=HOME, target_joints=goal, scene="atomic")
    assert after["success"] is True  # "fine" was not applied either


def test_reset_forgets_the_robot_state(plansidecar_server) -> None:
    moved = plan(plansidecar_server, joint_state=HOME, target_joints={"panda_joint1": 0.7}, scene="episode")
    assert moved["success"] is True
    assert plansidecar_server.request({"endpoint": "reset"})["status"] == "ok"
    fresh = plan(plansidecar_server, target_joints={"panda_joint1": 0.1}, scene="episode")
    assert fresh["trajectory"][0][1:] == HOME
