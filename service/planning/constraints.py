"""Path constraints: where a link may be (a box) and how it may be turned, on every state.

Two kinds, each on one link, in the base frame:

- orientation: the rotation vector ``e = log3(R_target^T R_link)`` (radians, about the target's
  axes) has ``|e_i| <= tolerance_i`` for each axis;
- position: the link origin lies in an axis-aligned box (``|p_i - c_i| <= size_i / 2``, metres).

:class:`PathConstraints` answers "does this state satisfy them" (with FK) for the checks and
the gate, and gives the *dead-zone* residual OMPL's constrained planning projects onto: zero
inside the tolerance box, the excess outside it, with its Jacobian (MoveIt's box-constraint
formulation for its constrained state spaces). The planner works against tighter bounds
(``PLANNING_MARGIN``) than the gate checks, so that the time-parameterized spline -- which can
leave the planned polyline between waypoints -- still keeps every sampled row inside.

:class:`ConstrainedChecker` wraps a collision :class:`~.checker.Checker` so that the straight
checks, OMPL's validity checks and the final gate all also demand an extra per-state
condition (these constraints, or a Cartesian path's corridor).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from plansidecar.protocol.motion import MotionFields

from .checker import Checker, edge_states
from .model import Group, Kinematics, body_frame_id

PLANNING_MARGIN = 0.8
"""The planner keeps states inside this fraction of each tolerance (orientation) / half-size (box)."""
MAX_BOX_MARGIN_M = 0.01
"""... but never pulls a box face in by more than this (metres)."""

StateTest = Callable[[np.ndarray], np.ndarray]
"""(N, dof) group states -> (N,) bool: the states that satisfy an extra condition."""


class ConstraintLinkError(ValueError):
    """A constraint names a link the robot does not have, or one the group does not move."""


def link_frame(kin: Kinematics, group: Group, link: str) -> int:
    model = kin.model
    if link not in kin.info.link_names:
        raise ConstraintLinkError(f"{link!r} is not a link of the robot")
    frame = body_frame_id(model, link)
    first = model.getJointId(group.info.joint_names[0])
    if first not in model.supports[model.frames[frame].parentJoint]:
        raise ConstraintLinkError(f"{link!r} is not moved by group {group.info.name!r}")
    return frame


class PathConstraints:
    """The request's orientation and position constraints, evaluated on group states."""

    def __init__(self, kin: Kinematics, group: Group, motion: MotionFields, q_fixed: np.ndarray) -> None:
        self.model = kin.model
        self.data = kin.model.createData()
        self.group = group
        self.q_fixed = np.array(q_fixed, dtype=float)
        self.v_index = np.array([kin.model.joints[kin.model.getJointId(j)].idx_v for j in group.info.joint_names])
        self.orientation = motion.orientation_constraint
        self.position = motion.position_constraint
        self._o_frame = self._p_frame = -1
        if self.orientation is not None:
            self._o_frame = link_frame(kin, group, self.orientation.link)
            qw, qx, qy, qz = self.orientation.orientation
            self._r_target = pin.Quaternion(qw, qx, qy, qz).normalized().matrix()
            self._o_tol = np.array(self.orientation.tolerance, dtype=float)
        if self.position is not None:
            self._p_frame = link_frame(kin, group, self.position.link)
            self._center = np.array(self.position.center, dtype=float)
            half = np.array(self.position.size, dtype=float) / 2
            self._half = half
            self._half_planning = half - np.minimum(half * (1 - PLANNING_MARGIN), MAX_BOX_MARGIN_M)
        self.codim = 3 * ((self.orientation is not None) + (self.position is not None))

    # -- evaluation -----------------------------------------------------------------------------
    def _fk(self, q_group: np.ndarray) -> None:
        q = self.q_fixed.copy()
        q[self.group.q_index] = q_group
        pin.framesForwardKinematics(self.model, self.data, q)
        self._q = q

    def _rotation_error(self) -> np.ndarray:
        return pin.log3(self._r_target.T @ self.data.oMf[self._o_frame].rotation)

    def excess(self, q_group: np.ndarray, planning: bool = False) -> np.ndarray:
        """Signed amount by which each constrained coordinate is outside its bound (0 inside)."""
        self._fk(np.asarray(q_group, dtype=float))
        parts = []
        if self.orientation is not None:
            e = self._rotation_error()
            tol = self._o_tol * PLANNING_MARGIN if planning else self._o_tol
            parts.append(np.sign(e) * np.maximum(np.abs(e) - tol, 0.0))
        if self.position is not None:
            d = self.data.oMf[self._p_frame].translation - self._center
            half = self._half_planning if planning else self._half
            parts.append(np.sign(d) * np.maximum(np.abs(d) - half, 0.0))
        return np.concatenate(parts) if parts else np.zeros(0)

    def satisfied(self, q_group: np.ndarray, planning: bool = False) -> bool:
        return not np.any(self.excess(q_group, planning))

    def states_satisfied(self, qs_group: np.ndarray) -> np.ndarray:
        return np.array([self.satisfied(q) for q in np.atleast_2d(qs_group)], dtype=bool)

    def worst(self, q_group: np.ndarray) -> str:
        """Which constraint a state breaks, and by how much (for the reply's detail)."""
        ex = self.excess(q_group)
        parts = []
        if self.orientation is not None:
            o, ex = ex[:3], ex[3:]
            if np.any(o):
                parts.append(f"{self.orientation.link} orientation off by {np.max(np.abs(o)):.3g} rad beyond tolerance")
        if self.position is not None and np.any(ex[:3]):
            parts.append(f"{self.position.link} {np.max(np.abs(ex[:3])):.3g} m outside the box")
        return "; ".join(parts) or "satisfied"

    # -- dead-zone residual for OMPL's projection -------------------------------------------------
    def residual_jacobian(self, q_group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(planning-margin excess, its Jacobian w.r.t. the group joints): rows are 0 inside."""
        f = self.excess(q_group, planning=True)
        jac = np.zeros((self.codim, self.group.dof))
        row = 0
        if self.orientation is not None:
            active = f[0:3] != 0
            if active.any():
                r_err = self._r_target.T @ self.data.oMf[self._o_frame].rotation
                j_local = pin.computeFrameJacobian(self.model, self.data, self._q, self._o_frame,
                                                   pin.ReferenceFrame.LOCAL)[3:, self.v_index]
                jac[0:3] = (pin.Jlog3(r_err) @ j_local) * active[:, None]
            row = 3
        if self.position is not None:
            active = f[row:row + 3] != 0
            if active.any():
                j_world = pin.computeFrameJacobian(self.model, self.data, self._q, self._p_frame,
                                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3, self.v_index]
                jac[row:row + 3] = j_world * active[:, None]
        return f, jac


class ConstrainedChecker:
    """A :class:`Checker` whose valid states must also pass ``accept`` (same narrow interface)."""

    def __init__(self, checker: Checker | ConstrainedChecker, accept: StateTest) -> None:
        self.inner = checker
        self.accept = accept
        self.group = checker.group

    def __getattr__(self, name: str) -> Any:  # q_fixed, full, first_collision, world, ...
        return getattr(self.inner, name)

    def state_valid(self, q_group: np.ndarray) -> bool:
        q = np.asarray(q_group, dtype=float)
        return bool(self.accept(q[None, :])[0]) and self.inner.state_valid(q)

    def states_valid(self, qs_group: np.ndarray) -> bool:
        qs = np.asarray(qs_group, dtype=float)
        return len(qs) == 0 or (bool(np.all(self.accept(qs))) and self.inner.states_valid(qs))

    def motion_valid(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        return self.states_valid(edge_states(np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)))

    def path_valid(self, path: np.ndarray) -> bool:
        path = np.asarray(path, dtype=float)
        parts = [path[:1]] + [edge_states(path[i], path[i + 1]) for i in range(len(path) - 1)]
        return self.states_valid(np.concatenate(parts))
