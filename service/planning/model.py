"""The robot's kinematic model: Pinocchio model, planning groups, limits, home state.

Every actuated joint of the arms we plan for has one position variable, so "model order"
is Pinocchio's joint order and a full state is ``model.q`` itself. URDF ``continuous`` joints
are loaded as revolute joints with limits (their own, else +-2 pi): planning in a bounded
interval loses the wrap-around but never produces a motion the joint cannot make.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .api import GroupInfo, RobotInfo
from .robots import (
    DEFAULT_ACCELERATION_PER_VELOCITY,
    DEFAULT_VELOCITY_RAD_S,
    GroupDef,
    RobotFiles,
    RobotSpecError,
)
from .srdf import Srdf, SrdfGroup, parse_srdf

GENERIC_ALIASES = ("arm", "manipulator")
"""Added to the default group's aliases unless another group already has the name."""

HOME_STATE_NAMES = ("ready", "home", "default")
"""SRDF group states taken as the home state, in this order; else the first one, else mid-range."""


@dataclass(slots=True)
class Group:
    """One planning group, with everything indexed for numpy work."""

    info: GroupInfo
    q_index: np.ndarray
    """Positions of the group's joints in the full model state (model order), int array."""
    tip_frame: int
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def dof(self) -> int:
        return len(self.q_index)


@dataclass(slots=True)
class Kinematics:
    files: RobotFiles
    urdf_text: str
    """The URDF as loaded (continuous joints rewritten)."""
    srdf_text: str
    srdf: Srdf
    model: pin.Model
    info: RobotInfo
    groups: dict[str, Group]
    """By name and by every alias."""
    home: np.ndarray

    def group(self, name: str | None) -> Group | None:
        return self.groups.get(name or self.info.default_group)


def _bounded_urdf(text: str) -> str:
    """The URDF with continuous joints made revolute, so every joint has one bounded variable."""
    root = ET.fromstring(text)
    changed = False
    for joint in root.iter("joint"):
        if joint.get("type") != "continuous":
            continue
        changed = True
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0", "velocity": str(DEFAULT_VELOCITY_RAD_S)})
        lo, hi = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
        if not hi > lo:
            limit.set("lower", str(-2 * math.pi))
            limit.set("upper", str(2 * math.pi))
    return ET.tostring(root, encoding="unicode") if changed else text


def load_kinematics(files: RobotFiles) -> Kinematics:
    try:
        urdf_text = _bounded_urdf(Path(files.urdf_path).read_text())
        srdf_text = Path(files.srdf_path).read_text() if files.srdf_path else ""
    except (OSError, ET.ParseError) as e:
        raise RobotSpecError(f"cannot read robot files: {e}") from None
    try:
        model = pin.buildModelFromXML(urdf_text)
    except (RuntimeError, ValueError) as e:
        raise RobotSpecError(f"pinocchio cannot load {files.urdf_path!r}: {e}") from None
    srdf = parse_srdf(srdf_text)
    joint_names = tuple(model.names[1:])
    for j in range(1, model.njoints):
        if model.joints[j].nq != 1 or model.joints[j].nv != 1:
            raise RobotSpecError(f"joint {model.names[j]!r} has {model.joints[j].nq} position variables; "
                                 "only 1-dof joints are supported")
    if model.nq == 0:
        raise RobotSpecError(f"{files.urdf_path!r} has no actuated joint")

    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    bad = ~(np.isfinite(lower) & np.isfinite(upper) & (upper >= lower))
    lower[bad], upper[bad] = -math.pi, math.pi
    velocity = np.array(model.velocityLimit, dtype=float)
    velocity[~(velocity > 0) | ~np.isfinite(velocity)] = DEFAULT_VELOCITY_RAD_S
    accel = velocity * DEFAULT_ACCELERATION_PER_VELOCITY
    for name, a in files.acceleration.items():
        if name in joint_names:
            accel[joint_names.index(name)] = a

    home = _home(srdf, files, joint_names, lower, upper)
    group_defs = files.groups or _srdf_groups(srdf, model) or (_chain_group(model),)
    link_names = _link_names(model)
    groups: dict[str, Group] = {}
    infos: list[GroupInfo] = []
    for gdef in group_defs:
        idx = np.array([model.joints[model.getJointId(j)].idx_q for j in gdef.joints], dtype=np.int64)
        tip = gdef.tip_link or _tip_link(model, srdf, gdef)
        if not model.existFrame(tip):
            raise RobotSpecError(f"group {gdef.name!r}: tip link {tip!r} is not a frame of the model")
        aliases = tuple(a for a in files.aliases.get(gdef.name, ()) if a != gdef.name)
        info = GroupInfo(gdef.name, gdef.joints, tip, aliases)
        group = Group(info, idx, body_frame_id(model, tip), lower[idx], upper[idx], velocity[idx], accel[idx])
        infos.append(info)
        for key in (gdef.name, *aliases):
            groups.setdefault(key, group)
    if files.default_group and files.default_group not in groups:
        raise RobotSpecError(f"default group {files.default_group!r} is not a group of the robot "
                             f"({', '.join(g.name for g in infos)})")
    default = groups[files.default_group].info.name if files.default_group else \
        max(infos, key=lambda g: len(g.joint_names)).name
    # The names agents send most ("arm", "manipulator") reach the default group when free.
    extra = tuple(a for a in GENERIC_ALIASES if a not in groups)
    if extra:
        old = groups[default]
        old.info = GroupInfo(old.info.name, old.info.joint_names, old.info.tip_link, old.info.aliases + extra)
        infos = [old.info if g.name == default else g for g in infos]
        for a in extra:
            groups[a] = old
    base = model.frames[1].name if model.nframes > 1 else "universe"
    info = RobotInfo(
        name=files.name, base_link=base, joint_names=joint_names, link_names=link_names, groups=tuple(infos),
        default_group=default, home=tuple(float(x) for x in home),
        position_limits=tuple((float(a), float(b)) for a, b in zip(lower, upper, strict=True)),
        velocity_limits=tuple(float(v) for v in velocity), acceleration_limits=tuple(float(a) for a in accel))
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    return Kinematics(files, urdf_text, srdf_text, srdf, model, info, groups, home)


