"""Time parameterization and fixed-period sampling of a joint-space path.

Two ways to give a path of waypoints a timing:

- :func:`toppra_spline`: a cubic spline through the waypoints, timed by TOPP-RA (compiled,
  :mod:`.topp`) under joint velocity and acceleration limits (time-optimal, smooth, but the spline may leave the
  straight segments the planner checked -- the gate re-checks it);
- :func:`stop_at_corners`: the polyline itself, each straight segment a synchronized
  rest-to-rest trapezoidal profile (never leaves the checked segments; slower).

Limits handed to TOPP-RA are the robot's times the request's scaling factors times
``TOPPRA_LIMIT_MARGIN``, because TOPP-RA overshoots its limits slightly between gridpoints.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

TOPPRA_GRIDPOINTS = 50
"""Fixed TOPP-RA grid (its automatic choice is ~130 points and ~2.5x slower; < 50 breaks limits)."""
TOPP_MIN_GRIDPOINTS = 100
TOPP_GRIDPOINTS_PER_SEGMENT = 20
TOPP_MAX_GRIDPOINTS = 1000
TOPPRA_LIMIT_MARGIN = 0.97
"""Fraction of the (scaled) velocity and acceleration limits TOPP-RA plans against."""

Trajectory = Callable[[np.ndarray], np.ndarray]
"""t (seconds, shape (N,)) -> positions (N, dof)."""


class TimingError(RuntimeError):
    """No timing for this path; a repair (denser waypoints, stops at corners) may still find one."""


class TooManyRows(TimingError):
    """The motion is longer than a reply may carry at this sample_dt: no repair shortens it."""


def _path_parameter(waypoints: np.ndarray) -> np.ndarray:
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    ss = np.concatenate([[0.0], np.cumsum(seg)])
    return ss / ss[-1]


def densify(waypoints: np.ndarray, factor: int) -> np.ndarray:
    """Each segment cut into ``factor`` equal pieces (waypoints stay, points added on the segments)."""
    if factor <= 1:
        return waypoints
    a, b = waypoints[:-1, None, :], waypoints[1:, None, :]
    t = (np.arange(1, factor + 1) / factor)[None, :, None]
    return np.concatenate([waypoints[:1], (a + t * (b - a)).reshape(-1, waypoints.shape[1])])


def toppra_package_spline(waypoints: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> tuple[Trajectory, float]:
    """A cubic spline through ``waypoints`` timed by the ``toppra`` package on TOPPRA_GRIDPOINTS
    (the reference :func:`toppra_spline` is checked against; ~2 ms, and its accelerations
    overshoot by up to ~10 % between its 50 gridpoints)."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    logging.getLogger("toppra").setLevel(logging.ERROR)
    if len(waypoints) == 2:
        waypoints = densify(waypoints, 2)
    ss = _path_parameter(waypoints)
    path = ta.SplineInterpolator(ss, waypoints)
    vel = constraint.JointVelocityConstraint(np.stack([-vmax, vmax], axis=1))
    acc = constraint.JointAccelerationConstraint(np.stack([-amax, amax], axis=1))
    grid = np.linspace(0.0, path.duration, TOPPRA_GRIDPOINTS)
    instance = algo.TOPPRA([vel, acc], path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    traj = instance.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise TimingError("TOPP-RA found no feasible timing")
    duration = float(traj.duration)
    if not np.isfinite(duration) or duration <= 0:
        raise TimingError(f"TOPP-RA returned a duration of {duration}")
    return (lambda t: np.asarray(traj(np.clip(t, 0.0, duration)), dtype=float)), duration


def toppra_spline(waypoints: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
                  gridpoints: int | None = None) -> tuple[Trajectory, float]:
    """A TOPP-RA-timed cubic spline through ``waypoints``: (position function, duration s).

    The spline of :func:`toppra_package_spline` (not-a-knot, chord-length parameter; compiled
    in :mod:`.spline`), timed by the compiled TOPP-RA of :mod:`.topp` on ``gridpoints``
    (default :func:`topp_gridpoints`): ~0.1 ms, durations within ~1 % of the package's,
    accelerations within ~2 % of the limits."""
    from . import topp

    if len(waypoints) == 2:
        waypoints = densify(waypoints, 2)
    ss, coefficients, grid, speed, u, t_grid, outcome = topp.timed_spline(
        np.ascontiguousarray(waypoints, dtype=float), np.asarray(vmax, float), np.asarray(amax, float),
        gridpoints or topp_gridpoints(len(waypoints)))
    if outcome != topp.TIMED:
        raise TimingError(topp.UNTIMED[outcome])
    duration = float(t_grid[-1])

    def position(t: np.ndarray) -> np.ndarray:
        return topp.spline_positions(ss, coefficients, grid, speed, u, t_grid,
                                     np.atleast_1d(np.asarray(t, dtype=float)))

    return position, duration


def topp_gridpoints(n_waypoints: int) -> int:
    """Grid of the compiled TOPP-RA: fine enough that q' and q'' barely change between points."""
    return int(min(TOPP_MAX_GRIDPOINTS, max(TOPP_MIN_GRIDPOINTS, TOPP_GRIDPOINTS_PER_SEGMENT * (n_waypoints - 1))))


def _segment_profile(length: float, v: float, a: float) -> tuple[float, float, float]:
    """(time to accelerate, time at top speed, top speed) of a rest-to-rest trapezoid."""
    t_acc = v / a
    if a * t_acc * t_acc >= length:  # triangle: never reaches v
        t_acc = np.sqrt(length / a)
        return t_acc, 0.0, a * t_acc
    return t_acc, (length - a * t_acc * t_acc) / v, v


def stop_at_corners(waypoints: np.ndarray, vmax: np.ndarray, amax: np.ndarray, period: float | None = None
                    ) -> tuple[Trajectory, float]:
    """The polyline, each segment a synchronized rest-to-rest trapezoid (exact limits, no spline).

    ``period``: each segment's duration is stretched to a whole number of periods (the profile
    slowed uniformly, so within the limits). Rows sampled every ``period`` then fall exactly on
    the corners, and the polyline through them is the path's own: rows that straddled a corner
    cut it, and near an obstacle that chord is what the gate refused.
    """
    segments = []
    t0 = 0.0
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        d = b - a
        moving = np.abs(d) > 1e-12
        if not moving.any():
            continue
        # Unit path speed s in [0, 1]: joint i moves d_i * s, so s' <= v_i / |d_i| for all i.
        v = float(np.min(vmax[moving] / np.abs(d[moving])))
        acc = float(np.min(amax[moving] / np.abs(d[moving])))
        ta_, tc, vp = _segment_profile(1.0, v, acc)
        span = 2 * ta_ + tc
        if period:
            stretched = float(np.ceil(span / period - 1e-9)) * period
            slow, span = span / stretched, stretched
        else:
            slow = 1.0
        segments.append((t0, a, d, ta_, tc, vp, acc, slow))
        t0 += span
    if not segments:
        raise TimingError("the path does not move")
    duration = t0
    end = waypoints[-1]

    def position(t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.repeat(end[None, :], len(t), axis=0)
        starts = np.array([s[0] for s in segments])
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(segments) - 1)
        for k, (s0, a, d, ta_, tc, vp, acc, slow) in enumerate(segments):
            mask = (which == k) & (t <= duration)
            if not mask.any():
                continue
            tau = (t[mask] - s0) * slow
            s = np.where(tau < ta_, 0.5 * acc * tau**2,
                         np.where(tau < ta_ + tc, 0.5 * acc * ta_**2 + vp * (tau - ta_),
                                  1.0 - 0.5 * acc * np.clip(2 * ta_ + tc - tau, 0.0, None) ** 2))
            out[mask] = a[None, :] + np.clip(s, 0.0, 1.0)[:, None] * d[None, :]
        return out

    return position, duration


def sample(position: Trajectory, duration: float, dt: float, start: np.ndarray, goal: np.ndarray,
           max_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows at t = 0, dt, 2 dt, ... and a last row at ``duration``: (times, positions).

    The first row is exactly ``start`` and the last exactly ``goal``; every interval is dt
    except the last, which is (0, dt].
    """
    n = int(np.ceil(duration / dt - 1e-9))
    times = np.arange(n) * dt
    times = np.append(times, max(duration, times[-1] + 1e-6))
    if len(times) > max_rows:
        raise TooManyRows(f"{len(times)} rows at sample_dt {dt} s exceed the limit of {max_rows}")
    q = position(times)
    q[0] = start
    q[-1] = goal
    return times, q
