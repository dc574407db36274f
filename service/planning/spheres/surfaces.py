"""The surface of one coal collision geometry as triangles, plus how far the true surface may
stray from them (curved primitives are tessellated; the sphere margin absorbs the sagitta).

Everything is in the geometry's own frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np

_SEGMENTS = 48
"""Tessellation of round primitives (deviation bound r * (1 - cos(2 pi / 48)) = 0.9 % of r)."""


class UnsupportedGeometry(ValueError):
    """A collision geometry kind the sphere trees cannot be built for."""


@dataclass(frozen=True, slots=True)
class Surface:
    vertices: np.ndarray
    """float64[V, 3], metres, geometry frame."""
    triangles: np.ndarray
    """int64[T, 3]."""
    deviation_m: float
    """Every point of the true surface lies within this distance of the triangles."""
    solid: bool
    """coal treats the geometry as a solid (primitives, convex) rather than a triangle soup."""


def _bvh_triangles(geometry: coal.BVHModelBase) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.array(geometry.vertices(), dtype=np.float64).reshape(-1, 3)
    tris = np.empty((geometry.num_tris, 3), np.int64)
    for i in range(geometry.num_tris):
        t = geometry.tri_indices(i)
        tris[i] = (t[0], t[1], t[2])
    return vertices, tris


def _convex_triangles(geometry: coal.ConvexBase) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.array(geometry.points(), dtype=np.float64).reshape(-1, 3)
    tris = []
    for i in range(geometry.num_polygons):
        poly = geometry.polygons(i)
        ids = [poly[k] for k in range(poly.size())]
        tris += [(ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1)]
    return vertices, np.array(tris, np.int64).reshape(-1, 3)


def _box(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return signs * half, np.array(tris, np.int64)


def _revolved(profile: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A closed surface of revolution about z from a (radius, z) profile whose first and last
    radius are 0 (the poles)."""
    angles = np.linspace(0.0, 2 * np.pi, _SEGMENTS, endpoint=False)
    rings = []
    for r, z in profile:
        if r == 0.0:
            rings.append(np.array([[0.0, 0.0, z]]))
        else:
            rings.append(np.stack([r * np.cos(angles), r * np.sin(angles), np.full(_SEGMENTS, z)], 1))
    vertices = np.concatenate(rings)
    starts = np.cumsum([0] + [len(r) for r in rings])
    tris: list[tuple[int, int, int]] = []
    for k in range(len(rings) - 1):
        a, b = starts[k], starts[k + 1]
        na, nb = len(rings[k]), len(rings[k + 1])
        for j in range(_SEGMENTS):
            j1 = (j + 1) % _SEGMENTS
            if na == 1:
                tris.append((a, b + j, b + j1))
            elif nb == 1:
                tris.append((a + j, b, a + j1))
            else:
                tris += [(a + j, b + j, b + j1), (a + j, b + j1, a + j1)]
    return vertices, np.array(tris, np.int64)


def _arc(radius: float, z_centre: float, upper: bool) -> list[tuple[float, float]]:
    steps = _SEGMENTS // 4
    angles = np.linspace(0.0, np.pi / 2, steps + 1)
    # exact zero radius at the pole so _revolved makes a single pole vertex
    arc = [(0.0 if k == steps else radius * np.cos(a), radius * np.sin(a)) for k, a in enumerate(angles)]
    if upper:
        return [(x, z_centre + s) for x, s in arc]
    return [(x, z_centre - s) for x, s in arc[::-1]]


def surface_of(geometry: coal.CollisionGeometry) -> Surface:
    """Triangles covering ``geometry``'s surface; raises ValueError for unsupported kinds."""
    inflate = float(geometry.getSweptSphereRadius()) if hasattr(geometry, "getSweptSphereRadius") else 0.0
    # A chord spanning pi/n of arc stays within r*(1-cos(pi/n)) of it; a lat-long patch of the
    # round caps spans at most 2*pi/n in each direction, so r*(1-cos(2*pi/n)) bounds both.
    sagitta = 1.0 - np.cos(2.0 * np.pi / _SEGMENTS)
    if isinstance(geometry, coal.BVHModelBase):
        v, t = _bvh_triangles(geometry)
        return Surface(v, t, inflate, False)
    if isinstance(geometry, coal.ConvexBase):
        v, t = _convex_triangles(geometry)
        return Surface(v, t, inflate, True)
    if isinstance(geometry, coal.Box):
        v, t = _box(np.asarray(geometry.halfSide, np.float64))
        return Surface(v, t, inflate, True)
    if isinstance(geometry, coal.Sphere):
        r = float(geometry.radius)
        v, t = _revolved(np.array(_arc(r, 0.0, False)[:-1] + _arc(r, 0.0, True)))
        return Surface(v, t, inflate + sagitta * r, True)
    if isinstance(geometry, coal.Cylinder):
        r, h = float(geometry.radius), float(geometry.halfLength)
        v, t = _revolved(np.array([(0.0, -h), (r, -h), (r, h), (0.0, h)]))
        return Surface(v, t, inflate + sagitta * r, True)
    if isinstance(geometry, coal.Capsule):
        r, h = float(geometry.radius), float(geometry.halfLength)
        profile = [(x, z) for x, z in _arc(r, -h, False)] + [(x, z) for x, z in _arc(r, h, True)]
        v, t = _revolved(np.array(profile))
        return Surface(v, t, inflate + sagitta * r, True)
    if isinstance(geometry, coal.Cone):
        r, h = float(geometry.radius), float(geometry.halfLength)
        v, t = _revolved(np.array([(0.0, -h), (r, -h), (0.0, h)]))
        return Surface(v, t, inflate + sagitta * r, True)
    raise UnsupportedGeometry(f"collision geometry {type(geometry).__name__} is not supported by the sphere checker")
