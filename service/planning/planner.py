"""OMPL behind one function: a collision-free waypoint path from a start to one of several goals.

The planner knows nothing about geometry: it asks a :class:`~.checker.Checker` about states
and straight motions (through a Python ``ob.MotionValidator``, so OMPL's own L2 resolution is
never used), by copying each OMPL state into the checker's :class:`~.checker.RowChecks` rows.

Reproducibility: OMPL draws every RNG's seed from one process-wide seed generator. Calling
``ompl.util.RNG.setSeed(seed)`` before building a fresh planner re-seeds that generator (OMPL
logs an error that it "already started", which is silenced here because the fresh objects
*are* seeded from it), so the same seed and problem give the same path in a fresh or a reused
core. The state space and its SpaceInformation are kept per checker, set up under a fixed
seed. Planners whose result depends on wall-clock time (PRM grows its roadmap in a thread;
RRTstar, BITstar and other anytime planners refine until the budget ends) are only
reproducible as far as timing allows.
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from .checker import Checker, RowChecks, row_checks_of

DEFAULT_RANGE_RAD = 0.5
"""Extension step of the tree planners (OMPL's default is ~2.7 here). On all 300 MBM Panda
problems at 1 s: 0.5 solves 300 (total p95 67 ms), 1.0 solves 298 (p95 106 ms) for a median
only ~0.8 ms lower; narrow shelves need the short steps."""
SPACE_SEED = 1
"""OMPL's seed while a state space is set up (see :func:`_space_information`)."""
ANYTIME_PLANNERS = ("RRTstar", "PRMstar", "BITstar", "AORRTC", "PRM", "LazyPRM")

ou.setLogLevel(ou.LogLevel.LOG_WARN)


def seed_ompl(seed: int) -> None:
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) % (2**32 - 1) or 1)
    finally:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)


