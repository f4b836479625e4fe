"""Warm start of the refinement: least-squares fit, repair of infeasible paths, automatic size.

The initial curve (typically the PSO result, often clipping obstacles between its samples) is
*repaired* (:func:`repair_polyline`: each crossing of a cluster of overlapping circles is shifted
to one side as a whole, points in polygons move to the boundary) and *fitted*
(:func:`fit_curve`) onto the refined spline, whose size :func:`auto_n_ctrl` picks from the
obstacles near the initial curve. numpy and scipy only.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ...curves import BSplineCurve, basis_matrix, clamped_uniform_knots
from ...scenario import Scenario
from ...world import Polygon, World
from .geometry import _sample_violation
from .options import N_CTRL_BUCKETS, RefineOptions


def fit_curve(
    initial: BSplineCurve | np.ndarray,
    n_ctrl: int,
    degree: int,
    start: np.ndarray,
    goal: np.ndarray,
    n_fit: int | None = None,
) -> np.ndarray:
    """Least-squares fit of a curve (or polyline) onto a clamped uniform B-spline, ends fixed.

    The target points are taken at evenly spaced *arc length* along ``initial`` and matched to
    evenly spaced parameters, so the fit is close to constant speed -- where the energy objective
    wants it -- whatever the initial parametrisation.

    Parameters
    ----------
    initial : BSplineCurve or ndarray (k, 2)
        The curve, or a polyline (e.g. a graph path).
    n_ctrl, degree : int
        The target spline.
    start, goal : ndarray (2,)
        The fixed first and last control points.
    n_fit : int, optional
        Target points (default ``max(200, 8 n_ctrl)``).

    Returns
    -------
    ndarray, shape (n_ctrl, 2)
        Control points, world units.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    if isinstance(initial, BSplineCurve):
        dense = initial.sample(max(2000, 20 * n_ctrl))
    else:
        dense = np.asarray(initial, dtype=float).reshape(-1, 2)
    dense = np.vstack([start, dense[1:-1], goal]) if len(dense) >= 2 else np.vstack([start, goal])
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n_fit = n_fit or max(200, 8 * n_ctrl)
    t = np.linspace(0.0, 1.0, n_fit)
    if s[-1] <= 0:
        pts = start + t[:, None] * (goal - start)
    else:
        target = t * s[-1]
        pts = np.stack([np.interp(target, s, dense[:, 0]), np.interp(target, s, dense[:, 1])], axis=1)
    A = basis_matrix(clamped_uniform_knots(n_ctrl, degree), degree, t, 0)
    rhs = pts - np.outer(A[:, 0], start) - np.outer(A[:, -1], goal)
    inner, *_ = np.linalg.lstsq(A[:, 1:-1], rhs, rcond=None)
    return np.vstack([start, inner, goal])


def _nearest_on_polygon(poly: Polygon, pts: np.ndarray) -> np.ndarray:
    """Nearest boundary point of ``poly`` to each of ``pts`` ``(m, 2)``."""
    a = np.asarray(poly.vertices, dtype=float)
    b = np.roll(a, -1, axis=0)
    ab = b - a
    t = np.einsum("mei,ei->me", pts[:, None, :] - a, ab) / np.einsum("ei,ei->e", ab, ab)
    q = a + np.clip(t, 0.0, 1.0)[..., None] * ab            # (m, e, 2)
    d = np.linalg.norm(pts[:, None, :] - q, axis=-1)
    return q[np.arange(len(pts)), np.argmin(d, axis=1)]


