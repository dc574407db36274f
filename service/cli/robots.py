"""``plansidecar robots [--robot NAME]``: the robots, their groups, joint names and limits."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict
from typing import Any

from . import CliError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from ..tools.robot_spec import add_robot_arguments

    p = subparsers.add_parser(
        "robots", help="list the built-in robots, their planning groups, joints and limits",
        description="Without a robot: every built-in robot with its groups and their joints. With --robot "
                    "(or --urdf / --robot-config): that robot in full, with each joint's limits and home value.")
    add_robot_arguments(p, what="to describe in full")
    p.add_argument("--json", action="store_true", help="print the robot description(s) as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..tools.extras import ExtraMissing, require_planning

    try:
        require_planning("describing robots", ("numpy", "pinocchio"))
    except ExtraMissing as exc:
        raise CliError(str(exc)) from None
    from ..planning import RobotSpec, RobotSpecError, builtin_robot_names, describe
    from ..tools.robot_spec import spec_from_args

    one = bool(args.robot or args.urdf or args.robot_config)
    specs = [spec_from_args(args, env={})] if one else [RobotSpec(name=n) for n in builtin_robot_names()]
    infos = []
    for spec in specs:
        try:
            infos.append(describe(spec))
        except RobotSpecError as exc:
            raise CliError(str(exc)) from None
    if args.json:
        print(json.dumps([asdict(info) for info in infos] if not one else asdict(infos[0]), indent=1))
        return 0
    for k, info in enumerate(infos):
        if k:
            print()
        print(_summary(info) if not one else _details(info))
    return 0


def _groups(info: Any) -> list[str]:
    lines = []
    for g in info.groups:
        default = " (default)" if g.name == info.default_group else ""
        aliases = f", aliases {', '.join(g.aliases)}" if g.aliases else ""
        n = len(g.joint_names)
        lines.append(f"  group {g.name}{default}: {n} joint{'s' if n != 1 else ''}, tip {g.tip_link}{aliases}")
        lines.append(f"    {' '.join(g.joint_names)}")
    return lines


def _summary(info: Any) -> str:
    head = f"{info.name}: {len(info.joint_names)} joints, base {info.base_link}"
    return "\n".join([head, *_groups(info)])


def _details(info: Any) -> str:
    lines = [_summary(info), "  joints (model order; rad, rad/s, rad/s^2 — m for prismatic joints):"]
    width = max(len(n) for n in info.joint_names)
    lines.append(f"    {'name':<{width}}  {'lower':>8} {'upper':>8}  {'velocity':>8}  {'accel':>8}  {'home':>8}")
    for i, name in enumerate(info.joint_names):
        lo, hi = info.position_limits[i] if info.position_limits else (math.nan, math.nan)
        vel = info.velocity_limits[i] if info.velocity_limits else math.nan
        acc = info.acceleration_limits[i] if info.acceleration_limits else math.nan
        lines.append(f"    {name:<{width}}  {lo:8.4f} {hi:8.4f}  {vel:8.3f}  {acc:8.3f}  {info.home[i]:8.4f}")
    return "\n".join(lines)
