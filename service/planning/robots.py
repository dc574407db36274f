"""Built-in robots and custom robot configs: which files a :class:`RobotSpec` means.

Built-ins come from the installed ``example-robot-data`` package (data only). Each entry says
which URDF/SRDF to read and what the SRDF does not: group aliases agents already send, a
default group, a home state, and acceleration limits (URDFs carry none).

Acceleration defaults (rad/s^2), documented per robot:

- ``panda``: Franka's published limits 15, 7.5, 10, 12.5, 15, 20, 20 (halved, as MoveIt's
  panda config does: 7.5, 3.75, 5, 6.25, 7.5, 10, 10 -- reached with scaling 1.0).
- every other robot: twice the joint's velocity limit (full speed within 0.5 s).

A YAML config (``RobotSpec.config``) names the same things for a custom robot::

    name: my_arm                      # optional, default: the URDF's robot name
    urdf: my_arm.urdf                 # relative paths are relative to the YAML file
    srdf: my_arm.srdf                 # optional
    package_dirs: [meshes_root]       # optional, package:// URIs resolve against these
    default_group: arm                # optional
    group_aliases: {arm: [manipulator]}
    acceleration_limits: {joint1: 5.0, joint2: 5.0}   # rad/s^2; others: 2 x velocity limit
    home: {joint1: 0.0}               # optional, model joints not named keep the SRDF/mid value
"""

from __future__ import annotations

import os
import site
import sys
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from .api import RobotInfo, RobotSpec

DEFAULT_ACCELERATION_PER_VELOCITY = 2.0
"""Acceleration limit = this x velocity limit (1/s) where nothing else is known."""

DEFAULT_VELOCITY_RAD_S = 1.0
"""Velocity limit (rad/s or m/s) used for a joint whose URDF says 0 or nothing."""


@dataclass(frozen=True, slots=True)
class GroupDef:
    """A group the registry defines itself (the SRDF has none, or an unusable one)."""

    name: str
    joints: tuple[str, ...]
    tip_link: str | None = None


@dataclass(frozen=True, slots=True)
class Builtin:
    urdf: str
    """Relative to the example-robot-data ``robots`` folder."""
    srdf: str | None = None
    aliases: dict[str, tuple[str, ...]] = field(default_factory=dict)
    default_group: str | None = None
    groups: tuple[GroupDef, ...] = ()
    """Override the SRDF's groups entirely when given."""
    home: dict[str, float] = field(default_factory=dict)
    acceleration: dict[str, float] = field(default_factory=dict)


_UR_ALIASES = {"manipulator": ("arm", "ur_arm")}
_UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
              "wrist_3_joint")
_UR_HOME = dict(zip(_UR_JOINTS, (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0), strict=True))
_PANDA_ACCEL = {f"panda_joint{i + 1}": a for i, a in enumerate((7.5, 3.75, 5.0, 6.25, 7.5, 10.0, 10.0))}
_KINOVA_JOINTS = tuple(f"j2s6s200_joint_{i}" for i in range(1, 7))

BUILTINS: dict[str, Builtin] = {
    "panda": Builtin("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf",
                     aliases={"arm": ("panda_arm", "manipulator")}, default_group="arm",
                     acceleration=_PANDA_ACCEL),
    "ur3": Builtin("ur_description/urdf/ur3_robot.urdf", None, aliases=_UR_ALIASES,
                   default_group="manipulator", groups=(GroupDef("manipulator", _UR_JOINTS, "tool0"),),
                   home=_UR_HOME),
    "ur5": Builtin("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf", aliases=_UR_ALIASES,
                   default_group="manipulator", groups=(GroupDef("manipulator", _UR_JOINTS, "tool0"),),
                   home=_UR_HOME),
    "ur10": Builtin("ur_description/urdf/ur10_robot.urdf", None, aliases=_UR_ALIASES,
                    default_group="manipulator", groups=(GroupDef("manipulator", _UR_JOINTS, "tool0"),),
                    home=_UR_HOME),
    "xarm7": Builtin("xarm_description/urdf/xarm7.urdf", "xarm_description/srdf/xarm7.srdf",
                     aliases={"xarm7": ("arm", "manipulator")}, default_group="xarm7"),
    "so101": Builtin("so_arm_description/urdf/so101.urdf", None, aliases={"arm": ("manipulator",)},
                     default_group="arm",
                     groups=(GroupDef("arm", ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex",
                                              "wrist_roll"), "gripper_frame_link"),)),
    "z1": Builtin("z1_description/urdf/z1.urdf", "z1_description/srdf/z1.srdf",
                  aliases={"arm": ("manipulator", "end_effector")}, default_group="arm",
                  groups=(GroupDef("arm", tuple(f"joint{i}" for i in range(1, 7)), "gripperStator"),)),
    # The SRDF's "arm_up" lies outside the URDF's joint limits; this is Kinova's driver home.
    "kinova": Builtin("kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf",
                      aliases={"arm": ("manipulator", "end_effector")}, default_group="arm",
                      home=dict(zip(_KINOVA_JOINTS, (4.80, 2.92, 1.00, 4.19, 1.44, 1.31), strict=True)),
                      groups=(GroupDef("arm", _KINOVA_JOINTS, "j2s6s200_end_effector"),)),
}


