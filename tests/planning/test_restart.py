"""A tree planner that finds nothing in half its time starts over with a fresh seed, inside
the same budget; anytime planners and short budgets keep one try.

The problem cannot be solved: a one-joint group (panda_joint1 alone) must swing the hand
through a wall, so every OMPL call runs to its time limit. The spy records each call and
passes it on to the real OMPL.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from panda_states import READY
from planning_support import DATA, box, job

import plansidecar.service.planning.core as core_module
from plansidecar.protocol import code_of
from plansidecar.service.planning import RobotSpec, load_core
from plansidecar.service.planning.core import RESTART_AFTER, RESTART_MIN_S, RESTART_SEED_OFFSET

WALL = box("wall", (0.12, 0.1, 0.25), (0.33, 0.0, 0.55))
"""In the hand's sweep: joint1 from -1.2 to 1.2 rad cannot pass it with the other joints held."""


@pytest.fixture(scope="module")
def turret(tmp_path_factory) -> object:
    srdf = (DATA / "mbm_panda" / "panda.srdf").read_text()
    srdf = srdf.replace('<group name="panda_arm">',
                        '<group name="turret"><joint name="panda_joint1"/></group>\n  <group name="panda_arm">', 1)
    path = Path(tmp_path_factory.mktemp("turret")) / "panda.srdf"
    path.write_text(srdf)
    return load_core(RobotSpec(None, urdf=str(DATA / "mbm_panda" / "panda.urdf"), srdf=str(path),
                               package_dirs=(str(DATA / "mbm_panda"),)))


@pytest.fixture
def ompl_calls(monkeypatch) -> list[dict]:
    calls: list[dict] = []
    real_init, real_plan = core_module.OmplProblem.__init__, core_module.OmplProblem.plan

    def init(self, checker, seed: int) -> None:
        real_init(self, checker, seed)
        self.spy_seed = seed

    def plan(self, start, goals, planner_id: str, time_s: float):
        result = real_plan(self, start, goals, planner_id, time_s)
        calls.append({"seed": self.spy_seed, "planner": planner_id, "time_s": time_s,
                      "status": result.status, "took_s": result.plan_s})
        return result

    monkeypatch.setattr(core_module.OmplProblem, "__init__", init)
    monkeypatch.setattr(core_module.OmplProblem, "plan", plan)
    return calls


def _plan(core, planner_id: str, budget_s: float, seed: int = 5) -> str:
    data = {"planning_group": "turret", "joint_state": [-1.2, *READY[1:]], "target_joints": {"panda_joint1": 1.2},
            "allowed_planning_time": budget_s, "planner_id": planner_id}
    out = core.plan(job(core, data, {"is_diff": False, "collision_objects": [WALL]}, seed=seed, budget_s=budget_s))
    assert not out.reply["success"]
    return out.reply["status"]


def test_a_tree_planner_restarts_with_a_new_seed_for_the_rest_of_its_time(turret, ompl_calls) -> None:
    status = _plan(turret, "RRTConnect", 0.4)
    assert code_of(status) == "timed_out"
    first, second = ompl_calls  # the restart, and no third try: its time is spent
    assert second["seed"] == first["seed"] + RESTART_SEED_OFFSET
    assert first["status"] == second["status"] == "timeout"
    planning_s = first["time_s"] / RESTART_AFTER
    assert 0 < second["time_s"] <= planning_s - first["took_s"]  # one budget, shared


def test_an_anytime_planner_keeps_its_whole_time(turret, ompl_calls) -> None:
    status = _plan(turret, "RRTstar", 0.3)
    assert code_of(status) == "timed_out"
    (only,) = ompl_calls
    assert only["time_s"] > 0.3 * RESTART_AFTER


def test_a_budget_too_short_to_halve_keeps_one_try(turret, ompl_calls) -> None:
    status = _plan(turret, "RRTConnect", RESTART_MIN_S)  # the planner gets part of it: below the minimum
    assert code_of(status) == "timed_out"
    (only,) = ompl_calls
    assert only["time_s"] < RESTART_MIN_S


def test_the_restart_seed_follows_the_plans_seed(turret, ompl_calls) -> None:
    _plan(turret, "RRTConnect", 0.2, seed=11)
    _plan(turret, "RRTConnect", 0.2, seed=12)
    assert [c["seed"] - ompl_calls[0]["seed"] for c in ompl_calls] == [0, RESTART_SEED_OFFSET, 1, 1 + RESTART_SEED_OFFSET]
