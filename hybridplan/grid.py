"""Occupancy-grid obstacles: ROS map_server maps, MovingAI benchmark maps and numpy arrays.

Conventions
-----------
* ``OccupancyGrid.occupied`` is a boolean array of shape ``(ny, nx)``: **row ``i`` is the ``i``-th row
  of cells counted from the bottom** (increasing world ``y``), column ``j`` the ``j``-th from the left
  (increasing world ``x``). Images store their top row first, so the loaders flip them.
* ``origin = (x0, y0)`` is the world position of the **lower-left corner of cell (0, 0)** (ROS
  map_server's ``origin``: the pose of the lower-left pixel; a non-zero yaw is rejected). Cell
  ``(i, j)`` is the closed square ``[x0 + j r, x0 + (j + 1) r] x [y0 + i r, y0 + (i + 1) r]`` with
  ``r = resolution`` (metres per cell); its centre is ``(x0 + (j + 0.5) r, y0 + (i + 0.5) r)``.
* The obstacle is the union of the occupied squares. Everything outside the grid is free.

Distances
---------
:meth:`OccupancyGrid.signed_distance` and :meth:`OccupancyGrid.segment_distance` are **exact** with
respect to the union of occupied squares (positive outside, negative inside = minus the distance to
the free region), so the grid is a first-class obstacle for the continuous-curve certificate: the
signed distance is 1-Lipschitz. The nearest point of the union to an outside point always lies on a
*boundary* occupied cell (one with a free 4-neighbour), so only those are searched, with a KD-tree
over their centres; inside points are measured against the free cells that touch an occupied one
(the grid is padded with one ring of free cells, since the outside is free).

:meth:`OccupancyGrid.smooth_distance` is an *approximate* field for optimisers, interpolated from the
Euclidean distance transform sampled at cell centres (see :meth:`OccupancyGrid.field` for its error
bound).

File formats
------------
* ROS map_server YAML (``image``, ``resolution``, ``origin``, ``negate``, ``occupied_thresh``,
  ``free_thresh``, ``mode``) with a PGM (P5 binary or P2 ASCII, 8 or 16 bit) or PNG image. A pixel
  ``x`` in ``[0, 255]`` has occupancy ``p = (255 - x) / 255`` (``x / 255`` with ``negate: 1``); it is
  occupied if ``p > occupied_thresh``, free if ``p < free_thresh`` and *unknown* otherwise. **Unknown
  cells are treated as occupied** (the robot must not plan through unexplored space). ``mode: scale``
  gives the same boolean map as ``trinary`` (its intermediate values are unknown cells); with
  ``mode: raw`` the pixel value is the occupancy in percent (``0`` free, ``100`` occupied, above 100
  unknown) and the thresholds apply to ``value / 100``. Colour images are averaged over their colour
  channels; in ``scale`` mode a fully transparent pixel is unknown.
* MovingAI ``.map`` (``type octile``): ``.``, ``G`` and ``S`` (swamp) are passable; ``@``, ``O``,
  ``T`` and ``W`` (water, which MovingAI robots cannot enter from land) are obstacles. Resolution 1,
  origin ``(0, 0)``; the file's first row is the top of the map, so MovingAI cell ``(x, y)`` (column
  ``x``, file row ``y`` counted downwards) has its centre at world ``(x + 0.5, H - y - 0.5)``.
* MovingAI ``.scen`` (version 1): one query per line; see :func:`load_movingai_scen`.
"""

from __future__ import annotations

import hashlib
import math
import re
import struct
import zlib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .errors import ScenarioError

__all__ = [
    "OccupancyGrid",
    "MovingAIQuery",
    "MOVINGAI_REFERENCE_KIND",
    "load_map",
    "load_ros_map",
    "load_movingai_map",
    "load_movingai_scen",
    "save_ros_map",
    "rasterize",
    "read_pgm",
    "write_pgm",
    "write_png",
    "parse_map_yaml",
    "SMOOTH_CENTRE_ERROR",
    "SMOOTH_LINEAR_ERROR",
    "SMOOTH_CUBIC_ERROR",
    "example_map_names",
    "load_example",
]

_SQRT2 = math.sqrt(2.0)

#: ``Scenario.reference_kind`` of the scenarios :func:`load_movingai_scen` makes
MOVINGAI_REFERENCE_KIND = "movingai 8-connected grid length"

#: bound, in cells, on ``|field - signed_distance|`` at the cell centres: ``(sqrt(2) - 1) / 2``
SMOOTH_CENTRE_ERROR = (_SQRT2 - 1.0) / 2.0
#: bound, in cells, on ``|smooth_distance(method="linear") - signed_distance|`` everywhere in the field
SMOOTH_LINEAR_ERROR = SMOOTH_CENTRE_ERROR + 1.0 / _SQRT2
#: bound, in cells, on ``|smooth_distance(method="cubic") - signed_distance|`` everywhere in the field.
#: Not a theorem: the interpolating spline overshoots at the field's kinks; the largest error seen on
#: the example maps and on random grids is 0.6 cells (bilinear: 0.5), so 1 cell is stated with a margin
#: and checked by the tests.
SMOOTH_CUBIC_ERROR = 1.0

#: MovingAI terrain: passable characters (everything else listed in the format is an obstacle)
_MOVINGAI_FREE = frozenset(".GS")
_MOVINGAI_BLOCKED = frozenset("@OTW")


