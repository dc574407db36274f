"""Forward kinematics of a Pinocchio joint tree as flat arrays, for numba kernels.

The kernels take one value per degree of freedom in Pinocchio's *velocity* order (``nv``
values: radians for revolute and continuous joints, metres for prismatic ones). For a model
without continuous joints this is exactly Pinocchio's ``q``; :func:`dof_from_pinocchio_q`
converts otherwise (a continuous joint stores ``(cos, sin)`` in ``q``).

Fixed URDF joints do not appear: Pinocchio merges them into frames, and every collision
geometry is placed relative to its parent joint (``GeometryObject.placement``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import pinocchio as pin

JOINT_ROOT = 0
JOINT_REVOLUTE = 1
JOINT_PRISMATIC = 2

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True, slots=True)
class JointTree:
    """A Pinocchio model's joints as arrays (index 0 is the universe)."""

    parent: np.ndarray
    """int64[J]: parent joint index (parents come before children)."""
    kind: np.ndarray
    """int64[J]: JOINT_ROOT / JOINT_REVOLUTE / JOINT_PRISMATIC."""
    axis: np.ndarray
    """float64[J, 3]: unit axis in the joint frame."""
    placement: np.ndarray
    """float64[J, 4, 4]: joint frame relative to the parent joint frame at zero motion."""
    dof_index: np.ndarray
    """int64[J]: index of the joint's value in the dof vector (-1 for the universe)."""
    nv: int
    """Number of dof values the kernels expect."""
    q_index: np.ndarray
    """int64[J]: Pinocchio's idx_q (to convert continuous joints)."""
    continuous: np.ndarray
    """bool[J]: stored as (cos, sin) in Pinocchio's q."""


def joint_tree(model: pin.Model) -> JointTree:
    """Reads the joint tree; raises ValueError for joint types the kernels cannot move."""
    n = model.njoints
    parent = np.zeros(n, np.int64)
    kind = np.zeros(n, np.int64)
    axis = np.zeros((n, 3))
    placement = np.tile(np.eye(4), (n, 1, 1))
    dof_index = np.full(n, -1, np.int64)
    q_index = np.full(n, -1, np.int64)
    continuous = np.zeros(n, bool)
    for i in range(1, n):
        joint = model.joints[i]
        name = joint.shortname()
        parent[i] = model.parents[i]
        placement[i] = model.jointPlacements[i].homogeneous
        dof_index[i] = joint.idx_v
        q_index[i] = joint.idx_q
        if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
            kind[i], axis[i] = JOINT_REVOLUTE, _AXES[name[-1]]
        elif name in ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ"):
            kind[i], axis[i], continuous[i] = JOINT_REVOLUTE, _AXES[name[-1]], True
        elif name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
            kind[i], axis[i] = JOINT_PRISMATIC, _AXES[name[-1]]
        elif name == "JointModelRevoluteUnaligned":
            kind[i], axis[i] = JOINT_REVOLUTE, np.asarray(joint.extract().axis).ravel()
        elif name == "JointModelRevoluteUnboundedUnaligned":
            kind[i], axis[i], continuous[i] = JOINT_REVOLUTE, np.asarray(joint.extract().axis).ravel(), True
        elif name == "JointModelPrismaticUnaligned":
            kind[i], axis[i] = JOINT_PRISMATIC, np.asarray(joint.extract().axis).ravel()
        else:
            raise ValueError(f"joint {model.names[i]!r}: type {name} is not supported by the sphere checker")
        if joint.nv != 1:
            raise ValueError(f"joint {model.names[i]!r}: {joint.nv} dofs, expected 1")
        axis[i] /= np.linalg.norm(axis[i])
    return JointTree(parent, kind, axis, placement, dof_index, model.nv, q_index, continuous)


