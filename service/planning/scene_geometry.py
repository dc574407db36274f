"""Collision geometry for one scene: the robot's bodies plus the scene's objects, with the pairs to check.

One Pinocchio :class:`GeometryModel` holds, in this order: the robot's exact link meshes
(checked against each other), the links' convex hulls (checked against the world), world
objects (fixed to the universe), attached objects (fixed to their link). Each collision pair
is a (robot/attached body, other body) pair that can really touch:

- link mesh vs link mesh: the robot's self-collision pairs (see :mod:`.robot_geometry`);
- link hull vs world object: every one, unless ``allowed_collisions`` names the two;
- attached object vs world object, and vs every link mesh except its own link and its
  ``touch_links``.

Shapes follow MoveIt's conventions: box ``[x, y, z]``, sphere ``[radius]``, cylinder and cone
``[height, radius]`` (coal takes ``(radius, height)``), capsule ``[length, radius]``; octomap
points become an occupancy tree with the given resolution (each point fills one voxel).
Objects whose ``frame_id`` is a robot link are placed with the link's pose at the plan's start
state (MoveIt does the same when an object is added).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import cache, cached_property

import coal
import numpy as np
import pinocchio as pin

from plansidecar.protocol import CollisionObject, Mesh, Pose, Primitive
from plansidecar.protocol.world import IDENTITY

from ..scenes import SceneSnapshot
from .lru import LruCache
from .model import Kinematics, body_frame_id
from .robot_geometry import RobotGeometry


@dataclass
class World:
    """Built geometry of one scene (at one version), ready for collision queries."""

    geometry: pin.GeometryModel
    """Exact answers: link meshes for self pairs, hulls against the world."""
    names: list[str]
    """Per geometry object: the link or object name reported in collision details."""
    robot_bodies: int
    """Objects before this index are robot meshes (self pairs); hulls follow them."""
    has_world: bool
    pairs: np.ndarray | None = None
    """int64[P, 2]: ``geometry.collisionPairs`` as (first, second) rows, in their order (reading
    them one by one through the bindings costs ~60 us per scene)."""

    @property
    def pair_array(self) -> np.ndarray:
        if self.pairs is None or len(self.pairs) != len(self.geometry.collisionPairs):  # pairs added later
            self.pairs = np.array([(int(p.first), int(p.second)) for p in self.geometry.collisionPairs],
                                  np.int64).reshape(-1, 2)
        return self.pairs

    @cached_property
    def fast(self) -> pin.GeometryModel:
        """Same bodies, hulls for the self pairs too: a free answer here is free in ``geometry``."""
        n = self.robot_bodies
        fast = pin.GeometryModel()
        for o in self.geometry.geometryObjects:
            fast.addGeometryObject(o)
        for i, j in self.pair_array.tolist():
            fast.addCollisionPair(pin.CollisionPair(i + n if i < n else i, j + n if j < n else j))
        return fast

    @cached_property
    def pair_names(self) -> list[tuple[str, str]]:
        """Per collision pair: the two body names."""
        return [(self.names[i], self.names[j]) for i, j in self.pair_array.tolist()]


def to_se3(pose: Pose) -> pin.SE3:
    x, y, z, w = pose.orientation
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not norm > 0:
        raise ValueError(f"pose orientation {pose.orientation} is not a rotation")
    # one binding call (a third of building it from a Quaternion): a scene has tens of poses
    return pin.XYZQUATToSE3(np.array([*pose.position, x / norm, y / norm, z / norm, w / norm]))


def primitive_geometry(p: Primitive) -> coal.CollisionGeometry:
    d = p.dimensions
    if p.type == "box":
        return coal.Box(d[0], d[1], d[2])
    if p.type == "sphere":
        return coal.Sphere(d[0])
    if p.type == "cylinder":
        return coal.Cylinder(d[1], d[0])
    if p.type == "cone":
        return coal.Cone(d[1], d[0])
    if p.type == "capsule":
        return coal.Capsule(d[1], d[0])
    raise ValueError(f"unknown primitive type {p.type!r}")


def mesh_geometry(m: Mesh) -> coal.CollisionGeometry:
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(m.triangles), len(m.vertices))
    bvh.addVertices(np.asarray(m.vertices, dtype=float))
    bvh.addTriangles(np.asarray(m.triangles, dtype=np.int64))
    bvh.endModel()
    return bvh


def object_shapes(obj: CollisionObject) -> list[tuple[coal.CollisionGeometry, pin.SE3]]:
    """Every shape of an object with its pose relative to the object's frame."""
    root = None if obj.pose == IDENTITY else to_se3(obj.pose)  # most objects: their shapes' poses alone

    def placed(pose: Pose) -> pin.SE3:
        return to_se3(pose) if root is None else root * to_se3(pose)

    return ([(primitive_geometry(p), placed(p.pose)) for p in obj.primitives]
            + [(mesh_geometry(m), placed(m.pose)) for m in obj.meshes])


def uses_link_frames(scene: SceneSnapshot, base_link: str) -> bool:
    """Whether building the scene needs the robot's start state (objects posed in a moving link)."""
    frames = [o.frame_id for o in scene.objects]
    frames += [a.object.frame_id for a in scene.attached if a.object.frame_id not in (None, a.link_name)]
    if scene.octomap is not None:
        frames.append(scene.octomap.frame_id)
    return any(f not in (None, base_link) for f in frames)


