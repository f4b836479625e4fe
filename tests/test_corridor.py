"""Separating half-planes, route control points and the corridor refinement, against independent truth.

Nothing here checks a module with itself: planes are checked against dense samples of the grown
obstacles (circles of radius ``r + c``, polygon and cell boundaries offset by ``c`` in many
directions, interiors), curves are evaluated with ``scipy.interpolate.BSpline`` and their clearance
is the minimum of the world's own point distances over 20 000 samples.
"""

from functools import lru_cache

import dataclasses

import numpy as np
import pytest
from scipy.interpolate import BSpline
from scipy.spatial import Delaunay, cKDTree

import hybridplan as hp
from hybridplan.curves import bezier_matrices, clamped_uniform_knots
from hybridplan.datasets import family_scenario
from hybridplan.geometry.separation import convex_obstacles, separating_planes
from hybridplan.geometry.occupancy import OccupancyGrid
from hybridplan.search.oracle import cached_shortest_path
from hybridplan.search.corridor import route_control_points, span_sets
from hybridplan.search.corridor_refine import CorridorOptions, corridor_refine
from hybridplan.search.routes import exact_route
from hybridplan.world import Circle, Polygon, World, point_segment_distance

EXCLUDE_TOL = 1e-12  # normalised units: a sample of a grown obstacle may lie at most this far inside a plane


# ==================================================================================================
# grown obstacles as dense samples (world coordinates)
# ==================================================================================================
def _dirs(k: int) -> np.ndarray:
    t = 2 * np.pi * np.arange(k) / k
    return np.stack([np.cos(t), np.sin(t)], axis=1)


def grown_circle_samples(center, r, c, n_ang=256):
    d = _dirs(n_ang)
    radii = (r + c) * np.array([0.0, 0.3, 0.6, 0.9, 1.0])
    return (np.asarray(center)[None, None, :] + radii[:, None, None] * d[None]).reshape(-1, 2)


def grown_polygon_samples(vertices, c, n_edge=33, n_ang=64, interior=0.1):
    """Boundary points offset by ``c`` in ``n_ang`` directions (the Minkowski sum with the disk
    contains them all), the polygon's own boundary and a grid of interior points."""
    v = np.asarray(vertices, float)
    w = np.roll(v, -1, axis=0)
    t = np.linspace(0.0, 1.0, n_edge)
    edge = (v[:, None, :] + t[None, :, None] * (w - v)[:, None, :]).reshape(-1, 2)
    offs = np.concatenate([np.zeros((1, 2)), c * _dirs(n_ang)]) if c > 0 else np.zeros((1, 2))
    pts = (edge[:, None, :] + offs[None]).reshape(-1, 2)
    lo, hi = v.min(axis=0), v.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], interior), np.arange(lo[1], hi[1], interior))
    g = np.stack([gx.ravel(), gy.ravel()], axis=1)
    inside = Polygon(tuple(map(tuple, v))).contains(g)
    return np.concatenate([pts, g[inside]])


def cell_squares(grid: OccupancyGrid) -> list[np.ndarray]:
    rows, cols = np.nonzero(grid.occupied)
    x0, y0 = grid.origin
    r = grid.resolution
    return [np.array([[x0 + j * r, y0 + i * r], [x0 + (j + 1) * r, y0 + i * r],
                      [x0 + (j + 1) * r, y0 + (i + 1) * r], [x0 + j * r, y0 + (i + 1) * r]])
            for i, j in zip(rows, cols)]


def obstacle_elements(world: World, c: float):
    """``[(kind, samples of the grown element (world coords), convex?)]`` for every obstacle, grid
    cells one by one, non-convex polygons whole (with their triangles of vertices as elements)."""
    out = []
    for o in world.obstacles:
        if isinstance(o, Circle):
            out.append(("circle", grown_circle_samples(o.center, o.radius, c), True))
        elif isinstance(o, Polygon):
            out.append(("polygon", grown_polygon_samples(o.vertices, c), _is_convex(o.vertices)))
        else:
            for sq in cell_squares(o):
                out.append(("cell", grown_polygon_samples(sq, c, n_edge=9, n_ang=32, interior=1e9), True))
    return out


def nonconvex_triangles(world: World, c: float):
    """Samples of every grown triangle of three vertices of a non-convex polygon lying inside it."""
    from itertools import combinations

    out = []
    for o in world.polygons:
        if _is_convex(o.vertices):
            continue
        for tri in combinations(o.vertices, 3):
            t = np.asarray(tri, dtype=float)
            if _area(t) > 1e-9 and _inside_or_on(o, t):
                out.append(grown_polygon_samples(tri, c, n_edge=9, n_ang=32, interior=1e9))
    return out


def _area(v) -> float:
    v = np.asarray(v, dtype=float)
    return 0.5 * abs(float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - v[:, 1] * np.roll(v[:, 0], -1))))


