"""The oracle's polygon test of many segments against every grown polygon at once.

:meth:`.problem._Problem._polygon_blocks` tests segments against one polygon; looping over the
polygons in Python spends a maze's oracle time in numpy's call overhead. :class:`PolygonPass`
screens every (segment, polygon) pair by the grown bounding boxes in one pass and tests the pairs
that pass with the padded edge planes of :class:`hybridplan.geometry.polygon_table.PolygonTable`,
with the same arithmetic, operation for operation, as ``_polygon_blocks``, so every segment gets the
same blocked / free answer (the oracle's exactness rests on it):

* clearance ``cp > 0``: blocked when the segment comes closer than ``cp - eps`` to the polygon's
  boundary, or its start lies inside the polygon;
* clearance 0: blocked when it crosses an edge properly (beyond ``eps`` on both sides of both), or
  when a piece between the points where it touches the polygon's vertices (within ``eps``), or the
  whole segment if it touches none, has its midpoint inside by more than ``eps``.

Most pairs that pass the box screen in a scattered world are far from blocked: every vertex of the
polygon lies on one side of the segment's line, farther than ``cp + eps + mu`` from it, where the
margin ``mu`` (``1e-9`` times the largest coordinate) dwarfs every rounding error of the kernels
(a few ulps of that coordinate). Such a pair is not blocked by ``_polygon_blocks`` either: no edge
has ends on both sides beyond ``eps`` (the signed distances screened are the very values its crossing
test compares), and the segment stays at least ``cp + eps + mu`` minus rounding from every edge and
vertex and from the polygon's inside, so no touch, no distance below ``cp - eps`` and no inside point
can be computed. Where segments reach many boxes, those pairs are dropped
(:meth:`PolygonPass.separated`) before the exact kernel (:meth:`PolygonPass.blocks`).

Two tables: the edges in counter-clockwise order (``_Problem.polys``' vertices, which the
orientation tests use) and the edges in the world's order (``World.polygon_table``, which
``Polygon.contains`` and ``Polygon.boundary_distance`` use); they are one table when no polygon was
reversed. Padding repeats edge 0 (minima and "any" are unchanged) and is masked out of the touches
and of the even-odd count. The planes are stored edge-major, ``(edges, polygons)``, so that a pair
gather is ``(edges, pairs)`` and numpy's inner loops run along the pairs, not along four edges.
"""

from __future__ import annotations

import numpy as np

from ...geometry.polygon_table import PolygonTable, _psd, _seg_seg

__all__ = ["PolygonPass"]

#: pair-edge elements handled at once (bounds the temporaries)
_BLOCK = 1 << 16
#: box-screened pairs per live segment above which the line screen runs (measured: it costs about
#: 10% of the pass at 7 pairs a segment in a maze, and saves two thirds at 28 in scattered rectangles)
_SCREEN_PAIRS = 12


class _Planes:
    """A :class:`PolygonTable`'s padded planes, edge-major ``(edges, polygons)``."""

    def __init__(self, tab):
        for name in ("ax", "ay", "bx", "by", "abx", "aby", "den", "dy", "real"):
            setattr(self, name, np.ascontiguousarray(getattr(tab, name).T))
        self.lvw = np.sqrt(self.abx * self.abx + self.aby * self.aby)           # edge lengths
        # the planes a segment test reads, gathered in one indexing operation
        self.seg_planes = np.stack([self.ax, self.ay, self.bx, self.by, self.abx, self.aby, self.den, self.lvw])
        self.ylo, self.yhi = tab.lo[:, 1].copy(), tab.hi[:, 1].copy()

    def contains(self, px, py, k):
        """``PolygonTable._contains`` (even-odd, the same arithmetic) of points ``(m,)`` planes
        against polygons ``k`` ``(m,)``."""
        ay, by = self.ay[:, k], self.by[:, k]
        straddles = (ay > py) != (by > py)
        x_cross = self.ax[:, k] + (py - ay) * self.abx[:, k] / self.dy[:, k]
        crossings = straddles & (px < x_cross) & self.real[:, k]
        return np.logical_xor.reduce(crossings, axis=0)                        # odd count


