"""World obstacles as flat arrays of solid primitives, grouped for culling.

An :class:`Obstacle` is one shape in the robot's base frame with MoveIt dimension
conventions (metres): box ``[x, y, z]`` full sizes; sphere ``[radius]``; cylinder and cone
``[height, radius]`` along z, centred (coal's cone: base at -height/2, tip at +height/2);
capsule ``[length, radius]`` with ``length`` the cylindrical part. Point clouds come as
axis-aligned cubes (``voxels``), arbitrary meshes as their triangles (``mesh``).

Primitives and voxels are *solids*: the kernels use the exact distance from a point to the
solid (0 inside). A mesh obstacle is treated as its surface, the way coal treats a BVH mesh:
each small triangle becomes a sphere containing it (conservative for surface contact), with
one of the triangle's vertices as its reference point (a mesh wholly inside a solid robot body
is caught by the body's containment grid); a robot body wholly inside a closed mesh obstacle
is not detected (coal does not see it either).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .tree import enclosing_sphere, subdivide

SPHERE, BOX, CYLINDER, CAPSULE, CONE = 0, 1, 2, 3, 4
KINDS = {"sphere": SPHERE, "box": BOX, "cylinder": CYLINDER, "capsule": CAPSULE, "cone": CONE}
_DIMS = {"sphere": 1, "box": 3, "cylinder": 2, "capsule": 2, "cone": 2}
GROUP_SIZE = 32
"""Primitives of one composite obstacle (mesh, voxels) per culling sphere."""
MESH_TRIANGLE_EDGE_M = 0.02
"""Mesh obstacles are cut into triangles with edges <= this before fitting their spheres."""


@dataclass(frozen=True, slots=True)
class Obstacle:
    """One world shape; ``pose`` is the 4x4 transform base <- shape (metres)."""

    kind: str
    """"box" | "sphere" | "cylinder" | "capsule" | "cone" | "voxels" | "mesh"."""
    dimensions: tuple[float, ...] = ()
    """Primitive sizes (see the module docstring); for "voxels" ``[edge_m]``."""
    pose: np.ndarray | None = None
    """float64[4, 4]; None is the identity."""
    points: np.ndarray | None = None
    """"voxels": float64[n, 3] cube centres (shape frame); "mesh": float64[n, 3] vertices."""
    triangles: np.ndarray | None = None
    """"mesh" only: int[m, 3] vertex indices."""


class PackedObstacles(NamedTuple):
    """The kernels' view of a world (numba accepts a namedtuple of arrays)."""

    kind: np.ndarray
    """int64[K]."""
    dims: np.ndarray
    """float64[K, 3]: sphere (r, -, -); box half sizes; cylinder/cone (half height, radius, -);
    capsule (half length, radius, -)."""
    rot: np.ndarray
    """float64[K, 3, 3]: base <- primitive rotation."""
    pos: np.ndarray
    """float64[K, 3]: primitive centre in the base frame."""
    owner: np.ndarray
    """int64[K]: index of the Obstacle this primitive came from."""
    point: np.ndarray
    """float64[K, 3]: a point of the primitive (its centre; a triangle vertex for mesh spheres),
    looked up in body containment grids to catch an obstacle wholly inside a body."""
    group_first: np.ndarray
    """int64[G]."""
    group_count: np.ndarray
    group_center: np.ndarray
    """float64[G, 3]: a sphere containing every primitive of the group."""
    group_radius: np.ndarray
    exact: np.ndarray
    """uint8[K]: 1 when the primitive is exactly its obstacle's solid (not a voxel or a mesh
    triangle's sphere), so a robot point inside it is a contact coal would report."""
    n_owners: int


def _primitive_dims_ok(o: Obstacle) -> bool:
    return len(o.dimensions) == _DIMS[o.kind] and all(math.isfinite(d) and d >= 0 for d in o.dimensions)


