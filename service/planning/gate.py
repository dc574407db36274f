"""The last check before a trajectory leaves the core, on the sampled rows themselves.

A trajectory passes when

- every row is inside the joint position limits (``POSITION_TOLERANCE_RAD``);
- the finite-difference velocity between consecutive rows is within the velocity limit x
  ``max_velocity_scaling_factor`` x (1 + ``VELOCITY_TOLERANCE``);
- the finite-difference acceleration (second difference over three rows) is within the
  acceleration limit x ``max_acceleration_scaling_factor`` x (1 + ``ACCELERATION_TOLERANCE``);
- the straight joint-space segment between every two consecutive rows is collision-free in
  the sense of :mod:`.checker` (states <= 0.01 rad apart).

Rows are what the client plays, so this is the guarantee: the arm moving linearly between
rows stays inside the limits and out of collision at the checker's resolution.
"""

from __future__ import annotations

import numpy as np

from .checker import Checker

POSITION_TOLERANCE_RAD = 1e-9
VELOCITY_TOLERANCE = 0.001
"""Finite differences of an exact trajectory under its limits can exceed them by sampling alone."""
ACCELERATION_TOLERANCE = 0.02


def limit_violation(times: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray, vmax: np.ndarray,
                    amax: np.ndarray) -> str | None:
    """Why the rows break a limit (for logs), or None. ``vmax``/``amax`` already scaled."""
    if np.any(q < lower - POSITION_TOLERANCE_RAD) or np.any(q > upper + POSITION_TOLERANCE_RAD):
        return "position limit"
    dt = np.diff(times)
    if np.any(dt <= 0):
        return "times not increasing"
    if len(q) < 2:
        return None
    vel = np.diff(q, axis=0) / dt[:, None]
    if np.any(np.abs(vel) > vmax * (1 + VELOCITY_TOLERANCE)):
        return "velocity limit"
    if len(q) >= 3:
        acc = 2 * np.diff(vel, axis=0) / (dt[:-1] + dt[1:])[:, None]
        if np.any(np.abs(acc) > amax * (1 + ACCELERATION_TOLERANCE)):
            return "acceleration limit"
    return None


def gate(times: np.ndarray, q: np.ndarray, checker: Checker, vmax: np.ndarray, amax: np.ndarray) -> str | None:
    """None when the sampled trajectory may be sent, else the first reason it may not."""
    g = checker.group
    why = limit_violation(times, q, g.lower, g.upper, vmax, amax)
    if why:
        return why
    if not checker.path_valid(q):
        return "collision between rows"
    return None
