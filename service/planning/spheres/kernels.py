"""The compiled checks: one state, a batch of states, and polylines in bisection order.

All functions are compiled with numba (cached); the Python side calls them once per batch or
per edge (a call through an entry point costs ~0.6 us, one MBM Panda state ~0.3-1 us). Hits are rows
``(kind, a, b)``:

- HIT_OBSTACLE  (0, body, obstacle): a fine sphere of ``body`` meets obstacle ``obstacle``.
- HIT_SELF      (1, body_a, body_b): fine spheres of the two bodies meet.
- HIT_INSIDE    (2, body, obstacle): the obstacle's centre lies in a cell of the body's
  containment grid (the obstacle may sit inside the body, untouched by its surface).
- HIT_SELF_INSIDE (3, body_a, body_b): a point of one body lies in the other's grid.
- HIT_CERTAIN   (4, body, obstacle): not a "maybe": a vertex of the body's convex hull lies
  inside the obstacle, or GJK finds the hull within 1e-5 m of it, and the obstacle is exactly
  the world object's solid (no exact check needed).

A body with a convex hull (``hull_count`` > 0: the link hulls checked against the world, boxes)
gets one more test where its spheres meet a box or cylinder: a separating plane more than
``HULL_MARGIN_M`` from both solids proves the pair apart (no row), a hull vertex inside the
solid proves contact (HIT_CERTAIN). The planes tried are the solid's axes and the hull's faces,
then the directions GJK finds (two edges are often the closest features). Near-misses were
most sphere hits on MBM Panda problems, each costing a return to Python and a coal call
(~11-15 us); GJK decides 99 % of those that reach it.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from .jit import HOT as _HOT
from .kinematics import body_world_poses, joint_world_poses
from .obstacles import BOX, CAPSULE, CONE, CYLINDER, SPHERE

HIT_OBSTACLE, HIT_SELF, HIT_INSIDE, HIT_SELF_INSIDE, HIT_CERTAIN = 0, 1, 2, 3, 4

ALL_ROWS, FIRST_ROW, UNTIL_CERTAIN = 0, 1, 2
"""Which hit rows a state check records (its ``rows`` argument): all of them (the property
tests, diagnostics), its first (a yes/no), or all unless one proves contact. The planner uses
the last: a HIT_CERTAIN row decides the state, and 78 % of the states OMPL asks about on the
MBM problems hold one, 89 % of them as their first row."""

HULL_MARGIN_M = 1e-4
"""A separating plane proves a hull and a solid apart only with this much room on its sides
(the sphere trees' margin; far above rounding, and above the exact check's 5e-5 m)."""
_INSIDE_M = 1e-5
"""A hull vertex proves contact only this deep inside the solid (well past GJK's 1e-6 m)."""
_TOUCH_M = 1e-5
"""GJK proves contact when it finds a hull point and a solid point this close (the exact check
counts anything closer than 5e-5 m as contact)."""
_GJK_ITERATIONS = 24
"""Support points GJK may add before it leaves a hull-solid pair undecided (to the exact check):
6 at the median, 10 at p99, on the MBM Panda's near misses."""
GJK_ROWS = 12
"""Rows of the (n, 3) work buffer :func:`_gjk_verdict` uses (see :func:`scratch_arrays`)."""
_STACK = 512
_CHUNK = 64
"""States a polyline scan hands to :func:`check_run` at a time (the scan stops at a hit)."""
_ORDER_MAX = 2048
"""Segments of up to this many steps are scanned in bisection order, from the scratch buffers;
a longer one (none within joint limits at 0.01 rad) ends first, then goes in sequence."""


class PackedRobot(NamedTuple):
    """The joint tree's arrays, then :class:`~.robot.RobotSpheres`' (same names and meanings)."""

    parent: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    placement: np.ndarray
    dof_index: np.ndarray
    body_joint: np.ndarray
    body_placement: np.ndarray
    body_root: np.ndarray
    node_center: np.ndarray
    node_radius: np.ndarray
    node_first_child: np.ndarray
    node_n_children: np.ndarray
    grid_origin: np.ndarray
    grid_cell_m: np.ndarray
    grid_dims: np.ndarray
    grid_offset: np.ndarray
    grid_cells: np.ndarray
    body_point: np.ndarray
    hull_first: np.ndarray
    hull_count: np.ndarray
    hull_vertex: np.ndarray
    face_first: np.ndarray
    face_count: np.ndarray
    face_plane: np.ndarray
    body_source: np.ndarray
    """int64[B]: :func:`~.kinematics.body_pose_sources` of the bodies."""


@nb.njit(inline="always", **_HOT)
def _world(rot, pos, b, c, out):
    for a in range(3):
        out[a] = pos[b, a] + rot[b, a, 0] * c[0] + rot[b, a, 1] * c[1] + rot[b, a, 2] * c[2]


@nb.njit(**_HOT)
def _segment_dist2(px, pz, ax, az, bx, bz):
    dx, dz = bx - ax, bz - az
    t = ((px - ax) * dx + (pz - az) * dz) / (dx * dx + dz * dz)
    t = min(max(t, 0.0), 1.0)
    ex, ez = px - (ax + t * dx), pz - (az + t * dz)
    return ex * ex + ez * ez


@nb.njit(inline="always", **_HOT)
def primitive_hit(kind, dims, rot, pos, k, p, r):
    """Whether the ball (p, r) meets solid primitive k (exact distance point -> solid)."""
    wx, wy, wz = p[0] - pos[k, 0], p[1] - pos[k, 1], p[2] - pos[k, 2]
    if kind[k] == SPHERE:
        rr = dims[k, 0] + r
        return wx * wx + wy * wy + wz * wz <= rr * rr
    # primitive frame: R^T (p - t)
    x = rot[k, 0, 0] * wx + rot[k, 1, 0] * wy + rot[k, 2, 0] * wz
    y = rot[k, 0, 1] * wx + rot[k, 1, 1] * wy + rot[k, 2, 1] * wz
    z = rot[k, 0, 2] * wx + rot[k, 1, 2] * wy + rot[k, 2, 2] * wz
    r2 = r * r
    if kind[k] == BOX:
        dx = max(abs(x) - dims[k, 0], 0.0)
        dy = max(abs(y) - dims[k, 1], 0.0)
        dz = max(abs(z) - dims[k, 2], 0.0)
        return dx * dx + dy * dy + dz * dz <= r2
    h, rad = dims[k, 0], dims[k, 1]
    if kind[k] == CYLINDER:
        dr = max(np.sqrt(x * x + y * y) - rad, 0.0)
        dz = max(abs(z) - h, 0.0)
        return dr * dr + dz * dz <= r2
    if kind[k] == CAPSULE:
        dz = max(abs(z) - h, 0.0)
        rr = rad + r
        return x * x + y * y + dz * dz <= rr * rr
    if kind[k] == CONE:
        rho = np.sqrt(x * x + y * y)
        if z >= -h and z <= h and rho * 2.0 * h <= rad * (h - z):
            return True
        d2 = min(_segment_dist2(rho, z, 0.0, -h, rad, -h), _segment_dist2(rho, z, rad, -h, 0.0, h))
        return d2 <= r2
    return True  # unknown kind: never claim "clear"


@nb.njit(inline="always", **_HOT)
def _in_grid(rb, b, rot, pos, p):
    """Whether world point p falls in a marked cell of body b's containment grid."""
    wx, wy, wz = p[0] - pos[b, 0], p[1] - pos[b, 1], p[2] - pos[b, 2]
    lx = rot[b, 0, 0] * wx + rot[b, 1, 0] * wy + rot[b, 2, 0] * wz
    ly = rot[b, 0, 1] * wx + rot[b, 1, 1] * wy + rot[b, 2, 1] * wz
    lz = rot[b, 0, 2] * wx + rot[b, 1, 2] * wy + rot[b, 2, 2] * wz
    h = rb.grid_cell_m[b]
    ix = int(np.floor((lx - rb.grid_origin[b, 0]) / h))
    iy = int(np.floor((ly - rb.grid_origin[b, 1]) / h))
    iz = int(np.floor((lz - rb.grid_origin[b, 2]) / h))
    nx, ny, nz = rb.grid_dims[b, 0], rb.grid_dims[b, 1], rb.grid_dims[b, 2]
    if ix < 0 or iy < 0 or iz < 0 or ix >= nx or iy >= ny or iz >= nz:
        return False
    return rb.grid_cells[rb.grid_offset[b] + (ix * ny + iy) * nz + iz] != 0


@nb.njit(inline="always", **_HOT)
def _tree_hits_primitive(rb, ob, b, rot, pos, k, stack, c):
    """Whether some fine sphere of body b meets primitive k (descending from the root)."""
    top = 0
    stack[0] = rb.body_root[b]
    while top >= 0:
        node = stack[top]
        top -= 1
        _world(rot, pos, b, rb.node_center[node], c)
        if primitive_hit(ob.kind, ob.dims, ob.rot, ob.pos, k, c, rb.node_radius[node]):
            n = rb.node_n_children[node]
            if n == 0:
                return True
            if top + n >= stack.shape[0]:
                return True  # out of stack: say "maybe" rather than guess
            f = rb.node_first_child[node]
            for j in range(n):
                top += 1
                stack[top] = f + j
    return False


@nb.njit(inline="always", **_HOT)
def _trees_meet(rb, a, b, rot, pos, stack_a, stack_b, ca, cb):
    """2 if some fine sphere of body a meets one of body b, 1 if only coarser spheres meet
    (the roots overlap), 0 if the roots are apart."""
    roots_meet = 0
    top = 0
    stack_a[0] = rb.body_root[a]
    stack_b[0] = rb.body_root[b]
    while top >= 0:
        na, nb_ = stack_a[top], stack_b[top]
        top -= 1
        _world(rot, pos, a, rb.node_center[na], ca)
        _world(rot, pos, b, rb.node_center[nb_], cb)
        rad_a, rad_b = rb.node_radius[na], rb.node_radius[nb_]
        dx, dy, dz = ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2]
        if dx * dx + dy * dy + dz * dz > (rad_a + rad_b) * (rad_a + rad_b):
            continue
        roots_meet = 1
        ka, kb = rb.node_n_children[na], rb.node_n_children[nb_]
        if ka == 0 and kb == 0:
            return 2
        # split the bigger sphere (or the only one that has children)
        if kb == 0 or (ka > 0 and rad_a >= rad_b):
            if top + ka >= stack_a.shape[0]:
                return 2
            f = rb.node_first_child[na]
            for j in range(ka):
                top += 1
                stack_a[top] = f + j
                stack_b[top] = nb_
        else:
            if top + kb >= stack_a.shape[0]:
                return 2
            f = rb.node_first_child[nb_]
            for j in range(kb):
                top += 1
                stack_a[top] = na
                stack_b[top] = f + j
    return roots_meet


