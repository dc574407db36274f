"""OMPL's constrained planning for path constraints: a ProjectedStateSpace over the joint box.

Why projection and not rejection: OMPL 2's Python bindings let us subclass ``ob.Constraint``
(function + Jacobian, called from C++), but not replace the state sampler RRTConnect draws
from, so the alternative is rejection: uniform samples, the constraint in the validity check.
Measured on the panda carrying level past a hanging block (``python -m bench.cartesian
--rejection``, 2 s budget): at 0.1 rad tilt tolerance both solve about 3/4 of the problems
(projection 15/20, rejection 16/20, median 0.5 s vs 0.8 s); at 0.03 rad rejection solves 0/10
and projection 6/10. Tight tolerances are the case that matters, so the core projects.

The planner's constraint is the dead-zone residual of :class:`~.constraints.PathConstraints`
with the planning margin; states are also collision-checked (:class:`~.checker.Checker`) and
kept in the joint limits. OMPL checks edges on its own discrete geodesic (``DELTA_RAD`` apart,
L2), so the returned polyline is re-checked here at the checker's resolution, with the full
constraints, before anyone times it.
"""

from __future__ import annotations

import time

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from .checker import Checker
from .constraints import ConstrainedChecker, PathConstraints
from .planner import PlanResult, make_planner, seed_ompl

DELTA_RAD = 0.1
"""Step of OMPL's discrete geodesic along the constraint set (joint-space L2, radians)."""
PROJECTION_TOLERANCE = 1e-4
"""|residual| OMPL's Newton projection stops at (radians / metres of excess)."""
RANGE_RAD = 1.5
"""Tree extension step on the constraint set (0.3 and 0.5 rad solved far less often in 3 s)."""


class _DeadZone(ob.Constraint):
    def __init__(self, constraints: PathConstraints, dof: int) -> None:
        super().__init__(dof, constraints.codim, PROJECTION_TOLERANCE)
        self._c = constraints

    def function(self, x: np.ndarray, out: np.ndarray) -> None:
        out[:] = self._c.excess(np.asarray(x), planning=True)

    def jacobian(self, x: np.ndarray, out: np.ndarray) -> None:
        out[:, :] = self._c.residual_jacobian(np.asarray(x))[1]


class ConstrainedProblem:
    """Fresh OMPL objects for one constrained plan (seeded like :class:`~.planner.OmplProblem`)."""

    def __init__(self, checker: Checker, constraints: PathConstraints, seed: int) -> None:
        seed_ompl(seed)
        g = checker.group
        self.dof = dof = g.dof
        self.checker = checker
        self.exact = ConstrainedChecker(checker, constraints.states_satisfied)
        self.margin = ConstrainedChecker(checker, lambda qs: np.array(
            [constraints.satisfied(q, planning=True) for q in qs], dtype=bool))
        ambient = ob.RealVectorStateSpace(dof)
        bounds = ob.RealVectorBounds(dof)
        for i in range(dof):
            bounds.setLow(i, float(g.lower[i]))
            bounds.setHigh(i, float(g.upper[i]))
        ambient.setBounds(bounds)
        self._constraint = _DeadZone(constraints, dof)  # C++ holds raw pointers: keep both alive
        self.space = ob.ProjectedStateSpace(ambient, self._constraint)
        self.space.setDelta(DELTA_RAD)
        si = ob.ConstrainedSpaceInformation(self.space)
        lower, upper = g.lower, g.upper
        get = self.space.getValueAddressAtIndex

        # The closure must not reach `self`: the C++ SpaceInformation holds it, and a cycle
        # through C++ is invisible to Python's collector, so the problem would outlive the plan
        # (and nanobind reports it as leaked at exit).
        def valid(s: ob.State) -> bool:
            q = np.fromiter((get(s, i) for i in range(dof)), dtype=float, count=dof)
            return bool(np.all(q >= lower) and np.all(q <= upper)) and checker.state_valid(q)

        self._valid = valid
        si.setStateValidityChecker(valid)
        self.space.setup()
        si.setup()
        self.si = si

    def _array(self, s: ob.State) -> np.ndarray:
        get = self.space.getValueAddressAtIndex
        return np.fromiter((get(s, i) for i in range(self.dof)), dtype=float, count=self.dof)

    def _state(self, q: np.ndarray) -> ob.State:
        s = self.si.allocState()
        s.copy(np.asarray(q, dtype=float))
        return s

    def _path_array(self, path: og.PathGeometric) -> np.ndarray:
        return np.array([self._array(path.getState(k)) for k in range(path.getStateCount())])

    def plan(self, start: np.ndarray, goals: list[np.ndarray], planner_id: str, time_s: float,
             simplify_share: float = 0.3) -> PlanResult:
        t0 = time.perf_counter()
        pdef = ob.ProblemDefinition(self.si)
        pdef.addStartState(self._state(start))
        goal = ob.GoalStates(self.si)
        for q in goals:
            goal.addState(self._state(q))
        pdef.setGoal(goal)
        planner = make_planner(planner_id, self.si)
        if hasattr(planner, "setRange"):
            planner.setRange(RANGE_RAD)
        planner.setProblemDefinition(pdef)
        planner.setup()
        status = planner.solve(max(time_s * (1 - simplify_share), 1e-3))
        plan_s = time.perf_counter() - t0
        if not pdef.hasExactSolution():
            timed_out = plan_s >= time_s * (1 - simplify_share) * 0.95 or \
                status.getStatus() == ob.PlannerStatus.TIMEOUT
            return PlanResult(None, "timeout" if timed_out else "failed", plan_s)
        path = pdef.getSolutionPath()
        t1 = time.perf_counter()
        simplifier = og.PathSimplifier(self.si)
        simplifier.reduceVertices(path)
        if time.perf_counter() - t0 < time_s:
            simplifier.ropeShortcutPath(path)
        path.interpolate()  # the discrete geodesic between vertices: states DELTA_RAD apart on the set
        q = self._path_array(path)
        q[0] = start
        end = min(goals, key=lambda g: float(np.max(np.abs(g - q[-1]))))
        if np.max(np.abs(end - q[-1])) < 1e-6:
            q[-1] = end
        else:
            q = np.vstack([q, end])
        if not self.exact.path_valid(q):
            return PlanResult(None, "failed", plan_s, time.perf_counter() - t1)
        q = shortcut(q, self.margin)
        return PlanResult(q, "exact", plan_s, time.perf_counter() - t1)


def shortcut(path: np.ndarray, checker: ConstrainedChecker) -> np.ndarray:
    """Fewer waypoints: from each kept state, the farthest later one reachable in a straight,
    valid joint-space line (tried by halving the gap). A geodesic polyline has a corner every
    DELTA_RAD, which the spline timing cannot follow; the straight lines kept here satisfy the
    constraints with the planning margin, so the spline stays inside the full tolerance."""
    kept = [0]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not checker.motion_valid(path[i], path[j]):
            j = i + max(1, (j - i) // 2)
        kept.append(j)
        i = j
    return path[kept]