class _EdgeValidator(ob.MotionValidator):
    def __init__(self, si: ob.SpaceInformation, check_motion: Callable[[ob.State, ob.State], bool]) -> None:
        super().__init__(si)
        self._check_motion = check_motion

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802 (OMPL's name)
        return self._check_motion(s1, s2)


def ompl_callbacks(checks: RowChecks) -> tuple[Callable[[ob.State], bool], Callable[[ob.State, ob.State], bool]]:
    """OMPL's ``isValid(s)`` and ``checkMotion(s1, s2)`` on a checker's rows."""
    return _callback_factory(tuple(int(c) for c in checks.columns), checks.state_row.shape[0])(
        memoryview(checks.state_row), memoryview(checks.edge_rows).cast("B").cast("d"),
        checks.state_valid, checks.motion_valid)


@cache
def _callback_factory(columns: tuple[int, ...], nq: int) -> Callable[..., tuple[Callable, Callable]]:
    """Builds the callbacks with one generated line per joint (``row[0] = s[0]; ...``): copying
    an OMPL state that way costs ~0.5 us, against ~1.8 us for a list comprehension and a numpy
    assignment, on each of a plan's ~100 callbacks. Compiled once per column layout."""
    one = "; ".join(f"row[{c}] = s[{j}]" for j, c in enumerate(columns))
    first = "; ".join(f"rows[{c}] = s1[{j}]" for j, c in enumerate(columns))
    second = "; ".join(f"rows[{nq + c}] = s2[{j}]" for j, c in enumerate(columns))
    source = (
        "def make(row, rows, state_valid, motion_valid):\n"
        "    def is_valid(s):\n"
        f"        {one}\n"
        "        return state_valid()\n"
        "    def check_motion(s1, s2):\n"
        f"        {first}\n"
        f"        {second}\n"
        "        return motion_valid()\n"
        "    return is_valid, check_motion\n"
    )
    namespace: dict[str, Any] = {}
    exec(compile(source, f"<ompl callbacks {columns}>", "exec"), namespace)  # noqa: S102 (source built from ints)
    return namespace["make"]


@cache
def _state_reader(dof: int) -> Callable[[ob.State], tuple[float, ...]]:
    """``s -> (s[0], ..., s[dof - 1])``, generated: a third of a comprehension's cost."""
    items = ", ".join(f"s[{j}]" for j in range(dof))
    return eval(compile(f"lambda s: ({items},)", f"<ompl state reader {dof}>", "eval"))  # noqa: S307 (from ints)


@dataclass(slots=True)
class PlanResult:
    path: np.ndarray | None
    """(N, dof) waypoints from the start to a goal, or None."""
    status: str
    """"exact", "timeout" or "failed"."""
    plan_s: float = 0.0
    simplify_s: float = 0.0


class OmplProblem:
    """OMPL objects for one plan: a fresh planner and problem on the checker's space, with
    every RNG seeded from this plan's seed."""

    def __init__(self, checker: Checker, seed: int) -> None:
        self.si = _space_information(checker)
        seed_ompl(seed)
        self.dof = checker.group.dof

    def _state(self, q: np.ndarray) -> ob.State:
        s = self.si.allocState()
        for i, v in enumerate(q):
            s[i] = float(v)
        return s

    def _to_array(self, path: og.PathGeometric) -> np.ndarray:
        read = _state_reader(self.dof)
        return np.array([read(s) for s in path.getStates()])

    def plan(self, start: np.ndarray, goals: list[np.ndarray], planner_id: str, time_s: float) -> PlanResult:
        t0 = time.perf_counter()
        pdef = ob.ProblemDefinition(self.si)
        pdef.addStartState(self._state(start))
        if len(goals) == 1:
            goal = ob.GoalState(self.si)
            goal.setState(self._state(goals[0]))
        else:
            goal = ob.GoalStates(self.si)
            for q in goals:
                goal.addState(self._state(q))
        pdef.setGoal(goal)
        planner = make_planner(planner_id, self.si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        status = planner.solve(max(time_s, 1e-3))
        plan_s = time.perf_counter() - t0
        exact = pdef.hasExactSolution() if hasattr(pdef, "hasExactSolution") else \
            status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
        if not exact:
            timed_out = plan_s >= time_s * 0.95 or status.getStatus() == ob.PlannerStatus.TIMEOUT
            return PlanResult(None, "timeout" if timed_out else "failed", plan_s)
        path = self._to_array(pdef.getSolutionPath())
        # Hold the goal (and start) exactly: OMPL copies states, this removes any rounding.
        path[0] = start
        end = min(goals, key=lambda q: float(np.max(np.abs(q - path[-1]))))
        if np.max(np.abs(end - path[-1])) < 1e-6:
            path[-1] = end
        return PlanResult(path, "exact", plan_s)


def _space_information(checker: Checker) -> ob.SpaceInformation:
    """The SpaceInformation of the group's state space with the checker's callbacks, built
    once per checker (~0.1 ms of a plan; the core keeps a scene's checker for its later plans).

    Setting the space up draws a random linear projection (for the planners that use one,
    such as KPIECE1) from OMPL's seed generator: it is seeded with a constant first, so the
    projection is the same whichever plan built the space, and a plan's own seed, set after
    this, decides everything else."""
    found = _spaces.get(checker)
    if found is None:
        seed_ompl(SPACE_SEED)
        g = checker.group
        space = ob.RealVectorStateSpace(g.dof)
        bounds = ob.RealVectorBounds(g.dof)
        for i in range(g.dof):
            bounds.setLow(i, float(g.lower[i]))
            bounds.setHigh(i, float(g.upper[i]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        is_valid, check_motion = ompl_callbacks(row_checks_of(checker))
        si.setStateValidityChecker(is_valid)
        validator = _EdgeValidator(si, check_motion)
        si.setMotionValidator(validator)
        si.setup()
        found = _spaces[checker] = (space, si, validator)  # OMPL keeps raw pointers: hold them here
    return found[1]


_spaces: weakref.WeakKeyDictionary[Checker, tuple[ob.StateSpace, ob.SpaceInformation, _EdgeValidator]] = \
    weakref.WeakKeyDictionary()


def make_planner(planner_id: str, si: ob.SpaceInformation) -> ob.Planner:
    cls = getattr(og, planner_id, None)
    if cls is None:
        raise ValueError(f"planner {planner_id!r} is not available in this OMPL build")
    planner = cls(si)
    if hasattr(planner, "setRange"):
        planner.setRange(DEFAULT_RANGE_RAD)
    return planner


def available_planners() -> tuple[str, ...]:
    from plansidecar.protocol import PLANNER_IDS

    return tuple(p for p in PLANNER_IDS if hasattr(og, p))
