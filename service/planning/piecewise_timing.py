"""Timing a path that comes to rest at chosen corners (a Cartesian path's waypoints).

A spline through a sharp corner of the joint path needs an acceleration spike that TOPP-RA's
grid misses, so the gate refuses it and the core's ladder ends in stop-at-every-row timing.
Here each piece between rests gets its own rest-to-rest timing, the pieces are joined in
time into one trajectory, sampled once at ``sample_dt`` and gated once. Same ladder as the
core (:mod:`.core`): spline x1, x2, x4, then the polyline stopping at every corner.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from plansidecar.protocol.limits import MAX_TRAJECTORY_ROWS

from .gate import gate
from .timing import (
    TOPPRA_LIMIT_MARGIN,
    TimingError,
    TooManyRows,
    Trajectory,
    densify,
    sample,
    stop_at_corners,
    toppra_spline,
)

LADDER = (("spline", 1), ("spline", 2), ("spline", 4), ("corners", 1))


def _joined(parts: list[tuple[Trajectory, float]]) -> tuple[Trajectory, float]:
    starts = np.concatenate([[0.0], np.cumsum([d for _, d in parts])])

    def position(t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(parts) - 1)
        out = np.empty((len(t), 0))
        for k, (fn, duration) in enumerate(parts):
            mask = which == k
            if mask.any():
                values = fn(np.clip(t[mask] - starts[k], 0.0, duration))
                if out.shape[1] == 0:
                    out = np.empty((len(t), values.shape[1]))
                out[mask] = values
        return out

    return position, float(starts[-1])


def timed_rows(path: np.ndarray, breaks: list[int], checker: Any, vmax: np.ndarray, amax: np.ndarray,
               dt: float, stage: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Rows resting at ``breaks`` (indices into ``path``) that pass the gate, or None.

    ``stage(name, seconds)`` records time_parameterize_s / validate_s. Raises TimingError when
    the motion needs more rows than a reply may carry.
    """
    import time

    v, a = vmax * TOPPRA_LIMIT_MARGIN, amax * TOPPRA_LIMIT_MARGIN
    cuts = [0, *[b for b in breaks if 0 < b < len(path) - 1], len(path) - 1]
    pieces = [path[i:j + 1] for i, j in zip(cuts[:-1], cuts[1:], strict=True)]
    pieces = [p for p in pieces if np.max(np.abs(p[-1] - p[0])) > 0 or len(p) > 2]
    for kind, factor in LADDER:
        t = time.perf_counter()
        try:
            parts = [toppra_spline(densify(p, factor), v, a) if kind == "spline" else stop_at_corners(p, v, a, dt)
                     for p in pieces]
            position, duration = _joined(parts)
            times, q = sample(position, duration, dt, path[0], path[-1], MAX_TRAJECTORY_ROWS)
        except TooManyRows:
            stage("time_parameterize_s", time.perf_counter() - t)
            raise
        except TimingError:
            stage("time_parameterize_s", time.perf_counter() - t)
            continue
        except Exception:  # noqa: BLE001 - toppra raises assorted numerical errors on degenerate paths
            stage("time_parameterize_s", time.perf_counter() - t)
            continue
        stage("time_parameterize_s", time.perf_counter() - t)
        t = time.perf_counter()
        why = gate(times, q, checker, vmax, amax)
        stage("validate_s", time.perf_counter() - t)
        if why is None:
            return times, q
    return None
