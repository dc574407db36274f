"""The robot's collision bodies (coal, from the URDF) and which pairs of links are checked.

Self-collision pairs follow MoveIt's setup assistant: a pair is *not* checked when the SRDF
disables it, when the two links are adjacent in the kinematic tree, or -- for robots whose
SRDF has no ``disable_collisions`` entries -- when random sampling finds it never (or almost
always) in collision. The sampled table is computed once per URDF+SRDF and cached on disk
(``$PLANSIDECAR_CACHE_DIR``, else ``$XDG_CACHE_HOME/plansidecar``, else ``~/.cache/plansidecar``).

Link meshes are replaced by their convex hulls for checks against the world (a hull contains
the mesh, so this only ever adds collisions); self-collision pairs keep the exact meshes,
where hulls of neighbouring links would touch in ordinary poses.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .model import Kinematics

SELF_COLLISION_SAMPLES = 4000
"""Random states sampled to find never / always colliding link pairs (MoveIt's default is 10000)."""
ALWAYS_IN_COLLISION_FRACTION = 0.95
"""A pair colliding in at least this share of samples is treated as touching by design."""
_CACHE_VERSION = 1


@dataclass(slots=True, weakref_slot=True)  # scene_geometry's pair cache holds it weakly
class RobotGeometry:
    """Collision bodies of the robot alone, plus the link pairs that are checked against each other."""

    geometry: pin.GeometryModel
    """One object per URDF collision element, exact meshes."""
    hulls: list[coal.CollisionGeometry]
    """Per geometry object: the convex hull (or the primitive itself), used against the world."""
    link_of: list[str]
    """Per geometry object: the link it belongs to."""
    self_pairs: list[tuple[int, int]]
    """Geometry object index pairs checked for self-collision."""
    disabled_links: frozenset[frozenset[str]]
    """Link pairs never checked against each other."""
    base: pin.GeometryModel | None = None
    """The link meshes then their hulls (no pairs): what every scene's geometry starts from."""

    def __post_init__(self) -> None:
        if self.base is None:
            base = pin.GeometryModel()
            for o in self.geometry.geometryObjects:
                base.addGeometryObject(o.copy())
            for k, o in enumerate(self.geometry.geometryObjects):
                base.addGeometryObject(pin.GeometryObject(o.name + "_hull", o.parentJoint, o.parentFrame,
                                                          o.placement, self.hulls[k]))
            self.base = base


def cache_dir() -> Path:
    env = os.environ.get("PLANSIDECAR_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "plansidecar"


def load_robot_geometry(kin: Kinematics) -> RobotGeometry:
    model = kin.model
    geometry = pin.buildGeomFromUrdfString(model, kin.urdf_text, pin.COLLISION,
                                           package_dirs=list(kin.files.package_dirs))
    link_of = [_link_name(model, o) for o in geometry.geometryObjects]
    hulls = [_hull(o.geometry) for o in geometry.geometryObjects]
    disabled = set(_adjacent_links(model))
    srdf_pairs = {frozenset(p) for p in kin.srdf.disabled_pairs if p[0] != p[1]}
    disabled |= srdf_pairs
    if not srdf_pairs:
        disabled |= _sampled_pairs(kin, geometry, link_of, disabled)
    pairs = []
    for i in range(geometry.ngeoms):
        for j in range(i + 1, geometry.ngeoms):
            a, b = link_of[i], link_of[j]
            oi, oj = geometry.geometryObjects[i], geometry.geometryObjects[j]
            if a == b or oi.parentJoint == oj.parentJoint or frozenset((a, b)) in disabled:
                continue
            pairs.append((i, j))
    return RobotGeometry(geometry, hulls, link_of, pairs, frozenset(disabled))


def _link_name(model: pin.Model, obj: pin.GeometryObject) -> str:
    frame = model.frames[obj.parentFrame]
    # URDF collision elements hang off the link's BODY frame; go back to it if pinocchio did not.
    return frame.name


def _hull(geom: coal.CollisionGeometry) -> coal.CollisionGeometry:
    if isinstance(geom, coal.BVHModelBase) and geom.num_vertices >= 4:
        geom.buildConvexHull(True, "Qt")
        if geom.convex is not None:
            hull = geom.convex
            hull.computeLocalAABB()
            return hull
    return geom


def _adjacent_links(model: pin.Model) -> list[frozenset[str]]:
    """Pairs of links joined by one actuated joint (plus any fixed joints around it)."""
    by_joint: dict[int, set[str]] = {}
    for f in model.frames:
        if f.type == pin.FrameType.BODY:
            by_joint.setdefault(f.parentJoint, set()).add(f.name)
    out = []
    for j in range(1, model.njoints):
        parent = model.parents[j]
        for a in by_joint.get(parent, ()):
            for b in by_joint.get(j, ()):
                out.append(frozenset((a, b)))
    return out


def _sampled_pairs(kin: Kinematics, geometry: pin.GeometryModel, link_of: list[str],
                   already: set[frozenset[str]]) -> set[frozenset[str]]:
    key = hashlib.sha256(f"{_CACHE_VERSION}\n{SELF_COLLISION_SAMPLES}\n{kin.urdf_text}\n{kin.srdf_text}".encode()
                         ).hexdigest()[:24]
    shipped = Path(__file__).parent / "data" / "self_collision" / f"{key}.json"
    cached = cache_dir() / "self_collision" / f"{key}.json"
    for path in (shipped, cached):
        try:
            return {frozenset(p) for p in json.loads(path.read_text())["disabled"]}
        except (OSError, ValueError, KeyError):
            continue
    disabled = compute_disabled_pairs(kin.model, geometry, link_of, already, kin.home)
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"robot": kin.info.name, "disabled": sorted(sorted(p) for p in disabled)}))
        tmp.replace(cached)
    except OSError:
        pass  # a read-only home only costs the computation again next time
    return disabled


def compute_disabled_pairs(model: pin.Model, geometry: pin.GeometryModel, link_of: list[str],
                           already: set[frozenset[str]], home: np.ndarray,
                           samples: int = SELF_COLLISION_SAMPLES, seed: int = 0) -> set[frozenset[str]]:
    """Link pairs in collision at home, never in collision, or almost always in collision."""
    gm = pin.GeometryModel()
    for o in geometry.geometryObjects:
        gm.addGeometryObject(o.copy())
    candidates: list[frozenset[str]] = []
    for i in range(gm.ngeoms):
        for j in range(i + 1, gm.ngeoms):
            a, b = link_of[i], link_of[j]
            pair = frozenset((a, b))
            if a != b and pair not in already and gm.geometryObjects[i].parentJoint != gm.geometryObjects[j].parentJoint:
                gm.addCollisionPair(pin.CollisionPair(i, j))
                candidates.append(pair)
    if not candidates:
        return set()
    data, gdata = model.createData(), pin.GeometryData(gm)
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    hits = np.zeros(len(candidates), dtype=np.int64)

    def collide(q: np.ndarray) -> np.ndarray:
        pin.computeCollisions(model, data, gm, gdata, q, False)
        return np.array([r.isCollision() for r in gdata.collisionResults], dtype=bool)

    at_home = collide(np.asarray(home, dtype=float))
    for _ in range(samples):
        hits += collide(rng.uniform(lo, hi))
    per_link: dict[frozenset[str], list[int]] = {}
    for k, pair in enumerate(candidates):
        per_link.setdefault(pair, []).append(k)
    out = set()
    for pair, ks in per_link.items():
        n = hits[ks].max()
        if at_home[ks].any() or n == 0 or n >= ALWAYS_IN_COLLISION_FRACTION * samples:
            out.add(pair)
    return out
