"""RobotSpec <-> the ``robot`` map of a trajectory file, and loading its kinematic model."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

from ..planning.api import RobotSpec


class RobotLoadError(ValueError):
    """The spec names no loadable robot; the message says why in one line."""


def spec_to_json(spec: RobotSpec) -> dict[str, Any]:
    """File paths made absolute, so the trajectory file still names the robot from another folder."""
    body = asdict(spec)
    for key in ("urdf", "srdf", "config"):
        if body[key]:
            body[key] = str(Path(os.path.expanduser(body[key])).resolve())
    body["package_dirs"] = [str(Path(os.path.expanduser(d)).resolve()) for d in spec.package_dirs]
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


def add_robot_arguments(parser: Any, *, what: str) -> None:
    """The robot-choosing flags, named as ``plansidecar serve`` names them."""
    parser.add_argument("--robot", default=None, metavar="NAME",
                        help=f"built-in robot {what} (default: $PLANSIDECAR_ROBOT, else panda)")
    parser.add_argument("--urdf", default=None, metavar="FILE", help="a custom robot's URDF instead of --robot")
    parser.add_argument("--srdf", default=None, metavar="FILE", help="its SRDF (groups, disabled collisions)")
    parser.add_argument("--package-dir", action="append", default=[], metavar="DIR",
                        help="folder that package:// mesh URIs resolve against (repeatable)")
    parser.add_argument("--robot-config", default=None, metavar="YAML",
                        help="a custom robot's YAML config (urdf, srdf, package_dirs, limits, aliases)")


def spec_from_args(args: Any, env: Mapping[str, str] | None = None) -> RobotSpec:
    env = os.environ if env is None else env
    name = args.robot or env.get("PLANSIDECAR_ROBOT") or "panda"
    return RobotSpec(name=name, urdf=args.urdf, srdf=args.srdf, package_dirs=tuple(args.package_dir),
                     config=args.robot_config)


def spec_label(spec: RobotSpec) -> str:
    """What a progress line calls the robot: the custom file when there is one, else the built-in."""
    return spec.config or spec.urdf or spec.name or "panda"
