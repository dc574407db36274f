"""The planning core a worker process runs: one robot, many plan jobs.

A plan goes through these stages, each timed in the reply's ``timings`` (seconds):
``setup_s`` (start state, scene geometry, checks of start and goal), ``ik_s`` (pose goals),
``plan_s`` (OMPL, skipped when the straight motion is free), ``simplify_s`` (:mod:`.shortcut`),
``time_parameterize_s`` and ``validate_s`` (the gate and any repair, see :mod:`.gate`).

Timing, then the repair ladder while the gate refuses the timed trajectory: a spline through
the path densified x2 (a midpoint on every segment), then x4 (a denser spline hugs the checked
segments), then the polyline with a stop at every corner (exactly on the checked segments),
then replans with fresh seeds (PLAN_ATTEMPTS). Nothing that fails the gate is ever returned.

The first attempt plans with motions checked PLANNING_STEP_RAD apart (tentative); a path the
gate refuses is then checked at the gate's step, and if it fails there the replan checks
motions at that step too.
"""

from __future__ import annotations

import os
import time
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from plansidecar.protocol import PlanRequest, PlanStatus, plan_failure
from plansidecar.protocol.limits import MAX_PLANNING_TIME_S, MAX_TRAJECTORY_ROWS
from plansidecar.protocol.motion import MotionFields

from .api import PlanJob, PlanOutcome, RobotInfo, RobotSpec
from .checker import MAX_JOINT_STEP_RAD, Checker, Prefilter
from .gate import gate
from .ik import IkSolver, pose_error, pose_to_se3
from .model import Group, Kinematics, body_frame_id, load_kinematics
from .paths import plan_shaped, shaped
from .planner import ANYTIME_PLANNERS, OmplProblem, available_planners
from .robot_geometry import RobotGeometry, load_robot_geometry
from .scene_geometry import World, build_world, uses_link_frames
from .shortcut import shortcut
from .timing import TimingError, TooManyRows, densify, sample, stop_at_corners, toppra_spline

DEFAULT_PLANNING_TIME_S = 1.0
DEFAULT_SAMPLE_DT_S = 0.02
IK_SOLUTIONS = 4
"""Collision-free goal configurations handed to the planner for a pose goal."""
IK_TIME_SHARE = 0.3
"""Part of the plan's time budget IK may use."""
START_TOLERANCE_RAD = 1e-3
"""A start this close outside a joint limit is clamped onto it (encoders read slightly past limits)."""
SIMPLIFY_BUDGET_RAD = float(os.environ.get("PLANSIDECAR_SIMPLIFY_BUDGET_RAD", "20"))
"""Work slice of the path simplifier: the motions it may check add up to this (largest joint
change of each, radians; well under 1 ms per 5 rad here). Shorter paths vs latency."""
TIMING_LADDER: tuple[tuple[str, int], ...] = (("spline", 2), ("spline", 4), ("corners", 1))
"""Timings tried in turn until one passes the gate. The spline through the bare shortcut path
failed the gate on about half the MBM problems (it bulges at the corners the shortcuts leave
next to obstacles), so timing starts densified x2: A/B on the 300, TOPP-RA + gate median
2.2 -> 1.7 ms for motions +0.4 % (median) / +1.7 % (mean) longer."""
RESTART_AFTER = 0.5
"""A tree planner that has found nothing in this share of its time starts over with a fresh
seed for the rest. On hard MBM problems the time to a path is heavy-tailed (bookshelf_small/
0093: 17 % of seeds need > 0.4 s, 7 % > 0.8 s; 0090: 12.5 % and 2.5 %), so two half-length
tries fail less often than one long one; easy problems never reach the restart."""
RESTART_MIN_S = 0.1
"""Below this planning time one try keeps it all (a restart would only halve a short budget)."""
RESTART_SEED_OFFSET = 7_919
"""Added to the plan's seed for the restart (each replan adds REPLAN_SEED_OFFSET)."""
REPLAN_SEED_OFFSET = 1_000_003
"""Added to the plan's seed once per attempt after the first (see :func:`plan_attempts`)."""
PLANNING_STEP_RAD = 0.04
"""Joint step (radians, any joint) of the motions OMPL and the shortcut check on a plan's first
attempt: tentative answers, since a contact thinner than this step can hide between states.
The gate checks the timed trajectory at MAX_JOINT_STEP_RAD whatever the planner saw; when it
refuses one, the path itself is checked at that step, and a path that fails it is replanned at
that step (the later attempts). See bench/RESULTS.md (session 4) for the A/B."""
PLAN_ATTEMPTS = 3
"""Plans tried (each with a fresh seed) while the budget lasts and the gate refuses every timing
of the last: the tentative first attempt, then two at the gate's step. With only one replan,
bookshelf_small/0076 failed 1 seed in 60 (its coarse path crossed a shelf, and every timing of
the replan's path cut a corner into it)."""
WORLD_CACHE_SIZE = 16
"""Built scenes kept per core (least recently used dropped first)."""
RETIRED_MAX = 8
"""Evicted scenes and checkers held for :meth:`Core.release` at most (memory stays bounded)."""


