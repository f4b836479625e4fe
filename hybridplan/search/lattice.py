"""Shortest-path search on a lattice: the warm start of the refinement where the oracle stops.

The PSO's three free control points cannot thread doors and aisles, and the exact oracle
(:mod:`hybridplan.search.oracle`) stops at its work limit on occupancy grids with very many corners
(speckle noise). :func:`grid_search` finds a route
through any world (grids, circles, polygons, mixed) by Dijkstra's algorithm over a lattice of
nodes, then pulls the node path taut into a short polyline. The result is a *warm start*, not an
optimum: its length is that of a path on the lattice, shortcut.

Lattice
    Nodes ``(ax + j c, ay + i c)`` with spacing ``c = k r`` (``r`` the finest grid resolution,
    ``k >= 1`` an integer: ``k ~ clearance / (3 r)``, raised until there are at most ``max_nodes``
    nodes, so that a 1000 x 1000 map is searched in well under a second). With a grid in the world
    the nodes sit on the centres of its cells, where its distance field (the Euclidean distance
    transform, :meth:`~hybridplan.grid.OccupancyGrid.field`) is within ``0.207 r`` of the exact
    distance; elsewhere the bilinear field is used with its proved bound ``0.914 r``; circles and
    polygons are measured exactly. So every clearance below is a *proved* lower or upper bound of
    the exact one, never an estimate.

Which nodes are free
    A node is free when its exact clearance is at least ``clearance + delta + c / sqrt(2)``
    (``delta``, the *search margin*, defaults to ``1.5 r``). The signed distance is 1-Lipschitz and
    every point of a segment between 8-neighbours lies within ``c / sqrt(2)`` of one of its ends,
    so every lattice edge keeps ``clearance + delta``: the node path is feasible as it stands, with
    ``delta`` to spare for the refinement's smooth field (which errs by up to ``1.0 r``).

Unreachable goals
    Each node owns the square of side ``c`` about it; the squares cover the bounds. A continuous
    feasible path passes through a chain of squares, each an 8-neighbour of the last, and each
    contains a point of clearance ``>= clearance``, so its centre has clearance
    ``>= clearance - c / sqrt(2)``. If the start's and the goal's squares lie in different
    8-connected components of the squares that pass this test (an upper bound of the clearance is
    used), **no feasible path exists**: the status is ``"unreachable"`` and ``proved`` is true.
    Otherwise, when the free nodes do not connect start and goal, the status is ``"not_found"``:
    no path on the search lattice, which proves nothing (the passage may be narrower than the
    lattice's margins).

Shortcut
    The node path is pulled taut greedily: from each kept vertex, the farthest later vertex that
    the straight segment reaches with exact :meth:`~hybridplan.world.World.segment_clearance`
    ``>= clearance + delta`` (probed at doubling offsets, then bisected).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..geometry.distance_field import SMOOTH_CENTRE_ERROR, SMOOTH_LINEAR_ERROR, segments_clear
from ..geometry.occupancy import OccupancyGrid
from ..scenario import Scenario
from ..world import World

__all__ = ["GridSearchResult", "grid_search", "shortcut_polyline", "DEFAULT_MAX_NODES"]

#: lattice nodes at most (the spacing is coarsened in whole cells until the lattice fits)
DEFAULT_MAX_NODES = 200_000

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class GridSearchResult:
    """What :func:`grid_search` found.

    Attributes
    ----------
    status : {"solved", "unreachable", "not_found"}
        ``"unreachable"`` is a proof (see the module docstring); ``"not_found"`` only says that the
        search lattice holds no path.
    path : ndarray (k, 2) or None
        The shortcut polyline from start to goal (exact clearance ``>= clearance`` on every
        segment, ``>= clearance + margin`` away from the ends).
    node_path : ndarray (n, 2) or None
        The lattice path before the shortcut (start and goal included).
    length : float
        Length of ``path`` (``inf`` without one).
    node_length : float
        Length of ``node_path``.
    cell_size : float
        Lattice spacing ``c``, metres.
    margin : float
        Search margin ``delta``, metres.
    n_nodes, n_free : int
        Lattice nodes, and those free.
    proved : bool
        ``status == "unreachable"`` (kept for readability at call sites).
    seconds : float
    message : str
    timings : dict of str to float
        ``clearance`` (node clearances), ``graph`` (edges and Dijkstra), ``shortcut``.
    """

    status: str
    path: np.ndarray | None
    node_path: np.ndarray | None
    length: float
    node_length: float
    cell_size: float
    margin: float
    n_nodes: int
    n_free: int
    proved: bool
    seconds: float
    message: str
    timings: dict = field(default_factory=dict)

    @property
    def solved(self) -> bool:
        """A path was found."""
        return self.status == "solved"


def _polyline_length(p: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if p is not None and len(p) > 1 else math.inf


def _lattice(world: World, clearance: float, cell_size: float | None, max_nodes: int):
    """Spacing and first node ``(c, ax, ay, nx, ny)`` of the lattice covering the bounds."""
    x0, y0, x1, y1 = world.bounds
    grids = world.grids
    r = min(g.resolution for g in grids) if grids else world.size / 400.0
    if cell_size is not None:
        k = max(1, int(round(cell_size / r)))
    else:
        k = max(1, int(round(clearance / (3.0 * r))))
    area = (x1 - x0) * (y1 - y0)
    while area / (k * r) ** 2 > max_nodes:
        k += 1
    c = k * r
    # first node at most c / 2 past the lower bounds (so the nodes' squares cover them), on a cell
    # centre of the finest grid when there is one (where its distance field is most accurate)
    if grids:
        g = min(grids, key=lambda gg: gg.resolution)
        gx, gy = g.origin[0] + 0.5 * g.resolution, g.origin[1] + 0.5 * g.resolution
        ax = gx + math.floor((x0 + 0.5 * c - gx) / g.resolution) * g.resolution
        ay = gy + math.floor((y0 + 0.5 * c - gy) / g.resolution) * g.resolution
    else:
        ax, ay = x0 + 0.5 * c, y0 + 0.5 * c
    nx = max(1, int(math.ceil((x1 - 0.5 * c - ax) / c - 1e-9)) + 1)
    ny = max(1, int(math.ceil((y1 - 0.5 * c - ay) / c - 1e-9)) + 1)
    return c, ax, ay, nx, ny


def _grid_bounds_at(grid: OccupancyGrid, bounds, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Proved lower and upper bounds ``(ny, nx)`` of ``grid``'s exact signed distance at the nodes
    ``xs x ys``: field values at cell centres (``+- 0.207 r``) where the nodes are cell centres,
    the bilinear field (``+- 0.914 r``) otherwise; exact distances outside the field."""
    fx, fy, values = grid.field(bounds)
    r = grid.resolution
    ix = (xs - fx[0]) / r
    iy = (ys - fy[0]) / r
    aligned = (np.all(np.abs(ix - np.round(ix)) < 1e-6) and np.all(np.abs(iy - np.round(iy)) < 1e-6))
    X, Y = np.meshgrid(xs, ys)  # (ny, nx)
    if aligned:
        jx = np.round(ix).astype(np.int64)
        jy = np.round(iy).astype(np.int64)
        okx = (jx >= 0) & (jx < len(fx))
        oky = (jy >= 0) & (jy < len(fy))
        val = np.full(X.shape, np.nan)
        val[np.ix_(oky, okx)] = values[np.ix_(jx[okx], jy[oky])].T
        err = SMOOTH_CENTRE_ERROR * r
    else:
        inside = ((X >= fx[0]) & (X <= fx[-1]) & (Y >= fy[0]) & (Y <= fy[-1]))
        val = np.full(X.shape, np.nan)
        val[inside] = grid.smooth_distance(np.stack([X[inside], Y[inside]], axis=-1), bounds, method="linear")
        err = SMOOTH_LINEAR_ERROR * r
    lo, hi = val - err, val + err
    miss = np.isnan(val)
    if np.any(miss):
        # beyond the field (far from every cell): the exact distance, cheap there
        exact = grid.signed_distance(np.stack([X[miss], Y[miss]], axis=-1))
        lo[miss] = exact
        hi[miss] = exact
    return lo, hi


