"""Path constraints on the panda: every returned row satisfies them, checked with a fresh FK here."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from panda_states import READY
from planning_support import DenseChecker, box, job, row_poses

from plansidecar.protocol import code_of

TIP = "panda_hand_tcp"
DOWN = [0.0, 1.0, 0.0, 0.0]
LEVEL_TOL = 0.1  # rad about the target's x and y axes; turning about the vertical is free
LEVEL = {"orientation": {"link": TIP, "orientation": DOWN, "tolerance": [LEVEL_TOL, LEVEL_TOL, 3.1416]}}
# Across the straight joint path from joint1 = -1.2 to 1.2: the carry must go round it.
WALL = box("wall", (0.12, 0.1, 0.25), (0.33, 0.0, 0.55))
CARRY = {"joint_state": [-1.2, *READY[1:]], "target_joints": {"panda_joint1": 1.2}, "allowed_planning_time": 5.0}


def _tilt(pose: pin.SE3) -> np.ndarray:
    """|rotation vector| components of the error from tool-down, about the target's axes."""
    target = pin.Quaternion(*DOWN).matrix()
    return np.abs(pin.log3(target.T @ pose.rotation))


def test_a_constrained_carry_around_a_wall_keeps_the_hand_level_on_every_row(panda):
    world = {"is_diff": False, "collision_objects": [WALL]}
    out = panda.plan(job(panda, {**CARRY, "path_constraints": LEVEL}, world, seed=3, budget_s=5.0))
    reply = out.reply
    assert reply["success"], reply["status"]
    tilts = np.array([_tilt(p) for p in row_poses(panda, reply, panda.kinematics.model.getFrameId(TIP))])
    assert np.all(tilts[:, :2] <= LEVEL_TOL)
    assert reply["trajectory"][-1][1] == 1.2
    assert not DenseChecker(panda, [WALL]).trajectory_collides(panda, reply["trajectory"], np.array(panda.info.home))


def test_a_start_state_that_tilts_the_hand_too_far_is_refused_with_its_status(panda):
    tilted = [*READY[:5], 1.9, READY[6]]  # joint 6 pitches the hand ~0.33 rad off vertical
    out = panda.plan(job(panda, {"joint_state": tilted, "target_joints": {"panda_joint1": 0.5},
                                 "path_constraints": LEVEL}))
    assert not out.reply["success"] and out.reply["trajectory"] == []
    assert code_of(out.reply["status"]) == "start_state_violates_path_constraints"


def test_a_goal_that_tilts_the_hand_too_far_is_refused_with_its_status(panda):
    out = panda.plan(job(panda, {"joint_state": READY, "target_joints": {"panda_joint6": 1.9},
                                 "path_constraints": LEVEL}))
    assert code_of(out.reply["status"]) == "goal_violates_path_constraints"


def test_a_pose_goal_whose_orientation_breaks_the_constraint_violates_it(panda):
    sideways = [0.4, 0.0, 0.4, 0.7071, 0.0, 0.7071, 0.0]  # tool pointing along +x
    out = panda.plan(job(panda, {"joint_state": READY, "target_pose": sideways, "path_constraints": LEVEL}))
    assert code_of(out.reply["status"]) == "goal_violates_path_constraints"


def test_a_position_box_constraint_holds_the_hand_inside_the_box_on_every_row(panda):
    box_c = {"center": [0.35, 0.0, 0.45], "size": [0.3, 0.5, 0.12]}
    data = {"joint_state": READY, "target_pose": [0.35, 0.2, 0.42, *DOWN], "allowed_planning_time": 5.0,
            "path_constraints": {"position": {"link": TIP, "box": box_c}}}
    out = panda.plan(job(panda, data, seed=2, budget_s=5.0))
    reply = out.reply
    assert reply["success"], reply["status"]
    lo = np.array(box_c["center"]) - np.array(box_c["size"]) / 2
    hi = np.array(box_c["center"]) + np.array(box_c["size"]) / 2
    for pose in row_poses(panda, reply, panda.kinematics.model.getFrameId(TIP)):
        assert np.all(pose.translation >= lo - 1e-9) and np.all(pose.translation <= hi + 1e-9)


def test_a_constraint_on_a_link_the_robot_lacks_is_an_invalid_request(panda):
    bad = {"orientation": {**LEVEL["orientation"], "link": "gripper_of_another_robot"}}
    out = panda.plan(job(panda, {"joint_state": READY, "target_joints": {"panda_joint1": 0.3},
                                 "path_constraints": bad}))
    assert code_of(out.reply["status"]) == "invalid_request" and "gripper_of_another_robot" in out.reply["status"]


def test_a_cartesian_path_with_a_level_constraint_stays_level(panda):
    out = panda.plan(job(panda, {"joint_state": READY, "target_offset": [0.0, 0.15, -0.1], "path_constraints": LEVEL}))
    reply = out.reply
    assert reply["success"] and reply["fraction"] == 1.0, reply["status"]
    assert all(np.all(_tilt(p)[:2] <= LEVEL_TOL) for p in row_poses(panda, reply, panda.kinematics.model.getFrameId(TIP)))
