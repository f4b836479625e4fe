"""Separating half-planes between small convex point sets and inflated obstacles.

For a unit normal ``n`` and an obstacle ``O`` grown by the clearance ``c`` the half-plane

.. math:: H(n) = \\{x : n \\cdot x \\ge h_O(n) + c\\}, \\qquad h_O(n) = \\max_{y \\in O} n \\cdot y,

never meets the interior of ``O + B_c`` (``h_O`` is the support function, and that of ``O + B_c`` is
``h_O(n) + c``), whatever ``n`` is. The choice of ``n`` only decides how much room ``H(n)`` leaves to
the point set ``Q`` it should contain: the best normal maximises the *gap*
``min_{x in Q} n . x - h_O(n)``, which for disjoint convex sets is the direction between their
closest points (the separating hyperplane theorem). When the sets touch or overlap that direction
is undefined, so edge normals of both sets are tried too (the separating axis theorem) and the
largest gap wins. Contact is legal: a point exactly on the boundary of ``H`` keeps the clearance
exactly.

Obstacles are circles (support ``n . centre + r``), convex pieces of polygons (support the
largest ``n . v`` over the piece's vertices) and the occupied cells of grids that border free
space (squares: support ``n . centre + h (|n_x| + |n_y|)``).
Point sets are the control points of B-spline spans, shape ``(n_sets, m, 2)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import chain, combinations

import numpy as np

from .decompose import convex_pieces, cross2
from .squares import grid_rectangles

__all__ = ["ConvexObstacles", "convex_obstacles", "separating_planes", "points_inside_hulls", "index_pairs"]


@dataclass(frozen=True, eq=False)
class ConvexObstacles:
    """A world's obstacles as convex sets, in the coordinates ``(p - centre) / scale``.

    Attributes
    ----------
    centers : ndarray (n_circles, 2)
    radii : ndarray (n_circles,)
    pieces : ndarray (n_pieces, E, 2)
        Counter-clockwise vertices, padded by repeating the last vertex.
    piece_sizes : ndarray (n_pieces,) of int
    piece_centers, piece_radii : ndarray
        Bounding circles of the pieces (for the spatial index).
    """

    centers: np.ndarray
    radii: np.ndarray
    pieces: np.ndarray
    piece_sizes: np.ndarray
    piece_centers: np.ndarray
    piece_radii: np.ndarray
    circle_tree: object
    piece_tree: object
    square_centers: np.ndarray = None
    square_half: np.ndarray = None
    square_tree: object = None

    @property
    def r_max(self) -> float:
        return float(self.radii.max(initial=0.0))

    @property
    def piece_r_max(self) -> float:
        return float(self.piece_radii.max(initial=0.0))

    @property
    def square_r_max(self) -> float:
        if self.square_half is None or not len(self.square_half):
            return 0.0
        return float(np.hypot(self.square_half[:, 0], self.square_half[:, 1]).max())


def _pad_pieces(raw: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    if not raw:
        return np.zeros((0, 3, 2)), np.zeros(0, dtype=int)
    e = max(len(p) for p in raw)
    out = np.empty((len(raw), e, 2))
    for k, p in enumerate(raw):
        out[k, : len(p)] = p
        out[k, len(p):] = p[-1]
    return out, np.array([len(p) for p in raw])


def _tree(points: np.ndarray):
    from scipy.spatial import cKDTree

    return cKDTree(points) if len(points) else None


@lru_cache(maxsize=32)
def _cached(world, cx: float, cy: float, scale: float, extra: tuple) -> ConvexObstacles:
    centre = np.array([cx, cy])
    c = world.circles
    centers = (c[:, :2] - centre) / scale
    radii = c[:, 2] / scale
    raw = [(piece - centre) / scale for poly in world.polygons for piece in convex_pieces(poly)]
    raw += [np.asarray(p, dtype=float) for p in extra]
    pieces, sizes = _pad_pieces(raw)
    if len(pieces):
        lo, hi = pieces.min(axis=1), pieces.max(axis=1)
        pc = 0.5 * (lo + hi)
        pr = np.linalg.norm(pieces - pc[:, None, :], axis=-1).max(axis=1)
    else:
        pc, pr = np.zeros((0, 2)), np.zeros(0)
    # occupied cells of grids: only those with a free 4-neighbour can be the nearest to free space,
    # merged into rectangles of such cells (each a convex subset of the obstacle)
    rects = [grid_rectangles(g) for g in world.grids]
    sq_c = [(c - centre) / scale for c, _ in rects]
    sq_h = [hh / scale for _, hh in rects]
    sq_c = np.concatenate(sq_c) if sq_c else np.zeros((0, 2))
    sq_h = np.concatenate(sq_h) if sq_h else np.zeros((0, 2))
    return ConvexObstacles(centers, radii, pieces, sizes, pc, pr, _tree(centers), _tree(pc), sq_c, sq_h, _tree(sq_c))


def convex_obstacles(world, centre, scale: float, extra_pieces: tuple = ()) -> ConvexObstacles:
    """The circles and convex polygon pieces of ``world`` in normalised coordinates (cached).

    ``extra_pieces`` are further convex pieces already in normalised coordinates (e.g. occupied
    grid squares near a route), as a tuple of ``(k, 2)`` arrays.
    """
    return _cached(world, float(centre[0]), float(centre[1]), float(scale), tuple(extra_pieces))


def _closest_on_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Closest points to ``p`` on segments ``[a, b]`` (broadcast, ``(..., 2)``)."""
    # per coordinate: the same products and sums as the dot products of the 2-vectors, without
    # einsum's overhead on a last axis of length 2 (about 3 times faster at these sizes)
    ax, ay = a[..., 0], a[..., 1]
    abx, aby = b[..., 0] - ax, b[..., 1] - ay
    den = abx * abx + aby * aby
    t = ((p[..., 0] - ax) * abx + (p[..., 1] - ay) * aby) / np.where(den > 0, den, 1.0)
    np.clip(t, 0.0, 1.0, out=t)
    return np.stack([ax + t * abx, ay + t * aby], axis=-1)


