"""Exact point and segment distances to many polygons at once.

The per-polygon methods of :class:`hybridplan.world.Polygon` loop over the polygons in Python; a
world of 60 rectangles then spends its time in numpy's call overhead. :class:`PolygonTable` holds
every polygon's edges in one padded table and measures (point, polygon) or (segment, polygon)
pairs in one vectorised pass, with the *same arithmetic*, operation for operation, as the plain
helpers below (which :mod:`hybridplan.world` uses and re-exports): the values agree bit for bit,
so contact (distance exactly 0) and entering (``< 0``) are told apart exactly as before.

Padding: a polygon with fewer edges than the largest repeats its edge 0 (the minimum over edges is
unchanged) and masks it out of the even-odd crossing count.

Screening (:func:`screened_min`): a pair needs measuring only when the gap between the point's
(segment's) bounding box and the polygon's is no larger than the least distance measured so far;
the minimum over the measured pairs is then the exact minimum over all.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PolygonTable", "screened_min", "point_segment_distance", "segments_intersect", "segment_segment_distance"]


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance from points ``p`` to segments ``[a, b]`` (all broadcast, shape ``(..., 2)``)."""
    ab = b - a
    ap = p - a
    denom = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("...i,...i->...", ap, ab) / np.where(denom > 0, denom, 1.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segments_intersect(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Whether closed segments ``[a, b]`` and ``[c, d]`` meet (broadcast over leading axes)."""
    d1 = _cross(b - a, c - a)
    d2 = _cross(b - a, d - a)
    d3 = _cross(d - c, a - c)
    d4 = _cross(d - c, b - c)
    proper = (d1 * d2 < 0) & (d3 * d4 < 0)

    def on_segment(p, q, r, orient):
        # r collinear with p-q and inside its bounding box
        return (orient == 0) & (np.minimum(p[..., 0], q[..., 0]) <= r[..., 0]) & (
            r[..., 0] <= np.maximum(p[..., 0], q[..., 0])
        ) & (np.minimum(p[..., 1], q[..., 1]) <= r[..., 1]) & (r[..., 1] <= np.maximum(p[..., 1], q[..., 1]))

    touch = on_segment(a, b, c, d1) | on_segment(a, b, d, d2) | on_segment(c, d, a, d3) | on_segment(c, d, b, d4)
    return proper | touch


def segment_segment_distance(a, b, c, d):
    """Distance between segments [a, b] and [c, d] (broadcast); zero when they meet."""
    dist = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    return np.where(segments_intersect(a, b, c, d), 0.0, dist)


# -------------------------------------------------------------------------------------------------
# the same arithmetic on coordinate planes (x and y as separate arrays): no einsum, no (..., 2)
# temporaries; every value is computed by the operations, in the order, of the helpers above


def _psd(px, py, ax, ay, abx, aby, den):
    """:func:`point_segment_distance` with ``ab = b - a`` and ``den = where(|ab|^2 > 0, |ab|^2, 1)``."""
    t = ((px - ax) * abx + (py - ay) * aby) / den
    np.clip(t, 0.0, 1.0, out=t)
    ex = px - (ax + t * abx)
    ey = py - (ay + t * aby)
    return np.sqrt(ex * ex + ey * ey)


def _on_segment(px, py, qx, qy, rx, ry, orient):
    return ((orient == 0) & (np.minimum(px, qx) <= rx) & (rx <= np.maximum(px, qx))
            & (np.minimum(py, qy) <= ry) & (ry <= np.maximum(py, qy)))


def _seg_seg(sx, sy, tx, ty, ax, ay, bx, by, abx, aby, den):
    """:func:`segment_segment_distance` of segments ``[s, t]`` and a polygon's edges ``[a, b]`` (planes
    broadcast, edges along the last axis): equal to it after the minimum over the edges, not edge by
    edge (each vertex's distance to the segment is counted at the edge it starts)."""
    stx, sty = tx - sx, ty - sy
    st2 = stx * stx + sty * sty
    sden = np.where(st2 > 0, st2, 1.0)
    # the edges' far ends are the next edges' near ends (the padding repeats edge 0): the minimum
    # over the edges needs the vertices' distances to the segment once
    dist = np.minimum(np.minimum(_psd(sx, sy, ax, ay, abx, aby, den), _psd(tx, ty, ax, ay, abx, aby, den)),
                      _psd(ax, ay, sx, sy, stx, sty, sden))
    d1 = stx * (ay - sy) - sty * (ax - sx)
    d2 = stx * (by - sy) - sty * (bx - sx)
    d3 = abx * (sy - ay) - aby * (sx - ax)
    d4 = abx * (ty - ay) - aby * (tx - ax)
    meet = (d1 * d2 < 0) & (d3 * d4 < 0)
    # the touching cases need an exact zero orientation: rare, so only tested where one occurs
    for p, q, r, orient in (((sx, sy), (tx, ty), (ax, ay), d1), ((sx, sy), (tx, ty), (bx, by), d2),
                            ((ax, ay), (bx, by), (sx, sy), d3), ((ax, ay), (bx, by), (tx, ty), d4)):
        if np.any(orient == 0):
            meet |= _on_segment(*p, *q, *r, orient)
    dist[meet] = 0.0
    return dist


def screened_min(gap: np.ndarray, best: np.ndarray, measure, block: int) -> None:
    """``best = min(best, measure(rows, polygons))`` over the pairs that may lower it, in place.

    ``gap`` ``(n, P)`` bounds each pair's distance from below (``n P`` no more than ``block / 4``
    pairs are all measured at once: screening them would cost more). Each row's pair of least gap is
    measured first (it is usually the nearest polygon, so its exact distance is a tight bound);
    then only the pairs whose gap is no larger than the bound so far are. A relative slack of
    1e-12 absorbs the rounding of the gaps, and a polygon meeting the point or segment (gap 0) is
    measured even when the bound is negative, so that a contact (0) found first cannot hide an
    obstacle that is entered.
    """
    if not gap.size:
        return
    n, n_poly = gap.shape
    if gap.size <= block // 4:
        # few pairs: measuring them all in one pass costs less than screening them
        vals = measure(np.repeat(np.arange(n), n_poly), np.tile(np.arange(n_poly), n))
        best[:] = np.minimum(best, vals.reshape(n, n_poly).min(axis=1))
        return
    gap = gap * (1.0 - 1e-12)
    rows = np.arange(len(gap))
    k1 = np.argmin(gap, axis=1)
    first = np.flatnonzero(gap[rows, k1] <= np.maximum(best, 0.0))
    for j in range(0, len(first), block):
        r = first[j : j + block]
        best[r] = np.minimum(best[r], measure(r, k1[r]))
    keep = gap <= np.maximum(best, 0.0)[:, None]
    keep[rows, k1] = False
    r, k = np.nonzero(keep)
    for j in range(0, len(r), block):
        np.minimum.at(best, r[j : j + block], measure(r[j : j + block], k[j : j + block]))


class PolygonTable:
    """The edges of polygons ``(n_polygons,)`` of vertex arrays ``(n_k, 2)`` in one padded table.

    Attributes
    ----------
    lo, hi : ndarray (n_polygons, 2)
        Bounding-box corners.
    """

    def __init__(self, vertices):
        vs = [np.asarray(v, dtype=float) for v in vertices]
        n_e = max(len(v) for v in vs)
        n = len(vs)
        ax, ay, bx, by = (np.empty((n, n_e)) for _ in range(4))
        real = np.zeros((n, n_e), dtype=bool)
        for k, v in enumerate(vs):
            e = len(v)
            w = np.roll(v, -1, axis=0)
            rows = np.concatenate([np.arange(e), np.zeros(n_e - e, dtype=int)])
            ax[k], ay[k], bx[k], by[k] = v[rows, 0], v[rows, 1], w[rows, 0], w[rows, 1]
            real[k, :e] = True
        self.ax, self.ay, self.bx, self.by, self.real = ax, ay, bx, by, real
        self.abx, self.aby = bx - ax, by - ay
        ab2 = self.abx * self.abx + self.aby * self.aby
        self.den = np.where(ab2 > 0, ab2, 1.0)
        # Polygon.contains' safe divisor
        self.dy = np.where(by != ay, by - ay, 1.0)
        self.lo = np.stack([np.min(v, axis=0) for v in vs])
        self.hi = np.stack([np.max(v, axis=0) for v in vs])

    def __len__(self) -> int:
        return len(self.lo)

    # -- screening ------------------------------------------------------------------------------

    def point_gaps(self, p: np.ndarray) -> np.ndarray:
        """Distance from points ``p`` ``(n, 2)`` to each polygon's bounding box, ``(n, n_polygons)``."""
        gx = np.maximum(0.0, np.maximum(self.lo[:, 0] - p[:, :1], p[:, :1] - self.hi[:, 0]))
        gy = np.maximum(0.0, np.maximum(self.lo[:, 1] - p[:, 1:], p[:, 1:] - self.hi[:, 1]))
        return np.sqrt(gx * gx + gy * gy)

    def segment_gaps(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distance between the bounding boxes of segments ``[a, b]`` ``(n, 2)`` and of each polygon."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        gx = np.maximum(0.0, np.maximum(self.lo[:, 0] - hi[:, :1], lo[:, :1] - self.hi[:, 0]))
        gy = np.maximum(0.0, np.maximum(self.lo[:, 1] - hi[:, 1:], lo[:, 1:] - self.hi[:, 1]))
        return np.sqrt(gx * gx + gy * gy)

    # -- exact kernels on pairs ------------------------------------------------------------------

    def _contains(self, px, py, k):
        """Even-odd test of points ``(m, 1)`` planes against polygons ``k`` (``(m,)`` rows or a slice)."""
        ay, by = self.ay[k], self.by[k]
        straddles = (ay > py) != (by > py)
        x_cross = self.ax[k] + (py - ay) * self.abx[k] / self.dy[k]
        crossings = straddles & (px < x_cross) & self.real[k]
        return (np.count_nonzero(crossings, axis=-1) % 2) == 1

    def point_signed(self, p: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Signed distance of points ``p`` ``(m, 2)`` to polygons ``k`` ``(m,)``, pair by pair."""
        px, py = p[:, :1], p[:, 1:]
        d = _psd(px, py, self.ax[k], self.ay[k], self.abx[k], self.aby[k], self.den[k]).min(axis=1)
        return np.where(self._contains(px, py, k), -d, d)

    def point_signed_all(self, p: np.ndarray) -> np.ndarray:
        """Signed distance of points ``p`` ``(m, 2)`` to every polygon, ``(m, n_polygons)``."""
        px, py = p[:, None, :1], p[:, None, 1:]
        d = _psd(px, py, self.ax, self.ay, self.abx, self.aby, self.den).min(axis=-1)
        straddles = (self.ay > py) != (self.by > py)
        crossings = straddles & (px < self.ax + (py - self.ay) * self.abx / self.dy) & self.real
        inside = (np.count_nonzero(crossings, axis=-1) % 2) == 1
        return np.where(inside, -d, d)

    def segment_unsigned(self, a: np.ndarray, b: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For segments ``[a, b]`` ``(m, 2)`` and polygons ``k`` ``(m,)``: the distance between the
        segment and the polygon's boundary (0 where they meet) and whether an end lies inside."""
        sx, sy, tx, ty = a[:, :1], a[:, 1:], b[:, :1], b[:, 1:]
        dist = _seg_seg(sx, sy, tx, ty, self.ax[k], self.ay[k], self.bx[k], self.by[k], self.abx[k],
                        self.aby[k], self.den[k]).min(axis=1)
        inside = self._contains(sx, sy, k) | self._contains(tx, ty, k)
        return dist, inside

    def crossing_depth(self, a: np.ndarray, b: np.ndarray, k: np.ndarray) -> np.ndarray:
        """:meth:`hybridplan.world.Polygon._crossing_depth` of segments ``[a, b]`` ``(m, 2)`` meeting
        polygons ``k`` ``(m,)``, all pairs at once: 0 where a segment only touches the boundary,
        else minus the depth of its deepest piece (the same cuts, samples and arithmetic)."""
        ax, ay, bx, by = self.ax[k], self.ay[k], self.bx[k], self.by[k]      # (m, E)
        ex, ey = self.abx[k], self.aby[k]
        dx, dy = b[:, :1] - a[:, :1], b[:, 1:] - a[:, 1:]                      # (m, 1)
        wx, wy = ax - a[:, :1], ay - a[:, 1:]
        den = dx * ey - dy * ex
        wd = wx * dy - wy * dx
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * ey - wy * ex) / den
            u = wd / den
        cuts = [np.where((den != 0) & (u >= 0) & (u <= 1) & (t > 0) & (t < 1), t, np.nan)]
        # collinear edges: cut where their ends project onto the segment
        dd = dx * dx + dy * dy
        coll = (den == 0) & (wd == 0)
        for vx, vy in ((ax, ay), (bx, by)):
            tv = ((vx - a[:, :1]) * dx + (vy - a[:, 1:]) * dy) / np.where(dd > 0, dd, 1.0)
            cuts.append(np.where(coll & (tv > 0) & (tv < 1), tv, np.nan))
        m = len(a)
        ts = np.sort(np.concatenate([np.zeros((m, 1)), *cuts, np.ones((m, 1))], axis=1), axis=1)   # NaNs last
        lo, hi = ts[:, :-1], ts[:, 1:]
        valid = np.isfinite(hi) & (hi > lo)
        pair, piece = np.nonzero(valid)
        frac = np.linspace(0.0, 1.0, 33)
        lo_v = lo[pair, piece]
        tt = lo_v[:, None] + (hi[pair, piece] - lo_v)[:, None] * frac                # (pieces, 33)
        px = a[pair, :1] + tt * dx[pair]
        py = a[pair, 1:] + tt * dy[pair]
        sd = self.point_signed(np.stack([px.ravel(), py.ravel()], axis=1), np.repeat(k[pair], tt.shape[1]))
        deepest = np.full(m, np.inf)
        np.minimum.at(deepest, np.repeat(pair, tt.shape[1]), sd)
        return np.where(deepest < 0, deepest, 0.0)