@dataclass(frozen=True, slots=True)
class RobotFiles:
    """Everything needed to load one robot, resolved to absolute paths and plain values."""

    name: str
    urdf_path: str
    srdf_path: str | None
    package_dirs: tuple[str, ...]
    aliases: dict[str, tuple[str, ...]] = field(default_factory=dict)
    default_group: str | None = None
    groups: tuple[GroupDef, ...] = ()
    home: dict[str, float] = field(default_factory=dict)
    acceleration: dict[str, float] = field(default_factory=dict)


class RobotSpecError(ValueError):
    """The spec names no loadable robot (unknown built-in, missing file, bad YAML)."""


def builtin_robot_names() -> tuple[str, ...]:
    """Names accepted by ``--robot``; cheap (no model is loaded)."""
    return tuple(BUILTINS)


@cache
def cmeel_share() -> Path:
    """``<site-packages>/cmeel.prefix/share``, where example-robot-data installs its robots."""
    roots = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    for root in roots:
        share = Path(root) / "cmeel.prefix" / "share"
        if (share / "example-robot-data" / "robots").is_dir():
            return share
    raise RobotSpecError("example-robot-data is not installed (no cmeel.prefix/share/example-robot-data)")


def resolve(spec: RobotSpec) -> RobotFiles:
    """The files and registry facts a spec names; raises RobotSpecError with a readable reason."""
    if spec.config:
        files = _from_yaml(spec.config)
    elif spec.urdf:
        urdf = _existing(spec.urdf, "urdf")
        srdf = _existing(spec.srdf, "srdf") if spec.srdf else None
        dirs = tuple(str(Path(d).resolve()) for d in spec.package_dirs) or (str(Path(urdf).parent),)
        files = RobotFiles(Path(urdf).stem, urdf, srdf, dirs)
    else:
        name = spec.name or "panda"
        entry = BUILTINS.get(name)
        if entry is None:
            raise RobotSpecError(f"unknown robot {name!r}; built-ins: {', '.join(BUILTINS)}")
        share = cmeel_share()
        robots = share / "example-robot-data" / "robots"
        files = RobotFiles(name, str(robots / entry.urdf), str(robots / entry.srdf) if entry.srdf else None,
                           (str(share),), dict(entry.aliases), entry.default_group, entry.groups,
                           dict(entry.home), dict(entry.acceleration))
    if spec.default_group:
        files = RobotFiles(files.name, files.urdf_path, files.srdf_path, files.package_dirs, files.aliases,
                           spec.default_group, files.groups, files.home, files.acceleration)
    return files


def _existing(path: str, what: str, base: Path | None = None) -> str:
    p = Path(os.path.expanduser(path))
    if base is not None and not p.is_absolute():
        p = base / p
    if not p.is_file():
        raise RobotSpecError(f"{what} file {str(p)!r} does not exist")
    return str(p.resolve())


def _from_yaml(config: str) -> RobotFiles:
    import yaml  # only custom robots need it

    path = Path(_existing(config, "robot config"))
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise RobotSpecError(f"robot config {str(path)!r}: {e}") from None
    if not isinstance(data, dict) or "urdf" not in data:
        raise RobotSpecError(f"robot config {str(path)!r}: expected a map with at least 'urdf'")
    base = path.parent
    urdf = _existing(str(data["urdf"]), "urdf", base)
    srdf = _existing(str(data["srdf"]), "srdf", base) if data.get("srdf") else None
    dirs = tuple(str((base / os.path.expanduser(str(d))).resolve()) for d in data.get("package_dirs") or ())
    aliases = {str(g): tuple(str(a) for a in (v if isinstance(v, list) else [v]))
               for g, v in (data.get("group_aliases") or {}).items()}
    accel = {str(j): float(a) for j, a in (data.get("acceleration_limits") or {}).items()}
    home = {str(j): float(v) for j, v in (data.get("home") or {}).items()}
    for j, a in accel.items():
        if not a > 0:
            raise RobotSpecError(f"robot config {str(path)!r}: acceleration limit of {j!r} must be > 0")
    return RobotFiles(str(data.get("name") or Path(urdf).stem), urdf, srdf, dirs or (str(Path(urdf).parent),),
                      aliases, data.get("default_group"), (), home, accel)


def describe(spec: RobotSpec) -> RobotInfo:
    """Load the kinematic model (no meshes, no planner) and report the robot's groups and limits."""
    from .model import load_kinematics

    return load_kinematics(resolve(spec)).info