@lru_cache(maxsize=16)
def index_pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs ``i < j`` of ``m`` points, in the order of ``itertools.combinations`` (cached:
    ``np.triu_indices`` costs more than the small plane and distance computations that use it;
    read-only)."""
    i, j = np.triu_indices(m, k=1)
    i.flags.writeable = j.flags.writeable = False
    return i, j


@lru_cache(maxsize=16)
def _triples(m: int) -> np.ndarray:
    """The index triples ``a < b < c`` of ``m`` points, ``(3, T)`` (cached, read-only)."""
    out = np.array(list(combinations(range(m), 3)), dtype=np.intp).reshape(-1, 3).T.copy()
    out.flags.writeable = False
    return out


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nrm = np.linalg.norm(v, axis=-1)
    ok = nrm > 1e-300
    return v / np.where(ok, nrm, 1.0)[..., None], ok


def _circle_planes(sets: np.ndarray, obs: ConvexObstacles, s_idx: np.ndarray, o_idx: np.ndarray, clearance: float):
    q = sets[s_idx]                                   # (P, m, 2)
    o = obs.centers[o_idx]                            # (P, 2)
    i, j = index_pairs(q.shape[1])
    cand = _closest_on_segments(o[:, None, :], q[:, i], q[:, j])  # (P, npairs, 2)
    d = np.linalg.norm(cand - o[:, None, :], axis=-1)
    k = np.argmin(d, axis=1)
    p = cand[np.arange(len(k)), k]
    n, ok = _unit(p - o)
    # inside the hull, or the hull passes through the centre: push away from the centre of mass
    inside = points_inside_hulls(q, o) | ~ok
    if np.any(inside):
        alt, ok2 = _unit(q[inside].mean(axis=1) - o[inside])
        alt[~ok2] = (1.0, 0.0)
        n[inside] = alt
    b = np.einsum("ij,ij->i", n, o) + obs.radii[o_idx] + clearance
    return n, b


def points_inside_hulls(hulls: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Whether each point lies strictly inside its hull: ``hulls (S, m, 2)``, ``points (S, 2)`` -> ``(S,)``.

    A point is strictly inside the convex hull of a small set iff it is strictly inside one of the
    triangles of the set's points (points on the hull's diagonals are caught by distance tests).
    """
    a, b, c = _triples(hulls.shape[1])
    if not a.size:
        return np.zeros(len(points), dtype=bool)
    # all triangles at once: (S, T, 2) corners against the points broadcast along T
    pa, pb, pc = hulls[:, a], hulls[:, b], hulls[:, c]
    x = np.asarray(points)[:, None, :]
    d1 = cross2(pb - pa, x - pa)
    d2 = cross2(pc - pb, x - pb)
    d3 = cross2(pa - pc, x - pc)
    return (((d1 > 0) & (d2 > 0) & (d3 > 0)) | ((d1 < 0) & (d2 < 0) & (d3 < 0))).any(axis=1)


