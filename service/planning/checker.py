"""Collision answers for one (scene, group, start state): states, edges, and who collides.

What "collision-free" means here (the guarantee every returned trajectory carries)
------------------------------------------------------------------------------------
A motion between two group states ``qa -> qb`` (straight in joint space) is collision-free
when every state on it at a joint-space spacing of at most ``MAX_JOINT_STEP_RAD`` = 0.01 rad
in every joint (L-infinity), plus ``qb`` itself, is free of contact between the checked pairs
(:mod:`.scene_geometry`): link meshes against each other, link convex hulls against world
objects, attached objects against both. (Every state is first checked with hulls for the self
pairs too; only states where hulls touch are decided by the meshes.) The check is discrete: between two checked states no
point of the robot moves further than ``0.01 rad x sum_i r_i`` where ``r_i`` is the largest
distance of any collision vertex from joint ``i`` (reported per group as
``Checker.max_point_step_m``); a contact thinner than that could in principle hide between
samples. States are checked in bisection order (middle first), which finds collisions early.

The narrow interface (``state_valid``, ``motion_valid``, ``first_collision``, ``path_valid``)
is all the planner, the IK and the gate see. A conservative prefilter (e.g. a sphere tree
that can prove states free faster than meshes) plugs in through :class:`Prefilter`: states it
proves free skip the mesh check; everything else is still decided by the meshes.
"""

from __future__ import annotations

from functools import cache
from typing import Protocol

import numpy as np
import pinocchio as pin

from .model import Group, Kinematics
from .scene_geometry import World

MAX_JOINT_STEP_RAD = 0.01
"""Largest joint change (any joint, radians) between two states checked along a motion."""


class Prefilter(Protocol):
    """A conservative fast test: ``True`` only for states that are certainly collision-free."""

    def certainly_free(self, q_full: np.ndarray) -> np.ndarray:
        """``q_full``: (N, nq) full model states; returns a bool array of length N."""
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


class Checker:
    """Collision checks in the group's coordinates; joints outside the group stay at ``q_fixed``."""

    def __init__(self, kin: Kinematics, world: World, group: Group, q_fixed: np.ndarray,
                 prefilter: Prefilter | None = None) -> None:
        self.model = kin.model
        self.world = world
        self.group = group
        self.q_fixed = np.array(q_fixed, dtype=float)
        self.prefilter = prefilter
        self._data = self.model.createData()
        self._gdata = pin.GeometryData(world.geometry)
        self._manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.model, world.geometry,
                                                                              self._gdata)
        self._fast_gdata = pin.GeometryData(world.fast)
        self._fast_manager = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.model, world.fast,
                                                                                   self._fast_gdata)
        self._pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(self.model, world.geometry, 1)
        self._fast_pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(self.model, world.fast, 1)
        self.states_checked = 0
        self.max_point_step_m = max_point_step(kin, world, group) * MAX_JOINT_STEP_RAD

    def full(self, q_group: np.ndarray) -> np.ndarray:
        q = self.q_fixed.copy()
        q[self.group.q_index] = q_group
        return q

    def _full_batch(self, qs: np.ndarray) -> np.ndarray:
        out = np.repeat(self.q_fixed[None, :], len(qs), axis=0)
        out[:, self.group.q_index] = qs
        return out

    def state_valid(self, q_group: np.ndarray) -> bool:
        self.states_checked += 1
        q = self.full(np.asarray(q_group, dtype=float))
        if self.prefilter is not None and self.prefilter.certainly_free(q[None, :])[0]:
            return True
        if not pin.computeCollisions(self.model, self._data, self._fast_manager, q, True):
            return True
        return not pin.computeCollisions(self.model, self._data, self._manager, q, True)

    def states_valid(self, qs_group: np.ndarray) -> bool:
        """Whether all states (rows) are free; stops at the first collision, in row order."""
        if len(qs_group) == 0:
            return True
        self.states_checked += len(qs_group)
        q = self._full_batch(np.asarray(qs_group, dtype=float))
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

    def motion_valid(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """The straight joint-space motion qa -> qb at MAX_JOINT_STEP_RAD (qa assumed checked)."""
        return self.states_valid(edge_states(np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)))

    def path_valid(self, path: np.ndarray) -> bool:
        """Every straight segment between consecutive rows, and the first row."""
        path = np.asarray(path, dtype=float)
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