def _is_convex(vertices) -> bool:
    """Convex iff the polygon's area equals its convex hull's (scipy's Qhull)."""
    from scipy.spatial import ConvexHull

    v = np.asarray(vertices, dtype=float)
    return bool(ConvexHull(v).volume <= _area(v) * (1 + 1e-12))


def _inside_or_on(poly: Polygon, tri: np.ndarray) -> bool:
    """Whether a triangle lies in the closed polygon: dense samples of its edges and interior."""
    t = np.linspace(0.0, 1.0, 65)
    edges = np.concatenate([tri[i] + t[:, None] * (tri[(i + 1) % 3] - tri[i]) for i in range(3)])
    w = np.random.default_rng(0).dirichlet(np.ones(3), 200)
    pts = np.concatenate([edges, w @ tri])
    return bool(np.all(poly.signed_distance(pts) <= 1e-9))


# ==================================================================================================
# worlds and point sets for the separation tests
# ==================================================================================================
def separation_world(seed: int) -> World:
    rng = np.random.default_rng(seed)
    obs = [Circle(tuple(rng.uniform(1.0, 9.0, 2)), float(rng.uniform(0.2, 0.9))) for _ in range(6)]
    th = rng.uniform(0, np.pi)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    rect = np.array([[-1.0, -0.25], [1.0, -0.25], [1.0, 0.25], [-1.0, 0.25]]) @ rot.T + rng.uniform(2, 8, 2)
    tri = np.array([[0.0, 0.0], [1.2, 0.1], [0.4, 0.9]]) + rng.uniform(1, 8, 2)
    ell = np.array([[0, 0], [1.6, 0], [1.6, 0.4], [0.4, 0.4], [0.4, 1.6], [0, 1.6]]) + rng.uniform(1, 7, 2)
    k = np.arange(10)
    rad = np.where(k % 2 == 0, 1.0, 0.35)
    star = np.stack([rad * np.cos(k * np.pi / 5), rad * np.sin(k * np.pi / 5)], axis=1) + rng.uniform(2, 8, 2)
    obs += [Polygon(tuple(map(tuple, p))) for p in (rect, tri, ell, star)]
    occ = rng.uniform(size=(8, 8)) < 0.35
    obs.append(OccupancyGrid.from_array(occ, 0.25, tuple(rng.uniform(1, 6, 2))))
    return World((0.0, 0.0, 10.0, 10.0), tuple(obs))


def random_sets(rng, n: int, m: int = 4, spread: float = 0.3) -> np.ndarray:
    centres = rng.uniform(0.0, 10.0, (n, 1, 2))
    sets = centres + spread * rng.uniform(-1.0, 1.0, (n, m, 2))
    # some degenerate sets: collinear points, repeated points
    sets[: n // 8, :, :] = centres[: n // 8] + np.linspace(-1, 1, m)[None, :, None] * rng.uniform(-0.3, 0.3, (n // 8, 1, 2))
    sets[n // 8 : n // 4, 1:] = sets[n // 8 : n // 4, :1]
    return sets


def hull_samples(q: np.ndarray, step: float) -> np.ndarray:
    """Points of the convex hull of ``q (m, 2)``: every hull point is within ``step`` of one."""
    i, j = np.triu_indices(len(q), 1)
    t = np.linspace(0.0, 1.0, int(np.ceil(np.linalg.norm(q[:, None] - q[None], axis=-1).max() / step)) + 2)
    segs = (q[i][:, None, :] + t[None, :, None] * (q[j] - q[i])[:, None, :]).reshape(-1, 2)
    lo, hi = q.min(axis=0), q.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + step, step), np.arange(lo[1], hi[1] + step, step))
    g = np.stack([gx.ravel(), gy.ravel()], axis=1)
    try:
        tri = Delaunay(q)
        g = g[tri.find_simplex(g) >= 0]
    except Exception:  # a degenerate (flat) set: its hull is the segments
        g = np.zeros((0, 2))
    return np.concatenate([segs, g])


@lru_cache(maxsize=8)
def separation_case(seed: int, clearance: float, reach_w: float, prune: bool):
    world = separation_world(seed)
    rng = np.random.default_rng(seed + 17)
    sets_w = random_sets(rng, 80)
    centre = np.array([5.0, 5.0])
    scale = world.size
    obs = convex_obstacles(world, centre, scale)
    sets = (sets_w - centre) / scale
    si, nn, bb = separating_planes(sets, obs, clearance / scale, reach_w / scale, prune=prune)
    return world, sets_w, sets, centre, scale, si, nn, bb


def _norm(y_w, centre, scale):
    return (np.asarray(y_w) - centre) / scale


SEP_CASES = [(0, 0.2), (1, 0.0), (2, 0.35)]


def _sep_params(quick, prune=None):
    """``SEP_CASES`` (with ``prune`` first if given), those not in ``quick`` marked ``slow``: each
    world's dense checks take up to a second, so the quick loop keeps one or two per test."""
    cases = SEP_CASES if prune is None else [(p, s, c) for p in prune for s, c in SEP_CASES]
    return [case if case in quick else pytest.param(*case, marks=pytest.mark.slow) for case in cases]