class PolygonPass:
    """Batched polygon test of the oracle's segments.

    Parameters
    ----------
    bounds : tuple of float
        The world's bounds.
    table : PolygonTable
        The edges of the polygons of ``polys`` in their own order (the world's
        :attr:`~hybridplan.world.World.polygon_table` when the world has no grid).
    polys : list of (vertices (k, 2) ccw, grown box (4,), Polygon)
        ``_Problem.polys``' world polygons, in the order of ``world.polygons`` (the grids'
        rectangles that follow them there have box tests of their own, :mod:`.grid_cover`).
    cp, eps : float
        Grown clearance (0 for points) and absolute tolerance.
    """

    def __init__(self, bounds, table, polys, cp, eps):
        self.cp, self.eps = float(cp), float(eps)
        self.n = len(polys)
        if not self.n:
            return
        self.box = np.ascontiguousarray(np.stack([box for _, box, _ in polys]).T)   # (4, P)
        orig = table
        same = all(np.array_equal(v, poly._v) for v, _, poly in polys)
        self.orig = _Planes(orig)
        self.ccw = self.orig if same else _Planes(PolygonTable([v for v, _, _ in polys]))
        self.n_e = self.orig.ax.shape[0]
        self.mag = max(float(np.max(np.abs(bounds))), float(np.max(np.abs(orig.ax))),
                       float(np.max(np.abs(orig.ay))))

    # -- screening -------------------------------------------------------------------------------
    def pairs(self, A, B, alive):
        """``(segment, polygon)`` index pairs of the live segments reaching each grown box (the
        comparisons of ``_Problem._polygon_pass``' per-polygon screen)."""
        seg = np.flatnonzero(alive)
        lo = np.minimum(A[seg], B[seg]).T.copy()
        hi = np.maximum(A[seg], B[seg]).T.copy()
        bx = self.box
        step = max(1, _BLOCK // self.n)
        out_s, out_k = [seg[:0]], [seg[:0]]
        for j in range(0, len(seg), step):
            l, h = lo[:, j : j + step], hi[:, j : j + step]
            near = ((h[0] >= bx[0][:, None]) & (h[1] >= bx[1][:, None])
                    & (l[0] <= bx[2][:, None]) & (l[1] <= bx[3][:, None]))       # (P, segments)
            k, r = np.nonzero(near)
            out_s.append(seg[j + r])
            out_k.append(k)
        if len(out_s) == 2:
            return out_s[1], out_k[1]
        return np.concatenate(out_s), np.concatenate(out_k)

    # -- the test --------------------------------------------------------------------------------
    def mark(self, A, B, alive):
        """Mark dead (in ``alive``, in place) the live segments ``[A, B]`` that enter a grown polygon."""
        if not self.n or not len(A):
            return
        s, k = self.pairs(A, B, alive)
        if not len(s):
            return
        # the line screen pays where segments reach many boxes (scattered polygons: most of those
        # pairs are separated); in mazes of few walls it drops too few pairs to repay its cost
        screen = len(s) > _SCREEN_PAIRS * np.count_nonzero(alive)
        gap = self.cp + self.eps + 1e-9 * max(self.mag, float(np.max(np.abs(A))), float(np.max(np.abs(B))))
        step = max(1, _BLOCK // self.n_e)
        for j in range(0, len(s), step):
            ss, kk = s[j : j + step], k[j : j + step]
            if screen:
                near = ~self.separated(A[ss], B[ss], kk, gap)
                ss, kk = ss[near], kk[near]
            alive[ss[self.blocks(A[ss], B[ss], kk)]] = False

    def separated(self, A, B, k, gap):
        """Whether every vertex of polygon ``k[i]`` lies farther than ``gap`` from the line of segment
        ``[A[i], B[i]]``, all on one side, ``(m,)`` (by the signed distances ``d1`` of :meth:`blocks`)."""
        t = self.ccw
        sx, sy, tx, ty = (np.ascontiguousarray(c) for c in (A[:, 0], A[:, 1], B[:, 0], B[:, 1]))
        abx, aby = tx - sx, ty - sy
        lab = np.maximum(np.sqrt(abx * abx + aby * aby), 1e-300)
        d1 = (abx * (t.ay[:, k] - sy) - aby * (t.ax[:, k] - sx)) / lab           # padding repeats vertex 0
        return (d1.min(axis=0) > gap) | (d1.max(axis=0) < -gap)

    def blocks(self, A, B, k):
        """Whether segment ``[A[i], B[i]]`` enters grown polygon ``k[i]`` (by more than eps), ``(m,)``:
        ``_Problem._polygon_blocks``' answer, pair by pair."""
        t = self.ccw
        ax, ay, bx, by, vwx, vwy, den, lvw = t.seg_planes[:, :, k]             # (E, m) each
        sx, sy, tx, ty = (np.ascontiguousarray(c) for c in (A[:, 0], A[:, 1], B[:, 0], B[:, 1]))
        e = self.eps
        if self.cp > 0:
            dist = _seg_seg(sx, sy, tx, ty, ax, ay, bx, by, vwx, vwy, den).min(axis=0)
            # no edge within reach: the segment is wholly inside or wholly outside the polygon
            return (dist < self.cp - e) | self.orig.contains(sx, sy, k)
        # clearance zero: proper crossings of an edge (beyond eps on both sides) ...
        abx, aby = tx - sx, ty - sy
        ab2 = abx * abx + aby * aby
        lab = np.maximum(np.sqrt(ab2), 1e-300)
        wx, wy = ax - sx, ay - sy                                             # va - a
        d1 = (abx * wy - aby * wx) / lab
        d2 = (abx * (by - sy) - aby * (bx - sx)) / lab
        d3 = (vwx * (sy - ay) - vwy * (sx - ax)) / lvw
        d4 = (vwx * (ty - ay) - vwy * (tx - ax)) / lvw
        proper = ((((d1 < -e) & (d2 > e)) | ((d1 > e) & (d2 < -e)))
                  & (((d3 < -e) & (d4 > e)) | ((d3 > e) & (d4 < -e))))
        blocked = proper.any(axis=0)
        # ... or a piece between touching points lying inside the polygon
        tv = (wx * abx + wy * aby) / np.maximum(lab ** 2, 1e-300)
        near = _psd(ax, ay, sx, sy, abx, aby, np.where(ab2 > 0, ab2, 1.0)) <= e
        touch = near & (tv > 0) & (tv < 1) & t.real[:, k]
        touched = touch.any(axis=0)
        # one inside test for both: the midpoints of the untouched segments and of the pieces
        # between the touches of the touched ones
        rest = ~blocked
        simple = np.flatnonzero(rest & ~touched)
        multi = np.flatnonzero(rest & touched)
        pts = [0.5 * (A[simple] + B[simple])]
        owner = [simple]
        if len(multi):
            tt = np.where(touch[:, multi], tv[:, multi], np.nan).T
            tt = np.concatenate([np.zeros((len(multi), 1)), tt, np.ones((len(multi), 1))], axis=1)
            tt = np.sort(tt, axis=1)  # nan last
            tm = 0.5 * (tt[:, 1:] + tt[:, :-1])
            ok = np.isfinite(tm) & (tt[:, 1:] - tt[:, :-1] > 0)
            rows, cols = np.nonzero(ok)
            own = multi[rows]
            a, b = A[own], B[own]
            pts.append(a + tm[rows, cols][:, None] * (b - a))
            owner.append(own)
        owner = np.concatenate(owner)
        if len(owner):
            blocked[owner[self._inside(np.concatenate(pts), k[owner])]] = True
        return blocked

    def _inside(self, p, k):
        """``Polygon.contains(p) & (Polygon.boundary_distance(p) > eps)`` of points ``p`` ``(m, 2)``
        against polygons ``k`` ``(m,)``, pair by pair, as ``(m,)`` booleans."""
        o = self.orig
        inside = np.zeros(len(p), dtype=bool)
        px, py = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
        # the even-odd count is zero unless some edge straddles the point's y: ymin <= y < ymax
        cand = np.flatnonzero((py >= o.ylo[k]) & (py < o.yhi[k]))
        if len(cand):
            xc, yc, kc = px[cand], py[cand], k[cand]
            con = o.contains(xc, yc, kc)
            cand, xc, yc, kc = cand[con], xc[con], yc[con], kc[con]
            if len(cand):
                d = _psd(xc, yc, o.ax[:, kc], o.ay[:, kc], o.abx[:, kc], o.aby[:, kc], o.den[:, kc]).min(axis=0)
                inside[cand[d > self.eps]] = True
        return inside
