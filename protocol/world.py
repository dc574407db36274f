"""``world_update``: a MoveIt PlanningScene diff, as plain dicts, parsed into typed values.

The accepted shape (MoveIt conventions; lengths in metres)::

    {"is_diff": bool = true,
     "collision_objects": [{
         "id": str, "operation": "add" | "remove" | "move" | "append" = "add",
         "header": {"frame_id": <base or any robot link>}, "pose": pose (object frame),
         "primitives": [{"type": "box" | "sphere" | "cylinder" | "cone" | "capsule",
                         "dimensions": [...]}],
         "primitive_poses": [pose], "meshes": [{"vertices": [[x, y, z]], "triangles": [[i, j, k]]}],
         "mesh_poses": [pose]}],
     "attached_collision_objects": [{"link_name": str, "object": {...}, "touch_links": [str]}],
     "allowed_collisions": [[a, b], ...],
     "octomap": {"resolution": r, "points": [[x, y, z], ...], "header": {...}}}

Dimensions: box ``[x, y, z]``; sphere ``[radius]``; cylinder and cone ``[height, radius]``;
capsule ``[length, radius]`` (length of the cylindrical part, along z). A pose is
``{"position": [x, y, z], "orientation": [x, y, z, w]}`` (ROS order) or the dict form
``{"position": {"x":..}, "orientation": {"x":.., "w":..}}``; a missing pose is the identity.

Parsing is all-or-nothing: any bad object raises :class:`ProtocolError` naming it, and the
caller applies nothing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from . import fields as f
from .errors import ProtocolError
from .limits import (
    MAX_ALLOWED_COLLISIONS,
    MAX_COLLISION_OBJECTS,
    MAX_DIMENSION_M,
    MAX_MESH_TRIANGLES,
    MAX_MESH_VERTICES,
    MAX_OCTOMAP_POINTS,
    MAX_SHAPES_PER_OBJECT,
)
from .pickling import by_constructor
from .status import PlanStatus

PRIMITIVE_DIMENSIONS = {"box": 3, "sphere": 1, "cylinder": 2, "cone": 2, "capsule": 2}
OPERATIONS = ("add", "remove", "move", "append")


@by_constructor
@dataclass(frozen=True, slots=True)
class Pose:
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    """Unit quaternion in ROS order (x, y, z, w)."""


IDENTITY = Pose()


@by_constructor
@dataclass(frozen=True, slots=True)
class Primitive:
    type: str
    dimensions: tuple[float, ...]
    pose: Pose = IDENTITY
    """Relative to the object's pose."""


@by_constructor
@dataclass(frozen=True, slots=True)
class Mesh:
    vertices: tuple[tuple[float, float, float], ...]
    triangles: tuple[tuple[int, int, int], ...]
    pose: Pose = IDENTITY


@by_constructor
@dataclass(frozen=True, slots=True)
class CollisionObject:
    id: str
    operation: str = "add"
    frame_id: str | None = None
    """None means the robot's base frame."""
    pose: Pose = IDENTITY
    primitives: tuple[Primitive, ...] = ()
    meshes: tuple[Mesh, ...] = ()
    shape_poses: tuple[Pose, ...] = ()
    """``move`` only: new primitive poses then mesh poses, when sent without the shapes."""
    pose_given: bool = False
    """Whether ``pose`` was sent (a ``move`` without it keeps the object's pose)."""


@by_constructor
@dataclass(frozen=True, slots=True)
class AttachedObject:
    link_name: str
    object: CollisionObject
    touch_links: tuple[str, ...] = ()


@by_constructor
@dataclass(frozen=True, slots=True)
class Octomap:
    resolution: float
    points: tuple[tuple[float, float, float], ...]
    frame_id: str | None = None


@by_constructor
@dataclass(frozen=True, slots=True)
class WorldUpdate:
    is_diff: bool = True
    collision_objects: tuple[CollisionObject, ...] = ()
    attached_objects: tuple[AttachedObject, ...] = ()
    allowed_collisions: tuple[tuple[str, str], ...] | None = None
    """None: leave the scene's allowed pairs as they are; a tuple replaces them."""
    octomap: Octomap | None = None
    has_objects: bool = field(default=False)
    """Whether the update named ``collision_objects`` at all (an empty list clears on is_diff false)."""


