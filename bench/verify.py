"""The referee: an independent dense check of a joint trajectory against meshes and limits.

Nothing here comes from ``plansidecar.service``: the robot is loaded straight from the URDF's
collision meshes with Pinocchio + coal, the world is built from the problem's own MoveIt-style
description, and every judgement is made here. A trajectory passes when

* every state on the polyline through its rows, sampled with at most ``max_step_rad`` of any
  joint between checked states (every row included), is free of robot-world and robot-robot
  contact (self pairs minus the SRDF's ``disable_collisions`` and adjacent links);
* every row is within the position limits;
* finite-difference velocities between rows stay within the velocity limits (+ tolerance);
* second divided differences stay within the acceleration limits (+ tolerance), when limits
  are given (the URDF has none; the harness passes the values the server uses);
* the first row is the start and the last row the goal (within ``endpoint_tol_rad``).

"Collision-free" here is discrete at ``max_step_rad`` along the linear interpolation of the rows;
contact means coal distance <= 0 on the exact collision meshes (no padding, no hulls).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from .problems import ARM_JOINTS, DATA_DIR

PANDA_DIR = DATA_DIR / "mbm_panda"
PANDA_URDF = PANDA_DIR / "panda.urdf"
PANDA_SRDF = PANDA_DIR / "panda.srdf"


@dataclass(frozen=True, slots=True)
class CheckOptions:
    max_step_rad: float = 0.01
    """Largest change of any joint between two checked states on the polyline (radians)."""
    position_tol_rad: float = 1e-6
    """Slack on the position limits (radians): rounding, not motion."""
    velocity_tol: float = 1e-3
    """Relative slack on velocity limits (0.001 = 0.1 %)."""
    acceleration_tol: float = 0.02
    """Relative slack on acceleration limits (0.02 = 2 %): second differences of sampled rows."""
    endpoint_tol_rad: float = 1e-6
    """How far the first/last row may be from start/goal on any joint (radians)."""


DEFAULT_OPTIONS = CheckOptions()


@dataclass(slots=True)
class Violation:
    kind: str
    """collision | position_limit | velocity_limit | acceleration_limit | start_mismatch |
    goal_mismatch | bad_times | bad_shape."""
    detail: str
    row: int | None = None
    """Row index (for collisions: the row the segment starts at)."""
    fraction: float | None = None
    """Where on the segment row -> row+1 the colliding state lies (0..1)."""
    pair: tuple[str, str] | None = None
    joint: str | None = None
    value: float | None = None
    limit: float | None = None


@dataclass(slots=True)
class Verdict:
    ok: bool
    collision_free: bool
    within_limits: bool
    endpoints_ok: bool
    states_checked: int
    violations: list[Violation] = field(default_factory=list)
    acceleration_checked: bool = False

    def to_dict(self, max_violations: int = 5) -> dict[str, Any]:
        data = asdict(self)
        data["violation_count"] = len(self.violations)
        data["violations"] = data["violations"][:max_violations]
        return data


def _pose_to_se3(pose: Mapping[str, Any] | None) -> pin.SE3:
    if not pose:
        return pin.SE3.Identity()
    position = pose.get("position", [0.0, 0.0, 0.0])
    orientation = pose.get("orientation", [0.0, 0.0, 0.0, 1.0])
    if isinstance(position, Mapping):
        position = [position["x"], position["y"], position["z"]]
    if isinstance(orientation, Mapping):
        orientation = [orientation["x"], orientation["y"], orientation["z"], orientation["w"]]
    x, y, z, w = (float(v) for v in orientation)
    quat = pin.Quaternion(w, x, y, z)  # Eigen order is (w, x, y, z); MoveIt sends x, y, z, w
    quat.normalize()
    return pin.SE3(quat.matrix(), np.asarray(position, dtype=float))


def _primitive_shape(primitive: Mapping[str, Any]) -> coal.CollisionGeometry:
    kind = str(primitive["type"]).lower()
    dims = [float(d) for d in primitive["dimensions"]]
    if kind == "box":
        return coal.Box(dims[0], dims[1], dims[2])  # full side lengths, as MoveIt
    if kind == "cylinder":
        return coal.Cylinder(dims[1], dims[0])  # MoveIt [height, radius]; coal (radius, length)
    if kind == "sphere":
        return coal.Sphere(dims[0])
    if kind == "cone":
        return coal.Cone(dims[1], dims[0])
    if kind == "capsule":
        return coal.Capsule(dims[1], dims[0])
    raise ValueError(f"unsupported primitive type {kind!r}")


def world_shapes(world: Mapping[str, Any]) -> list[tuple[str, coal.CollisionGeometry, pin.SE3]]:
    """(name, shape, pose in the base frame) for every primitive of a MoveIt-style world."""
    shapes = []
    for obj in world.get("collision_objects", []):
        object_pose = _pose_to_se3(obj.get("pose"))
        primitives = obj.get("primitives", [])
        poses = obj.get("primitive_poses") or [None] * len(primitives)
        for i, (primitive, pose) in enumerate(zip(primitives, poses, strict=True)):
            shapes.append((f"{obj['id']}#{i}", _primitive_shape(primitive), object_pose * _pose_to_se3(pose)))
    return shapes


def _adjacent_links(urdf: Path) -> set[frozenset[str]]:
    root = ET.parse(urdf).getroot()
    pairs = set()
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            pairs.add(frozenset((parent.get("link"), child.get("link"))))
    return pairs


def _disabled_links(srdf: Path) -> set[frozenset[str]]:
    root = ET.parse(srdf).getroot()
    return {frozenset((d.get("link1"), d.get("link2"))) for d in root.iter("disable_collisions")}


class RobotChecker:
    """The robot's collision meshes and limits, loaded once; one :meth:`scene` per world."""

    def __init__(self, urdf: Path = PANDA_URDF, srdf: Path = PANDA_SRDF,
                 package_dirs: Sequence[Path] = (PANDA_DIR,), joint_names: Sequence[str] = ARM_JOINTS) -> None:
        self.model = pin.buildModelFromUrdf(str(urdf))
        self.robot_geom = pin.buildGeomFromUrdf(self.model, str(urdf), pin.GeometryType.COLLISION,
                                                package_dirs=[str(p) for p in package_dirs])
        self.joint_names = tuple(joint_names)
        self.q_index = np.array([self.model.idx_qs[self.model.getJointId(n)] for n in self.joint_names])
        if self.model.nq != len(self.joint_names):
            raise ValueError(f"model has {self.model.nq} coordinates, trajectory columns are {self.joint_names}")
        ids = [self.model.getJointId(n) for n in self.joint_names]
        self.lower = self.model.lowerPositionLimit[self.q_index].copy()
        self.upper = self.model.upperPositionLimit[self.q_index].copy()
        self.velocity = np.array([self.model.velocityLimit[self.model.idx_vs[j]] for j in ids])
        skip = _adjacent_links(urdf) | _disabled_links(srdf)
        link_of = [self.model.frames[g.parentFrame].name for g in self.robot_geom.geometryObjects]
        self.link_of_geom = link_of
        self.self_pairs = [
            (a, b)
            for a in range(len(link_of)) for b in range(a + 1, len(link_of))
            if frozenset((link_of[a], link_of[b])) not in skip
            and self.robot_geom.geometryObjects[a].parentJoint != self.robot_geom.geometryObjects[b].parentJoint
        ]

    def scene(self, world: Mapping[str, Any]) -> SceneChecker:
        return SceneChecker(self, world_shapes(world))


