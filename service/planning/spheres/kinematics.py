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

from .jit import HOT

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


@nb.njit(inline="always", **HOT)
def joint_world_poses(parent, kind, axis, placement, dof_index, dof, out_rot, out_pos):
    """World rotation [J,3,3] and position [J,3] of every joint frame for one dof vector."""
    for a in range(3):
        out_pos[0, a] = 0.0
        for b in range(3):
            out_rot[0, a, b] = 1.0 if a == b else 0.0
    for i in range(1, parent.shape[0]):
        p = parent[i]
        # parent pose * joint placement, kept in scalars (no per-joint allocation)
        r00 = out_rot[p, 0, 0] * placement[i, 0, 0] + out_rot[p, 0, 1] * placement[i, 1, 0] + out_rot[p, 0, 2] * placement[i, 2, 0]
        r01 = out_rot[p, 0, 0] * placement[i, 0, 1] + out_rot[p, 0, 1] * placement[i, 1, 1] + out_rot[p, 0, 2] * placement[i, 2, 1]
        r02 = out_rot[p, 0, 0] * placement[i, 0, 2] + out_rot[p, 0, 1] * placement[i, 1, 2] + out_rot[p, 0, 2] * placement[i, 2, 2]
        r10 = out_rot[p, 1, 0] * placement[i, 0, 0] + out_rot[p, 1, 1] * placement[i, 1, 0] + out_rot[p, 1, 2] * placement[i, 2, 0]
        r11 = out_rot[p, 1, 0] * placement[i, 0, 1] + out_rot[p, 1, 1] * placement[i, 1, 1] + out_rot[p, 1, 2] * placement[i, 2, 1]
        r12 = out_rot[p, 1, 0] * placement[i, 0, 2] + out_rot[p, 1, 1] * placement[i, 1, 2] + out_rot[p, 1, 2] * placement[i, 2, 2]
        r20 = out_rot[p, 2, 0] * placement[i, 0, 0] + out_rot[p, 2, 1] * placement[i, 1, 0] + out_rot[p, 2, 2] * placement[i, 2, 0]
        r21 = out_rot[p, 2, 0] * placement[i, 0, 1] + out_rot[p, 2, 1] * placement[i, 1, 1] + out_rot[p, 2, 2] * placement[i, 2, 1]
        r22 = out_rot[p, 2, 0] * placement[i, 0, 2] + out_rot[p, 2, 1] * placement[i, 1, 2] + out_rot[p, 2, 2] * placement[i, 2, 2]
        t0 = out_pos[p, 0] + out_rot[p, 0, 0] * placement[i, 0, 3] + out_rot[p, 0, 1] * placement[i, 1, 3] + out_rot[p, 0, 2] * placement[i, 2, 3]
        t1 = out_pos[p, 1] + out_rot[p, 1, 0] * placement[i, 0, 3] + out_rot[p, 1, 1] * placement[i, 1, 3] + out_rot[p, 1, 2] * placement[i, 2, 3]
        t2 = out_pos[p, 2] + out_rot[p, 2, 0] * placement[i, 0, 3] + out_rot[p, 2, 1] * placement[i, 1, 3] + out_rot[p, 2, 2] * placement[i, 2, 3]
        x = dof[dof_index[i]]
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        if kind[i] == JOINT_REVOLUTE and ux == 0.0 and uy == 0.0 and uz == 1.0:
            # about z (every joint of the arms here): only the first two columns turn
            c = np.cos(x)
            s = np.sin(x)
            out_rot[i, 0, 0], out_rot[i, 0, 1], out_rot[i, 0, 2] = r00 * c + r01 * s, r01 * c - r00 * s, r02
            out_rot[i, 1, 0], out_rot[i, 1, 1], out_rot[i, 1, 2] = r10 * c + r11 * s, r11 * c - r10 * s, r12
            out_rot[i, 2, 0], out_rot[i, 2, 1], out_rot[i, 2, 2] = r20 * c + r21 * s, r21 * c - r20 * s, r22
            out_pos[i, 0], out_pos[i, 1], out_pos[i, 2] = t0, t1, t2
        elif kind[i] == JOINT_REVOLUTE:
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
            out_rot[i, 0, 0] = r00 * m00 + r01 * m10 + r02 * m20
            out_rot[i, 0, 1] = r00 * m01 + r01 * m11 + r02 * m21
            out_rot[i, 0, 2] = r00 * m02 + r01 * m12 + r02 * m22
            out_rot[i, 1, 0] = r10 * m00 + r11 * m10 + r12 * m20
            out_rot[i, 1, 1] = r10 * m01 + r11 * m11 + r12 * m21
            out_rot[i, 1, 2] = r10 * m02 + r11 * m12 + r12 * m22
            out_rot[i, 2, 0] = r20 * m00 + r21 * m10 + r22 * m20
            out_rot[i, 2, 1] = r20 * m01 + r21 * m11 + r22 * m21
            out_rot[i, 2, 2] = r20 * m02 + r21 * m12 + r22 * m22
            out_pos[i, 0], out_pos[i, 1], out_pos[i, 2] = t0, t1, t2
        else:
            out_rot[i, 0, 0], out_rot[i, 0, 1], out_rot[i, 0, 2] = r00, r01, r02
            out_rot[i, 1, 0], out_rot[i, 1, 1], out_rot[i, 1, 2] = r10, r11, r12
            out_rot[i, 2, 0], out_rot[i, 2, 1], out_rot[i, 2, 2] = r20, r21, r22
            out_pos[i, 0] = t0 + x * (r00 * ux + r01 * uy + r02 * uz)
            out_pos[i, 1] = t1 + x * (r10 * ux + r11 * uy + r12 * uz)
            out_pos[i, 2] = t2 + x * (r20 * ux + r21 * uy + r22 * uz)