@nb.njit(inline="always", **_HOT)
def _table_proves_apart(tb, p, dof):
    """Whether pair p's distance table entry at the nearest grid node is positive."""
    idx = 0
    for k in range(2):
        d = tb.dof[p, k]
        i = 0
        if d >= 0:
            i = int(np.floor((dof[d] - tb.lower[p, k]) / tb.step[p] + 0.5))
            if i < 0 or i >= tb.size[p, k]:
                return False  # outside the tabulated range (beyond the joint limits)
        idx = idx * tb.size[p, k] + i
    return tb.values[tb.offset[p] + idx] != 0


@nb.njit(inline="always", **_HOT)
def _primitive_extent(kind, h, r, n0, n1, n2):
    """max of n.x over a centred box (half sizes h) or cylinder (half height h[0], radius r, along z)."""
    if kind == BOX:
        return abs(n0) * h[0] + abs(n1) * h[1] + abs(n2) * h[2]
    return abs(n2) * h[0] + r * np.sqrt(n0 * n0 + n1 * n1)


@nb.njit(inline="always", **_HOT)
def _support(rb, b, work, cylinder, h0, h1, hz, r, w0, w1, w2):
    """The point of (hull - solid) farthest along w, in the solid's frame: the hull vertex
    farthest along w (``work[0:3]`` = M, ``work[3]`` = d: a vertex v sits at M v + d) minus
    the solid's point farthest along -w (a box of half sizes (h0, h1, hz) or a cylinder of
    radius r and half height hz along z, centred)."""
    u0 = work[0, 0] * w0 + work[1, 0] * w1 + work[2, 0] * w2
    u1 = work[0, 1] * w0 + work[1, 1] * w1 + work[2, 1] * w2
    u2 = work[0, 2] * w0 + work[1, 2] * w1 + work[2, 2] * w2
    first = rb.hull_first[b]
    best, at = -np.inf, first
    for v in range(first, first + rb.hull_count[b]):
        t = u0 * rb.hull_vertex[v, 0] + u1 * rb.hull_vertex[v, 1] + u2 * rb.hull_vertex[v, 2]
        if t > best:
            best, at = t, v
    x, y, z = rb.hull_vertex[at, 0], rb.hull_vertex[at, 1], rb.hull_vertex[at, 2]
    a0 = work[0, 0] * x + work[0, 1] * y + work[0, 2] * z + work[3, 0]
    a1 = work[1, 0] * x + work[1, 1] * y + work[1, 2] * z + work[3, 1]
    a2 = work[2, 0] * x + work[2, 1] * y + work[2, 2] * z + work[3, 2]
    if cylinder:
        nxy = np.sqrt(w0 * w0 + w1 * w1)
        b0 = -r * w0 / nxy if nxy > 0.0 else 0.0
        b1 = -r * w1 / nxy if nxy > 0.0 else 0.0
    else:
        b0 = -h0 if w0 > 0.0 else h0
        b1 = -h1 if w1 > 0.0 else h1
    b2 = -hz if w2 > 0.0 else hz
    return a0 - b0, a1 - b1, a2 - b2


