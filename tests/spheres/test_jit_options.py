"""The kernels' numba flags: without reference counting where numba allows it, and the same
answers with the plain flags a numba without that private option gets."""

from __future__ import annotations

import numba as nb
import numpy as np

from plansidecar.service.planning.spheres import jit


def test_a_numba_without_the_private_option_gets_the_plain_cached_flags(monkeypatch) -> None:
    real = nb.njit

    def older_njit(*args, **options):
        if "_nrt" in options:
            raise TypeError("njit() got an unexpected keyword argument '_nrt'")
        return real(*args, **options)

    monkeypatch.setattr(jit.nb, "njit", older_njit)
    assert jit._hot_options() == {"cache": True}


def test_the_hot_flags_are_the_cached_ones_plus_at_most_no_refcounting() -> None:
    assert jit.HOT["cache"] is True and set(jit.HOT) <= {"cache", "_nrt"}


def _min_gap(centers: np.ndarray, radii: np.ndarray, point: np.ndarray) -> float:
    """Allocation-free, as the hot code is (it cannot allocate without reference counting)."""
    best = np.inf
    for i in range(centers.shape[0]):
        squared = 0.0
        for k in range(3):
            squared += (centers[i, k] - point[k]) ** 2
        best = min(best, np.sqrt(squared) - radii[i])
    return best


def test_both_flag_sets_give_the_same_answers() -> None:
    rng = np.random.default_rng(3)
    centers, radii = rng.normal(size=(50, 3)), rng.uniform(0.01, 0.2, 50)
    hot = nb.njit(**{k: v for k, v in jit.HOT.items() if k != "cache"})(_min_gap)
    plain = nb.njit(_min_gap)
    for point in rng.normal(size=(20, 3)):
        assert hot(centers, radii, point) == plain(centers, radii, point) == _min_gap(centers, radii, point)


def _weighted_sum(values: np.ndarray, weight: float, rows: np.ndarray) -> float:
    total = 0.0
    for i in range(rows.shape[0]):
        total += weight * values[rows[i]]
    return total


def test_an_entry_point_answers_as_its_dispatcher_and_is_found_again_by_argument_types() -> None:
    kernel = nb.njit(cache=False)(_weighted_sum)
    values, rows = np.arange(5.0), np.array([4, 1, 1], np.int64)
    direct = jit.entry_point(kernel, (values, 2.0, rows))
    assert direct(values, 2.0, rows) == kernel(values, 2.0, rows) == 12.0
    assert direct(values * 2, 0.5, rows[:1].copy()) == 4.0  # same types, other buffers
    assert jit.entry_point(kernel, (np.zeros(2), 1.0, np.zeros(1, np.int64))) is direct
    as_int32 = jit.entry_point(kernel, (values, 2.0, rows.astype(np.int32)))
    assert as_int32 is not direct and as_int32(values, 2.0, rows.astype(np.int32)) == 12.0
    assert jit.entry_point(_weighted_sum, (values, 2.0, rows)) is _weighted_sum  # not numba's: as it is
