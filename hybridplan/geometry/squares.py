"""Exact distances between points, segments and closed axis-aligned squares (grid cells).

The kernels of :class:`~hybridplan.geometry.occupancy.OccupancyGrid`'s exact distances; plain numpy,
broadcast over leading axes, coordinates on the last axis.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cell_rectangles", "grid_line_pieces", "grid_rectangles", "point_segment_distance",
           "point_square_distance", "segment_box_distance", "segment_meets_box", "segment_square_distance"]

def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to the segments ``[a, b]`` (all ``(..., 2)``, broadcast), shape ``(...)``."""
    abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    apx, apy = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]
    denom = abx * abx + aby * aby
    t = np.clip((apx * abx + apy * aby) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    return np.hypot(apx - t * abx, apy - t * aby)


def point_square_distance(p: np.ndarray, c: np.ndarray, h) -> np.ndarray:
    """Distance from points ``p`` to the closed squares of centres ``c`` and half-side ``h`` (broadcast;
    ``h`` may also be ``(..., 2)`` half-sides of boxes)."""
    q = np.maximum(np.abs(p - c) - h, 0.0)
    return np.hypot(q[..., 0], q[..., 1])


def segment_square_distance(pa: np.ndarray, pb: np.ndarray, c: np.ndarray, h: float) -> np.ndarray:
    """Exact distance between segments ``[pa, pb]`` and closed squares (centre ``c``, half-side ``h``).

    All arguments ``(k, 2)``; returns ``(k,)``, zero where they meet. See :func:`segment_box_distance`.
    """
    return segment_box_distance(pa, pb, c, np.full(np.shape(c), float(h)))


def segment_box_distance(pa: np.ndarray, pb: np.ndarray, c: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Exact distance between segments ``[pa, pb]`` and closed axis-aligned boxes (centre ``c``,
    half-sides ``half``), all ``(k, 2)``; returns ``(k,)``, zero where they meet
    (:func:`segment_meets_box`). Two disjoint convex polygons are nearest at a vertex of one of them,
    so otherwise the distance is the least of the segment's ends to the box and the box's corners to
    the segment.
    """
    hit = segment_meets_box(pa, pb, c - half, c + half)
    dist = np.minimum(point_square_distance(pa, c, half), point_square_distance(pb, c, half))
    corners = c[:, None, :] + half[:, None, :] * _CORNERS
    dist = np.minimum(dist, point_segment_distance(corners, pa[:, None, :], pb[:, None, :]).min(axis=1))
    return np.where(hit, 0.0, dist)


def segment_meets_box(pa: np.ndarray, pb: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether segments ``[pa, pb]`` meet the closed axis-aligned boxes ``[lo, hi]`` (all ``(k, 2)``),
    ``(k,)``: Liang-Barsky clipping."""
    d = pb - pa
    zero = d == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - pa) / d
        t2 = (hi - pa) / d
    inside_slab = (pa >= lo) & (pa <= hi)
    tmin = np.where(zero, np.where(inside_slab, -np.inf, np.inf), np.minimum(t1, t2))
    tmax = np.where(zero, np.where(inside_slab, np.inf, -np.inf), np.maximum(t1, t2))
    return np.maximum(tmin.max(axis=-1), 0.0) <= np.minimum(tmax.min(axis=-1), 1.0)


_CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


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


def grid_rectangles(grid, max_cells: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """The grid's boundary cells (occupied, with a free 4-neighbour) merged into rectangles.

    Runs of boundary cells along each row are cut into pieces of at most ``max_cells`` cells; pieces
    with the same columns in consecutive rows are stacked (again at most ``max_cells`` high). Every
    rectangle is a union of occupied cells, so a convex subset of the obstacle, and every boundary
    cell lies in one: a set separated from every rectangle is separated from every boundary cell.
    Returns ``(centres (k, 2), half-sides (k, 2))``, metres. ``grid`` is read through ``occupied``,
    ``resolution`` and ``origin``.
    """
    occ = np.pad(grid.occupied, 1, constant_values=False)
    inner = occ[1:-1, 1:-1]
    bnd = inner & ~(occ[:-2, 1:-1] & occ[2:, 1:-1] & occ[1:-1, :-2] & occ[1:-1, 2:])
    i0, i1, j0, j1 = cell_rectangles(bnd, max_cells)
    r = grid.resolution
    x0, y0 = grid.origin
    centres = np.stack([x0 + 0.5 * (j0 + j1) * r, y0 + 0.5 * (i0 + i1) * r], axis=-1)
    halves = np.stack([0.5 * (j1 - j0) * r, 0.5 * (i1 - i0) * r], axis=-1)
    return centres.astype(float), halves.astype(float)


def cell_rectangles(cells: np.ndarray, max_cells: int | None = None):
    """The True cells of a boolean ``(ny, nx)`` array as disjoint rectangles of cells.

    Each row's runs of True cells are cut into pieces of at most ``max_cells`` cells (``None``: not
    cut); pieces with the same columns in consecutive rows are stacked (again at most ``max_cells``
    high). Every True cell lies in exactly one rectangle and no False cell in any.

    Returns
    -------
    i0, i1, j0, j1 : ndarray of int, shape (k,)
        Rectangle ``k`` is rows ``i0[k] <= i < i1[k]`` and columns ``j0[k] <= j < j1[k]``.
    """
    ny, nx = cells.shape
    L = max(ny, nx, 1) if max_cells is None else int(max_cells)
    # horizontal runs: starts and ends of the True stretches of each row, cut every L cells
    pad = np.zeros((ny, nx + 2), dtype=bool)
    pad[:, 1:-1] = cells
    d = np.diff(pad.astype(np.int8), axis=1)
    rs, cs = np.nonzero(d == 1)
    _, ce = np.nonzero(d == -1)       # same row order as the starts
    lengths = ce - cs
    pieces = (lengths + L - 1) // L
    row = np.repeat(rs, pieces)
    k = np.arange(int(pieces.sum())) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    j0 = np.repeat(cs, pieces) + k * L
    j1 = np.minimum(j0 + L, np.repeat(ce, pieces))          # exclusive
    # stack runs with the same columns in consecutive rows (runs sorted by columns, then row)
    order = np.lexsort((row, j1, j0))
    row, j0, j1 = row[order], j0[order], j1[order]
    new = np.ones(len(row), dtype=bool)
    new[1:] = (j0[1:] != j0[:-1]) | (j1[1:] != j1[:-1]) | (row[1:] != row[:-1] + 1)
    group = np.cumsum(new) - 1
    first = np.flatnonzero(new)
    height_pos = np.arange(len(row)) - first[group]
    # cut stacks every L rows
    new |= (height_pos % L) == 0
    first = np.flatnonzero(new)
    i0 = row[first]
    i1 = np.maximum.reduceat(row, first) + 1 if len(row) else row[:0]
    return i0, i1, j0[first], j1[first]
