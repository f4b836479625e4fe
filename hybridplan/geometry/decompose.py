"""Convex pieces of a simple polygon (exact union), for separating half-planes and the NLP.

A convex polygon is its own single piece; a non-convex one is triangulated by shapely (GEOS).
Pieces are counter-clockwise ``(k, 2)`` vertex arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["convex_pieces", "cross2"]


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _is_convex_ccw(v: np.ndarray) -> bool:
    e = np.roll(v, -1, axis=0) - v
    return bool(np.all(cross2(e, np.roll(e, -1, axis=0)) >= -1e-12 * np.max(np.abs(v)) ** 2))


def convex_pieces(polygon) -> list[np.ndarray]:
    """Convex pieces whose union is ``polygon``: itself if convex, else a triangulation.

    A non-convex polygon is cut into ``n - 2`` triangles by shapely's constrained Delaunay
    triangulation (GEOS), on the polygon's own vertices, so the union is the polygon exactly;
    triangles of zero area (collinear vertices) are left out.

    Returns
    -------
    list of ndarray, each (k, 2)
        Counter-clockwise vertices of each piece.
    """
    v = np.asarray(polygon.vertices, dtype=float)
    signed = 0.5 * float(np.sum(cross2(v, np.roll(v, -1, axis=0))))
    if signed < 0:
        v = v[::-1]
    if _is_convex_ccw(v):
        return [v.copy()]
    import shapely

    scale = float(np.max(np.abs(v))) or 1.0
    pieces = []
    for tri in shapely.constrained_delaunay_triangles(shapely.Polygon(v)).geoms:
        t = np.asarray(tri.exterior.coords, dtype=float)[:3]
        area = 0.5 * float(cross2(t[1] - t[0], t[2] - t[0]))
        if abs(area) <= 1e-14 * scale * scale:
            continue
        pieces.append(t if area > 0 else t[::-1].copy())
    return pieces
