"""Contact means "closer than EXACT_MARGIN_M" (50 um): a graze at GJK's tolerance cannot pass."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from planning_support import job

from plansidecar.service.planning.checker import EXACT_MARGIN_M

RADIUS_M = 0.03


def _checker_with_ball(core, center: np.ndarray):
    group = core.kinematics.group("panda_arm")
    world = {"is_diff": False, "collision_objects": [{
        "id": "ball", "primitives": [{"type": "sphere", "dimensions": [RADIUS_M]}],
        "primitive_poses": [{"position": [float(c) for c in center], "orientation": [0, 0, 0, 1]}]}]}
    home = np.array(core.info.home)[group.q_index]
    goal = dict(zip(group.info.joint_names, home.tolist(), strict=True))
    j = job(core, {"joint_state": home.tolist(), "target_joints": goal, "planning_group": "panda_arm"}, world)
    q0 = core._start_state(j, j.request, group)
    return core._checker(j, group, q0), home


def _hand_to_ball(checker) -> tuple[float, np.ndarray, np.ndarray]:
    """(distance, nearest point on the hand's hull, on the ball) at the checker's fixed state."""
    gm = checker.world.geometry
    k = checker.world.pair_names.index(("panda_hand", "ball"))
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(checker.model, checker.model.createData(), gm, gd, checker.q_fixed)
    result = pin.computeDistance(gm, gd, k)
    p_hand, p_ball = (result.getNearestPoint1(), result.getNearestPoint2())
    first = gm.geometryObjects[gm.collisionPairs[k].first].name
    if "ball" in first:
        p_hand, p_ball = p_ball, p_hand
    return result.min_distance, np.asarray(p_hand), np.asarray(p_ball)


@pytest.mark.parametrize("gap_m, free", [(0.4 * EXACT_MARGIN_M, False), (8 * EXACT_MARGIN_M, True)])
def test_a_ball_this_close_to_the_hand_counts_as_contact_below_the_margin(mbm_panda, gap_m, free):
    kin = mbm_panda.kinematics
    data = kin.model.createData()
    pin.framesForwardKinematics(kin.model, data, np.array(mbm_panda.info.home))
    hand = data.oMf[kin.model.getFrameId("panda_hand")].translation
    start = hand + np.array([0.0, 0.0, -0.25])  # below the hand, clear of the arm
    checker, home = _checker_with_ball(mbm_panda, start)
    d0, p_hand, p_ball = _hand_to_ball(checker)
    assert d0 > 0.05
    # Slide the ball along the line of nearest points: the gap shrinks by exactly the slide.
    n = (p_ball - p_hand) / np.linalg.norm(p_ball - p_hand)
    checker, home = _checker_with_ball(mbm_panda, start - n * (d0 - gap_m))
    d, _, _ = _hand_to_ball(checker)
    assert d == pytest.approx(gap_m, abs=2e-6)
    assert checker.state_valid(home) is free
