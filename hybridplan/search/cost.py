"""The seed paper's path cost, batch-first: ``cost = L * (1 + beta * violation)``.

``L`` is the length of the sampled polyline. ``violation`` is the mean, over samples and obstacles,
of the normalised penetration

    max(0, (clearance - sd) / (depth + clearance))

with ``sd`` the signed distance to the obstacle and ``depth`` its largest inner distance (a circle's
radius, a polygon's inradius). For a circle this is exactly the seed's ``max(0, 1 - d / r)`` with
``d`` the distance to the centre and ``r`` the radius grown by the clearance; for a polygon it is the
analogous penetration depth of the polygon grown by the clearance, normalised to 1 at its deepest
point. An occupancy grid counts as one obstacle whose ``depth`` is its largest inner distance; its
``sd`` in the cost is the grid's bilinear smooth field (``OccupancyGrid.smooth_distance(...,
method="linear")``, within 0.914 cells of the exact distance, and about a hundred times faster than
the exact one). Samples outside the bounds add ``mean(max(0, -bounds_margin) / (0.01 * diagonal))``, which is
zero for every B-spline of control points inside the bounds (convex hull) and so leaves the seed's
figures unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world import World

__all__ = ["CostTerms", "seed_cost", "seed_cost_xy", "DEFAULT_BETA"]

#: the seed paper's penalty weight
DEFAULT_BETA = 100.0


@dataclass(frozen=True)
class CostTerms:
    """Cost and its parts for a batch of paths, each of shape ``(batch,)``."""

    cost: np.ndarray
    length: np.ndarray
    violation: np.ndarray


def seed_cost(samples: np.ndarray, world: World, clearance: float = 0.0, beta: float = DEFAULT_BETA) -> CostTerms:
    """Seed cost of sampled paths.

    Parameters
    ----------
    samples : ndarray, shape (..., n_samples, 2)
        Points along each path (batch axes first).
    world : World
    clearance : float
        Required clearance, metres; obstacles are grown by it.
    beta : float
        Penalty weight (the seed's 100).

    Returns
    -------
    CostTerms
        ``cost``, ``length`` and ``violation``, each of shape ``samples.shape[:-2]``.
    """
    samples = np.asarray(samples, dtype=float)
    batch = samples.shape[:-2]
    m = samples.shape[-2]
    xs = samples[..., 0].reshape(-1, m)
    ys = samples[..., 1].reshape(-1, m)
    t = seed_cost_xy(xs, ys, world, clearance, beta)
    return CostTerms(t.cost.reshape(batch), t.length.reshape(batch), t.violation.reshape(batch))


def seed_cost_xy(xs: np.ndarray, ys: np.ndarray, world: World, clearance: float = 0.0,
                 beta: float = DEFAULT_BETA) -> CostTerms:
    """:func:`seed_cost` with the coordinates apart: ``xs`` and ``ys`` of shape ``(batch, n_samples)``.

    The swarm's hot path: sample coordinates come straight out of two matrix products.
    """
    n_batch, n_samples = xs.shape
    # sqrt(dx^2 + dy^2) in place: np.hypot is several times slower on these sizes
    dx = np.diff(xs, axis=1)
    dy = np.diff(ys, axis=1)
    dx *= dx
    dy *= dy
    dx += dy
    length = np.sqrt(dx, out=dx).sum(axis=1)
    if world.obstacles:
        total = _circle_penetration(xs, ys, world, clearance)
        if world.polygons:
            total = total + _polygon_penetration(xs, ys, world, clearance)
        if world.grids:
            pts = np.stack([xs, ys], axis=-1)
            for grid in world.grids:
                sd = grid.smooth_distance(pts, world.bounds, method="linear")
                pen = np.maximum(0.0, (clearance - sd) / (grid.depth + clearance))
                total = total + pen.sum(axis=-1)
        violation = total / (n_samples * len(world.obstacles))
    else:
        violation = np.zeros(n_batch)
    x0, y0, x1, y1 = world.bounds
    if xs.min() < x0 or xs.max() > x1 or ys.min() < y0 or ys.max() > y1:
        out = np.maximum(0.0, -world.bounds_margin(np.stack([xs, ys], axis=-1)))
        violation = violation + (out / (0.01 * world.size)).mean(axis=-1)
    return CostTerms(length * (1.0 + beta * violation), length, violation)


def _polygon_penetration(xs: np.ndarray, ys: np.ndarray, world: World, clearance: float) -> np.ndarray:
    """Sum over samples and polygons of ``max(0, (clearance - sd) / (depth + clearance))``, ``(batch,)``.

    Only samples inside a polygon's bounding box grown by the clearance can be closer than the
    clearance, so only those are measured (most samples are far from most polygons).
    """
    n_batch, n_samples = xs.shape
    px, py = xs.reshape(-1), ys.reshape(-1)
    total = np.zeros(n_batch)
    for poly, (lo, hi) in zip(world.polygons, world.polygon_boxes):
        near = np.flatnonzero((px >= lo[0] - clearance) & (px <= hi[0] + clearance)
                              & (py >= lo[1] - clearance) & (py <= hi[1] + clearance))
        if not len(near):
            continue
        sd = poly.signed_distance(np.stack([px[near], py[near]], axis=-1))
        pen = np.maximum(0.0, (clearance - sd) / (poly.depth + clearance))
        total += np.bincount(near // n_samples, weights=pen, minlength=n_batch)
    return total


#: above this many circles the overlapping sample-circle pairs are found with KD-trees
KD_CIRCLES = 64


def _circle_penetration_kd(xs: np.ndarray, ys: np.ndarray, world: World, clearance: float) -> np.ndarray:
    """:func:`_circle_penetration` for many circles: every sample-circle pair closer than the largest
    grown radius comes out of one KD-tree range query (all pairs, so the sum is the same)."""
    from scipy.spatial import cKDTree

    n_batch, n_samples = xs.shape
    c = world.circles
    tree = world.circle_tree
    pts = np.stack([xs.reshape(-1), ys.reshape(-1)], axis=1)
    grown = c[:, 2] + clearance
    pairs = tree.sparse_distance_matrix(cKDTree(pts), float(grown.max()), output_type="ndarray")
    pen = np.maximum(0.0, 1.0 - pairs["v"] / grown[pairs["i"]])
    return np.bincount(pairs["j"] // n_samples, weights=pen, minlength=n_batch)


def _circle_penetration(xs: np.ndarray, ys: np.ndarray, world: World, clearance: float) -> np.ndarray:
    """Sum over samples and circles of ``max(0, 1 - d / (r + clearance))``, shape ``(batch,)``.

    Only pairs that overlap need a square root. Overlap is screened for all pairs with one matrix
    product (``|p|^2 - 2 p.c < R^2 - |c|^2``, coordinates about the world's centre, with a slack for
    rounding), which keeps to one large temporary; overlapping pairs are then measured exactly.
    """
    n_batch, n_samples = xs.shape
    c = world.circles
    if not len(c):
        return np.zeros(n_batch)
    if len(c) > KD_CIRCLES:
        return _circle_penetration_kd(xs, ys, world, clearance)
    x0, y0, x1, y1 = world.bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    px = xs.reshape(-1) - cx
    py = ys.reshape(-1) - cy
    ccx, ccy = c[:, 0] - cx, c[:, 1] - cy
    grown = c[:, 2] + clearance
    # |p - c|^2 < R^2  <=>  |p|^2 - 2 c.p < R^2 - |c|^2 : one product, one in-place add, one compare
    g = np.stack([-2.0 * ccx, -2.0 * ccy], axis=1) @ np.stack([px, py])  # (n_circles, n_points)
    g += px * px + py * py
    limit = grown * grown + 1e-9 * world.size**2 - (ccx * ccx + ccy * ccy)
    # flatnonzero + divmod: np.nonzero on a 2-D mask is several times slower
    rows, cols = np.divmod(np.flatnonzero(g < limit[:, None]), g.shape[1])
    ex, ey = px[cols] - ccx[rows], py[cols] - ccy[rows]
    d = np.sqrt(ex * ex + ey * ey)
    pen = np.maximum(0.0, 1.0 - d / grown[rows])
    return np.bincount(cols // n_samples, weights=pen, minlength=n_batch)