@nb.njit(inline="always", **_HOT)
def _nearest_on_simplex(work, n):
    """The point nearest the origin in the hull of the n simplex points ``work[4:4 + n]``
    (the newest last, so only faces holding it are tried: GJK's invariant); keeps just that
    face's points (in order) and returns (x0, x1, x2, their count). The point is a convex
    combination of the simplex points (weights >= 0, summing to 1): a point of the Minkowski
    difference. Faces too flat to solve are skipped (a lone point always qualifies)."""
    best = np.inf
    best_mask = 1 << (n - 1)
    x0 = x1 = x2 = 0.0
    for mask in range(1, 1 << n):
        if not mask & (1 << (n - 1)):
            continue
        k = 0  # the face's points to rows 8.., then rows 9.. become its edges from row 8
        for j in range(n):
            if mask & (1 << j):
                for a in range(3):
                    work[8 + k, a] = work[4 + j, a]
                k += 1
        q0, q1, q2 = work[8, 0], work[8, 1], work[8, 2]
        if k == 1:
            y0, y1, y2 = q0, q1, q2
        else:
            e = work[9:12]
            for j in range(k - 1):
                for a in range(3):
                    e[j, a] -= work[8, a]
            g00 = e[0, 0] * e[0, 0] + e[0, 1] * e[0, 1] + e[0, 2] * e[0, 2]
            c0 = -(e[0, 0] * q0 + e[0, 1] * q1 + e[0, 2] * q2)
            if k == 2:
                if not g00 > 1e-24:
                    continue
                m0, m1, m2 = c0 / g00, 0.0, 0.0
            else:
                g01 = e[0, 0] * e[1, 0] + e[0, 1] * e[1, 1] + e[0, 2] * e[1, 2]
                g11 = e[1, 0] * e[1, 0] + e[1, 1] * e[1, 1] + e[1, 2] * e[1, 2]
                c1 = -(e[1, 0] * q0 + e[1, 1] * q1 + e[1, 2] * q2)
                if k == 3:
                    det = g00 * g11 - g01 * g01
                    if not det > 1e-12 * g00 * g11:
                        continue
                    m0, m1, m2 = (c0 * g11 - c1 * g01) / det, (g00 * c1 - g01 * c0) / det, 0.0
                else:
                    g02 = e[0, 0] * e[2, 0] + e[0, 1] * e[2, 1] + e[0, 2] * e[2, 2]
                    g12 = e[1, 0] * e[2, 0] + e[1, 1] * e[2, 1] + e[1, 2] * e[2, 2]
                    g22 = e[2, 0] * e[2, 0] + e[2, 1] * e[2, 1] + e[2, 2] * e[2, 2]
                    c2 = -(e[2, 0] * q0 + e[2, 1] * q1 + e[2, 2] * q2)
                    k00, k01, k02 = g11 * g22 - g12 * g12, g02 * g12 - g01 * g22, g01 * g12 - g02 * g11
                    det = g00 * k00 + g01 * k01 + g02 * k02
                    if not det > 1e-12 * g00 * g11 * g22:
                        continue
                    k11, k12, k22 = g00 * g22 - g02 * g02, g01 * g02 - g00 * g12, g00 * g11 - g01 * g01
                    m0 = (k00 * c0 + k01 * c1 + k02 * c2) / det
                    m1 = (k01 * c0 + k11 * c1 + k12 * c2) / det
                    m2 = (k02 * c0 + k12 * c1 + k22 * c2) / det
            if m0 < 0.0 or m1 < 0.0 or m2 < 0.0 or m0 + m1 + m2 > 1.0:
                continue  # the nearest point of this face's plane lies outside the face
            y0 = q0 + m0 * e[0, 0]
            y1 = q1 + m0 * e[0, 1]
            y2 = q2 + m0 * e[0, 2]
            if k >= 3:
                y0 += m1 * e[1, 0]
                y1 += m1 * e[1, 1]
                y2 += m1 * e[1, 2]
            if k == 4:
                y0 += m2 * e[2, 0]
                y1 += m2 * e[2, 1]
                y2 += m2 * e[2, 2]
        d = y0 * y0 + y1 * y1 + y2 * y2
        if d < best:
            best, best_mask, x0, x1, x2 = d, mask, y0, y1, y2
    k = 0
    for j in range(n):
        if best_mask & (1 << j):
            for a in range(3):
                work[4 + k, a] = work[4 + j, a]
            k += 1
    return x0, x1, x2, k


