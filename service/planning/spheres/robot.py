"""Moving bodies (robot links, their hulls, attached objects) with their sphere trees, packed as
flat arrays for the kernels; trees are built once and cached in memory and on disk.

A tree depends only on the body's geometry (vertices, triangles, primitive sizes) and the build
parameters, so its cache key is a hash of exactly those: the same meshes under another URDF
path hit the cache, an edited mesh misses it. Placements and the joint tree come from the
Pinocchio models on every load (cheap).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import astuple, dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .kinematics import JointTree, body_pose_sources, joint_tree
from .surfaces import Surface, surface_of
from .tree import BodyTree, TreeParams, build_body_tree

FORMAT_VERSION = 1
"""Bump when the tree construction changes, so stale caches are ignored."""
DEFAULT_PARAMS = TreeParams()
_MEMORY: OrderedDict[str, BodyTree] = OrderedDict()
_MEMORY_SIZE = 512


def default_cache_dir() -> Path:
    """``$PLANSIDECAR_CACHE_DIR/spheres``, else ``$XDG_CACHE_HOME/plansidecar/spheres``, else
    ``~/.cache/plansidecar/spheres`` (the same root as the core's self-collision cache)."""
    root = os.environ.get("PLANSIDECAR_CACHE_DIR")
    if root:
        return Path(root) / "spheres"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "plansidecar" / "spheres"


def _tree_key(surface: Surface, params: TreeParams) -> str:
    h = hashlib.sha256(f"spheres-v{FORMAT_VERSION}-{astuple(params)}".encode())
    h.update(np.ascontiguousarray(surface.vertices, np.float64).tobytes())
    h.update(np.ascontiguousarray(surface.triangles, np.int64).tobytes())
    h.update(np.float64([surface.deviation_m, float(surface.solid)]).tobytes())
    return h.hexdigest()[:32]


def _read(path: Path) -> BodyTree | None:
    try:
        with np.load(path) as d:
            return BodyTree(d["center"], d["radius"], d["first_child"], d["n_children"], d["level"],
                            d["grid_origin"], d["grid"], d["surface_point"])
    except (OSError, ValueError, KeyError):
        return None  # missing or unreadable: rebuild and overwrite


def _write(path: Path, tree: BodyTree) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # write-then-rename: two workers building at once never read a half-written file
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **{k: getattr(tree, k) for k in BodyTree.__slots__})
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs the build again next time


def tree_for(geometry: coal.CollisionGeometry, params: TreeParams = DEFAULT_PARAMS,
             cache_dir: Path | str | None = None, use_cache: bool = True) -> BodyTree:
    """The sphere tree of one coal geometry (memory cache, then disk cache, then build)."""
    surface = surface_of(geometry)
    key = _tree_key(surface, params)
    tree = _MEMORY.get(key)
    if tree is not None:
        _MEMORY.move_to_end(key)
        return tree
    path = Path(cache_dir or default_cache_dir()) / f"{key}.npz"
    tree = _read(path) if use_cache else None
    if tree is None:
        tree = build_body_tree(surface, params)
        if use_cache:
            _write(path, tree)
    _MEMORY[key] = tree
    while len(_MEMORY) > _MEMORY_SIZE:
        _MEMORY.popitem(last=False)
    return tree


@dataclass(frozen=True, slots=True)
class RobotSpheres:
    """The kernels' view of the moving bodies. Body k is geometry object ``geometry_index[k]``."""

    joints: JointTree
    body_names: tuple[str, ...]
    geometry_index: np.ndarray
    """int64[B]: index of each body in the GeometryModel it came from."""
    body_joint: np.ndarray
    """int64[B]: parent joint of each body."""
    body_placement: np.ndarray
    """float64[B, 4, 4]: body frame in its joint frame."""
    body_root: np.ndarray
    """int64[B]: global index of each body's root node."""
    node_center: np.ndarray
    """float64[N, 3], metres, body frame."""
    node_radius: np.ndarray
    node_first_child: np.ndarray
    """int64[N]: global index, -1 for leaves."""
    node_n_children: np.ndarray
    node_level: np.ndarray
    grid_origin: np.ndarray
    """float64[B, 3]."""
    grid_cell_m: np.ndarray
    """float64[B]."""
    grid_dims: np.ndarray
    """int64[B, 3]."""
    grid_offset: np.ndarray
    """int64[B]: start of each body's cells in ``grid_cells`` (C order x, y, z)."""
    grid_cells: np.ndarray
    """uint8[sum of cells]."""
    body_point: np.ndarray
    """float64[B, 3]: a point of each body, body frame."""
    hull_first: np.ndarray
    """int64[B]: first row of each body's convex hull vertices in ``hull_vertex`` (see :func:`hull_of`)."""
    hull_count: np.ndarray
    """int64[B]: 0 for a body that is not a convex hull or a box."""
    hull_vertex: np.ndarray
    """float64[V, 3]: body frame."""
    face_first: np.ndarray
    face_count: np.ndarray
    face_plane: np.ndarray
    """float64[F, 4]: unit normal and the largest n.v over the body's hull vertices."""
    body_source: np.ndarray
    """int64[B]: where forward kinematics takes each body's pose from (:func:`.kinematics.body_pose_sources`)."""

    @property
    def n_bodies(self) -> int:
        return len(self.body_names)

    def level_counts(self) -> tuple[int, int, int]:
        return tuple(int((self.node_level == k).sum()) for k in range(3))  # type: ignore[return-value]

    def body(self, geometry_index: int) -> int:
        """Body index of a geometry object index (ValueError if it is not a body here)."""
        hit = np.flatnonzero(self.geometry_index == geometry_index)
        if not len(hit):
            raise ValueError(f"geometry object {geometry_index} is not one of the sphere bodies")
        return int(hit[0])


