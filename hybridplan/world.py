"""The planning world: rectangular bounds and circular, polygonal and occupancy-grid obstacles.

All geometry is vectorised: functions take points of shape ``(..., 2)`` (coordinate axis last) and
return arrays of shape ``(...)`` or ``(..., n_obstacles)``. Distances are *signed*: positive outside an
obstacle, zero on its surface, negative inside.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Union

import numpy as np

from .geometry.occupancy import OccupancyGrid
from .geometry.polygon_table import PolygonTable, _cross, point_segment_distance, screened_min, segments_intersect
from .geometry.polygon_table import segment_segment_distance as _segment_segment_distance

__all__ = [
    "Circle",
    "Polygon",
    "OccupancyGrid",
    "Obstacle",
    "World",
    "point_segment_distance",
    "segments_intersect",
]


@dataclass(frozen=True)
class Circle:
    """A disk obstacle.

    Parameters
    ----------
    center : tuple of float
        ``(x, y)`` of the centre, metres.
    radius : float
        Radius in metres, > 0.
    """

    center: tuple[float, float]
    radius: float

    @property
    def depth(self) -> float:
        """Largest distance from the surface to an interior point (the radius)."""
        return float(self.radius)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance from ``points`` ``(..., 2)`` to the circle, shape ``(...)``."""
        points = np.asarray(points, dtype=float)
        return np.linalg.norm(points - np.asarray(self.center), axis=-1) - self.radius

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact minimum signed distance over segments ``[a, b]`` ``(..., 2)``, shape ``(...)``."""
        c = np.asarray(self.center)
        return point_segment_distance(c, np.asarray(a, float), np.asarray(b, float)) - self.radius

    def to_dict(self) -> dict:
        return {"type": "circle", "center": [float(v) for v in self.center], "radius": float(self.radius)}


@dataclass(frozen=True)
class Polygon:
    """A simple polygon obstacle (convex or not), vertices in either orientation, not closed.

    Parameters
    ----------
    vertices : tuple of (x, y)
        Three or more vertices; the last is not a repeat of the first.
    """

    vertices: tuple[tuple[float, float], ...]

    @cached_property
    def _v(self) -> np.ndarray:
        return np.asarray(self.vertices, dtype=float)

    @cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        v = self._v
        return v, np.roll(v, -1, axis=0)

    @cached_property
    def area(self) -> float:
        """Unsigned area (shoelace formula)."""
        a, b = self._edges
        return 0.5 * abs(float(np.sum(_cross(a, b))))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Even-odd point-in-polygon test for ``points`` ``(..., 2)``."""
        p = np.asarray(points, dtype=float)[..., None, :]
        a, b = self._edges
        ay, by = a[:, 1], b[:, 1]
        straddles = (ay > p[..., 1]) != (by > p[..., 1])
        dy = np.where(by != ay, by - ay, 1.0)
        x_cross = a[:, 0] + (p[..., 1] - ay) * (b[:, 0] - a[:, 0]) / dy
        crossings = straddles & (p[..., 0] < x_cross)
        return (np.count_nonzero(crossings, axis=-1) % 2) == 1

    def boundary_distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance from ``points`` ``(..., 2)`` to the polygon's boundary."""
        p = np.asarray(points, dtype=float)[..., None, :]
        a, b = self._edges
        return np.min(point_segment_distance(p, a, b), axis=-1)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance from ``points`` ``(..., 2)`` to the polygon (negative inside), shape ``(...)``."""
        d = self.boundary_distance(points)
        return np.where(self.contains(points), -d, d)

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact minimum signed distance over segments ``[a, b]`` ``(..., 2)``, shape ``(...)``.

        A segment that meets the boundary without entering the interior (it touches a vertex, runs
        along an edge or ends on it) has distance exactly 0: contact, not collision. Where it enters
        the interior the value is negative: the segment is cut at every point where it meets the
        boundary, and the deepest of 33 points of each piece gives the depth (every piece lies
        wholly inside or wholly outside, so the sign is exact; the depth is a lower bound).
        """
        a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        va, vb = self._edges
        ea, eb = a[..., None, :], b[..., None, :]
        dist = np.min(_segment_segment_distance(ea, eb, va, vb), axis=-1)
        meets = dist <= 0.0
        inside = self.contains(a) | self.contains(b)
        bad = meets | inside
        if np.any(bad):
            dist = np.array(dist, dtype=float)
            dist[bad] = self._crossing_depth(a[bad], b[bad])
        return dist

    def _crossing_depth(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """For segments meeting the polygon ``(k, 2)``: 0 when they only touch its boundary, else
        minus the depth of their deepest piece (see :meth:`segment_distance`)."""
        va, vb = self._edges
        d = b - a                                           # (k, 2)
        e = vb - va                                         # (E, 2)
        w = va[None, :, :] - a[:, None, :]                  # (k, E, 2)
        den = _cross(d[:, None, :], e[None, :, :])          # (k, E)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = _cross(w, e[None, :, :]) / den
            u = _cross(w, d[:, None, :]) / den
        cuts = [np.where((den != 0) & (u >= 0) & (u <= 1) & (t > 0) & (t < 1), t, np.nan)]
        # collinear edges: cut where their ends project onto the segment
        dd = np.einsum("ki,ki->k", d, d)
        coll = (den == 0) & (_cross(w, d[:, None, :]) == 0)
        for v in (va, vb):
            tv = np.einsum("kei,ki->ke", v[None, :, :] - a[:, None, :], d) / np.where(dd > 0, dd, 1.0)[:, None]
            cuts.append(np.where(coll & (tv > 0) & (tv < 1), tv, np.nan))
        ts = np.concatenate([np.zeros((len(a), 1)), np.concatenate(cuts, axis=1), np.ones((len(a), 1))], axis=1)
        ts = np.sort(ts, axis=1)                            # NaNs sort last
        lo, hi = ts[:, :-1], ts[:, 1:]
        valid = np.isfinite(hi) & (hi > lo)
        # 33 points of each piece, ends included: all on the boundary (distance 0) when it runs
        # along an edge, and never negative when it stays outside
        frac = np.linspace(0.0, 1.0, 33)
        tt = lo[..., None] + (np.where(valid, hi, lo) - lo)[..., None] * frac
        pts = a[:, None, None, :] + tt[..., None] * d[:, None, None, :]
        sd = np.where(valid[..., None], self.signed_distance(pts), np.inf)
        deepest = sd.reshape(len(a), -1).min(axis=1)
        return np.where(deepest < 0, deepest, 0.0)

    @cached_property
    def depth(self) -> float:
        """Largest distance from the boundary to an interior point (the inradius).

        Used to normalise penetration in the seed cost, as a circle's radius is. The radius of the
        maximum inscribed circle (``shapely.maximum_inscribed_circle``, GEOS), to 1e-9 of the
        polygon's size.
        """
        import shapely

        v = self._v
        size = float(np.max(np.ptp(v, axis=0)))
        line = shapely.maximum_inscribed_circle(shapely.Polygon(v), tolerance=1e-9 * size)
        return float(line.length)

    def is_simple(self) -> bool:
        """Whether no two non-adjacent edges meet and no adjacent edges overlap."""
        a, b = self._edges
        n = len(a)
        i, j = np.triu_indices(n, k=1)
        adjacent = (j == i + 1) | ((i == 0) & (j == n - 1))
        meet = segments_intersect(a[i], b[i], a[j], b[j])
        if np.any(meet & ~adjacent):
            return False
        # adjacent edges may only share their common vertex: reject folds back along an edge
        e1 = b - a
        e2 = np.roll(e1, -1, axis=0)
        collinear = np.abs(_cross(e1, e2)) <= 1e-14 * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
        backwards = np.einsum("ij,ij->i", e1, e2) < 0
        return not np.any(collinear & backwards)

    def to_dict(self) -> dict:
        return {"type": "polygon", "vertices": [[float(x), float(y)] for x, y in self.vertices]}


Obstacle = Union[Circle, Polygon, OccupancyGrid]

#: elements (pairs times edges) a batched polygon pass handles at once: bounds the temporaries
_BLOCK = 1 << 16
#: segments whose contact-or-depth test runs at once (each samples 33 points of up to 3 E + 1 pieces)
_DEPTH_BLOCK = 64
#: fewest circles for which :meth:`World.segment_clearance` screens them with the KD-tree
_CIRCLE_TREE_MIN = 64


@dataclass(frozen=True)
class World:
    """Bounds and obstacles.

    Parameters
    ----------
    bounds : tuple of float
        ``(xmin, ymin, xmax, ymax)``; the whole path must stay inside.
    obstacles : tuple of Obstacle
        Circles, polygons and occupancy grids (:class:`~hybridplan.grid.OccupancyGrid`), in file
        order. Every distance below is exact for all three kinds (a grid is the union of its
        occupied cells).
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...] = field(default_factory=tuple)

    def __hash__(self) -> int:
        # the fields' hash, computed once (a world is immutable; the oracle's caches key on it)
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash((self.bounds, self.obstacles))
            object.__setattr__(self, "_hash", h)
        return h

    def __getstate__(self):
        # not the hash: a grid's digest hashes differently in another process
        state = dict(self.__dict__)
        state.pop("_hash", None)
        return state

    @cached_property
    def circles(self) -> np.ndarray:
        """``(n_circles, 3)`` array of ``x, y, r`` for the circle obstacles, in file order."""
        rows = [(o.center[0], o.center[1], o.radius) for o in self.obstacles if isinstance(o, Circle)]
        return np.asarray(rows, dtype=float).reshape(-1, 3)

    @cached_property
    def polygons(self) -> tuple[Polygon, ...]:
        """The polygon obstacles, in file order."""
        return tuple(o for o in self.obstacles if isinstance(o, Polygon))

    @cached_property
    def circle_tree(self):
        """A ``scipy.spatial.cKDTree`` over the circle centres (``None`` without circles)."""
        from scipy.spatial import cKDTree

        return cKDTree(self.circles[:, :2]) if len(self.circles) else None

    @cached_property
    def polygon_boxes(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """``(lower, upper)`` corners of each polygon's bounding box, in the order of :attr:`polygons`."""
        return tuple((np.min(p._v, axis=0), np.max(p._v, axis=0)) for p in self.polygons)

    @cached_property
    def polygon_table(self) -> PolygonTable | None:
        """All polygons' edges in one padded table (``None`` without polygons), for the batched
        exact distances of :meth:`clearance`, :meth:`signed_distances` and :meth:`segment_clearance`."""
        return PolygonTable([p._v for p in self.polygons]) if self.polygons else None

    @cached_property
    def grids(self) -> tuple[OccupancyGrid, ...]:
        """The occupancy-grid obstacles, in file order."""
        return tuple(o for o in self.obstacles if isinstance(o, OccupancyGrid))

    @cached_property
    def _grid_columns(self) -> np.ndarray:
        return np.array([k for k, o in enumerate(self.obstacles) if isinstance(o, OccupancyGrid)], dtype=int)

    @cached_property
    def _circle_columns(self) -> np.ndarray:
        return np.array([k for k, o in enumerate(self.obstacles) if isinstance(o, Circle)], dtype=int)

    @cached_property
    def _polygon_columns(self) -> np.ndarray:
        return np.array([k for k, o in enumerate(self.obstacles) if isinstance(o, Polygon)], dtype=int)

    @cached_property
    def depths(self) -> np.ndarray:
        """``(n_obstacles,)`` depth of each obstacle (radius for circles, inradius for polygons, largest
        inner distance for grids)."""
        return np.array([o.depth for o in self.obstacles], dtype=float)

    @property
    def size(self) -> float:
        """Length of the bounds' diagonal."""
        x0, y0, x1, y1 = self.bounds
        return float(np.hypot(x1 - x0, y1 - y0))

    @cached_property
    def _all_circles(self) -> bool:
        return len(self._circle_columns) == len(self.obstacles)

    def _circle_distances(self, points: np.ndarray) -> np.ndarray:
        # obstacle-major layout keeps numpy's inner loops long; the result is a transposed view
        c = self.circles
        flat = points.reshape(-1, 2)
        dx = flat[:, 0] - c[:, 0, None]
        dy = flat[:, 1] - c[:, 1, None]
        dx *= dx
        dy *= dy
        dx += dy
        np.sqrt(dx, out=dx)
        dx -= c[:, 2, None]
        return dx.T.reshape(points.shape[:-1] + (len(c),))

    def signed_distances(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of ``points`` ``(..., 2)`` to every obstacle, shape ``(..., n_obstacles)``."""
        points = np.asarray(points, dtype=float)
        if self._all_circles:
            return self._circle_distances(points)
        out = np.empty(points.shape[:-1] + (len(self.obstacles),))
        if len(self._circle_columns):
            out[..., self._circle_columns] = self._circle_distances(points)
        if self.polygons:
            flat = points.reshape(-1, 2)
            cols = np.empty((len(flat), len(self.polygons)))
            step = max(1, _BLOCK // (len(self.polygons) * self.polygon_table.ax.shape[1]))
            for i in range(0, len(flat), step):
                cols[i : i + step] = self.polygon_table.point_signed_all(flat[i : i + step])
            out[..., self._polygon_columns] = cols.reshape(points.shape[:-1] + (len(self.polygons),))
        for col, grid in zip(self._grid_columns, self.grids):
            out[..., col] = grid.signed_distance(points)
        return out

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of ``points`` ``(..., 2)`` to the nearest obstacle surface, shape ``(...)``.

        ``inf`` where the world has no obstacles. The minimum over :meth:`signed_distances`; polygons
        are measured only where their bounding box may be nearer than the nearest obstacle (see
        :mod:`hybridplan.geometry.polygon_table`), so the value is the same.
        """
        points = np.asarray(points, dtype=float)
        if not self.obstacles:
            return np.full(points.shape[:-1], np.inf)
        if self._all_circles:
            return np.min(self._circle_distances(points), axis=-1)
        flat = points.reshape(-1, 2)
        out = np.full(len(flat), np.inf)
        if len(self._circle_columns):
            out = np.min(self._circle_distances(flat), axis=-1)
        if self.polygons:
            tab = self.polygon_table
            step = max(1, _BLOCK // len(tab))
            for i0 in range(0, len(flat), step):
                p = flat[i0 : i0 + step]
                screened_min(tab.point_gaps(p), out[i0 : i0 + step], lambda i, k: tab.point_signed(p[i], k),
                             _BLOCK // tab.ax.shape[1])
        for grid in self.grids:
            out = np.minimum(out, grid.signed_distance(flat))
        return out.reshape(points.shape[:-1])

    def bounds_margin(self, points: np.ndarray) -> np.ndarray:
        """Distance of ``points`` ``(..., 2)`` to the nearest side of the bounds (negative outside)."""
        points = np.asarray(points, dtype=float)
        x0, y0, x1, y1 = self.bounds
        return np.minimum(
            np.minimum(points[..., 0] - x0, x1 - points[..., 0]),
            np.minimum(points[..., 1] - y0, y1 - points[..., 1]),
        )

    def segment_clearance(self, a: np.ndarray, b: np.ndarray, *, floor: float | None = None) -> np.ndarray:
        """Exact minimum signed distance from segments ``[a, b]`` ``(..., 2)`` to any obstacle.

        ``inf`` where the world has no obstacles. The minimum over the obstacles of their own
        ``segment_distance``: polygons are measured all at once (:mod:`hybridplan.geometry.polygon_table`)
        and, like grids, only for the segments whose bounding box may be nearer to theirs than the
        nearest obstacle so far, or meets it (a contact found first must not hide an obstacle the
        segment enters).

        With ``floor`` the caller only asks which segments come closer than ``floor``: a value
        below it is then only known to be below it, so the costly contact-or-depth test of a
        segment that meets or enters a polygon is skipped where the answer is already known (with
        ``floor > 0`` every such segment gets 0; otherwise one with an end deeper than ``-floor``
        inside gets that end's signed distance). Every value at or above ``floor`` is exact.
        """
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        shape = np.broadcast_shapes(a.shape, b.shape)[:-1]
        out = np.full(shape, np.inf)
        if len(self.circles):
            out = np.minimum(out, self._circle_segment_min(a, b, shape))
        if not (self.polygons or self.grids):
            return out
        a2 = np.broadcast_to(a, shape + (2,)).reshape(-1, 2)
        b2 = np.broadcast_to(b, shape + (2,)).reshape(-1, 2)
        flat = out.reshape(-1).copy()
        seg_lo, seg_hi = np.minimum(a2, b2), np.maximum(a2, b2)
        if self.polygons:
            self._polygon_segment_min(a2, b2, flat, floor)
        for g in self.grids:
            lo, hi = np.array(g.extent[:2]), np.array(g.extent[2:])
            # the gap between the boxes bounds the distance from below: where it is no smaller than
            # the nearest obstacle so far this one cannot be the nearest, and the minimum stays exact;
            # where it is 0 the grid may be entered, which a contact (0) found so far must not hide
            gap = np.hypot(*np.maximum(0.0, np.maximum(lo - seg_hi, seg_lo - hi)).T)
            near = np.flatnonzero((gap < flat) | (gap <= 0.0))
            if len(near):
                flat[near] = np.minimum(flat[near], g.segment_distance(a2[near], b2[near], floor=floor))
        return flat.reshape(shape)

    def _circle_segment_min(self, a: np.ndarray, b: np.ndarray, shape: tuple) -> np.ndarray:
        """Exact minimum over the circles of ``|centre - segment| - r``, shape ``shape``.

        Up to :data:`_CIRCLE_TREE_MIN` circles every pair is measured. Beyond, the circle nearest a
        segment's midpoint ``m`` gives an upper bound ``u`` of the minimum, and a circle attaining it
        has ``|centre - m| <= u + r_max + h`` (``h`` the half-length): only the circles of that ball
        (:attr:`circle_tree`) are measured, with the same pairwise arithmetic, so the minimum is the
        same number.
        """
        c = self.circles
        if len(c) < _CIRCLE_TREE_MIN:
            return (point_segment_distance(c[:, :2], a[..., None, :], b[..., None, :]) - c[:, 2]).min(axis=-1)
        a2 = np.broadcast_to(a, shape + (2,)).reshape(-1, 2)
        b2 = np.broadcast_to(b, shape + (2,)).reshape(-1, 2)
        mid = 0.5 * (a2 + b2)
        half = 0.5 * np.hypot(*(b2 - a2).T)
        _, near = self.circle_tree.query(mid)
        out = point_segment_distance(c[near, :2], a2, b2) - c[near, 2]
        radius = (out + float(c[:, 2].max()) + half) * (1.0 + 1e-9) + 1e-12 * self.size
        lists = self.circle_tree.query_ball_point(mid, radius, return_sorted=False)
        counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
        if counts.sum():
            own = np.repeat(np.arange(len(mid)), counts)
            idx = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if len(x)])
            d = point_segment_distance(c[idx, :2], a2[own], b2[own]) - c[idx, 2]
            np.minimum.at(out, own, d)
        return out.reshape(shape)

    def _polygon_segment_min(self, a: np.ndarray, b: np.ndarray, out: np.ndarray, floor: float | None = None) -> None:
        """``out = min(out, distance to the nearest polygon)`` for segments ``[a, b]`` ``(n, 2)``, in
        place: :meth:`Polygon.segment_distance` of every (segment, polygon) pair that screening keeps,
        all polygons in one pass (for ``floor`` see :meth:`segment_clearance`)."""
        tab = self.polygon_table
        step = max(1, _BLOCK // len(tab))
        for i0 in range(0, len(a), step):
            sa, sb = a[i0 : i0 + step], b[i0 : i0 + step]
            screened_min(tab.segment_gaps(sa, sb), out[i0 : i0 + step],
                         lambda i, k: self._segment_pairs(tab, sa[i], sb[i], k, floor),
                         max(1, _BLOCK // (4 * tab.ax.shape[1])))

    @staticmethod
    def _segment_pairs(tab: PolygonTable, a: np.ndarray, b: np.ndarray, k: np.ndarray, floor: float | None):
        """:meth:`Polygon.segment_distance` of segments ``[a, b]`` ``(m, 2)`` to polygons ``k`` ``(m,)``."""
        dist, inside = tab.segment_unsigned(a, b, k)
        # a segment meeting the boundary or with an end inside: contact (0) or entering (< 0),
        # told apart by cutting it where it meets the boundary and sampling the pieces
        bad = (dist <= 0.0) | inside
        if floor is not None and floor > 0.0:
            dist[bad] = 0.0
            return dist
        if floor is not None and np.any(inside):
            # an end inside, deeper than -floor: a point of the segment below the floor
            sel = np.flatnonzero(inside)
            ends = np.minimum(tab.point_signed(a[sel], k[sel]), tab.point_signed(b[sel], k[sel]))
            deep = ends < floor
            dist[sel[deep]] = ends[deep]
            bad[sel[deep]] = False
        sel = np.flatnonzero(bad)
        for j in range(0, len(sel), _DEPTH_BLOCK):
            sj = sel[j : j + _DEPTH_BLOCK]
            dist[sj] = tab.crossing_depth(a[sj], b[sj], k[sj])
        return dist

    def polyline_clearance(self, path: np.ndarray) -> float:
        """Exact minimum signed distance from a polyline ``(n, 2)`` to any obstacle."""
        path = np.asarray(path, dtype=float)
        if len(path) == 1:
            return float(self.clearance(path).min())
        return float(np.min(self.segment_clearance(path[:-1], path[1:])))

    def to_dicts(self) -> list[dict]:
        return [o.to_dict() for o in self.obstacles]