def _node_clearance(world: World, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds ``(ny, nx)`` of the world's exact clearance at the lattice nodes."""
    shape = (len(ys), len(xs))
    lo = np.full(shape, np.inf)
    hi = np.full(shape, np.inf)
    for g in world.grids:
        glo, ghi = _grid_bounds_at(g, world.bounds, xs, ys)
        np.minimum(lo, glo, out=lo)
        np.minimum(hi, ghi, out=hi)
    others = tuple(o for o in world.obstacles if not isinstance(o, OccupancyGrid))
    if others:
        P = np.stack(np.meshgrid(xs, ys), axis=-1)
        d = World(world.bounds, others).clearance(P)
        np.minimum(lo, d, out=lo)
        np.minimum(hi, d, out=hi)
    return lo, hi


def _edges(free: np.ndarray, c: float):
    """Undirected 8-connected edges between free nodes: ``(i, j, w)`` in flat node indices."""
    ny, nx = free.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, wts = [], [], []
    # each undirected edge once: east, north, north-east, north-west
    for di, dj, w in ((0, 1, c), (1, 0, c), (1, 1, c * _SQRT2), (1, -1, c * _SQRT2)):
        ca = slice(0, nx - dj) if dj >= 0 else slice(-dj, nx)
        cb = slice(dj, nx) if dj >= 0 else slice(0, nx + dj)
        both = free[: ny - di, ca] & free[di:, cb]
        rows.append(idx[: ny - di, ca][both])
        cols.append(idx[di:, cb][both])
        wts.append(np.full(int(both.sum()), w))
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)


