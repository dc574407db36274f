"""The kernels' packed buffers give back every array exactly: shape, dtype and values."""

from __future__ import annotations

import numba as nb
import numpy as np

from plansidecar.service.planning.spheres import flat


@nb.njit
def _copy1(buf, layout, k, out):
    v = flat._v1(buf, layout, k)
    for a in range(v.shape[0]):
        out[a] = v[a]
    return v.shape[0]


@nb.njit
def _copy2(buf, layout, k, out):
    v = flat._v2(buf, layout, k)
    for a in range(v.shape[0]):
        for b in range(v.shape[1]):
            out[a, b] = v[a, b]
    return v.shape


@nb.njit
def _copy3(buf, layout, k, out):
    v = flat._v3(buf, layout, k)
    for a in range(v.shape[0]):
        for b in range(v.shape[1]):
            for c in range(v.shape[2]):
                out[a, b, c] = v[a, b, c]
    return v.shape


def test_every_packed_array_comes_back_as_it_went_in() -> None:
    rng = np.random.default_rng(3)
    arrays = [
        rng.normal(size=(5, 3)), rng.integers(-9, 9, size=7), rng.integers(0, 255, size=(4, 3), dtype=np.uint8),
        rng.normal(size=(3, 4, 4)), rng.normal(size=1), rng.integers(0, 9, size=(2, 6)), np.zeros((0, 3)),
        rng.integers(0, 2, size=11, dtype=np.uint8), rng.normal(size=(6, 3, 3)), rng.integers(-5, 5, size=(2, 2, 2)),
        rng.normal(size=13),
    ]
    f, i, u, layout = flat.pack(arrays)
    for k, a in enumerate(arrays):
        buf = u if a.dtype == np.uint8 else i if a.dtype.kind in "iu" else f  # as pack() sorts them
        out = np.full(a.shape, 99, a.dtype)
        copy = {1: _copy1, 2: _copy2, 3: _copy3}[a.ndim]
        shape = copy(buf, layout, k, out)
        assert tuple(np.atleast_1d(shape)) == a.shape
        np.testing.assert_array_equal(out, a)
