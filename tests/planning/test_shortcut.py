"""The path shortcutter: kept waypoints, collision-free result, bounded work."""

from __future__ import annotations

import time

import numpy as np
from planning_support import mbm_checker

from plansidecar.service.planning.planner import OmplProblem
from plansidecar.service.planning.shortcut import shortcut


class _Wall:
    """Motions may not cross x = 0.5 except through the waypoint at x = 0.5 (a doorway)."""

    def __init__(self) -> None:
        self.calls = 0

    def motion_valid(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        self.calls += 1
        return not (qa[0] < 0.5 < qb[0] or qb[0] < 0.5 < qa[0])


def test_it_jumps_to_the_farthest_reachable_waypoint():
    path = np.array([[x, 0.0] for x in (0.0, 0.2, 0.4, 0.5, 0.7, 1.0)])
    assert shortcut(_Wall(), path, time.perf_counter() + 1).tolist() == [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]


def test_no_budget_keeps_the_path_and_checks_nothing():
    path = np.array([[x, 0.0] for x in (0.0, 0.2, 0.4, 0.5, 0.7, 1.0)])
    wall = _Wall()
    assert np.array_equal(shortcut(wall, path, time.perf_counter() + 1, budget_rad=0.0), path)
    assert wall.calls == 0
    assert np.array_equal(shortcut(_Wall(), path, time.perf_counter() - 1), path)  # past the deadline


def test_a_planned_path_stays_collision_free_and_gets_shorter(mbm_panda, mbm_problems):
    shortened = 0
    for problem in mbm_problems[:4]:
        _group, start, goal, checker = mbm_checker(mbm_panda, problem)
        raw = OmplProblem(checker, seed=3).plan(start, [goal], "RRTConnect", 2.0).path
        assert raw is not None
        out = shortcut(checker, raw, time.perf_counter() + 1, budget_rad=20.0)
        assert np.array_equal(out[0], raw[0]) and np.array_equal(out[-1], raw[-1])
        rows = [tuple(r) for r in raw.tolist()]
        kept = [rows.index(tuple(r)) for r in out.tolist()]
        assert kept == sorted(kept)  # a subsequence of the planner's waypoints
        assert checker.path_valid(out)
        length = lambda p: float(np.abs(np.diff(p, axis=0)).max(axis=1).sum())  # noqa: E731
        assert length(out) <= length(raw) + 1e-12
        shortened += len(out) < len(raw)
    assert shortened >= 1