# ==================================================================================================
# 2. separating planes
# ==================================================================================================
@pytest.mark.parametrize("prune,seed,clearance", _sep_params([(False, 1, 0.0), (True, 0, 0.2)], [False, True]))
def test_every_plane_supports_and_excludes_a_grown_obstacle(seed, clearance, prune):
    """Each plane ``n . x >= b`` leaves some grown obstacle element (a circle, a convex polygon, a grid
    cell, a triangle of a non-convex polygon) wholly on the side ``n . y <= b`` and touches it there."""
    world, sets_w, sets, centre, scale, si, nn, bb = separation_case(seed, clearance, 0.8, prune)
    assert len(si) > 50
    assert np.allclose(np.linalg.norm(nn, axis=1), 1.0, atol=1e-12)
    elements = [e for e in obstacle_elements(world, clearance) if e[2]]
    elements = [s for _, s, _ in elements] + nonconvex_triangles(world, clearance)
    sup = np.stack([(_norm(s, centre, scale) @ nn.T).max(axis=0) for s in elements])  # (E, P)
    # sampling underestimates a grown support by at most (r + c)(1 - cos(pi / 32)) ~ 5e-3 (r + c)
    touch_tol = 5e-3 * (1.0 + clearance) / scale
    ok = (sup <= bb + EXCLUDE_TOL) & (sup >= bb - touch_tol)
    bad = np.flatnonzero(~ok.any(axis=0))
    assert not len(bad), [(int(si[k]), nn[k], bb[k], (sup[:, k] - bb[k]).max()) for k in bad[:5]]


@pytest.mark.parametrize("prune,seed,clearance", _sep_params([(False, 1, 0.0), (True, 2, 0.35)], [False, True]))
def test_planes_cover_every_grown_obstacle_within_reach(seed, clearance, prune):
    """Safety: every point of a grown obstacle within ``reach`` of a set lies beyond (or on) some plane
    of that set, so the intersection of a set's planes meets no grown obstacle within reach."""
    reach_w = 0.8
    world, sets_w, sets, centre, scale, si, nn, bb = separation_case(seed, clearance, reach_w, prune)
    samples = np.concatenate([s for _, s, _ in obstacle_elements(world, clearance)])
    tree = cKDTree(samples)
    n_checked = 0
    for s in range(len(sets)):
        near = sorted(set().union(*tree.query_ball_point(sets_w[s], reach_w)))
        if not near:
            continue
        y = _norm(samples[near], centre, scale)
        mine = si == s
        assert mine.any(), f"set {s} has obstacles within reach but no plane"
        covered = (y @ nn[mine].T <= bb[mine] + EXCLUDE_TOL).any(axis=1)
        assert covered.all(), (s, sets_w[s], samples[near][~covered][:3])
        n_checked += len(near)
    assert n_checked > 1000


@pytest.mark.parametrize("seed,clearance", _sep_params([(2, 0.35)]))
def test_clearly_free_sets_lie_in_all_their_planes(seed, clearance):
    world, sets_w, sets, centre, scale, si, nn, bb = separation_case(seed, clearance, 0.8, True)
    step = 1.5e-2
    margin = 2 * step
    n_free = 0
    for s in range(len(sets)):
        h = hull_samples(sets_w[s], step)
        if world.clearance(h).min() <= clearance + margin:
            continue
        n_free += 1
        mine = si == s
        gap = (sets[s] @ nn[mine].T).min(axis=0) - bb[mine]
        assert np.all(gap >= 0.0), (s, sets_w[s], gap.min())
    assert n_free >= 20


@pytest.mark.parametrize("seed,clearance", _sep_params([(1, 0.0)]))
def test_pruning_keeps_every_near_obstacle_excluded(seed, clearance):
    """Every convex obstacle element within ``reach`` of a set lies wholly beyond one plane of the set,
    before pruning and after it (pruning only drops a plane whose obstacle a kept plane excludes);
    the kept planes are among the unpruned ones; pruning does drop planes."""
    reach_w = 2.0  # many planes per set, so that pruning has work to do
    world, sets_w, sets, centre, scale, si0, nn0, bb0 = separation_case(seed, clearance, reach_w, False)
    *_, si1, nn1, bb1 = separation_case(seed, clearance, reach_w, True)
    assert len(si1) < 0.8 * len(si0)
    elements = [(_norm(smp, centre, scale), cKDTree(smp), convex) for _, smp, convex in obstacle_elements(world, clearance)]
    n_checked = 0
    for s in range(0, len(sets), 2):
        a, b = si0 == s, si1 == s
        # kept planes are unpruned planes of the same set
        for n, off in zip(nn1[b], bb1[b]):
            assert np.any(np.all(np.abs(nn0[a] - n) <= 1e-15, axis=1) & (np.abs(bb0[a] - off) <= 1e-15))
        for y, tree, convex in elements:
            if not any(tree.query_ball_point(sets_w[s], reach_w)):
                continue
            n_checked += 1
            for sel in (a, b):
                beyond = (y @ nn0[sel].T if sel is a else y @ nn1[sel].T) <= (bb0[sel] if sel is a else bb1[sel]) + EXCLUDE_TOL
                if convex:
                    assert beyond.all(axis=0).any(), (s, "pruned" if sel is b else "unpruned", sets_w[s])
                else:
                    assert beyond.any(axis=1).all(), (s, "pruned" if sel is b else "unpruned", sets_w[s])
    assert n_checked > 50


