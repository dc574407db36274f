"""Cartesian paths on the panda: the tip on the line, partial paths, relative goals, jump guards.

Tip poses are recomputed here with a fresh Pinocchio data object from the returned rows.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from panda_states import READY
from planning_support import DenseChecker, box, job, row_poses

from plansidecar.protocol import code_of
from plansidecar.service.planning.cartesian import (
    CartesianSolver,
    _relative_jump_cut,
    pose_of,
    segments_through,
)

TABLE = box("table", (0.6, 0.8, 0.04), (0.5, 0.0, 0.1))
TABLE_WORLD = {"is_diff": False, "collision_objects": [TABLE]}
DOWN = [0.0, 1.0, 0.0, 0.0]  # tool pointing down (qw, qx, qy, qz)


def _distance_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    s = np.clip((p - a) @ d / (d @ d), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s * d)))


def test_a_straight_down_approach_over_a_table_keeps_every_row_within_1_mm_of_the_line(panda):
    start = [0.4, 0.0, 0.45, *DOWN]
    goal = [0.4, 0.0, 0.2, *DOWN]
    out = panda.plan(job(panda, {"joint_state": READY, "waypoints": [start, goal]}, TABLE_WORLD))
    reply = out.reply
    assert reply["success"] and reply["fraction"] == 1.0, reply["status"]
    tips = row_poses(panda, reply)
    a, b = np.array(start[:3]), np.array(goal[:3])
    # Rows before the first waypoint travel from the ready pose to the line; from there on, all on it.
    first = next(i for i, t in enumerate(tips) if np.linalg.norm(t.translation - a) <= 1e-3)
    assert all(_distance_to_segment(t.translation, a, b) <= 1e-3 for t in tips[first:])
    assert np.linalg.norm(tips[-1].translation - b) <= 1e-3
    assert not DenseChecker(panda, [TABLE]).trajectory_collides(panda, reply["trajectory"], np.array(panda.info.home))


def test_rows_of_a_cartesian_path_are_sample_dt_apart_and_scaling_slows_them(panda):
    data = {"joint_state": READY, "target_offset": [0.0, 0.0, -0.2], "sample_dt": 0.01}
    fast = panda.plan(job(panda, data)).reply
    slow = panda.plan(job(panda, {**data, "max_velocity_scaling_factor": 0.2})).reply
    t = np.array([r[0] for r in fast["trajectory"]])
    np.testing.assert_allclose(np.diff(t)[:-1], 0.01, atol=1e-9)
    assert slow["trajectory"][-1][0] > 2 * fast["trajectory"][-1][0]


def test_a_box_in_the_way_gives_the_achieved_prefix_with_allow_partial(panda):
    block = box("block", (0.1, 0.1, 0.05), (0.307, 0.0, 0.3))
    world = {"is_diff": False, "collision_objects": [block]}
    out = panda.plan(job(panda, {"joint_state": READY, "target_offset": [0, 0, -0.3], "allow_partial": True}, world))
    reply = out.reply
    assert reply["success"], reply["status"]
    assert 0.1 < reply["fraction"] < 0.9 and "block" in reply["stop_reason"]
    tips = row_poses(panda, reply)
    assert tips[-1].translation[2] > 0.325  # stopped above the block's top face
    assert not DenseChecker(panda, [block]).trajectory_collides(panda, reply["trajectory"], np.array(panda.info.home))


def test_a_box_in_the_way_fails_without_allow_partial_and_says_how_far_it_got(panda):
    block = box("block", (0.1, 0.1, 0.05), (0.307, 0.0, 0.3))
    out = panda.plan(job(panda, {"joint_state": READY, "target_offset": [0, 0, -0.3]},
                         {"is_diff": False, "collision_objects": [block]}))
    reply = out.reply
    assert not reply["success"] and reply["trajectory"] == [] and out.end_state is None
    assert code_of(reply["status"]) == "planning_failed" and "block" in reply["status"]
    assert 0.1 < reply["fraction"] < 0.9


def test_target_offset_in_the_base_frame_moves_along_the_base_axes(panda):
    start = [0.3, -0.6, 0.2, -2.2, 0.3, 1.8, 0.5]  # tilted tool: base and tip axes differ
    out = panda.plan(job(panda, {"joint_state": start, "target_offset": [0.05, 0.0, -0.05]}))
    assert out.reply["success"], out.reply["status"]
    tips = row_poses(panda, out.reply)
    np.testing.assert_allclose(tips[-1].translation - tips[0].translation, [0.05, 0.0, -0.05], atol=1e-3)
    assert np.linalg.norm(pin.log3(tips[0].rotation.T @ tips[-1].rotation)) < 1e-2


def test_target_offset_in_the_tip_frame_moves_along_the_tool_axes(panda):
    start = [0.3, -0.6, 0.2, -2.2, 0.3, 1.8, 0.5]
    out = panda.plan(job(panda, {"joint_state": start, "target_offset": [0.0, 0.0, 0.05], "offset_frame": "tip"}))
    assert out.reply["success"], out.reply["status"]
    tips = row_poses(panda, out.reply)
    expected = tips[0].rotation @ np.array([0.0, 0.0, 0.05])
    np.testing.assert_allclose(tips[-1].translation - tips[0].translation, expected, atol=1e-3)
    assert abs(expected[2]) < 0.049  # the tool axis really is tilted away from the base z axis


def test_reaching_out_to_the_elbow_singularity_stops_at_the_joint_jump(panda):
    out = panda.plan(job(panda, {"joint_state": READY, "target_offset": [0.6, 0, 0], "allow_partial": True}))
    reply = out.reply
    assert reply["success"] and reply["fraction"] < 1.0 and "joint jump" in reply["stop_reason"]


def test_jump_threshold_cuts_the_path_before_any_step_far_above_the_mean(panda):
    free = panda.plan(job(panda, {"joint_state": READY, "target_offset": [0.6, 0, 0], "allow_partial": True}))
    guarded = panda.plan(job(panda, {"joint_state": READY, "target_offset": [0.6, 0, 0], "allow_partial": True,
                                     "jump_threshold": 2.0}))
    reply = guarded.reply
    assert reply["success"] and "jump_threshold" in reply["stop_reason"]
    assert reply["fraction"] < free.reply["fraction"]


def test_jump_threshold_cuts_a_configuration_flip_out_of_a_real_path(panda):
    kin = panda.kinematics
    group = kin.group(None)
    checker = panda._checker(job(panda, {"target_offset": [0, 0, -0.1]}), group, np.array(panda.info.home))
    start = np.array(READY)
    start_pose = pose_of(kin, checker.full(start), group.tip_frame)
    goal = pin.SE3(start_pose.rotation, start_pose.translation + np.array([0.0, 0.0, -0.1]))
    solver = CartesianSolver(kin, group, group.tip_frame, checker, 1e-3, 1e-2)
    path = solver.follow(start, segments_through(start_pose, [goal]), 0.005, 0.0, float("inf")).path
    flipped = path.copy()
    flipped[12:, 6] -= np.pi  # the wrist turned half a turn mid-path: same tip position, other branch
    units = np.full(len(path), 0.005)
    cut, _, at = _relative_jump_cut(flipped, units, 3.0)
    assert at == 11 and len(cut) == 12
    assert _relative_jump_cut(path, units, 3.0)[2] is None
