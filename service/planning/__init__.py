"""The planning core: robots, collision, IK, OMPL, TOPP-RA -- no sockets, no asyncio.

Import-light on purpose: the server process imports :mod:`.api` (and this package) and must
not pull in Pinocchio or OMPL; :func:`load_core` imports them when a worker calls it.
"""

from __future__ import annotations

from .api import GroupInfo, PlanJob, PlanningCore, PlanOutcome, RobotInfo, RobotSpec
from .robots import RobotSpecError, builtin_robot_names


def load_core(spec: RobotSpec) -> PlanningCore:
    """Load the robot ``spec`` names and return a core ready to plan for it.

    Raises :class:`RobotSpecError` (a ValueError) when the spec names no loadable robot.
    Takes seconds the first time for a robot without SRDF collision entries (self-collision
    pairs are computed once, then cached on disk).
    """
    from .core import load

    return load(spec)


def describe(spec: RobotSpec) -> RobotInfo:
    """The robot's groups, joints and limits without building collision geometry."""
    from .robots import describe as _describe

    return _describe(spec)


__all__ = ["GroupInfo", "PlanJob", "PlanOutcome", "PlanningCore", "RobotInfo", "RobotSpec", "RobotSpecError",
           "builtin_robot_names", "describe", "load_core"]
