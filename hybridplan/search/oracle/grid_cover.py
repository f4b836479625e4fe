"""Occupancy grids for the oracle: rectangles covering the occupied cells, the corners a shortest
path may touch, and the tests that the rectangles alone would get wrong at clearance zero.

A grid obstacle is the union of its occupied closed squares (:mod:`hybridplan.geometry.occupancy`).
The oracle meets it as polygons:

* **Rectangles.** Each grid's occupied cells are cut into disjoint rectangles of cells (row runs
  stacked over equal column ranges, :func:`hybridplan.geometry.squares.cell_rectangles`). The union
  grown by the clearance ``c`` is the union of the grown rectangles, so for ``c > 0`` the distance
  to the grid is the least distance to a rectangle. Points and segments are tested against the
  rectangles as axis-aligned boxes (:meth:`GridCover.points_blocked`, :meth:`GridCover.mark`),
  found through a bucket grid of about one rectangle per cell: a segment is cut into pieces shorter
  than a cell, each piece tested against the rectangles listed in the cells it meets (at ``c = 0``
  its two end pieces first, most blocked segments being blocked near an end, then the inner pieces
  of the survivors). With ``c > 0`` the grids' distance-transform bounds decide most points and
  pieces first, with the rectangles' answers (:meth:`GridCover._screen`). The disks' blocked arcs are cut at the rectangles' offset edges like any polygon's
  (:mod:`.blocked_arcs`). Cells farther than ``c`` outside the bounds can touch no path and are
  left out.
* **Corners.** A shortest path bends only around convex corners of the grown union. At a grid
  corner the four cells around it tell which it is: exactly one occupied cell makes a convex corner
  of the union (always a vertex of that cell's rectangle); two diagonal ones make a *pinch*, where
  at ``c = 0`` a path may pass through the shared point (at ``c > 0`` both grown cells cover every
  point near it). Every other rectangle vertex (on a straight stretch of the boundary, at a reflex
  corner or inside the union) is no node: :attr:`GridCover.keep` says which vertices are.
* **Seams at clearance zero.** Two occupied cells side by side share an edge (a *seam*) that lies
  inside the union, yet on the boundary of both rectangles, so a segment running along it touches
  each rectangle without entering either. At ``c = 0`` :meth:`GridCover.mark` also blocks the
  segments that run along a grid line with occupied cells on both sides for more than ``eps``, and
  :meth:`GridCover.points_blocked` tests points against the union itself (a point on a seam or at
  an inner corner is inside). With ``c > 0`` a segment on a seam is within ``0 < c`` of both cells
  and the rectangles block it.
"""

from __future__ import annotations

import math

import numpy as np

from ...geometry.distance_field import distance_bounds
from ...geometry.squares import cell_rectangles, point_square_distance, segment_box_distance, segment_meets_box
from .geometry import _DiskBuckets

__all__ = ["GridCover"]


