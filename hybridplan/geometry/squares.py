"""Exact distances between points, segments and closed axis-aligned squares (grid cells).

The kernels of :class:`~hybridplan.geometry.occupancy.OccupancyGrid`'s exact distances; plain numpy,
broadcast over leading axes, coordinates on the last axis.
"""

from __future__ import annotations

import numpy as np

__all__ = ["grid_line_pieces", "point_segment_distance", "point_square_distance", "segment_square_distance"]

def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to the segments ``[a, b]`` (all ``(..., 2)``, broadcast), shape ``(...)``."""
    abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    apx, apy = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]
    denom = abx * abx + aby * aby
    t = np.clip((apx * abx + apy * aby) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    return np.hypot(apx - t * abx, apy - t * aby)


def point_square_distance(p: np.ndarray, c: np.ndarray, h: float) -> np.ndarray:
    """Distance from points ``p`` to the closed squares of centres ``c`` and half-side ``h`` (broadcast)."""
    q = np.maximum(np.abs(p - c) - h, 0.0)
    return np.hypot(q[..., 0], q[..., 1])


def segment_square_distance(pa: np.ndarray, pb: np.ndarray, c: np.ndarray, h: float) -> np.ndarray:
    """Exact distance between segments ``[pa, pb]`` and closed squares (centre ``c``, half-side ``h``).

    All arguments ``(k, 2)``; returns ``(k,)``, zero where they meet (Liang-Barsky clipping). Two
    disjoint convex polygons are nearest at a vertex of one of them, so otherwise the distance is the
    least of the segment's ends to the square and the square's corners to the segment.
    """
    d = pb - pa
    lo, hi = c - h, c + h
    zero = d == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - pa) / d
        t2 = (hi - pa) / d
    inside_slab = (pa >= lo) & (pa <= hi)
    tmin = np.where(zero, np.where(inside_slab, -np.inf, np.inf), np.minimum(t1, t2))
    tmax = np.where(zero, np.where(inside_slab, np.inf, -np.inf), np.maximum(t1, t2))
    t_enter = np.maximum(tmin.max(axis=-1), 0.0)
    t_exit = np.minimum(tmax.min(axis=-1), 1.0)
    hit = t_enter <= t_exit
    dist = np.minimum(point_square_distance(pa, c, h), point_square_distance(pb, c, h))
    corners = c[:, None, :] + np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    dist = np.minimum(dist, point_segment_distance(corners, pa[:, None, :], pb[:, None, :]).min(axis=1))
    return np.where(hit, 0.0, dist)


def grid_line_pieces(a: np.ndarray, b: np.ndarray, origin, resolution: float):
    """The pieces of segments ``[a, b]`` (``(k, 2)``) between the grid lines they cross.

    The lines are ``x = x0 + i r`` and ``y = y0 + j r``; each piece lies in one closed cell.
    Returns ``(owner, t0, t1)``: the segment of each piece and its parameter interval
    (``0 <= t0 < t1 <= 1``), pieces of a segment in order, all segments at once.
    """
    d = b - a
    k = len(a)
    seg_ids, ts = [np.arange(k), np.arange(k)], [np.zeros(k), np.ones(k)]
    for axis, o in ((0, float(origin[0])), (1, float(origin[1]))):
        da = d[:, axis]
        moving = np.flatnonzero(da != 0.0)
        if not len(moving):
            continue
        u0 = (a[moving, axis] - o) / resolution
        u1 = (b[moving, axis] - o) / resolution
        lo = np.ceil(np.minimum(u0, u1))
        hi = np.floor(np.maximum(u0, u1))
        cnt = np.maximum(hi - lo + 1, 0).astype(np.int64)
        total = int(cnt.sum())
        if not total:
            continue
        owner = np.repeat(moving, cnt)
        start = np.concatenate([[0], np.cumsum(cnt)[:-1]])
        line = np.repeat(lo, cnt) + (np.arange(total) - np.repeat(start, cnt))
        seg_ids.append(owner)
        ts.append((o + resolution * line - a[owner, axis]) / da[owner])
    sid = np.concatenate(seg_ids)
    t = np.clip(np.concatenate(ts), 0.0, 1.0)
    order = np.lexsort((t, sid))
    sid, t = sid[order], t[order]
    # consecutive distinct parameters of one segment bound a piece
    same = (sid[1:] == sid[:-1]) & (t[1:] > t[:-1])
    return sid[:-1][same], t[:-1][same], t[1:][same]
