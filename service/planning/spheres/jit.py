"""numba flags for the per-state code (forward kinematics and the sphere checks)."""

from __future__ import annotations

import numba as nb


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
