"""Exact-distance tables for self pairs whose relative pose depends on one or two joints.

The Panda's link5 against link7 / hand / fingers move relative to each other only through
joints 6 and 7, and their spheres overlap in most poses (the main false-positive source, ~37 %
of random states). For such a pair we tabulate, on a grid over those joints (step ``step_rad``), whether coal's
mesh distance d exceeds the Lipschitz margin

    margin = (step_rad / 2) * sum_i r_i,  r_i = bound on |x - o_i| over points x of the
    moving body, o_i the origin of path joint i (constant: joint-to-joint offsets plus the
    body's reach from the last joint),

because rotating joint i by dq moves every point of the body by at most r_i |dq|, so the
distance changes by at most sum_i r_i |dq_i| <= margin between a state and its nearest grid
node. A positive entry therefore proves the pair apart; otherwise the spheres decide. (coal
answers "d > margin" as a collision query with ``security_margin = margin``.)
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import coal
import numpy as np
import pinocchio as pin

from .kinematics import JOINT_REVOLUTE, joint_tree
from .robot import default_cache_dir

FORMAT_VERSION = 2
SAFETY_M = 1e-4
"""Extra slack subtracted from every entry (round-off in coal's distance and the FK)."""


@dataclass(frozen=True, slots=True)
class PairTable:
    pair: tuple[int, int]
    """Geometry object indices (a, b)."""
    dofs: tuple[int, ...]
    """The one or two dof indices the relative pose depends on."""
    lower: np.ndarray
    """float64[k]: grid origin per dof (radians)."""
    step_rad: float
    clearance: np.ndarray
    """float32[n1, n2]: +1 where the distance exceeds the margin at the grid node (proves the
    pair apart within half a step of it), -1 elsewhere."""


class PackedTables(NamedTuple):
    """Per self pair p of a checker: offset into ``values`` (-1: no table), dofs, grid."""

    offset: np.ndarray
    dof: np.ndarray
    """int64[P, 2]; second -1 for one-joint tables."""
    lower: np.ndarray
    """float64[P, 2]."""
    step: np.ndarray
    """float64[P]."""
    size: np.ndarray
    """int64[P, 2]."""
    values: np.ndarray
    """uint8[total]: 1 where the table proves the pair apart. A byte, not the clearance sign as
    a float: packed as float64 the four Panda tables were 1.9 MB, now 0.23 MB, which stays in
    cache between plans (the lookups land anywhere in them)."""


def path_joints(model: pin.Model, joint_a: int, joint_b: int) -> list[int] | None:
    """Joints between a's and b's joints when one is an ancestor of the other, root side first."""
    for lo, hi in ((joint_a, joint_b), (joint_b, joint_a)):
        chain, j = [], hi
        while j != lo and j != 0:
            chain.append(j)
            j = model.parents[j]
        if j == lo:
            return chain[::-1]
    return None


def _moving_body_reach(model: pin.Model, obj: pin.GeometryObject) -> float:
    g = obj.geometry
    points = np.array(g.vertices(), np.float64).reshape(-1, 3) if isinstance(g, coal.BVHModelBase) else \
        np.array(g.points(), np.float64).reshape(-1, 3) if isinstance(g, coal.ConvexBase) else None
    if points is None:
        return float(np.linalg.norm(obj.placement.translation)) + float(g.aabb_radius) + \
            float(np.linalg.norm(np.asarray(g.aabb_center)))
    placed = points @ obj.placement.rotation.T + obj.placement.translation
    return float(np.linalg.norm(placed, axis=1).max())


def _key(model: pin.Model, geometry: pin.GeometryModel, pairs: list[tuple[int, int]], joints: list[int],
         step: float) -> str:
    h = hashlib.sha256(f"pairs-v{FORMAT_VERSION}-{step}-{joints}-{pairs}".encode())
    for j in joints:
        h.update(model.jointPlacements[j].homogeneous.tobytes())
        h.update(np.float64([model.lowerPositionLimit[model.joints[j].idx_q],
                             model.upperPositionLimit[model.joints[j].idx_q]]).tobytes())
        h.update(model.joints[j].shortname().encode())
    for i in sorted({i for p in pairs for i in p}):
        o = geometry.geometryObjects[i]
        h.update(o.placement.homogeneous.tobytes())
        g = o.geometry
        if isinstance(g, coal.BVHModelBase):
            h.update(np.asarray(g.vertices(), np.float64).tobytes())
        h.update(f"{type(g).__name__}{g.aabb_radius}{o.name}".encode())
    return h.hexdigest()[:32]


def _build(model: pin.Model, geometry: pin.GeometryModel, pairs: list[tuple[int, int]], joints: list[int],
           step: float) -> list[PairTable]:
    """Tables for pairs that share one joint path (one FK per grid node for all of them)."""
    objects = geometry.geometryObjects
    # r_i: offsets from joint i's origin to the last path joint, plus the moving body's reach
    # (in the frame of the body nearer the root, the one on the last path joint moves)
    offsets = [float(np.linalg.norm(model.jointPlacements[j].translation)) for j in joints[1:]] + [0.0]
    margins = []
    for a, b in pairs:
        moving = b if objects[b].parentJoint == joints[-1] else a
        reach = _moving_body_reach(model, objects[moving])
        margins.append(0.5 * step * sum(sum(offsets[k:]) + reach for k in range(len(joints))) + SAFETY_M)
    idx_q = [model.joints[j].idx_q for j in joints]
    lower = np.array([model.lowerPositionLimit[i] for i in idx_q])
    upper = np.array([model.upperPositionLimit[i] for i in idx_q])
    sizes = [int(np.ceil((u - lo) / step)) + 1 for lo, u in zip(lower, upper, strict=True)]
    if len(sizes) == 1:
        sizes.append(1)
    data, gdata = model.createData(), pin.GeometryData(geometry)
    # only the sign of d - margin matters: a collision query inflated by the margin answers
    # it, and stops at the first triangle pair closer than the margin
    requests = []
    for m in margins:
        r = coal.CollisionRequest()
        r.security_margin = m
        requests.append(r)
    q = pin.neutral(model)
    tables = np.empty([len(pairs)] + sizes, np.float32)
    result = coal.CollisionResult()
    for i in range(sizes[0]):
        q[idx_q[0]] = lower[0] + i * step
        for j in range(sizes[1]):
            if len(idx_q) > 1:
                q[idx_q[1]] = lower[1] + j * step
            pin.updateGeometryPlacements(model, data, geometry, gdata, q)
            for p, (a, b) in enumerate(pairs):
                ma, mb = gdata.oMg[a], gdata.oMg[b]
                result.clear()
                near = coal.collide(objects[a].geometry, coal.Transform3s(ma.rotation, ma.translation),
                                    objects[b].geometry, coal.Transform3s(mb.rotation, mb.translation),
                                    requests[p], result)
                tables[p, i, j] = -1.0 if near else 1.0
    dofs = tuple(int(model.joints[j].idx_v) for j in joints)
    return [PairTable(pair, dofs, lower, step, tables[p]) for p, pair in enumerate(pairs)]


def build_pair_tables(model: pin.Model, geometry: pin.GeometryModel, pairs: Sequence[tuple[int, int]],
                      step_rad: float = 0.02, cache_dir: Path | str | None = None,
                      use_cache: bool = True) -> list[PairTable]:
    """Tables for the pairs (geometry indices) that qualify: one or two revolute joints with
    finite limits between them, on one chain. Cached under the sphere cache dir."""
    tree = joint_tree(model)
    by_path: dict[tuple[int, ...], list[tuple[int, int]]] = {}
    for a, b in pairs:
        ja, jb = geometry.geometryObjects[a].parentJoint, geometry.geometryObjects[b].parentJoint
        joints = path_joints(model, ja, jb)
        if not joints or len(joints) > 2 or any(tree.kind[j] != JOINT_REVOLUTE or tree.continuous[j] for j in joints):
            continue
        by_path.setdefault(tuple(joints), []).append((a, b))
    out = []
    for joints, group in by_path.items():
        path = Path(cache_dir or default_cache_dir()) / f"pairs-{_key(model, geometry, group, list(joints), step_rad)}.npz"
        tables = _load(path, group) if use_cache else None
        if tables is None:
            tables = _build(model, geometry, group, list(joints), step_rad)
            if use_cache:
                _save(path, tables)
        out += tables
    return out


def _load(path: Path, pairs: list[tuple[int, int]]) -> list[PairTable] | None:
    try:
        with np.load(path) as d:
            dofs = tuple(int(x) for x in d["dofs"])
            return [PairTable(pair, dofs, d["lower"], float(d["step"]), d["clearance"][p])
                    for p, pair in enumerate(pairs)]
    except (OSError, ValueError, KeyError, IndexError):
        return None


def _save(path: Path, tables: list[PairTable]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, dofs=np.array(tables[0].dofs), lower=tables[0].lower, step=tables[0].step_rad,
                                clearance=np.stack([t.clearance for t in tables]))
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs the build again next time


def pack_tables(tables: Sequence[PairTable], pairs: np.ndarray, body_geometry: np.ndarray) -> PackedTables:
    """Aligns tables (by geometry index pair) with a checker's body-index self pairs."""
    by_pair = {}
    for t in tables:
        by_pair[t.pair] = t
        by_pair[t.pair[::-1]] = t
    n = len(pairs)
    offset = np.full(n, -1, np.int64)
    dof = np.full((n, 2), -1, np.int64)
    lower = np.zeros((n, 2))
    step = np.ones(n)
    size = np.ones((n, 2), np.int64)
    values, total = [], 0
    for p, (a, b) in enumerate(pairs):
        t = by_pair.get((int(body_geometry[a]), int(body_geometry[b])))
        if t is None:
            continue
        offset[p] = total
        dof[p, : len(t.dofs)] = t.dofs
        lower[p, : len(t.lower)] = t.lower
        step[p] = t.step_rad
        size[p] = t.clearance.shape
        values.append(t.clearance.ravel())
        total += t.clearance.size
    apart = (np.concatenate(values) > 0).astype(np.uint8) if values else np.zeros(1, np.uint8)
    return PackedTables(offset, dof, lower, step, size, apart)