class _GridSeams:
    """One grid's seams: per inner horizontal grid line the prefix counts of the columns with
    occupied cells both below and above, and per inner vertical line the same for rows."""

    def __init__(self, grid):
        occ = grid.occupied
        self.r = float(grid.resolution)
        self.x0, self.y0 = (float(v) for v in grid.origin)
        self.ny, self.nx = occ.shape
        both_h = occ[:-1, :] & occ[1:, :]          # line i + 1 (between rows i and i + 1), column j
        both_v = occ[:, :-1] & occ[:, 1:]          # line j + 1 (between columns j and j + 1), row i
        self.pre_h = np.zeros((max(self.ny - 1, 0), self.nx + 1), dtype=np.int64)
        self.pre_h[:, 1:] = np.cumsum(both_h, axis=1)
        self.pre_v = np.zeros((max(self.nx - 1, 0), self.ny + 1), dtype=np.int64)
        self.pre_v[:, 1:] = np.cumsum(both_v.T, axis=1)

    def blocked(self, A, B, eps):
        """Whether each segment runs along an inner grid line, within ``eps``, beside occupied cells on
        both sides over a stretch longer than ``eps``."""
        out = np.zeros(len(A), dtype=bool)
        for axis, pre, o_line, o_run, n_run in ((1, self.pre_h, self.y0, self.x0, self.nx),
                                               (0, self.pre_v, self.x0, self.y0, self.ny)):
            if not len(pre):
                continue
            line = np.rint((A[:, axis] - o_line) / self.r)
            on = ((np.abs(A[:, axis] - (o_line + line * self.r)) <= eps)
                  & (np.abs(B[:, axis] - (o_line + line * self.r)) <= eps)
                  & (line >= 1) & (line <= len(pre)))
            idx = np.flatnonzero(on)
            if not len(idx):
                continue
            lo = np.minimum(A[idx, 1 - axis], B[idx, 1 - axis])
            hi = np.maximum(A[idx, 1 - axis], B[idx, 1 - axis])
            # the cells whose extent along the line overlaps [lo, hi] by more than eps
            c0 = np.clip(np.floor((lo + eps - o_run) / self.r), 0, n_run).astype(np.int64)
            c1 = np.clip(np.ceil((hi - eps - o_run) / self.r), 0, n_run).astype(np.int64)
            k = line[idx].astype(np.int64) - 1
            cnt = np.where(c1 > c0, pre[k, np.maximum(c1, c0)] - pre[k, c0], 0)
            out[idx[cnt > 0]] = True
        return out