@lru_cache(maxsize=32)
def _clusters(world: World, required: float) -> np.ndarray:
    """Connected-component label of every circle, grown by ``required``, among overlapping ones."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    c = world.circles
    n = len(c)
    if n == 0:
        return np.zeros(0, dtype=int)
    R = c[:, 2] + required
    pairs = np.array(sorted(cKDTree(c[:, :2]).query_pairs(2.0 * float(R.max()))), dtype=int).reshape(-1, 2)
    if len(pairs):
        d = np.linalg.norm(c[pairs[:, 0], :2] - c[pairs[:, 1], :2], axis=1)
        pairs = pairs[d < R[pairs[:, 0]] + R[pairs[:, 1]]]
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


def _push_out_of_circles(world: World, p: np.ndarray, required: float) -> bool:
    """One repair pass over the circles (in place); returns whether any point was inside.

    Consecutive points inside one *cluster* of overlapping circles form a crossing. The whole
    crossing is shifted to one side of its chord, perpendicular to it, until every point is
    outside the cluster: pushing each point away from its own circle's centre instead would send
    the points near two overlapping circles to different sides and leave the path split across
    the cluster. The side is the one the points' offsets from their circles' centres favour.
    """
    c = world.circles
    if not len(c):
        return False
    R = c[:, 2] + 1.01 * required
    inner = p[1:-1]
    diff = inner[:, None, :] - c[None, :, :2]
    dist = np.linalg.norm(diff, axis=2)
    inside = dist < R
    hit = inside.any(axis=1)
    if not np.any(hit):
        return False
    labels = _clusters(world, float(1.01 * required))
    # the cluster of each hit point: that of its deepest circle
    depth = np.where(inside, R - dist, -np.inf)
    k = np.argmax(depth, axis=1)
    lab = np.where(hit, labels[k], -1)
    idx = np.nonzero(hit)[0]
    # runs of consecutive hit points in the same cluster
    breaks = np.nonzero((np.diff(idx) > 1) | (np.diff(lab[idx]) != 0))[0]
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(idx) - 1]])
    for s0, s1 in zip(starts, ends):
        i0, i1 = idx[s0], idx[s1]            # indices into inner; p index is +1
        a, b = p[i0], p[i1 + 2]              # the outside points around the crossing
        u = b - a
        nu = np.linalg.norm(u)
        u = u / nu if nu > 0 else np.array([1.0, 0.0])
        nrm = np.array([-u[1], u[0]])
        members = np.nonzero(labels == lab[i0])[0]
        cc, rr = c[members, :2], R[members]
        run = inner[i0 : i1 + 1]
        off = run - c[k[i0 : i1 + 1], :2]
        side = 1.0 if float(np.sum(off @ nrm)) >= 0 else -1.0
        v = side * nrm
        for j in range(len(run)):
            q = run[j].copy()
            for _ in range(len(members) + 1):
                d = q - cc
                t_in = np.einsum("ij,ij->i", d, d) < rr**2
                if not np.any(t_in):
                    break
                # exit distance along v from every containing circle: the farthest one
                dv = d[t_in] @ v
                disc = rr[t_in] ** 2 - (np.einsum("ij,ij->i", d[t_in], d[t_in]) - dv**2)
                q = q + v * float(np.max(-dv + np.sqrt(np.maximum(disc, 0.0)))) * 1.0000001
            run[j] = q
        inner[i0 : i1 + 1] = run
    p[1:-1] = inner
    return True


def repair_polyline(world: World, pts: np.ndarray, required: float, n_iter: int = 6) -> np.ndarray:
    """Push the points of a polyline out of the obstacles they are in (or within ``required`` of).

    A local optimiser started from a path that crosses an obstacle tends to split it: samples on
    either side of the centre leave on either side, and the path is left stuck across. Here each
    crossing of a cluster of overlapping circles is shifted as a whole to one side (see
    :func:`_push_out_of_circles`), and points in a polygon move to its nearest boundary point, so
    the path keeps a consistent homotopy class. Passes repeat (``n_iter``) since a shift can land
    in another obstacle.

    Parameters
    ----------
    world : World
    pts : ndarray (m, 2)
        The polyline, start and goal first and last (they are never moved).
    required : float
        Distance to keep from the obstacles' surfaces, metres.

    Returns
    -------
    ndarray (m, 2)
    """
    p = np.array(pts, dtype=float)
    if not world.obstacles or len(p) < 3:
        return p
    for _ in range(n_iter):
        moved = _push_out_of_circles(world, p, required)
        for poly in world.polygons:
            q = p[1:-1]
            sd = poly.signed_distance(q)
            sel = sd < required
            if not np.any(sel):
                continue
            moved = True
            pp = q[sel]
            near = _nearest_on_polygon(poly, pp)
            inside = poly.contains(pp)
            d = np.where(inside[:, None], near - pp, pp - near)
            dirn = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
            q[sel] = near + dirn * (1.01 * required)
            p[1:-1] = q
        if not moved:
            break
    return p


def auto_n_ctrl(scenario: Scenario, initial_points: np.ndarray, degree: int = 3) -> int:
    """The control-point count of the refined spline, from the obstacles near the initial curve.

    The shortest path is made of straight pieces and arcs around the obstacles it touches; a uniform
    spline needs a few control points per arc to follow it closely. The rule counts the obstacles
    ``n_near`` whose surface lies within ``0.02 D`` (``D`` the world's diagonal) of the initial
    curve's samples, and takes ``24 + 2 n_near`` control points, rounded up to the next of
    :data:`N_CTRL_BUCKETS` (so that NLP shapes, hence cached solvers, recur), at most 128.

    Parameters
    ----------
    scenario : Scenario
    initial_points : ndarray (k, 2)
        Samples of the initial curve.
    degree : int
    """
    world = scenario.world
    pts = np.asarray(initial_points, dtype=float)
    n_near = 0
    if world.obstacles:
        d = world.signed_distances(pts)  # (k, n_obs)
        n_near = int(np.count_nonzero(d.min(axis=0) <= 0.02 * world.size))
    want = max(24 + 2 * n_near, degree + 1)
    for b in N_CTRL_BUCKETS:
        if want <= b:
            return b
    return N_CTRL_BUCKETS[-1]


def _initial_points(initial: BSplineCurve | np.ndarray) -> np.ndarray:
    """400 samples of the initial curve, or of a polyline resampled evenly by arc length."""
    if isinstance(initial, BSplineCurve):
        init_pts = initial.sample(400)
    else:
        # a polyline (e.g. just start and goal): resample it evenly by arc length
        poly = np.asarray(initial, dtype=float).reshape(-1, 2)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
        t = np.linspace(0.0, s[-1], 400)
        init_pts = np.stack([np.interp(t, s, poly[:, 0]), np.interp(t, s, poly[:, 1])], axis=1) if s[-1] > 0 else poly
    return init_pts


def _warm_start(scenario: Scenario, initial: BSplineCurve | np.ndarray, init_pts: np.ndarray,
                options: RefineOptions) -> tuple[int, int, np.ndarray]:
    """The refined spline's size and its first control points: repaired, fitted, inside the bounds.

    Returns
    -------
    n_ctrl, n_samples : int
    cp : ndarray (n_ctrl, 2)
        Control points, world units (start and goal first and last).
    """
    world = scenario.world
    start = np.asarray(scenario.start, dtype=float)
    goal = np.asarray(scenario.goal, dtype=float)
    deg = options.degree
    n_ctrl = options.n_ctrl if options.n_ctrl is not None else auto_n_ctrl(scenario, init_pts, deg)
    n_s = options.n_samples if options.n_samples is not None else options.samples_per_ctrl * n_ctrl
    n_s = max(n_s, n_ctrl + 2)
    dense = initial.sample(max(400, 2 * n_s)) if isinstance(initial, BSplineCurve) else init_pts
    dense = np.vstack([start, dense[1:-1], goal])
    required = scenario.clearance + 1e-3 * world.size
    repaired = repair_polyline(world, dense, required)
    cp = fit_curve(repaired, n_ctrl, deg, start, goal)
    # the least-squares fit smooths the repaired corners back into the obstacles a little:
    # alternate repair and fit a few times (cheap, numpy only)
    for _ in range(options.repair_passes):
        pts = BSplineCurve.clamped(cp, deg).sample(len(dense))
        if not np.any(_sample_violation(world, pts, scenario.clearance) > 0):
            break
        cp = fit_curve(repair_polyline(world, pts, required), n_ctrl, deg, start, goal)
    x0, y0, x1, y1 = world.bounds
    eps = 1e-9 * world.size
    cp[1:-1, 0] = np.clip(cp[1:-1, 0], x0 + eps, x1 - eps)
    cp[1:-1, 1] = np.clip(cp[1:-1, 1], y0 + eps, y1 - eps)
    return n_ctrl, n_s, cp
