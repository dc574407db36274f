"""Each failure status, produced by a request built to cause it."""

from __future__ import annotations

from panda_states import READY
from planning_support import box, job

from plansidecar.protocol import code_of


def _status(core, data, world=None, **kw):
    out = core.plan(job(core, data, world, **kw))
    assert not out.reply["success"] and out.reply["trajectory"] == [] and out.end_state is None
    return out.reply["status"]


def test_unknown_group(panda):
    status = _status(panda, {"planning_group": "leg", "target_joints": {"panda_joint1": 0.1}})
    assert code_of(status) == "unknown_planning_group" and "leg" in status


def test_joint_state_of_the_wrong_length_names_both_accepted_lengths(panda):
    status = _status(panda, {"joint_state": [0.0] * 5, "target_joints": {"panda_joint1": 0.1}})
    assert code_of(status) == "invalid_request" and "7" in status and "9" in status


def test_target_joint_outside_the_group_is_an_invalid_goal(panda):
    status = _status(panda, {"target_joints": {"panda_finger_joint1": 0.02}})
    assert code_of(status) == "invalid_goal" and "panda_finger_joint1" in status


def test_goal_beyond_a_joint_limit(panda):
    assert code_of(_status(panda, {"target_joints": {"panda_joint1": 3.5}})) == "goal_out_of_bounds"


def test_start_beyond_a_joint_limit(panda):
    start = list(READY)
    start[3] = 0.5
    status = _status(panda, {"joint_state": start, "target_joints": {"panda_joint1": 0.1}})
    assert code_of(status) == "start_state_out_of_bounds" and "panda_joint4" in status


def test_start_in_collision_names_the_colliding_pair(panda):
    world = {"is_diff": False, "collision_objects": [box("crate", (0.2, 0.2, 0.2), (0.307, 0.0, 0.55))]}
    status = _status(panda, {"target_joints": {"panda_joint1": 1.0}}, world)
    assert code_of(status) == "start_state_in_collision" and "crate" in status


def test_goal_in_self_collision_names_the_colliding_links(panda):
    # Elbow folded fully with the wrist turned in: the hand hits the upper arm.
    status = _status(panda, {"target_joints": {"panda_joint2": 1.7, "panda_joint4": -3.0, "panda_joint6": 3.7}})
    assert code_of(status) == "goal_in_collision" and "/" in status


def test_unreachable_pose_has_no_ik_solution(panda):
    status = _status(panda, {"target_pose": [3.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0]})
    assert code_of(status) == "no_ik_solution"


def test_a_detour_in_a_too_short_budget_times_out(panda):
    wall = box("wall", (0.12, 0.1, 0.25), (0.33, 0.0, 0.55))
    # 0.2 ms: less than the scene's setup takes. At 2 ms the core came to find this detour in time.
    data = {"joint_state": [-1.2, *READY[1:]], "target_joints": {"panda_joint1": 1.2},
            "allowed_planning_time": 0.0002}
    status = _status(panda, data, {"is_diff": False, "collision_objects": [wall]})
    assert code_of(status) == "timed_out"


def test_a_motion_longer_than_a_reply_may_carry_is_refused_naming_the_row_limit(panda):
    # ~2.4 rad at 0.5 % of joint1's speed, one row per millisecond: well past 10^5 rows.
    status = _status(panda, {"target_joints": {"panda_joint1": 2.4}, "sample_dt": 0.001,
                             "max_velocity_scaling_factor": 0.005, "max_acceleration_scaling_factor": 0.005})
    assert code_of(status) == "time_parameterization_failed" and "exceed the limit of 100000" in status