# ------------------------------------------------------------------------------------------------
# small geometry kernels (independent of world.py, which imports this module)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    apx, apy = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]
    denom = abx * abx + aby * aby
    t = np.clip((apx * abx + apy * aby) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    return np.hypot(apx - t * abx, apy - t * aby)


def _point_square_distance(p: np.ndarray, c: np.ndarray, h: float) -> np.ndarray:
    """Distance from points ``p`` to the closed squares of centres ``c`` and half-side ``h`` (broadcast)."""
    q = np.maximum(np.abs(p - c) - h, 0.0)
    return np.hypot(q[..., 0], q[..., 1])


def _segment_square_distance(pa: np.ndarray, pb: np.ndarray, c: np.ndarray, h: float) -> np.ndarray:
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
    dist = np.minimum(_point_square_distance(pa, c, h), _point_square_distance(pb, c, h))
    corners = c[:, None, :] + np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    dist = np.minimum(dist, _point_segment_distance(corners, pa[:, None, :], pb[:, None, :]).min(axis=1))
    return np.where(hit, 0.0, dist)


def _four_neighbour_differs(occ: np.ndarray) -> np.ndarray:
    """Cells of ``occ`` (2-D bool) with a 4-neighbour of the other value (the array edge excluded)."""
    out = np.zeros_like(occ)
    out[1:, :] |= occ[1:, :] != occ[:-1, :]
    out[:-1, :] |= occ[:-1, :] != occ[1:, :]
    out[:, 1:] |= occ[:, 1:] != occ[:, :-1]
    out[:, :-1] |= occ[:, :-1] != occ[:, 1:]
    return out


# ------------------------------------------------------------------------------------------------
# the obstacle


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """An obstacle made of the occupied cells of a regular grid (each an axis-aligned square).

    Parameters
    ----------
    occupied : ndarray of bool, shape (ny, nx)
        ``occupied[i, j]`` is cell ``(i, j)``: row ``i`` counted from the **bottom** (world ``y``
        increasing), column ``j`` from the left. Stored as a read-only copy.
    resolution : float
        Side of a cell, metres (> 0).
    origin : tuple of float, default (0, 0)
        World ``(x, y)`` of the lower-left corner of cell ``(0, 0)``, metres.
    source : str, optional
        The map path as written in the scenario (kept for :meth:`to_dict`; relative paths are
        relative to the scenario file's folder).
    path : Path, optional
        The resolved map file (informational; not compared).

    Notes
    -----
    Equality and hashing use the occupancy, resolution and origin (not ``source``), so scenarios
    holding grids can be cached. Distances are exact; see the module docstring.
    """

    occupied: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)
    source: str | None = None
    path: Path | None = field(default=None, repr=False)

    def __post_init__(self):
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.shape[0] < 1 or occ.shape[1] < 1:
            raise ScenarioError("occupied", "a non-empty 2-D array", getattr(occ, "shape", occ))
        if occ.dtype != bool:
            if not np.issubdtype(occ.dtype, np.number) or not np.all(np.isfinite(occ)):
                raise ScenarioError("occupied", "a boolean (or 0/1) array", occ.dtype)
            occ = occ != 0
        occ = np.array(occ, dtype=bool, order="C")
        occ.flags.writeable = False
        object.__setattr__(self, "occupied", occ)
        r = self.resolution
        if isinstance(r, bool) or not isinstance(r, (int, float, np.integer, np.floating)) or not math.isfinite(r) or r <= 0:
            raise ScenarioError("resolution", "a finite number > 0 (metres per cell)", r)
        object.__setattr__(self, "resolution", float(r))
        o = self.origin
        if isinstance(o, (str, bytes)) or not hasattr(o, "__len__") or len(o) != 2:
            raise ScenarioError("origin", "a point [x, y]", o)
        try:
            ox, oy = float(o[0]), float(o[1])
        except (TypeError, ValueError):
            raise ScenarioError("origin", "a point [x, y] of numbers", o) from None
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise ScenarioError("origin", "finite numbers", o)
        object.__setattr__(self, "origin", (ox, oy))

    # -- construction ------------------------------------------------------------------------------
    @classmethod
    def from_array(cls, occupied: Any, resolution: float, origin: Sequence[float] = (0.0, 0.0), *,
                   top_down: bool = False, source: str | None = None) -> "OccupancyGrid":
        """A grid from an array of occupancy.

        Parameters
        ----------
        occupied : array_like, shape (ny, nx)
            Boolean (or non-zero = occupied). Row 0 is the bottom row, unless ``top_down``.
        resolution : float
            Metres per cell.
        origin : (x, y)
            Lower-left corner of the bottom-left cell, metres.
        top_down : bool
            Row 0 of ``occupied`` is the *top* row (image order); it is flipped.
        source : str, optional
            Map path for :meth:`to_dict`.
        """
        occ = np.asarray(occupied)
        if top_down and occ.ndim == 2:
            occ = occ[::-1]
        return cls(occ, resolution, tuple(origin), source)

    # -- basic properties --------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``: rows and columns."""
        return self.occupied.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the grid, metres."""
        ny, nx = self.shape
        x0, y0 = self.origin
        return (x0, y0, x0 + nx * self.resolution, y0 + ny * self.resolution)

    @cached_property
    def n_occupied(self) -> int:
        """Number of occupied cells."""
        return int(np.count_nonzero(self.occupied))

    def cell_centers(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """World centres ``(k, 2)`` of cells ``(rows[k], cols[k])`` (any integers, also outside the grid)."""
        x0, y0 = self.origin
        r = self.resolution
        return np.stack([x0 + (np.asarray(cols) + 0.5) * r, y0 + (np.asarray(rows) + 0.5) * r], axis=-1)

    def cell_index(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column (integers, possibly outside the grid) of the cell containing each point."""
        p = np.asarray(points, dtype=float)
        x0, y0 = self.origin
        cols = np.floor((p[..., 0] - x0) / self.resolution).astype(np.int64)
        rows = np.floor((p[..., 1] - y0) / self.resolution).astype(np.int64)
        return rows, cols

    def is_occupied(self, points: np.ndarray) -> np.ndarray:
        """Whether each point ``(..., 2)`` lies in an occupied cell, shape ``(...)`` (False outside the grid).

        A point on the edge between cells belongs to the cell above / to the right.
        """
        rows, cols = self.cell_index(points)
        ny, nx = self.shape
        ok = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
        out = np.zeros(rows.shape, dtype=bool)
        out[ok] = self.occupied[rows[ok], cols[ok]]
        return out

    # -- equality ----------------------------------------------------------------------------------
    @cached_property
    def _digest(self) -> bytes:
        h = hashlib.blake2b(digest_size=16)
        h.update(struct.pack("<qq", *self.shape))
        h.update(np.packbits(self.occupied).tobytes())
        return h.digest()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, OccupancyGrid):
            return NotImplemented
        return (self.resolution == other.resolution and self.origin == other.origin
                and self.shape == other.shape and self._digest == other._digest
                and bool(np.array_equal(self.occupied, other.occupied)))

    def __hash__(self) -> int:
        return hash((self.resolution, self.origin, self._digest))

    def __repr__(self) -> str:
        return (f"OccupancyGrid(shape={self.shape}, resolution={self.resolution:g}, origin={self.origin}, "
                f"n_occupied={self.n_occupied}, source={self.source!r})")

    # -- exact distance ----------------------------------------------------------------------------
    @cached_property
    def _occ_boundary(self) -> np.ndarray:
        """Centres ``(k, 2)`` of the occupied cells with a free 4-neighbour (outside the grid is free)."""
        occ = np.pad(self.occupied, 1, constant_values=False)
        rows, cols = np.nonzero(occ & _four_neighbour_differs(occ))
        return self.cell_centers(rows - 1, cols - 1)

    @cached_property
    def _free_boundary(self) -> np.ndarray:
        """Centres ``(k, 2)`` of free cells (grid padded with one free ring) with an occupied 4-neighbour."""
        occ = np.pad(self.occupied, 1, constant_values=False)
        rows, cols = np.nonzero(~occ & _four_neighbour_differs(occ))
        return self.cell_centers(rows - 1, cols - 1)

    @cached_property
    def _occ_tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self._occ_boundary) if len(self._occ_boundary) else None

    @cached_property
    def _free_tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self._free_boundary) if len(self._free_boundary) else None

    def _nearest_square(self, pts: np.ndarray, tree, centres: np.ndarray) -> np.ndarray:
        """Exact ``min`` over the squares of ``centres`` of the distance to ``pts`` ``(m, 2)``, shape ``(m,)``.

        With ``D`` the nearest centre's distance, the nearest square is within ``u = max(D - h, 0)``
        (the disk of radius ``h`` about a centre lies in its square) and a square whose centre is
        farther than ``u + h sqrt(2)`` is farther than ``u``: those centres are the candidates. The
        ``k`` nearest are taken, with ``k`` grown where the ``k``-th is still a candidate.
        """
        m = len(pts)
        out = np.empty(m)
        if m == 0:
            return out
        n = len(centres)
        h = 0.5 * self.resolution
        rad = h * _SQRT2
        todo = np.arange(m)
        k = min(8, n)
        while len(todo):
            p = pts[todo]
            d, idx = tree.query(p, k=k)
            if k == 1:
                d, idx = d[:, None], idx[:, None]
            u = np.maximum(d[:, 0] - h, 0.0)
            exact = _point_square_distance(p[:, None, :], centres[idx], h)
            # entries beyond the candidate radius are farther than u, so including them is harmless
            out[todo] = exact.min(axis=1)
            more = (d[:, -1] <= u + rad) & (k < n)
            todo = todo[more]
            k = min(4 * k, n)
        return out

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distance from ``points`` ``(..., 2)`` to the union of occupied cells, shape ``(...)``.

        Positive outside, negative inside (minus the distance to the free region), metres. ``inf``
        when no cell is occupied. 1-Lipschitz.
        """
        p = np.asarray(points, dtype=float)
        shape = p.shape[:-1]
        flat = p.reshape(-1, 2)
        if self._occ_tree is None:
            return np.full(shape, np.inf)
        inside = self.is_occupied(flat)
        out = np.empty(len(flat))
        out_idx = np.flatnonzero(~inside)
        in_idx = np.flatnonzero(inside)
        if len(out_idx):
            out[out_idx] = self._nearest_square(flat[out_idx], self._occ_tree, self._occ_boundary)
        if len(in_idx):
            out[in_idx] = -self._nearest_square(flat[in_idx], self._free_tree, self._free_boundary)
        return out.reshape(shape)

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Exact minimum signed distance over segments ``[a, b]`` ``(..., 2)``, shape ``(...)``, metres.

        A segment that meets occupied cells without entering the interior of their union (it
        touches a corner, runs along an edge) has distance exactly 0: contact, not collision. Where
        it enters, the value is negative: the segment is cut at every grid line it crosses, and the
        deepest of three points inside each piece gives the depth (each piece lies in one closed cell, so it is
        wholly inside or wholly outside the interior; the sign is exact, the depth a lower bound).

        Each segment is cut into pieces of at most 4 cells; a piece with midpoint ``m`` and
        half-length ``l`` whose ends and midpoint are at least ``u > 0`` from the obstacle can only be
        nearest to boundary cells whose centre is within ``u + l + h sqrt(2)`` of ``m`` (a ball query
        of the KD-tree); the segment-to-square distance of those is exact.
        """
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        shape = np.broadcast_shapes(a.shape, b.shape)[:-1]
        a = np.broadcast_to(a, shape + (2,)).reshape(-1, 2)
        b = np.broadcast_to(b, shape + (2,)).reshape(-1, 2)
        n = len(a)
        if self._occ_tree is None:
            return np.full(shape, np.inf)
        if n == 0:
            return np.zeros(shape)
        res = self.resolution
        h = 0.5 * res
        seg_len = np.hypot(*(b - a).T)
        n_pieces = np.maximum(1, np.ceil(seg_len / (4.0 * res))).astype(np.int64)
        seg_of = np.repeat(np.arange(n), n_pieces)
        first = np.concatenate([[0], np.cumsum(n_pieces)[:-1]])
        k = np.arange(len(seg_of)) - first[seg_of]
        step = (b - a)[seg_of] / n_pieces[seg_of, None]
        pa = a[seg_of] + k[:, None] * step
        pb = pa + step
        last = k == n_pieces[seg_of] - 1
        pb[last] = b[seg_of[last]]
        pm = 0.5 * (pa + pb)
        sd = self.signed_distance(np.concatenate([pa, pb, pm]))
        P = len(pa)
        ub = np.minimum(np.minimum(sd[:P], sd[P:2 * P]), sd[2 * P:])
        piece = ub.copy()
        free = np.flatnonzero(ub > 0)
        if len(free):
            half = 0.5 * np.hypot(*(pb[free] - pa[free]).T)
            radius = ub[free] + half + h * _SQRT2 + 1e-9 * res
            lists = self._occ_tree.query_ball_point(pm[free], radius, return_sorted=False)
            counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
            if counts.sum():
                cells = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists if len(x)])
                owner = np.repeat(free, counts)
                dist = _segment_square_distance(pa[owner], pb[owner], self._occ_boundary[cells], h)
                np.minimum.at(piece, owner, dist)
        seg = np.minimum.reduceat(piece, first)
        bad = np.flatnonzero(seg <= 0.0)
        for k in bad:
            seg[k] = self._crossing_depth(a[k], b[k])
        return seg.reshape(shape)

    def _crossing_depth(self, a: np.ndarray, b: np.ndarray) -> float:
        """0 when the segment only touches the occupied cells, else minus its deepest piece's depth."""
        d = b - a
        ox, oy = self.origin
        r = self.resolution
        ts = [np.array([0.0, 1.0])]
        for axis, o in ((0, ox), (1, oy)):
            if d[axis] != 0.0:
                k0, k1 = sorted(((a[axis] - o) / r, (b[axis] - o) / r))
                lines = o + r * np.arange(np.ceil(k0), np.floor(k1) + 1)
                ts.append((lines - a[axis]) / d[axis])
        t = np.unique(np.clip(np.concatenate(ts), 0.0, 1.0))
        if len(t) < 2:
            t = np.array([0.0, 1.0])
        mid = (t[:-1, None] + (t[1:] - t[:-1])[:, None] * np.array([0.25, 0.5, 0.75])).ravel()
        sd = self.signed_distance(a + mid[:, None] * d)
        deepest = float(sd.min())
        return deepest if deepest < 0 else 0.0

    @cached_property
    def depth(self) -> float:
        """Largest inner distance (``max -signed_distance``), metres (>= ``res / 2``).

        Used to normalise penetration in the seed cost, as a circle's radius is. Taken over the
        half-cell lattice (cell centres, corners and edge midpoints) of the cells deepest by the
        distance transform; within ``res / (2 sqrt 2)`` of the supremum (the distance is
        1-Lipschitz), and exact for rectangular blocks.
        """
        from scipy.ndimage import distance_transform_edt

        h = 0.5 * self.resolution
        if self.n_occupied == 0:
            return h
        occ = np.pad(self.occupied, 1, constant_values=False)
        edt = distance_transform_edt(occ) * self.resolution
        # the exact inner distance of a centre at EDT distance D lies in [D - h sqrt2, D - h], and the
        # supremum is within h sqrt2 of a centre: the deepest point lies in a cell with D >= max - 2 h sqrt2
        cand = edt >= edt.max() - 2.0 * _SQRT2 * h - 1e-12
        rows, cols = np.nonzero(cand)
        centres = self.cell_centers(rows - 1, cols - 1)
        offsets = np.array([[dx, dy] for dx in (-h, 0.0, h) for dy in (-h, 0.0, h)])
        pts = (centres[:, None, :] + offsets).reshape(-1, 2)
        return float(max(h, -self.signed_distance(pts).min()))

    # -- smooth field ------------------------------------------------------------------------------
    def _window(self, bounds) -> tuple[int, int, int, int]:
        """Cell-index window ``[c0, c1) x [r0, r1)`` of the field (see :meth:`field`)."""
        ny, nx = self.shape
        margin = 4
        pad = max(16, int(math.ceil(0.25 * max(nx, ny))))
        if bounds is None:
            return -margin, nx + margin, -margin, ny + margin
        x0, y0 = self.origin
        r = self.resolution
        bx0, by0, bx1, by1 = (float(v) for v in bounds)
        c0 = max(-pad, int(math.floor((bx0 - x0) / r)) - margin)
        c1 = min(nx + pad, int(math.ceil((bx1 - x0) / r)) + margin)
        r0 = max(-pad, int(math.floor((by0 - y0) / r)) - margin)
        r1 = min(ny + pad, int(math.ceil((by1 - y0) / r)) + margin)
        if c1 - c0 < 4 or r1 - r0 < 4:  # the bounds miss the grid: the field of the grid itself
            return -margin, nx + margin, -margin, ny + margin
        return c0, c1, r0, r1

    @cached_property
    def _field_cache(self) -> dict:
        return {}

    def field(self, bounds: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sampled signed distance field for optimisers: ``(xs, ys, values)``.

        Parameters
        ----------
        bounds : (xmin, ymin, xmax, ymax), optional
            Region to cover (a scenario's bounds). The field covers it grown by 4 cells, clipped to
            the grid grown by ``max(16 cells, 25 %)`` (beyond that use the exact distance, which is far
            from the cells there); without bounds it covers the grid grown by 4 cells.

        Returns
        -------
        xs : ndarray (nx_f,)
            Increasing x of the sample columns (cell centres, spacing ``resolution``), metres.
        ys : ndarray (ny_f,)
            Increasing y of the sample rows, metres.
        values : ndarray (nx_f, ny_f)
            ``values[ix, iy]`` at ``(xs[ix], ys[iy])``: the Euclidean distance transform between cell
            centres (``scipy.ndimage.distance_transform_edt``) minus half a cell, negated inside.

        Notes
        -----
        Error bound (``r`` the resolution): at the sample points
        ``|values - signed_distance| <= (sqrt(2) - 1) / 2 * r ~= 0.207 r`` (``values`` is an
        upper bound outside and a lower bound inside). Bilinear interpolation of a 1-Lipschitz
        function errs by at most ``r / sqrt(2)``, so the bilinear field is within ``0.914 r`` of the
        exact distance (:data:`SMOOTH_LINEAR_ERROR`, a proved bound). The interpolating cubic spline
        (what ``casadi.interpolant(..., "bspline", ...)`` and ``smooth_distance`` build) overshoots a
        little at the field's kinks: observed <= 0.6 r, stated as :data:`SMOOTH_CUBIC_ERROR` ``= 1.0 r``. An optimiser that
        constrains ``smooth >= clearance + r`` therefore keeps the exact clearance; the certificate
        always uses the exact distance.

        For CasADi: ``casadi.interpolant("sdf", "bspline", [xs, ys], values.ravel(order="F"))``.
        """
        key = None if bounds is None else tuple(float(v) for v in bounds)
        hit = self._field_cache.get(("field", key))
        if hit is not None:
            return hit
        from scipy.ndimage import distance_transform_edt

        c0, c1, r0, r1 = self._window(bounds)
        ny, nx = self.shape
        # the distance transform must see every occupied cell and the free ring around the grid
        u0, u1 = min(c0, -1), max(c1, nx + 1)
        v0, v1 = min(r0, -1), max(r1, ny + 1)
        big = np.zeros((v1 - v0, u1 - u0), dtype=bool)
        big[-v0:-v0 + ny, -u0:-u0 + nx] = self.occupied
        res = self.resolution
        h = 0.5 * res
        if self.n_occupied == 0:
            sd = np.full(big.shape, 10.0 * res * math.hypot(*big.shape))
        else:
            outside = distance_transform_edt(~big) * res - h
            inside = distance_transform_edt(big) * res - h
            sd = np.where(big, -inside, outside)
        values = np.ascontiguousarray(sd[r0 - v0:r1 - v0, c0 - u0:c1 - u0].T)
        x0, y0 = self.origin
        xs = x0 + (np.arange(c0, c1) + 0.5) * res
        ys = y0 + (np.arange(r0, r1) + 0.5) * res
        for arr in (xs, ys, values):
            arr.flags.writeable = False
        out = (xs, ys, values)
        self._field_cache[("field", key)] = out
        return out

    def field_axes(self, bounds: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(xs, ys)`` of :meth:`field`."""
        xs, ys, _ = self.field(bounds)
        return xs, ys

    def field_values(self, bounds: Sequence[float] | None = None) -> np.ndarray:
        """``values`` ``(nx_f, ny_f)`` of :meth:`field`."""
        return self.field(bounds)[2]

    def _spline(self, bounds):
        key = None if bounds is None else tuple(float(v) for v in bounds)
        s = self._field_cache.get(("spline", key))
        if s is None:
            from scipy.interpolate import RectBivariateSpline

            xs, ys, values = self.field(bounds)
            s = RectBivariateSpline(xs, ys, values, kx=3, ky=3, s=0)
            self._field_cache[("spline", key)] = s
        return s

    def smooth_distance(self, points: np.ndarray, bounds: Sequence[float] | None = None, *,
                        method: str = "cubic") -> np.ndarray:
        """Interpolated signed distance at ``points`` ``(..., 2)``, shape ``(...)``, metres.

        Parameters
        ----------
        points : ndarray (..., 2)
        bounds : (xmin, ymin, xmax, ymax), optional
            The region the field covers (see :meth:`field`); points outside the field get the
            exact :meth:`signed_distance`.
        method : {"cubic", "linear"}
            ``"cubic"``: interpolating bicubic spline (C2; FITPACK). ``"linear"``: bilinear (fast,
            continuous, 1-Lipschitz up to the sampling error).

        Notes
        -----
        Within ``SMOOTH_CUBIC_ERROR * resolution`` (cubic) or ``SMOOTH_LINEAR_ERROR * resolution``
        (linear) of the exact signed distance; see :meth:`field`.
        """
        if method not in ("cubic", "linear"):
            raise ValueError(f"method: expected 'cubic' or 'linear', got {method!r}")
        p = np.asarray(points, dtype=float)
        shape = p.shape[:-1]
        flat = p.reshape(-1, 2)
        xs, ys, values = self.field(bounds)
        x, y = flat[:, 0], flat[:, 1]
        within = (x >= xs[0]) & (x <= xs[-1]) & (y >= ys[0]) & (y <= ys[-1])
        all_in = bool(within.all())
        xi, yi = (x, y) if all_in else (x[within], y[within])
        if method == "cubic":
            val = self._spline(bounds).ev(xi, yi)
        else:
            res = self.resolution
            fx = (xi - xs[0]) / res
            fy = (yi - ys[0]) / res
            ix = np.clip(np.floor(fx).astype(np.int64), 0, len(xs) - 2)
            iy = np.clip(np.floor(fy).astype(np.int64), 0, len(ys) - 2)
            tx = fx - ix
            ty = fy - iy
            v00 = values[ix, iy]
            v10 = values[ix + 1, iy]
            v01 = values[ix, iy + 1]
            v11 = values[ix + 1, iy + 1]
            val = (v00 * (1 - tx) + v10 * tx) * (1 - ty) + (v01 * (1 - tx) + v11 * tx) * ty
        if all_in:
            return np.asarray(val, dtype=float).reshape(shape)
        out = np.empty(len(flat))
        out[within] = val
        if (~within).any():
            out[~within] = self.signed_distance(flat[~within])
        return out.reshape(shape)

    # -- serialisation -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """``{"type": "occupancy_grid", "map": source, "resolved_map": path}``.

        ``map`` is the map path as written in the scenario (relative to the scenario file's folder).
        ``resolved_map`` (an extra key, present when the grid was loaded from a file) is the absolute
        path of the file that was read; :class:`~hybridplan.Scenario` falls back on it only when it
        has no folder to resolve a relative ``map`` against (e.g. a scenario dict sent to a worker
        process).

        Raises
        ------
        ScenarioError
            When the grid was not loaded from a file (save it with :func:`save_ros_map` and load
            that, or set ``source``).
        """
        if self.source is None:
            raise ScenarioError("map", "a grid loaded from a map file (save it with save_ros_map first)", None,
                                detail="this grid has no source path")
        out = {"type": "occupancy_grid", "map": str(self.source)}
        if self.path is not None:
            out["resolved_map"] = str(Path(self.path).resolve())
        return out

    def with_source(self, source: str | None, path: Path | None = None) -> "OccupancyGrid":
        """A copy with another ``source`` (and resolved ``path``)."""
        from dataclasses import replace

        return replace(self, source=source, path=path)


# ------------------------------------------------------------------------------------------------
# rasterisation


def rasterize(signed_distance: Callable[[np.ndarray], np.ndarray], bounds: Sequence[float], resolution: float,
              *, conservative: bool = True, source: str | None = None) -> OccupancyGrid:
    """An occupancy grid of a shape given by its signed distance (e.g. ``World.clearance``).

    Parameters
    ----------
    signed_distance : callable
        ``(..., 2) -> (...)``, negative inside the shape, 1-Lipschitz.
    bounds : (xmin, ymin, xmax, ymax)
        Region to rasterise; the grid's origin is its lower-left corner and it has
        ``ceil(width / resolution)`` columns (likewise rows).
    resolution : float
        Metres per cell.
    conservative : bool
        ``True``: a cell is occupied if its centre is within ``resolution / sqrt(2)`` of the shape,
        so every cell that meets the shape is occupied and the grid lies inside the shape grown by
        ``resolution * sqrt(2)``: ``sd_shape - res sqrt(2) <= sd_grid <= sd_shape`` (where the
        shape lies inside ``bounds``). ``False``: a cell is occupied if its centre is inside.
    """
    x0, y0, x1, y1 = (float(v) for v in bounds)
    nx = max(1, int(math.ceil((x1 - x0) / resolution - 1e-9)))
    ny = max(1, int(math.ceil((y1 - y0) / resolution - 1e-9)))
    xs = x0 + (np.arange(nx) + 0.5) * resolution
    ys = y0 + (np.arange(ny) + 0.5) * resolution
    centres = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1)  # (ny, nx, 2)
    sd = np.asarray(signed_distance(centres))
    limit = resolution / _SQRT2 if conservative else 0.0
    return OccupancyGrid(sd < limit if conservative else sd < 0.0, resolution, (x0, y0), source)


# ------------------------------------------------------------------------------------------------
# images


def _pgm_tokens(data: bytes, count: int, key: str) -> tuple[list[int], int]:
    """The first ``count`` header integers after the magic number, and the offset after them."""
    pos = 2
    out: list[int] = []
    n = len(data)
    while len(out) < count:
        while pos < n and data[pos:pos + 1].isspace():
            pos += 1
        if pos < n and data[pos:pos + 1] == b"#":
            while pos < n and data[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < n and data[pos:pos + 1].isdigit():
            pos += 1
        if start == pos:
            raise ScenarioError(key, "a PGM header (width, height, maxval)", data[:40], detail="truncated or malformed header")
        out.append(int(data[start:pos]))
    return out, pos


def read_pgm(path: str | Path, key: str = "image") -> tuple[np.ndarray, int]:
    """Read a PGM image (P5 binary or P2 ASCII; 8 or 16 bit).

    Returns
    -------
    image : ndarray of int, shape (height, width)
        Grey values, top row first (as stored).
    maxval : int
        The header's maximum grey value.
    """
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ScenarioError(key, "a readable PGM file", str(path), detail=exc.strerror) from None
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise ScenarioError(key, "a PGM image (P5 or P2)", data[:2], detail=str(path))
    (w, hgt, maxval), pos = _pgm_tokens(data, 3, key)
    if w <= 0 or hgt <= 0 or not (0 < maxval < 65536):
        raise ScenarioError(key, "a PGM with positive size and 0 < maxval < 65536", (w, hgt, maxval))
    if magic == b"P5":
        pos += 1  # the single whitespace after maxval
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        need = w * hgt * dtype.itemsize
        raw = data[pos:pos + need]
        if len(raw) < need:
            raise ScenarioError(key, f"{w}x{hgt} pixels of data", f"{len(raw)} bytes", detail=f"truncated PGM {path}")
        img = np.frombuffer(raw, dtype=dtype).reshape(hgt, w).astype(np.int64)
    else:
        text = re.sub(rb"#[^\n\r]*", b" ", data[pos:])
        try:
            vals = np.array(text.split(), dtype=np.int64)
        except ValueError:
            raise ScenarioError(key, "integer pixel values", str(path), detail="malformed P2 data") from None
        if len(vals) < w * hgt:
            raise ScenarioError(key, f"{w}x{hgt} pixel values", len(vals), detail=f"truncated PGM {path}")
        img = vals[: w * hgt].reshape(hgt, w)
    if img.min(initial=0) < 0 or img.max(initial=0) > maxval:
        raise ScenarioError(key, f"pixel values in [0, {maxval}]", (int(img.min()), int(img.max())))
    return img, maxval


def write_pgm(path: str | Path, image: np.ndarray) -> None:
    """Write an 8-bit grey image ``(height, width)`` (top row first) as binary PGM (P5)."""
    img = np.asarray(image)
    if img.ndim != 2 or img.min(initial=0) < 0 or img.max(initial=0) > 255:
        raise ValueError("image: expected a 2-D array of values in [0, 255]")
    header = f"P5\n# hybridplan\n{img.shape[1]} {img.shape[0]}\n255\n".encode()
    Path(path).write_bytes(header + np.ascontiguousarray(img, dtype=np.uint8).tobytes())


def write_png(path: str | Path, image: np.ndarray) -> None:
    """Write an 8-bit grey image ``(height, width)`` (top row first) as PNG (zlib, no extra dependency)."""
    img = np.ascontiguousarray(np.asarray(image), dtype=np.uint8)
    if img.ndim != 2:
        raise ValueError("image: expected a 2-D array")
    hgt, w = img.shape
    # filter type 1 (Sub) on every row: runs of equal grey become runs of zeros
    sub = img.copy()
    sub[:, 1:] = img[:, 1:] - img[:, :-1]
    raw = np.concatenate([np.ones((hgt, 1), np.uint8), sub], axis=1).tobytes()

    def chunk(tag: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, hgt, 8, 0, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    Path(path).write_bytes(png)


def _read_image(path: Path, key: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey values in ``[0, 255]`` (float, top row first) and the alpha channel in ``[0, 1]`` if any."""
    suffix = path.suffix.lower()
    if suffix in (".pgm", ".pnm"):
        img, maxval = read_pgm(path, key)
        return img.astype(float) * (255.0 / maxval), None
    if not path.is_file():
        raise ScenarioError(key, "an existing image file", str(path), detail="no such file")
    try:
        import matplotlib.image as mpimg

        arr = np.asarray(mpimg.imread(str(path)))
    except Exception as exc:  # noqa: BLE001 - any decoder failure is a bad file
        raise ScenarioError(key, "a readable PGM or PNG image", str(path), detail=str(exc)[:80]) from None
    if np.issubdtype(arr.dtype, np.floating):
        scale = 255.0  # matplotlib returns PNGs as floats in [0, 1]
    else:
        scale = 255.0 / float(np.iinfo(arr.dtype).max)
    alpha = None
    if arr.ndim == 3:
        if arr.shape[2] in (2, 4):
            alpha = arr[..., -1].astype(float) * (scale / 255.0)
            arr = arr[..., :-1]
        arr = arr.mean(axis=2)
    if arr.ndim != 2:
        raise ScenarioError(key, "a 2-D grey or colour image", arr.shape)
    return arr.astype(float) * scale, alpha


# ------------------------------------------------------------------------------------------------
# ROS map_server YAML


def _yaml_scalar(text: str) -> Any:
    s = text.strip()
    if len(s) >= 2 and s[0] == s[-1] and s[0] in "'\"":
        return s[1:-1]
    low = s.lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("null", "~", ""):
        return None
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        return s


def _strip_comment(line: str) -> str:
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i]
    return line


def parse_map_yaml(text: str, key: str = "map") -> dict:
    """Parse the flat YAML of a ROS map_server map (``key: value`` lines, ``[a, b, c]`` lists).

    PyYAML is used as a fallback for syntax beyond that, when it is installed.

    Raises
    ------
    ScenarioError
        Naming ``key`` and the offending line.
    """
    out: dict[str, Any] = {}
    bad: tuple[int, str] | None = None
    for n, raw_line in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw_line).strip()
        if not line or line == "---":
            continue
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_\-]*)\s*:\s*(.*)", line)
        if m is None:
            bad = (n, raw_line)
            break
        name, value = m.group(1), m.group(2).strip()
        if value.startswith("["):
            if not value.endswith("]"):
                bad = (n, raw_line)
                break
            inner = value[1:-1].strip()
            out[name] = [_yaml_scalar(v) for v in inner.split(",")] if inner else []
        else:
            out[name] = _yaml_scalar(value)
    if bad is not None:
        try:
            import yaml  # type: ignore[import-not-found]
        except ImportError:
            yaml = None
        if yaml is not None:
            try:
                data = yaml.safe_load(text)
            except Exception:  # noqa: BLE001
                data = None
            if isinstance(data, dict):
                return data
        raise ScenarioError(key, "a map_server YAML of 'key: value' lines", bad[1].strip(), detail=f"line {bad[0]}")
    return out