@nb.njit(inline="always", **_HOT)
def _gjk_verdict(rb, b, work, cylinder, h0, h1, hz, r, exact):
    """GJK on a link hull and a box or cylinder (``work[0:4]`` holds the hull's placement in
    the solid's frame, see :func:`_support`): 0 when it finds a direction along which the two
    lie more than HULL_MARGIN_M apart, 2 when it finds a hull point within _TOUCH_M of the
    solid and the solid is exactly its world object (``exact``), else 1 (undecided).

    Neither verdict rests on GJK converging: "apart" is the support functions' own bound
    (every point of hull - solid lies at least that far along the direction, computed from
    the hull's vertices and the solid's exact shape), and "touching" is a convex combination
    of such points. GJK only finds the direction or the point fast."""
    w0, w1, w2 = work[3, 0], work[3, 1], work[3, 2]  # solid centre -> hull origin
    if w0 == 0.0 and w1 == 0.0 and w2 == 0.0:
        w0 = 1.0
    p = _support(rb, b, work, cylinder, h0, h1, hz, r, -w0, -w1, -w2)
    work[4, 0], work[4, 1], work[4, 2] = p[0], p[1], p[2]
    n = 1
    for _ in range(_GJK_ITERATIONS):
        x0, x1, x2, n = _nearest_on_simplex(work, n)
        norm2 = x0 * x0 + x1 * x1 + x2 * x2
        if norm2 <= _TOUCH_M * _TOUCH_M:
            return 2 if exact else 1
        p = _support(rb, b, work, cylinder, h0, h1, hz, r, -x0, -x1, -x2)
        norm = np.sqrt(norm2)
        gap = (x0 * p[0] + x1 * p[1] + x2 * p[2]) / norm  # every point of hull - solid lies this far along x
        if gap > HULL_MARGIN_M:
            return 0
        if norm - gap <= 1e-12 or n == 4:
            return 1  # no progress left (or a full simplex that rounding kept from shrinking)
        work[4 + n, 0], work[4 + n, 1], work[4 + n, 2] = p[0], p[1], p[2]
        n += 1
    return 1


