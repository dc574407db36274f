"""SphereChecker: the per-scene facade the planning core calls in front of its mesh checks.

Answers are *conservative*: "clear" means the robot's collision geometry certainly does not
touch the obstacles nor the checked body pairs; a hit means "maybe" and comes with the
(kind, a, b) rows that the exact (coal) check must confirm.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import flat
from . import kernels as k
from .obstacles import Obstacle, pack_obstacles
from .pair_tables import PairTable, pack_tables
from .robot import RobotSpheres

HIT_OBSTACLE, HIT_SELF, HIT_INSIDE, HIT_SELF_INSIDE, HIT_CERTAIN = (
    k.HIT_OBSTACLE, k.HIT_SELF, k.HIT_INSIDE, k.HIT_SELF_INSIDE, k.HIT_CERTAIN)
ALL_ROWS, FIRST_ROW, UNTIL_CERTAIN = k.ALL_ROWS, k.FIRST_ROW, k.UNTIL_CERTAIN

ConfirmCollision = Callable[[np.ndarray, np.ndarray], bool]
"""``confirm(dof, hits) -> True if the state really collides``; ``hits`` int64[h, 3] rows
(kind, a, b) (see :mod:`.kernels`); the exact check need only look at those pairs."""


@dataclass(frozen=True, slots=True)
class StatesResult:
    maybe_colliding: np.ndarray
    """bool[n]: the spheres hit at this state (False = certainly free)."""
    hits: np.ndarray
    """int64[h, 3]: rows (kind, a, b)."""
    hit_state: np.ndarray
    """int64[h]: the state index of each row of ``hits``."""

    def hits_of(self, state: int) -> np.ndarray:
        return self.hits[self.hit_state == state]


@dataclass(frozen=True, slots=True)
class ScanResult:
    """One stretch of a polyline scan (states in checking order)."""

    next_position: int
    """Position to resume from (== total when the whole polyline was scanned)."""
    total: int
    """Number of states the polyline has at this step."""
    states: np.ndarray
    """float64[m, nv]: the states whose spheres hit, in checking order."""
    positions: np.ndarray
    """int64[m]: their positions in checking order."""
    hits: np.ndarray
    """int64[h, 3]."""
    hit_state: np.ndarray
    """int64[h]: index into ``states`` of each row of ``hits``."""

    @property
    def clear(self) -> bool:
        return len(self.states) == 0


def allowed_masks(n_obstacles: int, n_bodies: int, allowed: Sequence[tuple[int, int]] | np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(uint8[max(K, 1), B] 1 where obstacle k is checked against body b, uint8[B] 1 where a body
    meets any obstacle) for K obstacles with ``allowed`` (obstacle, body) pairs never reported."""
    mask = np.ones((max(n_obstacles, 1), n_bodies), np.uint8)
    allowed_rows = np.asarray(allowed, np.int64).reshape(-1, 2)
    mask[allowed_rows[:, 0], allowed_rows[:, 1]] = 0
    if not n_obstacles:
        mask[:] = 0
    return mask, np.ascontiguousarray(mask.any(axis=0).astype(np.uint8))