def _yaml_number(data: dict, name: str, key: str, default: Any = None, *, required: bool = False) -> float:
    if name not in data:
        if required:
            raise ScenarioError(f"{key}.{name}", "a value (required by map_server)", None, detail="missing key")
        return default
    v = data[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{key}.{name}", "a finite number", v)
    return float(v)


def load_ros_map(yaml_path: str | Path, key: str = "map", *, source: str | None = None) -> OccupancyGrid:
    """Load a ROS map_server map (YAML + PGM/PNG image).

    Parameters
    ----------
    yaml_path : path
        The YAML file; its ``image`` is relative to the YAML's folder.
    key : str
        Field name used in error messages (e.g. ``"obstacles[0].map"``); YAML keys are reported as
        ``key.resolution`` etc.
    source : str, optional
        The path to record for :meth:`OccupancyGrid.to_dict` (default: ``str(yaml_path)``).

    Notes
    -----
    Occupied: ``p > occupied_thresh``; free: ``p < free_thresh``; unknown (in between) counts as
    occupied. See the module docstring for ``negate`` and ``mode``.
    """
    yaml_path = Path(yaml_path)
    try:
        text = yaml_path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(key, "a readable map YAML file", str(yaml_path),
                            detail=getattr(exc, "strerror", None) or "not text") from None
    data = parse_map_yaml(text, key)
    if "image" not in data:
        raise ScenarioError(f"{key}.image", "an image file name (required by map_server)", None, detail="missing key")
    image = data["image"]
    if not isinstance(image, str) or not image:
        raise ScenarioError(f"{key}.image", "an image file name", image)
    res = _yaml_number(data, "resolution", key, required=True)
    if res <= 0:
        raise ScenarioError(f"{key}.resolution", "a number > 0 (metres per cell)", data["resolution"])
    if "origin" not in data:
        raise ScenarioError(f"{key}.origin", "[x, y, yaw] (required by map_server)", None, detail="missing key")
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) not in (2, 3) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in origin):
        raise ScenarioError(f"{key}.origin", "[x, y, yaw] of finite numbers", origin)
    if len(origin) == 3 and abs(float(origin[2])) > 1e-12:
        raise ScenarioError(f"{key}.origin", "a yaw of 0 (rotated maps are not supported)", origin)
    negate = data.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise ScenarioError(f"{key}.negate", "0 or 1", negate)
    occ_t = _yaml_number(data, "occupied_thresh", key, 0.65)
    free_t = _yaml_number(data, "free_thresh", key, 0.196)
    if not (0.0 <= free_t <= occ_t <= 1.0):
        raise ScenarioError(f"{key}.free_thresh", f"0 <= free_thresh <= occupied_thresh={occ_t:g} <= 1", free_t)
    mode = data.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise ScenarioError(f"{key}.mode", "'trinary', 'scale' or 'raw'", mode)
    img_path = Path(image)
    if not img_path.is_absolute():
        img_path = yaml_path.parent / img_path
    if not img_path.exists():
        raise ScenarioError(f"{key}.image", "an existing image file", str(img_path), detail="no such file")
    grey, alpha = _read_image(img_path, f"{key}.image")
    if mode == "raw":
        value = np.rint(grey)
        p = value / 100.0
        occupied = ~(p < free_t)
    else:
        p = grey / 255.0 if negate else (255.0 - grey) / 255.0
        occupied = ~(p < free_t)  # occupied (p > occupied_thresh) or unknown
        if mode == "scale" and alpha is not None:
            occupied |= alpha <= 0.0
    return OccupancyGrid(occupied[::-1], res, (float(origin[0]), float(origin[1])),
                         str(yaml_path) if source is None else source, yaml_path)


