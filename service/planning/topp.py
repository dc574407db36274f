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


@nb.njit(cache=True)
def _max_x(cu, cx, d, n, x_cap):
    """Largest x in [0, x_cap] for which some u satisfies cu[k] u + cx[k] x <= d[k], k < n
    (-1 when even x = 0 is infeasible). Each pair of a lower and an upper bound on u gives one
    linear bound on x; x = 0 is checked directly."""
    lo_u, hi_u = -np.inf, np.inf
    for k in range(n):
        if cu[k] > 0:
            hi_u = min(hi_u, d[k] / cu[k])
        elif cu[k] < 0:
            lo_u = max(lo_u, d[k] / cu[k])
        elif d[k] < 0:
            return -1.0
    if lo_u > hi_u + 1e-12:
        return -1.0
    best = x_cap
    for k in range(n):
        if cu[k] == 0:
            if cx[k] > 0:
                best = min(best, d[k] / cx[k])
            continue
        # u bound of k: u <= / >= (d - cx x) / cu = a x + b
        ak, bk = -cx[k] / cu[k], d[k] / cu[k]
        if cu[k] > 0:
            continue
        for m in range(n):
            if cu[m] <= 0:
                continue
            am, bm = -cx[m] / cu[m], d[m] / cu[m]
            # lower k <= upper m: (ak - am) x <= bm - bk
            if ak - am > 0:
                best = min(best, (bm - bk) / (ak - am))
    return max(best, 0.0)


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