def _validated(o: Obstacle, where: str) -> np.ndarray:
    pose = np.eye(4) if o.pose is None else np.asarray(o.pose, np.float64)
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise ValueError(f"{where}: pose must be a finite 4x4 matrix")
    if o.kind in _DIMS:
        if not _primitive_dims_ok(o):
            raise ValueError(f"{where}: {o.kind} needs {_DIMS[o.kind]} non-negative dimensions, got {o.dimensions}")
    elif o.kind in ("voxels", "mesh"):
        if o.points is None or np.asarray(o.points).ndim != 2:
            raise ValueError(f"{where}: {o.kind} needs points")
        if o.kind == "voxels" and (len(o.dimensions) != 1 or not o.dimensions[0] > 0):
            raise ValueError(f"{where}: voxels need one positive edge length")
    else:
        raise ValueError(f"{where}: unknown obstacle kind {o.kind!r}")
    return pose


def _primitive_rows(o: Obstacle) -> tuple[int, tuple[float, float, float], float]:
    """(kind, dims row, bounding radius about the centre); plain floats: a scene's few
    primitives cost less in ``math`` than in small numpy arrays."""
    dims = [float(v) for v in o.dimensions]
    if o.kind == "sphere":
        return SPHERE, (dims[0], 0.0, 0.0), dims[0]
    if o.kind == "box":
        hx, hy, hz = (0.5 * v for v in dims)
        return BOX, (hx, hy, hz), math.sqrt(hx * hx + hy * hy + hz * hz)
    half, radius = 0.5 * dims[0], dims[1]
    bound = math.hypot(half, radius) + (radius if o.kind == "capsule" else 0.0)
    return KINDS[o.kind], (half, radius, 0.0), bound