def save_ros_map(grid: OccupancyGrid, yaml_path: str | Path, *, image_format: str = "pgm") -> Path:
    """Write a grid as a ROS map_server map: ``<stem>.pgm`` (or ``.png``) next to the YAML.

    Occupied cells are black (0), free cells 254 (map_saver's values); the YAML has the grid's
    ``resolution`` and ``origin`` (yaw 0), ``negate: 0``, ``occupied_thresh: 0.65`` and
    ``free_thresh: 0.196``. Returns the image path.
    """
    if image_format not in ("pgm", "png"):
        raise ValueError(f"image_format: expected 'pgm' or 'png', got {image_format!r}")
    yaml_path = Path(yaml_path)
    img_path = yaml_path.with_suffix("." + image_format)
    img = np.where(grid.occupied[::-1], 0, 254).astype(np.uint8)
    (write_pgm if image_format == "pgm" else write_png)(img_path, img)
    x0, y0 = grid.origin
    yaml_path.write_text(
        f"image: {img_path.name}\n"
        f"resolution: {grid.resolution!r}\n"
        f"origin: [{x0!r}, {y0!r}, 0.0]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
        "mode: trinary\n"
    )
    return img_path


# ------------------------------------------------------------------------------------------------
# MovingAI


def _text_lines(path: Path, key: str, expected: str) -> list[str]:
    """The lines of a text file; an unreadable or binary file is a :class:`ScenarioError` on ``key``."""
    try:
        return path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(key, expected, str(path), detail=getattr(exc, "strerror", None) or "not text") from None


