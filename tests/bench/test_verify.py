"""The independent checker (bench/verify.py) must catch what it claims to catch."""

from __future__ import annotations

import numpy as np
import pytest

from bench.problems import load_scenario
from bench.verify import RobotChecker, check_trajectory, polyline_states

READY = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
EMPTY_WORLD: dict = {"collision_objects": []}


@pytest.fixture(scope="module")
def robot() -> RobotChecker:
    return RobotChecker()


def _cylinder_world(height_m: float, radius_m: float) -> dict:
    return {"collision_objects": [{"id": "post", "primitives": [{"type": "cylinder", "dimensions": [height_m, radius_m]}],
                                   "primitive_poses": [{"position": [0.9, 0.0, 0.5], "orientation": [0, 0, 0, 1]}]}]}


def test_a_motionless_trajectory_at_the_ready_pose_passes(robot: RobotChecker) -> None:
    verdict = check_trajectory(robot.scene(EMPTY_WORLD), [0.0, 0.5], [READY, READY], READY, READY, [5.0] * 7)
    assert verdict.ok, verdict.violations


def test_cylinder_dimensions_are_read_as_moveit_height_then_radius(robot: RobotChecker) -> None:
    # A 2 m tall, 5 cm thin post 0.9 m away is clear of the arm; read as radius 2 m it would swallow it.
    thin = robot.scene(_cylinder_world(2.0, 0.05))
    assert not thin.in_collision(np.array(READY))
    fat = robot.scene(_cylinder_world(0.05, 2.0))
    assert fat.in_collision(np.array(READY))


def test_straight_line_through_the_shelf_is_reported_with_the_colliding_pair(robot: RobotChecker) -> None:
    problem = load_scenario("bookshelf_small")[0]
    verdict = check_trajectory(robot.scene(problem.world), [0.0, 20.0], [problem.start, problem.goal],
                               problem.start, problem.goal)
    collisions = [v for v in verdict.violations if v.kind == "collision"]
    assert not verdict.collision_free and not verdict.ok
    assert collisions[0].pair is not None and collisions[0].row == 0 and 0 < collisions[0].fraction <= 1


def test_every_mbm_start_and_goal_of_the_first_problems_is_free(robot: RobotChecker) -> None:
    for scenario in ("bookshelf_small", "box", "table_pick"):
        for problem in load_scenario(scenario)[:5]:
            scene = robot.scene(problem.world)
            assert not scene.in_collision(np.array(problem.start)), problem.id
            assert not scene.in_collision(np.array(problem.goal)), problem.id


def test_a_velocity_over_the_limit_names_the_joint(robot: RobotChecker) -> None:
    moved = list(READY)
    moved[4] += 0.1  # 0.1 rad in 10 ms is 10 rad/s on joint 5 (limit 2.871)
    verdict = check_trajectory(robot.scene(EMPTY_WORLD), [0.0, 0.01], [READY, moved], READY, moved)
    velocity = [v for v in verdict.violations if v.kind == "velocity_limit"]
    assert velocity and velocity[0].joint == "panda_joint5" and velocity[0].limit == pytest.approx(2.871)


def test_an_acceleration_over_the_limit_is_caught_by_second_differences(robot: RobotChecker) -> None:
    times = [0.0, 0.1, 0.2]
    rows = [list(READY) for _ in times]
    rows[1][0] += 0.1  # up and back in 0.2 s: |q''| ~ 20 rad/s^2 against a 7.5 limit
    verdict = check_trajectory(robot.scene(EMPTY_WORLD), times, rows, READY, READY, [7.5, 3.75, 5, 6.25, 7.5, 10, 10])
    assert [v.joint for v in verdict.violations if v.kind == "acceleration_limit"] == ["panda_joint1"]
    assert verdict.collision_free


def test_a_last_row_short_of_the_goal_is_a_goal_mismatch(robot: RobotChecker) -> None:
    goal = list(READY)
    goal[0] += 1e-3
    verdict = check_trajectory(robot.scene(EMPTY_WORLD), [0.0, 1.0], [READY, READY], READY, goal)
    assert not verdict.endpoints_ok
    assert [v.kind for v in verdict.violations] == ["goal_mismatch"]


def test_a_row_past_a_position_limit_is_reported(robot: RobotChecker) -> None:
    beyond = list(READY)
    beyond[3] = 0.2  # joint 4 upper limit is 0.0873
    verdict = check_trajectory(robot.scene(EMPTY_WORLD), [0.0, 5.0, 10.0], [READY, beyond, READY], READY, READY)
    assert any(v.kind == "position_limit" and v.joint == "panda_joint4" for v in verdict.violations)


def test_polyline_states_never_step_more_than_the_resolution_and_keep_every_row() -> None:
    rows = np.array([[0.0] * 7, [0.05, -0.031, 0, 0, 0, 0, 0], [0.05, -0.031, 0, 0, 0, 0, 0.2]])
    states, segments, fractions = polyline_states(rows, 0.01)
    assert np.max(np.abs(np.diff(states, axis=0))) <= 0.01 + 1e-12
    for row in rows:
        assert np.any(np.all(np.isclose(states, row), axis=1))
    assert segments[-1] == 1 and fractions[-1] == 1.0
