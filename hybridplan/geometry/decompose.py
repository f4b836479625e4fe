"""Convex pieces of a simple polygon (exact union), for separating half-planes and the NLP.

A convex polygon is its own single piece; a non-convex one is triangulated by ear clipping.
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
    """Convex pieces whose union is ``polygon``: itself if convex, else an ear-clipping triangulation.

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
    idx = list(range(len(v)))
    tris: list[np.ndarray] = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(v) ** 2:
        guard += 1
        n = len(idx)
        clipped = False
        for k in range(n):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % n]
            a, b, c = v[i0], v[i1], v[i2]
            if cross2(b - a, c - b) <= 0:  # reflex or flat vertex: not an ear
                continue
            others = [j for j in idx if j not in (i0, i1, i2)]
            if others:
                p = v[others]
                # inside or on the closed triangle (barycentric signs)
                d1, d2, d3 = cross2(b - a, p - a), cross2(c - b, p - b), cross2(a - c, p - c)
                if np.any((d1 >= 0) & (d2 >= 0) & (d3 >= 0)):
                    continue
            tris.append(np.array([a, b, c]))
            idx.pop(k)
            clipped = True
            break
        if not clipped:  # numerically degenerate remainder: drop a flat vertex and go on
            flat = [k for k in range(n) if abs(cross2(v[idx[k]] - v[idx[k - 1]], v[idx[(k + 1) % n]] - v[idx[k]])) < 1e-14]
            if not flat:
                break
            idx.pop(flat[0])
    if len(idx) == 3:
        tris.append(v[idx])
    return tris


