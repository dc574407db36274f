"""Plans with a shape: Cartesian paths, path constraints and relative (``target_offset``) goals.

:meth:`Core._plan` hands a request here, after the start state is known and collision-free,
when it has ``path_type: "cartesian"``, ``path_constraints`` or a ``target_offset``. The same
time parameterization, sampling, limits, scaling and final gate as a free-space plan are used
(``Core._timed_rows``); the gate's checker is wrapped so that every state on the straight
segments between rows also satisfies the constraints and stays in the Cartesian corridor.

Reply fields added for Cartesian paths: ``fraction`` (achieved share of the path, in [0, 1],
MoveIt's meaning; on failures too) and, when the path stopped short, ``stop_reason``.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from plansidecar.protocol import PlanRequest, PlanStatus, plan_failure
from plansidecar.protocol.motion import MotionFields

from .cartesian import CartesianSolver, Corridor, pose_of, segments_through
from .checker import MAX_JOINT_STEP_RAD, Checker
from .constrained_planner import ConstrainedProblem
from .constraints import ConstrainedChecker, ConstraintLinkError, PathConstraints
from .ik import pose_error, pose_to_se3
from .model import Group
from .piecewise_timing import timed_rows
from .timing import TimingError

if TYPE_CHECKING:
    from .api import PlanJob
    from .core import Core, _Timer

DEFAULT_SAMPLE_DT_S = 0.02


def shaped(motion: MotionFields) -> bool:
    """Whether a request needs this module rather than the plain free-space pipeline."""
    return motion.cartesian or motion.constrained or motion.target_offset is not None


def plan_shaped(core: Core, job: PlanJob, req: PlanRequest, group: Group, checker: Checker,
                q_start_full: np.ndarray, rng: np.random.Generator, deadline: float, timer: _Timer
                ) -> tuple[dict[str, Any], tuple[float, ...] | None]:
    from .core import PlanFailed

    motion = MotionFields.from_extra(req.extra)
    kin = core.kinematics
    start = q_start_full[group.q_index].copy()
    constraints: PathConstraints | None = None
    if motion.constrained:
        try:
            constraints = PathConstraints(kin, group, motion, q_start_full)
        except ConstraintLinkError as e:
            raise PlanFailed(PlanStatus.INVALID_REQUEST, f"path_constraints: {e}") from None
        if not constraints.satisfied(start):
            raise PlanFailed(PlanStatus.START_STATE_VIOLATES_PATH_CONSTRAINTS, constraints.worst(start))
    frame = core._pose_frame(req, group)
    timing = _Timing(core, req, group, timer)
    if motion.cartesian:
        return _cartesian(core, req, motion, group, checker, constraints, start, frame, deadline, timer, timing)
    return _free(core, job, req, motion, group, checker, constraints, start, q_start_full, frame, rng, deadline,
                 timer, timing)


class _Timing:
    """Core._timed_rows with the request's limits, and the reply built from its rows."""

    def __init__(self, core: Core, req: PlanRequest, group: Group, timer: _Timer) -> None:
        self.core, self.group, self.timer = core, group, timer
        self.vmax = group.velocity * req.max_velocity_scaling_factor
        self.amax = group.acceleration * req.max_acceleration_scaling_factor
        self.dt = req.sample_dt or DEFAULT_SAMPLE_DT_S

    def rows(self, path: np.ndarray, gate_checker: Any, rests: list[int] | None = None,
             path_step_rad: float = MAX_JOINT_STEP_RAD) -> tuple[np.ndarray, np.ndarray] | None:
        """Timed rows that pass the gate (None if none do); ``rests``: indices where the arm stops;
        ``path_step_rad``: the step the path's motions were checked at (see Core._timed_rows)."""
        from .core import PlanFailed

        if len(path) == 1:
            return np.zeros(1), path.copy()
        if rests is None:
            return self.core._timed_rows(path, gate_checker, self.vmax, self.amax, self.dt, self.timer,
                                         path_step_rad)
        try:
            return timed_rows(path, rests, gate_checker, self.vmax, self.amax, self.dt, self.timer.add)
        except TimingError as e:
            raise PlanFailed(PlanStatus.TIME_PARAMETERIZATION_FAILED, str(e)) from None

    def reply(self, times: np.ndarray, q: np.ndarray, checker: Checker) -> tuple[dict[str, Any], tuple[float, ...]]:
        traj = [[float(t), *map(float, qi)] for t, qi in zip(times, q, strict=True)]
        return self.core._reply(traj, self.group), tuple(float(x) for x in checker.full(q[-1]))


def _goal_poses(kin: Any, req: PlanRequest, motion: MotionFields, start_pose: pin.SE3) -> list[pin.SE3]:
    if motion.waypoints is not None:
        return [pose_to_se3(w) for w in motion.waypoints]
    if motion.target_offset is not None:
        offset = np.array(motion.target_offset, dtype=float)
        if motion.offset_frame == "tip":
            offset = start_pose.rotation @ offset
        return [pin.SE3(start_pose.rotation.copy(), start_pose.translation + offset)]
    return [pose_to_se3(req.target_pose)]