@nb.njit(inline="always", **_HOT)
def _hull_vs_primitive(rb, ob, b, rot, pos, k, work):
    """0 when a plane separates body b's hull from box or cylinder k by HULL_MARGIN_M (tried:
    the primitive's axes, the hull's face normals, then GJK's directions); 2 when a hull vertex
    is inside k, or GJK finds the two touching, and k is exactly its world object's shape;
    1 otherwise (undecided: the exact check decides). ``work``: GJK_ROWS x 3 scratch."""
    kind = ob.kind[k]
    if kind != BOX and kind != CYLINDER:
        return 1
    # hull (body) frame -> primitive frame: x_k = M x_b + d with M = Rk^T Rb, d = Rk^T (tb - tk)
    # (scalars, not arrays: this code runs without NRT and must not allocate)
    rk, rbo = ob.rot[k], rot[b]
    e0, e1, e2 = pos[b, 0] - ob.pos[k, 0], pos[b, 1] - ob.pos[k, 1], pos[b, 2] - ob.pos[k, 2]
    d0 = rk[0, 0] * e0 + rk[1, 0] * e1 + rk[2, 0] * e2
    d1 = rk[0, 1] * e0 + rk[1, 1] * e1 + rk[2, 1] * e2
    d2 = rk[0, 2] * e0 + rk[1, 2] * e1 + rk[2, 2] * e2
    m00 = rk[0, 0] * rbo[0, 0] + rk[1, 0] * rbo[1, 0] + rk[2, 0] * rbo[2, 0]
    m01 = rk[0, 0] * rbo[0, 1] + rk[1, 0] * rbo[1, 1] + rk[2, 0] * rbo[2, 1]
    m02 = rk[0, 0] * rbo[0, 2] + rk[1, 0] * rbo[1, 2] + rk[2, 0] * rbo[2, 2]
    m10 = rk[0, 1] * rbo[0, 0] + rk[1, 1] * rbo[1, 0] + rk[2, 1] * rbo[2, 0]
    m11 = rk[0, 1] * rbo[0, 1] + rk[1, 1] * rbo[1, 1] + rk[2, 1] * rbo[2, 1]
    m12 = rk[0, 1] * rbo[0, 2] + rk[1, 1] * rbo[1, 2] + rk[2, 1] * rbo[2, 2]
    m20 = rk[0, 2] * rbo[0, 0] + rk[1, 2] * rbo[1, 0] + rk[2, 2] * rbo[2, 0]
    m21 = rk[0, 2] * rbo[0, 1] + rk[1, 2] * rbo[1, 1] + rk[2, 2] * rbo[2, 1]
    m22 = rk[0, 2] * rbo[0, 2] + rk[1, 2] * rbo[1, 2] + rk[2, 2] * rbo[2, 2]
    h = ob.dims[k]
    if kind == CYLINDER:
        hz, r = h[0], h[1]
    else:
        hz, r = h[2], 0.0
    lo0 = lo1 = lo2 = np.inf
    hi0 = hi1 = hi2 = -np.inf
    inside = False
    rin = r - _INSIDE_M
    for v in range(rb.hull_first[b], rb.hull_first[b] + rb.hull_count[b]):
        x, y, z = rb.hull_vertex[v, 0], rb.hull_vertex[v, 1], rb.hull_vertex[v, 2]
        p0 = m00 * x + m01 * y + m02 * z + d0
        p1 = m10 * x + m11 * y + m12 * z + d1
        p2 = m20 * x + m21 * y + m22 * z + d2
        lo0, hi0 = min(lo0, p0), max(hi0, p0)
        lo1, hi1 = min(lo1, p1), max(hi1, p1)
        lo2, hi2 = min(lo2, p2), max(hi2, p2)
        if abs(p2) < hz - _INSIDE_M:
            if kind == BOX:
                inside = inside or (abs(p0) < h[0] - _INSIDE_M and abs(p1) < h[1] - _INSIDE_M)
            else:
                inside = inside or (rin > 0.0 and p0 * p0 + p1 * p1 < rin * rin)
    if inside:
        return 2 if ob.exact[k] else 1
    g = HULL_MARGIN_M
    if lo2 > hz + g or hi2 < -hz - g:
        return 0
    if kind == BOX and (lo0 > h[0] + g or hi0 < -h[0] - g or lo1 > h[1] + g or hi1 < -h[1] - g):
        return 0
    for f in range(rb.face_first[b], rb.face_first[b] + rb.face_count[b]):
        a0, a1, a2 = rb.face_plane[f, 0], rb.face_plane[f, 1], rb.face_plane[f, 2]
        n0 = m00 * a0 + m01 * a1 + m02 * a2
        n1 = m10 * a0 + m11 * a1 + m12 * a2
        n2 = m20 * a0 + m21 * a1 + m22 * a2
        # along n the hull lies below plane[3] + n.d, the primitive above -extent
        if -_primitive_extent(kind, h, r, n0, n1, n2) - (rb.face_plane[f, 3] + n0 * d0 + n1 * d1 + n2 * d2) > g:
            return 0
    # No face or primitive axis separates them (the closest features are often two edges): GJK
    work[0, 0], work[0, 1], work[0, 2], work[3, 0] = m00, m01, m02, d0
    work[1, 0], work[1, 1], work[1, 2], work[3, 1] = m10, m11, m12, d1
    work[2, 0], work[2, 1], work[2, 2], work[3, 2] = m20, m21, m22, d2
    hx, hy = (r, r) if kind == CYLINDER else (h[0], h[1])
    return _gjk_verdict(rb, b, work, kind == CYLINDER, hx, hy, hz, r, ob.exact[k])


