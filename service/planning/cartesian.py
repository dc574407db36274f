"""Cartesian paths: the tip on straight lines between poses, by IK continuation from the start.

Between consecutive poses the position is interpolated linearly and the orientation by slerp.
The path is cut into steps of at most ``max_step`` (metres of travel, or radians of turn, the
larger -- MoveIt's rule); each step's pose is solved by damped least squares seeded with the
previous joint state, so the arm follows one configuration branch. A step is accepted when

- IK converges within ``IK_TOLERANCE_SHARE`` of the request's tolerances, inside joint limits;
- no joint moves faster than ``MAX_JOINT_RATE`` radians per metre (or radian) of tip motion --
  the absolute guard against configuration flips and singularities;
- the straight joint-space segment from the previous state keeps the tip on the line: its
  midpoint is within ``MIDPOINT_TOLERANCE_SHARE`` of the tolerances (else the step is halved,
  at most ``MAX_BISECTIONS`` times);
- the segment is collision-free (and satisfies any path constraints) at the checker's resolution.

The first step that fails ends the path; ``fraction`` is the share of the path (in MoveIt's
step units) achieved before it. MoveIt's relative ``jump_threshold`` (when > 0) then cuts the
path before the first step whose joint distance per unit of tip motion exceeds
``jump_threshold`` x the mean.

:class:`Corridor` is the gate's extra check on the timed rows: every row's tip within
``position_tolerance`` of the achieved polyline and within ``orientation_tolerance`` of the
slerped orientation there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .checker import Checker
from .model import Group, Kinematics

IK_TOLERANCE_SHARE = 0.05
"""IK states are solved to this share of position_tolerance / orientation_tolerance."""
MIDPOINT_TOLERANCE_SHARE = 0.25
"""A segment's joint-space midpoint may leave the line by this share of the tolerances."""
MAX_BISECTIONS = 6
IK_ITERATIONS = 30
IK_DAMPING = 1e-6
MAX_JOINT_RATE = 20.0
"""Largest joint change (radians) per metre of tip travel (or radian of tip turn) in one step."""
MAX_JOINT_STEP_FLOOR_RAD = 1e-3
"""Joint changes below this never count as a jump (noise at tiny steps)."""
ROTATION_SAMPLES = 16
ROTATION_REFINEMENTS = 3
"""Nearest slerp orientation to a row: a grid of this many samples, refined this many times."""


@dataclass(slots=True)
class Segment:
    p0: np.ndarray
    p1: np.ndarray
    q0: pin.Quaternion
    q1: pin.Quaternion

    def length(self) -> float:
        """MoveIt's step measure: max(translation in metres, rotation in radians)."""
        return max(float(np.linalg.norm(self.p1 - self.p0)), self.q0.angularDistance(self.q1))

    def at(self, s: float) -> pin.SE3:
        return pin.SE3(self.q0.slerp(s, self.q1).matrix(), self.p0 + s * (self.p1 - self.p0))


@dataclass(slots=True)
class CartesianPath:
    path: np.ndarray
    """(N, dof) group states from the start, one per accepted step."""
    fraction: float
    """Achieved share of the requested path, in [0, 1]."""
    stop: str | None
    """Why it stopped short (None when complete)."""
    achieved: list[Segment] = field(default_factory=list)
    """The line segments actually followed (the last one cut at the stop point)."""
    breaks: list[int] = field(default_factory=list)
    """Indices into ``path`` of the states that end a segment (the corners, where the arm rests)."""


def pose_of(kin: Kinematics, q_full: np.ndarray, frame: int) -> pin.SE3:
    data = kin.model.createData()
    pin.framesForwardKinematics(kin.model, data, q_full)
    return pin.SE3(data.oMf[frame])


def segments_through(start: pin.SE3, poses: list[pin.SE3]) -> list[Segment]:
    out = []
    prev = start
    for pose in poses:
        q0, q1 = pin.Quaternion(prev.rotation), pin.Quaternion(pose.rotation)
        if q0.dot(q1) < 0:  # the short way round
            q1 = pin.Quaternion(-q1.w, -q1.x, -q1.y, -q1.z)
        out.append(Segment(prev.translation.copy(), pose.translation.copy(), q0, q1))
        prev = pose
    return out