def _cartesian(core: Core, req: PlanRequest, motion: MotionFields, group: Group, checker: Checker,
               constraints: PathConstraints | None, start: np.ndarray, frame: int, deadline: float,
               timer: _Timer, timing: _Timing) -> tuple[dict[str, Any], tuple[float, ...] | None]:
    kin = core.kinematics
    t = time.perf_counter()
    start_pose = pose_of(kin, checker.full(start), frame)
    segments = segments_through(start_pose, _goal_poses(kin, req, motion, start_pose))
    follow_checker: Any = checker
    if constraints is not None:
        follow_checker = ConstrainedChecker(checker, lambda qs: _satisfied(constraints, qs, planning=True))
    solver = CartesianSolver(kin, group, frame, follow_checker, req.position_tolerance, req.orientation_tolerance)
    result = solver.follow(start, segments, motion.max_step, motion.jump_threshold, deadline)
    timer.add("plan_s", time.perf_counter() - t)
    fraction = round(result.fraction, 6)
    extra: dict[str, Any] = {"fraction": fraction}
    if result.stop is not None:
        extra["stop_reason"] = result.stop
    if result.fraction < 1.0 and (not motion.allow_partial or len(result.path) < 2):
        status = PlanStatus.NO_IK_SOLUTION if result.stop.startswith("no IK") else \
            PlanStatus.TIMED_OUT if result.stop.startswith("time") else PlanStatus.PLANNING_FAILED
        return plan_failure(status, f"cartesian path stops at {fraction:.1%}: {result.stop}", **extra), None
    corridor = Corridor(kin, checker, frame, result.achieved, req.position_tolerance, req.orientation_tolerance)
    gate_checker: Any = ConstrainedChecker(checker, corridor.accept)
    if constraints is not None:
        gate_checker = ConstrainedChecker(gate_checker, constraints.states_satisfied)
    rows = timing.rows(result.path, gate_checker, result.breaks)
    if rows is None:
        return plan_failure(PlanStatus.TIME_PARAMETERIZATION_FAILED,
                            "no timed trajectory stayed on the line and passed the final check", **extra), None
    reply, end = timing.reply(*rows, checker)
    reply.update(extra)
    return reply, end


def _satisfied(constraints: PathConstraints, qs: np.ndarray, planning: bool) -> np.ndarray:
    return np.array([constraints.satisfied(q, planning) for q in np.atleast_2d(qs)], dtype=bool)


def _free(core: Core, job: PlanJob, req: PlanRequest, motion: MotionFields, group: Group, checker: Checker,
          constraints: PathConstraints | None, start: np.ndarray, q_start_full: np.ndarray, frame: int,
          rng: np.random.Generator, deadline: float, timer: _Timer, timing: _Timing
          ) -> tuple[dict[str, Any], tuple[float, ...] | None]:
    from .core import IK_TIME_SHARE, PlanFailed, _names, plan_attempts

    kin = core.kinematics
    t = time.perf_counter()
    target = None
    if req.target_joints is not None:
        goals = [core._joint_goal(req, group, start)]
        if not checker.state_valid(goals[0]):
            raise PlanFailed(PlanStatus.GOAL_IN_COLLISION, _names(checker.first_collision(goals[0])))
    else:
        start_pose = pose_of(kin, checker.full(start), frame)
        target = _goal_poses(kin, req, motion, start_pose)[-1]
        budget = max(0.0, deadline - time.perf_counter())
        goals = core._ik_goals(req, group, checker, q_start_full, frame, target, rng,
                               time.perf_counter() + budget * IK_TIME_SHARE)
        timer.add("ik_s", time.perf_counter() - t)
        t = time.perf_counter()
    gate_checker: Any = checker
    if constraints is not None:
        kept = [g for g in goals if constraints.satisfied(g)]
        if not kept:
            raise PlanFailed(PlanStatus.GOAL_VIOLATES_PATH_CONSTRAINTS, constraints.worst(goals[0]))
        goals = kept
        gate_checker = ConstrainedChecker(checker, constraints.states_satisfied)
    timer.add("setup_s", time.perf_counter() - t)
    for g in goals:
        if np.max(np.abs(g - start)) < 1e-9:
            return timing.reply(np.zeros(1), start[None, :], checker)

    for seed, step in plan_attempts(job.seed):
        if constraints is None:
            path = core._path(checker, start, goals, req, seed, deadline, timer, step)
        else:
            step = MAX_JOINT_STEP_RAD  # constrained motions are always checked at the gate's step
            path = _constrained_path(checker, constraints, start, goals, req, seed, deadline, timer)
        if path is None:
            continue
        rows = timing.rows(path, gate_checker, path_step_rad=step)
        if rows is not None:
            if target is not None:
                dp, dr = pose_error(kin, checker.full(rows[1][-1]), frame, target)
                if dp > req.position_tolerance or dr > req.orientation_tolerance:
                    raise PlanFailed(PlanStatus.NO_IK_SOLUTION, "final pose outside tolerance")
            return timing.reply(*rows, checker)
        if time.perf_counter() >= deadline:
            break
    if time.perf_counter() >= deadline:
        raise PlanFailed(PlanStatus.TIMED_OUT, "no trajectory satisfied the path constraints and passed the final "
                                               "check within the time budget")
    raise PlanFailed(PlanStatus.PLANNING_FAILED, "no trajectory satisfying the path constraints passed the final check")


def _constrained_path(checker: Checker, constraints: PathConstraints, start: np.ndarray, goals: list[np.ndarray],
                      req: PlanRequest, seed: int, deadline: float, timer: _Timer) -> np.ndarray | None:
    t = time.perf_counter()
    straight = ConstrainedChecker(checker, lambda qs: _satisfied(constraints, qs, planning=True))
    for g in goals:
        if straight.motion_valid(start, g):
            timer.add("plan_s", time.perf_counter() - t)
            return np.stack([start, g])
    remaining = deadline - time.perf_counter()
    if remaining <= 0:
        return None
    result = ConstrainedProblem(checker, constraints, seed).plan(start, goals, req.planner_id, remaining * 0.8)
    timer.add("plan_s", result.plan_s)
    timer.add("simplify_s", result.simplify_s)
    return result.path