@nb.njit(inline="always", **_HOT)
def _record(hits, n_hits, kind, a, b):
    """Row ``n_hits`` of ``hits`` := (kind, a, b) if it fits; the new count either way."""
    if n_hits < hits.shape[0]:
        hits[n_hits, 0] = kind
        hits[n_hits, 1] = a
        hits[n_hits, 2] = b
    return n_hits + 1


@nb.njit(**_HOT)
def check_run(rb, ob, mask, active, pairs, tb, states, rows, stop_at_first_state, hits, n_hits, state_hit,
              hit_state, jr, jp, rot, pos, stacks, stacks_c, owner_stamp, stamp0):
    """Checks states[n, nv] in order, appending their hit rows to ``hits`` from row ``n_hits``;
    returns the new count (may exceed ``hits``' rows: only the first fit). ``state_hit[s]`` is
    set to 1 for each state with a hit (callers zero it), and ``hit_state[h] = s`` for its rows;
    ``stop_at_first_state`` returns after the first such state.

    ``mask[owner, body]`` = 0 skips an allowed obstacle/body pair (``active[body]`` = 0 when
    all of the body's obstacle pairs are skipped); ``pairs[p] = (a, b)`` are the body pairs
    checked for self-collision; ``rows`` (:data:`ALL_ROWS`, :data:`FIRST_ROW`, :data:`UNTIL_CERTAIN`)
    says where a state's checks may stop.
    ``stamp0 + s`` must be unique per state over the life of ``owner_stamp`` (one row per
    obstacle owner and body). The loop over states lives here, not in the callers: each call
    of a function this size has a fixed cost comparable to checking a state.
    """
    c = stacks_c[0]
    c2 = stacks_c[1]
    roots = stacks_c[2:]
    gjk = stacks_c[2 + rb.body_root.shape[0]:]  # after the roots' centres: GJK's work rows
    cap = hits.shape[0]
    nbody = rb.body_root.shape[0]
    for s in range(states.shape[0]):
        dof = states[s]
        before = n_hits
        joint_world_poses(rb.parent, rb.kind, rb.axis, rb.placement, rb.dof_index, dof, jr, jp)
        body_world_poses(jr, jp, rb.body_joint, rb.body_placement, rb.body_source, rot, pos)
        done = False
        for b in range(nbody):
            if done:
                break
            if active[b] == 0:
                continue
            c = roots[b]
            _world(rot, pos, b, rb.node_center[rb.body_root[b]], c)
            r_root = rb.node_radius[rb.body_root[b]]
            stamp = (stamp0 + s) * nbody + b
            for g in range(ob.group_first.shape[0]):
                if done:
                    break
                dx = c[0] - ob.group_center[g, 0]
                dy = c[1] - ob.group_center[g, 1]
                dz = c[2] - ob.group_center[g, 2]
                rr = r_root + ob.group_radius[g]
                if dx * dx + dy * dy + dz * dz > rr * rr:
                    continue
                f = ob.group_first[g]
                for k in range(f, f + ob.group_count[g]):
                    o = ob.owner[k]
                    if owner_stamp[o] == stamp or mask[o, b] == 0:
                        continue
                    if not primitive_hit(ob.kind, ob.dims, ob.rot, ob.pos, k, c, r_root):
                        continue
                    kind = -1
                    if _tree_hits_primitive(rb, ob, b, rot, pos, k, stacks[0], c2):
                        kind = HIT_OBSTACLE
                    elif _in_grid(rb, b, rot, pos, ob.point[k]):
                        kind = HIT_INSIDE
                    if kind >= 0 and rb.hull_count[b] > 0:
                        verdict = _hull_vs_primitive(rb, ob, b, rot, pos, k, gjk)
                        if verdict == 0:
                            kind = -1
                        elif verdict == 2:
                            kind = HIT_CERTAIN
                    if kind >= 0:
                        owner_stamp[o] = stamp
                        n_hits = _record(hits, n_hits, kind, b, o)
                        if rows == FIRST_ROW or (rows == UNTIL_CERTAIN and kind == HIT_CERTAIN):
                            done = True
                            break
        if not done:
            # every root sphere's centre once (the obstacle loop above left the active bodies'):
            # a body is in several self pairs, and most pairs end at their roots (17 of 21 per
            # state on the MBM Panda's gate rows)
            for b in range(nbody):
                if active[b] == 0:
                    _world(rot, pos, b, rb.node_center[rb.body_root[b]], roots[b])
            c = stacks_c[0]  # a work point again, no longer a root centre
            for p in range(pairs.shape[0]):
                a, b = pairs[p, 0], pairs[p, 1]
                if tb.offset[p] >= 0 and _table_proves_apart(tb, p, dof):
                    continue
                dx = roots[a, 0] - roots[b, 0]
                dy = roots[a, 1] - roots[b, 1]
                dz = roots[a, 2] - roots[b, 2]
                rr = rb.node_radius[rb.body_root[a]] + rb.node_radius[rb.body_root[b]]
                if dx * dx + dy * dy + dz * dz > rr * rr:
                    continue  # what _trees_meet would find first, without its set-up
                kind = -1
                meet = _trees_meet(rb, a, b, rot, pos, stacks[0], stacks[1], c, c2)
                if meet == 2:
                    kind = HIT_SELF
                elif meet == 1:
                    # a body inside the other needs overlapping roots; its points then lie in the grid
                    _world(rot, pos, a, rb.body_point[a], c)
                    _world(rot, pos, b, rb.body_point[b], c2)
                    if _in_grid(rb, b, rot, pos, c) or _in_grid(rb, a, rot, pos, c2):
                        kind = HIT_SELF_INSIDE
                if kind >= 0:
                    n_hits = _record(hits, n_hits, kind, a, b)
                    if rows == FIRST_ROW:
                        break
        if n_hits > before:
            state_hit[s] = 1
            for h in range(before, min(n_hits, cap)):
                hit_state[h] = s
            if stop_at_first_state:
                break
    return n_hits