class CartesianSolver:
    """IK continuation along segments for one group frame (single-threaded use)."""

    def __init__(self, kin: Kinematics, group: Group, frame: int, checker: Checker, pos_tol_m: float,
                 rot_tol_rad: float) -> None:
        self.model = kin.model
        self.data = kin.model.createData()
        self.group = group
        self.frame = frame
        self.checker = checker
        self.pos_tol = pos_tol_m
        self.rot_tol = rot_tol_rad
        self.v_index = np.array([kin.model.joints[kin.model.getJointId(j)].idx_v for j in group.info.joint_names])

    def follow(self, start: np.ndarray, segments: list[Segment], max_step: float, jump_threshold: float,
               deadline: float) -> CartesianPath:
        import time

        lengths = [s.length() for s in segments]
        total = sum(lengths)
        if total <= 1e-12:
            return CartesianPath(start[None, :].copy(), 1.0, None, [])
        states = [start.copy()]
        units = [0.0]  # step sizes in MoveIt units, per accepted state
        achieved: list[Segment] = []
        done = 0.0
        stop: str | None = None
        breaks: list[int] = []
        for seg, length in zip(segments, lengths, strict=True):
            n = max(1, int(np.ceil(length / max_step - 1e-9)))
            s_prev = 0.0
            k = 1
            while k <= n and stop is None:
                if time.perf_counter() > deadline:
                    stop = "time budget spent"
                    break
                s_next = k / n
                q, reason = self._advance(states[-1], seg, s_prev, s_next, length, 0)
                if q is None:
                    stop = reason
                    break
                for qi, si in q:
                    units.append((si - s_prev) * length)
                    states.append(qi)
                    s_prev = si
                k += 1
            if stop is None:
                achieved.append(seg)
                done += length
                breaks.append(len(states) - 1)
            else:
                if s_prev > 0:
                    cut = seg.at(s_prev)
                    achieved.append(Segment(seg.p0, cut.translation.copy(), seg.q0, pin.Quaternion(cut.rotation)))
                done += s_prev * length
                break
        path = np.array(states)
        if jump_threshold > 0 and len(path) > 2:
            path, units, cut_at = _relative_jump_cut(path, np.array(units), jump_threshold)
            if cut_at is not None:
                stop = f"joint jump above jump_threshold {jump_threshold:g} x the mean step"
                done = float(np.sum(units))
                achieved = _cut_segments(segments, done)
        breaks = sorted({b for b in breaks if 0 < b < len(path) - 1} | {len(path) - 1})
        return CartesianPath(path, min(1.0, done / total), stop, achieved, breaks)

    def _advance(self, q_prev: np.ndarray, seg: Segment, s0: float, s1: float, length: float,
                 depth: int) -> tuple[list[tuple[np.ndarray, float]] | None, str]:
        """States reaching seg.at(s1) from q_prev (at s0), halving the step where the line needs it."""
        q = self._solve(q_prev, seg.at(s1))
        reason = "no IK solution continues the path"
        if q is not None:
            travel = (s1 - s0) * length
            jump = float(np.max(np.abs(q - q_prev)))
            if jump > max(MAX_JOINT_STEP_FLOOR_RAD, MAX_JOINT_RATE * travel):
                reason = "joint jump (configuration flip or singularity)"
            elif self._on_line(0.5 * (q + q_prev), seg.at(0.5 * (s0 + s1))):
                if self.checker.motion_valid(q_prev, q):
                    return [(q, s1)], ""
                bad = self.checker.first_collision(q)
                return None, "collision" + (f" between {bad[0]} and {bad[1]}" if bad else " or path constraint")
            else:
                reason = "joint-space segment leaves the line"
        if depth >= MAX_BISECTIONS:
            return None, reason
        mid = 0.5 * (s0 + s1)
        first, why = self._advance(q_prev, seg, s0, mid, length, depth + 1)
        if first is None:
            return None, why
        second, why = self._advance(first[-1][0], seg, mid, s1, length, depth + 1)
        if second is None:
            return None, why
        return first + second, ""

    def _full(self, q_group: np.ndarray) -> np.ndarray:
        return self.checker.full(q_group)

    def _error(self, q_group: np.ndarray, target: pin.SE3) -> tuple[float, float]:
        pin.framesForwardKinematics(self.model, self.data, self._full(q_group))
        cur = self.data.oMf[self.frame]
        return (float(np.linalg.norm(cur.translation - target.translation)),
                float(np.linalg.norm(pin.log3(cur.rotation.T @ target.rotation))))

    def _on_line(self, q_group: np.ndarray, target: pin.SE3) -> bool:
        dp, dr = self._error(q_group, target)
        return dp <= self.pos_tol * MIDPOINT_TOLERANCE_SHARE and dr <= self.rot_tol * MIDPOINT_TOLERANCE_SHARE

    def _solve(self, seed: np.ndarray, target: pin.SE3) -> np.ndarray | None:
        """Damped least squares from ``seed`` (nearby), clipped to the limits; None if it stalls."""
        model, data, g = self.model, self.data, self.group
        q_full = self._full(seed)
        pos_tol, rot_tol = self.pos_tol * IK_TOLERANCE_SHARE, self.rot_tol * IK_TOLERANCE_SHARE
        eye = np.eye(6)
        for _ in range(IK_ITERATIONS):
            pin.framesForwardKinematics(model, data, q_full)
            cur = data.oMf[self.frame]
            err_m = cur.actInv(target)
            err = pin.log6(err_m).vector
            if np.linalg.norm(cur.translation - target.translation) <= pos_tol and \
                    np.linalg.norm(err[3:]) <= rot_tol:
                return q_full[g.q_index].copy()
            jac = pin.computeFrameJacobian(model, data, q_full, self.frame, pin.ReferenceFrame.LOCAL)[:, self.v_index]
            jac = pin.Jlog6(err_m.inverse()) @ jac
            dq = jac.T @ np.linalg.solve(jac @ jac.T + IK_DAMPING * eye, err)
            q_full[g.q_index] = np.clip(q_full[g.q_index] + dq, g.lower, g.upper)
        return None