POSE_COMPOSED = -1
POSE_OF_JOINT = -2


def body_pose_sources(body_joint: np.ndarray, body_placement: np.ndarray) -> np.ndarray:
    """int64[B]: how :func:`body_world_poses` gets each body's pose.

    :data:`POSE_OF_JOINT` when the body sits at its joint's frame (identity placement: most
    URDF collision elements), the index of an earlier body with the same joint and placement
    (a link's mesh and its hull share one pose), else :data:`POSE_COMPOSED`. Composing every
    body's pose was ~70 % of forward kinematics for the MBM Panda's 22 bodies, of which 3 need it.
    """
    eye = np.eye(4)
    out = np.full(len(body_joint), POSE_COMPOSED, np.int64)
    for k in range(len(body_joint)):
        if np.array_equal(body_placement[k], eye):
            out[k] = POSE_OF_JOINT
            continue
        for m in range(k):
            if body_joint[m] == body_joint[k] and np.array_equal(body_placement[m], body_placement[k]):
                out[k] = m
                break
    return out


@nb.njit(inline="always", **HOT)
def body_world_poses(joint_rot, joint_pos, body_joint, body_placement, body_source, out_rot, out_pos):
    """World pose of every collision body (geometry) from its joint's pose and placement
    (``body_source``: :func:`body_pose_sources`)."""
    for k in range(body_joint.shape[0]):
        src = body_source[k]
        if src == POSE_OF_JOINT:
            j = body_joint[k]
            for a in range(3):
                out_pos[k, a] = joint_pos[j, a]
                for b in range(3):
                    out_rot[k, a, b] = joint_rot[j, a, b]
            continue
        if src >= 0:
            for a in range(3):
                out_pos[k, a] = out_pos[src, a]
                for b in range(3):
                    out_rot[k, a, b] = out_rot[src, a, b]
            continue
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
def batch_body_poses(parent, kind, axis, placement, dof_index, body_joint, body_placement, body_source, dofs):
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
        body_world_poses(jr, jp, body_joint, body_placement, body_source, br, bp)
        for k in range(nb_):
            out[s, k, :3, :3] = br[k]
            out[s, k, :3, 3] = bp[k]
            out[s, k, 3, 3] = 1.0
    return out
