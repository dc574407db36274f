"""RobotSpec <-> the ``robot`` map of a trajectory file, and loading its kinematic model."""

from __future__ import annotations

from dataclasses import asdict, fields
from typing import Any

from ..planning.api import RobotSpec


class RobotLoadError(ValueError):
    """The spec names no loadable robot; the message says why in one line."""


def spec_to_json(spec: RobotSpec) -> dict[str, Any]:
    body = asdict(spec)
    body["package_dirs"] = list(spec.package_dirs)
    return body


def spec_from_json(body: Any) -> RobotSpec:
    if not isinstance(body, dict):
        raise RobotLoadError("the trajectory file names no robot ('robot' map missing); pass --robot")
    known = {f.name for f in fields(RobotSpec)}
    values = {k: v for k, v in body.items() if k in known}
    values["package_dirs"] = tuple(values.get("package_dirs") or ())
    return RobotSpec(**values)


def load_kinematics(spec: RobotSpec) -> Any:
    """The planning core's kinematic model (Pinocchio model, groups, limits, home); no meshes."""
    from ..planning.model import load_kinematics as load
    from ..planning.robots import RobotSpecError, resolve

    try:
        return load(resolve(spec))
    except RobotSpecError as exc:
        raise RobotLoadError(str(exc)) from None
