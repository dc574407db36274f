"""What the server process and a worker process agree on about the planning core.

The server never imports the planning stack itself (it must stay light and answer ``ping``
while every worker is busy); it hands a :class:`RobotSpec` to each worker, learns the robot
from the :class:`RobotInfo` the worker reports, and sends plan jobs. Everything here is plain,
picklable data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from plansidecar.protocol import PlanRequest
from plansidecar.protocol.pickling import by_constructor

from ..scenes import SceneSnapshot


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """Which robot a worker loads: a built-in name, or the user's own URDF/SRDF (or YAML)."""

    name: str | None = "panda"
    """A built-in robot (``plansidecar serve --robot list``); ignored when ``urdf`` or ``config`` is set."""
    urdf: str | None = None
    srdf: str | None = None
    package_dirs: tuple[str, ...] = ()
    """Folders that ``package://`` mesh URIs resolve against."""
    config: str | None = None
    """A YAML robot config (urdf, srdf, package_dirs, acceleration limits, group aliases)."""
    default_group: str | None = None


@dataclass(frozen=True, slots=True)
class GroupInfo:
    name: str
    joint_names: tuple[str, ...]
    """Group order: the order of ``joint_state`` values and trajectory columns."""
    tip_link: str
    aliases: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class RobotInfo:
    """What a worker reports once its robot is loaded (for ping, the CLI and validation)."""

    name: str
    base_link: str
    joint_names: tuple[str, ...]
    """Every actuated joint, model order."""
    link_names: tuple[str, ...]
    """Frames an object may be attached to or posed in."""
    groups: tuple[GroupInfo, ...]
    default_group: str
    home: tuple[float, ...]
    """The start state used before any is known: SRDF "ready"/"home", else mid-range; model order."""
    position_limits: tuple[tuple[float, float], ...] = ()
    velocity_limits: tuple[float, ...] = ()
    acceleration_limits: tuple[float, ...] = ()

    def group(self, name: str | None) -> GroupInfo | None:
        wanted = name or self.default_group
        for g in self.groups:
            if wanted == g.name or wanted in g.aliases:
                return g
        return None


@by_constructor
@dataclass(slots=True)
class PlanJob:
    """One plan, as the server hands it to a worker."""

    request: PlanRequest
    scene: SceneSnapshot
    start_state: tuple[float, ...] | None
    """The server's last known state (model order) when the request sent no joint_state."""
    seed: int
    """Seeds every random choice of this plan: same seed + same request -> same trajectory."""
    time_budget_s: float
    """Planning must give up by then; the server answers timed_out shortly after regardless."""


@dataclass(slots=True)
class PlanOutcome:
    reply: dict[str, Any]
    """The wire reply (success, status, trajectory, joint_names, timings ...), without request_id."""
    end_state: tuple[float, ...] | None = None
    """Every actuated joint (model order) at the end of the motion; None when nothing was planned."""
    log: dict[str, Any] = field(default_factory=dict)
    """Facts for the server's one log line per request (planner, stage times); never secrets."""


class PlanningCore(Protocol):
    info: RobotInfo

    def plan(self, job: PlanJob) -> PlanOutcome: ...

    def reset(self) -> None:
        """Drop per-episode caches (built scene geometry, IK seeds)."""
        ...

    def release(self) -> None:
        """Free what plans have evicted from the caches; the worker calls it after each reply,
        so that freeing a scene's geometry never delays one."""
        ...
