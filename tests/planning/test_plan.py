"""Joint and pose goals on panda and ur5, with and without obstacles, checked independently."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from planning_support import DenseChecker, box, job

from plansidecar.service.planning.ik import pose_error, pose_to_se3

PANDA_GOAL = {"panda_joint1": 1.2, "panda_joint4": -1.8}
# A wall in front of the ready pose: the straight joint path from joint1 = -1.2 to 1.2 crosses it.
WALL = box("wall", (0.12, 0.1, 0.25), (0.33, 0.0, 0.55))


def _rows(out):
    return np.array([r[1:] for r in out.reply["trajectory"]]), np.array([r[0] for r in out.reply["trajectory"]])


def _full(core, q_group):
    full = np.array(core.info.home)
    full[core.kinematics.group(None).q_index] = q_group
    return full


@pytest.mark.parametrize("core_name, goal", [("panda", PANDA_GOAL),
                                              ("ur5", {"shoulder_pan_joint": 1.0, "elbow_joint": 1.0})])
def test_joint_goal_starts_at_the_start_and_ends_exactly_at_the_goal(request, core_name, goal):
    core = request.getfixturevalue(core_name)
    out = core.plan(job(core, {"target_joints": goal}))
    assert out.reply["success"], out.reply["status"]
    q, t = _rows(out)
    group = core.kinematics.group(None)
    assert out.reply["joint_names"] == list(group.info.joint_names)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    np.testing.assert_array_equal(q[0], np.array(core.info.home)[group.q_index])
    for name, value in goal.items():
        assert q[-1][group.info.joint_names.index(name)] == value
    assert len(out.end_state) == len(core.info.joint_names)
    assert set(out.reply["timings"]) >= {"plan_s", "time_parameterize_s", "validate_s"}


def test_rows_are_sample_dt_apart_except_the_last(panda):
    out = panda.plan(job(panda, {"target_joints": PANDA_GOAL, "sample_dt": 0.05}))
    _, t = _rows(out)
    np.testing.assert_allclose(np.diff(t)[:-1], 0.05, atol=1e-9)
    assert 0 < t[-1] - t[-2] <= 0.05 + 1e-9


def test_a_wall_across_the_straight_path_forces_a_detour_that_a_dense_check_confirms(panda):
    start = {"joint_state": [-1.2, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]}
    data = {**start, "target_joints": {"panda_joint1": 1.2}}
    dense = DenseChecker(panda, [WALL])
    a = np.array(start["joint_state"])
    b = a.copy()
    b[0] = 1.2
    straight = [[0.0, *a], [1.0, *b]]
    assert dense.trajectory_collides(panda, straight, np.array(panda.info.home)), "the wall must block the straight path"
    out = panda.plan(job(panda, data, {"is_diff": False, "collision_objects": [WALL]}))
    assert out.reply["success"], out.reply["status"]
    assert not dense.trajectory_collides(panda, out.reply["trajectory"], np.array(panda.info.home))


@pytest.mark.parametrize("core_name", ["panda", "ur5"])
def test_pose_goal_final_row_reaches_the_pose_within_tolerance(request, core_name):
    core = request.getfixturevalue(core_name)
    group = core.kinematics.group(None)
    # A reachable pose: forward kinematics of a known state.
    q_goal = np.array(core.info.home)
    q_goal[group.q_index] += 0.3
    data = core.kinematics.model.createData()
    pin.framesForwardKinematics(core.kinematics.model, data, q_goal)
    m = data.oMf[group.tip_frame]
    quat = pin.Quaternion(m.rotation)
    pose = [*m.translation, quat.w, quat.x, quat.y, quat.z]
    out = core.plan(job(core, {"target_pose": pose, "position_tolerance": 0.002, "orientation_tolerance": 0.02}))
    assert out.reply["success"], out.reply["status"]
    q, _ = _rows(out)
    dp, dr = pose_error(core.kinematics, _full(core, q[-1]), group.tip_frame, pose_to_se3(tuple(pose)))
    assert dp <= 0.002 and dr <= 0.02


def test_pose_goal_behind_a_box_is_reached_without_touching_it(panda):
    wall = box("wall", (0.05, 0.6, 0.6), (0.45, 0.0, 0.4))
    pose = [0.3, 0.0, 0.45, 0.0, 1.0, 0.0, 0.0]  # tool pointing down, just behind the wall
    out = panda.plan(job(panda, {"target_pose": pose}, {"is_diff": False, "collision_objects": [wall]}))
    assert out.reply["success"], out.reply["status"]
    assert not DenseChecker(panda, [wall]).trajectory_collides(panda, out.reply["trajectory"],
                                                                np.array(panda.info.home))


def test_scaling_factors_slow_the_motion_down(panda):
    fast = panda.plan(job(panda, {"target_joints": PANDA_GOAL}))
    slow = panda.plan(job(panda, {"target_joints": PANDA_GOAL, "max_velocity_scaling_factor": 0.25,
                                  "max_acceleration_scaling_factor": 0.25}))
    assert _rows(slow)[1][-1] > 2 * _rows(fast)[1][-1]


def test_start_state_defaults_to_the_servers_last_known_state(panda):
    last = list(panda.info.home)
    last[0] = 0.4
    out = panda.plan(job(panda, {"target_joints": {"panda_joint1": 0.0}}, start_state=tuple(last)))
    assert out.reply["trajectory"][0][1] == 0.4