def _single(world: World, sets_w: np.ndarray, clearance: float, reach_w: float = 1.0, prune: bool = False):
    centre = np.array([0.5 * (world.bounds[0] + world.bounds[2]), 0.5 * (world.bounds[1] + world.bounds[3])])
    scale = world.size
    obs = convex_obstacles(world, centre, scale)
    sets = (np.asarray(sets_w, float) - centre) / scale
    si, nn, bb = separating_planes(sets, obs, clearance / scale, reach_w / scale, prune=prune)
    gaps = np.array([(sets[s] @ n).min() - b for s, n, b in zip(si, nn, bb)])
    return si, nn, bb, gaps


@pytest.mark.parametrize("angle", [0.0, 0.4, 1.3, 2.9, -2.2])
@pytest.mark.parametrize("clearance", [0.0, 0.3])
def test_set_tangent_to_a_grown_disk_gets_a_zero_gap_plane(angle, clearance):
    o, r = np.array([5.0, 5.0]), 1.0
    nrm = np.array([np.cos(angle), np.sin(angle)])
    tan = np.array([-nrm[1], nrm[0]])
    p = o + (r + clearance) * nrm
    world = World((0.0, 0.0, 10.0, 10.0), (Circle(tuple(o), r),))
    collinear = p + np.array([-0.2, -0.05, 0.1, 0.3])[:, None] * tan
    # a triangle touching with one vertex, the others away from the disk
    vertex = np.array([p, p + 0.3 * nrm + 0.2 * tan, p + 0.3 * nrm - 0.2 * tan, p + 0.1 * nrm])
    for q in (collinear, vertex):
        si, nn, bb, gaps = _single(world, q[None], clearance)
        assert len(si) == 1
        assert abs(gaps[0]) <= 1e-12, gaps
        # the plane's normal is the disk's normal at the touching point
        np.testing.assert_allclose(nn[0], nrm, atol=1e-9)
        # and it excludes the grown disk (samples)
        y = (grown_circle_samples(o, r, clearance) - 5.0) / world.size
        assert (y @ nn[0]).max() <= bb[0] + EXCLUDE_TOL


@pytest.mark.parametrize("clearance", [0.0, 0.25])
def test_set_flush_with_a_square_or_a_cell_gets_a_zero_gap_plane(clearance):
    sq = ((4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0))
    occ = np.zeros((4, 4), bool)
    occ[1:3, 1:3] = True   # cells [4.5, 5.5]^2 at resolution 0.5 from (4, 4)
    c = clearance
    cases = [
        (World((0.0, 0.0, 10.0, 10.0), (Polygon(sq),)), np.array([[4.3, 6.0 + c], [5.0, 6.0 + c], [5.5, 6.0 + c], [5.9, 6.0 + c]])),
        (World((0.0, 0.0, 10.0, 10.0), (Polygon(sq),)), np.array([[6.0 + c, 3.0], [6.0 + c, 3.5], [6.3 + c, 3.2], [6.0 + c, 4.5]])),
        (World((0.0, 0.0, 10.0, 10.0), (OccupancyGrid.from_array(occ, 0.5, (4.0, 4.0)),)),
         np.array([[4.6, 5.5 + c], [5.0, 5.5 + c], [5.2, 5.5 + c], [5.4, 5.5 + c]])),
    ]
    for world, q in cases:
        si, nn, bb, gaps = _single(world, q[None], c)
        assert len(si) >= 1
        # the set is separable with gap exactly 0: the best plane (largest gap) finds it
        assert np.all(gaps >= -1e-12), gaps
        assert np.any(np.abs(gaps) <= 1e-12), gaps
        samples = np.concatenate([s for _, s, _ in obstacle_elements(world, c)])
        y = (samples - 5.0) / world.size
        assert np.all((y @ nn.T <= bb + EXCLUDE_TOL).any(axis=1))


def test_far_obstacles_get_no_plane_and_near_ones_do():
    world = World((0.0, 0.0, 10.0, 10.0), (Circle((2.0, 2.0), 0.5), Circle((8.0, 8.0), 0.5)))
    q = np.array([[2.0, 3.0], [2.2, 3.0], [2.4, 3.1], [2.1, 3.2]])  # 0.5 from the first disk
    si, nn, bb, gaps = _single(world, q[None], 0.0, reach_w=1.0)
    assert len(si) == 1 and gaps[0] > 0
    y = (grown_circle_samples((2.0, 2.0), 0.5, 0.0) - 5.0) / world.size
    assert (y @ nn[0]).max() <= bb[0] + EXCLUDE_TOL


