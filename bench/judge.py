"""Turn one planner's answer to one problem into a judged record (same for every planner)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .problems import Problem
from .verify import (
    ARM_JOINTS,
    DEFAULT_OPTIONS,
    CheckOptions,
    RobotChecker,
    check_trajectory,
    path_length_rad,
)


class Judge:
    """The referee plus the acceleration limits it applies."""

    def __init__(self, acceleration_limits: Sequence[float] | None, options: CheckOptions = DEFAULT_OPTIONS) -> None:
        self.robot = RobotChecker()
        self.acceleration_limits = list(acceleration_limits) if acceleration_limits is not None else None
        self.options = options

    def record(self, problem: Problem, planner: str, success: bool, status: str, latency_ms: float,
               times_s: Sequence[float], positions: Sequence[Sequence[float]], joint_names: Sequence[str],
               timings: dict[str, Any] | None = None, keep_failed_trajectory: bool = True) -> dict[str, Any]:
        record: dict[str, Any] = {
            "id": problem.id, "scenario": problem.scenario, "planner": planner, "success": bool(success),
            "status": status, "latency_ms": latency_ms, "timings": timings or {}, "rows": len(times_s),
            "duration_s": float(times_s[-1]) if len(times_s) else None, "path_length_rad": None,
            "verdict": None, "safe": None,
        }
        if not success:
            return record
        columns = _reorder(positions, joint_names)
        if columns is None:
            record["verdict"] = {"ok": False, "violations": [{"kind": "bad_shape",
                                                              "detail": f"joint_names {list(joint_names)}"}]}
            record["safe"] = False
            return record
        verdict = check_trajectory(self.robot.scene(problem.world), times_s, columns, problem.start, problem.goal,
                                   self.acceleration_limits, self.options)
        record["path_length_rad"] = path_length_rad(columns)
        record["verdict"] = verdict.to_dict()
        record["safe"] = verdict.ok
        if not verdict.ok and keep_failed_trajectory:
            record["trajectory"] = {"times_s": list(times_s), "positions": columns}
        return record


def _reorder(positions: Sequence[Sequence[float]], joint_names: Sequence[str]) -> list[list[float]] | None:
    """Rows in ARM_JOINTS order; None when the columns do not name exactly those joints."""
    names = list(joint_names) if joint_names else list(ARM_JOINTS)
    if sorted(names) != sorted(ARM_JOINTS):
        return None
    order = [names.index(n) for n in ARM_JOINTS]
    return [[float(row[i]) for i in order] for row in positions]