def load_movingai_map(path: str | Path, key: str = "map", *, source: str | None = None) -> OccupancyGrid:
    """Load a MovingAI ``.map`` file (octile). Resolution 1, origin ``(0, 0)``; ``W`` is an obstacle.

    MovingAI cell ``(x, y)`` (column ``x``, file row ``y`` from the top) is grid cell
    ``(H - 1 - y, x)`` with centre ``(x + 0.5, H - y - 0.5)``.
    """
    path = Path(path)
    lines = _text_lines(path, key, "a readable MovingAI .map file")
    header: dict[str, str] = {}
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        if line.lower() == "map":
            break
        parts = line.split(None, 1)
        if len(parts) != 2:
            raise ScenarioError(key, "a MovingAI header line ('type', 'height', 'width', 'map')", line, detail=f"line {i}")
        header[parts[0].lower()] = parts[1].strip()
    else:
        raise ScenarioError(key, "a MovingAI map with a 'map' line before the rows", str(path), detail="no 'map' line")
    if header.get("type", "octile") != "octile":
        raise ScenarioError(f"{key}.type", "'octile'", header.get("type"))
    dims = {}
    for name in ("height", "width"):
        if name not in header:
            raise ScenarioError(f"{key}.{name}", "a positive integer", None, detail="missing key")
        try:
            dims[name] = int(header[name])
        except ValueError:
            raise ScenarioError(f"{key}.{name}", "a positive integer", header[name]) from None
        if dims[name] <= 0:
            raise ScenarioError(f"{key}.{name}", "a positive integer", dims[name])
    hgt, w = dims["height"], dims["width"]
    rows = [ln.rstrip("\r\n") for ln in lines[i:i + hgt]]
    if len(rows) < hgt:
        raise ScenarioError(f"{key}.height", f"{hgt} map rows", len(rows), detail="truncated map")
    grid = np.empty((hgt, w), dtype=bool)
    for r, row in enumerate(rows):
        if len(row) < w:
            raise ScenarioError(key, f"rows of {w} characters", len(row), detail=f"map row {r}")
        chars = set(row[:w])
        unknown = chars - _MOVINGAI_FREE - _MOVINGAI_BLOCKED
        if unknown:
            raise ScenarioError(key, "terrain characters among '.GS@OTW'", "".join(sorted(unknown)), detail=f"map row {r}")
        grid[r] = [c not in _MOVINGAI_FREE for c in row[:w]]
    return OccupancyGrid(grid[::-1], 1.0, (0.0, 0.0), str(path) if source is None else source, path)