def test_planes_are_scale_invariant():
    """The same world at 1e-3 and 1e3: the normalised planes agree (to rounding)."""
    base = separation_world(4)
    rng = np.random.default_rng(3)
    sets_w = random_sets(rng, 30)
    results = []
    for s in (1e-3, 1.0, 1e3):
        obs = []
        for o in base.obstacles:
            if isinstance(o, Circle):
                obs.append(Circle((o.center[0] * s, o.center[1] * s), o.radius * s))
            elif isinstance(o, Polygon):
                obs.append(Polygon(tuple((x * s, y * s) for x, y in o.vertices)))
            else:
                obs.append(OccupancyGrid.from_array(o.occupied, o.resolution * s, (o.origin[0] * s, o.origin[1] * s)))
        world = World((0.0, 0.0, 10.0 * s, 10.0 * s), tuple(obs))
        results.append(_single(world, sets_w * s, 0.2 * s, reach_w=0.8 * s))
    for si, nn, bb, _ in results[1:]:
        np.testing.assert_array_equal(si, results[0][0])
        np.testing.assert_allclose(nn, results[0][1], atol=1e-9)
        np.testing.assert_allclose(bb, results[0][2], atol=1e-9)


# ==================================================================================================
# 3. route control points
# ==================================================================================================
def _polyline_distance(pts: np.ndarray, route: np.ndarray) -> np.ndarray:
    return point_segment_distance(pts[:, None, :], route[None, :-1], route[None, 1:]).min(axis=1)


def random_route(rng, k: int, scale: float) -> np.ndarray:
    r = np.cumsum(rng.normal(0.0, 1.0, (k, 2)) * rng.choice([0.001, 0.1, 1.0, 3.0], (k, 1)), axis=0) * scale
    if k > 3:
        r[2] = r[1]                               # a repeated vertex
        r[3] = r[2] + 0.5 * (r[4] - r[2]) if k > 4 else r[3]  # a collinear vertex
    return r


@pytest.mark.parametrize("degree", [2, 3, 4])
@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_route_control_points_trace_the_route(degree, scale):
    rng = np.random.default_rng(degree + int(np.log10(scale)) + 10)
    for trial in range(12):
        route = random_route(rng, int(rng.integers(2, 9)), scale)
        length = float(np.sum(np.linalg.norm(np.diff(route, axis=0), axis=1)))
        spacing = length / rng.uniform(3.0, 40.0)
        cp = route_control_points(route, spacing, degree)
        assert len(cp) >= degree + 1
        np.testing.assert_array_equal(cp[0], route[0])
        np.testing.assert_array_equal(cp[-1], route[-1])
        # distinct consecutive points are at most `spacing` apart
        steps = np.linalg.norm(np.diff(cp, axis=0), axis=1)
        assert np.all(steps <= spacing * (1 + 1e-9))
        knots = clamped_uniform_knots(len(cp), degree)
        spline = BSpline(knots, cp, degree)
        pts = spline(np.linspace(0.0, 1.0, 4001))
        tol = 1e-12 * max(scale, np.abs(route).max())
        assert _polyline_distance(pts, route).max() <= tol
        # it traces the route once, without backtracking: its length is the route's
        dense = spline(np.linspace(0.0, 1.0, 20001))
        seg = float(np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1)))
        assert seg == pytest.approx(length, rel=1e-6, abs=tol)
        # every span's Bezier points lie on one route segment
        bez = span_sets(cp, bezier_matrices(knots, degree))
        d = point_segment_distance(bez[:, :, None, :], route[None, None, :-1], route[None, None, 1:])  # (S, p+1, K)
        assert np.all(d.max(axis=1).min(axis=1) <= tol), d.max(axis=1).min(axis=1).max()
        # every route vertex is a point of the curve
        ends = bez[:, [0, -1]].reshape(-1, 2)
        for v in route:
            assert np.linalg.norm(ends - v, axis=1).min() <= tol


def test_route_control_points_two_point_and_degenerate_routes():
    for route in (np.array([[0.0, 0.0], [1.0, 2.0]]), np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 2.0]]),
                  np.array([[3.0, 3.0], [3.0, 3.0]])):
        cp = route_control_points(route, 10.0, 3)
        assert len(cp) >= 4
        spline = BSpline(clamped_uniform_knots(len(cp), 3), cp, 3)
        pts = spline(np.linspace(0, 1, 501))
        r = route if np.any(route[-1] != route[0]) else route[:1].repeat(2, axis=0)
        assert _polyline_distance(pts, r).max() <= 1e-12
        np.testing.assert_array_equal(cp[0], route[0])
        np.testing.assert_array_equal(cp[-1], route[-1])