def build_world(kin: Kinematics, robot: RobotGeometry, scene: SceneSnapshot, q_start: np.ndarray) -> World:
    model = kin.model
    @cache
    def frames() -> pin.Data:
        """The start state's frames, computed only if an object names one."""
        data = model.createData()
        pin.framesForwardKinematics(model, data, np.asarray(q_start, dtype=float))
        return data

    def frame_pose(frame_id: str | None) -> pin.SE3:
        if frame_id in (None, kin.info.base_link):
            return pin.SE3.Identity()
        return frames().oMf[body_frame_id(model, frame_id)]

    gm = pin.GeometryModel(robot.base)  # copies the objects (sharing their shapes), not the shapes
    n = robot.geometry.ngeoms
    names = list(robot.link_of) + list(robot.link_of)

    world_ids: list[int] = []
    for obj in scene.objects:
        placement = frame_pose(obj.frame_id)
        for k, (shape, pose) in enumerate(object_shapes(obj)):
            idx = gm.addGeometryObject(pin.GeometryObject(f"{obj.id}#{k}", 0, 0, placement * pose, shape))
            world_ids.append(idx)
            names.append(obj.id)
    if scene.octomap is not None:
        pts = np.asarray(scene.octomap.points, dtype=float)
        tree = coal.makeOctree(pts, scene.octomap.resolution)
        idx = gm.addGeometryObject(pin.GeometryObject("octomap", 0, 0, frame_pose(scene.octomap.frame_id), tree))
        world_ids.append(idx)
        names.append("octomap")

    attached_ids: list[tuple[int, str, frozenset[str]]] = []
    for att in scene.attached:
        link_frame = body_frame_id(model, att.link_name)
        frame = model.frames[link_frame]
        obj = att.object
        # Pose relative to the link: given in the link frame, or in another frame at the start state.
        in_link = pin.SE3.Identity() if obj.frame_id in (None, att.link_name) else \
            frames().oMf[link_frame].inverse() * frame_pose(obj.frame_id)
        for k, (shape, pose) in enumerate(object_shapes(obj)):
            placement = frame.placement * in_link * pose  # joint frame <- link <- object <- shape
            idx = gm.addGeometryObject(pin.GeometryObject(f"{obj.id}#{k}", frame.parentJoint, link_frame, placement,
                                                          shape))
            attached_ids.append((idx, att.link_name, frozenset(att.touch_links) | {att.link_name}))
            names.append(obj.id)

    active, pairs = _checked_pairs(robot, names, world_ids, attached_ids, scene.allowed_collisions)
    gm.setCollisionPairs(active, True)
    if pairs is not None and len(pairs) != len(gm.collisionPairs):
        pairs = None  # not the layout assumed: World reads them from the model instead
    return World(gm, names, n, bool(world_ids or attached_ids), pairs)


_pair_cache: LruCache[tuple, tuple[weakref.ref[RobotGeometry], np.ndarray, np.ndarray]] = LruCache(16)
"""Checked-pair matrices by scene structure (body names, attachments, allowed pairs): scenes
whose objects move but stay the same set (agents resending their world, MBM) reuse them."""


def _checked_pairs(robot: RobotGeometry, names: list[str], world_ids: list[int],
                   attached_ids: list[tuple[int, str, frozenset[str]]],
                   allowed_collisions: tuple[tuple[str, str], ...]) -> tuple[np.ndarray, np.ndarray]:
    """(bool[G, G] symmetric matrix of checked pairs, int64[P, 2] its pairs (first < second)
    in the row-major order ``setCollisionPairs`` adds them). Read-only: they may be shared."""
    key = (id(robot), tuple(names), tuple(world_ids), tuple((i, skip) for i, _, skip in attached_ids),
           tuple(allowed_collisions))
    hit = _pair_cache.get(key)
    if hit is not None and hit[0]() is robot:  # the id of a robot freed since could be reused
        return hit[1], hit[2]
    n = robot.geometry.ngeoms
    g = len(names)
    # Which pairs are checked, as one boolean matrix (one call instead of one per pair).
    active = np.zeros((g, g), dtype=bool)
    for i, j in robot.self_pairs:
        active[i, j] = True
    world = np.array(world_ids, dtype=np.int64)
    active[n:2 * n, world] = True
    for idx, _link, skip in attached_ids:
        active[idx, world] = True
        meshes = [k for k in range(n) if robot.link_of[k] not in skip]
        active[idx, meshes] = True
    # Never a body against a body of the same name, nor a pair the scene allows.
    name_id = {name: k for k, name in enumerate(dict.fromkeys(names))}
    ids = np.array([name_id[x] for x in names], dtype=np.int64)
    active &= ids[:, None] != ids[None, :]
    for a, b in allowed_collisions:
        if a in name_id and b in name_id:
            ia, ib = name_id[a], name_id[b]
            active &= ~(((ids[:, None] == ia) & (ids[None, :] == ib)) | ((ids[:, None] == ib) & (ids[None, :] == ia)))
    active |= active.T
    first, second = np.nonzero(active)  # row-major: the order setCollisionPairs adds pairs in
    upper = first < second
    pairs = np.column_stack([first[upper], second[upper]]).astype(np.int64)
    active.flags.writeable = False
    pairs.flags.writeable = False
    _pair_cache.put(key, (weakref.ref(robot), active, pairs))  # a cache must not keep a robot's meshes alive
    return active, pairs
