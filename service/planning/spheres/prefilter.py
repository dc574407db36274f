"""The planning core's ``Prefilter`` (see ``service/planning/checker.py``) on sphere trees.

Built per scene from the core's :class:`~..scene_geometry.World`: every collision pair of
``world.geometry`` is mirrored, so "certainly free" here implies that coal finds none of those
pairs in contact. Moving bodies (robot meshes, their hulls, attached objects) get sphere trees;
world objects become exact solid primitives (voxels, mesh triangle spheres). Robot trees are
built once per factory (disk-cached); attached objects' trees per scene (memory-cached).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..lru import LruCache
from . import flat
from .checker import (
    HIT_CERTAIN,
    HIT_INSIDE,
    HIT_SELF_INSIDE,
    UNTIL_CERTAIN,
    SphereChecker,
    allowed_masks,
)
from .jit import entry_point
from .kinematics import dof_from_pinocchio_q
from .obstacles import Obstacle, UnsupportedObstacle, obstacle_from_coal
from .pair_tables import PairTable, build_pair_tables
from .robot import BodyTree, Hull, hull_of, pack_bodies, tree_for
from .surfaces import UnsupportedGeometry
from .tree import TreeParams

LAYOUTS_KEPT = 16
"""Scene layouts kept per factory (least recently used dropped first)."""
ROBOT_PARTS_KEPT = 8
"""Packed robot parts (one per set of moving bodies and self pairs) kept per factory, likewise."""


@dataclass(frozen=True, slots=True)
class SphereHit:
    """The first state whose spheres hit, in a scan: what the exact check must decide."""

    q: np.ndarray
    """float64[nq]: the (Pinocchio) state."""
    pair_ids: list[int]
    """Collision pair indices of world.geometry whose spheres meet there (-1: a pair the world
    does not list)."""
    contained_pairs: np.ndarray
    """int64[c, 2]: world.geometry index pairs hit by containment (one body may sit inside the
    other, untouched by its surface): only shapes coal treats as solids can clear those."""
    complete: bool
    """False when more pairs hit than the buffer holds: every pair must be checked."""
    certain: bool
    """A hull vertex lies inside an obstacle's exact solid: the state collides, no check needed."""
    next_position: int
    """Where to resume the scan (polyline position, or state index) after this state."""