# ==================================================================================================
# 4. corridor refinement
# ==================================================================================================
SCENES = ([("builtin", n, 1.0) for n in ("seed-env1", "seed-env2", "seed-env3", "yarpiz")]
          + [(f, s, 1.0) for f in ("circles-contact", "slit", "maze", "bounds-endpoints") for s in (0, 1, 2)]
          + [("nonconvex", s, 1.0) for s in (3, 5, 7)]
          + [("rect-passages", 2, 1.0), ("mixed-random", 1, 1.0)]
          + [("slit", 1, 1e-3), ("slit", 1, 1e3), ("circles-contact", 1, 1e-3), ("circles-contact", 1, 1e3)])


#: the scenes whose refinement (or oracle) takes the longest: ``slow`` in the tests over all of them
HEAVY_SCENES = {("slit", 2, 1.0), ("maze", 1, 1.0), ("maze", 2, 1.0), ("nonconvex", 5, 1.0), ("nonconvex", 7, 1.0),
                ("mixed-random", 1, 1.0)}


def _ids(scenes):
    return [f"{k}-{s}" + ("" if x == 1.0 else f"-x{x:g}") for k, s, x in scenes]


def _scene_params(scenes):
    return [pytest.param(*sc, id=i, marks=[pytest.mark.slow] if sc in HEAVY_SCENES else [])
            for sc, i in zip(scenes, _ids(scenes))]


@lru_cache(maxsize=None)
def scene(kind, seed, scale):
    sc = hp.load_builtin(seed) if kind == "builtin" else family_scenario(kind, seed, scale=scale)
    orc = cached_shortest_path(sc)
    assert orc.solved
    route = exact_route(sc, orc)
    return sc, orc, route


@lru_cache(maxsize=None)
def refined(kind, seed, scale, **opts):
    sc, orc, route = scene(kind, seed, scale)
    return corridor_refine(sc, route, CorridorOptions(**opts))


def dense_check(sc, curve, n=20000, what=""):
    """Dense truth for a curve: ends, clearance, bounds; returns the sampled polyline length."""
    size = sc.world.size
    spline = BSpline(curve.knots, curve.control_points, curve.degree)
    pts = spline(np.linspace(*curve.domain, n))
    np.testing.assert_allclose(pts[0], sc.start, rtol=0, atol=1e-12 * size)
    np.testing.assert_allclose(pts[-1], sc.goal, rtol=0, atol=1e-12 * size)
    if sc.world.obstacles:
        clear = sc.world.clearance(pts)
        k = int(np.argmin(clear))
        assert clear[k] >= sc.clearance - 1e-9 * size, (what, pts[k], clear[k], sc.clearance)
    margin = sc.world.bounds_margin(pts)
    assert margin.min() >= -1e-9 * size, (what, pts[int(np.argmin(margin))])
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


@pytest.mark.parametrize("kind,seed,scale", _scene_params(SCENES))
def test_corridor_refine_is_feasible_short_and_exact_at_the_ends(kind, seed, scale):
    sc, orc, route = scene(kind, seed, scale)
    out = refined(kind, seed, scale)
    assert out.curve is not None
    assert out.status in ("converged", "max_iterations"), out.message
    cp = out.curve.control_points
    np.testing.assert_array_equal(cp[0], sc.start)
    np.testing.assert_array_equal(cp[-1], sc.goal)
    length = dense_check(sc, out.curve, what=sc.name)
    # no feasible curve is shorter than the exact shortest path, and this one is within 2 % of it
    assert length >= orc.length * (1 - 1e-6), (length, orc.length)
    assert length <= 1.02 * orc.length, (length, orc.length)


@pytest.mark.parametrize("kind,seed,scale", SCENES[:6] + SCENES[-2:], ids=_ids(SCENES[:6] + SCENES[-2:]))
def test_corridor_refine_is_deterministic(kind, seed, scale):
    sc, orc, route = scene(kind, seed, scale)
    a = refined(kind, seed, scale)
    b = corridor_refine(sc, route.copy(), CorridorOptions())
    np.testing.assert_array_equal(a.curve.control_points, b.curve.control_points)
    np.testing.assert_array_equal(a.curve.knots, b.curve.knots)
    assert a.iterations == b.iterations and a.status == b.status


@pytest.mark.parametrize("kind,seed,scale", _scene_params(SCENES))
def test_zero_iterations_is_the_route_itself(kind, seed, scale):
    sc, orc, route = scene(kind, seed, scale)
    out = corridor_refine(sc, route, CorridorOptions(max_iterations=0))
    assert out.iterations == 0
    size = sc.world.size
    spline = out.curve.to_scipy()
    pts = spline(np.linspace(*out.curve.domain, 20000))
    assert _polyline_distance(pts, route).max() <= 1e-12 * size
    dense_check(sc, out.curve, what=sc.name)


# every iterate is refined again from the route and checked densely: seconds on the larger worlds
@pytest.mark.parametrize("kind,seed,scale", [
    pytest.param("builtin", "seed-env2", 1.0, id="seed-env2"),
    pytest.param("slit", 1, 1.0, id="slit-1", marks=pytest.mark.slow),
    pytest.param("maze", 0, 1.0, id="maze-0", marks=pytest.mark.slow),
    pytest.param("circles-contact", 1, 1e3, id="circles-contact-1-x1000", marks=pytest.mark.slow)])