def _invalid(where: str, problem: str) -> ProtocolError:
    return ProtocolError(PlanStatus.INVALID_REQUEST, f"{where}: {problem}")


def _list(value: Any, where: str, max_len: int) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list | tuple):
        raise _invalid(where, f"expected a list, got {type(value).__name__}")
    if len(value) > max_len:
        raise _invalid(where, f"{len(value)} entries exceed the limit of {max_len}")
    return list(value)


def _vector(value: Any, where: str, keys: tuple[str, ...]) -> list[float]:
    if isinstance(value, dict):
        missing = [k for k in keys if k not in value]
        if missing:
            raise _invalid(where, f"missing {', '.join(missing)}")
        value = [value[k] for k in keys]
    return f.number_list(value, where, length=len(keys))


def _plain_pose(value: Any) -> Pose | None:
    """The pose when it is what nearly every client sends -- a map of number lists, finite, within
    limits, a non-zero quaternion -- else None, and :func:`parse_pose` names what is wrong. Same
    arithmetic as the full parse, so the same Pose; no field names are formatted on this path."""
    if type(value) is not dict:
        return None
    p = value.get("position", _ORIGIN)
    o = value.get("orientation", _NO_TURN)
    if type(p) is not list or type(o) is not list or len(p) != 3 or len(o) != 4:
        return None
    for v in p:
        kind = type(v)  # exact types: bool is refused by the full parse
        if (kind is not float and kind is not int) or not -MAX_DIMENSION_M <= v <= MAX_DIMENSION_M:  # and NaN
            return None
    for v in o:
        kind = type(v)
        if (kind is not float and kind is not int) or not -_HUGE < v < _HUGE:  # finite, and float() cannot overflow
            return None
    qx, qy, qz, qw = float(o[0]), float(o[1]), float(o[2]), float(o[3])
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm < 1e-9:
        return None
    return Pose((float(p[0]), float(p[1]), float(p[2])), (qx / norm, qy / norm, qz / norm, qw / norm))


_ORIGIN = [0.0, 0.0, 0.0]
_NO_TURN = [0.0, 0.0, 0.0, 1.0]
_HUGE = 1e300


def parse_pose(value: Any, where: str) -> Pose:
    if value is None:
        return IDENTITY
    plain = _plain_pose(value)
    if plain is not None:
        return plain
    if not isinstance(value, dict):
        raise _invalid(where, f"expected a pose map, got {type(value).__name__}")
    position = value.get("position", [0.0, 0.0, 0.0])
    orientation = value.get("orientation", [0.0, 0.0, 0.0, 1.0])
    xyz = _vector(position, f"{where}.position", ("x", "y", "z"))
    for i, v in enumerate(xyz):
        f.coordinate(v, f"{where}.position[{i}]")
    quat = f.unit_quaternion(_vector(orientation, f"{where}.orientation", ("x", "y", "z", "w")),
                             f"{where}.orientation")
    return Pose((xyz[0], xyz[1], xyz[2]), quat)


def _frame_id(obj: Mapping[str, Any], where: str) -> str | None:
    header = obj.get("header")
    if header is None:
        return None
    if not isinstance(header, dict):
        raise _invalid(f"{where}.header", "expected a map")
    frame = header.get("frame_id")
    if frame in (None, ""):
        return None
    return f.name(frame, f"{where}.header.frame_id", f.OBJECT_ID_PATTERN)


