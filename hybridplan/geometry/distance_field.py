"""The smooth signed distance field of an occupancy grid, for optimisers.

The Euclidean distance transform sampled at cell centres, interpolated bilinearly or by a bicubic
spline. It is *approximate*, within the error bounds below (in cells); the certificate always uses
the exact :meth:`~hybridplan.geometry.occupancy.OccupancyGrid.signed_distance`.

The functions take the grid as their first argument and cache their samples in the grid's
``_field_cache`` (a per-grid dict), so :meth:`OccupancyGrid.field` and
:meth:`OccupancyGrid.smooth_distance` are thin methods over them. Only numpy and scipy are used;
the grid is read through ``shape``, ``occupied``, ``n_occupied``, ``resolution``, ``origin``,
``cell_centers`` and ``signed_distance``.

The exact distances' helpers live here too, as they are distance transforms: the grid's inner and
outer transforms (cached on the grid), its depth, and cheap *proved* bounds of the exact signed
distance at any point (:func:`distance_bounds`), which let the exact segment distance skip most of
the work.
"""

from __future__ import annotations

import math
from itertools import chain
from typing import Any, Protocol, Sequence

import numpy as np

from .squares import point_square_distance, segment_square_distance


class OccupancyGridLike(Protocol):
    """What the functions here read of a :class:`hybridplan.geometry.occupancy.OccupancyGrid` (that
    module builds on this one, so the annotations name this protocol, not the class, and the layers
    import one way): its cells and frame, its exact distances, and the per-grid caches it keeps for them."""

    occupied: np.ndarray
    resolution: float
    origin: tuple[float, float]
    shape: tuple[int, int]
    extent: tuple[float, float, float, float]
    n_occupied: int
    depth: float
    _field_cache: dict
    _inner_edt: tuple[np.ndarray, np.ndarray]
    _outer_edt: np.ndarray
    _occ_boundary: np.ndarray
    _occ_tree: Any

    def cell_centers(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray: ...

    def signed_distance(self, points: np.ndarray) -> np.ndarray: ...

    def segment_distance(self, a: np.ndarray, b: np.ndarray, **kwargs) -> np.ndarray: ...


__all__ = ["SMOOTH_CENTRE_ERROR", "SMOOTH_LINEAR_ERROR", "SMOOTH_CUBIC_ERROR", "field", "field_window",
           "smooth_distance", "inner_transform", "outer_transform", "depth", "distance_bounds", "segment_pieces",
           "segments_clear"]

_SQRT2 = math.sqrt(2.0)

#: bound, in cells, on ``|field - signed_distance|`` at the cell centres: ``(sqrt(2) - 1) / 2``
SMOOTH_CENTRE_ERROR = (_SQRT2 - 1.0) / 2.0
#: bound, in cells, on ``|smooth_distance(method="linear") - signed_distance|`` everywhere in the field
SMOOTH_LINEAR_ERROR = SMOOTH_CENTRE_ERROR + 1.0 / _SQRT2
#: bound, in cells, on ``|smooth_distance(method="cubic") - signed_distance|`` everywhere in the field.
#: Not a theorem: the interpolating spline overshoots at the field's kinks; the largest error seen on
#: the example maps and on random grids is 0.6 cells (bilinear: 0.5), so 1 cell is stated with a margin
#: and checked by the tests.
SMOOTH_CUBIC_ERROR = 1.0


def _key(bounds) -> tuple[float, ...] | None:
    return None if bounds is None else tuple(float(v) for v in bounds)


def field_window(grid: OccupancyGridLike, bounds) -> tuple[int, int, int, int]:
    """Cell-index window ``[c0, c1) x [r0, r1)`` of the field (see :func:`field`)."""
    ny, nx = grid.shape
    margin = 4
    pad = max(16, int(math.ceil(0.25 * max(nx, ny))))
    if bounds is None:
        return -margin, nx + margin, -margin, ny + margin
    x0, y0 = grid.origin
    r = grid.resolution
    bx0, by0, bx1, by1 = (float(v) for v in bounds)
    c0 = max(-pad, int(math.floor((bx0 - x0) / r)) - margin)
    c1 = min(nx + pad, int(math.ceil((bx1 - x0) / r)) + margin)
    r0 = max(-pad, int(math.floor((by0 - y0) / r)) - margin)
    r1 = min(ny + pad, int(math.ceil((by1 - y0) / r)) + margin)
    if c1 - c0 < 4 or r1 - r0 < 4:  # the bounds miss the grid: the field of the grid itself
        return -margin, nx + margin, -margin, ny + margin
    return c0, c1, r0, r1


def field(grid: OccupancyGridLike, bounds: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled signed distance field of ``grid`` for optimisers: ``(xs, ys, values)`` (cached).

    Parameters
    ----------
    grid : OccupancyGrid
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
        Read-only, like ``xs`` and ``ys``.

    Notes
    -----
    Error bound (``r`` the resolution): at the sample points
    ``|values - signed_distance| <= (sqrt(2) - 1) / 2 * r ~= 0.207 r`` (``values`` is an
    upper bound outside and a lower bound inside). Bilinear interpolation of a 1-Lipschitz
    function errs by at most ``r / sqrt(2)``, so the bilinear field is within ``0.914 r`` of the
    exact distance (:data:`SMOOTH_LINEAR_ERROR`, a proved bound). The interpolating cubic spline
    (what ``casadi.interpolant(..., "bspline", ...)`` and :func:`smooth_distance` build) overshoots a
    little at the field's kinks: observed <= 0.6 r, stated as :data:`SMOOTH_CUBIC_ERROR` ``= 1.0 r``.
    An optimiser that constrains ``smooth >= clearance + r`` therefore keeps the exact clearance;
    the certificate always uses the exact distance.

    For CasADi: ``casadi.interpolant("sdf", "bspline", [xs, ys], values.ravel(order="F"))``.
    """
    key = _key(bounds)
    cache = grid._field_cache
    hit = cache.get(("field", key))
    if hit is not None:
        return hit
    from scipy.ndimage import distance_transform_edt

    c0, c1, r0, r1 = field_window(grid, bounds)
    ny, nx = grid.shape
    # the distance transform must see every occupied cell and the free ring around the grid
    u0, u1 = min(c0, -1), max(c1, nx + 1)
    v0, v1 = min(r0, -1), max(r1, ny + 1)
    big = np.zeros((v1 - v0, u1 - u0), dtype=bool)
    big[-v0:-v0 + ny, -u0:-u0 + nx] = grid.occupied
    res = grid.resolution
    h = 0.5 * res
    if grid.n_occupied == 0:
        sd = np.full(big.shape, 10.0 * res * math.hypot(*big.shape))
    else:
        outside = distance_transform_edt(~big)
        if "outer" not in cache and u0 <= -1 and v0 <= -1 and u1 >= nx + 1 and v1 >= ny + 1:
            # the padded grid's outer transform is a slice of this one (no occupied cell lies outside)
            outer = np.array(outside[-v0 - 1:-v0 + ny + 1, -u0 - 1:-u0 + nx + 1])
            outer.flags.writeable = False
            cache["outer"] = outer
        sd = outside * res - h
        # inside: the grid's own inner transform (the same distances: see ``OccupancyGrid._inner_edt``)
        inner = grid._inner_edt[0][1:-1, 1:-1]
        part = sd[-v0:-v0 + ny, -u0:-u0 + nx]
        np.copyto(part, -(inner * res - h), where=grid.occupied)
    values = np.ascontiguousarray(sd[r0 - v0:r1 - v0, c0 - u0:c1 - u0].T)
    x0, y0 = grid.origin
    xs = x0 + (np.arange(c0, c1) + 0.5) * res
    ys = y0 + (np.arange(r0, r1) + 0.5) * res
    for arr in (xs, ys, values):
        arr.flags.writeable = False
    out = (xs, ys, values)
    cache[("field", key)] = out
    return out


def _spline(grid: OccupancyGridLike, bounds):
    """The interpolating bicubic spline of :func:`field` (cached)."""
    key = _key(bounds)
    cache = grid._field_cache
    s = cache.get(("spline", key))
    if s is None:
        from scipy.interpolate import RectBivariateSpline

        xs, ys, values = field(grid, bounds)
        s = RectBivariateSpline(xs, ys, values, kx=3, ky=3, s=0)
        cache[("spline", key)] = s
    return s


def smooth_distance(grid: OccupancyGridLike, points: np.ndarray, bounds: Sequence[float] | None = None, *,
                    method: str = "cubic") -> np.ndarray:
    """Interpolated signed distance of ``grid`` at ``points`` ``(..., 2)``, shape ``(...)``, metres.

    Parameters
    ----------
    grid : OccupancyGrid
    points : ndarray (..., 2)
    bounds : (xmin, ymin, xmax, ymax), optional
        The region the field covers (see :func:`field`); points outside the field get the
        exact ``grid.signed_distance``.
    method : {"cubic", "linear"}
        ``"cubic"``: interpolating bicubic spline (C2; FITPACK). ``"linear"``: bilinear (fast,
        continuous, 1-Lipschitz up to the sampling error).

    Notes
    -----
    Within ``SMOOTH_CUBIC_ERROR * resolution`` (cubic) or ``SMOOTH_LINEAR_ERROR * resolution``
    (linear) of the exact signed distance; see :func:`field`.
    """
    if method not in ("cubic", "linear"):
        raise ValueError(f"method: expected 'cubic' or 'linear', got {method!r}")
    p = np.asarray(points, dtype=float)
    shape = p.shape[:-1]
    # the coordinates as contiguous rows (reductions and arithmetic along strided rows are many
    # times slower); no copy when the points are a (2, ...) array moved to the last axis, as the
    # swarm's cost passes them
    q = np.ascontiguousarray(p.reshape(-1, 2).T)
    xs, ys, values = field(grid, bounds)
    (lx, ly), (hx, hy) = q.min(axis=1, initial=np.inf).tolist(), q.max(axis=1, initial=-np.inf).tolist()
    # the extremes decide the common case: every point inside (a NaN fails the test, as the mask's)
    all_in = lx >= xs[0] and hx <= xs[-1] and ly >= ys[0] and hy <= ys[-1]
    res = grid.resolution
    if all_in:
        qi = q
        # the cell index grows with the point (the same rounded operations as _bilinear's): below
        # the last sample row and column at the extremes, none needs clipping
        clip = (hx - xs[0]) / res >= len(xs) - 1 or (hy - ys[0]) / res >= len(ys) - 1
    else:
        x, y = q
        within = (x >= xs[0]) & (x <= xs[-1]) & (y >= ys[0]) & (y <= ys[-1])
        qi = q.compress(within, axis=1)
        clip = True
    if method == "cubic":
        val = _spline(grid, bounds).ev(qi[0], qi[1])
    else:
        val = _bilinear(xs, ys, values, res, qi, clip)
    if all_in:
        return np.asarray(val, dtype=float).reshape(shape)
    out = np.empty(q.shape[1])
    out[within] = val
    if (~within).any():
        out[~within] = grid.signed_distance(p.reshape(-1, 2)[~within])
    return out.reshape(shape)


def _bilinear(xs: np.ndarray, ys: np.ndarray, values: np.ndarray, res: float, q: np.ndarray,
              clip: bool = True) -> np.ndarray:
    """Bilinear interpolation of the field ``(xs, ys, values)`` at points ``q`` ``(2, n)`` inside it.

    Per point the plain formula ``(v00 (1 - tx) + v10 tx) (1 - ty) + (v01 (1 - tx) + v11 tx) ty``
    with the same operations (so the same bits), done on stacked arrays: both coordinates at once,
    the four corners by one gather, the weights ``[1 - t, t]`` of both axes in one array.
    ``clip=False`` when no point lies on the last sample row or column.
    """
    f = q - np.array([[xs[0]], [ys[0]]])
    f /= res
    # the cell: truncation is floor as f >= 0 inside the field; the last sample row and column
    # belong to the cell before them
    i = f.astype(np.int64)
    if clip:
        np.minimum(i, np.array([[len(xs) - 2], [len(ys) - 2]]), out=i)
    w = np.empty((2, 2, f.shape[1]))                  # w[0] = 1 - t, w[1] = t; t = [tx, ty]
    np.subtract(f, i, out=w[1])
    np.subtract(1.0, w[1], out=w[0])
    nyf = values.shape[1]
    k = i[0] * nyf
    k += i[1]
    # corners v[a, b] = values[ix + a, iy + b] (values is C-contiguous, (nx_f, ny_f)): one flat gather
    v = values.reshape(-1).take(k + np.array([[[0], [1]], [[nyf], [nyf + 1]]]))
    v *= w[:, 0, None]                                  # v[a] times (1 - tx, tx)[a]
    rows = v[0] + v[1]                                  # (v00 (1 - tx) + v10 tx, v01 (1 - tx) + v11 tx)
    rows *= w[:, 1]                                     # times (1 - ty, ty)
    return rows[0] + rows[1]


# ------------------------------------------------------------------------------------------------
# transforms of the padded grid, depth and bounds (the exact distances' helpers)


def inner_transform(grid: OccupancyGridLike) -> tuple[np.ndarray, np.ndarray]:
    """The distance transform of the grid padded with one free ring: ``(D, nearest)``.

    ``D[i, j]`` (cells) is the distance from the centre of padded cell ``(i, j)`` to the nearest
    free cell centre (0 for free cells), ``nearest[:, i, j]`` that free cell's padded index. Every
    grid cell is nearer to the ring than to any free cell beyond it (clamping into the ring's box
    shortens every distance), so ``D`` is the inner transform of any window holding the grid and
    its ring: :func:`field` reuses it. Use ``grid._inner_edt`` (cached).
    """
    from scipy.ndimage import distance_transform_edt

    occ = np.pad(grid.occupied, 1, constant_values=False)
    d, nearest = distance_transform_edt(occ, return_indices=True)
    for arr in (d, nearest):
        arr.flags.writeable = False
    return d, nearest


def outer_transform(grid: OccupancyGridLike) -> np.ndarray:
    """``D[i, j]`` (cells): distance from the centre of padded cell ``(i, j)`` to the nearest occupied
    cell centre (0 for occupied cells; ``inf`` everywhere without any). Use ``grid._outer_edt``."""
    cached = grid._field_cache.get("outer")
    if cached is not None:
        return cached
    occ = np.pad(grid.occupied, 1, constant_values=False)
    if grid.n_occupied == 0:
        d = np.full(occ.shape, np.inf)
    else:
        from scipy.ndimage import distance_transform_edt

        d = distance_transform_edt(~occ)
    d.flags.writeable = False
    return d


def distance_bounds(grid: OccupancyGridLike, points: np.ndarray, *,
                    inside: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Proved bounds ``lo <= signed_distance <= hi`` at ``points`` ``(k, 2)``, each ``(k,)``, metres.

    A point ``p`` in free padded cell ``q`` (centre ``c``, outer transform ``D`` in metres): the
    occupied centre at ``D`` gives ``sd(p) <= |p - c| + D - h`` (its square holds the disk of radius
    ``h``), and every occupied square is at least ``D - h sqrt 2`` from ``c``, so
    ``sd(p) >= D - h sqrt 2 - |p - c|``. A point in an occupied cell has ``sd <= 0`` and
    ``sd >= -(inner D + h sqrt 2 + |p - c|)`` likewise. A point beyond the padded grid is moved to its
    nearest point ``p'`` of it: ``hi = |p - p'| + hi(p')``, ``lo`` the distance to the grid's box.
    The bounds are within about two cells of each other. With ``inside=False`` a point in an
    occupied cell gets ``lo = -inf`` (a bound all the same; the inner transform is not computed).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    r = grid.resolution
    h = 0.5 * r
    ny, nx = grid.shape
    x0, y0 = grid.origin
    # the padded grid spans [x0 - r, x0 + (nx + 1) r] x [y0 - r, y0 + (ny + 1) r]
    lo_box = np.array([x0 - r, y0 - r])
    hi_box = np.array([x0 + (nx + 1) * r, y0 + (ny + 1) * r])
    q = np.clip(p, lo_box, np.nextafter(hi_box, -np.inf))
    moved = np.hypot(*(p - q).T)
    cols = np.clip(np.floor((q[:, 0] - x0) / r).astype(np.int64) + 1, 0, nx + 1)
    rows = np.clip(np.floor((q[:, 1] - y0) / r).astype(np.int64) + 1, 0, ny + 1)
    cx = x0 + (cols - 0.5) * r
    cy = y0 + (rows - 0.5) * r
    off = np.hypot(q[:, 0] - cx, q[:, 1] - cy)
    D = grid._outer_edt[rows, cols] * r
    occupied = D == 0.0
    hi = np.where(occupied, 0.0, off + D - h) + moved
    if np.any(occupied) and inside:
        inner = grid._inner_edt[0][rows, cols] * r
        lo_in = -(inner + h * _SQRT2 + off)
    else:
        lo_in = 0.0 if inside else -np.inf
    lo = np.where(occupied, lo_in, D - h * _SQRT2 - off)
    # beyond the padded grid: the distance to the grid's box (where every occupied cell lies)
    gx0, gy0, gx1, gy1 = grid.extent
    box = np.hypot(np.maximum(0.0, np.maximum(gx0 - p[:, 0], p[:, 0] - gx1)),
                   np.maximum(0.0, np.maximum(gy0 - p[:, 1], p[:, 1] - gy1)))
    lo = np.where(moved > 0.0, np.maximum(lo - moved, box), lo)
    # rounding: the bounds are widened by a hair (a point in an occupied cell keeps hi = 0 exactly)
    eps = 1e-9 * r
    return lo - eps, np.where(hi > 0.0, hi + eps, hi)


def depth(grid: OccupancyGridLike) -> float:
    """``grid.depth``: the largest inner distance over the half-cell lattice of the deepest cells.

    The lattice points are measured exactly in order of a cheap upper bound (the distance to the
    squares of the free cells nearest the centres of the cells a point touches) until the bound of
    the rest is no larger than the best exact value: the same maximum as measuring them all.
    """
    h = 0.5 * grid.resolution
    if grid.n_occupied == 0:
        return h
    d, nearest = grid._inner_edt
    r = grid.resolution
    # the exact inner distance of a centre at EDT distance D lies in [D - h sqrt2, D - h], and the
    # supremum is within h sqrt2 of a centre: the deepest point lies in a cell with D >= max - 2 h sqrt2
    flat = d.ravel()
    cand = np.flatnonzero(flat * r >= float(flat.max()) * r - 2.0 * _SQRT2 * h - 1e-12)
    # a lower bound from the deepest centres; a cell whose centre bound D - h plus h sqrt2 (its
    # farthest lattice point) does not exceed it holds no deeper lattice point
    w = d.shape[1]
    steps = [(sx, sy) for sx in (-1, 0, 1) for sy in (-1, 0, 1)]
    offsets = h * np.array(steps, dtype=float)
    top = cand[np.argsort(-flat[cand], kind="stable")[:128]]
    top_pts = (grid.cell_centers(top // w - 1, top % w - 1)[:, None, :] + offsets).reshape(-1, 2)
    lower = float(-grid.signed_distance(top_pts).min())
    cand = cand[flat[cand] * r - h + h * _SQRT2 > lower - 1e-9 * h]
    rows, cols = cand // w, cand % w
    centres = grid.cell_centers(rows - 1, cols - 1)
    pts = (centres[:, None, :] + offsets).reshape(-1, 2)
    # -signed_distance <= the distance to any free square (and <= 0 outside the occupied cells)
    ub = np.full((len(rows), len(steps)), np.inf)
    for k, (sx, sy) in enumerate(steps):
        for ax, ay in {(0, 0), (sx, 0), (0, sy), (sx, sy)}:
            # candidate cells are occupied, so their neighbours lie inside the padded grid
            fr, fc = nearest[0, rows + ay, cols + ax], nearest[1, rows + ay, cols + ax]
            np.minimum(ub[:, k], point_square_distance(pts[k::len(steps)], grid.cell_centers(fr - 1, fc - 1), h),
                       out=ub[:, k])
    ub = ub.ravel()
    order = np.argsort(-ub, kind="stable")
    pts, ub = pts[order], ub[order]
    best, k, batch = lower, 0, 256
    while k < len(pts) and ub[k] > best:
        stop = min(len(pts), k + batch)
        best = max(best, float(-grid.signed_distance(pts[k:stop]).min()))
        k, batch = stop, 4 * batch
    return float(max(h, best))


def segment_pieces(grid: OccupancyGridLike, a: np.ndarray, b: np.ndarray):
    """Segments ``[a, b]`` ``(n, 2)`` cut into pieces of at most 4 cells that tile them exactly.

    Returns ``(pa, pb, pm, seg_of, first, last)``: the pieces' ends and midpoints ``(P, 2)``, the
    segment of each piece, the first piece of each segment, and whether a piece is its segment's last.
    """
    n = len(a)
    seg_len = np.hypot(*(b - a).T)
    n_pieces = np.maximum(1, np.ceil(seg_len / (4.0 * grid.resolution))).astype(np.int64)
    seg_of = np.repeat(np.arange(n), n_pieces)
    first = np.concatenate([[0], np.cumsum(n_pieces)[:-1]])
    k = np.arange(len(seg_of)) - first[seg_of]
    step = (b - a)[seg_of] / n_pieces[seg_of, None]
    pa = a[seg_of] + k[:, None] * step
    # the pieces tile the segment exactly: each ends where the next starts
    last = k == n_pieces[seg_of] - 1
    pb = np.empty_like(pa)
    pb[:-1] = pa[1:]
    pb[last] = b[seg_of[last]]
    return pa, pb, 0.5 * (pa + pb), seg_of, first, last


def segments_clear(grid: OccupancyGridLike, a: np.ndarray, b: np.ndarray, need) -> np.ndarray:
    """Whether ``grid.segment_distance(a, b) >= need`` for segments ``(n, 2)`` (``need`` broadcast), ``(n,)``.

    The same answer as measuring them. The segments are cut into the pieces of
    :func:`segment_pieces`; with the table bounds of :func:`distance_bounds`, a segment with a
    point whose upper bound is below ``need`` fails, and a piece whose midpoint's lower bound less
    its half-length reaches ``need`` passes. The other pieces (of segments still open, ``need > 0``)
    fail exactly when a boundary square lies nearer than ``need``: its centre is then within
    ``need + l + h sqrt 2`` of the midpoint (a ball query), and the segment-to-square distance is
    exact (0 where they meet, so entering the cells fails too). Segments with ``need <= 0`` are
    measured by ``segment_distance``.
    """

    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    need = np.array(np.broadcast_to(np.asarray(need, dtype=float), (len(a),)))
    out = np.ones(len(a), dtype=bool)
    if not len(a) or grid._occ_tree is None:
        return out
    pa, pb, pm, seg_of, first, last = segment_pieces(grid, a, b)
    P, n = len(pa), len(a)
    lo, hi = distance_bounds(grid, np.concatenate([pa, b, pm]))
    hi_b = np.empty(P)
    hi_b[:-1] = hi[1:P]
    hi_b[last] = hi[P:P + n]
    ub = np.minimum(np.minimum(hi[:P], hi_b), hi[P + n:])
    half = 0.5 * np.hypot(*(pb - pa).T)
    out &= np.minimum.reduceat(ub, first) >= need
    lean = need <= 0.0
    if np.any(lean & out):
        # no positive margin: the sign of the depth decides, as segment_distance has it
        k = np.flatnonzero(lean & out)
        out[k] = grid.segment_distance(a[k], b[k]) >= need[k]
    open_piece = np.flatnonzero(out[seg_of] & ~lean[seg_of] & (lo[P + n:] - half < need[seg_of]))
    if len(open_piece):
        h = 0.5 * grid.resolution
        nd = need[seg_of[open_piece]]
        radius = nd + half[open_piece] + h * _SQRT2 + 1e-9 * grid.resolution
        owner, dist = near_cell_distances(grid, pa, pb, pm, open_piece, radius)
        near = dist < need[seg_of[owner]]
        out[seg_of[owner[near]]] = False
    return out


def near_cell_distances(grid, pa: np.ndarray, pb: np.ndarray, pm: np.ndarray, pieces: np.ndarray,
                        radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact distances from segment pieces ``[pa, pb]`` (midpoints ``pm``) to the grid's boundary
    cells whose centres lie within ``radius`` of the midpoint, for the pieces ``pieces``: pairs
    ``(owner, distance)``, ``owner`` the piece of each pair (a KD-tree ball query, then the exact
    segment-square distance)."""
    lists = grid._occ_tree.query_ball_point(pm[pieces], radius, return_sorted=False)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    if not counts.sum():
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    cells = np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=int(counts.sum()))
    owner = np.repeat(pieces, counts)
    return owner, segment_square_distance(pa[owner], pb[owner], grid._occ_boundary[cells], 0.5 * grid.resolution)