def test_every_iterate_is_feasible(kind, seed, scale):
    """Iterate k is the result of ``max_iterations=k`` (deterministic): each one is checked densely,
    for both objectives (``tol=0``: iterate while the objective still drops)."""
    sc, orc, route = scene(kind, seed, scale)
    # the length objective usually settles in one or two QPs, the energy objective takes several
    _check_iterates(sc, route, CorridorOptions(objective="energy", tol=0.0, max_iterations=12), 2)
    _check_iterates(sc, route, CorridorOptions(objective="length", tol=0.0, max_iterations=12), 1)


def _check_iterates(sc, route, opts, at_least):
    final = corridor_refine(sc, route, opts)
    n = final.iterations
    assert n >= at_least, final.message
    ks = sorted({1, 2, 3, 4, 6, 9, n // 2, n} - {0})
    prev = None
    for k in ks:
        if k > n:
            continue
        out = corridor_refine(sc, route, dataclasses.replace(opts, max_iterations=k))
        assert out.iterations == k
        dense_check(sc, out.curve, n=20000, what=f"{sc.name} iterate {k}")
        if prev is not None and opts.objective == "energy":
            # (the length objective returns the best iterate so far, which may repeat)
            assert not np.array_equal(prev, out.curve.control_points)
        prev = out.curve.control_points
    np.testing.assert_array_equal(prev, final.curve.control_points)


@pytest.mark.parametrize("share", [0.0, 0.5, 0.9, 1.0])
def test_length_model_qp_is_the_minimiser_of_its_quadratic(share):
    """With no active row, the QP's answer is the stationary point of the length model
    ``sum w_i (|d_i|^2 - a_i (u_i . d_i)^2 + 2 a_i d0_i . d_i) + weight sum |second differences|^2
    + PROX |P - P0|^2``, written here term by term; its gradient and Hessian are taken by central
    differences (exact for a quadratic), not from the QP's own assembly."""
    from hybridplan.search.corridor_qp import PROX, solve_corridor_qp

    rng = np.random.default_rng(3)
    n, weight = 11, 0.01
    p0 = np.cumsum(rng.uniform(0.02, 0.08, (n, 2)) * [1.0, 0.6], axis=0) - 0.2
    p0[4] = p0[3]                                     # a zero-length segment keeps the majoriser
    d0 = np.diff(p0, axis=0)
    seg = np.linalg.norm(d0, axis=1)
    w = rng.uniform(0.5, 2.0, n - 1)
    a = np.where(seg > 0, share, 0.0)
    u = d0 / np.where(seg > 0, seg, 1.0)[:, None]

    def model(x):
        p = x.reshape(-1, 2)
        d = np.diff(p, axis=0)
        d2 = np.diff(p, n=2, axis=0)
        along = np.sum(u * d, axis=1)
        return float(np.sum(w * (np.sum(d * d, axis=1) - a * along ** 2 + 2 * a * np.sum(d0 * d, axis=1)))
                     + weight * np.sum(d2 * d2) + PROX * np.sum((p - p0) ** 2))

    free = np.arange(2, 2 * n - 2)                    # the ends are held
    x0, m, h = p0.ravel(), len(free), 1.0
    grad, hess = np.zeros(m), np.zeros((m, m))
    for i, fi in enumerate(free):
        e = np.zeros(2 * n)
        e[fi] = h
        grad[i] = (model(x0 + e) - model(x0 - e)) / (2 * h)
        for j, fj in enumerate(free):
            f = np.zeros(2 * n)
            f[fj] = h
            hess[i, j] = (model(x0 + e + f) - model(x0 + e - f) - model(x0 - e + f) + model(x0 - e - f)) / (4 * h * h)
    want = x0.copy()
    want[free] -= np.linalg.solve(hess, grad)
    bez = bezier_matrices(clamped_uniform_knots(n, 3), 3)
    n_spans = len(bez)
    normals = np.tile([1.0, 0.0], (n_spans, 1, 1))    # x >= -10: a real row, never active
    offsets = np.full((n_spans, 1), -10.0)
    box = np.full((n, 2), 10.0)
    got, ok, status = solve_corridor_qp(p0, bez, normals, offsets, -box, box, weight=weight, seg_weights=w,
                                        seg_along=a)
    assert ok, status
    np.testing.assert_allclose(got.ravel(), want, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(got[[0, -1]], p0[[0, -1]])


@pytest.mark.parametrize("kind,seed", [("rect-passages", 1), pytest.param("slit", 2, marks=pytest.mark.slow)])
def test_newton_share_slides_the_points_in_fewer_iterations(kind, seed):
    """Where the route wraps obstacles the majoriser (``newton_share=0``) holds the points back and
    needs dozens of QPs; the default model reaches a curve no longer in under half as many, and
    both are feasible and exact at the ends."""
    sc, orc, route = scene(kind, seed, 1.0)
    slow = corridor_refine(sc, route, CorridorOptions(newton_share=0.0))
    fast = refined(kind, seed, 1.0)
    assert slow.status == fast.status == "converged"
    assert 2 * fast.iterations <= slow.iterations, (fast.iterations, slow.iterations)
    slow_length = dense_check(sc, slow.curve, what="majoriser")
    fast_length = dense_check(sc, fast.curve, what="default")
    assert orc.length * (1 - 1e-6) <= fast_length <= slow_length


@pytest.mark.parametrize("solver", ["daqp", "highs"])
@pytest.mark.parametrize("kind,seed,scale", [("builtin", "seed-env1", 1.0), ("slit", 1, 1.0)], ids=["seed-env1", "slit-1"])
def test_other_qp_backends_are_feasible_too(solver, kind, seed, scale):
    sc, orc, route = scene(kind, seed, scale)
    out = corridor_refine(sc, route, CorridorOptions(qp_solver=solver, max_iterations=20, objective="energy"))
    assert out.status in ("converged", "max_iterations", "qp_inexact"), out.message
    length = dense_check(sc, out.curve, what=f"{sc.name} {solver}")
    assert length >= orc.length * (1 - 1e-6)
    if out.status != "qp_inexact":
        assert length <= 1.02 * orc.length


@pytest.mark.parametrize("kind,seed,scale", SCENES[:8], ids=_ids(SCENES[:8]))
def test_certificate_of_refined_curves_is_the_hull_proof(kind, seed, scale):
    """The refinement builds curves whose Bezier hulls keep the clearance: the certificate's first
    proof settles them (a consistency check between the modules; the truth is checked above)."""
    sc, orc, route = scene(kind, seed, scale)
    out = refined(kind, seed, scale)
    cert = hp.certify_curve(out.curve, sc.world, sc.clearance)
    assert cert.feasible and cert.proof == "convex hull", cert


def _hand_made():
    from hybridplan.scenario import Scenario

    gap = (Polygon(((4.0, 0.0), (6.0, 0.0), (6.0, 4.5), (4.0, 4.5))), Polygon(((4.0, 5.5), (6.0, 5.5), (6.0, 10.0), (4.0, 10.0))))
    touching = (Polygon(((4.0, 0.0), (6.0, 0.0), (6.0, 5.0), (4.0, 5.0))), Polygon(((4.0, 5.0), (6.0, 5.0), (6.0, 10.0), (4.0, 10.0))))
    o = 1e6
    return {
        # the only route runs along the bottom bound, exactly the clearance below a rectangle
        "along-bound": Scenario("along-bound", World((0.0, 0.0, 10.0, 5.0), (Polygon(((3.0, 0.5), (7.0, 0.5), (7.0, 2.0), (3.0, 2.0))),)),
                                (0.0, 0.0), (10.0, 0.0), clearance=0.5),
        # a passage exactly 2 * clearance wide
        "exact-gap": Scenario("exact-gap", World((0.0, 0.0, 10.0, 10.0), gap), (1.0, 1.0), (9.0, 9.0), clearance=0.5),
        # two squares touching along an edge at clearance 0: the zero-width slit between them is free space
        "zero-gap": Scenario("zero-gap", World((0.0, 0.0, 10.0, 10.0), touching), (1.0, 1.0), (9.0, 9.0)),
        # the start exactly at the clearance from a disk
        "start-contact": Scenario("start-contact", World((0.0, 0.0, 10.0, 10.0), (Circle((2.0, 1.0), 0.5), Circle((5.0, 5.0), 1.0))),
                                  (1.2, 1.0), (9.0, 9.0), clearance=0.3),
        # far from the origin
        "far": Scenario("far", World((o, o, o + 10.0, o + 10.0), (Circle((o + 5.0, o + 5.0), 1.0),)), (o + 1.0, o + 1.0),
                        (o + 9.0, o + 9.0), clearance=0.2),
    }


# the passages exactly as wide as the clearance allows take many QPs: seconds
@pytest.mark.parametrize("name", ["along-bound", pytest.param("exact-gap", marks=pytest.mark.slow),
                                  pytest.param("zero-gap", marks=pytest.mark.slow), "start-contact", "far"])
def test_corridor_refine_on_contact_cases(name):
    sc = _hand_made()[name]
    orc = cached_shortest_path(sc)
    assert orc.solved
    route = np.array([sc.start, sc.goal]) if name == "along-bound" else exact_route(sc, orc)
    for k in (1, 2, 5, 60):
        out = corridor_refine(sc, route, CorridorOptions(max_iterations=k))
        np.testing.assert_array_equal(out.curve.control_points[0], sc.start)
        np.testing.assert_array_equal(out.curve.control_points[-1], sc.goal)
        length = dense_check(sc, out.curve, what=f"{name} iterate {k}")
    assert orc.length * (1 - 1e-6) <= length <= 1.02 * orc.length
