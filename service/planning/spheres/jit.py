"""numba flags for the per-state code (forward kinematics and the sphere checks), and direct
calls of its compiled entry points."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np


def _hot_options() -> dict[str, bool]:
    """Without NRT reference counting, if this numba allows it.

    With NRT every array the state check touches is increfed and decrefed (atomically) at each
    inlined call: measured on MBM Panda states, 2.1 us per state with it, 1.1 us without. That
    code never allocates, so it needs no NRT; its callers allocate the scratch arrays."""
    try:
        nb.njit(_nrt=False)(lambda: 0)()
    except Exception:  # a numba without this private option: the same answers, slower
        return {"cache": True}
    return {"cache": True, "_nrt": False}


HOT = _hot_options()
"""``@nb.njit(**HOT)``: cached, and free of reference counting where numba allows."""


def entry_point(dispatcher: Any, args: tuple) -> Callable[..., Any]:
    """The compiled function of ``dispatcher`` for the types of ``args``, called without numba's
    type dispatch: ~0.4 us less per call with the kernels' ~18 arguments, on ~100 calls per plan.

    Only for call sites that pass the same buffers (or arguments of exactly the same types,
    dimensions and layouts) every time: the entry point checks an array's item size, not its
    shape or layout. Compiles or loads from the cache without running the function; looked up
    by a cheap key after the first time (``numba.typeof`` costs ~20 us per argument).
    """
    if not hasattr(dispatcher, "overloads"):
        return dispatcher  # not compiled by numba (a profiler's or a test's wrapper): called as it is
    key = (dispatcher, *map(_type_key, args))
    found = _entry_points.get(key)
    if found is None:
        signature = tuple(nb.typeof(a) for a in args)
        dispatcher.compile(signature)
        found = _entry_points[key] = dispatcher.overloads[signature].entry_point
    return found


_entry_points: dict[tuple, Callable[..., Any]] = {}


try:  # the dispatcher's own C-level key of an argument's numba type (0.2 us)
    from numba._dispatcher import compute_fingerprint as _type_key
except ImportError:  # a numba without it: what that type depends on, in Python (0.4 us)
    def _type_key(a: Any) -> Any:
        if type(a) is np.ndarray:
            return (a.dtype.num, a.ndim, a.flags.num)
        return type(a)