def _primitive(value: Any, pose: Pose, where: str) -> Primitive:
    if not isinstance(value, dict):
        raise _invalid(where, "expected a primitive map")
    kind = value.get("type")
    if isinstance(kind, int) and not isinstance(kind, bool):
        # shape_msgs/SolidPrimitive numbering, as some YAML scenes write it.
        kind = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}.get(kind, kind)
    if isinstance(kind, str):
        kind = kind.lower()
    if kind not in PRIMITIVE_DIMENSIONS:
        raise _invalid(f"{where}.type", f"{kind!r} is not one of {', '.join(PRIMITIVE_DIMENSIONS)}")
    dims = f.number_list(value.get("dimensions"), f"{where}.dimensions",
                         length=PRIMITIVE_DIMENSIONS[kind])
    for i, d in enumerate(dims):
        if d <= 0:
            raise _invalid(f"{where}.dimensions[{i}]", f"{d} is not a positive size")
        if d > MAX_DIMENSION_M:
            raise _invalid(f"{where}.dimensions[{i}]", f"{d} m exceeds {MAX_DIMENSION_M} m")
    return Primitive(kind, tuple(dims), pose)


class _Budget:
    """Mesh vertices and triangles summed over one whole update."""

    def __init__(self) -> None:
        self.vertices = 0
        self.triangles = 0

    def take(self, vertices: int, triangles: int, where: str) -> None:
        self.vertices += vertices
        self.triangles += triangles
        if self.vertices > MAX_MESH_VERTICES:
            raise _invalid(where, f"meshes exceed {MAX_MESH_VERTICES} vertices in one update")
        if self.triangles > MAX_MESH_TRIANGLES:
            raise _invalid(where, f"meshes exceed {MAX_MESH_TRIANGLES} triangles in one update")


def _mesh(value: Any, pose: Pose, where: str, budget: _Budget) -> Mesh:
    if not isinstance(value, dict):
        raise _invalid(where, "expected a mesh map with vertices and triangles")
    raw_vertices = _list(value.get("vertices"), f"{where}.vertices", MAX_MESH_VERTICES)
    raw_triangles = _list(value.get("triangles"), f"{where}.triangles", MAX_MESH_TRIANGLES)
    budget.take(len(raw_vertices), len(raw_triangles), where)
    if len(raw_vertices) < 3 or not raw_triangles:
        raise _invalid(where, "a mesh needs at least 3 vertices and 1 triangle")
    vertices = []
    for i, v in enumerate(raw_vertices):
        xyz = _vector(v, f"{where}.vertices[{i}]", ("x", "y", "z"))
        for c in xyz:
            if abs(c) > MAX_DIMENSION_M:
                raise _invalid(f"{where}.vertices[{i}]", f"|{c}| exceeds {MAX_DIMENSION_M} m")
        vertices.append((xyz[0], xyz[1], xyz[2]))
    triangles = []
    n = len(vertices)
    for i, t in enumerate(raw_triangles):
        if isinstance(t, dict):
            t = t.get("vertex_indices")
        if not isinstance(t, list | tuple) or len(t) != 3:
            raise _invalid(f"{where}.triangles[{i}]", "expected 3 vertex indices")
        idx = []
        for j in t:
            if isinstance(j, bool) or not isinstance(j, int) or not 0 <= j < n:
                raise _invalid(f"{where}.triangles[{i}]", f"index {j!r} out of range 0..{n - 1}")
            idx.append(j)
        triangles.append((idx[0], idx[1], idx[2]))
    return Mesh(tuple(vertices), tuple(triangles), pose)


def _shapes(obj: Mapping[str, Any], kind: str, where: str) -> tuple[list[Any], list[Pose]]:
    plural = {"primitive": "primitives", "mesh": "meshes"}[kind]
    shapes = _list(obj.get(plural), f"{where}.{plural}", MAX_SHAPES_PER_OBJECT)
    raw_poses = _list(obj.get(f"{kind}_poses"), f"{where}.{kind}_poses", MAX_SHAPES_PER_OBJECT)
    if not shapes and obj.get("operation") in ("move", 3):
        return [], [parse_pose(p, f"{where}.{kind}_poses[{i}]") for i, p in enumerate(raw_poses)]
    if raw_poses and len(raw_poses) != len(shapes):
        raise _invalid(where, f"{len(shapes)} {plural} but {len(raw_poses)} {kind}_poses")
    poses = [_plain_pose(p) or parse_pose(p, f"{where}.{kind}_poses[{i}]") for i, p in enumerate(raw_poses)]
    return shapes, poses or [IDENTITY] * len(shapes)