def scratch_arrays(n_joints: int, n_bodies: int, nv: int) -> list[np.ndarray]:
    """The work buffers of the kernels' entry points (see :func:`scan_polyline`) that
    depend on the robot only, in the order :func:`flat.unpack` reads them; the per-scene owner
    stamps are the scene part's. Packed with the robot part, so every scene of those moving
    bodies shares one set: the kernels hold the GIL (two calls never overlap), and every call
    writes what it reads from them before reading it."""
    return [np.zeros((n_joints, 3, 3)), np.zeros((n_joints, 3)), np.zeros((n_bodies, 3, 3)), np.zeros((n_bodies, 3)),
            np.zeros((2, _STACK), np.int64), np.zeros((2 + n_bodies + GJK_ROWS, 3)),  # 2 work points, roots, GJK
            np.zeros((_CHUNK, nv)), np.zeros(_CHUNK, np.int64), np.zeros(_CHUNK, np.uint8),
            np.zeros(_ORDER_MAX, np.int64), np.zeros(2 * _ORDER_MAX + 2, np.int64),
            np.zeros(2 * _ORDER_MAX + 2, np.int64)]


@nb.njit(inline="always", **_HOT)
def fresh_stamps(owner_stamp):
    """Forget the owners stamped by an earlier call (stamps restart at 0 in every call)."""
    for o in range(owner_stamp.shape[0]):
        owner_stamp[o] = -1


@nb.njit(cache=True)
def check_states(rb, ob, mask, active, pairs, tb, dofs, rows, stop_at_first_state, hits, scratch,
                 owner_stamp):
    """Checks dofs[n, nv] in order. Returns (state_hit uint8[n], hit_state int64[H], H) where
    rows hits[:H] belong to states hit_state[:H]; with ``stop_at_first_state`` the scan ends
    at the first state with a hit (later states stay 0 and unchecked). ``scratch``: the
    buffers of :func:`scratch_arrays`; ``owner_stamp``: the scene's."""
    jr, jp, rot, pos, stacks, stacks_c = scratch[:6]
    fresh_stamps(owner_stamp)
    state_hit = np.zeros(dofs.shape[0], np.uint8)
    hit_state = np.empty(hits.shape[0], np.int64)
    n_hits = check_run(rb, ob, mask, active, pairs, tb, dofs, rows, stop_at_first_state, hits, 0, state_hit,
                       hit_state, jr, jp, rot, pos, stacks, stacks_c, owner_stamp, 0)
    return state_hit, hit_state, min(n_hits, hits.shape[0])


@nb.njit(inline="always", **_HOT)
def _bisection_into(n, order, lo_q, hi_q):
    """order[0] = n, then order[1:n] = the interior indices 1..n-1 of a segment cut into n
    steps, middle first (breadth-first), in the caller's buffers (order: n, queues: 2n + 2:
    every split pushes two intervals, so at most 2n + 1 ever enter the queue)."""
    order[0] = n
    head, tail, k = 0, 1, 1
    lo_q[0], hi_q[0] = 0, n
    while head < tail:
        lo, hi = lo_q[head], hi_q[head]
        head += 1
        if hi - lo < 2:
            continue
        mid = (lo + hi) // 2
        order[k] = mid
        k += 1
        lo_q[tail], hi_q[tail] = lo, mid
        tail += 1
        lo_q[tail], hi_q[tail] = mid, hi
        tail += 1


@nb.njit(cache=True)
def bisection_order(n):
    """Interior indices 1..n-1 of a segment cut into n steps, middle first (breadth-first)."""
    order = np.empty(max(n, 1), np.int64)
    queues = np.empty((2, 2 * n + 2), np.int64)
    _bisection_into(n, order, queues[0], queues[1])
    return order[1:max(n, 1)].copy()


@nb.njit(inline="always", **_HOT)
def _segment_steps(waypoints, s, max_step):
    """Steps of segment s so that no dof moves more than max_step between checked states."""
    d = 0.0
    for j in range(waypoints.shape[1]):
        d = max(d, abs(waypoints[s + 1, j] - waypoints[s, j]))
    return max(1, int(np.ceil(d / max_step - 1e-12)))


@nb.njit(cache=True)
def polyline_steps(waypoints, max_step):
    """Steps per segment so that no dof moves more than max_step between checked states."""
    steps = np.zeros(max(waypoints.shape[0] - 1, 0), np.int64)
    for s in range(steps.shape[0]):
        steps[s] = _segment_steps(waypoints, s, max_step)
    return steps


