"""Same seed + same request + same scene -> the same trajectory, in a fresh and in a reused core."""

from __future__ import annotations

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