@dataclass(frozen=True)
class MovingAIQuery:
    """One line of a MovingAI ``.scen`` file as a planning problem.

    Attributes
    ----------
    scenario : Scenario
        Bounds = the map's extent ``[0, 0, W, H]``, start and goal at the cell centres.
    bucket : int
        The benchmark's bucket (by optimal length).
    optimal_length : float
        MovingAI's optimal length: the shortest **8-connected** grid path (diagonal steps of
        ``sqrt(2)``, no corner cutting) between the cell centres. A continuous (any-angle) path can
        be shorter.
    map_name : str
        The map as named in the ``.scen`` file.
    index : int
        0-based position among the file's queries.
    """

    scenario: Any
    bucket: int
    optimal_length: float
    map_name: str
    index: int


def load_movingai_scen(path: str | Path, map_path: str | Path | None = None, *, clearance: float = 0.0,
                       key: str = "scen") -> list[MovingAIQuery]:
    """Read a MovingAI ``.scen`` file (version 1) into planning problems.

    Parameters
    ----------
    path : path
        The ``.scen`` file: a ``version 1`` line, then lines of ``bucket map width height start_x
        start_y goal_x goal_y optimal_length`` (tab- or space-separated).
    map_path : path, optional
        The ``.map`` file; by default the ``map`` column resolved against the ``.scen`` folder (or
        just its file name there).
    clearance : float
        Clearance of every scenario made.

    Returns
    -------
    list of MovingAIQuery
        Start and goal at cell centres (see :func:`load_movingai_map` for the coordinates). Each
        scenario's ``reference_length`` is the file's optimal length (``reference_kind``
        :data:`MOVINGAI_REFERENCE_KIND`: an 8-connected grid length, which a continuous path may
        beat, so it is not an ``optimal_length``).
    """
    from .scenario import Scenario
    from .world import World

    path = Path(path)
    lines = _text_lines(path, key, "a readable MovingAI .scen file")
    body = [(n, ln) for n, ln in enumerate(lines, start=1) if ln.strip()]
    if body and body[0][1].strip().lower().startswith("version"):
        ver = body[0][1].split()
        if len(ver) != 2 or ver[1] not in ("1", "1.0"):
            raise ScenarioError(f"{key}.version", "version 1", body[0][1].strip())
        body = body[1:]
    grids: dict[str, OccupancyGrid] = {}
    out: list[MovingAIQuery] = []
    for idx, (n, line) in enumerate(body):
        cols = line.split("\t") if "\t" in line else line.split()
        cols = [c.strip() for c in cols]
        if len(cols) != 9:
            raise ScenarioError(key, "9 columns (bucket map width height sx sy gx gy length)", line.strip(), detail=f"line {n}")
        try:
            bucket, w, hgt, sx, sy, gx, gy = (int(cols[k]) for k in (0, 2, 3, 4, 5, 6, 7))
            opt = float(cols[8])
        except ValueError:
            raise ScenarioError(key, "integer columns and a numeric optimal length", line.strip(), detail=f"line {n}") from None
        name = cols[1]
        if name not in grids:
            if map_path is not None:
                mp = Path(map_path)
            else:
                mp = path.parent / name
                if not mp.exists():
                    mp = path.parent / Path(name).name
            grids[name] = load_movingai_map(mp, f"{key}.map")
        grid = grids[name]
        ny, nx = grid.shape
        if (w, hgt) != (nx, ny):
            raise ScenarioError(f"{key}.width", f"the map's size {nx}x{ny}", f"{w}x{hgt}", detail=f"line {n}")
        for label, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
            if not (0 <= x < nx and 0 <= y < ny):
                raise ScenarioError(f"{key}.{label}", f"a cell inside the {nx}x{ny} map", (x, y), detail=f"line {n}")
        start = (sx + 0.5, ny - sy - 0.5)
        goal = (gx + 0.5, ny - gy - 0.5)
        world = World((0.0, 0.0, float(nx), float(ny)), (grid,))
        # the published length is that of the best 8-connected grid path (octile moves between cell
        # centres, no corner cutting): a reference, not the optimum of the continuous problem
        scen = Scenario(name=f"{Path(name).stem}-{idx}", world=world, start=start, goal=goal, clearance=clearance,
                        reference_length=opt if math.isfinite(opt) and opt > 0 else None,
                        reference_kind=MOVINGAI_REFERENCE_KIND)
        out.append(MovingAIQuery(scen, bucket, opt, name, idx))
    return out