def _clear(world: World, a: np.ndarray, b: np.ndarray, need) -> np.ndarray:
    """``world.segment_clearance(a, b) >= need`` for segments ``(n, 2)``: the same answer, on worlds
    of grids decided by their table bounds where those settle it
    (:func:`~hybridplan.geometry.distance_field.segments_clear`)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    if world.grids and len(world.grids) == len(world.obstacles):
        ok = np.ones(len(a), dtype=bool)
        for g in world.grids:
            ok &= segments_clear(g, a, b, need)
        return ok
    return world.segment_clearance(a, b) >= need


def _connect(world: World, point: np.ndarray, clearance: float, free: np.ndarray, xs, ys, c, ax, ay):
    """Free nodes near ``point`` reachable by a straight segment of exact clearance ``>= clearance``.

    Windows of 3, 6 and 12 cells about the point's node are tried in turn. Returns flat node
    indices and segment lengths.
    """
    ny, nx = free.shape
    j0 = int(np.clip(round((point[0] - ax) / c), 0, nx - 1))
    i0 = int(np.clip(round((point[1] - ay) / c), 0, ny - 1))
    tol = 1e-9 * world.size
    for w in (3, 6, 12):
        ii, jj = np.mgrid[max(0, i0 - w): min(ny, i0 + w + 1), max(0, j0 - w): min(nx, j0 + w + 1)]
        ii, jj = ii.ravel(), jj.ravel()
        sel = free[ii, jj]
        ii, jj = ii[sel], jj[sel]
        if not len(ii):
            continue
        pts = np.stack([xs[jj], ys[ii]], axis=1)
        ok = _clear(world, np.broadcast_to(point, pts.shape), pts, clearance - tol)
        if np.any(ok):
            return (ii[ok] * nx + jj[ok]), np.linalg.norm(pts[ok] - point, axis=1)
    return np.zeros(0, dtype=np.int64), np.zeros(0)


def shortcut_polyline(world: World, pts: np.ndarray, required: np.ndarray) -> np.ndarray:
    """Greedy taut-string pull of the polyline ``pts`` ``(n, 2)``.

    ``required[k]`` is the clearance a segment ending at vertex ``k`` must keep (lower at the start
    and goal, which may be closer to an obstacle than the margin); a segment ``[i, j]`` needs
    ``min(required[i], required[j])``. Every original edge passes by construction, so the result is
    as safe as the input.
    """
    n = len(pts)
    if n <= 2:
        return pts.copy()

    def ok(i: int, js: np.ndarray) -> np.ndarray:
        return _clear(world, np.broadcast_to(pts[i], (len(js), 2)), pts[js], np.minimum(required[i], required[js]))

    keep = [0]
    i = 0
    while i < n - 1:
        offs = [1]
        while i + offs[-1] < n - 1:
            offs.append(min(2 * offs[-1], n - 1 - i))
        js = i + np.asarray(offs)
        good = ok(i, js)
        # the last probe that passes before the first that fails (the first offset, 1, always passes)
        fail = np.flatnonzero(~good)
        if not len(fail):
            best = int(js[-1])
        else:
            f = int(fail[0])
            lo, hi = int(js[f - 1]) if f > 0 else i + 1, int(js[f])
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if ok(i, np.array([mid]))[0]:
                    lo = mid
                else:
                    hi = mid
            best = lo
        keep.append(best)
        i = best
    return pts[keep]


def _cache(world: World) -> dict | None:
    """The per-map cache: a dict on the world's first grid (it lives as long as the map)."""
    return world.grids[0]._field_cache if world.grids else None