class SceneChecker:
    """Collision queries of one robot in one fixed world."""

    def __init__(self, robot: RobotChecker, obstacles: list[tuple[str, coal.CollisionGeometry, pin.SE3]]) -> None:
        self.robot = robot
        geom = robot.robot_geom.copy()
        n_robot = geom.ngeoms
        for name, shape, pose in obstacles:
            geom.addGeometryObject(pin.GeometryObject(name, 0, 0, pose, shape))
        for a, b in robot.self_pairs:
            geom.addCollisionPair(pin.CollisionPair(a, b))
        # The base link is fixed, but MoveIt checks it against the world too, so do we.
        for robot_index in range(n_robot):
            for obstacle_index in range(n_robot, geom.ngeoms):
                geom.addCollisionPair(pin.CollisionPair(robot_index, obstacle_index))
        self.geom = geom
        self.data = robot.model.createData()
        self.geom_data = pin.GeometryData(geom)
        for request in self.geom_data.collisionRequests:
            request.security_margin = 0.0
        self._q = pin.neutral(robot.model)

    def _full_q(self, q: np.ndarray) -> np.ndarray:
        self._q[self.robot.q_index] = q
        return self._q

    def in_collision(self, q: np.ndarray) -> bool:
        return bool(pin.computeCollisions(self.robot.model, self.data, self.geom, self.geom_data,
                                          self._full_q(q), True))

    def colliding_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        pin.computeCollisions(self.robot.model, self.data, self.geom, self.geom_data, self._full_q(q), False)
        names = []
        for k, pair in enumerate(self.geom.collisionPairs):
            if self.geom_data.collisionResults[k].isCollision():
                names.append((self.geom.geometryObjects[pair.first].name,
                              self.geom.geometryObjects[pair.second].name))
        return names


