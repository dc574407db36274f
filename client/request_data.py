"""Building request ``data`` maps, validated by protocol/ exactly as the server will validate them.

The async client, the sync client and the policy all build their requests here, so a request
refused on one path is refused on every path, before any byte is sent.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from typing import Any

from plansidecar.protocol import PlanRequest, ProtocolError, parse_plan, parse_seed
from plansidecar.protocol.limits import MAX_NESTING

# protocol/ keeps the Cartesian-path keys it passes through in a private tuple; reading it here
# keeps the two lists from drifting apart.
from plansidecar.protocol.messages import EXTRA_PLAN_KEYS as CARTESIAN_KEYS

from .errors import InvalidRequestError

logger = logging.getLogger("plansidecar.client")

GOAL_KEYS = ("joint_state", "planning_group", "target_pose", "target_joints", "world_update")
PLAN_OPTIONS: tuple[str, ...] = tuple(
    f.name for f in dataclasses.fields(PlanRequest) if f.name not in (*GOAL_KEYS, "extra")
) + tuple(CARTESIAN_KEYS)
"""Planner options forwarded to the server: allowed_planning_time (s), planner_id,
max_velocity_scaling_factor, max_acceleration_scaling_factor, sample_dt (s), seed, scene, pose_link,
position_tolerance (m), orientation_tolerance (rad), and the Cartesian-path keys."""


_PLAIN_SCALARS = frozenset({str, bytes, bool, int, float, type(None)})


def plain(value: Any, _depth: int = 0) -> Any:
    """``value`` as msgpack-ready builtins: tuples to lists, numpy arrays and scalars via tolist().

    Duck-typed, so numpy is never imported here.
    """
    if _depth > MAX_NESTING:
        raise InvalidRequestError("invalid_request", f"nesting deeper than {MAX_NESTING}")
    kind = type(value)
    if kind in _PLAIN_SCALARS:  # exact types first: a world is hundreds of floats
        return value
    if kind is dict:
        return {k: plain(v, _depth + 1) for k, v in value.items()}
    if kind is list:
        return [plain(v, _depth + 1) for v in value]
    if isinstance(value, str | bytes | bool | int | float) or value is None:
        return value
    if isinstance(value, Mapping):
        return {k: plain(v, _depth + 1) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v, _depth + 1) for v in value]
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return plain(tolist(), _depth + 1)
    return value  # left for validation to name


def refused(exc: ProtocolError) -> InvalidRequestError:
    return InvalidRequestError(exc.code, exc.detail)


def plan_data(
    joint_state: Any,
    planning_group: str | None,
    target_pose: Any = None,
    target_joints: Any = None,
    world_update: Any = None,
    options: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``data`` map of a ``plan`` request; InvalidRequestError when protocol/ refuses it.

    Options outside :data:`PLAN_OPTIONS` are dropped (logged at debug), as the server drops
    unknown keys, so callers can pass one set of keywords to several planners.
    """
    data: dict[str, Any] = {"joint_state": plain(joint_state)}
    if planning_group is not None:
        data["planning_group"] = planning_group
    for key, value in (("target_pose", target_pose), ("target_joints", target_joints),
                       ("world_update", world_update)):
        if value is not None:
            data[key] = plain(value)
    options = options or {}
    for key in PLAN_OPTIONS:
        if options.get(key) is not None:
            data[key] = plain(options[key])
    unknown = sorted(k for k in options if k not in PLAN_OPTIONS)
    if unknown:
        logger.debug("plan: ignoring options the protocol does not define: %s", unknown)
    try:
        parse_plan(data)
    except ProtocolError as exc:
        raise refused(exc) from None
    return data


def reset_data(seed: Any) -> dict[str, Any]:
    """``{"options": {"seed": seed}}`` (the strands-robots shape), or ``{}`` for no seed."""
    data: dict[str, Any] = {} if seed is None else {"options": {"seed": plain(seed)}}
    try:
        parse_seed(data)
    except ProtocolError as exc:
        raise refused(exc) from None
    return data