class SphereChecker:
    """Conservative sphere checks of one robot against one scene.

    ``self_pairs``: body index pairs (geometry-object indices of the GeometryModel the robot
    spheres were built from) to check for self-collision — the enabled pairs after the SRDF.
    ``obstacles``: world shapes in the base frame. ``allowed``: (obstacle index, body index)
    pairs never reported (MoveIt allowed collisions, attachment touch links). ``pair_tables``
    (:func:`.pair_tables.build_pair_tables`, by geometry index) prove some self pairs apart
    before their spheres are tried.
    States are dof vectors (:mod:`.kinematics`): radians / metres, Pinocchio velocity order.
    """

    def __init__(
        self,
        robot: RobotSpheres,
        self_pairs: Sequence[tuple[int, int]] | np.ndarray,
        obstacles: Sequence[Obstacle],
        allowed: Sequence[tuple[int, int]] | np.ndarray = (),
        pair_tables: Sequence[PairTable] = (),
        max_hits: int = 256,
        robot_part: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
        masks: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """``robot_part``: :meth:`robot_part` of a checker with the same robot, self pairs and
        tables (it only depends on those), to skip packing them again. ``masks``:
        :func:`allowed_masks` of these obstacles' count and ``allowed``, when the caller keeps them."""
        self.robot = robot
        j = robot.joints
        self._r = k.PackedRobot(
            j.parent, j.kind, j.axis, j.placement, j.dof_index, robot.body_joint, robot.body_placement,
            robot.body_root, robot.node_center, robot.node_radius, robot.node_first_child,
            robot.node_n_children, robot.grid_origin, robot.grid_cell_m, robot.grid_dims,
            robot.grid_offset, robot.grid_cells, robot.body_point, robot.hull_first, robot.hull_count,
            robot.hull_vertex, robot.face_first, robot.face_count, robot.face_plane, robot.body_source,
        )
        pairs = np.asarray(self_pairs, np.int64).reshape(-1, 2)
        if len(pairs) and (pairs.min() < 0 or pairs.max() >= robot.n_bodies):
            raise ValueError(f"self pair body index out of range 0..{robot.n_bodies - 1}")
        self._pairs = np.ascontiguousarray(pairs)
        if robot_part is None:
            tables = pack_tables(pair_tables, self._pairs, robot.geometry_index)
            scratch = k.scratch_arrays(len(j.parent), robot.n_bodies, j.nv)
            robot_part = flat.pack(flat.robot_part_arrays(self._r, tables, self._pairs, scratch))
        self.robot_part = robot_part
        self._o = pack_obstacles(obstacles)
        self._mask, self._active = masks if masks is not None else allowed_masks(len(obstacles), robot.n_bodies,
                                                                                 allowed)
        self._hits = np.zeros((max_hits, 3), np.int64)
        self._row_state = np.zeros(max_hits, np.int64)
        """Hit state of each row of ``_hits`` (scans fill it; reused, like ``_hits``)."""
        self._position1 = np.zeros(1, np.int64)
        """Position of the hit state of a scan that stops at its first one."""
        self._flag1 = np.zeros(1, np.uint8)
        """Whether the one state of a single-state check hit."""
        # one set of buffers for all kernel calls: a few arguments keep numba's dispatch cheap
        self._flat = robot_part + flat.pack(flat.scene_part_arrays(self._o, self._mask, self._active))
        self.nv = j.nv

    def _dofs(self, q: np.ndarray) -> np.ndarray:
        q = np.ascontiguousarray(q, dtype=np.float64)
        if q.shape[-1] != self.nv:
            raise ValueError(f"states need {self.nv} values (dof order), got {q.shape[-1]}")
        return q

    # ---- states -------------------------------------------------------------------------
    def state_hits(self, q: np.ndarray) -> np.ndarray:
        """Hit rows int64[h, 3] (kind, a, b) of one state; empty = certainly free."""
        result = self.states_maybe_colliding(self._dofs(q)[None, :])
        return result.hits

    def states_maybe_colliding(self, states: np.ndarray, stop_at_first: bool = False,
                               all_pairs: bool = True) -> StatesResult:
        """Checks states[n, nv] in one compiled call. ``stop_at_first``: return at the first
        state whose spheres hit (later states are reported False, unchecked). ``all_pairs``
        False: one hit row per state is enough (cheaper when only a yes/no is needed)."""
        dofs = self._dofs(states).reshape(-1, self.nv)
        rows = ALL_ROWS if all_pairs else FIRST_ROW
        flags, hit_state, n = flat.check_states_flat(*self._flat, dofs, rows, stop_at_first, self._hits)
        return StatesResult(flags.astype(bool), self._hits[:n].copy(), hit_state[:n].copy())

    def first_maybe_colliding(self, states: np.ndarray) -> int:
        """Index of the first state whose spheres hit, -1 if all are certainly free."""
        r = self.states_maybe_colliding(states, stop_at_first=True, all_pairs=False)
        hit = np.flatnonzero(r.maybe_colliding)
        return int(hit[0]) if len(hit) else -1

    # ---- edges and polylines ------------------------------------------------------------
    def scan(self, waypoints: np.ndarray, max_step_rad: float, include_first: bool = False,
             start: int = 0, max_hit_states: int = 1) -> ScanResult:
        """Scans the polyline through waypoints[m, nv] (linear between rows, every dof moving
        at most ``max_step_rad`` between checked states) in checking order: waypoint 0 if
        ``include_first``, then per segment its end, then its interior middle first. Stops
        after ``max_hit_states`` states whose spheres hit."""
        if not max_step_rad > 0:
            raise ValueError("max_step_rad must be > 0")
        w = self._dofs(waypoints).reshape(-1, self.nv)
        hit_q = np.empty((max_hit_states, self.nv))
        positions = np.empty(max_hit_states, np.int64)
        nxt, n_states, n_rows, total = flat.scan_polyline_flat(
            *self._flat, w, float(max_step_rad), include_first, start, max_hit_states, ALL_ROWS, hit_q, self._hits,
            positions, self._row_state)
        return ScanResult(int(nxt), int(total), hit_q[:n_states].copy(), positions[:n_states].copy(),
                          self._hits[:n_rows].copy(), self._row_state[:n_rows].copy())

    def edge_clear(self, qa: np.ndarray, qb: np.ndarray, max_step_rad: float, include_start: bool = False) -> ScanResult:
        """Scans the straight edge qa -> qb; ``.clear`` True means certainly free (qb included,
        qa only with ``include_start``). Otherwise ``.states[0]`` is the first state (bisection
        order) the exact check must confirm, ``.hits`` its pairs, ``.next_position`` where to
        resume with :meth:`scan` if the exact check clears it."""
        return self.scan(np.stack([self._dofs(qa), self._dofs(qb)]), max_step_rad, include_start)

    def polyline_valid(self, waypoints: np.ndarray, max_step_rad: float, confirm: ConfirmCollision,
                       include_first: bool = False) -> tuple[bool, np.ndarray | None]:
        """Whether the polyline is collision-free at this step: every sphere hit is handed to
        ``confirm`` (the exact check) in checking order, stopping at the first confirmed one.
        Returns (valid, first colliding state or None)."""
        position = 0
        while True:
            r = self.scan(waypoints, max_step_rad, include_first, position, 1)
            if r.clear:
                return True, None
            if confirm(r.states[0], r.hits):
                return False, r.states[0]
            position = r.next_position

    def motion_valid(self, qa: np.ndarray, qb: np.ndarray, max_step_rad: float, confirm: ConfirmCollision) -> bool:
        """OMPL ``checkMotion(s1, s2)``: qa assumed valid, qb and the interior checked."""
        return self.polyline_valid(np.stack([self._dofs(qa), self._dofs(qb)]), max_step_rad, confirm)[0]