def _copy(res: GridSearchResult, seconds: float) -> GridSearchResult:
    """A copy of a cached result whose arrays the caller may modify."""
    return replace(res, path=None if res.path is None else np.array(res.path),
                   node_path=None if res.node_path is None else np.array(res.node_path),
                   seconds=seconds, timings=dict(res.timings))


@dataclass(frozen=True, eq=False)
class _Lattice:
    """What the search derives from the map and the clearance alone (cached per map)."""

    c: float
    ax: float
    ay: float
    nx: int
    ny: int
    delta: float
    xs: np.ndarray
    ys: np.ndarray
    free: np.ndarray
    labels: np.ndarray
    n_free: int
    edges: tuple


def _map_lattice(world: World, clr: float, cell_size, margin, max_nodes: int) -> _Lattice:
    """The lattice, its free nodes, the labels of the unreachability proof and the edges (cached)."""
    from scipy.ndimage import label

    cache = _cache(world)
    key = ("lattice", world, float(clr), cell_size, margin, max_nodes)
    hit = cache.get(key) if cache is not None else None
    if hit is not None:
        return hit
    c, ax, ay, nx, ny = _lattice(world, clr, cell_size, max_nodes)
    r = min(g.resolution for g in world.grids) if world.grids else None
    delta = float(margin) if margin is not None else (1.5 * r if r is not None else 1e-3 * world.size)
    xs = ax + c * np.arange(nx)
    ys = ay + c * np.arange(ny)
    lo, hi = _node_clearance(world, xs, ys)
    # free nodes lie inside the bounds, which are convex: so do the segments between them
    X, Y = np.meshgrid(xs, ys)
    x0, y0, x1, y1 = world.bounds
    inb = np.minimum(np.minimum(X - x0, x1 - X), np.minimum(Y - y0, y1 - Y))
    free = (lo >= clr + delta + c / _SQRT2) & (inb >= 0.0)
    # the proof of unreachability (module docstring): 8-connected components of the squares that
    # may hold a feasible point
    tol = 1e-9 * world.size
    possible = hi >= clr - c / _SQRT2 - tol
    labels, _ = label(possible, structure=np.ones((3, 3), dtype=int))
    for arr in (xs, ys, free, labels):
        arr.flags.writeable = False
    out = _Lattice(c, ax, ay, nx, ny, delta, xs, ys, free, labels, int(free.sum()), _edges(free, c))
    if cache is not None:
        cache[key] = out
    return out


