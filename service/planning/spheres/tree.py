"""Sphere trees and containment grids for one robot's collision bodies (offline build).

A body's tree has three levels: one root sphere, "medium" spheres and "fine" leaves. The
body's surface is first cut into triangles with every edge <= ``max_edge_m``; each node's
sphere contains every vertex of every small triangle below it, hence (spheres are convex)
those whole triangles, plus ``margin_m`` and the tessellation deviation of round primitives.
So every level covers the whole surface on its own: anything touching the surface touches
at least one sphere of each level. The containment grid covers the body's *volume* (see the
package docstring for why both are needed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from .surfaces import Surface


@dataclass(frozen=True, slots=True)
class TreeParams:
    max_edge_m: float = 0.01
    """Longest edge of the small triangles the spheres are fitted to."""
    medium_radius_m: float = 0.06
    """Medium spheres are split until their radius is at most this."""
    fine_radius_m: float = 0.02
    """Fine spheres (leaves) are split until their radius is at most this."""
    margin_m: float = 1e-4
    """Added to every radius: absorbs round-off in forward kinematics and distances."""
    grid_cell_m: float = 0.01
    """Edge of the containment grid's cubic cells."""


@dataclass(frozen=True, slots=True)
class BodyTree:
    """One body's nodes, root first; a node's children are contiguous."""

    center: np.ndarray
    """float64[N, 3], metres, body frame."""
    radius: np.ndarray
    """float64[N], metres."""
    first_child: np.ndarray
    """int64[N], index within this body's nodes (-1 for leaves)."""
    n_children: np.ndarray
    """int64[N]."""
    level: np.ndarray
    """int64[N]: 0 root, 1 medium, 2 fine."""
    grid_origin: np.ndarray
    """float64[3]: body-frame corner of cell (0, 0, 0)."""
    grid: np.ndarray
    """uint8[nx, ny, nz]: 1 where the cell meets the body's solid (surface or interior)."""
    surface_point: np.ndarray
    """float64[3]: a point of the body (a mesh vertex), for body-inside-body tests."""


def subdivide(vertices: np.ndarray, triangles: np.ndarray, max_edge_m: float) -> np.ndarray:
    """Longest-edge bisection until every edge is <= max_edge_m; float64[T, 3, 3]."""
    pending = vertices[triangles]
    done = []
    while len(pending):
        edges = np.stack([np.linalg.norm(pending[:, (k + 1) % 3] - pending[:, k], axis=1) for k in range(3)], 1)
        longest = edges.argmax(1)
        small = edges.max(1) <= max_edge_m
        done.append(pending[small])
        pending, longest = pending[~small], longest[~small]
        rows = np.arange(len(pending))
        a = pending[rows, longest]
        b = pending[rows, (longest + 1) % 3]
        c = pending[rows, (longest + 2) % 3]
        m = 0.5 * (a + b)
        pending = np.concatenate([np.stack([a, m, c], 1), np.stack([m, b, c], 1)])
    return np.concatenate(done) if done else np.zeros((0, 3, 3))


def enclosing_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """A small ball containing all points (Badoiu-Clarkson iterations); the radius is exact
    for the returned centre, so containment holds whatever the centre."""
    c, r = _enclosing_sphere(np.ascontiguousarray(points, np.float64).reshape(-1, 3))
    return c, float(r)


@nb.njit(cache=True)
def _enclosing_sphere(points):
    n = points.shape[0]
    centre = np.empty(3)
    for a in range(3):
        centre[a] = 0.5 * (points[:, a].min() + points[:, a].max())
    best_c = centre.copy()
    best_r2 = np.inf
    for i in range(1, 64):
        far, far_d = 0, -1.0
        for p in range(n):
            d = (points[p, 0] - centre[0]) ** 2 + (points[p, 1] - centre[1]) ** 2 + (points[p, 2] - centre[2]) ** 2
            if d > far_d:
                far, far_d = p, d
        if far_d < best_r2:
            best_r2 = far_d
            best_c[:] = centre
        for a in range(3):
            centre[a] += (points[far, a] - centre[a]) / (i + 1)
    return best_c, np.sqrt(best_r2)