def _piece_planes(sets: np.ndarray, obs: ConvexObstacles, s_idx: np.ndarray, k_idx: np.ndarray, clearance: float):
    q = sets[s_idx]                                   # (P, m, 2)
    v = obs.pieces[k_idx]                             # (P, E, 2)
    w = np.roll(v, -1, axis=1)
    # the last real vertex closes the piece: fix the wrap edge of padded pieces
    sizes = obs.piece_sizes[k_idx]
    rows = np.arange(len(k_idx))
    w[rows, sizes - 1] = v[rows, 0]
    i, j = index_pairs(q.shape[1])
    # candidate 1: closest points (vertices of q to edges of v, vertices of v to pair segments of q)
    c1 = _closest_on_segments(q[:, :, None, :], v[:, None, :, :], w[:, None, :, :])   # (P, m, E, 2)
    d1 = q[:, :, None, :] - c1
    c2 = _closest_on_segments(v[:, :, None, :], q[:, None, i, :], q[:, None, j, :])   # (P, E, npairs, 2)
    d2 = c2 - v[:, :, None, :]
    dirs = np.concatenate([d1.reshape(len(q), -1, 2), d2.reshape(len(q), -1, 2)], axis=1)
    k = np.argmin(dirs[..., 0] * dirs[..., 0] + dirs[..., 1] * dirs[..., 1], axis=1)   # (einsum: 5x slower here)
    closest, closest_ok = _unit(dirs[rows, k])
    sup1 = np.einsum("pi,pvi->pv", closest, v).max(axis=-1)
    gap1 = np.where(closest_ok, np.einsum("pi,pmi->pm", closest, q).min(axis=-1) - sup1, -np.inf)
    n, b = closest.copy(), sup1 + clearance
    # disjoint sets: the closest-point direction is the best normal. Touching or overlapping sets
    # (gap ~ 0 or less) also try the piece's edge normals and both normals of q's pair segments
    hard = np.flatnonzero(gap1 <= 1e-12)
    if len(hard):
        qh, vh = q[hard], v[hard]
        e = w[hard] - vh
        edge_n, edge_ok = _unit(np.stack([e[..., 1], -e[..., 0]], axis=-1))
        sg = qh[:, j] - qh[:, i]
        seg_n, seg_ok = _unit(np.stack([sg[..., 1], -sg[..., 0]], axis=-1))
        cands = np.concatenate([closest[hard][:, None, :], edge_n, seg_n, -seg_n], axis=1)     # (H, C, 2)
        valid = np.concatenate([closest_ok[hard][:, None], edge_ok, seg_ok, seg_ok], axis=1)
        support = np.einsum("pci,pvi->pcv", cands, vh).max(axis=-1)
        low = np.einsum("pci,pmi->pcm", cands, qh).min(axis=-1)
        gap = np.where(valid, low - support, -np.inf)
        best = np.argmax(gap, axis=1)
        hr = np.arange(len(hard))
        n[hard] = cands[hr, best]
        b[hard] = support[hr, best] + clearance
    return n, b


_SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def _square_pieces(obs: ConvexObstacles, idx: np.ndarray) -> ConvexObstacles:
    """The squares ``idx`` as convex pieces (a view for :func:`_piece_planes`)."""
    v = obs.square_centers[idx][:, None, :] + obs.square_half[idx][:, None, :] * _SQUARE
    return ConvexObstacles(obs.centers, obs.radii, v, np.full(len(idx), 4), obs.square_centers[idx],
                           np.hypot(obs.square_half[idx, 0], obs.square_half[idx, 1]), None, None)


