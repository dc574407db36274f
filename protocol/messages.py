"""Requests and replies: the envelope fields and the typed ``plan`` / ``reset`` payloads.

A request is a msgpack map ``{"endpoint", "data", "api_token"?, "request_id"?}``. ``data``
for ``plan`` parses into :class:`PlanRequest`; unknown keys in it are ignored, as the
moveit_py sidecar did, so newer clients work against older servers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from . import fields as f
from .errors import ProtocolError
from .limits import MAX_PLANNING_TIME_S, MAX_STR_LEN
from .motion import parse_motion_fields
from .pickling import by_constructor
from .status import ErrorCode, PlanStatus, with_detail
from .world import WorldUpdate, parse_world_update

ENDPOINTS = ("plan", "ping", "reset")
PLANNER_IDS = ("RRTConnect", "RRT", "RRTstar", "PRM", "PRMstar", "LazyPRM", "BITstar", "KPIECE1",
               "BKPIECE1", "LBKPIECE1", "EST", "SBL", "AORRTC")

RequestId = int | str


@dataclass(frozen=True, slots=True)
class Request:
    endpoint: str
    data: Mapping[str, Any]
    api_token: str | None = None
    request_id: RequestId | None = None


def request_id_of(value: Any) -> RequestId | None:
    """The request id to echo, read leniently so even a refused request can be correlated."""
    if isinstance(value, dict):
        rid = value.get("request_id")
        if isinstance(rid, int) and not isinstance(rid, bool) and -(2**63) <= rid < 2**64:
            return rid
        if isinstance(rid, str) and len(rid) <= 128:
            return rid
    return None


def parse_request(value: Any) -> Request:
    """Check the envelope fields of a decoded request; ``data`` is parsed per endpoint later."""
    if not isinstance(value, dict):
        raise ProtocolError(ErrorCode.MALFORMED, f"request must be a map, got {type(value).__name__}")
    endpoint = value.get("endpoint")
    if endpoint is None:
        raise ProtocolError(ErrorCode.INVALID_REQUEST, "missing 'endpoint'")
    if not isinstance(endpoint, str):
        raise ProtocolError(ErrorCode.INVALID_REQUEST, f"endpoint: expected a string, got {type(endpoint).__name__}")
    if endpoint not in ENDPOINTS:
        shown = endpoint if len(endpoint) <= 32 else endpoint[:29] + "..."
        raise ProtocolError(ErrorCode.UNKNOWN_ENDPOINT, f"{shown!r}; expected one of {', '.join(ENDPOINTS)}")
    data = value.get("data")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ProtocolError(ErrorCode.INVALID_REQUEST, f"data: expected a map, got {type(data).__name__}")
    token = value.get("api_token")
    if token is not None and not isinstance(token, str):
        raise ProtocolError(ErrorCode.INVALID_REQUEST, "api_token: expected a string")
    rid = value.get("request_id")
    if rid is not None and request_id_of(value) is None:
        raise ProtocolError(ErrorCode.INVALID_REQUEST, "request_id: expected an int or a string of <= 128 chars")
    return Request(endpoint, data, token, rid)


@by_constructor
@dataclass(frozen=True, slots=True)
class PlanRequest:
    """A validated ``plan`` payload. Units: radians, metres, seconds."""

    joint_state: list[float] | None = None
    """Group joints (group order) or every actuated joint (model order); None: last known."""
    planning_group: str | None = None
    """None: the robot's default group."""
    target_pose: tuple[float, ...] | None = None
    """[x, y, z, qw, qx, qy, qz] in the base frame, quaternion normalized."""
    target_joints: dict[str, float] | None = None
    world_update: WorldUpdate | None = None
    scene: str = "default"
    pose_link: str | None = None
    position_tolerance: float = 1e-3  # metres
    orientation_tolerance: float = 1e-2  # radians
    planner_id: str = "RRTConnect"
    allowed_planning_time: float | None = None  # seconds; None: the server's default
    max_velocity_scaling_factor: float = 1.0
    max_acceleration_scaling_factor: float = 1.0
    sample_dt: float | None = None  # seconds between rows; None: the server's default
    seed: int | None = None
    """This plan's seed; None: the episode's next one (see ``reset``). With a seed, the same
    request plans the same trajectory whatever other agents planned in between."""
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Cartesian-path and path-constraint keys, validated by :mod:`.motion` (canonical form, keys sent)."""


def _scaling(data: Mapping[str, Any], key: str) -> float:
    value = f.optional_number(data, key, 1.0, low=0.0, high=1.0)
    return 1.0 if not value else value  # MoveIt: 0 means "use the default", i.e. 1


def parse_plan(data: Mapping[str, Any]) -> PlanRequest:
    """Validate ``plan`` data; raise ProtocolError(invalid_request | invalid_goal, field detail)."""
    target_joints = f.target_joints(data["target_joints"]) if data.get("target_joints") is not None else None
    target_pose = f.target_pose(data["target_pose"]) if data.get("target_pose") is not None else None
    group = data.get("planning_group")
    group = f.name(group, "planning_group", f.GROUP_PATTERN) if group not in (None, "") else None
    scene = data.get("scene")
    scene = f.name(scene, "scene", f.GROUP_PATTERN) if scene not in (None, "") else "default"
    pose_link = data.get("pose_link")
    pose_link = f.name(pose_link, "pose_link", f.OBJECT_ID_PATTERN) if pose_link not in (None, "") else None
    planner_id = data.get("planner_id")
    if planner_id in (None, ""):
        planner_id = "RRTConnect"
    else:
        planner_id = f.name(planner_id, "planner_id", f.GROUP_PATTERN)
        if planner_id not in PLANNER_IDS:
            raise f.fail("planner_id", f"{planner_id!r} is not one of {', '.join(PLANNER_IDS)}")
    world = parse_world_update(data["world_update"]) if data.get("world_update") is not None else None
    if target_joints is None and target_pose is None and not _has_other_goal(data):
        raise ProtocolError(PlanStatus.INVALID_GOAL, "no goal: send target_joints or target_pose")
    return PlanRequest(
        joint_state=f.joint_state(data.get("joint_state")),
        planning_group=group,
        target_pose=target_pose,
        target_joints=target_joints,
        world_update=world,
        scene=scene,
        pose_link=pose_link,
        position_tolerance=f.optional_number(data, "position_tolerance", 1e-3, low=1e-6, high=1.0),
        orientation_tolerance=f.optional_number(data, "orientation_tolerance", 1e-2, low=1e-6, high=3.1416),
        planner_id=planner_id,
        allowed_planning_time=f.optional_number(data, "allowed_planning_time", None, low=0.0,
                                                high=MAX_PLANNING_TIME_S, low_open=True),
        max_velocity_scaling_factor=_scaling(data, "max_velocity_scaling_factor"),
        max_acceleration_scaling_factor=_scaling(data, "max_acceleration_scaling_factor"),
        sample_dt=f.optional_number(data, "sample_dt", None, low=0.001, high=1.0),
        seed=_seed(data.get("seed")),
        extra=parse_motion_fields(data),
    )


EXTRA_PLAN_KEYS = ("path_type", "waypoints", "max_step", "jump_threshold", "allow_partial", "target_offset",
               "offset_frame", "path_constraints")


def _has_other_goal(data: Mapping[str, Any]) -> bool:
    return any(data.get(k) is not None for k in ("waypoints", "target_offset"))


def parse_seed(data: Mapping[str, Any]) -> int | None:
    """``reset`` data: ``{"options": {"seed": int}}`` (strands-robots) or ``{"seed": int}``."""
    options = data.get("options")
    if options is not None and not isinstance(options, dict):
        raise ProtocolError(ErrorCode.INVALID_REQUEST, "options: expected a map")
    return _seed((options or {}).get("seed", data.get("seed")))


def _seed(value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**32:
        raise ProtocolError(ErrorCode.INVALID_REQUEST, "seed: expected an int in [0, 2**32)")
    return value


def plan_failure(status: str, detail: str | None = None, **extra: Any) -> dict[str, Any]:
    """A plan outcome without a trajectory."""
    return {"success": False, "status": with_detail(status, detail), "trajectory": [], "joint_names": [], **extra}


def error_reply(code: str, detail: str | None = None) -> dict[str, Any]:
    """A reply that is not a plan outcome; the strands-robots client raises RuntimeError on it."""
    if detail and len(detail) > MAX_STR_LEN:
        detail = detail[: MAX_STR_LEN - 3] + "..."
    return {"error": with_detail(code, detail)}
