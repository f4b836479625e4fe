"""The convex-hull certificate: a B-spline keeps the clearance if each span's Bezier hull does.

Each knot span of a B-spline is a polynomial piece lying in the convex hull of its Bezier control
points (:meth:`hybridplan.curves.BSplineCurve.bezier_points`). The exact distance from a convex
polygon ``H`` to an obstacle is the least distance from the segments joining ``H``'s points (its
edges are among them) unless the obstacle lies inside ``H``; so

* every point of ``H`` in the closed bounds, and
* every segment between two points of ``H`` at least ``clearance`` from every obstacle (exact
  segment distances of :meth:`hybridplan.world.World.segment_clearance`), and no circle centre,
  polygon vertex or occupied cell inside ``H``

prove the whole span feasible, contact included: a curve that touches the clearance boundary is
proved as soon as its hull does (the corridor refinement builds curves that way). Spans not proved
are split in two by de Casteljau's algorithm (the hulls shrink quadratically towards the curve)
up to ``max_depth`` times; a span whose end point (a point of the curve) violates the clearance
refutes the curve.

Distances are compared with a rounding slack of :func:`contact_tolerance` (``1e-12`` of the
world's scale), so that a point placed exactly on the clearance boundary (a start at the
clearance from an obstacle, a path along the bounds) counts as touching, not as colliding.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import chain

import numpy as np

from .geometry.separation import index_pairs, points_inside_hulls
from .world import World

__all__ = ["HullProof", "prove_hull", "contact_tolerance"]


def contact_tolerance(world: World) -> float:
    """Rounding slack of every distance comparison: ``1e-12`` of the world's scale."""
    return 1e-12 * max(world.size, float(np.max(np.abs(world.bounds))))


@dataclass(frozen=True)
class HullProof:
    """Outcome of :func:`prove_hull`.

    Attributes
    ----------
    proved : bool
        Clearance and bounds proved for the whole curve.
    refuted : bool
        A point of the curve is closer than the clearance or outside the bounds.
    min_clearance : float
        Lower bound of the curve's distance to the obstacles (over the proved hulls), or the
        violating point's distance when refuted.
    bounds_ok : bool
    n_hulls : int
        Hulls tested in all.
    """

    proved: bool
    refuted: bool
    min_clearance: float
    bounds_ok: bool
    n_hulls: int


def _contains_obstacle(world: World, hulls: np.ndarray, need: np.ndarray | None = None) -> np.ndarray:
    """Whether an obstacle lies (partly) inside a hull without reaching its edges, ``(S,)``.

    Called where every hull edge keeps out of every obstacle (contact allowed): an obstacle that
    meets a hull's interior then lies wholly inside the closed hull, so one point of each obstacle
    tells. A circle's centre and a polygon's first vertex serve; of an occupancy grid, the centres of
    its boundary cells (occupied cells with a free 4-neighbour): each connected occupied region has
    one, and every cell of a region inside the closed hull has its centre strictly inside it. With
    ``need`` (bool ``(S,)``) the grids are only searched in the hulls it marks (the others fail
    already).
    """
    out = np.zeros(len(hulls), dtype=bool)
    lo, hi = hulls.min(axis=1), hulls.max(axis=1)
    marks = [c[:2] for c in world.circles] + [v for poly in world.polygons for v in np.asarray(poly.vertices)[:1]]
    s_idx, p_idx = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    pts = np.asarray(marks, dtype=float).reshape(-1, 2)
    if len(pts):
        inbox = np.all((pts[None, :, :] >= lo[:, None, :]) & (pts[None, :, :] <= hi[:, None, :]), axis=-1)
        s_idx, p_idx = np.nonzero(inbox)
    hs, hp = [s_idx], [pts[p_idx]]
    sub = np.arange(len(hulls)) if need is None else np.flatnonzero(need)
    for g in world.grids:
        gs, gp = _grid_marks(g, hulls[sub])
        hs.append(sub[gs])
        hp.append(gp)
    s_all, p_all = np.concatenate(hs), np.concatenate(hp)
    if len(s_all):
        inside = points_inside_hulls(hulls[s_all], p_all)
        out[s_all[inside]] = True
    return out