def _square_planes(sets, obs, s_idx, q_idx, clearance):
    """:func:`_piece_planes` for axis-aligned squares, with their support in closed form.

    The closest points of a set and a square it does not meet are a vertex of the set and its
    clamp into the square, or a corner of the square and its nearest point on a segment of the
    set; the pairs that touch or overlap go through :func:`_piece_planes` (edge normals tried).
    """
    q = sets[s_idx]                                   # (P, m, 2)
    c = obs.square_centers[q_idx]                     # (P, 2)
    h = obs.square_half[q_idx]                        # (P, 2): half-sides along x and y
    lo, hi = c - h, c + h
    d1 = q - np.clip(q, lo[:, None, :], hi[:, None, :])                       # (P, m, 2)
    v = c[:, None, :] + h[:, None, :] * _SQUARE                               # (P, 4, 2)
    i, j = index_pairs(q.shape[1])
    d2 = _closest_on_segments(v[:, :, None, :], q[:, None, i, :], q[:, None, j, :]) - v[:, :, None, :]
    dirs = np.concatenate([d1, d2.reshape(len(q), -1, 2)], axis=1)
    rows = np.arange(len(q))
    k = np.argmin(dirs[..., 0] ** 2 + dirs[..., 1] ** 2, axis=1)
    n, ok = _unit(dirs[rows, k])
    sup = n[:, 0] * c[:, 0] + n[:, 1] * c[:, 1] + h[:, 0] * np.abs(n[:, 0]) + h[:, 1] * np.abs(n[:, 1])
    low = np.minimum.reduce([q[:, t, 0] * n[:, 0] + q[:, t, 1] * n[:, 1] for t in range(q.shape[1])])
    b = sup + clearance
    hard = np.flatnonzero(~ok | (low - sup <= 1e-12))
    if len(hard):
        view = _square_pieces(obs, q_idx[hard])
        n[hard], b[hard] = _piece_planes(sets, view, s_idx[hard], np.arange(len(hard)), clearance)
    return n, b