def body_frame_id(model: pin.Model, name: str) -> int:
    """The frame of link ``name`` (a link and its parent fixed joint may share a name)."""
    if model.existFrame(name, pin.FrameType.BODY):
        return model.getFrameId(name, pin.FrameType.BODY)
    return model.getFrameId(name)


def _link_names(model: pin.Model) -> tuple[str, ...]:
    names = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    return tuple(dict.fromkeys(names))


def _home(srdf: Srdf, files: RobotFiles, joint_names: tuple[str, ...], lower: np.ndarray,
          upper: np.ndarray) -> np.ndarray:
    home = np.clip(np.zeros(len(joint_names)), lower, upper)
    mid = (lower + upper) / 2
    home = np.where((lower <= 0) & (upper >= 0), home, mid)
    named = {s.name: s for s in srdf.states}
    state = next((named[n] for n in HOME_STATE_NAMES if n in named), srdf.states[0] if srdf.states else None)
    values = dict(state.values) if state else {}
    values.update(files.home)
    for name, v in values.items():
        if name in joint_names:
            i = joint_names.index(name)
            home[i] = min(max(v, lower[i]), upper[i])
    return home


def _actuated(model: pin.Model, joint: str) -> bool:
    return model.existJointName(joint) and model.getJointId(joint) < model.njoints


def _chain_joints(model: pin.Model, base_link: str, tip_link: str) -> list[str]:
    """Actuated joints between two links (the tip's ancestors that are not the base's)."""
    if not (model.existFrame(tip_link) and model.existFrame(base_link)):
        return []
    tip_joint = model.frames[body_frame_id(model, tip_link)].parentJoint
    base_joint = model.frames[body_frame_id(model, base_link)].parentJoint
    base_ancestors = set(model.supports[base_joint])
    return [model.names[j] for j in model.supports[tip_joint] if j != 0 and j not in base_ancestors]


def _resolve_group(srdf: Srdf, g: SrdfGroup, model: pin.Model, seen: frozenset[str] = frozenset()) -> list[str]:
    joints: list[str] = [j for j in g.joints if _actuated(model, j)]
    for base, tip in g.chains:
        joints += _chain_joints(model, base, tip)
    for link in g.links:
        if model.existFrame(link):
            frame = model.frames[body_frame_id(model, link)]
            parent = frame.parentJoint
            # A link's parent joint belongs to the group only if the link is that joint's child body.
            if parent != 0 and frame.parentFrame == model.getFrameId(model.names[parent]):
                joints.append(model.names[parent])
    for sub in g.subgroups:
        sg = srdf.group(sub)
        if sg is not None and sub not in seen:
            joints += _resolve_group(srdf, sg, model, seen | {g.name})
    unique = set(joints)
    return [n for n in model.names[1:] if n in unique]


def _srdf_groups(srdf: Srdf, model: pin.Model) -> tuple[GroupDef, ...]:
    out = []
    for g in srdf.groups:
        joints = _resolve_group(srdf, g, model)
        if joints:
            tip = g.chains[-1][1] if g.chains else None
            out.append(GroupDef(g.name, tuple(joints), tip))
    return tuple(out)


def _chain_group(model: pin.Model) -> GroupDef:
    """One arm group: the longest root-to-leaf chain of actuated joints."""
    best: list[int] = []
    for j in range(1, model.njoints):
        chain = [k for k in model.supports[j] if k != 0]
        if len(chain) > len(best):
            best = chain
    return GroupDef("arm", tuple(model.names[j] for j in best), None)


def _tip_link(model: pin.Model, srdf: Srdf, gdef: GroupDef) -> str:
    """SRDF end effector parent link, else the last joint's child body followed through fixed joints."""
    last = model.getJointId(gdef.joints[-1])
    for link, group in srdf.end_effectors:
        if group in (gdef.name, None) and model.existFrame(link):
            if last in model.supports[model.frames[body_frame_id(model, link)].parentJoint]:
                return link
    body = next(i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY and f.parentJoint == last
                and f.parentFrame == model.getFrameId(model.names[last]))
    while True:
        children = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.FIXED_JOINT
                    and f.parentFrame == body]
        bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY and f.parentFrame in children]
        if len(bodies) == 1:
            body = bodies[0]
            continue
        named = [b for b in bodies if model.frames[b].name in ("tool0", "tcp", "ee_link")]
        if named:
            body = named[0]
        return model.frames[body].name