def _split_until(tris: np.ndarray, ids: np.ndarray, radius_m: float) -> list[np.ndarray]:
    """Partition triangle ids into groups whose enclosing sphere radius is <= radius_m."""
    out, stack = [], [ids]
    while stack:
        group = stack.pop()
        pts = tris[group].reshape(-1, 3)
        _, r = enclosing_sphere(pts)
        if r <= radius_m or len(group) == 1:
            out.append(group)
            continue
        centroids = tris[group].mean(1)
        axis = int(np.argmax(centroids.max(0) - centroids.min(0)))
        order = group[np.argsort(centroids[:, axis], kind="stable")]
        half = len(order) // 2
        stack += [order[half:], order[:half]]
    return out


@nb.njit(cache=True)
def _winding_numbers(points, tri_a, tri_b, tri_c):
    """Generalised winding number of a triangle soup at each point (van Oosterom-Strackee)."""
    out = np.zeros(points.shape[0])
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        total = 0.0
        for t in range(tri_a.shape[0]):
            ax, ay, az = tri_a[t, 0] - px, tri_a[t, 1] - py, tri_a[t, 2] - pz
            bx, by, bz = tri_b[t, 0] - px, tri_b[t, 1] - py, tri_b[t, 2] - pz
            cx, cy, cz = tri_c[t, 0] - px, tri_c[t, 1] - py, tri_c[t, 2] - pz
            la = np.sqrt(ax * ax + ay * ay + az * az)
            lb = np.sqrt(bx * bx + by * by + bz * bz)
            lc = np.sqrt(cx * cx + cy * cy + cz * cz)
            det = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
            den = la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la + (cx * ax + cy * ay + cz * az) * lb
            total += 2.0 * np.arctan2(det, den)
        out[i] = total / (4.0 * np.pi)
    return out


def _containment_grid(surface: Surface, small: np.ndarray, cell_m: float, pad_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Cells that meet the solid: those an (inflated) small-triangle AABB touches, plus those
    whose centre is inside (|winding number| >= 0.5). A cell touched by no surface lies wholly
    inside or wholly outside a closed surface, so its centre decides it."""
    lo = surface.vertices.min(0) - pad_m - cell_m
    hi = surface.vertices.max(0) + pad_m + cell_m
    dims = np.maximum(np.ceil((hi - lo) / cell_m).astype(np.int64), 1)
    grid = np.zeros(tuple(dims), np.uint8)
    tlo = np.floor((small.min(1) - pad_m - lo) / cell_m).astype(np.int64)
    thi = np.floor((small.max(1) + pad_m - lo) / cell_m).astype(np.int64)
    tlo, thi = np.clip(tlo, 0, dims - 1), np.clip(thi, 0, dims - 1)
    for (x0, y0, z0), (x1, y1, z1) in zip(tlo, thi, strict=True):
        grid[x0 : x1 + 1, y0 : y1 + 1, z0 : z1 + 1] = 1
    free = np.argwhere(grid == 0)
    if len(free):
        centres = lo + (free + 0.5) * cell_m
        tri = surface.vertices[surface.triangles]
        w = _winding_numbers(centres, np.ascontiguousarray(tri[:, 0]), np.ascontiguousarray(tri[:, 1]), np.ascontiguousarray(tri[:, 2]))
        inside = free[np.abs(w) >= 0.5]
        grid[inside[:, 0], inside[:, 1], inside[:, 2]] = 1
    return lo, grid


def build_body_tree(surface: Surface, params: TreeParams) -> BodyTree:
    small = subdivide(surface.vertices, surface.triangles, params.max_edge_m)
    pad = params.margin_m + surface.deviation_m
    ids = np.arange(len(small))
    centers, radii, first, count, level = [], [], [], [], []

    def add(group: np.ndarray, lvl: int) -> int:
        c, r = enclosing_sphere(small[group].reshape(-1, 3))
        centers.append(c)
        radii.append(r + pad)
        first.append(-1)
        count.append(0)
        level.append(lvl)
        return len(centers) - 1

    add(ids, 0)
    mediums = _split_until(small, ids, params.medium_radius_m)
    first[0], count[0] = len(centers), len(mediums)
    medium_nodes = [add(g, 1) for g in mediums]
    for node, group in zip(medium_nodes, mediums, strict=True):
        fines = _split_until(small, group, params.fine_radius_m)
        first[node], count[node] = len(centers), len(fines)
        for g in fines:
            add(g, 2)
    origin, grid = _containment_grid(surface, small, params.grid_cell_m, pad)
    return BodyTree(
        np.array(centers), np.array(radii), np.array(first, np.int64), np.array(count, np.int64),
        np.array(level, np.int64), origin, grid, surface.vertices[0].copy(),
    )
