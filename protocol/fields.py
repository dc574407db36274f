"""Field validators shared by the server (before planning) and the client (before sending).

Each takes the raw value and the field's name, and returns the value in its canonical form or
raises :class:`ProtocolError` with a message that names the field. They never import numpy.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from .errors import ProtocolError
from .limits import MAX_DIMENSION_M, MAX_JOINTS
from .status import PlanStatus

NAME_PATTERN = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*\Z")
"""Joint names, target_joints keys, action keys (the strands-robots allowlist)."""

GROUP_PATTERN = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,63}\Z")
"""Planning group and scene names."""

OBJECT_ID_PATTERN = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_./:-]{0,127}\Z")
"""Collision object ids: MoveIt scenes use ids like ``Can1`` or ``table/top``."""

_INVALID = PlanStatus.INVALID_REQUEST


def fail(field: str, problem: str, code: str = _INVALID) -> ProtocolError:
    return ProtocolError(code, f"{field}: {problem}")


def number(value: Any, field: str, *, code: str = _INVALID) -> float:
    """A finite int or float (bool refused: True is not a joint angle)."""
    kind = type(value)
    if kind is not float and kind is not int and (isinstance(value, bool) or not isinstance(value, int | float)):
        raise fail(field, f"expected a number, got {type(value).__name__}", code)
    try:
        result = float(value)
    except OverflowError:  # an int past float's range (msgpack cannot carry one; a caller can)
        raise fail(field, "must be finite", code) from None
    if not math.isfinite(result):
        raise fail(field, "must be finite", code)
    return result


def optional_number(
    data: Mapping[str, Any], field: str, default: float | None, *, low: float, high: float,
    low_open: bool = False,
) -> float | None:
    """``data[field]`` as a number in [low, high] (or (low, high] if low_open), else default."""
    value = data.get(field)
    if value is None:
        return default
    result = number(value, field)
    if result < low or result > high or (low_open and result == low):
        bracket = "(" if low_open else "["
        raise fail(field, f"{result} outside {bracket}{low}, {high}]")
    return result


def number_list(value: Any, field: str, *, length: int | None = None, max_len: int = MAX_JOINTS,
                code: str = _INVALID) -> list[float]:
    if not isinstance(value, list | tuple):
        raise fail(field, f"expected a list of numbers, got {type(value).__name__}", code)
    if length is not None and len(value) != length:
        raise fail(field, f"expected {length} numbers, got {len(value)}", code)
    if len(value) > max_len:
        raise fail(field, f"more than {max_len} values", code)
    out = []
    for i, v in enumerate(value):
        if type(v) is float and v - v == 0.0:  # finite (inf - inf and nan are nan): most values
            out.append(v)
        else:  # names the element only when it is refused or needs converting
            out.append(number(v, f"{field}[{i}]", code=code))
    return out


def name(value: Any, field: str, pattern: re.Pattern[str] = NAME_PATTERN, *, code: str = _INVALID) -> str:
    if not isinstance(value, str):
        raise fail(field, f"expected a string, got {type(value).__name__}", code)
    if not pattern.match(value):
        shown = value if len(value) <= 64 else value[:61] + "..."
        raise fail(field, f"{shown!r} does not match {pattern.pattern}", code)
    return value


def boolean(data: Mapping[str, Any], field: str, default: bool) -> bool:
    value = data.get(field)
    if value is None:
        return default
    if not isinstance(value, bool):
        raise fail(field, f"expected true or false, got {type(value).__name__}")
    return value


def mapping(value: Any, field: str) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise fail(field, f"expected a map, got {type(value).__name__}")
    return value


def coordinate(value: Any, field: str, *, limit: float = MAX_DIMENSION_M) -> float:
    result = number(value, field)
    if abs(result) > limit:
        raise fail(field, f"|{result}| exceeds {limit} m")
    return result


def unit_quaternion(values: list[float], field: str) -> tuple[float, float, float, float]:
    """Normalize a quaternion given in the caller's order; the zero quaternion is refused."""
    norm = math.sqrt(sum(v * v for v in values))
    if norm < 1e-9:
        raise fail(field, "zero quaternion has no orientation")
    a, b, c, d = (v / norm for v in values)
    return (a, b, c, d)


def target_pose(value: Any, field: str = "target_pose") -> tuple[float, ...]:
    """``[x, y, z, qw, qx, qy, qz]``: 7 finite numbers, quaternion normalized."""
    values = number_list(value, field, length=7)
    for i in range(3):
        coordinate(values[i], f"{field}[{i}]")
    return (*values[:3], *unit_quaternion(values[3:], field))


def target_joints(value: Any, field: str = "target_joints") -> dict[str, float]:
    if not isinstance(value, dict):
        raise fail(field, f"expected a map of joint name to value, got {type(value).__name__}")
    if not value:
        raise fail(field, "names no joint")
    if len(value) > MAX_JOINTS:
        raise fail(field, f"more than {MAX_JOINTS} joints")
    return {name(k, f"{field} key"): number(v, f"{field}[{k}]") for k, v in value.items()}


def joint_state(value: Any, field: str = "joint_state") -> list[float] | None:
    if value is None:
        return None
    if not isinstance(value, list | tuple):
        raise fail(field, f"expected a list of numbers or null, got {type(value).__name__}")
    if not value:
        raise fail(field, "is empty; send null to use the server's last known state")
    return number_list(value, field)