class SpherePrefilter:
    """``certainly_free(q_full[N, nq]) -> bool[N]`` plus the faster edge and path scans.

    The scans stop at states the spheres cannot clear, so the core can confirm them with the
    exact check, on just the pairs that hit (``scans`` is False when states need a conversion
    -- continuous joints -- and then only ``certainly_free`` is offered).
    """

    def __init__(self, checker: SphereChecker, body_geometry: np.ndarray, obstacle_geometry: np.ndarray,
                 pair_table: np.ndarray | None = None) -> None:
        self.checker = checker
        self.body_geometry = body_geometry
        """int64[B]: world.geometry index of each sphere body."""
        self.obstacle_geometry = obstacle_geometry
        """int64[K]: world.geometry index of each obstacle."""
        self.pair_table = pair_table
        """int64[2, B, M]: world collision pair of a hit (kind & 1, a, b) (-1: none); None: unknown."""
        joints = checker.robot.joints
        self._convert = bool(joints.continuous.any())
        self.scans = not self._convert and pair_table is not None
        self._hit_q = np.empty((1, checker.nv))
        self._cap = len(checker._hits)

    def _hit(self, q: np.ndarray, rows: np.ndarray, next_position: int, complete: bool | None = None) -> SphereHit:
        if complete is None:
            complete = len(rows) < self._cap
        if len(rows) > _FEW_ROWS:
            kind = rows[:, 0]
            if (kind == HIT_CERTAIN).any():
                return SphereHit(q, [], _NO_PAIRS, complete, True, next_position)
            ids = self.pair_table[kind & 1, rows[:, 1], rows[:, 2]].tolist()
            contained = rows[(kind == HIT_INSIDE) | (kind == HIT_SELF_INSIDE)]
        else:  # the usual handful of rows: Python ints cost less than numpy's per-call overhead
            table, ids, inside = self.pair_table, [], []
            for kind, a, b in rows.tolist():
                if kind == HIT_CERTAIN:
                    return SphereHit(q, [], _NO_PAIRS, complete, True, next_position)
                ids.append(int(table[kind & 1, a, b]))
                if kind == HIT_INSIDE or kind == HIT_SELF_INSIDE:
                    inside.append((kind, a, b))
            contained = np.array(inside, np.int64).reshape(-1, 3)
        cpairs = np.array(self.geometry_pairs(contained), np.int64).reshape(-1, 2) if len(contained) else _NO_PAIRS
        return SphereHit(q, ids, cpairs, complete, False, next_position)

    def polyline_hits(self, rows_q: np.ndarray, max_step_rad: float, include_first: bool, start: int,
                      max_hits: int) -> tuple[list[SphereHit], int]:
        """Scans the polyline through ``rows_q[m, nq]`` (order and step as :meth:`SphereChecker.scan`)
        from position ``start``: up to ``max_hits`` hit states, in checking order, and the
        position after the last one (the polyline's end when fewer were found). For polylines
        expected free (a timed path), where most hits are near misses the exact check clears:
        one compiled call instead of one per hit."""
        c = self.checker
        w = np.ascontiguousarray(rows_q, np.float64)
        hit_q = np.empty((max_hits, c.nv))
        positions = np.empty(max_hits, np.int64)
        nxt, n_states, n_rows, _total = flat.scan_polyline_flat(
            *c._flat, w, float(max_step_rad), include_first, start, max_hits, UNTIL_CERTAIN, hit_q, c._hits, positions,
            c._row_state)
        rows, owner = c._hits[:n_rows], c._row_state[:n_rows]
        complete = n_rows < self._cap  # an overflow may have cut any of the states' rows short
        return [self._hit(hit_q[k].copy(), rows[owner == k], int(positions[k]) + 1, complete)
                for k in range(n_states)], int(nxt)

    def bound_state_hit(self, row: np.ndarray) -> Callable[[], SphereHit | None]:
        """The hit of whatever state ``row`` (float64[nq], contiguous, the caller's buffer) holds
        when called (None when certainly free), with the kernel and its arguments bound once:
        the planner's callbacks write each state into ``row`` and call this (~100 times per plan)."""
        c = self.checker
        args = (*c._flat, row, c._hits, c._flag1, c._row_state)
        kernel = entry_point(flat.state_hits_flat, args)
        hits, hit = c._hits, self._hit

        def state_hit() -> SphereHit | None:
            n = kernel(*args)
            if n == 0:
                return None
            return CERTAIN_STATE if n < 0 else hit(row.copy(), hits[:n], 1)

        return state_hit

    def bound_edge_hit(self, rows: np.ndarray) -> Callable[[float, int], SphereHit | None]:
        """``(step_rad, start) ->`` the first hit, from position ``start``, on the motion from
        ``rows[0]`` (excluded) to ``rows[1]`` (float64[2, nq], the caller's buffer), bound like
        :meth:`bound_state_hit`; None when the rest is certainly free. A hit that proves
        contact comes back as :data:`CERTAIN_STATE`, without its state."""
        c = self.checker
        head, hit_q, hits, tail = c._flat, self._hit_q, c._hits, (c._position1, c._row_state)
        kernel = entry_point(flat.scan_polyline_flat, (*head, rows, 0.0, False, 0, 1, UNTIL_CERTAIN, hit_q, hits, *tail))
        hit = self._hit

        def edge_hit(step_rad: float, start: int) -> SphereHit | None:
            nxt, n_states, n_rows, _total = kernel(*head, rows, step_rad, False, start, 1, UNTIL_CERTAIN, hit_q, hits,
                                                   *tail)
            if n_states == 0:
                return None
            if hits[n_rows - 1, 0] == HIT_CERTAIN:  # UNTIL_CERTAIN: a certain row is its state's last
                return CERTAIN_STATE
            return hit(hit_q[0].copy(), hits[:n_rows], nxt)

        return edge_hit

    def first_state_hit(self, q_full: np.ndarray, start: int = 0) -> SphereHit | None:
        """The first of the states ``q_full[start:]`` (independent, no interpolation) whose
        spheres hit; ``next_position`` is the index after it. None when all are certainly free."""
        c = self.checker
        q = np.ascontiguousarray(q_full[start:], np.float64)
        if len(q) == 0:
            return None
        flags, _hit_state, n = flat.check_states_flat(*c._flat, q, UNTIL_CERTAIN, True, c._hits)
        hit = np.flatnonzero(flags)
        if len(hit) == 0:
            return None
        i = int(hit[0])
        return self._hit(q[i].copy(), c._hits[:n], start + i + 1)

    def dofs(self, q_full: np.ndarray) -> np.ndarray:
        q = np.asarray(q_full, np.float64)
        return dof_from_pinocchio_q(self.checker.robot.joints, q) if self._convert else q

    def certainly_free(self, q_full: np.ndarray) -> np.ndarray:
        """True where no sphere of any checked pair touches (the mesh check can be skipped)."""
        q = self.dofs(q_full).reshape(-1, self.checker.nv)
        return ~self.checker.states_maybe_colliding(q, all_pairs=False).maybe_colliding

    def geometry_pairs(self, hits: np.ndarray) -> list[tuple[int, int]]:
        """world.geometry index pairs of hit rows (kind, a, b) from the checker."""
        out = []
        for kind, a, b in np.asarray(hits).reshape(-1, 3):
            other = self.obstacle_geometry[b] if kind in (0, 2, 4) else self.body_geometry[b]
            out.append((int(self.body_geometry[a]), int(other)))
        return out