def dof_from_pinocchio_q(tree: JointTree, q: np.ndarray) -> np.ndarray:
    """Pinocchio ``q`` (nq, or [n, nq]) -> dof vector (nv, or [n, nv])."""
    q = np.asarray(q, np.float64)
    out = np.zeros(q.shape[:-1] + (tree.nv,))
    for i in range(1, len(tree.parent)):
        if tree.continuous[i]:
            k = tree.q_index[i]
            out[..., tree.dof_index[i]] = np.arctan2(q[..., k + 1], q[..., k])
        else:
            out[..., tree.dof_index[i]] = q[..., tree.q_index[i]]
    return out


@nb.njit(cache=True, fastmath=False)
def joint_world_poses(parent, kind, axis, placement, dof_index, dof, out_rot, out_pos):
    """World rotation [J,3,3] and position [J,3] of every joint frame for one dof vector."""
    out_rot[0] = np.eye(3)
    out_pos[0] = 0.0
    for i in range(1, parent.shape[0]):
        p = parent[i]
        # parent pose * joint placement
        r = np.empty((3, 3))
        t = np.empty(3)
        for a in range(3):
            t[a] = out_pos[p, a]
            for b in range(3):
                t[a] += out_rot[p, a, b] * placement[i, b, 3]
                s = 0.0
                for c in range(3):
                    s += out_rot[p, a, c] * placement[i, c, b]
                r[a, b] = s
        x = dof[dof_index[i]]
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        if kind[i] == JOINT_REVOLUTE:
            # Rodrigues: rotation about the unit axis by x radians
            c = np.cos(x)
            s = np.sin(x)
            v = 1.0 - c
            m00 = c + ux * ux * v
            m01 = ux * uy * v - uz * s
            m02 = ux * uz * v + uy * s
            m10 = uy * ux * v + uz * s
            m11 = c + uy * uy * v
            m12 = uy * uz * v - ux * s
            m20 = uz * ux * v - uy * s
            m21 = uz * uy * v + ux * s
            m22 = c + uz * uz * v
            for a in range(3):
                r0, r1, r2 = r[a, 0], r[a, 1], r[a, 2]
                out_rot[i, a, 0] = r0 * m00 + r1 * m10 + r2 * m20
                out_rot[i, a, 1] = r0 * m01 + r1 * m11 + r2 * m21
                out_rot[i, a, 2] = r0 * m02 + r1 * m12 + r2 * m22
                out_pos[i, a] = t[a]
        else:
            for a in range(3):
                out_rot[i, a, 0] = r[a, 0]
                out_rot[i, a, 1] = r[a, 1]
                out_rot[i, a, 2] = r[a, 2]
                out_pos[i, a] = t[a] + x * (r[a, 0] * ux + r[a, 1] * uy + r[a, 2] * uz)


@nb.njit(cache=True)
def body_world_poses(joint_rot, joint_pos, body_joint, body_placement, out_rot, out_pos):
    """World pose of every collision body (geometry) from its joint's pose and placement."""
    for k in range(body_joint.shape[0]):
        j = body_joint[k]
        for a in range(3):
            s = joint_pos[j, a]
            for b in range(3):
                s += joint_rot[j, a, b] * body_placement[k, b, 3]
            out_pos[k, a] = s
            for b in range(3):
                v = 0.0
                for c in range(3):
                    v += joint_rot[j, a, c] * body_placement[k, c, b]
                out_rot[k, a, b] = v


@nb.njit(cache=True)
def batch_body_poses(parent, kind, axis, placement, dof_index, body_joint, body_placement, dofs):
    """World poses [n, B, 4, 4] of every body for a batch of dof vectors [n, nv]."""
    n = dofs.shape[0]
    nj = parent.shape[0]
    nb_ = body_joint.shape[0]
    out = np.zeros((n, nb_, 4, 4))
    jr = np.empty((nj, 3, 3))
    jp = np.empty((nj, 3))
    br = np.empty((nb_, 3, 3))
    bp = np.empty((nb_, 3))
    for s in range(n):
        joint_world_poses(parent, kind, axis, placement, dof_index, dofs[s], jr, jp)
        body_world_poses(jr, jp, body_joint, body_placement, br, bp)
        for k in range(nb_):
            out[s, k, :3, :3] = br[k]
            out[s, k, :3, 3] = bp[k]
            out[s, k, 3, 3] = 1.0
    return out
