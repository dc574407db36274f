"""Collision answers for one (scene, group, start state): states, edges, and who collides.

What "collision-free" means here (the guarantee every returned trajectory carries)
------------------------------------------------------------------------------------
A motion between two group states ``qa -> qb`` (straight in joint space) is collision-free
when every state on it at a joint-space spacing of at most ``MAX_JOINT_STEP_RAD`` = 0.01 rad
in every joint (L-infinity), plus ``qb`` itself, is free of contact between the checked pairs
(:mod:`.scene_geometry`): link meshes against each other, link convex hulls against world
objects, attached objects against both, where bodies closer than ``EXACT_MARGIN_M`` (50 um)
count as touching. (Every state is first checked with hulls for the self pairs too; only
states where hulls touch are decided by the meshes.) The check is discrete: between two checked states no
point of the robot moves further than ``0.01 rad x sum_i r_i`` where ``r_i`` is the largest
distance of any collision vertex from joint ``i`` (reported per group as
``Checker.max_point_step_m``); a contact thinner than that could in principle hide between
samples. States are checked in bisection order (middle first), which finds collisions early.
A planner may ask for coarser, tentative motion checks (:meth:`Checker.tentative_motions`);
``path_valid`` and the gate always check at MAX_JOINT_STEP_RAD, so the guarantee is unchanged.

The narrow interface (``state_valid``, ``motion_valid``, ``first_collision``, ``path_valid``)
is all the planner, the IK and the gate see; OMPL's callbacks reach the same two checks through
:class:`RowChecks` (rows they write states into, for speed). A conservative prefilter (e.g. a sphere tree
that can prove states free faster than meshes) plugs in through :class:`Prefilter`: states it
proves free skip the mesh check; everything else is still decided by the meshes. A
:class:`ScanningPrefilter` goes further: it walks whole edges and polylines itself (one
compiled call per stretch) and names the pairs that may touch at each state it cannot clear;
the exact check then looks at just those pairs of ``world.geometry`` (a state is free when none
of them touches, because the prefilter reports every pair that might). A containment hit (one
body possibly inside another) counts as a collision unless both shapes are solids for coal.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache, cached_property
from typing import Any, Protocol

import coal
import numpy as np
import pinocchio as pin

from .model import Group, Kinematics
from .scene_geometry import World

MAX_JOINT_STEP_RAD = 0.01
"""Largest joint change (any joint, radians) between two states checked along a motion."""
EXACT_MARGIN_M = 5e-5
"""The exact (coal) check reports contact below this distance, not only at overlap. Near a
graze, GJK answers to its tolerance (1e-6 m) and its answer can flip between two calls on the
same state (seen: a hull 2 um into a cylinder passed the gate once, failed it the next
time, and the referee's meshes touched there). The sphere trees prove a distance above
their 1e-4 m margin, so a state they clear is clear at this margin too."""
PATH_HIT_BATCH = 16
"""Prefilter hits taken per scan of a whole path: a timed path hugging an obstacle has ~25 near
misses (sphere hit, exact check clear) per gate check here; a path rarely collides."""


class Prefilter(Protocol):
    """A conservative fast test: ``True`` only for states that are certainly collision-free."""

    def certainly_free(self, q_full: np.ndarray) -> np.ndarray:
        """``q_full``: (N, nq) full model states; returns a bool array of length N."""
        ...


class PrefilterHit(Protocol):
    q: np.ndarray
    """(nq,) the state the prefilter cannot clear."""
    pair_ids: Sequence[int]
    """world.geometry collision pairs that may touch there (every such pair, if ``complete``;
    -1 for a pair the world does not list, which counts as a collision)."""
    contained_pairs: np.ndarray
    """(c, 2) world.geometry index pairs that may overlap by containment, invisible to coal
    unless both shapes are solids for it (primitives, hulls) rather than surfaces (meshes)."""
    complete: bool
    certain: bool
    """The prefilter proved a contact (a convex body's vertex inside an exact solid): no check needed."""
    next_position: int


class ScanningPrefilter(Prefilter, Protocol):
    """A prefilter that scans polylines and state batches itself, stopping at each state it cannot clear."""

    scans: bool
    """False: only ``certainly_free`` is usable (the scans' state coordinates differ from q)."""

    def polyline_hits(self, rows_q: np.ndarray, max_step_rad: float, include_first: bool, start: int,
                      max_hits: int) -> tuple[list[PrefilterHit], int]:
        """The polyline through rows (linear between them, states <= max_step_rad apart per
        joint; row 0 if ``include_first``, then per segment its end, then its interior middle
        first) from position ``start``: up to ``max_hits`` hits in order, and the position
        after the last."""
        ...

    def first_state_hit(self, q_full: np.ndarray, start: int = 0) -> PrefilterHit | None:
        """The first of the states ``q_full[start:]`` the prefilter cannot clear."""
        ...

    def bound_state_hit(self, row: np.ndarray) -> Callable[[], PrefilterHit | None]:
        """The hit of the state in the caller's buffer (nq,) at each call; None when clear.
        A ``certain`` hit may leave ``q`` empty."""
        ...

    def bound_edge_hit(self, rows: np.ndarray) -> Callable[[float, int], PrefilterHit | None]:
        """``(step_rad, start) ->`` the first hit from position ``start`` on the motion
        ``rows[0] -> rows[1]`` (the caller's (2, nq) buffer; row 0 excluded); None when clear."""
        ...


@cache
def bisection_order(n: int) -> np.ndarray:
    """Sample indices 1..n of an edge cut into n steps: interior ones middle first, n last."""
    order: list[int] = []
    queue = [(0, n)]
    head = 0
    while head < len(queue):
        a, b = queue[head]
        head += 1
        if b - a <= 1:
            continue
        m = (a + b) // 2
        order.append(m)
        queue += [(a, m), (m, b)]
    order.append(n)
    return np.array(order, dtype=np.int64)


def edge_states(qa: np.ndarray, qb: np.ndarray, max_step: float = MAX_JOINT_STEP_RAD) -> np.ndarray:
    """States after qa up to and including qb, spaced <= max_step per joint, in bisection order."""
    n = max(1, int(np.ceil(np.max(np.abs(qb - qa)) / max_step - 1e-12)))
    t = bisection_order(n) / n
    return qa[None, :] + t[:, None] * (qb - qa)[None, :]


@dataclass(frozen=True, slots=True)
class RowChecks:
    """:meth:`Checker.row_checks`: write a state's group values into ``state_row[columns]``
    (or a motion's ends into ``edge_rows[0 | 1, columns]``), then call the check. The checks
    hold their checker weakly: they raise ``ReferenceError`` once it is gone."""

    state_row: np.ndarray
    """float64[nq]: a full state; its columns outside the group hold ``q_fixed``."""
    edge_rows: np.ndarray
    """float64[2, nq]: a motion's two ends, likewise."""
    columns: np.ndarray
    """int64[dof]: the group's columns in those rows."""
    state_valid: Callable[[], bool]
    """:meth:`Checker.state_valid` of ``state_row``."""
    motion_valid: Callable[[], bool]
    """:meth:`Checker.motion_valid` from ``edge_rows[0]`` (assumed checked) to ``edge_rows[1]``."""


def row_checks_of(checker: Any) -> RowChecks:
    """:attr:`Checker.row_checks`, or row checks through the narrow interface (``group``,
    ``state_valid``, ``motion_valid``) of anything else: a wrapper such as
    :class:`~.constraints.ConstrainedChecker` adds tests that its inner checker's rows skip."""
    if isinstance(checker, Checker):
        return checker.row_checks
    dof = checker.group.dof
    state_row, edge_rows = np.zeros(dof), np.zeros((2, dof))
    me = weakref.proxy(checker)  # the planner keeps these per checker (see Checker.row_checks)
    return RowChecks(state_row, edge_rows, np.arange(dof), lambda: me.state_valid(state_row),
                     lambda: me.motion_valid(edge_rows[0], edge_rows[1]))


class Checker:
    """Collision checks in the group's coordinates; joints outside the group stay at ``q_fixed``."""

    def __init__(self, kin: Kinematics, world: World, group: Group, q_fixed: np.ndarray,
                 prefilter: Prefilter | None = None, data: pin.Data | None = None) -> None:
        """``data``: a ``pin.Data`` of ``kin.model`` to work in, shared with other checkers of the
        same thread (every use runs forward kinematics first); a new one when None."""
        self._kin = kin
        self.model = kin.model
        self.world = world
        self.group = group
        idx = np.asarray(group.q_index)
        contiguous = len(idx) > 0 and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx)))
        self._cols: slice | np.ndarray = slice(int(idx[0]), int(idx[0]) + len(idx)) if contiguous else idx
        """The group's columns of a full state (a slice when contiguous: cheaper to assign)."""
        self.q_fixed = q_fixed
        self.prefilter = prefilter
        self._scanner: Any = prefilter if getattr(prefilter, "scans", False) else None
        self._data = self.model.createData() if data is None else data
        # Built now although 14 % of MBM plans never use it: it is the scene's setup, and built
        # lazily its ~0.15 ms landed in whichever stage first needed an exact check.
        self._gdata = _exact_data(world.geometry)
        self._motion_step_rad = MAX_JOINT_STEP_RAD

    @property
    def q_fixed(self) -> np.ndarray:
        """Full state whose joints outside the group are used for every check (radians / metres)."""
        return self._q_fixed

    @q_fixed.setter
    def q_fixed(self, q: np.ndarray) -> None:
        self._q_fixed = np.array(q, dtype=float)
        if getattr(self, "_state_row", None) is None:
            self._edge_rows = np.stack([self._q_fixed, self._q_fixed])
            self._state_row = self._q_fixed.copy()
        else:  # in place: the callbacks of :meth:`row_checks` hold these buffers
            self._edge_rows[:] = self._q_fixed
            self._state_row[:] = self._q_fixed

    @contextmanager
    def tentative_motions(self, step_rad: float) -> Iterator[None]:
        """Inside the block, ``motion_valid`` checks states ``step_rad`` apart: a tentative answer
        (a contact thinner than the larger step may hide between states) for a planner whose
        result is checked at MAX_JOINT_STEP_RAD before anything is returned."""
        previous, self._motion_step_rad = self._motion_step_rad, max(step_rad, MAX_JOINT_STEP_RAD)
        try:
            yield
        finally:
            self._motion_step_rad = previous

    @cached_property
    def max_point_step_m(self) -> float:
        """Largest distance (metres) a collision point moves between two checked states."""
        return max_point_step(self._kin, self.world, self.group) * MAX_JOINT_STEP_RAD

    # Mesh-only machinery, built on first use (a scanning prefilter rarely needs it).
    @cached_property
    def _manager(self) -> Any:
        return pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.model, self.world.geometry, self._gdata)

    @cached_property
    def _fast_manager(self) -> Any:
        self._fast_gdata = _exact_data(self.world.fast)
        return pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.model, self.world.fast, self._fast_gdata)

    @cached_property
    def _fast_pool(self) -> Any:
        return pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(self.model, self.world.fast, 1)

    @cached_property
    def _solid(self) -> np.ndarray:
        """Per geometry object: coal treats it as a solid (primitives, hulls), not a surface (BVH meshes)."""
        return np.array([not isinstance(o.geometry, coal.BVHModelBase)
                         for o in self.world.geometry.geometryObjects], dtype=bool)

    def full(self, q_group: np.ndarray) -> np.ndarray:
        q = self.q_fixed.copy()
        q[self.group.q_index] = q_group
        return q

    def _full_batch(self, qs: np.ndarray) -> np.ndarray:
        out = np.repeat(self.q_fixed[None, :], len(qs), axis=0)
        out[:, self.group.q_index] = qs
        return out

    # -- exact answers ------------------------------------------------------------------------
    def _mesh_collides(self, q_full: np.ndarray) -> bool:
        """Every checked pair at one full state (hulls first, meshes where hulls touch)."""
        if not pin.computeCollisions(self.model, self._data, self._fast_manager, q_full, True):
            return False
        return pin.computeCollisions(self.model, self._data, self._manager, q_full, True)

    def _confirms(self, hit: PrefilterHit) -> bool:
        """Whether a state the prefilter could not clear really collides (exact, on its pairs)."""
        if hit.certain:
            return True
        if not hit.complete:
            return self._mesh_collides(hit.q)
        c = hit.contained_pairs
        if len(c) and not (self._solid[c[:, 0]] & self._solid[c[:, 1]]).all():
            return True
        gm, gd = self.world.geometry, self._gdata
        pin.updateGeometryPlacements(self.model, self._data, gm, gd, hit.q)
        for k in hit.pair_ids:
            if k < 0 or pin.computeCollision(gm, gd, k):
                return True  # k < 0: a pair the world does not list cannot be cleared here
        return False

    def _polyline_valid(self, rows_full: np.ndarray) -> bool:
        """Every state of the polyline through the rows (the first one included) at
        MAX_JOINT_STEP_RAD, taking up to PATH_HIT_BATCH sphere hits per scan."""
        position = 0
        while True:
            hits, position = self._scanner.polyline_hits(rows_full, MAX_JOINT_STEP_RAD, True, position, PATH_HIT_BATCH)
            if not hits:
                return True
            if any(self._confirms(hit) for hit in hits):
                return False

    # -- the interface ------------------------------------------------------------------------
    def state_valid(self, q_group: np.ndarray | Sequence[float]) -> bool:
        if self._scanner is not None:
            self._state_row[self._cols] = q_group
            return self.row_checks.state_valid()
        q = self.full(np.asarray(q_group, dtype=float))
        if self.prefilter is not None and self.prefilter.certainly_free(q[None, :])[0]:
            return True
        return not self._mesh_collides(q)

    def states_valid(self, qs_group: np.ndarray) -> bool:
        """Whether all states (rows) are free; stops at the first collision, in row order."""
        if len(qs_group) == 0:
            return True
        q = self._full_batch(np.asarray(qs_group, dtype=float))
        if self._scanner is not None:
            position = 0
            while True:
                hit = self._scanner.first_state_hit(q, position)
                if hit is None:
                    return True
                if self._confirms(hit):
                    return False
                position = hit.next_position
        if self.prefilter is not None:
            q = q[~self.prefilter.certainly_free(q)]
            if len(q) == 0:
                return True
        # Hulls everywhere first (about twice as fast); each hull hit is decided by the exact model,
        # then the scan resumes after it.
        qt = np.asfortranarray(q.T)
        begin = 0
        while begin < len(q):
            maybe = pin.computeCollisionsInParallel(1, self._fast_pool, qt[:, begin:], True, True)
            hit = np.flatnonzero(maybe)
            if len(hit) == 0:
                return True
            k = begin + int(hit[0])
            if pin.computeCollisions(self.model, self._data, self._manager, q[k], True):
                return False
            begin = k + 1
        return True

    def motion_valid(self, qa: np.ndarray | Sequence[float], qb: np.ndarray | Sequence[float]) -> bool:
        """The straight joint-space motion qa -> qb at MAX_JOINT_STEP_RAD (qa assumed checked;
        a coarser step inside :meth:`tentative_motions`)."""
        if self._scanner is not None:
            rows = self._edge_rows
            rows[0, self._cols] = qa
            rows[1, self._cols] = qb
            return self.row_checks.motion_valid()
        qa, qb = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)
        return self.states_valid(edge_states(qa, qb, self._motion_step_rad))

    @cached_property
    def row_checks(self) -> RowChecks:
        """Buffers a caller writes group states into, and the checks that read them.

        The planner's callbacks copy each OMPL state straight into these rows and call the
        checks (~100 times per plan): no list, no numpy assignment, and the sphere kernels
        bound once. The same answers as :meth:`state_valid` and :meth:`motion_valid`
        (inside :meth:`tentative_motions` too)."""
        state_row, edge_rows = self._state_row, self._edge_rows
        cols = np.asarray(self.group.q_index)
        # The checker keeps these closures: a strong reference back would make a cycle that only
        # the cyclic GC frees, while the core frees retired scenes by reference count after replying.
        me = weakref.proxy(self)
        if self._scanner is None:
            return RowChecks(state_row, edge_rows, cols, lambda: me.state_valid(state_row[cols]),
                             lambda: me.motion_valid(edge_rows[0, cols], edge_rows[1, cols]))
        state_hit = self._scanner.bound_state_hit(state_row)
        edge_hit = self._scanner.bound_edge_hit(edge_rows)

        def state_valid() -> bool:
            hit = state_hit()
            return hit is None or not me._confirms(hit)

        def motion_valid() -> bool:
            step, position = me._motion_step_rad, 0
            while True:
                hit = edge_hit(step, position)
                if hit is None:
                    return True
                if me._confirms(hit):
                    return False
                position = hit.next_position

        return RowChecks(state_row, edge_rows, cols, state_valid, motion_valid)

    def path_valid(self, path: np.ndarray) -> bool:
        """Every straight segment between consecutive rows, and the first row."""
        path = np.asarray(path, dtype=float)
        if self._scanner is not None:
            return self._polyline_valid(self._full_batch(path))
        parts = [path[:1]] + [edge_states(path[i], path[i + 1]) for i in range(len(path) - 1)]
        return self.states_valid(np.concatenate(parts))

    def first_collision(self, q_group: np.ndarray) -> tuple[str, str] | None:
        """The names of one colliding pair of bodies at this state, or None when it is free."""
        q = self.full(np.asarray(q_group, dtype=float))
        gm, gd = self.world.geometry, self._gdata
        pin.computeCollisions(self.model, self._data, gm, gd, q, False)
        for k, res in enumerate(gd.collisionResults):
            if res.isCollision():
                return self.world.pair_names[k]
        return None


def _exact_data(geometry: pin.GeometryModel) -> pin.GeometryData:
    data = pin.GeometryData(geometry)
    n = geometry.ngeoms
    data.setSecurityMargins(geometry, np.full((n, n), EXACT_MARGIN_M), True, True)
    return data


def max_point_step(kin: Kinematics, world: World, group: Group) -> float:
    """sum_i r_i over the group's joints (metres per radian), at the home state's geometry."""
    model = kin.model
    data = model.createData()
    gdata = pin.GeometryData(world.geometry)
    pin.updateGeometryPlacements(model, data, world.geometry, gdata, kin.home)
    total = 0.0
    for qi in group.q_index:
        j = next(j for j in range(1, model.njoints) if model.joints[j].idx_q == qi)
        origin = data.oMi[j].translation
        r = 0.0
        for k, obj in enumerate(world.geometry.geometryObjects):
            if obj.parentJoint == 0 or j not in model.supports[obj.parentJoint]:
                continue
            g = obj.geometry
            center = gdata.oMg[k].act(np.asarray(g.aabb_center))
            r = max(r, float(np.linalg.norm(center - origin)) + float(g.aabb_radius))
        total += r
    return total