def grid_search(
    scenario: Scenario,
    *,
    cell_size: float | None = None,
    margin: float | None = None,
    max_nodes: int = DEFAULT_MAX_NODES,
    shortcut: bool = True,
) -> GridSearchResult:
    """Shortest path on a lattice over the free space, shortcut (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        Any world; the curvature bound is ignored (the refinement enforces it).
    cell_size : float, optional
        Lattice spacing, metres (rounded to whole cells of the finest grid). Default
        ``~ clearance / 3``, at least one cell, coarsened to fit ``max_nodes``.
    margin : float, optional
        Search margin ``delta``, metres: extra clearance the node path (and its shortcuts) keep for
        the refinement. Default ``1.5 r`` (``r`` the finest grid resolution; ``1e-3 D`` without
        grids, ``D`` the world's diagonal).
    max_nodes : int
        Most lattice nodes.
    shortcut : bool
        Pull the node path taut (otherwise ``path`` is the node path).

    Returns
    -------
    GridSearchResult
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    t0 = time.perf_counter()
    world = scenario.world
    clr = scenario.clearance
    start = np.asarray(scenario.start, dtype=float)
    goal = np.asarray(scenario.goal, dtype=float)
    cache = _cache(world)
    key = ("grid_search", world, float(clr), tuple(start), tuple(goal), cell_size, margin, int(max_nodes), bool(shortcut))
    hit = cache.get(key) if cache is not None else None
    if hit is not None:
        return _copy(hit, time.perf_counter() - t0)
    lat = _map_lattice(world, clr, cell_size, margin, int(max_nodes))
    c, ax, ay, nx, ny, delta = lat.c, lat.ax, lat.ay, lat.nx, lat.ny, lat.delta
    xs, ys, free, labels = lat.xs, lat.ys, lat.free, lat.labels
    timings = {"clearance": time.perf_counter() - t0}
    base = dict(cell_size=c, margin=delta, n_nodes=nx * ny, n_free=lat.n_free)

    def done(status, path, node_path, message):
        timings["total"] = time.perf_counter() - t0
        out = GridSearchResult(status, path, node_path, _polyline_length(path), _polyline_length(node_path),
                               proved=status == "unreachable", seconds=timings["total"], message=message,
                               timings=timings, **base)
        if cache is not None:
            if len(cache) > 64:
                for k in [k for k in cache if k[0] == "grid_search"][:32]:
                    del cache[k]
            cache[key] = _copy(out, out.seconds)
        return out

    tol = 1e-9 * world.size

    def square_of(p):
        j = int(np.clip(math.floor((p[0] - ax) / c + 0.5), 0, nx - 1))
        i = int(np.clip(math.floor((p[1] - ay) / c + 0.5), 0, ny - 1))
        return i, j

    ls, lg = labels[square_of(start)], labels[square_of(goal)]
    if ls == 0 or lg == 0 or ls != lg:
        return done("unreachable", None, None,
                    "no feasible path exists: start and goal lie in different 8-connected components of the "
                    f"lattice squares (side {c:.4g}) that could hold a point of clearance {clr:g}")

    t1 = time.perf_counter()
    n = nx * ny
    ei, ej, ew = lat.edges
    si, sw = _connect(world, start, clr, free, xs, ys, c, ax, ay)
    gi, gw = _connect(world, goal, clr, free, xs, ys, c, ax, ay)
    S, G = n, n + 1
    rows = [ei, np.full(len(si), S), np.full(len(gi), G)]
    cols = [ej, si, gi]
    wts = [ew, sw, gw]
    direct = bool(_clear(world, start[None], goal[None], clr - tol)[0])
    if direct:
        rows.append(np.array([S]))
        cols.append(np.array([G]))
        wts.append(np.array([float(np.linalg.norm(goal - start))]))
    A = coo_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(n + 2, n + 2)).tocsr()
    dist, pred = dijkstra(A, directed=False, indices=S, return_predecessors=True)
    timings["graph"] = time.perf_counter() - t1
    if not math.isfinite(dist[G]):
        why = "the start" if not len(si) else ("the goal" if not len(gi) else "start and goal")
        return done("not_found", None, None,
                    f"no path found on the search grid (spacing {c:.4g}, margin {delta:.4g}; {why} not connected); "
                    "this does not prove the goal unreachable")
    chain = [G]
    while chain[-1] != S:
        chain.append(int(pred[chain[-1]]))
    chain = chain[::-1]
    inner = np.asarray(chain[1:-1], dtype=np.int64)
    node_path = np.vstack([start, np.stack([xs[inner % nx], ys[inner // nx]], axis=1).reshape(-1, 2), goal])
    path = node_path
    if shortcut:
        t2 = time.perf_counter()
        required = np.full(len(node_path), clr + delta)
        # the ends may be closer to an obstacle than clr + delta: segments touching them need only
        # what the end itself has (and never less than the clearance)
        for k in (0, len(node_path) - 1):
            required[k] = max(clr, min(clr + delta, float(world.clearance(node_path[k])) - tol))
        path = shortcut_polyline(world, node_path, required)
        timings["shortcut"] = time.perf_counter() - t2
    return done("solved", path, node_path,
                f"lattice path ({len(node_path)} nodes, spacing {c:.4g}) shortcut to {len(path)} vertices")