Hull = tuple[np.ndarray, np.ndarray]
"""(vertices[V, 3], planes[F, 4]) of :func:`hull_of`."""


def hull_of(geometry: coal.CollisionGeometry) -> Hull:
    """(vertices[V, 3], planes[F, 4]) of a convex body coal treats as a solid (a ``Convex`` hull
    or a box), for the kernels' separating-plane test; empty arrays for any other geometry.
    A plane is a unit face normal and the largest n.v over the vertices, computed here rather
    than taken from coal's offsets so that it bounds the vertices the kernel uses. A geometry
    inflated by a swept-sphere radius is bigger than its vertices: it gets no hull test."""
    if float(getattr(geometry, "getSweptSphereRadius", lambda: 0.0)()) > 0.0:  # BVH meshes have none
        return np.zeros((0, 3)), np.zeros((0, 4))
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide, np.float64)
        vertices = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], np.float64) * h
        normals = np.vstack([np.eye(3), -np.eye(3)])
    elif isinstance(geometry, coal.ConvexBase) and geometry.num_points >= 4:
        vertices = np.asarray(geometry.points(), np.float64).reshape(-1, 3)
        normals = np.asarray(geometry.normals(), np.float64).reshape(-1, 3)
        length = np.linalg.norm(normals, axis=1)
        normals = normals[length > 0.5] / length[length > 0.5, None]
    else:
        return np.zeros((0, 3)), np.zeros((0, 4))
    return vertices, np.column_stack([normals, (vertices @ normals.T).max(axis=0)])


def pack_bodies(model: pin.Model, objects: Sequence[pin.GeometryObject], geometry_index: Sequence[int],
                trees: Sequence[BodyTree], params: TreeParams = DEFAULT_PARAMS,
                hulls: Sequence[Hull] | None = None) -> RobotSpheres:
    """``hulls``: :func:`hull_of` of each object when the caller keeps them (~60 us a link hull)."""
    roots, offsets, centres, radii, firsts, counts, levels, cells, dims, origins, points = ([] for _ in range(11))
    n_nodes = n_cells = 0
    for t in trees:
        roots.append(n_nodes)
        centres.append(t.center)
        radii.append(t.radius)
        firsts.append(np.where(t.first_child >= 0, t.first_child + n_nodes, -1))
        counts.append(t.n_children)
        levels.append(t.level)
        offsets.append(n_cells)
        cells.append(t.grid.ravel())
        dims.append(t.grid.shape)
        origins.append(t.grid_origin)
        points.append(t.surface_point)
        n_nodes += len(t.radius)
        n_cells += t.grid.size
    if hulls is None:
        hulls = [hull_of(o.geometry) for o in objects]
    hull_counts = np.array([len(v) for v, _ in hulls], np.int64)
    body_joint = np.array([o.parentJoint for o in objects], np.int64)
    body_placement = np.array([o.placement.homogeneous for o in objects]).reshape(-1, 4, 4)
    face_counts = np.array([len(p) for _, p in hulls], np.int64)
    return RobotSpheres(
        joints=joint_tree(model),
        body_names=tuple(o.name for o in objects),
        geometry_index=np.array(geometry_index, np.int64),
        body_joint=body_joint,
        body_placement=body_placement,
        body_root=np.array(roots, np.int64),
        node_center=np.concatenate(centres).reshape(-1, 3),
        node_radius=np.concatenate(radii),
        node_first_child=np.concatenate(firsts).astype(np.int64),
        node_n_children=np.concatenate(counts).astype(np.int64),
        node_level=np.concatenate(levels).astype(np.int64),
        grid_origin=np.array(origins, np.float64).reshape(-1, 3),
        grid_cell_m=np.full(len(trees), params.grid_cell_m),
        grid_dims=np.array(dims, np.int64).reshape(-1, 3),
        grid_offset=np.array(offsets, np.int64),
        grid_cells=np.concatenate(cells).astype(np.uint8),
        body_point=np.array(points, np.float64).reshape(-1, 3),
        hull_first=np.cumsum(np.concatenate([[0], hull_counts]))[:-1].astype(np.int64),
        hull_count=hull_counts,
        hull_vertex=np.concatenate([v for v, _ in hulls] + [np.zeros((0, 3))]).reshape(-1, 3),
        face_first=np.cumsum(np.concatenate([[0], face_counts]))[:-1].astype(np.int64),
        face_count=face_counts,
        face_plane=np.concatenate([p for _, p in hulls] + [np.zeros((0, 4))]).reshape(-1, 4),
        body_source=body_pose_sources(body_joint, body_placement),
    )


def load_robot_spheres(model: pin.Model, geometry_model: pin.GeometryModel,
                       indices: Sequence[int] | None = None, params: TreeParams = DEFAULT_PARAMS,
                       cache_dir: Path | str | None = None, use_cache: bool = True) -> RobotSpheres:
    """Sphere trees for the geometry objects ``indices`` (default: all) of ``geometry_model``,
    built or read from the cache under :func:`default_cache_dir`."""
    ids = list(range(geometry_model.ngeoms)) if indices is None else list(indices)
    objects = [geometry_model.geometryObjects[i] for i in ids]
    trees = [tree_for(o.geometry, params, cache_dir, use_cache) for o in objects]
    return pack_bodies(model, objects, ids, trees, params)