def _plain_object(value: Any) -> CollisionObject | None:
    """The object when it is what a scene is mostly made of -- an ``add`` of primitives at
    plain poses in the base frame -- else None, and :func:`parse_collision_object` names what
    is wrong. The same checks and arithmetic as the full parse, so the same object; no field
    names are formatted on this path (a world's objects are parsed by the client before
    sending and again by the server, each in ~12 us through the full path)."""
    if type(value) is not dict or value.get("operation", "add") != "add":
        return None
    if value.get("pose") is not None or value.get("header") is not None:
        return None
    if value.get("meshes") is not None or value.get("mesh_poses") is not None:
        return None
    obj_id, raw = value.get("id"), value.get("primitives")
    if type(obj_id) is not str or not f.OBJECT_ID_PATTERN.match(obj_id):
        return None
    if type(raw) is not list or not 0 < len(raw) <= MAX_SHAPES_PER_OBJECT:
        return None
    raw_poses = value.get("primitive_poses")
    if raw_poses is None or raw_poses == []:
        poses: list[Pose | None] = [IDENTITY] * len(raw)
    elif type(raw_poses) is list and len(raw_poses) == len(raw):
        poses = [_plain_pose(p) for p in raw_poses]
    else:
        return None
    primitives = []
    for p, pose in zip(raw, poses, strict=True):
        if pose is None or type(p) is not dict:
            return None
        kind, dims = p.get("type"), p.get("dimensions")
        if type(kind) is not str or type(dims) is not list:
            return None
        kind = kind.lower()
        if len(dims) != PRIMITIVE_DIMENSIONS.get(kind, -1):
            return None
        sizes = []
        for d in dims:
            size_kind = type(d)  # exact types: bool is refused by the full parse
            if (size_kind is not float and size_kind is not int) or not 0 < d <= MAX_DIMENSION_M:  # and NaN
                return None
            sizes.append(float(d))
        primitives.append(Primitive(kind, tuple(sizes), pose))
    return CollisionObject(obj_id, "add", None, IDENTITY, tuple(primitives))


def parse_collision_object(value: Any, where: str, budget: _Budget | None = None) -> CollisionObject:
    plain = _plain_object(value)
    if plain is not None:
        return plain
    budget = budget or _Budget()
    if not isinstance(value, dict):
        raise _invalid(where, f"expected a collision object map, got {type(value).__name__}")
    obj_id = value.get("id")
    if obj_id is None or obj_id == "":
        obj_id = ""
    else:
        obj_id = f.name(obj_id, f"{where}.id", f.OBJECT_ID_PATTERN)
    where = f"collision object {obj_id!r}" if obj_id else where
    operation = value.get("operation", "add")
    if isinstance(operation, int) and not isinstance(operation, bool):
        # moveit_msgs/CollisionObject numbering: ADD=0, REMOVE=1, APPEND=2, MOVE=3.
        operation = {0: "add", 1: "remove", 2: "append", 3: "move"}.get(operation, operation)
    if isinstance(operation, str):
        operation = operation.lower()
    if operation not in OPERATIONS:
        raise _invalid(f"{where}.operation", f"{operation!r} is not one of {', '.join(OPERATIONS)}")
    if not obj_id and operation != "remove":
        raise _invalid(where, "needs an id")
    pose = parse_pose(value.get("pose"), f"{where}.pose")
    prims, prim_poses = _shapes(value, "primitive", where)
    meshes, mesh_poses = _shapes(value, "mesh", where)
    if len(prims) + len(meshes) > MAX_SHAPES_PER_OBJECT:
        raise _invalid(where, f"more than {MAX_SHAPES_PER_OBJECT} shapes")
    primitives = tuple(_primitive(p, prim_poses[i], f"{where}.primitives[{i}]") for i, p in enumerate(prims))
    mesh_values = tuple(_mesh(m, mesh_poses[i], f"{where}.meshes[{i}]", budget) for i, m in enumerate(meshes))
    if operation in ("add", "append") and not primitives and not mesh_values:
        raise _invalid(where, f"{operation} needs at least one primitive or mesh")
    shape_poses: tuple[Pose, ...] = ()
    if operation == "move":
        shape_poses = tuple(prim_poses if not prims else []) + tuple(mesh_poses if not meshes else [])
        primitives, mesh_values = (), ()
    return CollisionObject(obj_id, operation, _frame_id(value, where), pose, primitives, mesh_values, shape_poses,
                           value.get("pose") is not None)


