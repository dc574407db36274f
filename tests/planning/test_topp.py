"""The compiled TOPP-RA (service/planning/topp.py) against the toppra package and the limits."""

from __future__ import annotations

import numpy as np
import pytest

from plansidecar.service.planning.timing import (
    TimingError,
    sample,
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