_NO_PAIRS = np.zeros((0, 2), np.int64)
CERTAIN_STATE = SphereHit(np.zeros(0), [], _NO_PAIRS, True, True, 1)
"""What the bound scans return for a state that certainly collides: the verdict alone (its
``q`` is empty), since nothing is left to check there."""
_FEW_ROWS = 8
"""Up to this many hit rows are turned into pair ids in plain Python (most hits have 1-3)."""


class SpherePrefilterFactory:
    """``factory(kinematics, world) -> SpherePrefilter | None`` for ``Core(prefilter_factory=...)``.

    None (no prefilter, meshes decide everything) when the world holds a geometry the sphere
    checker cannot bound, or a joint type it cannot move.
    """

    def __init__(self, params: TreeParams | None = None, cache_dir: str | None = None,
                 table_step_rad: float | None = 0.02) -> None:
        self.params = params or TreeParams()
        self.cache_dir = cache_dir
        self.table_step_rad = table_step_rad
        """Grid step of the self-pair distance tables (None: no tables, spheres only)."""
        self._robot_bodies: dict[tuple[int, str], tuple[BodyTree, Hull]] = {}
        self._tables: dict[tuple[tuple[int, int], ...], list[PairTable]] = {}
        self._robot_parts: LruCache[tuple, tuple[Any, tuple[np.ndarray, ...]]] = LruCache(ROBOT_PARTS_KEPT)
        self._layouts: LruCache[tuple, _Layout] = LruCache(LAYOUTS_KEPT)
        self.last_error: str | None = None
        """Why the last call returned None."""

    def _body(self, index: int, obj: pin.GeometryObject, robot: bool) -> tuple[BodyTree, Hull]:
        """Sphere tree and hull of one body; the robot's are kept (every scene has them)."""
        if not robot:
            return tree_for(obj.geometry, self.params, self.cache_dir), hull_of(obj.geometry)
        key = (index, obj.name)
        body = self._robot_bodies.get(key)
        if body is None:
            body = self._robot_bodies[key] = (tree_for(obj.geometry, self.params, self.cache_dir),
                                              hull_of(obj.geometry))
        return body

    def __call__(self, kinematics: Any, world: Any) -> SpherePrefilter | None:
        try:
            return self.build(kinematics.model, world.geometry, int(world.robot_bodies), world.pair_array)
        except (UnsupportedObstacle, UnsupportedGeometry, ValueError) as e:
            self.last_error = str(e)
            return None

    def _pair_tables(self, model: pin.Model, geometry: pin.GeometryModel, n_meshes: int,
                     pairs: list[tuple[int, int]]) -> list[PairTable]:
        mesh_pairs = tuple(sorted(p for p in pairs if p[0] < n_meshes and p[1] < n_meshes))
        if self.table_step_rad is None or not mesh_pairs:
            return []
        tables = self._tables.get(mesh_pairs)
        if tables is None:
            robot_only = pin.GeometryModel()
            for k in range(n_meshes):
                robot_only.addGeometryObject(geometry.geometryObjects[k].copy())
            tables = self._tables[mesh_pairs] = build_pair_tables(
                model, robot_only, mesh_pairs, self.table_step_rad, self.cache_dir)
        return tables

    def build(self, model: pin.Model, geometry: pin.GeometryModel, n_meshes: int,
              pair_array: np.ndarray) -> SpherePrefilter:
        """``geometry`` as the core's World lays it out: ``n_meshes`` robot meshes, their
        ``n_meshes`` hulls, then world objects and attached objects (any order);
        ``pair_array`` its collision pairs as rows (``World.pair_array``)."""
        n_robot = 2 * n_meshes
        objects = geometry.geometryObjects
        ngeoms = geometry.ngeoms
        pairs = np.asarray(pair_array, np.int64).reshape(-1, 2)
        moving = np.zeros(ngeoms, bool)
        moving[:n_robot] = True
        for g in range(n_robot, ngeoms):
            moving[g] = objects[g].parentJoint != 0
        # Scenes whose objects move but stay the same set share everything but the obstacles
        # (~0.2 ms of numpy bookkeeping per new scene; agents and MBM resend such worlds).
        key = (id(model), n_meshes, moving.tobytes(), pairs.tobytes())
        layout = self._layouts.get(key)
        if layout is None:
            layout = self._layout(model, geometry, n_meshes, pairs, moving)
            if layout.robot_part is not None:  # robot bodies only: nothing here depends on the scene's shapes
                self._layouts.put(key, layout)
        obstacles: list[Obstacle] = [obstacle_from_coal(objects[g].geometry, objects[g].placement.homogeneous)
                                     for g in layout.obstacle_ids.tolist()]
        if layout.robot_part is not None:
            robot, part = layout.robot_part
            checker = SphereChecker(robot, layout.self_pairs, obstacles, layout.allowed, robot_part=part,
                                    masks=layout.masks)
        else:
            ids = layout.bodies.tolist()
            trees, hulls = zip(*(self._body(g, objects[g], g < n_robot) for g in ids), strict=True)
            robot = pack_bodies(model, [objects[g] for g in ids], ids, trees, self.params, hulls)
            tables = self._pair_tables(model, geometry, n_meshes, [tuple(p) for p in pairs.tolist()])
            checker = SphereChecker(robot, layout.self_pairs, obstacles, layout.allowed, tables)
        return SpherePrefilter(checker, layout.bodies, layout.obstacle_ids, layout.pair_table)

    def _layout(self, model: pin.Model, geometry: pin.GeometryModel, n_meshes: int, pairs: np.ndarray,
                moving: np.ndarray) -> _Layout:
        """Which bodies get trees, which objects are obstacles, and how hits map to pairs."""
        n_robot = 2 * n_meshes
        objects = geometry.geometryObjects
        ngeoms = geometry.ngeoms
        moving = moving.copy()
        for i, j in pairs[~moving[pairs[:, 0]] & ~moving[pairs[:, 1]]].tolist():
            if not moving[i] and not moving[j]:
                moving[i] = True  # two fixed world objects: give one a tree, the pair stays checked
        # Pair bookkeeping as array operations: a scene has ~100 pairs, and per-pair Python
        # loops cost ~0.1 ms of every plan whose scene is new.
        bodies = np.flatnonzero(moving)
        body_of = np.full(ngeoms, -1, np.int64)
        body_of[bodies] = np.arange(len(bodies))
        first_moves, second_moves = moving[pairs[:, 0]], moving[pairs[:, 1]]
        mixed = first_moves != second_moves
        moved = np.where(first_moves, pairs[:, 0], pairs[:, 1])[mixed]
        fixed = np.where(first_moves, pairs[:, 1], pairs[:, 0])[mixed]
        obstacle_ids = np.unique(fixed)
        obstacle_of = np.full(ngeoms, -1, np.int64)
        obstacle_of[obstacle_ids] = np.arange(len(obstacle_ids))
        self_pairs = body_of[pairs[first_moves & second_moves]]
        checked = np.zeros((len(obstacle_ids), len(bodies)), bool)
        checked[obstacle_of[fixed], body_of[moved]] = True
        allowed = np.argwhere(~checked)
        robot_part = None
        if bodies[-1] < n_robot:  # robot bodies only: the same GeometryObjects in every scene
            key = (id(model), bodies.tobytes(), self_pairs.tobytes())
            robot_part = self._robot_parts.get(key)
            if robot_part is None:
                ids = bodies.tolist()
                trees, hulls = zip(*(self._body(g, objects[g], True) for g in ids), strict=True)
                robot = pack_bodies(model, [objects[g] for g in ids], ids, trees, self.params, hulls)
                tables = self._pair_tables(model, geometry, n_meshes, [tuple(p) for p in pairs.tolist()])
                part = SphereChecker(robot, self_pairs, [], [], tables).robot_part
                robot_part = (robot, part)
                self._robot_parts.put(key, robot_part)
        return _Layout(bodies, obstacle_ids, self_pairs, allowed, robot_part,
                       _pair_table(ngeoms, pairs, bodies, obstacle_ids),
                       None if robot_part is None else allowed_masks(len(obstacle_ids), robot_part[0].n_bodies, allowed))