class PlanFailed(Exception):
    def __init__(self, status: str, detail: str | None = None) -> None:
        super().__init__(status, detail)
        self.status = status
        self.detail = detail


@dataclass(slots=True)
class _Timer:
    stages: dict[str, float]

    def add(self, stage: str, seconds: float) -> None:
        self.stages[stage] = self.stages.get(stage, 0.0) + seconds


def _names(pair: tuple[str, str] | None) -> str:
    return f"{pair[0]}/{pair[1]}" if pair else "unknown bodies"


class Core:
    """Implements :class:`~.api.PlanningCore` for one loaded robot (single-threaded use)."""

    def __init__(self, kinematics: Kinematics, robot: RobotGeometry, prefilter_factory: Any = None) -> None:
        self.kinematics = kinematics
        self.robot = robot
        self.info: RobotInfo = kinematics.info
        self.planners = available_planners()
        self.prefilter_factory = prefilter_factory
        """Optional ``(kinematics, world) -> Prefilter`` (a conservative fast test, see checker.py)."""
        self._worlds: OrderedDict[tuple, World] = OrderedDict()
        self._checkers: OrderedDict[tuple, Checker] = OrderedDict()
        self._ik: dict[tuple[str, int], IkSolver] = {}
        self._retired: list[Any] = []
        """Evicted worlds and checkers, oldest first, freed by :meth:`release` (or by later evictions)."""
        self._check_data = kinematics.model.createData()
        """Shared by this core's checkers (single-threaded; each check runs kinematics first)."""

    # -- public ---------------------------------------------------------------------------------
    def plan(self, job: PlanJob) -> PlanOutcome:
        t_begin = time.perf_counter()
        timer = _Timer({})
        req = job.request
        try:
            reply, end = self._plan(job, req, timer, t_begin)
        except PlanFailed as e:
            reply, end = plan_failure(e.status, e.detail), None
        total = time.perf_counter() - t_begin
        reply["planning_time_s"] = total
        reply["timings"] = {k: round(v, 6) for k, v in timer.stages.items()}
        reply["planner_id"] = req.planner_id
        reply["seed"] = job.seed  # sent back as the request's seed, it plans this trajectory again
        log = {"planner_id": req.planner_id, "status": reply["status"], "time_s": round(total, 6),
               **{k: round(v, 6) for k, v in timer.stages.items()}}
        return PlanOutcome(reply, end, log)

    def reset(self) -> None:
        self._worlds.clear()
        self._checkers.clear()
        self._retired.clear()

    def release(self) -> None:
        self._retired.clear()

    def _retire(self, cache: OrderedDict[tuple, Any]) -> None:
        """Evict down to WORLD_CACHE_SIZE. Freeing a scene's coal and Pinocchio data costs
        ~0.1-0.2 ms, so it waits for :meth:`release`; for a caller that never releases, each
        eviction past RETIRED_MAX frees the oldest retired entry (one at a time, as before)."""
        while len(cache) > WORLD_CACHE_SIZE:
            if len(self._retired) >= RETIRED_MAX:
                del self._retired[0]
            self._retired.append(cache.popitem(last=False)[1])

    # -- stages ---------------------------------------------------------------------------------
    def _plan(self, job: PlanJob, req: PlanRequest, timer: _Timer, t_begin: float
              ) -> tuple[dict[str, Any], tuple[float, ...] | None]:
        kin = self.kinematics
        budget_s = min(req.allowed_planning_time or DEFAULT_PLANNING_TIME_S, MAX_PLANNING_TIME_S)
        if job.time_budget_s:
            budget_s = min(budget_s, job.time_budget_s)
        deadline = t_begin + budget_s
        if req.planner_id not in self.planners:
            raise PlanFailed(PlanStatus.INVALID_REQUEST,
                             f"planner_id {req.planner_id!r} is not available ({', '.join(self.planners)})")
        group = kin.group(req.planning_group)
        if group is None:
            known = ", ".join(sorted({n for g in self.info.groups for n in (g.name, *g.aliases)}))
            raise PlanFailed(PlanStatus.UNKNOWN_PLANNING_GROUP, f"{req.planning_group!r}; known: {known}")

        t = time.perf_counter()
        q_start_full = self._start_state(job, req, group)
        checker = self._checker(job, group, q_start_full)
        start = q_start_full[group.q_index].copy()
        if not checker.state_valid(start):
            raise PlanFailed(PlanStatus.START_STATE_IN_COLLISION, _names(checker.first_collision(start)))
        if shaped(MotionFields.from_extra(req.extra)):  # Cartesian, constrained or relative goals
            timer.add("setup_s", time.perf_counter() - t)
            return plan_shaped(self, job, req, group, checker, q_start_full, np.random.default_rng(job.seed),
                               deadline, timer)
        pose_target = None
        pose_frame = group.tip_frame
        goals: list[np.ndarray]
        if req.target_joints is not None:
            goals = [self._joint_goal(req, group, start)]
            if not checker.state_valid(goals[0]):
                raise PlanFailed(PlanStatus.GOAL_IN_COLLISION, _names(checker.first_collision(goals[0])))
            timer.add("setup_s", time.perf_counter() - t)
        elif req.target_pose is not None:
            timer.add("setup_s", time.perf_counter() - t)
            t = time.perf_counter()
            pose_frame = self._pose_frame(req, group)
            pose_target = pose_to_se3(req.target_pose)
            # seeded here, not for joint goals: a Generator costs ~13 us and only IK draws from it
            goals = self._ik_goals(req, group, checker, q_start_full, pose_frame, pose_target,
                                   np.random.default_rng(job.seed),
                                   t_begin + budget_s * IK_TIME_SHARE)
            timer.add("ik_s", time.perf_counter() - t)
        else:
            raise PlanFailed(PlanStatus.INVALID_GOAL, "only target_joints and target_pose goals are supported so far")

        def full(q: np.ndarray) -> tuple[float, ...]:
            return tuple(float(x) for x in checker.full(q))

        # A goal equal to the start: the one-row trajectory is both.
        for g in goals:
            if np.max(np.abs(g - start)) < 1e-9:
                return self._reply([[0.0, *map(float, start)]], group), full(start)

        vmax = group.velocity * req.max_velocity_scaling_factor
        amax = group.acceleration * req.max_acceleration_scaling_factor
        dt = req.sample_dt or DEFAULT_SAMPLE_DT_S
        for seed, step in plan_attempts(job.seed):
            path = self._path(checker, start, goals, req, seed, deadline, timer, step)
            rows = self._timed_rows(path, checker, vmax, amax, dt, timer, step)
            if rows is not None:
                times, q = rows
                if pose_target is not None:
                    dp, dr = pose_error(kin, checker.full(q[-1]), pose_frame, pose_target)
                    if dp > req.position_tolerance or dr > req.orientation_tolerance:
                        raise PlanFailed(PlanStatus.NO_IK_SOLUTION, "final pose outside tolerance")
                traj = np.column_stack([times, q]).tolist()  # rows [t, q...] as Python floats
                return self._reply(traj, group), full(q[-1])
            if time.perf_counter() >= deadline:
                break
        if time.perf_counter() >= deadline:
            raise PlanFailed(PlanStatus.TIMED_OUT, "no trajectory passed the final check within the time budget")
        raise PlanFailed(PlanStatus.TIME_PARAMETERIZATION_FAILED, "no timed trajectory passed the final check")

    def _reply(self, traj: list[list[float]], group: Group) -> dict[str, Any]:
        return {"success": True, "status": str(PlanStatus.SUCCESS), "trajectory": traj,
                "joint_names": list(group.info.joint_names)}

    def _path(self, checker: Checker, start: np.ndarray, goals: list[np.ndarray], req: PlanRequest, seed: int,
              deadline: float, timer: _Timer, step_rad: float = MAX_JOINT_STEP_RAD) -> np.ndarray:
        """A shortcut path whose motions were checked ``step_rad`` apart (tentative if coarser
        than MAX_JOINT_STEP_RAD: :meth:`_timed_rows` then certifies it)."""
        with checker.tentative_motions(step_rad):
            return self._tentative_path(checker, start, goals, req, seed, deadline, timer)

    def _tentative_path(self, checker: Checker, start: np.ndarray, goals: list[np.ndarray], req: PlanRequest,
                        seed: int, deadline: float, timer: _Timer) -> np.ndarray:
        t = time.perf_counter()
        for g in goals:
            if checker.motion_valid(start, g):
                timer.add("plan_s", time.perf_counter() - t)
                return np.stack([start, g])
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            raise PlanFailed(PlanStatus.TIMED_OUT, "time budget spent before planning")
        planning_s = remaining * 0.8
        restarts = req.planner_id not in ANYTIME_PLANNERS and planning_s >= RESTART_MIN_S
        problem = OmplProblem(checker, seed)
        result = problem.plan(start, goals, req.planner_id, planning_s * RESTART_AFTER if restarts else planning_s)
        if result.status == "timeout" and restarts:
            problem = OmplProblem(checker, seed + RESTART_SEED_OFFSET)
            result = problem.plan(start, goals, req.planner_id, t + planning_s - time.perf_counter())
        timer.add("plan_s", time.perf_counter() - t)
        if result.path is None:
            if result.status == "timeout":
                raise PlanFailed(PlanStatus.TIMED_OUT, f"{req.planner_id} found no path in {planning_s:.3f} s")
            raise PlanFailed(PlanStatus.PLANNING_FAILED, f"{req.planner_id} found no path")
        t = time.perf_counter()
        path = shortcut(checker, result.path, t + max(0.0, (deadline - t) * 0.5), SIMPLIFY_BUDGET_RAD)
        timer.add("simplify_s", time.perf_counter() - t)
        return path

    def _timed_rows(self, path: np.ndarray, checker: Checker, vmax: np.ndarray, amax: np.ndarray, dt: float,
                    timer: _Timer, path_step_rad: float = MAX_JOINT_STEP_RAD) -> tuple[np.ndarray, np.ndarray] | None:
        """The first candidate timing that passes the gate (the repair ladder), or None.

        ``path_step_rad``: the step the path's motions were checked at. If coarser than the
        gate's, a refused timing may be the path's own fault: the path is then checked at the
        gate's step, and None returned at once if it fails (no timing of it can pass).
        """
        from .timing import TOPPRA_LIMIT_MARGIN

        start, goal = path[0], path[-1]
        certified = path_step_rad <= MAX_JOINT_STEP_RAD
        for kind, factor in TIMING_LADDER:
            t = time.perf_counter()
            try:
                if kind == "spline":
                    pos, duration = toppra_spline(densify(path, factor), vmax * TOPPRA_LIMIT_MARGIN,
                                                  amax * TOPPRA_LIMIT_MARGIN)
                else:
                    pos, duration = stop_at_corners(path, vmax * TOPPRA_LIMIT_MARGIN, amax * TOPPRA_LIMIT_MARGIN, dt)
                times, q = sample(pos, duration, dt, start, goal, MAX_TRAJECTORY_ROWS)
            except TooManyRows as e:
                timer.add("time_parameterize_s", time.perf_counter() - t)
                raise PlanFailed(PlanStatus.TIME_PARAMETERIZATION_FAILED, str(e)) from None
            except TimingError:
                timer.add("time_parameterize_s", time.perf_counter() - t)
                continue
            except Exception:  # toppra raises assorted numerical errors on degenerate paths
                timer.add("time_parameterize_s", time.perf_counter() - t)
                continue
            timer.add("time_parameterize_s", time.perf_counter() - t)
            t = time.perf_counter()
            why = gate(times, q, checker, vmax, amax)
            path_fails = why is not None and not certified and not checker.path_valid(path)
            certified = certified or why is not None
            timer.add("validate_s", time.perf_counter() - t)
            if why is None:
                return times, q
            if path_fails:
                return None  # the path itself collides: no timing of it can pass
        return None

    # -- inputs ---------------------------------------------------------------------------------
    def _start_state(self, job: PlanJob, req: PlanRequest, group: Group) -> np.ndarray:
        kin = self.kinematics
        nq = kin.model.nq
        base = np.array(job.start_state if job.start_state is not None and len(job.start_state) == nq
                        else kin.home, dtype=float)
        js = req.joint_state
        if js is not None:
            if len(js) == group.dof:
                base[group.q_index] = js
            elif len(js) == nq:
                base = np.array(js, dtype=float)
            else:
                raise PlanFailed(PlanStatus.INVALID_REQUEST,
                                 f"joint_state has {len(js)} values; expected {group.dof} (group "
                                 f"{group.info.name!r} joints, group order) or {nq} (every joint, model order)")
        if not np.all(np.isfinite(base)):
            raise PlanFailed(PlanStatus.INVALID_REQUEST, "joint_state has a non-finite value")
        lower, upper = kin.model.lowerPositionLimit, kin.model.upperPositionLimit
        outside = (base < lower - START_TOLERANCE_RAD) | (base > upper + START_TOLERANCE_RAD)
        if outside.any():
            i = int(np.argmax(outside))
            raise PlanFailed(PlanStatus.START_STATE_OUT_OF_BOUNDS,
                             f"{self.info.joint_names[i]} = {base[i]:.6g} outside [{lower[i]:.6g}, {upper[i]:.6g}]")
        return np.clip(base, lower, upper)

    def _joint_goal(self, req: PlanRequest, group: Group, start: np.ndarray) -> np.ndarray:
        names = group.info.joint_names
        unknown = [n for n in req.target_joints if n not in names]
        if unknown:
            raise PlanFailed(PlanStatus.INVALID_GOAL,
                             f"target_joints {unknown} are not joints of group {group.info.name!r} ({', '.join(names)})")
        goal = start.copy()
        for n, v in req.target_joints.items():
            goal[names.index(n)] = float(v)
        if not np.all(np.isfinite(goal)):
            raise PlanFailed(PlanStatus.INVALID_GOAL, "target_joints has a non-finite value")
        outside = (goal < group.lower) | (goal > group.upper)
        if outside.any():
            i = int(np.argmax(outside))
            raise PlanFailed(PlanStatus.GOAL_OUT_OF_BOUNDS,
                             f"{names[i]} = {goal[i]:.6g} outside [{group.lower[i]:.6g}, {group.upper[i]:.6g}]")
        return goal

    def _pose_frame(self, req: PlanRequest, group: Group) -> int:
        if req.pose_link is None:
            return group.tip_frame
        model = self.kinematics.model
        if req.pose_link not in self.info.link_names:
            raise PlanFailed(PlanStatus.INVALID_GOAL, f"pose_link {req.pose_link!r} is not a link of the robot")
        frame = body_frame_id(model, req.pose_link)
        first = model.getJointId(group.info.joint_names[0])
        if first not in model.supports[model.frames[frame].parentJoint]:
            raise PlanFailed(PlanStatus.INVALID_GOAL,
                             f"pose_link {req.pose_link!r} is not moved by group {group.info.name!r}")
        return frame

    def _ik_goals(self, req: PlanRequest, group: Group, checker: Checker, q_full: np.ndarray, frame: int,
                  target: Any, rng: np.random.Generator, deadline: float) -> list[np.ndarray]:
        key = (group.info.name, frame)
        solver = self._ik.get(key)
        if solver is None:
            solver = self._ik[key] = IkSolver(self.kinematics, group, frame)
        free: list[np.ndarray] = []
        colliding: tuple[str, str] | None = None
        found = 0
        attempts_left = 200
        while len(free) < IK_SOLUTIONS and attempts_left > 0 and time.perf_counter() < deadline:
            res = solver.solve(target, q_full, req.position_tolerance, req.orientation_tolerance, rng,
                               IK_SOLUTIONS - len(free), deadline, max_attempts=attempts_left)
            attempts_left -= res.attempts
            for q in res.solutions:
                if any(np.max(np.abs(q - f)) < 0.05 for f in free):
                    continue
                found += 1
                if checker.state_valid(q):
                    free.append(q)
                elif colliding is None:
                    colliding = checker.first_collision(q)
            if not res.solutions and res.attempts == 0:
                break
        if free:
            return free
        if found:
            raise PlanFailed(PlanStatus.GOAL_IN_COLLISION,
                             f"all {found} IK solutions collide, e.g. {_names(colliding)}")
        raise PlanFailed(PlanStatus.NO_IK_SOLUTION, f"no joint state of group {group.info.name!r} reaches the pose")

    # -- caches ---------------------------------------------------------------------------------
    def _world(self, job: PlanJob, q_start_full: np.ndarray) -> World:
        scene = job.scene
        key: tuple = (scene.name, scene.version)
        if uses_link_frames(scene, self.info.base_link):
            key += (q_start_full.tobytes(),)
        world = self._worlds.get(key)
        if world is None:
            world = build_world(self.kinematics, self.robot, scene, q_start_full)
            self._worlds[key] = world
            self._retire(self._worlds)
        else:
            self._worlds.move_to_end(key)
        return world

    def _checker(self, job: PlanJob, group: Group, q_start_full: np.ndarray) -> Checker:
        world = self._world(job, q_start_full)
        # Joints outside the group stay at their start values: they shape the checked bodies.
        outside = np.delete(q_start_full, group.q_index)
        key = (id(world), group.info.name, outside.tobytes())
        checker = self._checkers.get(key)
        if checker is None or checker.world is not world:
            prefilter: Prefilter | None = self.prefilter_factory(self.kinematics, world) \
                if self.prefilter_factory else None
            checker = Checker(self.kinematics, world, group, q_start_full, prefilter, self._check_data)
            self._checkers[key] = checker
            self._retire(self._checkers)
        else:
            self._checkers.move_to_end(key)
            checker.q_fixed = q_start_full  # the setter copies it
        return checker


