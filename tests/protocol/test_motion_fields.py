"""Cartesian-path and path-constraint fields of plan data: canonical values and errors naming the field."""

from __future__ import annotations

import pytest

from plansidecar.protocol import PlanStatus, ProtocolError, parse_plan
from plansidecar.protocol.motion import DEFAULT_MAX_STEP_M, MotionFields

POSE = [0.4, 0.0, 0.4, 0.0, 1.0, 0.0, 0.0]
LEVEL = {"orientation": {"link": "panda_hand", "orientation": [0, 2, 0, 0], "tolerance": [0.1, 0.1, 3.2]}}


def motion(data: dict) -> MotionFields:
    return MotionFields.from_extra(parse_plan(data).extra)


def refused(data: dict) -> ProtocolError:
    with pytest.raises(ProtocolError) as e:
        parse_plan(data)
    return e.value


def test_a_plain_plan_is_a_free_space_plan_with_the_defaults() -> None:
    m = motion({"target_pose": POSE})
    assert (m.path_type, m.max_step, m.jump_threshold, m.allow_partial) == ("free", DEFAULT_MAX_STEP_M, 0.0, False)
    assert not m.cartesian and not m.constrained


def test_waypoints_alone_are_a_cartesian_goal_with_normalized_quaternions() -> None:
    m = motion({"waypoints": [POSE, [0.4, 0.0, 0.3, 0.0, 2.0, 0.0, 0.0]], "max_step": 0.01, "allow_partial": True})
    assert m.cartesian and m.waypoints[1][3:] == (0.0, 1.0, 0.0, 0.0) and m.max_step == 0.01 and m.allow_partial


def test_target_offset_implies_a_cartesian_path_in_the_frame_asked_for() -> None:
    m = motion({"target_offset": [0, 0, -0.05], "offset_frame": "tip"})
    assert m.cartesian and m.target_offset == (0.0, 0.0, -0.05) and m.offset_frame == "tip"


def test_target_offset_with_a_free_path_type_stays_a_free_space_plan() -> None:
    assert motion({"target_offset": [0.1, 0, 0], "path_type": "free"}).path_type == "free"


def test_constraints_are_read_with_the_quaternion_normalized_and_a_scalar_tolerance_spread() -> None:
    m = motion({"target_pose": POSE, "path_constraints": {
        "orientation": {**LEVEL["orientation"], "tolerance": 0.2},
        "position": {"link": "panda_hand", "box": {"center": [0.4, 0, 0.4], "size": [0.3, 0.3, 0.3]}}}})
    assert m.orientation_constraint.orientation == (0.0, 1.0, 0.0, 0.0)
    assert m.orientation_constraint.tolerance == (0.2, 0.2, 0.2)
    assert m.position_constraint.size == (0.3, 0.3, 0.3) and m.constrained


@pytest.mark.parametrize(("data", "code", "named"), [
    ({"path_type": "spline", "target_pose": POSE}, PlanStatus.INVALID_REQUEST, "path_type"),
    ({"path_type": "cartesian", "target_joints": {"panda_joint1": 0.1}}, PlanStatus.INVALID_GOAL, "target_joints"),
    ({"path_type": "cartesian"}, PlanStatus.INVALID_GOAL, "goal"),
    ({"waypoints": []}, PlanStatus.INVALID_GOAL, "waypoints"),
    ({"waypoints": [POSE, [0, 0, 0, 0, 0, 0, 0]]}, PlanStatus.INVALID_REQUEST, "waypoints[1]"),
    ({"waypoints": [POSE] * 300}, PlanStatus.INVALID_GOAL, "waypoints"),
    ({"waypoints": [POSE], "path_type": "free"}, PlanStatus.INVALID_GOAL, "waypoints"),
    ({"waypoints": [POSE], "target_pose": POSE}, PlanStatus.INVALID_GOAL, "target_pose and waypoints"),
    ({"target_offset": [0, 0]}, PlanStatus.INVALID_GOAL, "target_offset"),
    ({"target_offset": [0, 0, 1e9]}, PlanStatus.INVALID_REQUEST, "target_offset[2]"),
    ({"target_offset": [0, 0, 0.1], "offset_frame": "world"}, PlanStatus.INVALID_REQUEST, "offset_frame"),
    ({"target_pose": POSE, "offset_frame": "tip"}, PlanStatus.INVALID_REQUEST, "offset_frame"),
    ({"target_offset": [0, 0, 0.1], "max_step": 0.0}, PlanStatus.INVALID_REQUEST, "max_step"),
    ({"target_offset": [0, 0, 0.1], "max_step": "5mm"}, PlanStatus.INVALID_REQUEST, "max_step"),
    ({"target_offset": [0, 0, 0.1], "jump_threshold": -1}, PlanStatus.INVALID_REQUEST, "jump_threshold"),
    ({"target_offset": [0, 0, 0.1], "allow_partial": 1}, PlanStatus.INVALID_REQUEST, "allow_partial"),
    ({"target_pose": POSE, "path_constraints": []}, PlanStatus.INVALID_REQUEST, "path_constraints"),
    ({"target_pose": POSE, "path_constraints": {"joint": {}}}, PlanStatus.INVALID_REQUEST, "joint"),
    ({"target_pose": POSE, "path_constraints": {"orientation": {"orientation": [1, 0, 0, 0], "tolerance": 0.1}}},
     PlanStatus.INVALID_REQUEST, "path_constraints.orientation.link"),
    ({"target_pose": POSE, "path_constraints": {"orientation": {"link": "hand", "orientation": [0, 0, 0, 0],
                                                                "tolerance": 0.1}}},
     PlanStatus.INVALID_REQUEST, "path_constraints.orientation.orientation"),
    ({"target_pose": POSE, "path_constraints": {"orientation": {"link": "hand", "orientation": [1, 0, 0, 0],
                                                                "tolerance": [0.1, 0.0, 0.1]}}},
     PlanStatus.INVALID_REQUEST, "path_constraints.orientation.tolerance[1]"),
    ({"target_pose": POSE, "path_constraints": {"position": {"link": "hand", "box": {"center": [0, 0, 0]}}}},
     PlanStatus.INVALID_REQUEST, "path_constraints.position.box.size"),
    ({"target_pose": POSE, "path_constraints": {"position": {"link": "hand", "box": {"center": [0, 0, 0],
                                                                                     "size": [1, -1, 1]}}}},
     PlanStatus.INVALID_REQUEST, "path_constraints.position.box.size[1]"),
])
def test_bad_motion_fields_are_refused_naming_the_field(data: dict, code: str, named: str) -> None:
    error = refused(data)
    assert error.code == code and named in error.detail, error.wire
