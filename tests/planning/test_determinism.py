"""Same seed + same request + same scene -> the same trajectory, in a fresh and in a reused core."""

from __future__ import annotations

import pytest
from planning_support import MBM_PANDA, job, scene_of

from plansidecar.service.planning import load_core


def _mbm_job(core, problem, seed):
    world = {**problem["world"], "is_diff": False}
    names = core.info.group("panda_arm").joint_names
    data = {"joint_state": [problem["start"][j] for j in names], "target_joints": problem["goal"],
            "planning_group": "panda_arm"}
    return job(core, data, scene=scene_of(core, world), seed=seed)


def test_same_seed_gives_the_same_trajectory_in_a_reused_and_a_fresh_core(mbm_panda, mbm_problems):
    problem = mbm_problems[2]  # a bookshelf problem: the planner must search
    first = mbm_panda.plan(_mbm_job(mbm_panda, problem, 7)).reply
    mbm_panda.plan(_mbm_job(mbm_panda, mbm_problems[3], 99))  # other work in between
    again = mbm_panda.plan(_mbm_job(mbm_panda, problem, 7)).reply
    fresh_core = load_core(MBM_PANDA)
    fresh = fresh_core.plan(_mbm_job(fresh_core, problem, 7)).reply
    assert first["success"]
    assert first["trajectory"] == again["trajectory"] == fresh["trajectory"]


def test_pose_goal_ik_restarts_follow_the_seed(panda):
    data = {"target_pose": [0.4, 0.2, 0.4, 0.0, 1.0, 0.0, 0.0]}
    a = panda.plan(job(panda, data, seed=3)).reply
    b = panda.plan(job(panda, data, seed=3)).reply
    assert a["success"] and a["trajectory"] == b["trajectory"]


@pytest.mark.parametrize("planner_id", ["RRTConnect", "KPIECE1"])  # KPIECE1 grows along a projection
def test_same_seed_gives_the_same_trajectory_whether_or_not_its_scene_was_planned_before(mbm_problems, planner_id):
    # A scene's OMPL space is kept for its later plans: building it must not move the seeds a
    # plan draws, and the random projection its set-up draws must not depend on the plan.
    problem = mbm_problems[3]  # a bookshelf problem both planners search for (KPIECE1 in ~15 ms)
    world = {**problem["world"], "is_diff": False}
    names = [f"panda_joint{i}" for i in range(1, 8)]
    data = {"joint_state": [problem["start"][j] for j in names], "target_joints": problem["goal"],
            "planning_group": "panda_arm", "planner_id": planner_id}
    fresh, warmed = load_core(MBM_PANDA), load_core(MBM_PANDA)
    scene = scene_of(warmed, world)
    warmed.plan(job(warmed, data, scene=scene, seed=99))  # the same scene, another seed: builds its space
    a = fresh.plan(job(fresh, data, scene=scene_of(fresh, world), seed=7)).reply
    b = warmed.plan(job(warmed, data, scene=scene, seed=7)).reply
    assert a["success"] and a["trajectory"] == b["trajectory"]