# ------------------------------------------------------------------------------------------------
# dispatch


def load_map(path: str | Path, key: str = "map", *, source: str | None = None) -> OccupancyGrid:
    """Load a ROS map_server YAML (``.yaml``/``.yml``) or a MovingAI ``.map`` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        loader = load_ros_map
    elif suffix == ".map":
        loader = load_movingai_map
    else:
        raise ScenarioError(key, "a ROS map_server .yaml or a MovingAI .map file", str(path), detail="unknown file type")
    if not path.is_file():
        raise ScenarioError(key, "an existing map file", str(path), detail="no such file")
    return loader(path, key, source=source)


# ------------------------------------------------------------------------------------------------
# example maps shipped with the package


def _maps_dir():
    from importlib import resources

    return resources.files("hybridplan") / "maps"


def example_map_names() -> tuple[str, ...]:
    """Names of the example grid scenarios shipped in ``hybridplan/maps`` (``office``, ...)."""
    d = _maps_dir()
    if not d.is_dir():
        return ()
    return tuple(sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".json")))


def load_example(name: str):
    """The example grid scenario ``name`` (see :func:`example_map_names`) as a :class:`Scenario`."""
    from importlib import resources

    from .io import load_scenario

    if name not in example_map_names():
        raise ScenarioError("scenario", f"one of the example maps {list(example_map_names())}", name)
    with resources.as_file(_maps_dir()) as folder:
        return load_scenario(Path(folder) / f"{name}.json")