@nb.njit(**_HOT)
def _scan_chunk(rb, ob, mask, active, pairs, tb, buf, buf_position, m, rows, hits, n_hits, flags, scratch,
                checked, hit_q, hit_position, hit_row_state, n_states, max_hit_states):
    """Checks buf[:m] (a stretch of a polyline scan) in order, recording each hit state.
    Returns (n_hits, n_states, checked, position to resume from, or -1 to go on scanning)."""
    jr, jp, rot, pos, stacks, stacks_c, owner_stamp = scratch
    cap = hits.shape[0]
    i = 0
    while i < m:
        for t in range(m - i):
            flags[t] = 0
        before = n_hits
        # check_run marks the rows it adds with their index in buf[i:m]; relabelled below
        n_hits = check_run(rb, ob, mask, active, pairs, tb, buf[i:m], rows, True, hits, n_hits, flags[: m - i],
                           hit_row_state, jr, jp, rot, pos, stacks, stacks_c, owner_stamp, checked)
        j = -1
        for t in range(m - i):
            if flags[t]:
                j = t
                break
        if j < 0:
            return n_hits, n_states, checked + m - i, -1
        checked += j + 1
        for d in range(buf.shape[1]):  # element by element: a slice copy would allocate
            hit_q[n_states, d] = buf[i + j, d]
        hit_position[n_states] = buf_position[i + j]
        for h in range(before, min(n_hits, cap)):
            hit_row_state[h] = n_states
        n_states += 1
        if n_states >= max_hit_states:
            return n_hits, n_states, checked, buf_position[i + j] + 1
        i += j + 1
    return n_hits, n_states, checked, -1


@nb.njit(inline="always", **_HOT)
def scan_polyline(rb, ob, mask, active, pairs, tb, waypoints, max_step, include_first, start, max_hit_states, rows,
                  hit_q, hits, hit_position, hit_row_state, scratch, owner_stamp):
    """Checks the polyline's states in order: [waypoint 0 if include_first], then per segment
    its end state, then its interior in bisection order (linear interpolation, L-inf step
    <= max_step). States before position ``start`` are skipped (to resume after a hit that
    the exact check cleared). Stops after ``max_hit_states`` states with hits.

    Returns (next_position, n_hit_states, n_hit_rows, total_positions): ``hit_q[i]`` is the
    i-th hit state's dof vector, ``hit_position[i]`` its position, and rows ``hits[:n_hit_rows]``
    belong to hit states ``hit_row_state[:n_hit_rows]`` (caller's buffers: ``hit_position``
    holds ``max_hit_states``, ``hit_row_state`` as many as ``hits``; returning arrays would
    cost each call two allocations and two Python objects).

    ``scratch``: the buffers of :func:`scratch_arrays`; ``owner_stamp``: the scene's. Nothing
    here allocates, so the entry point runs without numba's reference counting (its views
    would cost ~1 us per call).
    """
    jr, jp, rot, pos, stacks, stacks_c, buf, buf_position, flags, order, lo_q, hi_q = scratch
    run_scratch = (jr, jp, rot, pos, stacks, stacks_c, owner_stamp)
    fresh_stamps(owner_stamp)
    nv = waypoints.shape[1]
    n_segments = waypoints.shape[0] - 1
    total = 1 if include_first else 0
    for s in range(n_segments):
        total += _segment_steps(waypoints, s, max_step)
    m = 0
    n_states = 0
    n_hits = 0
    position = 0
    checked = 0
    for s in range(-1, n_segments):
        if s == -1:
            if not include_first:
                continue
            n = 1
        else:
            n = _segment_steps(waypoints, s, max_step)
            if position + n <= start:
                position += n
                continue
            if n <= _ORDER_MAX:
                _bisection_into(n, order, lo_q, hi_q)
        for i in range(n):
            if position < start:
                position += 1
                continue
            if s == -1:
                for j in range(nv):
                    buf[m, j] = waypoints[0, j]
            else:
                # the segment's end first, then its interior (middle first when it fits the buffers)
                step = order[i] if n <= _ORDER_MAX else (n if i == 0 else i)
                t = step / n
                for j in range(nv):
                    buf[m, j] = waypoints[s, j] + t * (waypoints[s + 1, j] - waypoints[s, j])
            buf_position[m] = position
            m += 1
            position += 1
            if m == _CHUNK:
                n_hits, n_states, checked, stop = _scan_chunk(
                    rb, ob, mask, active, pairs, tb, buf, buf_position, m, rows, hits, n_hits, flags,
                    run_scratch, checked, hit_q, hit_position, hit_row_state, n_states, max_hit_states)
                m = 0
                if stop >= 0:
                    return stop, n_states, min(n_hits, hits.shape[0]), total
    if m:
        n_hits, n_states, checked, stop = _scan_chunk(
            rb, ob, mask, active, pairs, tb, buf, buf_position, m, rows, hits, n_hits, flags, run_scratch,
            checked, hit_q, hit_position, hit_row_state, n_states, max_hit_states)
        if stop >= 0:
            return stop, n_states, min(n_hits, hits.shape[0]), total
    return position, n_states, min(n_hits, hits.shape[0]), total