class GridCover:
    """The occupancy grids of a world, as the oracle's polygons and tests.

    Parameters
    ----------
    grids : sequence of OccupancyGrid
        The world's grids.
    bounds : tuple of float
        The world's bounds; cells farther than ``cp + eps`` outside are dropped.
    cp, eps : float
        The oracle's grown clearance (0 when the clearance is below the tolerance) and tolerance.

    Attributes
    ----------
    vertices : ndarray, shape (k, 4, 2)
        The rectangles' vertices, counter-clockwise from the lower-left corner.
    keep : ndarray of bool, shape (k, 4)
        Which vertices are corners a shortest path may touch (see the module docstring; each pinch
        point is kept on one rectangle only).
    """

    def __init__(self, grids, bounds, cp, eps):
        self.cp, self.eps = float(cp), float(eps)
        self._bounds = tuple(float(v) for v in bounds)
        self._seams = [_GridSeams(g) for g in grids] if cp == 0 else []
        self._grids = tuple(grids)
        parts = [self._rectangles(g, bounds) for g in grids]
        self.vertices = np.concatenate([v for v, _ in parts]).reshape(-1, 4, 2)
        self.keep = np.concatenate([k for _, k in parts]).reshape(-1, 4)
        lo, hi = self.vertices[:, 0], self.vertices[:, 2]
        self.centre, self.half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        m = self.cp + self.eps
        self.box_lo, self.box_hi = lo - m, hi + m     # the grown boxes, as the polygons' in the oracle
        # buckets of about one rectangle each (none smaller than the clearance's reach), listing
        # every rectangle whose grown box meets the cell
        w, h = bounds[2] - bounds[0], bounds[3] - bounds[1]
        size = max(math.sqrt(w * h / max(len(lo), 1)), 2.0 * m, 1e-9 * max(w, h))
        self._buckets = _DiskBuckets(bounds, self.centre, np.max(self.half, axis=1) + m, size, self.half + m)

    def _rectangles(self, grid, bounds):
        """``(vertices (k, 4, 2), keep (k, 4))`` of one grid's rectangles."""
        occ = grid.occupied
        r = float(grid.resolution)
        x0, y0 = (float(v) for v in grid.origin)
        ny, nx = occ.shape
        # the cells within reach of the bounds
        m = self.cp + self.eps
        j_lo = max(0, int(math.floor((bounds[0] - m - x0) / r)) - 1)
        j_hi = min(nx, int(math.ceil((bounds[2] + m - x0) / r)) + 1)
        i_lo = max(0, int(math.floor((bounds[1] - m - y0) / r)) - 1)
        i_hi = min(ny, int(math.ceil((bounds[3] + m - y0) / r)) + 1)
        if j_lo >= j_hi or i_lo >= i_hi:
            return np.zeros((0, 4, 2)), np.zeros((0, 4), dtype=bool)
        sub = occ[i_lo:i_hi, j_lo:j_hi]
        i0, i1, j0, j1 = cell_rectangles(sub)
        # the corners' kinds, from the four cells around each corner of the whole grid
        p = np.pad(occ, 1)
        a, b, c, d = p[:-1, :-1], p[:-1, 1:], p[1:, :-1], p[1:, 1:]   # SW, SE, NW, NE cells of corner (i, j)
        n = a.astype(np.int8) + b + c + d
        convex = n == 1
        pinch = (n == 2) & (a == d) if self.cp == 0 else np.zeros_like(convex)
        i0, i1, j0, j1 = i0 + i_lo, i1 + i_lo, j0 + j_lo, j1 + j_lo
        # vertices ccw from the lower-left; pinches kept on the lower vertices only (each pinch is
        # the lower-left corner of its upper-right cell or the lower-right one of its upper-left)
        ci = np.stack([i0, i0, i1, i1], axis=1)
        cj = np.stack([j0, j1, j1, j0], axis=1)
        keep = convex[ci, cj]
        keep[:, :2] |= pinch[ci[:, :2], cj[:, :2]]
        return np.stack([x0 + cj * r, y0 + ci * r], axis=-1), keep

    def _screen(self, pts):
        """The grids' table bounds at points ``(k, 2)`` (:func:`~hybridplan.geometry.distance_field.distance_bounds`,
        ``cp > 0``): ``(blocked, lo)``, the points proved within ``cp - eps`` of a grid, and a lower
        bound of every point's distance to the grids.

        The bounds are those of the whole grids. A cell left out of the rectangles lies more than
        ``cp + eps`` outside the bounds, so for a point within ``eps`` of the bounds a cell nearer
        than ``cp`` is one of the rectangles' (points farther out are not claimed blocked), and a
        point's distance to the rectangles is at least that to the grids. The bounds are widened
        against rounding, so a point (or piece) they decide gets the rectangles' exact answer.
        """
        blocked, lo = np.zeros(len(pts), dtype=bool), np.full(len(pts), np.inf)
        for g in self._grids:
            glo, ghi = distance_bounds(g, pts, inside=False)
            blocked |= ghi < self.cp - self.eps
            np.minimum(lo, glo, out=lo)
        x0, y0, x1, y1 = self._bounds
        e = self.eps
        blocked &= (pts[:, 0] >= x0 - e) & (pts[:, 0] <= x1 + e) & (pts[:, 1] >= y0 - e) & (pts[:, 1] <= y1 + e)
        return blocked, lo

    def points_blocked(self, pts):
        """Whether each point lies within ``cp - eps`` of a grid (``cp > 0``), or inside a grid's union
        by more than ``eps`` (``cp = 0``: on a seam or an inner corner too).

        With ``cp > 0`` the grids' table bounds (:meth:`_screen`) decide most points; the others are
        measured against the rectangles listed in their bucket."""
        out = np.zeros(len(pts), dtype=bool)
        if self.cp == 0:
            for g in self._grids:
                out |= g.signed_distance(pts) < -self.eps
            return out
        blocked, lo = self._screen(pts)
        out |= blocked
        todo = np.flatnonzero(~blocked & (lo < self.cp - self.eps))
        g = self._buckets
        ix, iy = g.cell_xy(pts[todo])
        i, k = g.gather(ix * g.ny + iy, todo)
        if len(i):
            d = point_square_distance(pts[i], self.centre[k], self.half[k])
            out[i[d < self.cp - self.eps]] = True
        return out

    def mark(self, A, B, alive):
        """Mark dead (in ``alive``, in place) the live segments ``[A, B]`` that come closer than
        ``cp - eps`` to a rectangle (``cp > 0``), or enter one or the union by more than ``eps``
        (``cp = 0``: the rectangle shrunk by ``eps`` met, or a seam run along)."""
        live = np.flatnonzero(alive)
        if not len(live) or not len(self.centre):
            return
        D = B - A
        ns = np.floor(np.hypot(D[:, 0], D[:, 1]) / self._buckets.h).astype(np.int64) + 1
        if self.cp > 0:
            self._mark_screened(A, D, ns, live, alive)
            return
        # the two end pieces of every live segment, then every inner piece of the survivors
        last = ns[live] - 1
        self._pieces_hit(A, D, ns, np.concatenate([live, live[last > 0]]),
                         np.concatenate([np.zeros(len(live), dtype=np.int64), last[last > 0]]), alive)
        inner = live[alive[live] & (ns[live] > 2)]
        if len(inner):
            cnt = ns[inner] - 2
            owner = np.repeat(inner, cnt)
            kk = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt) + 1
            self._pieces_hit(A, D, ns, owner, kk, alive)
        if self.cp == 0:
            live = np.flatnonzero(alive)
            alive[live[self._seams_blocked(A[live], B[live])]] = False

    def _mark_screened(self, A, D, ns, live, alive):
        """:meth:`mark` with ``cp > 0``: every piece of the live segments is screened by the grids'
        table bounds at its ends and midpoint (:meth:`_screen`; a piece whose midpoint is proved
        ``cp - eps`` plus its half-length from every grid is free, the distance being 1-Lipschitz),
        and only the pieces left open, of segments not proved blocked, are measured."""
        cnt = ns[live]
        owner = np.repeat(live, cnt)
        kk = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        n = ns[owner]
        p0 = A[owner] + (kk / n)[:, None] * D[owner]
        p1 = A[owner] + ((kk + 1) / n)[:, None] * D[owner]
        pm = 0.5 * (p0 + p1)
        P = len(owner)
        blocked, lo = self._screen(np.concatenate([p0, p1, pm]))
        alive[owner[blocked[:P] | blocked[P:2 * P] | blocked[2 * P:]]] = False
        half = 0.5 * np.hypot(p1[:, 0] - p0[:, 0], p1[:, 1] - p0[:, 1])
        open_ = np.flatnonzero(alive[owner] & (lo[2 * P:] - half < self.cp - self.eps))
        if len(open_):
            self._pieces_hit(A, D, ns, owner[open_], kk[open_], alive)

    def _pieces_hit(self, A, D, ns, owner, kk, alive):
        """Mark dead the segments ``owner`` whose piece ``kk`` (of ``ns``) is blocked by a rectangle."""
        g = self._buckets
        n = ns[owner]
        p0 = A[owner] + (kk / n)[:, None] * D[owner]
        p1 = A[owner] + ((kk + 1) / n)[:, None] * D[owner]
        ix0, iy0 = g.cell_xy(np.minimum(p0, p1))
        ix1, iy1 = g.cell_xy(np.maximum(p0, p1))
        # a piece shorter than a cell meets at most 2 x 2 cells
        cx = np.concatenate([ix0, ix1, ix0, ix1])
        cy = np.concatenate([iy0, iy0, iy1, iy1])
        piece = np.tile(np.arange(len(owner)), 4)
        first = np.ones(len(cx), dtype=bool)
        m = len(owner)
        first[m:2 * m] = ix1 != ix0
        first[2 * m:3 * m] = iy1 != iy0
        first[3 * m:] = (ix1 != ix0) & (iy1 != iy0)
        i, k = g.gather(cx[first] * g.ny + cy[first], piece[first])
        if not len(i):
            return
        a, b = p0[i], p1[i]
        if self.cp > 0:
            # only pieces meeting the box grown by cp - eps (square corners) can come that close
            r = self.cp - self.eps
            c, h = self.centre[k], self.half[k]
            near = np.flatnonzero(segment_meets_box(a, b, c - h - r, c + h + r))
            hit = near[segment_box_distance(a[near], b[near], c[near], h[near]) < r]
        else:
            c, h = self.centre[k], self.half[k] - self.eps
            hit = np.flatnonzero(segment_meets_box(a, b, c - h, c + h))
        alive[owner[i[hit]]] = False

    def _seams_blocked(self, A, B):
        """Whether each segment ``[A, B]`` runs along a seam (clearance zero)."""
        out = np.zeros(len(A), dtype=bool)
        for s in self._seams:
            out |= s.blocked(A, B, self.eps)
        return out