def _relative_jump_cut(path: np.ndarray, units: np.ndarray, factor: float
                       ) -> tuple[np.ndarray, np.ndarray, int | None]:
    """MoveIt's relative test: cut before the first step whose joint distance per unit of tip
    motion exceeds ``factor`` x the mean over the path."""
    dist = np.linalg.norm(np.diff(path, axis=0), axis=1)
    rate = dist / np.maximum(units[1:], 1e-12)
    limit = factor * float(np.mean(rate))
    over = np.flatnonzero(rate > limit)
    if len(over) == 0:
        return path, units, None
    k = int(over[0])  # step k goes from state k to k + 1
    return path[:k + 1], units[:k + 1], k


def _cut_segments(segments: list[Segment], done: float) -> list[Segment]:
    out = []
    for seg in segments:
        length = seg.length()
        if done >= length - 1e-12:
            out.append(seg)
            done -= length
            continue
        if done > 1e-12:
            cut = seg.at(done / length)
            out.append(Segment(seg.p0, cut.translation.copy(), seg.q0, pin.Quaternion(cut.rotation)))
        break
    return out


def _candidates(seg: Segment, p: np.ndarray, r: np.ndarray) -> list[float]:
    """Parameters of the points on ``seg`` nearest to position ``p`` and to orientation ``r``."""
    out = []
    d = seg.p1 - seg.p0
    dd = float(d @ d)
    if dd > 1e-12:
        out.append(float(np.clip((p - seg.p0) @ d / dd, 0.0, 1.0)))
    if seg.q0.angularDistance(seg.q1) > 1e-9:
        lo, hi = 0.0, 1.0
        for _ in range(ROTATION_REFINEMENTS):  # slerp is a geodesic: the angle to r is unimodal enough
            grid = np.linspace(lo, hi, ROTATION_SAMPLES + 1)
            angles = [float(np.linalg.norm(pin.log3(seg.q0.slerp(float(s), seg.q1).matrix().T @ r))) for s in grid]
            k = int(np.argmin(angles))
            step = (hi - lo) / ROTATION_SAMPLES
            lo, hi = max(0.0, grid[k] - step), min(1.0, grid[k] + step)
        out.append(float(grid[k]))
    return out or [0.0]


class Corridor:
    """Rows whose tip stays near the achieved line segments (the gate's Cartesian check)."""

    def __init__(self, kin: Kinematics, checker: Checker, frame: int, segments: list[Segment], pos_tol_m: float,
                 rot_tol_rad: float) -> None:
        self.model = kin.model
        self.data = kin.model.createData()
        self.checker = checker
        self.frame = frame
        self.segments = segments
        self.pos_tol = pos_tol_m
        self.rot_tol = rot_tol_rad

    def deviation(self, q_group: np.ndarray) -> tuple[float, float]:
        """(metres from the polyline, radians from the slerped orientation at the nearest point)."""
        pin.framesForwardKinematics(self.model, self.data, self.checker.full(q_group))
        cur = self.data.oMf[self.frame]
        p, r = cur.translation, cur.rotation
        best = (np.inf, np.inf)
        for seg in self.segments:
            for s in _candidates(seg, p, r):
                ref = seg.at(s)
                dev = (float(np.linalg.norm(p - ref.translation)), float(np.linalg.norm(pin.log3(ref.rotation.T @ r))))
                if dev[0] <= self.pos_tol and dev[1] <= self.rot_tol:
                    return dev
                best = min(best, dev)
        return best

    def accept(self, qs_group: np.ndarray) -> np.ndarray:
        out = np.empty(len(qs_group), dtype=bool)
        for i, q in enumerate(qs_group):
            dp, dr = self.deviation(q)
            out[i] = dp <= self.pos_tol and dr <= self.rot_tol
        return out