def _attached(value: Any, where: str, budget: _Budget) -> AttachedObject:
    if not isinstance(value, dict):
        raise _invalid(where, "expected an attached object map")
    link = f.name(value.get("link_name"), f"{where}.link_name", f.OBJECT_ID_PATTERN)
    obj = parse_collision_object(value.get("object"), f"{where}.object", budget)
    if not obj.id:
        raise _invalid(f"{where}.object", "needs an id")
    touch = tuple(
        f.name(t, f"{where}.touch_links[{i}]", f.OBJECT_ID_PATTERN)
        for i, t in enumerate(_list(value.get("touch_links"), f"{where}.touch_links", 64))
    )
    return AttachedObject(link, obj, touch)


def _octomap(value: Any) -> Octomap:
    where = "world_update.octomap"
    if not isinstance(value, dict):
        raise _invalid(where, "expected a map with resolution and points")
    resolution = f.number(value.get("resolution"), f"{where}.resolution")
    if not 0.001 <= resolution <= 1.0:
        raise _invalid(f"{where}.resolution", f"{resolution} m outside [0.001, 1.0]")
    points = []
    for i, p in enumerate(_list(value.get("points"), f"{where}.points", MAX_OCTOMAP_POINTS)):
        xyz = _vector(p, f"{where}.points[{i}]", ("x", "y", "z"))
        points.append((f.coordinate(xyz[0], where), f.coordinate(xyz[1], where), f.coordinate(xyz[2], where)))
    return Octomap(resolution, tuple(points), _frame_id(value, where))


def parse_world_update(value: Any) -> WorldUpdate:
    """Validate a whole ``world_update`` map; raise ProtocolError naming the first bad part."""
    if not isinstance(value, dict):
        raise _invalid("world_update", f"expected a map, got {type(value).__name__}")
    budget = _Budget()
    is_diff = f.boolean(value, "is_diff", True)
    raw_objects = _list(value.get("collision_objects"), "world_update.collision_objects", MAX_COLLISION_OBJECTS)
    objects = tuple(
        parse_collision_object(o, f"world_update.collision_objects[{i}]", budget)
        for i, o in enumerate(raw_objects)
    )
    raw_attached = _list(value.get("attached_collision_objects"), "world_update.attached_collision_objects",
                         MAX_COLLISION_OBJECTS)
    attached = tuple(
        _attached(a, f"world_update.attached_collision_objects[{i}]", budget) for i, a in enumerate(raw_attached)
    )
    allowed = None
    if value.get("allowed_collisions") is not None:
        pairs = []
        for i, pair in enumerate(_list(value["allowed_collisions"], "world_update.allowed_collisions",
                                       MAX_ALLOWED_COLLISIONS)):
            where = f"world_update.allowed_collisions[{i}]"
            if not isinstance(pair, list | tuple) or len(pair) != 2:
                raise _invalid(where, "expected a pair [a, b] of object or link names")
            a = f.name(pair[0], where, f.OBJECT_ID_PATTERN)
            b = f.name(pair[1], where, f.OBJECT_ID_PATTERN)
            pairs.append((a, b))
        allowed = tuple(pairs)
    octomap = _octomap(value["octomap"]) if value.get("octomap") is not None else None
    return WorldUpdate(is_diff, objects, attached, allowed, octomap, "collision_objects" in value)
