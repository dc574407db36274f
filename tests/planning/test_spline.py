"""The compiled not-a-knot spline is scipy's CubicSpline, to rounding."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from plansidecar.service.planning.spline import evaluate, fit


def test_values_and_derivatives_match_scipy_on_random_paths() -> None:
    rng = np.random.default_rng(0)
    for n in [3, 4, 5, 8, 17, 40] * 10:
        x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 1.0, n - 1))])
        x /= x[-1]
        y = rng.normal(size=(n, 7))
        reference = CubicSpline(x, y, bc_type="not-a-knot")
        c = fit(x, y)
        t = np.concatenate([np.linspace(-0.05, 1.05, 201), x])  # beyond the ends, and at every knot
        for derivative in (0, 1, 2):
            expected = reference(t, derivative)
            assert np.max(np.abs(evaluate(x, c, t, derivative) - expected)) <= 1e-12 * (1 + np.max(np.abs(expected)))


def test_it_passes_through_the_waypoints_and_pivots_on_uneven_knots() -> None:
    # a tiny first interval next to a long one: the not-a-knot row is far from diagonally dominant
    x = np.array([0.0, 1e-6, 0.5, 0.7, 1.0])
    y = np.array([[0.0], [1e-6], [0.3], [-0.2], [1.0]])
    c = fit(x, y)
    assert np.allclose(evaluate(x, c, x, 0), y, atol=1e-12)
    assert np.allclose(evaluate(x, c, x, 2), CubicSpline(x, y, bc_type="not-a-knot")(x, 2), rtol=1e-9, atol=1e-6)
