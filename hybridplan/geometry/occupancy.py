"""The occupancy grid: a 2-D obstacle made of occupied square cells, with exact distances to it.

Pure geometry (numpy and scipy only); reading and writing map files is :mod:`hybridplan.io.maps`,
the smooth field for optimisers :mod:`hybridplan.geometry.distance_field`.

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

:meth:`OccupancyGrid.smooth_distance` and :meth:`OccupancyGrid.field` are the *approximate* field for
optimisers; they delegate to :mod:`hybridplan.geometry.distance_field` (the error bounds are there)
and cache its samples on the grid.
"""

from __future__ import annotations

import hashlib
import math
import struct
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import ScenarioError
from . import distance_field as _df
from .squares import grid_line_pieces, point_square_distance

__all__ = ["OccupancyGrid", "rasterize"]

_SQRT2 = math.sqrt(2.0)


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
            exact = point_square_distance(p[:, None, :], centres[idx], h)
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

    def segment_distance(self, a: np.ndarray, b: np.ndarray, *, floor: float | None = None,
                         groups: np.ndarray | None = None) -> np.ndarray:
        """Exact minimum signed distance over segments ``[a, b]`` ``(..., 2)``, shape ``(...)``, metres.

        A segment that meets occupied cells without entering the interior of their union (it
        touches a corner, runs along an edge) has distance exactly 0: contact, not collision. Where
        it enters, the value is negative: the segment is cut at every grid line it crosses, and the
        deepest of three points inside each piece gives the depth (each piece lies in one closed cell, so it is
        wholly inside or wholly outside the interior; the sign is exact, the depth a lower bound).

        Each segment is cut into pieces of at most 4 cells. Table bounds of the distance at their
        ends and midpoints (:func:`~hybridplan.geometry.distance_field.distance_bounds`) give each
        piece an upper bound ``u`` and a lower one; the segment's distance is at most ``U``, the least
        ``u``. Only pieces whose lower bound is below ``U`` can hold the minimum; such a piece (midpoint
        ``m``, half-length ``l``) can only be nearer than ``min(u, U)`` to boundary cells whose centre is
        within ``min(u, U) + l + h sqrt(2)`` of ``m`` (a ball query of the KD-tree), measured exactly.
        With ``floor > 0`` a segment that meets the cells gets 0 (known to be below ``floor``; the
        contact-or-depth test is skipped); every other value is exact. With ``groups`` (ints, one
        per segment) only each group's least value is wanted: it is exact (and so is every value
        that is its group's least); the others are upper bounds no smaller than it.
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
        pa, pb, pm, seg_of, first, last = _df.segment_pieces(self, a, b)
        P = len(pa)
        lo, hi = _df.distance_bounds(self, np.concatenate([pa, b, pm]))
        hi_b = np.empty(P)
        hi_b[:-1] = hi[1:P]
        hi_b[last] = hi[P:P + n]
        ub = np.minimum(np.minimum(hi[:P], hi_b), hi[P + n:])
        half = 0.5 * np.hypot(*(pb - pa).T)
        lb = lo[P + n:] - half
        seg_ub = np.minimum.reduceat(ub, first)
        if groups is not None:
            grp = np.asarray(groups, dtype=np.int64).reshape(-1)
            least = np.full(int(grp.max(initial=0)) + 1, np.inf)
            np.minimum.at(least, grp, seg_ub)
            # only a positive bound prunes: a segment that may meet the cells must get its own depth
            seg_ub = np.where(least[grp] > 0.0, np.minimum(seg_ub, least[grp]), seg_ub)
        piece = ub.copy()
        # a segment whose bound is <= 0 meets the cells: the contact-or-depth test below decides
        su = seg_ub[seg_of]
        free = np.flatnonzero((su > 0) & (lb < su))
        if len(free):
            half = half[free]
            radius = np.minimum(ub[free], su[free]) + half + h * _SQRT2 + 1e-9 * res
            owner, dist = _df.near_cell_distances(self, pa, pb, pm, free, radius)
            np.minimum.at(piece, owner, dist)
        seg = np.minimum.reduceat(piece, first)
        bad = np.flatnonzero(seg <= 0.0)
        if len(bad):
            seg[bad] = 0.0 if floor is not None and floor > 0 else self._crossing_depth(a[bad], b[bad])
        return seg.reshape(shape)

    def _crossing_depth(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """For segments ``[a, b]`` ``(k, 2)`` that meet the occupied cells: 0 where they only touch
        them, else minus the depth of their deepest piece, ``(k,)``.

        Each segment is cut at every grid line it crosses; three points (at 1/4, 1/2, 3/4) of
        each piece are tested. A piece lies in one closed cell, so it enters the interior of the
        union iff one of its points does, and the deepest such point is a lower bound of the depth.
        Only the points in occupied cells are measured (the others have distance >= 0), all
        segments at once.
        """
        d = b - a
        k = len(a)
        ps, t0, t1 = grid_line_pieces(a, b, self.origin, self.resolution)
        frac = np.array([0.25, 0.5, 0.75])
        tm = (t0[:, None] + (t1 - t0)[:, None] * frac).ravel()
        owner = np.repeat(ps, 3)
        pts = a[owner] + tm[:, None] * d[owner]
        inside = self.is_occupied(pts)
        out = np.zeros(k)
        if np.any(inside):
            sd = self.signed_distance(pts[inside])
            np.minimum.at(out, owner[inside], sd)
        return np.minimum(out, 0.0)

    @cached_property
    def _inner_edt(self) -> tuple[np.ndarray, np.ndarray]:
        """:func:`hybridplan.geometry.distance_field.inner_transform` (cached)."""
        return _df.inner_transform(self)

    @cached_property
    def _outer_edt(self) -> np.ndarray:
        """:func:`hybridplan.geometry.distance_field.outer_transform` (cached)."""
        return _df.outer_transform(self)

    @cached_property
    def depth(self) -> float:
        """Largest inner distance (``max -signed_distance``), metres (>= ``res / 2``).

        Used to normalise penetration in the seed cost, as a circle's radius is. Taken over the
        half-cell lattice (cell centres, corners and edge midpoints) of the cells deepest by the
        distance transform; within ``res / (2 sqrt 2)`` of the supremum (the distance is
        1-Lipschitz), and exact for rectangular blocks. See
        :func:`hybridplan.geometry.distance_field.depth`.
        """
        return _df.depth(self)

    # -- smooth field (hybridplan.geometry.distance_field; samples cached on the grid) ------------
    @cached_property
    def _field_cache(self) -> dict:
        return {}

    def field(self, bounds: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sampled signed distance field for optimisers: ``(xs, ys, values)``, cached.

        See :func:`hybridplan.geometry.distance_field.field` (the window, layout and error bound).
        """
        return _df.field(self, bounds)

    def field_axes(self, bounds: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(xs, ys)`` of :meth:`field`."""
        xs, ys, _ = self.field(bounds)
        return xs, ys

    def field_values(self, bounds: Sequence[float] | None = None) -> np.ndarray:
        """``values`` ``(nx_f, ny_f)`` of :meth:`field`."""
        return self.field(bounds)[2]

    def smooth_distance(self, points: np.ndarray, bounds: Sequence[float] | None = None, *,
                        method: str = "cubic") -> np.ndarray:
        """Interpolated signed distance at ``points`` ``(..., 2)``, shape ``(...)``, metres.

        See :func:`hybridplan.geometry.distance_field.smooth_distance` (``method`` ``"cubic"`` or
        ``"linear"``; points outside the field get the exact :meth:`signed_distance`).
        """
        return _df.smooth_distance(self, points, bounds, method=method)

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
            When the grid was not loaded from a file (save it with
            :func:`~hybridplan.io.maps.save_ros_map` and load that, or set ``source``).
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
