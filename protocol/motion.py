"""The Cartesian-path and path-constraint fields of ``plan`` data: validation and a typed view.

``parse_motion_fields`` checks the keys a Cartesian or constrained plan adds and returns them
in canonical form (plain lists, floats and maps: the keys sent, plus the resolved ``path_type``);
``parse_plan`` stores that in ``PlanRequest.extra``. :class:`MotionFields` is the typed view the planning core reads
(``MotionFields.from_extra(request.extra)``), with every default filled in.

Fields (units: metres, radians)::

    path_type        "free" (default) | "cartesian" (default when waypoints or target_offset are sent)
    waypoints        [[x, y, z, qw, qx, qy, qz], ...]   poses of the tip (or pose_link), base frame
    target_offset    [dx, dy, dz]                       metres, from the start pose of the tip
    offset_frame     "base" (default) | "tip"           frame target_offset is expressed in
    max_step         metres between Cartesian IK states (default 0.005)
    jump_threshold   MoveIt's relative joint-jump factor (default 0: off; the absolute guard stays on)
    allow_partial    true: a Cartesian path cut short is returned with its fraction
    path_constraints {"orientation": {"link", "orientation": [qw, qx, qy, qz], "tolerance": [rx, ry, rz]},
                      "position": {"link", "box": {"center": [x, y, z], "size": [sx, sy, sz]}}}

Imports no numpy (the client validates with it before sending).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from . import fields as f
from .errors import ProtocolError
from .limits import MAX_DIMENSION_M, MAX_WAYPOINTS
from .status import PlanStatus

PATH_TYPES = ("free", "cartesian")
OFFSET_FRAMES = ("base", "tip")
DEFAULT_MAX_STEP_M = 0.005
MIN_MAX_STEP_M = 1e-4
MAX_MAX_STEP_M = 1.0
MAX_JUMP_THRESHOLD = 1e3
CONSTRAINT_KINDS = ("orientation", "position")
MAX_TOLERANCE_RAD = 3.1416
"""pi, rounded up as people type it: a tolerance this large leaves that axis free."""

_GOAL = PlanStatus.INVALID_GOAL


@dataclass(frozen=True, slots=True)
class OrientationConstraint:
    link: str
    orientation: tuple[float, float, float, float]
    """[qw, qx, qy, qz] in the base frame, normalized."""
    tolerance: tuple[float, float, float]
    """Largest |rotation vector| component of the link's error, about the target's axes (radians)."""


@dataclass(frozen=True, slots=True)
class PositionConstraint:
    link: str
    center: tuple[float, float, float]
    """Box centre in the base frame (metres), box axes along the base axes."""
    size: tuple[float, float, float]
    """Full edge lengths (metres); the link origin must stay inside."""


@dataclass(frozen=True, slots=True)
class MotionFields:
    path_type: str = "free"
    waypoints: tuple[tuple[float, ...], ...] | None = None
    target_offset: tuple[float, float, float] | None = None
    offset_frame: str = "base"
    max_step: float = DEFAULT_MAX_STEP_M  # metres
    jump_threshold: float = 0.0
    allow_partial: bool = False
    orientation_constraint: OrientationConstraint | None = None
    position_constraint: PositionConstraint | None = None

    @property
    def cartesian(self) -> bool:
        return self.path_type == "cartesian"

    @property
    def constrained(self) -> bool:
        return self.orientation_constraint is not None or self.position_constraint is not None

    @classmethod
    def from_extra(cls, extra: Mapping[str, Any]) -> MotionFields:
        """The typed view of what :func:`parse_motion_fields` returned (already validated)."""
        pc = extra.get("path_constraints") or {}
        o, p = pc.get("orientation"), pc.get("position")
        return cls(
            path_type=extra.get("path_type", "free"),
            waypoints=tuple(tuple(w) for w in extra["waypoints"]) if "waypoints" in extra else None,
            target_offset=tuple(extra["target_offset"]) if "target_offset" in extra else None,
            offset_frame=extra.get("offset_frame", "base"),
            max_step=extra.get("max_step", DEFAULT_MAX_STEP_M),
            jump_threshold=extra.get("jump_threshold", 0.0),
            allow_partial=extra.get("allow_partial", False),
            orientation_constraint=OrientationConstraint(o["link"], tuple(o["orientation"]), tuple(o["tolerance"]))
            if o else None,
            position_constraint=PositionConstraint(p["link"], tuple(p["box"]["center"]), tuple(p["box"]["size"]))
            if p else None,
        )


def parse_motion_fields(data: Mapping[str, Any]) -> dict[str, Any]:
    """Validate the Cartesian / constraint keys of ``plan`` data; canonical values of those sent.

    Raises ProtocolError(invalid_request | invalid_goal) naming the field.
    """
    out: dict[str, Any] = {}
    if data.get("waypoints") is not None:
        out["waypoints"] = _waypoints(data["waypoints"])
    if data.get("target_offset") is not None:
        values = f.number_list(data["target_offset"], "target_offset", length=3, code=_GOAL)
        out["target_offset"] = [f.coordinate(v, f"target_offset[{i}]") for i, v in enumerate(values)]
    if data.get("offset_frame") not in (None, ""):
        out["offset_frame"] = _choice(data["offset_frame"], "offset_frame", OFFSET_FRAMES)
    if data.get("max_step") is not None:
        out["max_step"] = f.optional_number(data, "max_step", None, low=MIN_MAX_STEP_M, high=MAX_MAX_STEP_M)
    if data.get("jump_threshold") is not None:
        out["jump_threshold"] = f.optional_number(data, "jump_threshold", None, low=0.0, high=MAX_JUMP_THRESHOLD)
    if data.get("allow_partial") is not None:
        out["allow_partial"] = f.boolean(data, "allow_partial", False)
    if data.get("path_constraints") is not None:
        constraints = _path_constraints(data["path_constraints"])
        if constraints:
            out["path_constraints"] = constraints

    sent = data.get("path_type")
    path_type = _choice(sent, "path_type", PATH_TYPES) if sent not in (None, "") else \
        ("cartesian" if "waypoints" in out or "target_offset" in out else "free")
    out["path_type"] = path_type
    pose_goals = [k for k in ("target_pose", "waypoints", "target_offset") if data.get(k) is not None]
    if path_type == "cartesian":
        if data.get("target_joints") is not None:
            raise ProtocolError(_GOAL, "target_joints: a cartesian path takes target_pose, waypoints or "
                                       "target_offset, not a joint goal")
        if not pose_goals:
            raise ProtocolError(_GOAL, "path_type cartesian: send target_pose, waypoints or target_offset")
    elif "waypoints" in out:
        raise ProtocolError(_GOAL, "waypoints: only a cartesian path follows waypoints (path_type 'cartesian')")
    if len(pose_goals) > 1 and data.get("target_joints") is None:
        raise ProtocolError(_GOAL, f"{' and '.join(pose_goals)}: send only one of them")
    if "offset_frame" in out and "target_offset" not in out:
        raise ProtocolError(PlanStatus.INVALID_REQUEST, "offset_frame: only meaningful with target_offset")
    return out


def _choice(value: Any, field: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        shown = repr(value) if not isinstance(value, str) or len(value) <= 32 else repr(value[:29] + "...")
        raise f.fail(field, f"{shown} is not one of {', '.join(choices)}")
    return value


def _waypoints(value: Any) -> list[list[float]]:
    if not isinstance(value, list | tuple):
        raise f.fail("waypoints", f"expected a list of poses, got {type(value).__name__}", _GOAL)
    if not value:
        raise f.fail("waypoints", "is empty", _GOAL)
    if len(value) > MAX_WAYPOINTS:
        raise f.fail("waypoints", f"more than {MAX_WAYPOINTS} poses", _GOAL)
    return [list(f.target_pose(w, f"waypoints[{i}]")) for i, w in enumerate(value)]


def _path_constraints(value: Any) -> dict[str, Any]:
    pc = f.mapping(value, "path_constraints")
    unknown = sorted(str(k) for k in pc if k not in CONSTRAINT_KINDS)
    if unknown:
        raise f.fail("path_constraints", f"unknown kind {', '.join(unknown)}; expected {', '.join(CONSTRAINT_KINDS)}")
    out: dict[str, Any] = {}
    if pc.get("orientation") is not None:
        out["orientation"] = _orientation(pc["orientation"], "path_constraints.orientation")
    if pc.get("position") is not None:
        out["position"] = _position(pc["position"], "path_constraints.position")
    return out


def _link(c: Mapping[str, Any], field: str) -> str:
    if c.get("link") in (None, ""):
        raise f.fail(f"{field}.link", "missing (the link the constraint holds)")
    return f.name(c["link"], f"{field}.link", f.OBJECT_ID_PATTERN)


def _orientation(value: Any, field: str) -> dict[str, Any]:
    c = f.mapping(value, field)
    link = _link(c, field)
    if c.get("orientation") is None:
        raise f.fail(f"{field}.orientation", "missing ([qw, qx, qy, qz])")
    quat = f.unit_quaternion(f.number_list(c["orientation"], f"{field}.orientation", length=4),
                             f"{field}.orientation")
    tol = c.get("tolerance")
    if tol is None:
        raise f.fail(f"{field}.tolerance", "missing ([rx, ry, rz] radians)")
    tols = [f.number(tol, f"{field}.tolerance")] * 3 if isinstance(tol, int | float) and not isinstance(tol, bool) \
        else f.number_list(tol, f"{field}.tolerance", length=3)
    for i, t in enumerate(tols):
        if not 0.0 < t <= MAX_TOLERANCE_RAD:
            raise f.fail(f"{field}.tolerance[{i}]", f"{t} outside (0, {MAX_TOLERANCE_RAD}]")
    return {"link": link, "orientation": list(quat), "tolerance": tols}


def _position(value: Any, field: str) -> dict[str, Any]:
    c = f.mapping(value, field)
    link = _link(c, field)
    if c.get("box") is None:
        raise f.fail(f"{field}.box", "missing ({'center': [x, y, z], 'size': [sx, sy, sz]})")
    box = f.mapping(c["box"], f"{field}.box")
    for key in ("center", "size"):
        if box.get(key) is None:
            raise f.fail(f"{field}.box.{key}", "missing")
    center = [f.coordinate(v, f"{field}.box.center[{i}]")
              for i, v in enumerate(f.number_list(box["center"], f"{field}.box.center", length=3))]
    size = f.number_list(box["size"], f"{field}.box.size", length=3)
    for i, s in enumerate(size):
        if not 0.0 < s <= MAX_DIMENSION_M:
            raise f.fail(f"{field}.box.size[{i}]", f"{s} outside (0, {MAX_DIMENSION_M}]")
    return {"link": link, "box": {"center": center, "size": size}}