def _chunks(centres: np.ndarray) -> list[np.ndarray]:
    """Spatially coherent index groups of <= GROUP_SIZE (median splits)."""
    out, stack = [], [np.arange(len(centres))]
    while stack:
        ids = stack.pop()
        if len(ids) <= GROUP_SIZE:
            out.append(ids)
            continue
        c = centres[ids]
        order = ids[np.argsort(c[:, int(np.argmax(c.max(0) - c.min(0)))], kind="stable")]
        stack += [order[len(order) // 2 :], order[: len(order) // 2]]
    return out


def pack_obstacles(obstacles: Sequence[Obstacle]) -> PackedObstacles:
    if obstacles and all(o.kind in KINDS for o in obstacles):
        packed = _pack_primitives(obstacles)
        if packed is not None:
            return packed
    kind, dims, rot, pos, owner, point, exact = [], [], [], [], [], [], []
    g_first, g_count, g_center, g_radius = [], [], [], []
    for index, o in enumerate(obstacles):
        pose = _validated(o, f"obstacle {index}")
        R, t = pose[:3, :3], pose[:3, 3]
        if o.kind in KINDS:
            k, d, bound = _primitive_rows(o)
            g_first.append(len(kind))
            g_count.append(1)
            g_center.append(t.copy())
            g_radius.append(bound)
            kind.append(k), dims.append(d), rot.append(R), pos.append(t), owner.append(index), point.append(t)
            exact.append(1)
            continue
        points = np.asarray(o.points, np.float64).reshape(-1, 3)
        if o.kind == "voxels":
            half = 0.5 * float(o.dimensions[0])
            centres = points @ R.T + t
            radii = np.full(len(centres), half * np.sqrt(3.0))
            rows = [(BOX, (half, half, half), R, c, c) for c in centres]
        else:
            tris = np.asarray(o.triangles, np.int64).reshape(-1, 3)
            if len(tris) and (tris.min() < 0 or tris.max() >= len(points)):
                raise ValueError(f"obstacle {index}: mesh triangle index out of range")
            small = subdivide(points @ R.T + t, tris, MESH_TRIANGLE_EDGE_M)
            spheres = [enclosing_sphere(s) for s in small]
            centres = np.array([c for c, _ in spheres]).reshape(-1, 3)
            radii = np.array([r for _, r in spheres])
            # each sphere contains its triangle; solid spheres are fine for surface contact
            rows = [(SPHERE, (r, 0.0, 0.0), np.eye(3), c, tri[0]) for c, r, tri in zip(centres, radii, small, strict=True)]
        for ids in _chunks(centres):
            c, r = enclosing_sphere(centres[ids])
            g_first.append(len(kind))
            g_count.append(len(ids))
            g_center.append(c)
            g_radius.append(r + float(radii[ids].max()))
            for i in ids:
                k, d, Ri, ti, pi = rows[i]
                kind.append(k), dims.append(d), rot.append(Ri), pos.append(ti), owner.append(index), point.append(pi)
                exact.append(0)
    return PackedObstacles(
        np.array(kind, np.int64), np.array(dims, np.float64).reshape(-1, 3),
        np.array(rot, np.float64).reshape(-1, 3, 3), np.array(pos, np.float64).reshape(-1, 3),
        np.array(owner, np.int64), np.array(point, np.float64).reshape(-1, 3),
        np.array(g_first, np.int64), np.array(g_count, np.int64),
        np.array(g_center, np.float64).reshape(-1, 3), np.array(g_radius, np.float64),
        np.array(exact, np.uint8), len(obstacles),
    )


def _pack_primitives(obstacles: Sequence[Obstacle]) -> PackedObstacles | None:
    """The packing of primitives only (a scene of boxes and cylinders, the usual one) in whole
    arrays, each primitive its own culling group; None if any is invalid (the general path then
    names it)."""
    n = len(obstacles)
    poses = np.array([_EYE4 if o.pose is None else o.pose for o in obstacles], np.float64)
    if poses.shape != (n, 4, 4) or not np.isfinite(poses).all():
        return None
    rows = []
    for o in obstacles:
        if not _primitive_dims_ok(o):
            return None
        rows.append(_primitive_rows(o))
    kinds, dims, bounds = zip(*rows, strict=True)
    pos = np.ascontiguousarray(poses[:, :3, 3])
    ids = np.arange(n, dtype=np.int64)
    return PackedObstacles(
        np.array(kinds, np.int64), np.array(dims, np.float64).reshape(-1, 3),
        np.ascontiguousarray(poses[:, :3, :3]), pos, ids, pos.copy(), ids.copy(), np.ones(n, np.int64),
        pos.copy(), np.array(bounds, np.float64), np.ones(n, np.uint8), n,
    )


_EYE4 = np.eye(4)


class UnsupportedObstacle(ValueError):
    """A world geometry the sphere checker cannot bound (the caller then skips the prefilter)."""


def obstacle_from_coal(geometry: object, pose: np.ndarray) -> Obstacle:
    """The :class:`Obstacle` with exactly the solid (or surface) that coal checks for this
    geometry at ``pose`` (base <- geometry, 4x4)."""
    import coal

    swept = getattr(geometry, "getSweptSphereRadius", None)
    if swept is not None and float(swept()) > 0.0:
        raise UnsupportedObstacle("swept-sphere inflated geometry")
    if isinstance(geometry, coal.Box):
        hx, hy, hz = geometry.halfSide.tolist()
        return Obstacle("box", (2.0 * hx, 2.0 * hy, 2.0 * hz), pose)
    if isinstance(geometry, coal.Sphere):
        return Obstacle("sphere", (float(geometry.radius),), pose)
    if isinstance(geometry, coal.Cylinder):
        return Obstacle("cylinder", (2.0 * float(geometry.halfLength), float(geometry.radius)), pose)
    if isinstance(geometry, coal.Cone):
        return Obstacle("cone", (2.0 * float(geometry.halfLength), float(geometry.radius)), pose)
    if isinstance(geometry, coal.Capsule):
        return Obstacle("capsule", (2.0 * float(geometry.halfLength), float(geometry.radius)), pose)
    if isinstance(geometry, coal.OcTree):
        boxes = np.asarray(geometry.toBoxes(), np.float64).reshape(-1, 6)
        occupied = boxes[boxes[:, 4] >= geometry.getOccupancyThres()]
        # leaves may differ in size (merged octree nodes): the largest edge covers each one
        edge = float(occupied[:, 3].max()) if len(occupied) else 1e-3
        return Obstacle("voxels", (edge,), pose, points=occupied[:, :3])
    if isinstance(geometry, coal.BVHModelBase):
        vertices = np.array(geometry.vertices(), np.float64).reshape(-1, 3)
        tris = np.array([[geometry.tri_indices(i)[k] for k in range(3)] for i in range(geometry.num_tris)],
                        np.int64).reshape(-1, 3)
        return Obstacle("mesh", (), pose, points=vertices, triangles=tris)
    raise UnsupportedObstacle(f"{type(geometry).__name__} obstacles")
