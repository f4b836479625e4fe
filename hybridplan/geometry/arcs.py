"""Distances from circular arcs to points, segments and the obstacles of a :class:`~hybridplan.world.World`.

An arc is ``(c, r, a0, sweep)``: centre ``c`` ``(2,)``, radius ``r > 0``, the polar angle ``a0`` of
its first point about ``c`` and the signed angle ``sweep`` it turns through (positive
counter-clockwise; ``|sweep| >= 2 pi`` is the whole circle).

Exactness
---------
* circles: closed form (distance from the circle's centre to the arc, minus its radius): exact.
* polygons: closed-form arc-to-segment distance for every edge (segment end points to the arc, arc
  end points to the segment, the arc point nearest the edge's line where that falls on both, and
  every arc-edge intersection); an arc that meets the boundary is split at the meeting points and
  each piece's midpoint tells whether it runs inside: exact (contact is 0, entry negative).
* occupancy grids: the arc is covered by chords of angle ``dt``; every arc point is within the
  sagitta ``s = r (1 - cos(dt / 2))`` of its chord, so ``chord clearance - s`` is a lower bound on
  the arc's clearance. Sound, not exact: an arc between ``clearance`` and ``clearance + s`` of a
  cell is rejected.
* bounds: the arc's bounding box (its end points and its extreme points at the axis angles in its
  range) inside the bounds: exact.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["in_sweep", "arc_points", "arc_bbox", "point_arc_distance", "segment_arc_distance",
           "arc_world_clearance", "arc_in_bounds", "line_circle_params"]

_TWO_PI = 2.0 * math.pi


def in_sweep(phi: np.ndarray, a0: float, sweep: float) -> np.ndarray:
    """Whether polar angles ``phi`` lie in the arc's closed angular range."""
    phi = np.asarray(phi, dtype=float)
    if abs(sweep) >= _TWO_PI:
        return np.ones(phi.shape, dtype=bool)
    rel = np.mod(phi - a0, _TWO_PI) if sweep >= 0 else np.mod(a0 - phi, _TWO_PI)
    return rel <= abs(sweep)


def arc_points(c, r: float, a0: float, sweep: float, n: int) -> np.ndarray:
    """``n >= 2`` points ``(n, 2)`` evenly spread along the arc, ends included."""
    ang = a0 + np.linspace(0.0, sweep, n)
    return np.stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)], axis=-1)


def _ends(c, r, a0, sweep) -> np.ndarray:
    return arc_points(c, r, a0, sweep, 2)


