"""The numba forward kinematics places every collision body exactly where Pinocchio does."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from plansidecar.service.planning.spheres import dof_from_pinocchio_q, joint_tree
from plansidecar.service.planning.spheres.kinematics import (
    POSE_COMPOSED,
    POSE_OF_JOINT,
    batch_body_poses,
    body_pose_sources,
)


def _max_error(robot, n: int = 200, twice: bool = False) -> float:
    """``twice``: every body listed twice (as a link's mesh and hull are), so half the poses are copies."""
    tree = joint_tree(robot.model)
    objects = list(robot.geometry.geometryObjects)
    body_joint = np.array([o.parentJoint for o in objects], np.int64)
    placement = np.array([o.placement.homogeneous for o in objects])
    if twice:
        body_joint, placement = np.concatenate([body_joint, body_joint]), np.concatenate([placement, placement])
    sources = body_pose_sources(body_joint, placement)
    states = robot.random_states(n, seed=1)
    poses = batch_body_poses(tree.parent, tree.kind, tree.axis, tree.placement, tree.dof_index, body_joint,
                             placement, sources, dof_from_pinocchio_q(tree, states))
    data, gdata = robot.model.createData(), pin.GeometryData(robot.geometry)
    err = 0.0
    for s, q in enumerate(states):
        pin.updateGeometryPlacements(robot.model, data, robot.geometry, gdata, q)
        for b in range(len(body_joint)):
            err = max(err, float(np.abs(gdata.oMg[b % len(objects)].homogeneous - poses[s, b]).max()))
    return err


@pytest.mark.parametrize("name", ["mbm_panda", "erd_panda", "erd_ur5"])
@pytest.mark.parametrize("twice", [False, True])
def test_body_poses_match_pinocchio_to_1e_9(name: str, twice: bool, request: pytest.FixtureRequest) -> None:
    assert _max_error(request.getfixturevalue(name), twice=twice) < 1e-9


def test_a_pose_is_composed_only_where_no_joint_frame_or_earlier_body_gives_it() -> None:
    shifted = np.eye(4)
    shifted[2, 3] = 0.1
    placement = np.array([np.eye(4), shifted, shifted, shifted, shifted])
    body_joint = np.array([1, 1, 2, 1, 2], np.int64)
    assert body_pose_sources(body_joint, placement).tolist() == [POSE_OF_JOINT, POSE_COMPOSED, POSE_COMPOSED, 1, 2]


def test_prismatic_finger_joints_of_the_example_robot_data_panda_are_read(erd_panda) -> None:
    tree = joint_tree(erd_panda.model)
    assert tree.nv == 9 and (tree.kind[1:] == [1] * 7 + [2, 2]).all()


def test_a_continuous_joint_takes_its_angle_from_cos_and_sin() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    tree = joint_tree(model)
    q = np.array([np.cos(2.5), np.sin(2.5)])
    assert tree.continuous[1] and np.isclose(dof_from_pinocchio_q(tree, q)[0], 2.5)


def test_an_unsupported_joint_type_is_refused_by_name() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "floating")
    with pytest.raises(ValueError, match="floating"):
        joint_tree(model)
