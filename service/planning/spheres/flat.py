"""Everything a kernel call needs, in eight arrays.

A numba call unboxes every argument: with ~35 arrays (robot, obstacles, tables) that cost
~18 us per call, more than checking a state. So the Python side packs all of them into one
float64, one int64 and one uint8 buffer plus a layout table, and the compiled entry points
rebuild the namedtuples from views built in place (:func:`_view_intrinsic`): a call with
nothing to check then costs ~0.6 us, 0.3 of it numba's unboxing of the arguments. There are
two such sets: the robot part (trees, distance tables, self pairs, the kernels' work buffers;
~2 MB, packed once per set of moving bodies and reused across scenes) and the scene part
(obstacles, allowed pairs, the per-call owner stamps).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numba as nb
import numpy as np
from numba.core import cgutils, types  # lowering internals, present since numba 0.49
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from .jit import HOT
from .kernels import (
    HIT_CERTAIN,
    UNTIL_CERTAIN,
    PackedRobot,
    check_run,
    check_states,
    fresh_stamps,
    scan_polyline,
)
from .obstacles import PackedObstacles
from .pair_tables import PackedTables

_F, _I, _U = 0, 1, 2


def pack(arrays: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(floats, ints, bytes, layout[k] = (buffer, offset, d0, d1, d2)) for the arrays in order."""
    parts: tuple[list[np.ndarray], ...] = ([], [], [])
    sizes = [0, 0, 0]
    rows = []
    for a in arrays:  # a scene's part is packed for every new scene: plain Python per array
        a = np.asarray(a)
        buf = _U if a.dtype == np.uint8 else _I if a.dtype.kind in "iu" else _F
        shape = a.shape + (1, 1, 1)
        rows.append((buf, sizes[buf], shape[0], shape[1], shape[2]))
        parts[buf].append(a.ravel())
        sizes[buf] += a.size
    layout = np.array(rows, np.int64).reshape(-1, 5)
    f = np.concatenate(parts[_F]).astype(np.float64, copy=False) if parts[_F] else np.zeros(0)
    i = np.concatenate(parts[_I]).astype(np.int64, copy=False) if parts[_I] else np.zeros(0, np.int64)
    u = np.concatenate(parts[_U]).astype(np.uint8, copy=False) if parts[_U] else np.zeros(0, np.uint8)
    return f, i, u, layout


def robot_arrays(r: PackedRobot) -> list[np.ndarray]:
    return list(r)


def obstacle_arrays(o: PackedObstacles) -> list[np.ndarray]:
    return list(o[:-1]) + [np.array([o.n_owners], np.int64)]


def table_arrays(t: PackedTables) -> list[np.ndarray]:
    return list(t)


def _view_intrinsic(ndim: int) -> Any:
    """``view(buf, offset, dims)``: ``buf[offset:]`` (1-D, C-contiguous) as a C-contiguous array
    of shape ``dims``, built in place. numba's own slicing and reshape (a C helper call per
    reshape) made rebuilding the ~45 views cost ~1.1 us of every kernel call, more than a
    state's check; this costs a few instructions each. No reference is taken: the views live
    inside one call, whose caller holds ``buf``. Offsets and shapes come from :func:`pack`,
    which lays them out within the buffers."""

    @intrinsic
    def view(typingctx: Any, buf: Any, offset: Any, dims: Any) -> Any:
        if not (isinstance(buf, types.Array) and buf.ndim == 1 and buf.layout == "C"):
            return None
        result = types.Array(buf.dtype, ndim, "C")

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            source, start, shape_tuple = args
            data = make_array(signature.args[0])(context, builder, source).data
            out = make_array(result)(context, builder)
            itemsize = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(buf.dtype)))
            shape = cgutils.unpack_tuple(builder, shape_tuple, ndim)
            strides = [itemsize]
            for d in reversed(shape[1:]):
                strides.insert(0, builder.mul(strides[0], d))
            populate_array(out, data=builder.gep(data, [start]), shape=cgutils.pack_array(builder, shape),
                           strides=cgutils.pack_array(builder, strides), itemsize=itemsize, meminfo=None)
            return out._getvalue()

        return result(buf, offset, dims), codegen

    return view


_view1, _view2, _view3 = _view_intrinsic(1), _view_intrinsic(2), _view_intrinsic(3)


@nb.njit(cache=True, inline="always")
def _v1(buf, layout, k):
    return _view1(buf, layout[k, 1], (layout[k, 2] * layout[k, 3] * layout[k, 4],))


@nb.njit(cache=True, inline="always")
def _v2(buf, layout, k):
    return _view2(buf, layout[k, 1], (layout[k, 2], layout[k, 3]))


@nb.njit(cache=True, inline="always")
def _v3(buf, layout, k):
    return _view3(buf, layout[k, 1], (layout[k, 2], layout[k, 3], layout[k, 4]))


