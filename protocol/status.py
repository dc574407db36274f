"""The closed sets of outcome codes that cross the wire.

A plan that ran (or was refused for a planning reason) answers with ``success`` and a
``status`` taken from :class:`PlanStatus`, optionally ``"code:detail"``. Anything that is not
a plan outcome answers ``{"error": "code:detail"}`` with a code from :class:`ErrorCode`;
the published strands-robots client raises RuntimeError on that key. Callers branch on the
code (the part before the first colon); humans read the detail after it.
"""

from __future__ import annotations

from enum import StrEnum


class PlanStatus(StrEnum):
    """Outcome of a ``plan`` request (the reply's ``status`` field)."""

    SUCCESS = "success"
    INVALID_REQUEST = "invalid_request"
    UNKNOWN_PLANNING_GROUP = "unknown_planning_group"
    INVALID_GOAL = "invalid_goal"
    START_STATE_IN_COLLISION = "start_state_in_collision"
    START_STATE_OUT_OF_BOUNDS = "start_state_out_of_bounds"
    GOAL_IN_COLLISION = "goal_in_collision"
    GOAL_OUT_OF_BOUNDS = "goal_out_of_bounds"
    NO_IK_SOLUTION = "no_ik_solution"
    PLANNING_FAILED = "planning_failed"
    TIMED_OUT = "timed_out"
    TIME_PARAMETERIZATION_FAILED = "time_parameterization_failed"
    START_STATE_VIOLATES_PATH_CONSTRAINTS = "start_state_violates_path_constraints"
    GOAL_VIOLATES_PATH_CONSTRAINTS = "goal_violates_path_constraints"


class ErrorCode(StrEnum):
    """Reasons a request got no plan outcome at all (the reply's ``error`` field)."""

    MALFORMED = "malformed"  # not msgpack, not a map, too deep, too large
    INVALID_REQUEST = "invalid_request"  # envelope fields of the wrong type
    UNKNOWN_ENDPOINT = "unknown_endpoint"
    UNAUTHORIZED = "unauthorized"
    RATE_LIMITED = "rate_limited"
    OVERLOADED = "overloaded"
    SHUTTING_DOWN = "shutting_down"
    INTERNAL_ERROR = "internal_error"


def with_detail(code: str, detail: str | None = None) -> str:
    """``code`` or ``code:detail``; the code stays first so callers can split on ':'."""
    return f"{code}:{detail}" if detail else str(code)


def code_of(status: str) -> str:
    """The code part of a ``code:detail`` string."""
    return status.split(":", 1)[0]
