"""TOPP-RA for joint velocity and acceleration limits, compiled: the time-optimal timing of a path.

The algorithm of Pham & Pham (2018, "A new approach to time-optimal path parameterization
based on reachability analysis"), specialised to the two constraints the core uses, so each
step's 2-variable LP has a closed form and the whole pass runs in one numba call (~0.1 ms for
a few hundred gridpoints instead of ~3 ms of Python in the ``toppra`` package for 50).

Path parameter s in [0, 1] on gridpoints s_0 .. s_N; x = (ds/dt)^2, u = d2s/dt2, constant
between gridpoints (x_{i+1} = x_i + 2 (s_{i+1} - s_i) u_i; the "constant acceleration"
parametrization). Joint velocity q'(s) sqrt(x) and acceleration q'(s) u + q''(s) x are limited
at both ends of every grid interval (toppra's "interpolation" discretization):

- backward pass: the largest x_i from which the rest of the path can still be followed
  to a stop (the controllable sets [0, hi_i]);
- forward pass: from rest, the largest u_i that keeps x_{i+1} in [0, hi_{i+1}].

Between gridpoints q' and q'' still vary, so limits can be exceeded slightly there: callers
plan against limits a little below the real ones, and the core's gate checks the sampled rows.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .spline import evaluate, fit


@nb.njit(cache=True)
def _max_x(cu, cx, d, n, x_cap):
    """Largest x in [0, x_cap] for which some u satisfies cu[k] u + cx[k] x <= d[k], k < n
    (-1 when even x = 0 is infeasible).

    Each row with cu < 0 bounds u from below by a line in x, each with cu > 0 from above; x is
    feasible while the highest lower line is under the lowest upper line. That gap is concave
    in x and non-negative at 0 (checked first), so from x_cap each step to where the two lines
    active at x cross moves down onto the largest feasible x, in a few steps (against a pass
    over every pair of lines: ~3x less work per gridpoint). The gap has at most n - 1 corners,
    so the walk ends within n steps."""
    lo_u, hi_u = -np.inf, np.inf
    best = x_cap
    for k in range(n):
        if cu[k] > 0:
            hi_u = min(hi_u, d[k] / cu[k])
        elif cu[k] < 0:
            lo_u = max(lo_u, d[k] / cu[k])
        elif d[k] < 0:
            return -1.0
        elif cx[k] > 0:
            best = min(best, d[k] / cx[k])
    if lo_u > hi_u + 1e-12:
        return -1.0
    best = max(best, 0.0)
    if best == np.inf:
        # No cap: start from where the steepest lower line crosses the flattest upper one
        # (no larger x is feasible), or there is no bound at all.
        a_low, b_low, a_high, b_high = -np.inf, 0.0, np.inf, 0.0
        for k in range(n):
            if cu[k] != 0:
                a, b = -cx[k] / cu[k], d[k] / cu[k]
                if cu[k] < 0 and a > a_low:
                    a_low, b_low = a, b
                elif cu[k] > 0 and a < a_high:
                    a_high, b_high = a, b
        if not a_low - a_high > 0:
            return best
        best = max((b_high - b_low) / (a_low - a_high), 0.0)
    for _step in range(n + 1):
        low, k_low = -np.inf, -1
        high, k_high = np.inf, -1
        for k in range(n):
            if cu[k] < 0:
                v = -cx[k] / cu[k] * best + d[k] / cu[k]
                if v > low:
                    low, k_low = v, k
            elif cu[k] > 0:
                v = -cx[k] / cu[k] * best + d[k] / cu[k]
                if v < high:
                    high, k_high = v, k
        if k_low < 0 or k_high < 0 or low <= high:
            return best
        ak, bk = -cx[k_low] / cu[k_low], d[k_low] / cu[k_low]
        am, bm = -cx[k_high] / cu[k_high], d[k_high] / cu[k_high]
        if ak - am <= 0:
            return 0.0  # the gap only shrinks towards 0; x = 0 was feasible up to rounding
        crossing = max((bm - bk) / (ak - am), 0.0)
        if crossing >= best:
            return best
        best = crossing
    return best


@nb.njit(cache=True)
def _max_u(cu, cx, d, n, x):
    """Largest u with cu u + cx x <= d for all k (the best compromise if none: the lower bound)."""
    lo_u, hi_u = -np.inf, np.inf
    for k in range(n):
        r = d[k] - cx[k] * x
        if cu[k] > 0:
            hi_u = min(hi_u, r / cu[k])
        elif cu[k] < 0:
            lo_u = max(lo_u, r / cu[k])
    return hi_u if hi_u >= lo_u else lo_u


@nb.njit(cache=True)
def _constraints(qs, qss, vmax2, amax, ds, i, x_next_hi, cu, cx, d):
    """Rows cu u + cx x <= d of grid interval i; returns their count."""
    dof = qs.shape[1]
    n = 0
    two = 2.0 * ds
    for j in range(dof):
        a0, b0 = qs[i, j], qss[i, j]
        a1, b1 = qs[i + 1, j] + two * qss[i + 1, j], qss[i + 1, j]  # at s_{i+1}, x_{i+1} = x + 2 ds u
        cu[n], cx[n], d[n] = a0, b0, amax[j]
        cu[n + 1], cx[n + 1], d[n + 1] = -a0, -b0, amax[j]
        cu[n + 2], cx[n + 2], d[n + 2] = a1, b1, amax[j]
        cu[n + 3], cx[n + 3], d[n + 3] = -a1, -b1, amax[j]
        n += 4
        if qs[i, j] != 0.0:
            cu[n], cx[n], d[n] = 0.0, qs[i, j] * qs[i, j], vmax2[j]
            n += 1
    # x_{i+1} in [0, hi_{i+1}] (hi already below the velocity limit at s_{i+1})
    cu[n], cx[n], d[n] = two, 1.0, x_next_hi
    cu[n + 1], cx[n + 1], d[n + 1] = -two, -1.0, 0.0
    return n + 2


@nb.njit(cache=True)
def topp(grid, qs, qss, vmax, amax):
    """(x[N+1], u[N], ok): squared path speed at each gridpoint and path acceleration per
    interval, from rest to rest; ok False when no timing exists."""
    npts = grid.shape[0]
    dof = qs.shape[1]
    vmax2 = vmax * vmax
    rows = 5 * dof + 2
    cu, cx, d = np.empty(rows), np.empty(rows), np.empty(rows)
    xv = np.empty(npts)
    for i in range(npts):
        cap = np.inf
        for j in range(dof):
            if qs[i, j] != 0.0:
                cap = min(cap, vmax2[j] / (qs[i, j] * qs[i, j]))
        xv[i] = cap
    hi = np.empty(npts)
    hi[npts - 1] = 0.0  # stop at the end
    for i in range(npts - 2, -1, -1):
        n = _constraints(qs, qss, vmax2, amax, grid[i + 1] - grid[i], i, hi[i + 1], cu, cx, d)
        h = _max_x(cu, cx, d, n, xv[i])
        if h < 0:
            return np.zeros(npts), np.zeros(npts - 1), False
        hi[i] = h
    x = np.zeros(npts)
    u = np.zeros(npts - 1)
    for i in range(npts - 1):
        ds = grid[i + 1] - grid[i]
        n = _constraints(qs, qss, vmax2, amax, ds, i, hi[i + 1], cu, cx, d)
        ui = _max_u(cu, cx, d, n, x[i])
        xn = x[i] + 2.0 * ds * ui
        xn = min(max(xn, 0.0), hi[i + 1])
        u[i] = (xn - x[i]) / (2.0 * ds)
        x[i + 1] = xn
    return x, u, True


TIMED = 0
REPEATED_WAYPOINT = 1
INFEASIBLE = 2
STOPS_INSIDE = 3
BAD_DURATION = 4
UNTIMED = {REPEATED_WAYPOINT: "the path repeats a waypoint", INFEASIBLE: "TOPP-RA found no feasible timing",
           STOPS_INSIDE: "TOPP-RA stops inside the path", BAD_DURATION: "TOPP-RA found no finite positive duration"}
"""Why :func:`timed_spline` found no timing, by its outcome."""


@nb.njit(cache=True)
def timed_spline(waypoints, vmax, amax, npts):
    """The not-a-knot spline through ``waypoints`` (chord-length parameter s in [0, 1]) timed
    by :func:`topp` on ``npts`` even gridpoints, in one compiled call (the same steps in numpy
    cost ~0.13 ms of Python per timing): (ss, coefficients, grid, speed, u, t_grid, outcome),
    ``outcome`` :data:`TIMED` or why there is no timing."""
    n, dof = waypoints.shape
    ss = np.zeros(n)
    for i in range(1, n):
        sq = 0.0
        for j in range(dof):
            d = waypoints[i, j] - waypoints[i - 1, j]
            sq += d * d
        seg = np.sqrt(sq)
        if seg <= 1e-12:
            return ss, np.zeros((4, 1, dof)), ss, ss, ss, ss, REPEATED_WAYPOINT
        ss[i] = ss[i - 1] + seg
    ss /= ss[n - 1]
    coefficients = fit(ss, waypoints)
    grid = np.empty(npts)
    step = 1.0 / (npts - 1)
    for i in range(npts):
        grid[i] = i * step
    grid[npts - 1] = 1.0
    x, u, ok = topp(grid, evaluate(ss, coefficients, grid, 1), evaluate(ss, coefficients, grid, 2), vmax, amax)
    if not ok:
        return ss, coefficients, grid, x, u, x, INFEASIBLE
    speed = np.sqrt(x)
    t_grid = np.zeros(npts)
    for i in range(npts - 1):
        both = speed[i] + speed[i + 1]
        if both <= 0:
            return ss, coefficients, grid, speed, u, t_grid, STOPS_INSIDE
        t_grid[i + 1] = t_grid[i] + 2.0 * (grid[i + 1] - grid[i]) / both
    duration = t_grid[npts - 1]
    if not np.isfinite(duration) or duration <= 0:
        return ss, coefficients, grid, speed, u, t_grid, BAD_DURATION
    return ss, coefficients, grid, speed, u, t_grid, TIMED


@nb.njit(cache=True)
def spline_positions(ss, coefficients, grid, speed, u, t_grid, t):
    """Positions (m, dof) at times t[m] of a :func:`timed_spline` (clamped to [0, duration]):
    s(t) from the constant path acceleration of t's grid interval, then the spline at s."""
    m = t.shape[0]
    last = u.shape[0] - 1
    duration = t_grid[t_grid.shape[0] - 1]
    s_t = np.empty(m)
    for k in range(m):
        tk = min(max(t[k], 0.0), duration)
        i = min(max(np.searchsorted(t_grid, tk, side="right") - 1, 0), last)
        tau = tk - t_grid[i]
        s_t[k] = min(max(grid[i] + speed[i] * tau + 0.5 * u[i] * tau * tau, grid[i]), grid[i + 1])
    return evaluate(ss, coefficients, s_t, 0)