@dataclass(frozen=True, slots=True)
class _Layout:
    """What a prefilter needs from a scene's structure (its bodies and pairs), not its shapes."""

    bodies: np.ndarray
    obstacle_ids: np.ndarray
    self_pairs: np.ndarray
    allowed: np.ndarray
    robot_part: tuple[Any, tuple[np.ndarray, ...]] | None
    """The packed robot and its flat arrays; None when an attached object has a tree (per scene)."""
    pair_table: np.ndarray
    masks: tuple[np.ndarray, np.ndarray] | None
    """:func:`~.checker.allowed_masks` of the obstacles and ``allowed`` (with ``robot_part``)."""


def _pair_table(ngeoms: int, pairs: np.ndarray, bodies: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """int64[2, B, M]: [0, body, obstacle] and [1, body, body] -> collision pair index, -1 if none."""
    index = np.full((ngeoms, ngeoms), -1, np.int64)
    if len(pairs):
        k = np.arange(len(pairs))
        index[pairs[:, 0], pairs[:, 1]] = k
        index[pairs[:, 1], pairs[:, 0]] = k
    m = max(len(bodies), len(obstacles), 1)
    table = np.full((2, len(bodies), m), -1, np.int64)
    if len(obstacles):
        table[0, :, : len(obstacles)] = index[np.ix_(bodies, obstacles)]
    table[1, :, : len(bodies)] = index[np.ix_(bodies, bodies)]
    return table
