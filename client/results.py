"""The typed form of a ``plan`` reply. Units: seconds, radians, metres."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import chain
from typing import Any

from .errors import PlannerConnectionError, split_status


@dataclass(frozen=True, slots=True)
class PlanResult:
    """One ``plan`` outcome as the server sent it, with its fields checked and typed."""

    success: bool
    status: str
    """``code`` or ``code:detail``; the code is one of plansidecar.protocol.PlanStatus."""
    trajectory: list[list[float]]
    """Rows ``[t, q0, ..., qN]``: t in seconds from the start, q in radians (or metres)."""
    joint_names: list[str]
    """The name of each q column, in row order."""
    timings: dict[str, float] = field(default_factory=dict)
    """Stage durations the server reported (keys as it sent them, values in seconds)."""
    planning_time_s: float | None = None
    """Time the server spent planning this request, when it said."""
    reply: Mapping[str, Any] = field(default_factory=dict)
    """The decoded reply map, for fields this class does not type."""

    @property
    def code(self) -> str:
        return split_status(self.status)[0]

    @property
    def detail(self) -> str:
        return split_status(self.status)[1]

    @property
    def seed(self) -> int | None:
        """The seed this plan was made with (pass it as ``seed`` to plan it again), when the server said."""
        seed = self.reply.get("seed")
        return seed if isinstance(seed, int) and not isinstance(seed, bool) else None

    @property
    def times_s(self) -> list[float]:
        """The time column: seconds from the start of the motion."""
        return [row[0] for row in self.trajectory]

    @property
    def positions(self) -> list[list[float]]:
        """Each row without its time column."""
        return [row[1:] for row in self.trajectory]

    @property
    def duration_s(self) -> float:
        """Time of the last row; 0.0 for an empty trajectory."""
        return self.trajectory[-1][0] if self.trajectory else 0.0

    @classmethod
    def from_reply(cls, reply: Mapping[str, Any]) -> PlanResult:
        """Type a decoded ``plan`` reply; a reply of the wrong shape is a broken peer."""
        success = reply.get("success", False)  # as MoveIt2Policy reads it: absent means failed
        if not isinstance(success, bool):
            raise _broken(reply, f"'success' must be true or false, got {type(success).__name__}")
        status = reply.get("status", "success" if success else "unknown")
        if not isinstance(status, str):
            raise _broken(reply, f"'status' must be a string, got {type(status).__name__}")
        return cls(
            success=success,
            status=status,
            trajectory=_rows(reply.get("trajectory"), reply),
            joint_names=_names(reply.get("joint_names"), reply),
            timings=_timings(reply.get("timings")),
            planning_time_s=_planning_time_s(reply),
            reply=reply,
        )


def _broken(reply: Any, problem: str) -> PlannerConnectionError:
    return PlannerConnectionError(f"unreadable plan reply: {problem}", reply=reply)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


_FLOAT = frozenset({float})
_LIST = frozenset({list})


def _rows(value: Any, reply: Any) -> list[list[float]]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise _broken(reply, f"'trajectory' must be a list of rows, got {type(value).__name__}")
    if set(map(type, value)) <= _LIST and set(map(type, chain.from_iterable(value))) <= _FLOAT:
        return value  # the usual reply, typed in two C-level passes (its rows are this decode's own)
    rows = []
    for i, row in enumerate(value):
        kinds = set(map(type, row)) if isinstance(row, list) else None  # one C-level pass per row
        if kinds is not None and kinds <= _FLOAT:
            rows.append(list(row))
        elif kinds is not None and all(_is_number(v) for v in row):
            rows.append([float(v) for v in row])
        else:
            raise _broken(reply, f"trajectory row {i} is not a list of numbers")
    return rows


def _names(value: Any, reply: Any) -> list[str]:
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(n, str) for n in value):
        raise _broken(reply, "'joint_names' must be a list of strings")
    return list(value)


def _timings(value: Any) -> dict[str, float]:
    if not isinstance(value, dict):
        return {}
    return {k: float(v) for k, v in value.items() if isinstance(k, str) and _is_number(v)}


def _planning_time_s(reply: Mapping[str, Any]) -> float | None:
    # Ours sends planning_time_s; MoveIt-style sidecars send planning_time (also seconds).
    for key in ("planning_time_s", "planning_time"):
        value = reply.get(key)
        if _is_number(value) and math.isfinite(value):
            return float(value)
    return None
