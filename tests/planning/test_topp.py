"""The compiled TOPP-RA (service/planning/topp.py) against the toppra package and the limits."""

from __future__ import annotations

import numpy as np
import pytest

from plansidecar.service.planning.timing import (
    TimingError,
    sample,
    stop_at_corners,
    toppra_package_spline,
    toppra_spline,
)

VMAX = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
AMAX = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])


def _paths(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.uniform(-0.6, 0.6, (int(rng.integers(2, 10)), 7)), axis=0) for _ in range(n)]


def test_sampled_rows_stay_within_velocity_and_acceleration_limits_and_end_at_the_goal():
    for path in _paths(12):
        position, duration = toppra_spline(path, VMAX * 0.97, AMAX * 0.97)
        times, q = sample(position, duration, 0.02, path[0], path[-1], 100_000)
        dt = np.diff(times)
        vel = np.diff(q, axis=0) / dt[:, None]
        acc = 2 * np.diff(vel, axis=0) / (dt[:-1] + dt[1:])[:, None]
        assert np.all(np.abs(vel) <= VMAX * 1.001)
        assert np.all(np.abs(acc) <= AMAX * 1.02)
        np.testing.assert_allclose(position(np.array([duration]))[0], path[-1], atol=1e-9)
        np.testing.assert_allclose(position(np.array([0.0]))[0], path[0], atol=1e-9)


def test_durations_match_the_toppra_package_within_a_few_percent():
    ratios = [toppra_spline(p, VMAX, AMAX)[1] / toppra_package_spline(p, VMAX, AMAX)[1] for p in _paths(8, seed=1)]
    assert 0.95 < min(ratios) and max(ratios) < 1.05


def test_a_path_that_repeats_a_waypoint_is_a_timing_error():
    path = np.array([[0.0] * 7, [0.1] * 7, [0.1] * 7, [0.3] * 7])
    with pytest.raises(TimingError):
        toppra_spline(path, VMAX, AMAX)


def test_corner_timing_with_a_period_puts_a_row_on_every_corner_and_every_row_on_the_path():
    dt = 0.02
    for path in _paths(12, seed=2):
        position, duration = stop_at_corners(path, VMAX, AMAX, dt)
        times, q = sample(position, duration, dt, path[0], path[-1], 100_000)
        dts = np.diff(times)
        np.testing.assert_allclose(dts, dt, atol=1e-9)  # no short last interval: corners and end on the grid
        corner_rows = [int(np.argmin(np.max(np.abs(q - w), axis=1))) for w in path]
        assert all(np.max(np.abs(q[r] - w)) < 1e-9 for r, w in zip(corner_rows, path, strict=True))
        assert corner_rows == sorted(corner_rows)
        for k in range(len(path) - 1):  # rows between two corners lie on the segment joining them
            a, d = path[k], path[k + 1] - path[k]
            seg = q[corner_rows[k]:corner_rows[k + 1] + 1]
            s = (seg - a) @ d / (d @ d)
            np.testing.assert_allclose(seg, a + s[:, None] * d, atol=1e-9)
        vel = np.diff(q, axis=0) / dts[:, None]
        acc = 2 * np.diff(vel, axis=0) / (dts[:-1] + dts[1:])[:, None]
        assert np.all(np.abs(vel) <= VMAX * 1.001)
        assert np.all(np.abs(acc) <= AMAX * 1.02)


def test_corner_timing_without_a_period_has_rows_straddling_corners():
    path = _paths(1, seed=2)[0]
    position, duration = stop_at_corners(path, VMAX, AMAX)
    times, q = sample(position, duration, 0.02, path[0], path[-1], 100_000)
    inner = path[1:-1]
    assert any(np.min(np.max(np.abs(q - w), axis=1)) > 1e-6 for w in inner)


def _max_x_by_pairs(cu, cx, d, x_cap):
    """The largest feasible x by every (lower line, upper line) pair: the definition, slowly."""
    lo = [(-cx[k] / cu[k], d[k] / cu[k]) for k in range(len(cu)) if cu[k] < 0]
    hi = [(-cx[k] / cu[k], d[k] / cu[k]) for k in range(len(cu)) if cu[k] > 0]
    if any(cu[k] == 0 and d[k] < 0 for k in range(len(cu))):
        return -1.0
    if lo and hi and max(b for _, b in lo) > min(b for _, b in hi) + 1e-12:
        return -1.0
    best = x_cap
    for k in range(len(cu)):
        if cu[k] == 0 and cx[k] > 0:
            best = min(best, d[k] / cx[k])
    for ak, bk in lo:
        for am, bm in hi:
            if ak - am > 0:
                best = min(best, (bm - bk) / (ak - am))
    return max(best, 0.0)


def test_the_largest_feasible_speed_of_a_step_matches_every_pair_of_bounds():
    from plansidecar.service.planning.topp import _max_x

    rng = np.random.default_rng(3)
    for _ in range(3000):
        n = int(rng.integers(2, 40))
        cu = rng.normal(size=n) * (rng.uniform(size=n) > 0.15)  # some rows bound x alone
        cx = rng.normal(size=n)
        d = rng.uniform(0.0, 5.0, n) * (1 - 2 * (rng.uniform(size=n) < 0.03))  # rarely infeasible at 0
        x_cap = float(rng.choice([np.inf, rng.uniform(0.1, 50.0)]))
        want = _max_x_by_pairs(cu, cx, d, x_cap)
        got = _max_x(cu, cx, d, n, x_cap)
        if want < 0:
            assert got < 0
        else:
            assert got == pytest.approx(want, rel=1e-9, abs=1e-12)