def polyline_states(positions: np.ndarray, max_step_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States on the polyline through ``positions`` no more than ``max_step_rad`` apart per joint.

    Returns (states, segment index, fraction along the segment); every row is included.
    """
    states, segments, fractions = [positions[:1]], [np.zeros(1, dtype=int)], [np.zeros(1)]
    for i in range(len(positions) - 1):
        delta = positions[i + 1] - positions[i]
        n = max(1, math.ceil(float(np.max(np.abs(delta))) / max_step_rad - 1e-12))
        t = np.arange(1, n + 1) / n
        states.append(positions[i] + t[:, None] * delta)
        segments.append(np.full(n, i))
        fractions.append(t)
    return np.concatenate(states), np.concatenate(segments), np.concatenate(fractions)


def check_trajectory(scene: SceneChecker, times: Sequence[float], positions: Sequence[Sequence[float]],
                     start: Sequence[float], goal: Sequence[float],
                     acceleration_limits: Sequence[float] | None = None,
                     options: CheckOptions = DEFAULT_OPTIONS, stop_at_first_collision: bool = True) -> Verdict:
    """Judge one trajectory (rows in ``scene.robot.joint_names`` order, radians and seconds)."""
    robot = scene.robot
    t = np.asarray(times, dtype=float)
    q = np.asarray(positions, dtype=float)
    violations: list[Violation] = []
    if q.ndim != 2 or q.shape[1] != len(robot.joint_names) or len(q) < 1 or len(t) != len(q):
        return Verdict(False, False, False, False, 0, [Violation(
            "bad_shape", f"positions {q.shape} / times {t.shape}, expected (N, {len(robot.joint_names)})")])
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(t))):
        return Verdict(False, False, False, False, 0, [Violation("bad_shape", "non-finite values")])

    endpoints_ok = True
    for kind, row, target in (("start_mismatch", 0, start), ("goal_mismatch", len(q) - 1, goal)):
        error = np.abs(q[row] - np.asarray(target, dtype=float))
        worst = int(np.argmax(error))
        if error[worst] > options.endpoint_tol_rad:
            endpoints_ok = False
            violations.append(Violation(kind, f"row {row} is {error[worst]:.3g} rad from the {kind.split('_')[0]}",
                                        row=row, joint=robot.joint_names[worst], value=float(error[worst]),
                                        limit=options.endpoint_tol_rad))

    within = _check_limits(robot, t, q, acceleration_limits, options, violations)

    states, segments, fractions = polyline_states(q, options.max_step_rad)
    collision_free = True
    for k in range(len(states)):
        if scene.in_collision(states[k]):
            collision_free = False
            pairs = scene.colliding_pairs(states[k])
            violations.append(Violation("collision", f"{len(pairs)} pair(s) in contact", row=int(segments[k]),
                                        fraction=float(fractions[k]), pair=pairs[0] if pairs else None))
            if stop_at_first_collision:
                break
    ok = collision_free and within and endpoints_ok
    return Verdict(ok, collision_free, within, endpoints_ok, len(states), violations,
                   acceleration_limits is not None)


def _check_limits(robot: RobotChecker, t: np.ndarray, q: np.ndarray, acceleration_limits: Sequence[float] | None,
                  options: CheckOptions, violations: list[Violation]) -> bool:
    within = True

    def worst(kind: str, excess: np.ndarray, values: np.ndarray, limits: np.ndarray, unit: str) -> None:
        nonlocal within
        row, joint = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if excess[row, joint] > 0:
            within = False
            count = int(np.count_nonzero(excess > 0))
            violations.append(Violation(
                kind, f"{count} value(s) over; worst {values[row, joint]:.6g} {unit} vs limit "
                      f"{limits[joint]:.6g} ({100 * (abs(values[row, joint]) / limits[joint] - 1):.3g} % over)",
                row=int(row), joint=robot.joint_names[joint], value=float(values[row, joint]),
                limit=float(limits[joint])))

    below = robot.lower - options.position_tol_rad - q
    above = q - robot.upper - options.position_tol_rad
    excess = np.maximum(below, above)
    if np.any(excess > 0):
        within = False
        row, joint = np.unravel_index(int(np.argmax(excess)), excess.shape)
        violations.append(Violation("position_limit", f"{int(np.count_nonzero(excess > 0))} value(s) outside; "
                                    f"worst {q[row, joint]:.6g} rad by {excess[row, joint]:.3g}",
                                    row=int(row), joint=robot.joint_names[joint], value=float(q[row, joint])))
    if len(t) < 2:
        return within
    dt = np.diff(t)
    if np.any(dt <= 0):
        violations.append(Violation("bad_times", "times are not strictly increasing",
                                    row=int(np.argmax(dt <= 0))))
        return False
    velocity = np.diff(q, axis=0) / dt[:, None]
    worst("velocity_limit", np.abs(velocity) - robot.velocity * (1 + options.velocity_tol), velocity,
          robot.velocity, "rad/s")
    if acceleration_limits is not None and len(t) >= 3:
        limits = np.asarray(acceleration_limits, dtype=float)
        # 2 * second divided difference = q''(xi) for some xi in [t_i, t_i+2]: bounded by the limit.
        acceleration = np.diff(velocity, axis=0) / ((t[2:] - t[:-2]) / 2)[:, None]
        worst("acceleration_limit", np.abs(acceleration) - limits * (1 + options.acceleration_tol), acceleration,
              limits, "rad/s^2")
    return within


def path_length_rad(positions: Sequence[Sequence[float]]) -> float:
    """Joint-space path length: sum of Euclidean norms of the row-to-row steps (radians)."""
    q = np.asarray(positions, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1))) if len(q) > 1 else 0.0