def _support(kind: int, obs: ConvexObstacles, idx: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Support ``max_{y in O} n . y`` of obstacles ``idx`` of a class in directions ``n`` (..., 2)
    (``idx`` broadcast against the leading axes of ``n``)."""
    if kind == 0:
        return np.einsum("...i,...i->...", n, obs.centers[idx]) + obs.radii[idx]
    if kind == 1:
        return np.einsum("...i,...vi->...v", n, obs.pieces[idx]).max(axis=-1)
    c, h = obs.square_centers[idx], obs.square_half[idx]
    nx, ny = n[..., 0], n[..., 1]
    return (nx * c[..., 0] + ny * c[..., 1]) + h[..., 0] * np.abs(nx) + h[..., 1] * np.abs(ny)


def _prune(set_index, normals, offsets, kinds, idx, obs, clearance, gap, few: int = 4, block: int = 2_000_000):
    """Drop planes whose obstacle another plane of the same set already excludes.

    Sets are visited plane by plane in order of increasing slack (the tightest first); a plane is
    kept unless its obstacle, grown by the clearance, lies wholly beyond a plane kept before it. A
    dropped plane's obstacle is then still separated from the set by the plane that excludes it, so
    nothing is lost; along a wall of grid cells one plane stands for the whole wall. Sets with at
    most ``few`` planes are left as they are.

    All sets are swept at once: their planes are laid out in a padded ``(sets, K)`` table, the
    exclusions as a ``(sets, K, K)`` table (in blocks of at most ``block`` entries), and each
    round keeps every set's first live plane and kills what it excludes.
    """
    order = np.lexsort((gap, set_index))
    set_index, normals, offsets, kinds, idx, gap = (x[order] for x in (set_index, normals, offsets, kinds, idx, gap))
    bounds = np.flatnonzero(set_index[1:] != set_index[:-1]) + 1
    starts = np.concatenate([[0], bounds])
    ends = np.concatenate([bounds, [len(set_index)]])
    sizes = ends - starts
    # the planes of small sets are all kept (every plane of a set is laid out in one run)
    keep = np.repeat(sizes <= few, sizes)
    big = np.flatnonzero(sizes > few)
    big = big[np.argsort(sizes[big], kind="stable")]
    g0 = 0
    while g0 < len(big):
        K = int(sizes[big[g0]])
        g1 = g0 + 1
        while g1 < len(big) and (g1 + 1 - g0) * int(sizes[big[g1]]) ** 2 <= block:
            g1 += 1
        grp = big[g0:g1]
        K = int(sizes[grp].max())
        pos = starts[grp][:, None] + np.arange(K)[None, :]                   # (G, K)
        valid = np.arange(K)[None, :] < sizes[grp][:, None]
        pos = np.where(valid, pos, starts[grp][:, None])
        nn = normals[pos]                                                    # (G, K, 2)
        kk, ii = kinds[pos], idx[pos]
        # sup[g, r, s]: support of obstacle s of set g in the direction of plane r
        sup = np.full((len(grp), K, K), np.inf)
        for kind in (0, 1, 2):
            cols = kk == kind
            if not np.any(cols & valid):
                continue
            gi, si = np.nonzero(cols & valid)
            # (each obstacle gathered once, broadcast against the set's K directions)
            sup[gi, :, si] = _support(kind, obs, ii[gi, si][:, None], nn[gi])
        excluded = sup + clearance <= offsets[pos][:, :, None] + 1e-15
        alive = valid.copy()
        rows = np.arange(len(grp))
        while True:
            live = alive.any(axis=1)
            if not live.any():
                break
            g = rows[live]
            first = np.argmax(alive[g], axis=1)
            keep[pos[g, first]] = True
            alive[g] &= ~excluded[g, first]
            alive[g, first] = False
        g0 = g1
    return set_index[keep], normals[keep], offsets[keep]


def separating_planes(sets: np.ndarray, obs: ConvexObstacles, clearance: float, reach: float,
                      prune: bool = True):
    """Half-planes separating each point set from every inflated obstacle within ``reach`` of it.

    Parameters
    ----------
    sets : ndarray (n_sets, m, 2)
        Point sets (normalised coordinates), e.g. the control points of each B-spline span.
    obs : ConvexObstacles
    clearance : float
        Normalised clearance ``c``; the planes exclude every obstacle grown by ``c``.
    reach : float
        Obstacles farther than ``reach`` (from every point of a set's bounding circle, grown
        obstacle included) get no plane for that set; nor do grid squares whose plane leaves every
        point of the set at least ``reach`` of slack (the grown square is then at least ``reach``
        from every point of the set).
    prune : bool
        Drop the planes made redundant by tighter planes of the same set (see :func:`_prune`).

    Returns
    -------
    set_index : ndarray (n_planes,) of int
    normals : ndarray (n_planes, 2)
        Unit normals ``n``; the plane is ``n . x >= offset``.
    offsets : ndarray (n_planes,)
    """
    sets = np.asarray(sets, dtype=float)
    centre = 0.5 * (sets.min(axis=1) + sets.max(axis=1))
    radius = np.linalg.norm(sets - centre[:, None, :], axis=-1).max(axis=1)
    out_s, out_n, out_b, out_k, out_i = [], [], [], [], []
    for kind, tree, r_max, fn in ((0, obs.circle_tree, obs.r_max, _circle_planes),
                                  (1, obs.piece_tree, obs.piece_r_max, _piece_planes),
                                  (2, obs.square_tree, obs.square_r_max, _square_planes)):
        if tree is None:
            continue
        hits = tree.query_ball_point(centre, radius + reach + r_max + clearance)
        counts = np.fromiter(map(len, hits), dtype=int, count=len(hits))
        total = int(counts.sum())
        if not total:
            continue
        s_idx = np.repeat(np.arange(len(sets)), counts)
        o_idx = np.fromiter(chain.from_iterable(hits), dtype=int, count=total)
        if kind == 2:
            # the plane below leaves a set at least the distance from its bounding box to the
            # rectangle, less the clearance, of slack: rectangles that far (with a margin for
            # rounding) would be dropped below, so they are not measured
            lo_s, hi_s = sets.min(axis=1)[s_idx], sets.max(axis=1)[s_idx]
            c, hh = obs.square_centers[o_idx], obs.square_half[o_idx]
            gx = np.maximum(0.0, np.maximum(lo_s - (c + hh), (c - hh) - hi_s))
            keep = np.hypot(gx[:, 0], gx[:, 1]) - clearance < reach * (1.0 + 1e-9) + 1e-12
            s_idx, o_idx = s_idx[keep], o_idx[keep]
            if not len(s_idx):
                continue
        n, b = fn(sets, obs, s_idx, o_idx, clearance)
        if kind == 2:
            # grid squares come by the thousand along walls: a square plane that leaves every point
            # of its set at least `reach` of slack is dropped (the grown square is then farther than
            # `reach` from every point, as for obstacles beyond the ball query)
            near = np.einsum("qi,qri->qr", n, sets[s_idx]).min(axis=1) - b < reach
            s_idx, o_idx, n, b = s_idx[near], o_idx[near], n[near], b[near]
        out_s.append(s_idx)
        out_n.append(n)
        out_b.append(b)
        out_k.append(np.full(len(s_idx), kind))
        out_i.append(o_idx)
    if not out_s:
        return np.zeros(0, dtype=int), np.zeros((0, 2)), np.zeros(0)
    si, nn, bb = np.concatenate(out_s), np.concatenate(out_n), np.concatenate(out_b)
    if prune:
        gap = np.einsum("qi,qri->qr", nn, sets[si]).min(axis=1) - bb
        kinds = np.concatenate(out_k)
        # grid rectangles come several to a set even along one wall: with them every set is pruned
        few = 1 if np.any(kinds == 2) else 4
        si, nn, bb = _prune(si, nn, bb, kinds, np.concatenate(out_i), obs, clearance, gap, few=few)
    return si, nn, bb