def plan_attempts(seed: int) -> Iterator[tuple[int, float]]:
    """(seed, motion step) of each of the PLAN_ATTEMPTS plans: the first checks its motions
    PLANNING_STEP_RAD apart (tentative), the replans at the gate's MAX_JOINT_STEP_RAD."""
    for attempt in range(PLAN_ATTEMPTS):
        yield seed + attempt * REPLAN_SEED_OFFSET, PLANNING_STEP_RAD if attempt == 0 else MAX_JOINT_STEP_RAD


def load(spec: RobotSpec) -> Core:
    from .robots import resolve

    kin = load_kinematics(resolve(spec))
    robot = load_robot_geometry(kin)
    core = Core(kin, robot, prefilter_factory=_sphere_prefilter_factory(kin, robot))
    _warm_up(kin)
    return core


def _sphere_prefilter_factory(kin: Kinematics, robot: RobotGeometry) -> Any:
    """The sphere-tree prefilter, compiled and with the robot's trees loaded (or built and
    cached on disk) now, so no plan pays for either; None when it cannot model this robot."""
    from ..scenes import SceneSnapshot
    from .spheres import SpherePrefilterFactory, warm_up
    from .spheres.numba_cache import exclusive

    warm_up()
    factory = SpherePrefilterFactory()
    empty = build_world(kin, robot, SceneSnapshot("", 0), kin.home)
    with exclusive("trees"):  # workers starting together build a robot's trees once
        if factory(kin, empty) is None:
            return None
    return factory


def _warm_up(kin: Kinematics) -> None:
    """Compile (or load from numba's cache) and run TOPP-RA once, so the first plan pays neither."""
    group = kin.group(None)
    lo, hi = group.lower, group.upper
    a = np.clip(np.zeros(group.dof), lo, hi)
    path = np.stack([a, a + 0.1 * (hi - a), a + 0.2 * (hi - a)])
    try:
        toppra_spline(path, group.velocity, group.acceleration)
    except Exception:  # noqa: BLE001 - a warm-up failure only costs time later
        pass
