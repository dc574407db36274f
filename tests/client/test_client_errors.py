"""The exception tree: one base, and the builtin bases the MoveIt2Policy contract relies on."""

from __future__ import annotations

import pytest

from plansidecar.client import (
    InvalidRequestError,
    PlannerConnectionError,
    PlannerTimeoutError,
    PlanningError,
    PlanSidecarError,
    ServerError,
    UnusablePlanError,
)


@pytest.mark.parametrize(
    ("error", "builtin"),
    [
        (InvalidRequestError("invalid_goal", "target_pose: expected 7 numbers"), ValueError),
        (ServerError("unauthorized", "plan"), RuntimeError),
        (PlanningError("planning failed", "no_ik_solution:unreachable"), RuntimeError),
        (UnusablePlanError("no waypoint"), RuntimeError),
        (PlannerTimeoutError("plan", 100, ("tcp://127.0.0.1:1",)), TimeoutError),
        (PlannerConnectionError("unreadable"), ConnectionError),
    ],
)
def test_every_error_is_a_plansidecar_error_and_its_builtin_kind(error: Exception, builtin: type) -> None:
    assert isinstance(error, PlanSidecarError)
    assert isinstance(error, builtin)


def test_server_error_splits_code_from_detail() -> None:
    error = ServerError("overloaded:queue full (64)", "plan")
    assert (error.code, error.detail, error.retryable) == ("overloaded", "queue full (64)", True)
    assert not ServerError("unauthorized", "plan").retryable


def test_planning_error_splits_status_into_code_and_detail() -> None:
    error = PlanningError("planning failed", "goal_in_collision:panda_hand vs table")
    assert (error.status, error.code, error.detail) == (
        "goal_in_collision:panda_hand vs table", "goal_in_collision", "panda_hand vs table")