def _grid_marks(grid, hulls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(hull index, boundary-cell centre)`` pairs: the grid's boundary cells within each hull's
    circumscribing disk (a KD-tree ball query, so the cost follows the cells near the hulls)."""
    tree = grid._occ_tree
    if tree is None or not len(hulls):
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
    centre = 0.5 * (hulls.min(axis=1) + hulls.max(axis=1))
    radius = np.sqrt(np.max(np.sum((hulls - centre[:, None, :]) ** 2, axis=-1), axis=1))
    lists = tree.query_ball_point(centre, radius * (1.0 + 1e-12) + 1e-300, return_sorted=False)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    if not counts.sum():
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
    cells = np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=int(counts.sum()))
    return np.repeat(np.arange(len(hulls)), counts), grid._occ_boundary[cells]


def _hull_distances(world: World, hulls: np.ndarray, floor: float | None = None) -> np.ndarray:
    """Exact distance from each hull to the nearest obstacle (negative when they overlap, ``-inf``
    when an obstacle point lies inside the hull), ``(S,)``. With ``floor > 0`` a value below it
    is only known to be below it (see :meth:`~hybridplan.world.World.segment_clearance`)."""
    i, j = index_pairs(hulls.shape[1])
    if not world.obstacles:
        return np.full(len(hulls), np.inf)
    if len(world.grids) == 1 == len(world.obstacles):
        # one grid: only each hull's least segment distance is wanted, which prunes more, and with
        # a positive floor a segment meeting the cells is known to fail without its depth
        grid = world.grids[0]
        grp = np.repeat(np.arange(len(hulls)), len(i))
        d = grid.segment_distance(hulls[:, i].reshape(-1, 2), hulls[:, j].reshape(-1, 2), floor=floor,
                                  groups=grp).reshape(len(hulls), len(i)).min(axis=1)
    else:
        d = world.segment_clearance(hulls[:, i], hulls[:, j], floor=floor).min(axis=1)
    # an obstacle point strictly inside a hull: the hull meets the obstacle's interior, whatever
    # the clearance and however small the overlap; no slack may accept it
    # (a hull already below the floor fails whatever it holds: the grids need not be searched there)
    need = None if floor is None else d >= floor
    d[_contains_obstacle(world, hulls, need)] = -np.inf
    return d


def _split(b: np.ndarray) -> np.ndarray:
    """De Casteljau split of Bezier pieces ``(S, m, 2)`` at their midpoints: the ``S`` left halves,
    then the ``S`` right halves, ``(2 S, m, 2)``.

    Written into one array (no stacking or concatenating: the tightening splits small batches
    several times, where that overhead outweighed the arithmetic), with the same averages.
    """
    s, m = b.shape[:2]
    out = np.empty((2, s, m, 2))
    out[0, :, 0], out[1, :, m - 1] = b[:, 0], b[:, -1]
    cur = b
    for r in range(1, m):
        cur = 0.5 * (cur[:, :-1] + cur[:, 1:])
        out[0, :, r], out[1, :, m - 1 - r] = cur[:, 0], cur[:, -1]
    return out.reshape(2 * s, m, 2)


def prove_hull(bezier: np.ndarray, world: World, clearance: float, *, max_depth: int = 6,
               tighten: int = 5, samples: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None) -> HullProof:
    """Prove the pieces ``bezier (n_spans, p + 1, 2)`` keep ``clearance`` and the bounds.

    Parameters
    ----------
    bezier : ndarray (n_spans, p + 1, 2)
        Bezier control points of each piece of the curve.
    world : World
    clearance : float
    max_depth : int
        Splits per piece before giving up (the curve is then neither proved nor refuted here).
    tighten : int
        Once proved, rounds of splitting the pieces nearest an obstacle to tighten the reported
        lower bound of the clearance.
    samples : callable, optional
        Returns ``(clearance, bounds margin)`` of points of the curve. Called once, when a piece
        fails before any split: a point closer than the clearance or outside the bounds (beyond
        twice the slack) lies in some hull of every subdivision, so no split can prove the curve,
        and it is refuted at once (a curve that fails the hulls usually does so, after splits that
        cost more).
    """
    tol = contact_tolerance(world)
    x0, y0, x1, y1 = world.bounds
    cur = np.asarray(bezier, dtype=float)
    proved_pieces, proved_d = [], []
    n = 0
    for depth in range(max_depth + 1):
        n += len(cur)
        # a hull closer than the clearance fails whatever its depth: only its failing is needed
        d = _hull_distances(world, cur, floor=clearance - tol)
        inb = np.all((cur[..., 0] >= x0 - tol) & (cur[..., 0] <= x1 + tol)
                     & (cur[..., 1] >= y0 - tol) & (cur[..., 1] <= y1 + tol), axis=1)
        ok = (d >= clearance - tol) & inb
        proved_pieces.append(cur[ok])
        proved_d.append(d[ok])
        bad = cur[~ok]
        if not len(bad):
            pieces, dist = np.concatenate(proved_pieces), np.concatenate(proved_d)
            lower, extra = _tighten(world, pieces, dist, tighten)
            # a child's hull lies inside its parent's, so its distance can only be larger: a smaller
            # one means a parent's distance was wrong, and nothing is claimed
            return HullProof(bool(lower >= clearance - tol), False, lower, True, n + extra)
        # end points of a piece are points of the curve: a violation there is a refutation
        ends = bad[:, [0, -1]].reshape(-1, 2)
        end_clear = world.clearance(ends) if world.obstacles else np.full(len(ends), np.inf)
        end_in = world.bounds_margin(ends) >= -tol
        if np.any(end_clear < clearance - tol) or not np.all(end_in):
            return HullProof(False, True, float(end_clear.min()), bool(np.all(end_in)), n)
        if depth == 0 and samples is not None:
            # twice the slack: a sample is computed otherwise than the hulls, and its rounding
            # must not refute a curve the hulls would prove
            s_clear, s_margin = samples()
            if np.any(s_clear < clearance - 2 * tol) or np.any(s_margin < -2 * tol):
                return HullProof(False, True, float(s_clear.min()), bool(np.all(s_margin >= -2 * tol)), n)
        if depth == max_depth:
            break
        cur = _split(bad)
    lower = float(np.concatenate(proved_d).min(initial=np.inf))
    return HullProof(False, False, lower, False, n)


def _tighten(world: World, pieces: np.ndarray, dist: np.ndarray, rounds: int, width: int = 8) -> tuple[float, int]:
    """A tighter lower bound: the ``width`` pieces nearest an obstacle are split ``rounds`` times in
    all, in two batches (first into ``2 ** ceil(rounds / 2)`` each, then the nearest again; every
    batch tested in one call, since a call's overhead outweighs its size here). A child's hull lies
    inside its parent's, so the bound only grows. Returns ``(bound, hulls tested)``."""
    n = 0
    for depth in (rounds - rounds // 2, rounds // 2):
        if not depth or not np.isfinite(dist).any():
            continue
        near = np.argsort(dist, kind="stable")[:width]
        kids = pieces[near]
        for _ in range(depth):
            kids = _split(kids)
        keep = np.ones(len(pieces), dtype=bool)
        keep[near] = False
        pieces = np.concatenate([pieces[keep], kids])
        dist = np.concatenate([dist[keep], _hull_distances(world, kids)])
        n += len(kids)
    return float(dist.min(initial=np.inf)), n