@nb.njit(inline="always", **HOT)
def unpack(f, i, u, layout, sf, si, su, slayout):
    """(robot, obstacles, tables, mask, active, pairs, scratch, owner_stamp) views from the
    robot part (robot arrays, tables, self pairs, work buffers: see :func:`robot_part_arrays`)
    and the scene part (obstacles, mask, active, owner stamps). Inlined, so views cost no
    reference counting in the entry points below (they allocate nothing)."""
    rb = PackedRobot(_v1(i, layout, 0), _v1(i, layout, 1), _v2(f, layout, 2), _v3(f, layout, 3),
                     _v1(i, layout, 4), _v1(i, layout, 5), _v3(f, layout, 6), _v1(i, layout, 7),
                     _v2(f, layout, 8), _v1(f, layout, 9), _v1(i, layout, 10), _v1(i, layout, 11),
                     _v2(f, layout, 12), _v1(f, layout, 13), _v2(i, layout, 14), _v1(i, layout, 15),
                     _v1(u, layout, 16), _v2(f, layout, 17), _v1(i, layout, 18), _v1(i, layout, 19),
                     _v2(f, layout, 20), _v1(i, layout, 21), _v1(i, layout, 22), _v2(f, layout, 23),
                     _v1(i, layout, 24))
    k = 25
    tb = PackedTables(_v1(i, layout, k), _v2(i, layout, k + 1), _v2(f, layout, k + 2), _v1(f, layout, k + 3),
                      _v2(i, layout, k + 4), _v1(u, layout, k + 5))
    pairs = _v2(i, layout, k + 6)
    k += 7
    scratch = (_v3(f, layout, k), _v2(f, layout, k + 1), _v3(f, layout, k + 2), _v2(f, layout, k + 3),
               _v2(i, layout, k + 4), _v2(f, layout, k + 5), _v2(f, layout, k + 6), _v1(i, layout, k + 7),
               _v1(u, layout, k + 8), _v1(i, layout, k + 9), _v1(i, layout, k + 10), _v1(i, layout, k + 11))
    ob = PackedObstacles(_v1(si, slayout, 0), _v2(sf, slayout, 1), _v3(sf, slayout, 2), _v2(sf, slayout, 3),
                         _v1(si, slayout, 4), _v2(sf, slayout, 5), _v1(si, slayout, 6), _v1(si, slayout, 7),
                         _v2(sf, slayout, 8), _v1(sf, slayout, 9), _v1(su, slayout, 10), _v1(si, slayout, 11)[0])
    mask = _v2(su, slayout, 12)
    active = _v1(su, slayout, 13)
    owner_stamp = _v1(si, slayout, 14)
    return rb, ob, tb, mask, active, pairs, scratch, owner_stamp


def robot_part_arrays(r: PackedRobot, t: PackedTables, pairs: np.ndarray,
                      scratch: list[np.ndarray]) -> list[np.ndarray]:
    """What stays the same across scenes with the same moving bodies and self pairs;
    ``scratch``: :func:`.kernels.scratch_arrays` for this robot."""
    return robot_arrays(r) + table_arrays(t) + [pairs] + scratch


def scene_part_arrays(o: PackedObstacles, mask: np.ndarray, active: np.ndarray) -> list[np.ndarray]:
    """Obstacles, allowed pairs, and the owner stamps the kernels reset at every call."""
    return obstacle_arrays(o) + [mask, active, np.full(max(o.n_owners, 1), -1, np.int64)]


@nb.njit(cache=True)
def check_states_flat(f, i, u, layout, sf, si, su, slayout, dofs, rows, stop_at_first_state, hits):
    rb, ob, tb, mask, active, pairs, scratch, owner_stamp = unpack(f, i, u, layout, sf, si, su, slayout)
    return check_states(rb, ob, mask, active, pairs, tb, dofs, rows, stop_at_first_state, hits, scratch,
                        owner_stamp)


@nb.njit(**HOT)
def scan_polyline_flat(f, i, u, layout, sf, si, su, slayout, waypoints, max_step, include_first, start,
                       max_hit_states, rows, hit_q, hits, hit_position, hit_row_state):
    rb, ob, tb, mask, active, pairs, scratch, owner_stamp = unpack(f, i, u, layout, sf, si, su, slayout)
    return scan_polyline(rb, ob, mask, active, pairs, tb, waypoints, max_step, include_first, start,
                         max_hit_states, rows, hit_q, hits, hit_position, hit_row_state, scratch, owner_stamp)


@nb.njit(**HOT)
def state_hits_flat(f, i, u, layout, sf, si, su, slayout, dof, hits, flag, row_state):
    """Hit rows of one state into ``hits`` (all of them, unless one proves contact); returns
    their count: 0 when the state is certainly free, -1 when it certainly collides (a
    HIT_CERTAIN row, the last one written). ``flag`` (uint8[1]) and ``row_state``
    (int64[len(hits)]) are the caller's scratch buffers."""
    rb, ob, tb, mask, active, pairs, scratch, owner_stamp = unpack(f, i, u, layout, sf, si, su, slayout)
    jr, jp, rot, pos, stacks, stacks_c = scratch[:6]
    fresh_stamps(owner_stamp)
    flag[0] = 0
    n = check_run(rb, ob, mask, active, pairs, tb, dof.reshape((1, dof.shape[0])), UNTIL_CERTAIN, False, hits, 0,
                  flag, row_state, jr, jp, rot, pos, stacks, stacks_c, owner_stamp, 0)
    if 0 < n <= hits.shape[0] and hits[n - 1, 0] == HIT_CERTAIN:
        return -1
    return min(n, hits.shape[0])
