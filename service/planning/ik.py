"""Inverse kinematics for one frame: damped least squares on Pinocchio's frame Jacobian.

Each attempt starts from a seed (the start state first, then uniform random states drawn from
the plan's seeded generator), iterates ``q += J^T (J J^T + lambda I)^-1 e`` in the frame's
local coordinates, clips to the joint limits, and stops when the pose is inside *half* the
requested tolerances (so the final row, re-checked with FK, is inside them with room to spare).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import Group, Kinematics

IK_MAX_ITERATIONS = 150
IK_DAMPING = 1e-4
"""lambda in the damped pseudo-inverse (m^2)."""
IK_STEP = 1.0
IK_MAX_STEP_RAD = 0.5
"""Largest joint change per iteration (radians), which keeps far seeds from diverging."""
IK_DISTINCT_RAD = 0.05
"""Two solutions closer than this (L-infinity, radians) count as one."""


@dataclass(slots=True)
class IkResult:
    solutions: list[np.ndarray]
    """Group states within tolerance (collision not yet checked), distinct."""
    attempts: int


def pose_to_se3(pose: tuple[float, ...]) -> pin.SE3:
    """``[x, y, z, qw, qx, qy, qz]`` to an SE3."""
    x, y, z, qw, qx, qy, qz = pose
    quat = pin.Quaternion(qw, qx, qy, qz)
    quat.normalize()
    return pin.SE3(quat.matrix(), np.array([x, y, z], dtype=float))


def pose_error(kin: Kinematics, q_full: np.ndarray, frame: int, target: pin.SE3) -> tuple[float, float]:
    """(position error in metres, orientation error in radians) of ``frame`` at ``q_full``."""
    data = kin.model.createData()
    pin.framesForwardKinematics(kin.model, data, q_full)
    current = data.oMf[frame]
    dp = float(np.linalg.norm(current.translation - target.translation))
    dr = float(np.linalg.norm(pin.log3(current.rotation.T @ target.rotation)))
    return dp, dr


class IkSolver:
    def __init__(self, kin: Kinematics, group: Group, frame: int) -> None:
        self.model = kin.model
        self.data = kin.model.createData()
        self.group = group
        self.frame = frame
        self.v_index = np.array([kin.model.joints[kin.model.getJointId(j)].idx_v for j in group.info.joint_names])

    def solve(self, target: pin.SE3, q_full: np.ndarray, pos_tol_m: float, rot_tol_rad: float,
              rng: np.random.Generator, max_solutions: int, deadline: float, max_attempts: int = 200) -> IkResult:
        g = self.group
        solutions: list[np.ndarray] = []
        attempts = 0
        seed = q_full[g.q_index].copy()
        while attempts < max_attempts and len(solutions) < max_solutions and time.perf_counter() < deadline:
            attempts += 1
            q = self._descend(target, q_full, seed, pos_tol_m / 2, rot_tol_rad / 2)
            if q is not None and all(np.max(np.abs(q - s)) > IK_DISTINCT_RAD for s in solutions):
                solutions.append(q)
            seed = rng.uniform(g.lower, g.upper)
        return IkResult(solutions, attempts)

    def _descend(self, target: pin.SE3, q_full: np.ndarray, seed: np.ndarray, pos_tol: float,
                 rot_tol: float) -> np.ndarray | None:
        model, data, g = self.model, self.data, self.group
        q = q_full.copy()
        q[g.q_index] = seed
        eye = np.eye(6)
        for _ in range(IK_MAX_ITERATIONS):
            pin.framesForwardKinematics(model, data, q)
            current = data.oMf[self.frame]
            err_m = current.actInv(target)  # target seen from the current frame
            err = pin.log6(err_m).vector
            dp = np.linalg.norm(current.translation - target.translation)
            if dp <= pos_tol and np.linalg.norm(err[3:]) <= rot_tol:
                return q[g.q_index].copy()
            jac = pin.computeFrameJacobian(model, data, q, self.frame, pin.ReferenceFrame.LOCAL)[:, self.v_index]
            jac = pin.Jlog6(err_m.inverse()) @ jac
            dq = jac.T @ np.linalg.solve(jac @ jac.T + IK_DAMPING * eye, err)
            step = np.max(np.abs(dq))
            if step > IK_MAX_STEP_RAD:
                dq *= IK_MAX_STEP_RAD / step
            q[g.q_index] = np.clip(q[g.q_index] + IK_STEP * dq, g.lower, g.upper)
        return None
