"""A robot's sphere trees, packed as flat arrays for the kernels, built once and cached on disk.

The trees depend only on the collision geometry (vertices, triangles, primitive sizes) and
the build parameters, so the cache key is a hash of exactly those: the same meshes under a
new URDF path hit the cache, an edited mesh misses it. Placements and the joint tree are read
from the Pinocchio models on every load (cheap).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import astuple, dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .kinematics import JointTree, joint_tree
from .surfaces import Surface, surface_of
from .tree import BodyTree, TreeParams, build_body_tree

FORMAT_VERSION = 1
"""Bump when the tree construction changes, so stale caches are ignored."""


def default_cache_dir() -> Path:
    """``$PLANSIDECAR_CACHE_DIR/spheres``, else ``$XDG_CACHE_HOME/plansidecar/spheres``, else
    ``~/.cache/plansidecar/spheres``."""
    root = os.environ.get("PLANSIDECAR_CACHE_DIR")
    if root:
        return Path(root) / "spheres"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "plansidecar" / "spheres"


@dataclass(frozen=True, slots=True)
class RobotSpheres:
    """Everything about the robot the kernels need, as arrays. Body k is geometry object k."""

    joints: JointTree
    body_names: tuple[str, ...]
    body_joint: np.ndarray
    """int64[B]: parent joint of each geometry object."""
    body_placement: np.ndarray
    """float64[B, 4, 4]: geometry frame in its joint frame."""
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
    cache_file: str | None
    """Where the trees were loaded from or saved to (None if caching was off)."""

    @property
    def n_bodies(self) -> int:
        return len(self.body_names)

    def level_counts(self) -> tuple[int, int, int]:
        return tuple(int((self.node_level == k).sum()) for k in range(3))  # type: ignore[return-value]


def _cache_key(surfaces: list[Surface], params: TreeParams) -> str:
    h = hashlib.sha256(f"spheres-v{FORMAT_VERSION}-{astuple(params)}".encode())
    for s in surfaces:
        h.update(np.ascontiguousarray(s.vertices, np.float64).tobytes())
        h.update(np.ascontiguousarray(s.triangles, np.int64).tobytes())
        h.update(np.float64([s.deviation_m, float(s.solid)]).tobytes())
    return h.hexdigest()[:32]


def _pack(trees: list[BodyTree]) -> dict[str, np.ndarray]:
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
    return {
        "body_root": np.array(roots, np.int64), "node_center": np.concatenate(centres),
        "node_radius": np.concatenate(radii), "node_first_child": np.concatenate(firsts).astype(np.int64),
        "node_n_children": np.concatenate(counts).astype(np.int64), "node_level": np.concatenate(levels).astype(np.int64),
        "grid_offset": np.array(offsets, np.int64), "grid_cells": np.concatenate(cells).astype(np.uint8),
        "grid_dims": np.array(dims, np.int64).reshape(-1, 3), "grid_origin": np.array(origins).reshape(-1, 3),
        "body_point": np.array(points).reshape(-1, 3),
    }


def _save(path: Path, arrays: dict[str, np.ndarray]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    # write-then-rename: two workers building at once never read a half-written file
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_robot_spheres(
    model: pin.Model,
    geometry_model: pin.GeometryModel,
    params: TreeParams = TreeParams(),
    cache_dir: Path | str | None = None,
    use_cache: bool = True,
) -> RobotSpheres:
    """Sphere trees for every geometry object of ``geometry_model`` (built, or read from the
    cache under :func:`default_cache_dir`). Body k is ``geometry_model.geometryObjects[k]``."""
    objects = list(geometry_model.geometryObjects)
    surfaces = [surface_of(o.geometry) for o in objects]
    arrays: dict[str, np.ndarray] | None = None
    path: Path | None = None
    if use_cache:
        path = Path(cache_dir or default_cache_dir()) / f"{_cache_key(surfaces, params)}.npz"
        if path.exists():
            try:
                with np.load(path) as data:
                    arrays = {k: data[k] for k in data.files}
            except (OSError, ValueError):
                arrays = None  # unreadable cache: rebuild and overwrite
    if arrays is None:
        arrays = _pack([build_body_tree(s, params) for s in surfaces])
        if path is not None:
            _save(path, arrays)
    cell = np.full(len(objects), params.grid_cell_m)
    return RobotSpheres(
        joints=joint_tree(model),
        body_names=tuple(o.name for o in objects),
        body_joint=np.array([o.parentJoint for o in objects], np.int64),
        body_placement=np.array([o.placement.homogeneous for o in objects]).reshape(-1, 4, 4),
        grid_cell_m=cell,
        cache_file=str(path) if path else None,
        **arrays,
    )
