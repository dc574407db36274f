"""The not-a-knot cubic spline through a path's waypoints, compiled (numba).

The same spline as ``scipy.interpolate.CubicSpline(x, y, bc_type="not-a-knot")`` -- the same
equations for the knot slopes, solved by the same method (LU with partial pivoting, as
LAPACK's banded solver) and the same piecewise-polynomial evaluation -- without scipy's
per-call Python: the fit took ~0.15 ms of the ~0.7 ms timing stage of a plan; here ~10 us.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _solve_tridiagonal(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for tridiagonal A (``lower[i]`` = A[i+1, i], ``diag[i]`` = A[i, i],
    ``upper[i]`` = A[i, i+1]); b is (n, k). Gaussian elimination with partial pivoting: a row
    swap fills one more superdiagonal, kept in ``c2``."""
    n = diag.shape[0]
    c0 = diag.copy()
    c1 = np.zeros(n)
    c1[: n - 1] = upper
    c2 = np.zeros(n)
    x = b.copy()
    k = b.shape[1]
    for i in range(n - 1):
        if abs(lower[i]) > abs(c0[i]):  # row i+1 has the larger entry in column i: it pivots
            p0, p1, p2 = lower[i], c0[i + 1], c1[i + 1]
            q0, q1, q2 = c0[i], c1[i], c2[i]
            for j in range(k):
                x[i, j], x[i + 1, j] = x[i + 1, j], x[i, j]
        else:
            p0, p1, p2 = c0[i], c1[i], c2[i]
            q0, q1, q2 = lower[i], c0[i + 1], c1[i + 1]
        m = q0 / p0
        c0[i], c1[i], c2[i] = p0, p1, p2
        c0[i + 1], c1[i + 1], c2[i + 1] = q1 - m * p1, q2 - m * p2, 0.0
        for j in range(k):
            x[i + 1, j] -= m * x[i, j]
    for j in range(k):
        x[n - 1, j] /= c0[n - 1]
        if n > 1:
            x[n - 2, j] = (x[n - 2, j] - c1[n - 2] * x[n - 1, j]) / c0[n - 2]
        for i in range(n - 3, -1, -1):
            x[i, j] = (x[i, j] - c1[i] * x[i + 1, j] - c2[i] * x[i + 2, j]) / c0[i]
    return x


@nb.njit(cache=True)
def fit(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Coefficients c[4, n-1, dof] of the not-a-knot cubic spline through (x[i], y[i]), n >= 3,
    x strictly increasing: on [x[i], x[i+1]], y(t) = ((c0 h + c1) h + c2) h + c3 with h = t - x[i]."""
    n = x.shape[0]
    dof = y.shape[1]
    dx = np.empty(n - 1)
    slope = np.empty((n - 1, dof))
    for i in range(n - 1):
        dx[i] = x[i + 1] - x[i]
        for j in range(dof):
            slope[i, j] = (y[i + 1, j] - y[i, j]) / dx[i]
    lower = np.zeros(n - 1)
    diag = np.zeros(n)
    upper = np.zeros(n - 1)
    b = np.empty((n, dof))
    if n == 3:  # both ends not-a-knot through 3 points: the parabola
        diag[0], upper[0] = 1.0, 1.0
        lower[0], diag[1], upper[1] = dx[1], 2.0 * (dx[0] + dx[1]), dx[0]
        lower[1], diag[2] = 1.0, 1.0
        for j in range(dof):
            b[0, j] = 2.0 * slope[0, j]
            b[1, j] = 3.0 * (dx[0] * slope[1, j] + dx[1] * slope[0, j])
            b[2, j] = 2.0 * slope[1, j]
    else:
        for i in range(1, n - 1):
            diag[i] = 2.0 * (dx[i - 1] + dx[i])
            upper[i] = dx[i - 1]
            lower[i - 1] = dx[i]
            for j in range(dof):
                b[i, j] = 3.0 * (dx[i] * slope[i - 1, j] + dx[i - 1] * slope[i, j])
        d = x[2] - x[0]
        diag[0], upper[0] = dx[1], d
        for j in range(dof):
            b[0, j] = ((dx[0] + 2.0 * d) * dx[1] * slope[0, j] + dx[0] ** 2 * slope[1, j]) / d
        d = x[n - 1] - x[n - 3]
        diag[n - 1], lower[n - 2] = dx[n - 3], d
        for j in range(dof):
            b[n - 1, j] = (dx[n - 2] ** 2 * slope[n - 3, j] + (2.0 * d + dx[n - 2]) * dx[n - 3] * slope[n - 2, j]) / d
    s = _solve_tridiagonal(lower, diag, upper, b)
    c = np.empty((4, n - 1, dof))
    for i in range(n - 1):
        for j in range(dof):
            t = (s[i, j] + s[i + 1, j] - 2.0 * slope[i, j]) / dx[i]
            c[0, i, j] = t / dx[i]
            c[1, i, j] = (slope[i, j] - s[i, j]) / dx[i] - t
            c[2, i, j] = s[i, j]
            c[3, i, j] = y[i, j]
    return c


@nb.njit(cache=True)
def evaluate(x: np.ndarray, c: np.ndarray, t: np.ndarray, derivative: int) -> np.ndarray:
    """The spline (``derivative`` 0), or its first or second derivative, at t[m]: (m, dof).
    Beyond the ends the end pieces extend, as scipy's default."""
    m = t.shape[0]
    n = x.shape[0]
    dof = c.shape[2]
    out = np.empty((m, dof))
    for k in range(m):
        i = np.searchsorted(x, t[k], side="right") - 1
        i = min(max(i, 0), n - 2)
        h = t[k] - x[i]
        for j in range(dof):
            a0, a1, a2, a3 = c[0, i, j], c[1, i, j], c[2, i, j], c[3, i, j]
            if derivative == 0:
                out[k, j] = ((a0 * h + a1) * h + a2) * h + a3
            elif derivative == 1:
                out[k, j] = (3.0 * a0 * h + 2.0 * a1) * h + a2
            else:
                out[k, j] = 6.0 * a0 * h + 2.0 * a1
    return out