def arc_bbox(c, r: float, a0: float, sweep: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` corners of the arc's axis-aligned bounding box (exact)."""
    pts = [_ends(c, r, a0, sweep)]
    axes = np.array([0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi])
    inside = axes[in_sweep(axes, a0, sweep)]
    if len(inside):
        pts.append(np.stack([c[0] + r * np.cos(inside), c[1] + r * np.sin(inside)], axis=-1))
    p = np.concatenate(pts)
    return p.min(axis=0), p.max(axis=0)


def point_arc_distance(p: np.ndarray, c, r: float, a0: float, sweep: float) -> np.ndarray:
    """Distance from points ``p`` ``(..., 2)`` to the arc, shape ``(...)`` (exact)."""
    p = np.asarray(p, dtype=float)
    c = np.asarray(c, dtype=float)
    d = p - c
    rad = np.hypot(d[..., 0], d[..., 1])
    phi = np.arctan2(d[..., 1], d[..., 0])
    e = _ends(c, r, a0, sweep)
    to_ends = np.minimum(np.linalg.norm(p - e[0], axis=-1), np.linalg.norm(p - e[1], axis=-1))
    on = in_sweep(phi, a0, sweep)
    # the centre is at distance r from every arc point
    return np.where(on, np.abs(rad - r), to_ends)


def _point_segment(p, a, b):
    ab = b - a
    den = np.einsum("...i,...i->...", ab, ab)
    t = np.clip(np.einsum("...i,...i->...", p - a, ab) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    q = a + t[..., None] * ab
    return np.hypot(*np.moveaxis(p - q, -1, 0))


def line_circle_params(a, b, c, r):
    """Parameters ``t`` (``(..., 2)``, smaller first, NaN where none) at which the lines
    ``a + t (b - a)`` meet the circles ``(c, r)``; the arguments broadcast (points ``(..., 2)``)."""
    ab = b - a
    f = a - c
    A = np.einsum("...i,...i->...", ab, ab)
    B = 2.0 * np.einsum("...i,...i->...", f, ab)
    C = np.einsum("...i,...i->...", f, f) - r * r
    disc = B * B - 4.0 * A * C
    ok = (disc >= 0) & (A > 0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    A2 = np.where(A > 0, 2.0 * A, 1.0)
    t = np.stack([(-B - sq) / A2, (-B + sq) / A2], axis=-1)
    t[~ok] = np.nan
    return t


def _crossings(a, b, c, r, a0, sweep):
    """Polar angles (about ``c``) of the points where segments ``[a, b]`` meet the arc, per segment."""
    t = line_circle_params(a, b, c, r)
    valid = np.isfinite(t) & (t >= 0.0) & (t <= 1.0)
    pts = a[:, None, :] + np.where(valid, t, 0.0)[..., None] * (b - a)[:, None, :]
    phi = np.arctan2(pts[..., 1] - c[1], pts[..., 0] - c[0])
    valid &= in_sweep(phi, a0, sweep)
    return phi, valid


def segment_arc_distance(a: np.ndarray, b: np.ndarray, c, r: float, a0: float, sweep: float) -> np.ndarray:
    """Distance from segments ``[a, b]`` ``(m, 2)`` to the arc, shape ``(m,)`` (exact; 0 where they meet)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    c = np.asarray(c, dtype=float)
    e = _ends(c, r, a0, sweep)
    d = np.minimum(point_arc_distance(a, c, r, a0, sweep), point_arc_distance(b, c, r, a0, sweep))
    d = np.minimum(d, np.minimum(_point_segment(e[0], a, b), _point_segment(e[1], a, b)))
    # interior-interior: the arc points on the normal to the segment through the centre
    ab = b - a
    den = np.einsum("mi,mi->m", ab, ab)
    t = np.einsum("mi,mi->m", c - a, ab) / np.where(den > 0, den, 1.0)
    foot = a + t[:, None] * ab
    fc = foot - c
    dist_fc = np.hypot(fc[:, 0], fc[:, 1])
    inner = (t > 0) & (t < 1) & (den > 0) & (dist_fc > 0)
    phi = np.arctan2(fc[:, 1], fc[:, 0])
    for ang, val in ((phi, np.abs(dist_fc - r)), (phi + math.pi, dist_fc + r)):
        ok = inner & in_sweep(ang, a0, sweep)
        d = np.where(ok, np.minimum(d, val), d)
    _, hit = _crossings(a, b, c, r, a0, sweep)
    return np.where(hit.any(axis=-1), 0.0, d)


def _polygon_clearance(poly, c, r, a0, sweep) -> float:
    va, vb = poly._edges
    d = segment_arc_distance(va, vb, c, r, a0, sweep)
    dmin = float(d.min())
    if dmin > 0.0:
        start = _ends(c, r, a0, sweep)[0]
        return -dmin if bool(poly.contains(start)) else dmin
    # the arc meets the boundary: split it where it does and look at every piece's midpoint
    phi, hit = _crossings(va, vb, np.asarray(c, float), r, a0, sweep)
    rel = (np.mod(phi[hit] - a0, _TWO_PI) if sweep >= 0 else np.mod(a0 - phi[hit], _TWO_PI))
    cuts = np.unique(np.concatenate([[0.0, min(abs(sweep), _TWO_PI)], rel]))
    mids = 0.5 * (cuts[:-1] + cuts[1:])
    ang = a0 + np.sign(sweep) * mids
    pts = np.stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)], axis=-1)
    sd = poly.signed_distance(pts)
    return float(min(0.0, sd.min()))


def _grid_clearance(grid, c, r, a0, sweep, tol: float) -> float:
    tol = max(float(tol), 1e-12 * r)
    dt_max = 2.0 * math.acos(max(-1.0, 1.0 - tol / r)) if tol < r else 0.5 * math.pi
    dt_max = min(dt_max, 0.5 * math.pi)
    n = max(1, int(math.ceil(abs(sweep) / dt_max)))
    dt = abs(sweep) / n
    sag = r * (1.0 - math.cos(0.5 * dt))
    p = arc_points(c, r, a0, sweep, n + 1)
    return float(np.min(grid.segment_distance(p[:-1], p[1:]))) - sag


def arc_world_clearance(world, c, r: float, a0: float, sweep: float, *, grid_tol: float | None = None,
                        stop_below: float = -math.inf) -> float:
    """Signed clearance of the arc from every obstacle of ``world`` (exact for circles and polygons,
    a lower bound for grids; see the module notes). ``inf`` without obstacles.

    ``stop_below``: return as soon as a value below it is found (a rejection needs no more)."""
    c = np.asarray(c, dtype=float)
    best = math.inf
    circ = world.circles
    if len(circ):
        best = float(np.min(point_arc_distance(circ[:, :2], c, r, a0, sweep) - circ[:, 2]))
        if best < stop_below:
            return best
    if world.polygons or world.grids:
        lo, hi = arc_bbox(c, r, a0, sweep)
        for poly, (plo, phi) in zip(world.polygons, world.polygon_boxes):
            gap = float(np.hypot(*np.maximum(0.0, np.maximum(plo - hi, lo - phi))))
            if gap >= best:
                continue
            best = min(best, _polygon_clearance(poly, c, r, a0, sweep))
            if best < stop_below:
                return best
        for grid in world.grids:
            gx0, gy0, gx1, gy1 = grid.extent
            gap = float(np.hypot(*np.maximum(0.0, np.maximum(np.array([gx0, gy0]) - hi, lo - np.array([gx1, gy1])))))
            if gap >= best:
                continue
            tol = 0.1 * grid.resolution if grid_tol is None else grid_tol
            best = min(best, _grid_clearance(grid, c, r, a0, sweep, tol))
    return best


def arc_in_bounds(world, c, r: float, a0: float, sweep: float) -> bool:
    """Whether the whole arc lies in the world's (closed) bounds (exact, through its bounding box)."""
    lo, hi = arc_bbox(c, r, a0, sweep)
    x0, y0, x1, y1 = world.bounds
    return bool(lo[0] >= x0 and lo[1] >= y0 and hi[0] <= x1 and hi[1] <= y1)
