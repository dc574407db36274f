"""Turning ``plansidecar plan`` arguments into a ``plan`` request's data map.

Goals and states come as JSON (or comma-separated numbers), worlds as YAML or JSON files;
each parser names the flag it read in its error, and the whole map is then validated by
protocol/ exactly as the server validates it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from plansidecar.protocol import ProtocolError, parse_plan, parse_world_update

WORLD_KEYS = frozenset({"is_diff", "collision_objects", "attached_collision_objects", "allowed_collisions", "octomap"})


class PlanInputError(ValueError):
    """An argument that does not say what ``plan`` needs; the message names the flag."""


def _json_or_file(text: str, flag: str) -> Any:
    """``@path`` reads the JSON from a file; anything else is JSON itself."""
    if text.startswith("@"):
        path = Path(text[1:])
        try:
            text = path.read_text()
        except OSError as exc:
            raise PlanInputError(f"{flag}: cannot read {path} ({exc.strerror or exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanInputError(f"{flag}: not JSON ({exc.msg} at char {exc.pos})") from None


def target_joints(text: str) -> dict[str, Any]:
    value = _json_or_file(text, "--target-joints")
    if not isinstance(value, dict):
        raise PlanInputError('--target-joints: expected a JSON object such as \'{"panda_joint1": 0.5}\'')
    return value


def numbers(text: str, flag: str, length: int | None = None) -> list[float]:
    """``[1, 2, 3]`` (JSON) or ``1,2,3``."""
    stripped = text.strip()
    if stripped.startswith("[") or stripped.startswith("@"):
        value = _json_or_file(stripped, flag)
        if not isinstance(value, list):
            raise PlanInputError(f"{flag}: expected a list of numbers")
    else:
        try:
            value = [float(v) for v in stripped.split(",") if v.strip()]
        except ValueError:
            raise PlanInputError(f"{flag}: expected comma-separated numbers, got {text!r}") from None
    if length is not None and len(value) != length:
        raise PlanInputError(f"{flag}: expected {length} numbers, got {len(value)}")
    return value


def target_pose(text: str) -> list[float]:
    return numbers(text, "--target-pose (x,y,z,qw,qx,qy,qz)", 7)


def world_file(path: Path) -> dict[str, Any]:
    """A world_update map from YAML or JSON; a ``world_update`` or ``world`` key around it is unwrapped."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise PlanInputError(f"--world: cannot read {path} ({exc.strerror or exc})") from None
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise PlanInputError(f"--world: {path} is not YAML ({str(exc).splitlines()[0]})") from None
    else:
        try:
            value = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PlanInputError(f"--world: {path} is not JSON ({exc.msg} at line {exc.lineno})") from None
    if isinstance(value, dict):
        for key in ("world_update", "world"):
            if isinstance(value.get(key), dict):
                value = value[key]
                break
    if not isinstance(value, dict) or not WORLD_KEYS & value.keys():
        raise PlanInputError(f"--world: {path} holds no world_update (a map with any of "
                             f"{', '.join(sorted(WORLD_KEYS))})")
    try:
        parse_world_update(value)
    except ProtocolError as exc:
        raise PlanInputError(f"--world: {path}: {exc.detail}") from None
    return value


def check(data: dict[str, Any]) -> None:
    """Validate as the server will; the error reads like the server's status."""
    try:
        parse_plan(data)
    except ProtocolError as exc:
        raise PlanInputError(exc.wire) from None
