"""Tests of the exact shortest-path oracle (`hybridplan.search.oracle`).

Closed forms where a hand formula exists; elsewhere an independent approximate method written here:
the exact visibility graph of *polygonised* obstacles. Inscribed polygons (smaller obstacles) give a
lower bound on the true length and circumscribed polygons (larger obstacles) an upper bound, so the
oracle must lie between the two.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import ConvexHull

from hybridplan.errors import ScenarioError
from hybridplan.search.oracle import OracleResult, pieces_length, sample, shortest_path, supports
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World

BIG = (-50.0, -50.0, 50.0, 50.0)


def polyline_length(path):
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def check_path(sc: Scenario, res: OracleResult, rel=2e-4):
    """The dense polyline is feasible, joins start to goal, and is just longer than the exact length."""
    assert res.status == "solved"
    p = res.path
    assert p.ndim == 2 and p.shape[1] == 2 and len(p) >= 2
    np.testing.assert_allclose(p[0], sc.start, atol=1e-12)
    np.testing.assert_allclose(p[-1], sc.goal, atol=1e-12)
    assert np.all(sc.world.bounds_margin(p) >= -1e-9)
    if sc.world.obstacles:
        assert sc.world.polyline_clearance(p) >= sc.clearance - 1e-9
    pl = polyline_length(p)
    assert pl >= res.length - 1e-9
    assert pl <= res.length * (1 + rel) + 1e-9
    assert math.isclose(pieces_length(res.pieces), res.length, rel_tol=1e-12)
    # the pieces join up
    ends = []
    for pc in res.pieces:
        if pc[0] == "line":
            ends.append((np.asarray(pc[1]), np.asarray(pc[2])))
        else:
            _, c, r, t0, t1 = pc
            ends.append((np.add(c, r * np.array([math.cos(t0), math.sin(t0)])),
                         np.add(c, r * np.array([math.cos(t1), math.sin(t1)]))))
    np.testing.assert_allclose(ends[0][0], sc.start, atol=1e-9)
    np.testing.assert_allclose(ends[-1][1], sc.goal, atol=1e-9)
    for (_, q), (p2, _) in zip(ends[:-1], ends[1:]):
        np.testing.assert_allclose(q, p2, atol=1e-9)


# ------------------------------------------------------------------------------------------------
# the independent method: visibility graph of polygonised obstacles
# ------------------------------------------------------------------------------------------------
def _ccw(v):
    v = np.asarray(v, float)
    a = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    return v if a > 0 else v[::-1].copy()


def polygonised_obstacles(sc: Scenario, n_sides: int, outer: bool):
    """Obstacles grown by the clearance as polygons: inscribed (``outer=False``) or circumscribed."""
    c = sc.clearance
    f = 1.0 / math.cos(math.pi / n_sides) if outer else 1.0
    ang = 0.1234 + 2 * math.pi * np.arange(n_sides) / n_sides
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    out = []
    for o in sc.world.obstacles:
        if isinstance(o, Circle):
            out.append(np.asarray(o.center) + (o.radius + c) * f * ring)
        elif c == 0:
            out.append(_ccw(o.vertices))
        else:  # convex polygons only: the Minkowski sum is the hull of the grown vertices
            pts = (np.asarray(o.vertices)[:, None, :] + c * f * ring[None]).reshape(-1, 2)
            out.append(pts[ConvexHull(pts).vertices])
    return [_ccw(p) for p in out]


def _inside(polys, pts):
    """Even-odd point-in-polygon for every polygon; True where a point is strictly inside one."""
    res = np.zeros(len(pts), bool)
    for v in polys:
        w = np.roll(v, -1, axis=0)
        p = pts[:, None, :]
        straddle = (v[:, 1] > p[..., 1]) != (w[:, 1] > p[..., 1])
        dy = np.where(w[:, 1] != v[:, 1], w[:, 1] - v[:, 1], 1.0)
        xc = v[:, 0] + (p[..., 1] - v[:, 1]) * (w[:, 0] - v[:, 0]) / dy
        res |= (np.count_nonzero(straddle & (p[..., 0] < xc), axis=1) % 2) == 1
    return res


def visibility_length(sc: Scenario, polys) -> float:
    """Exact shortest path among polygons inside the bounds (visibility graph over vertices)."""
    delta = 1e-9 * sc.world.size
    nodes, prev, nxt = [np.asarray(sc.start, float), np.asarray(sc.goal, float)], [], []
    raw = [np.asarray(sc.start, float), np.asarray(sc.goal, float)]
    for v in polys:
        e = np.roll(v, -1, axis=0) - v
        n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
        bis = n + np.roll(n, 1, axis=0)
        bis /= np.linalg.norm(bis, axis=1)[:, None]
        nodes.append(v + delta * bis)  # pushed just outside, so nothing touches exactly
        raw.append(v)
        prev.append(np.roll(v, 1, axis=0))
        nxt.append(np.roll(v, -1, axis=0))
    X = np.vstack([np.atleast_2d(a) for a in nodes])
    V0 = np.vstack([np.atleast_2d(a) for a in raw])
    PR = np.vstack([np.full((2, 2), np.nan)] + prev)
    NX = np.vstack([np.full((2, 2), np.nan)] + nxt)
    x0, y0, x1, y1 = sc.world.bounds
    ok = ~_inside(polys, X) & (X[:, 0] >= x0) & (X[:, 0] <= x1) & (X[:, 1] >= y0) & (X[:, 1] <= y1)
    ok[:2] = True
    idx = np.nonzero(ok)[0]
    I, J = np.triu_indices(len(idx), k=1)
    I, J = idx[I], idx[J]

    def tangent(a, b):
        # a path can only bend at a vertex when the line keeps both neighbours on one side
        d = V0[b] - V0[a]
        s1 = d[:, 0] * (PR[a, 1] - V0[a, 1]) - d[:, 1] * (PR[a, 0] - V0[a, 0])
        s2 = d[:, 0] * (NX[a, 1] - V0[a, 1]) - d[:, 1] * (NX[a, 0] - V0[a, 0])
        return ~(s1 * s2 < 0)  # nan (start/goal) counts as tangent

    keep = tangent(I, J) & tangent(J, I)
    I, J = I[keep], J[keep]
    A, B = X[I], X[J]
    free = np.ones(len(I), bool)
    lo, hi = np.minimum(A, B), np.maximum(A, B)
    for v in polys:
        m = free & np.all(hi >= v.min(axis=0), axis=1) & np.all(lo <= v.max(axis=0), axis=1)
        ii = np.nonzero(m)[0]
        if not len(ii):
            continue
        a, b = A[ii][:, None, :], B[ii][:, None, :]
        c, d = v[None], np.roll(v, -1, axis=0)[None]

        def cr(p, q, r):
            return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

        hit = (cr(a, b, c) * cr(a, b, d) < 0) & (cr(c, d, a) * cr(c, d, b) < 0)
        free[ii[hit.any(axis=1)]] = False
    I, J = I[free], J[free]
    w = np.linalg.norm(X[I] - X[J], axis=1)
    g = csr_matrix((w, (I, J)), shape=(len(X), len(X)))
    dist = dijkstra(g, directed=False, indices=0)
    return float(dist[1])


def bracket(sc: Scenario, n_sides: int = 96):
    lo = visibility_length(sc, polygonised_obstacles(sc, n_sides, outer=False))
    hi = visibility_length(sc, polygonised_obstacles(sc, n_sides, outer=True))
    return lo, hi


def assert_bracketed(sc, res, n_sides=96, gap=5e-3):
    lo, hi = bracket(sc, n_sides)
    slack = 1e-7 * sc.world.size
    if math.isinf(res.length):
        assert res.status == "unreachable"
        assert math.isinf(hi), "a feasible polygonal path exists but the oracle says unreachable"
        return lo, hi
    assert lo - slack <= res.length <= hi + slack, (lo, res.length, hi)
    if math.isfinite(hi):
        assert hi - lo <= gap * res.length
    return lo, hi


def scen(obstacles, start, goal, bounds=BIG, clearance=0.0):
    return Scenario("t", World(bounds, tuple(obstacles)), start, goal, clearance=clearance)


# ------------------------------------------------------------------------------------------------
# closed forms
# ------------------------------------------------------------------------------------------------
def test_free_direct_line():
    sc = scen([Circle((5.0, 5.0), 1.0)], (0.0, 0.0), (10.0, -3.0))
    res = shortest_path(sc)
    assert res.status == "solved"
    assert res.length == pytest.approx(math.hypot(10, 3), abs=1e-12)
    assert len(res.pieces) == 1 and res.pieces[0][0] == "line"
    check_path(sc, res)


def test_empty_world():
    sc = scen([], (1.0, 2.0), (4.0, 6.0))
    res = shortest_path(sc)
    assert res.length == pytest.approx(5.0, abs=1e-12)
    check_path(sc, res)


@pytest.mark.parametrize("d,r", [(5.0, 2.0), (3.0, 2.9), (10.0, 0.5)])
def test_single_disk_closed_form(d, r):
    sc = scen([Circle((d, 0.0), r)], (0.0, 0.0), (2 * d, 0.0))
    res = shortest_path(sc)
    alpha = math.acos(r / d)
    expected = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * alpha)
    assert res.status == "solved"
    assert abs(res.length - expected) <= 1e-9
    kinds = [p[0] for p in res.pieces]
    assert kinds == ["line", "arc", "line"]
    arc = res.pieces[1]
    assert arc[2] == pytest.approx(r) and abs(arc[4] - arc[3]) == pytest.approx(math.pi - 2 * alpha, abs=1e-12)
    check_path(sc, res)
    # a denser sample is shorter, and never below the exact length
    fine = sample(res, max_angle_step=0.001)
    assert res.length - 1e-12 <= polyline_length(fine) < polyline_length(res.path)


def test_clearance_equals_grown_circles():
    circles = [Circle((3.0, 0.3), 1.0), Circle((6.0, -0.5), 1.2), Circle((4.5, 2.5), 0.7)]
    c = 0.4
    a = shortest_path(scen(circles, (0.0, 0.0), (9.0, 0.5), clearance=c))
    grown = [Circle(o.center, o.radius + c) for o in circles]
    b = shortest_path(scen(grown, (0.0, 0.0), (9.0, 0.5)))
    assert a.status == b.status == "solved"
    assert abs(a.length - b.length) <= 1e-9
    check_path(scen(circles, (0.0, 0.0), (9.0, 0.5), clearance=c), a)


def test_square_corners_clearance_zero():
    sq = Polygon(((4.0, -1.0), (6.0, -1.0), (6.0, 1.0), (4.0, 1.0)))
    sc = scen([sq], (0.0, 0.0), (10.0, 0.0))
    res = shortest_path(sc)
    assert abs(res.length - (2 * math.sqrt(17.0) + 2.0)) <= 1e-9
    assert all(p[0] == "line" for p in res.pieces)
    check_path(sc, res)


@pytest.mark.parametrize("c", [0.25, 0.5, 1.0])
def test_rounded_square(c):
    sq = Polygon(((4.0, -1.0), (6.0, -1.0), (6.0, 1.0), (4.0, 1.0)))
    sc = scen([sq], (0.0, 0.0), (10.0, 0.0), clearance=c)
    res = shortest_path(sc)
    # tangent from the start to the corner disk at (4, 1), arc to the top normal, edge, mirror image
    dd = math.sqrt(17.0)
    phi = math.atan2(-1.0, -4.0) % (2 * math.pi)
    theta = phi - math.acos(c / dd)
    expected = 2 * (math.sqrt(17.0 - c * c) + c * (theta - math.pi / 2)) + 2.0
    assert abs(res.length - expected) <= 1e-9
    check_path(sc, res)
    assert_bracketed(sc, res)


def test_polygon_orientation_does_not_matter():
    v = ((4.0, -1.0), (6.0, -0.5), (5.5, 1.5), (4.2, 1.0))
    a = shortest_path(scen([Polygon(v)], (0.0, 0.0), (10.0, 0.3), clearance=0.3))
    b = shortest_path(scen([Polygon(v[::-1])], (0.0, 0.0), (10.0, 0.3), clearance=0.3))
    assert abs(a.length - b.length) <= 1e-9


def test_two_overlapping_disks():
    obs = [Circle((4.0, 0.2), 1.5), Circle((5.8, -0.3), 1.6)]
    sc = scen(obs, (0.0, 0.0), (10.0, 0.0))
    res = shortest_path(sc)
    check_path(sc, res)
    lo, hi = assert_bracketed(sc, res)
    # going around the union is longer than around either disk alone
    for o in obs:
        assert res.length > shortest_path(scen([o], (0.0, 0.0), (10.0, 0.0))).length + 1e-3


def test_nonconvex_polygon_clearance_zero():
    # a U open towards the start: the path must leave the pocket and go round
    u = Polygon(((3, -3), (8, -3), (8, 3), (3, 3), (3, 2), (7, 2), (7, -2), (3, -2)))
    sc = scen([u], (5.0, 0.0), (12.0, 0.0))
    res = shortest_path(sc)
    check_path(sc, res)
    lo, hi = assert_bracketed(sc, res)
    assert abs(lo - res.length) <= 1e-6 and abs(hi - res.length) <= 1e-6


def test_wall_makes_goal_unreachable():
    wall = [Circle((5.0, y), 0.8) for y in np.arange(-0.5, 10.6, 1.0)]
    sc = scen(wall, (1.0, 5.0), (9.0, 5.0), bounds=(0.0, 0.0, 10.0, 10.0))
    res = shortest_path(sc)
    assert res.status == "unreachable"
    assert res.length == math.inf
    assert res.path.shape == (0, 2) and res.pieces == ()
    # with a gap in the wall it is solved
    gapped = [w for w in wall if abs(w.center[1] - 5.5) > 0.6]
    res2 = shortest_path(scen(gapped, (1.0, 5.0), (9.0, 5.0), bounds=(0.0, 0.0, 10.0, 10.0)))
    assert res2.status == "solved"


def test_clearance_closes_a_gap():
    obs = [Circle((5.0, 2.0), 1.0), Circle((5.0, -1.0), 1.0)]  # gap of 1 between them
    bounds = (0.0, -2.5, 10.0, 3.5)
    assert shortest_path(scen(obs, (0.0, 0.5), (10.0, 0.5), bounds=bounds, clearance=0.45)).status == "solved"
    res = shortest_path(scen(obs, (0.0, 0.5), (10.0, 0.5), bounds=bounds, clearance=0.55))
    # the gap is closed; around the outside the disks touch the bounds once grown
    assert res.status == "unreachable"


def test_bounds_force_a_longer_way():
    disk = Circle((5.0, 6.5), 3.0)
    start, goal = (1.0, 5.0), (9.0, 5.0)
    free = shortest_path(scen([disk], start, goal, bounds=(-20.0, -20.0, 30.0, 30.0)))
    # the bottom of the disk (y = 3.5) is below the lower side: the short way round is cut off,
    # though its tangent points (y ~ 3.76) are inside the bounds; only the arc leaves them
    sc = scen([disk], start, goal, bounds=(0.0, 3.6, 10.0, 12.0))
    res = shortest_path(sc)
    assert res.status == "solved"
    assert res.length > free.length + 1.0
    check_path(sc, res)
    d = math.hypot(4.0, 1.5)
    gamma = 2 * math.atan2(4.0, 1.5)
    alpha = math.acos(3.0 / d)
    over = 2 * math.sqrt(d * d - 9.0) + 3.0 * (2 * math.pi - gamma - 2 * alpha)
    under = 2 * math.sqrt(d * d - 9.0) + 3.0 * (gamma - 2 * alpha)
    assert abs(free.length - under) <= 1e-9
    assert abs(res.length - over) <= 1e-9
    # a disk across the top side as well: no way at all
    sc2 = scen([disk], start, goal, bounds=(0.0, 3.6, 10.0, 9.4))
    assert shortest_path(sc2).status == "unreachable"


def test_start_and_goal_blocked_defensive():
    sc = scen([Circle((5.0, 0.0), 1.0)], (0.0, 0.0), (10.0, 0.0))
    bad = scen([Circle((5.0, 0.0), 1.0)], (0.0, 0.0), (10.0, 0.0))
    object.__setattr__(bad, "start", (5.0, 0.5))  # bypass the scenario's validation
    r = shortest_path(bad)
    assert r.status == "start_blocked" and r.length == math.inf and r.path.shape == (0, 2)
    object.__setattr__(bad, "start", (0.0, 0.0))
    object.__setattr__(bad, "goal", (100.0, 0.0))  # outside the bounds
    assert shortest_path(bad).status == "goal_blocked"
    assert shortest_path(sc).status == "solved"


def test_supports():
    sc = scen([Circle((5.0, 0.0), 1.0), Polygon(((0, 3), (1, 3), (1, 4)))], (0.0, 0.0), (10.0, 0.0))
    assert supports(sc)
    fake = types.SimpleNamespace(world=types.SimpleNamespace(obstacles=(object(),)))
    assert not supports(fake)
    with pytest.raises(ScenarioError):
        shortest_path(fake)


# ------------------------------------------------------------------------------------------------
# random worlds against the independent method
# ------------------------------------------------------------------------------------------------
def random_world(seed):
    rng = np.random.default_rng(seed)
    bounds = (0.0, 0.0, 20.0, 14.0)
    c = [0.0, 0.3, 0.6][seed % 3]
    start, goal = np.array([1.0, rng.uniform(1, 13)]), np.array([19.0, rng.uniform(1, 13)])
    obs = []
    for _ in range(int(rng.integers(5, 16))):
        ctr = rng.uniform([2, -1], [18, 15])
        r = rng.uniform(0.5, 2.5)
        obs.append(Circle((float(ctr[0]), float(ctr[1])), float(r)))
    for _ in range(int(rng.integers(1, 4))):
        ctr = rng.uniform([3, 1], [17, 13])
        k = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        rad = rng.uniform(0.6, 2.0)
        pts = ctr + rad * np.stack([np.cos(ang), np.sin(ang)], axis=1) * rng.uniform(0.7, 1.0, (k, 1))
        hull = pts[ConvexHull(pts).vertices]
        obs.append(Polygon(tuple((float(x), float(y)) for x, y in hull)))
    world = World(bounds, tuple(obs))
    obs = [o for o in obs if float(np.min(World(bounds, (o,)).clearance(np.stack([start, goal])))) > c + 0.1]
    return Scenario(f"random-{seed}", World(bounds, tuple(obs)), tuple(start), tuple(goal), clearance=c)


@pytest.mark.parametrize("seed", [*range(4), *(pytest.param(s, marks=pytest.mark.slow) for s in range(4, 12))])
def test_random_worlds_against_polygonised_visibility(seed):
    sc = random_world(seed)
    res = shortest_path(sc)
    assert res.status in ("solved", "unreachable")
    assert_bracketed(sc, res)
    if res.status == "solved":
        check_path(sc, res)
        assert res.length >= math.dist(sc.start, sc.goal) - 1e-12


def test_random_worlds_are_mostly_nontrivial():
    # guard against a vacuous random test: most worlds are solved and need a detour
    solved = detour = 0
    for seed in range(12):
        sc = random_world(seed)
        res = shortest_path(sc)
        solved += res.status == "solved"
        detour += res.status == "solved" and res.length > math.dist(sc.start, sc.goal) + 1e-3
    assert solved >= 8 and detour >= 6


def test_dense_random_world_path_is_feasible():
    rng = np.random.default_rng(7)
    obs = []
    while len(obs) < 120:
        ctr = rng.uniform(0, 50, 2)
        if min(np.hypot(*(ctr - 1)), np.hypot(*(ctr - 49))) < 4:
            continue
        obs.append(Circle((float(ctr[0]), float(ctr[1])), float(rng.uniform(0.5, 2.0))))
    sc = scen(obs, (1.0, 1.0), (49.0, 49.0), bounds=(0.0, 0.0, 50.0, 50.0), clearance=0.2)
    res = shortest_path(sc)
    assert res.status == "solved"
    check_path(sc, res)
    # the path never crosses a grown circle (exact pieces): every line piece keeps the clearance
    for pc in res.pieces:
        if pc[0] == "line":
            assert float(sc.world.segment_clearance(np.asarray(pc[1]), np.asarray(pc[2]))) >= 0.2 - 1e-9


# ------------------------------------------------------------------------------------------------
# paths along a vertical grown edge (regression: test_families.py::test_oracle_regressions)
# ------------------------------------------------------------------------------------------------
# The exposed arc of the lower-right vertex disk of a rectangle is [3 pi / 2, 2 pi]; its blocked
# run [0, 3 pi / 2] starts at the cut at angle 0. The oracle used to keep every run starting at 0
# whole (as if it continued across the cut from 2 pi), so the tangent point at angle exactly 0 -- the
# end of a segment along the grown right edge -- was blocked: no path could run along the right
# side of a rectangle (or along collinear right sides of several): many mazes were reported
# unreachable, others solved with a detour (a wrong "exact" length).
def _rect(x0, y0, x1, y1):
    return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def _round_corner(p, v, c):
    """Tangent from ``p`` (left of ``v``) to the disk ``(v, c)`` and the arc on to its +x normal."""
    dx, dy = abs(p[0] - v[0]), abs(p[1] - v[1])
    d = math.hypot(dx, dy)
    return math.sqrt(d * d - c * c) + c * (math.pi - math.atan2(dy, dx) - math.acos(c / d))


def _right_side_case(name):
    """(obstacles, start, goal, bounds, clearance, exact length); the path hugs x = 1 + c."""
    c, bounds = 0.1, (0.0, 0.0, 3.0, 4.0)
    if name == "single":  # one rectangle, flush through the left side of the bounds
        obs, s, g, v1, v2 = [_rect(-1, 1, 1, 3)], (0.5, 0.5), (0.5, 3.5), (1, 1), (1, 3)
    elif name == "free-standing":  # the left way round exists, but it is longer (was taken instead)
        obs, s, g, v1, v2 = [_rect(0.5, 1, 1, 3)], (0.9, 0.5), (0.9, 3.5), (1, 1), (1, 3)
    elif name == "stacked":  # a shared edge: the vertices (1, 2) lie on the other's side
        obs, s, g, v1, v2 = [_rect(-1, 1, 1, 2), _rect(-1, 2, 1, 3)], (0.5, 0.5), (0.5, 3.5), (1, 1), (1, 3)
    elif name == "staircase":  # the upper one narrower: its corner (0, 2) lies on the lower's top edge
        obs, s, g, v1, v2 = [_rect(-1, 1, 1, 2), _rect(0, 2, 1, 3)], (0.5, 0.5), (0.5, 3.5), (1, 1), (1, 3)
    elif name == "gap":  # two walls with collinear right edges and a gap between them
        obs = [_rect(-1, 0.5, 1, 1.5), _rect(-1, 2.5, 1, 3.5)]
        s, g, v1, v2 = (0.5, 0.2), (0.5, 3.8), (1, 0.5), (1, 3.5)
    else:  # "maze": a gap plus a short wall flush with the gap's lower wall, as in the maze family
        obs = [_rect(-1, 0.5, 1, 1.5), _rect(0.9, 1.5, 1, 2.0), _rect(-1, 2.5, 1, 3.5), _rect(0.5, 3.5, 1, 3.6)]
        s, g, v1, v2 = (0.5, 0.2), (0.5, 3.9), (1, 0.5), (1, 3.6)
    length = _round_corner(s, v1, c) + (v2[1] - v1[1]) + _round_corner(g, v2, c)
    return obs, s, g, bounds, c, length


def _similar(pt, k, scale):
    """Rotation by k quarter turns about the origin, then scaling: exact for k alone."""
    x, y = pt
    for _ in range(k):
        x, y = -y, x
    return (x * scale, y * scale)


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
@pytest.mark.parametrize("k", range(4))
@pytest.mark.parametrize("name", ["single", "free-standing", "stacked", "staircase", "gap", "maze"])
def test_path_along_collinear_grown_edges(name, k, scale):
    obs, s, g, bounds, c, length = _right_side_case(name)
    corners = [_similar(p, k, scale) for p in ((bounds[0], bounds[1]), (bounds[2], bounds[3]))]
    xs, ys = sorted(p[0] for p in corners), sorted(p[1] for p in corners)
    obs = [Polygon(tuple(_similar(v, k, scale) for v in o.vertices)) for o in obs]
    sc = scen(obs, _similar(s, k, scale), _similar(g, k, scale), bounds=(xs[0], ys[0], xs[1], ys[1]),
              clearance=c * scale)
    res = shortest_path(sc)
    assert res.status == "solved", res.message
    size = sc.world.size
    assert abs(res.length - length * scale) <= 1e-9 * size, (res.length, length * scale)
    p = res.path
    assert float(sc.world.segment_clearance(p[:-1], p[1:]).min()) >= sc.clearance - 1e-9 * size
    assert np.all(sc.world.bounds_margin(p) >= -1e-9 * size)
    assert polyline_length(p) == pytest.approx(res.length, rel=2e-4)
    if scale == 1.0:
        check_path(sc, res)
        assert_bracketed(sc, res)  # the independent polygonised visibility graph agrees


# ------------------------------------------------------------------------------------------------
# the lazy A* solver against the full tangent graph
# ------------------------------------------------------------------------------------------------
def _same_answer(sc, rel=1e-9):
    full = shortest_path(sc, method="full")
    lazy = shortest_path(sc, method="lazy")
    assert lazy.status == full.status
    if full.status == "solved":
        assert math.isclose(lazy.length, full.length, rel_tol=rel, abs_tol=1e-12)
        check_path(sc, lazy)
    return full


def mixed_world(seed):
    """A denser world of circles and convex polygons, clearance 0 or > 0 (alternating with the seed)."""
    rng = np.random.default_rng(1000 + seed)
    bounds = (0.0, 0.0, 30.0, 20.0)
    c = [0.0, 0.25, 0.0, 0.5][seed % 4]
    start, goal = np.array([1.0, rng.uniform(1, 19)]), np.array([29.0, rng.uniform(1, 19)])
    obs = []
    for _ in range(int(rng.integers(10, 40))):
        ctr = rng.uniform([2, -1], [28, 21])
        obs.append(Circle((float(ctr[0]), float(ctr[1])), float(rng.uniform(0.3, 2.0))))
    for _ in range(int(rng.integers(1, 6))):
        ctr = rng.uniform([3, 1], [27, 19])
        k = int(rng.integers(3, 8))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        pts = ctr + rng.uniform(0.6, 2.5) * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        hull = pts[ConvexHull(pts).vertices]
        obs.append(Polygon(tuple((float(x), float(y)) for x, y in hull)))
    obs = [o for o in obs if float(np.min(World(bounds, (o,)).clearance(np.stack([start, goal])))) > c + 0.1]
    return Scenario(f"mixed-{seed}", World(bounds, tuple(obs)), tuple(start), tuple(goal), clearance=c)


@pytest.mark.parametrize("seed", [*range(10), *(pytest.param(s, marks=pytest.mark.slow) for s in range(10, 40))])
def test_lazy_equals_full_on_mixed_worlds(seed):
    _same_answer(mixed_world(seed))


@pytest.mark.parametrize("seed", range(12))
def test_lazy_equals_full_on_bracketed_worlds(seed):
    _same_answer(random_world(seed))


def test_lazy_equals_full_worlds_are_nontrivial():
    # the comparison is not vacuous: both clearances, solved detours and unreachable goals occur
    kinds = set()
    for seed in range(40):
        sc = mixed_world(seed)
        res = shortest_path(sc, method="full")
        detour = res.solved and res.length > math.dist(sc.start, sc.goal) + 1e-3
        kinds.add((sc.clearance > 0, res.status, detour))
    assert (False, "solved", True) in kinds and (True, "solved", True) in kinds


@pytest.mark.parametrize("n,seed,clearance", [(100, 1, 0.0), pytest.param(300, 2, 0.0, marks=pytest.mark.slow),
                                              (300, 3, 0.4), pytest.param(600, 4, 0.0, marks=pytest.mark.slow)])
def test_lazy_equals_full_on_random_circle_worlds(n, seed, clearance):
    from hybridplan import random_scenario

    _same_answer(random_scenario(n, seed=seed, clearance=clearance))


@pytest.mark.parametrize("name", ["bounds-endpoints", "circles-contact", "rect-passages", "maze", "slit",
                                  pytest.param("dense-clearance", marks=pytest.mark.slow), "nonconvex", "mixed-random"])
@pytest.mark.parametrize("seed", [0, 1])
def test_lazy_equals_full_on_families(name, seed):
    from hybridplan.datasets import family_scenario

    _same_answer(family_scenario(name, seed, 1.0))


#: ``shortest_path(family_scenario(name, k))`` lengths, worlds 0-9, recorded before the batched
#: polygon pass (:mod:`hybridplan.search.oracle.polygon_pass`) replaced the per-polygon loop
FAMILY_LENGTHS = {
    "maze": (6.861809338173882, 6.447894033875615, 6.36944455576867, 21.163844004482517, 7.843648327153266,
             12.115752075542677, 4.447331037472047, 10.81729606721431, 13.150711927856392, 3.1185456820806383),
    "rect-passages": (6.733201358963219, 8.189987441918944, 5.050658389894627, 6.021585759119985,
                      10.626760152878981, 13.562365563183466, 9.720266851505954, 10.835816605234593,
                      8.38341715434357, 7.312000349495069),
    "nonconvex": (10.045127606702549, 9.22914338753038, 9.074523890565516, 8.56366106616202, 8.834462864632215,
                  8.824454653410243, 9.269166286766106, 9.0983805803601, 9.289817744704111, 8.980269613309709),
    "slit": (4.688818694978155, 6.843223086372415, 4.132145002064695, 5.519149537684741, 8.849721725236245,
             5.2835679979539005, 6.272785293880903, 9.980044561603577, 7.425160094223057, 8.640523309433728),
}


@pytest.mark.parametrize("name", sorted(FAMILY_LENGTHS))
def test_family_lengths_unchanged(name):
    from hybridplan.datasets import family_scenario

    for k, expected in enumerate(FAMILY_LENGTHS[name]):
        res = shortest_path(family_scenario(name, k), method="lazy")
        assert res.status == "solved"
        assert math.isclose(res.length, expected, rel_tol=1e-9), (name, k)


@pytest.mark.slow
def test_lazy_equals_full_on_dense_1000():
    from hybridplan.datasets import family_scenario

    _same_answer(family_scenario("dense-1000", 0, 1.0))


def test_unknown_method():
    with pytest.raises(ValueError):
        shortest_path(scen([], (0, 0), (1, 1)), method="nope")


# ------------------------------------------------------------------------------------------------
# reach bounds (hybridplan.search.oracle.reach): sound pruning, checked by brute force
# ------------------------------------------------------------------------------------------------
def _brute_blocked(prob, A, B):
    """Whether segments ``[A, B]`` pass closer than ``R - eps`` to a grown circle's centre (all circles)."""
    C, thr = prob.C[: prob.ncirc], prob.R[: prob.ncirc] - prob.eps
    D = B - A
    L2 = np.maximum(np.einsum("ij,ij->i", D, D), 1e-300)
    w = C[None] - A[:, None]
    t = np.clip(np.einsum("ijk,ik->ij", w, D) / L2[:, None], 0.0, 1.0)
    q = w - t[..., None] * D[:, None]
    return np.any(np.einsum("ijk,ijk->ij", q, q) < np.where(thr > 0, thr, 0.0) ** 2, axis=1)


def _reach_worlds():
    from hybridplan import random_scenario
    from hybridplan.datasets import family_scenario

    yield random_scenario(400, seed=0)
    yield random_scenario(250, seed=1, clearance=0.4)
    yield family_scenario("dense-clearance", 2, 1.0)
    yield mixed_world(3)
    yield mixed_world(1)


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("k", range(5))
def test_reach_drops_only_blocked_rows(k, compiled, monkeypatch):
    from hybridplan.search.oracle import problem, reach, tables

    monkeypatch.setattr(reach, "MIN_DISKS", 0)  # bounds on small worlds too (polygon vertex disks)
    monkeypatch.setattr(reach, "COMPILED", compiled)
    sc = list(_reach_worlds())[k]
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(k)
    n_drop = n_far = 0
    disks = [-1] + [int(d) for d in rng.choice(np.nonzero(prob.usable)[0], 12, replace=False)]
    for d in disks:
        ctr, rad = (S, 0.0) if d < 0 else (prob.C[d], float(prob.R[d]))
        T = reach.reach_table(prob, ctr, rad, d)
        others = np.array([j for j in range(prob.m) if j != d and prob.usable[j]])
        if d < 0:
            from hybridplan.search.oracle.geometry import _point_tangents

            Q, dj, th = _point_tangents(S, prob.C, prob.R, others)
            dep, arr = np.repeat(S[None], len(Q), axis=0), Q
        else:
            lo, hi, typ, tlo, thi = tables._bitangents_of(prob.C, prob.R, d, others)
            i_lo = lo == d
            dj = np.where(i_lo, hi, lo)
            th_i, th_o = np.where(i_lo, tlo, thi), np.where(i_lo, thi, tlo)
            dep = prob.C[d] + prob.R[d] * np.stack([np.cos(th_i), np.sin(th_i)], axis=1)
            arr = prob.C[dj] + prob.R[dj][:, None] * np.stack([np.cos(th_o), np.sin(th_o)], axis=1)
            ok = prob.ends_valid(np.full(len(dj), d), th_i) & prob.ends_valid(dj, th_o)
            dep, arr, dj = dep[ok], arr[ok], dj[ok]
        reachable = reach.rows_reachable(prob, T, ctr, dep, arr)
        # every dropped row is blocked, by the oracle's own test and by brute force over all circles
        drop = ~reachable
        assert not np.any(prob.segments_free(dep[drop], arr[drop]))
        assert np.all(_brute_blocked(prob, dep[drop], arr[drop]))
        n_drop += int(drop.sum())
        # the disks left out by candidate_disks have no reachable row
        kept = reach.candidate_disks(prob, T, ctr, rad, others)
        far = ~np.isin(dj, kept)
        assert not np.any(reachable[far])
        n_far += int(np.isin(others, kept, invert=True).sum())
    # not vacuous: most rows and many disks are pruned in these crowded worlds
    assert n_drop > 0 and n_far > 0


def test_reach_bound_blocks_every_ray_of_its_bin(monkeypatch):
    """Random tangent rays of a bin, as long as its finite reach (plus the margin), are blocked."""
    from hybridplan import random_scenario
    from hybridplan.search.oracle import problem, reach

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    prob, S, G = problem.prepare(random_scenario(500, seed=4), 1e-10)
    rng = np.random.default_rng(0)
    m = reach.margin(prob)
    dpsi = 2 * math.pi / reach.BINS
    n_rays = 0
    for d in rng.choice(prob.ncirc, 10, replace=False):
        ctr, rad = prob.C[d], float(prob.R[d])
        T = reach.reach_table(prob, ctr, rad, int(d))
        b, side = np.nonzero(np.isfinite(T) & (T > 0))
        psi = (b + rng.uniform(0, 1, len(b))) * dpsi
        sgn = np.where(side == 0, 1.0, -1.0)
        n = np.stack([np.cos(psi - sgn * math.pi / 2), np.sin(psi - sgn * math.pi / 2)], axis=1)
        w = np.stack([np.cos(psi), np.sin(psi)], axis=1)
        P = ctr + rad * n
        Q = P + (T[b, side] + m)[:, None] * w
        assert np.all(_brute_blocked(prob, P, Q))
        n_rays += len(b)
    assert n_rays > 1000


@pytest.mark.parametrize("seed", range(6))
def test_lazy_equals_full_with_reach_bounds_on_small_worlds(seed, monkeypatch):
    """The reach bounds, forced on for small mixed worlds (polygons, clearance), change no answer."""
    from hybridplan.search.oracle import reach

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    _same_answer(mixed_world(seed))


@pytest.mark.parametrize("k", range(5))
@pytest.mark.parametrize("all_after", [2.0, 0.125])
def test_lazy_arc_runs_equal_eager_ones(k, all_after, monkeypatch):
    """Blocked runs built a few disks at a time, in random order (with ``ALL_AFTER = 0.125`` the
    rest all at once when an eighth are built), answer every free-point and free-arc query like the
    runs of all disks built at once (the full graph's)."""
    from hybridplan.search.oracle import blocked_arcs, problem

    monkeypatch.setattr(blocked_arcs, "ALL_AFTER", all_after)
    sc = list(_reach_worlds())[k]
    eager, _, _ = problem.prepare(sc, 1e-10)
    eager.arcs.build_all()
    lazy_, _, _ = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(k)
    m = eager.m
    assert lazy_.arcs.n_slots == 0  # nothing is built before it is asked for
    order = rng.permutation(m)
    for chunk in np.array_split(order[: m // 2], 7):
        lazy_.ensure_arcs(np.concatenate([chunk, chunk[:2]]))  # repeats are harmless
    if all_after > 1:
        assert lazy_.arcs.n_slots == len(np.unique(order[: m // 2]))
    else:
        assert lazy_.arcs.built.all() and lazy_.arcs.n_slots == (~eager.is_point).sum()
    pos = np.nonzero(~eager.is_point)[0]
    disk = rng.choice(pos, 4000)
    th = rng.uniform(0, 2 * np.pi, 4000)
    # tangent-like angles exactly at run ends (shrunk by the tolerance) are the delicate cases
    assert np.array_equal(lazy_.ends_valid(disk, th), eager.ends_valid(disk, th))
    tb = rng.uniform(0, 2 * np.pi, 4000)
    ta, tb = np.minimum(th, tb), np.maximum(th, tb)
    wrap = rng.uniform(size=4000) < 0.5
    assert np.array_equal(lazy_.arcs_free(disk, ta, tb, wrap), eager.arcs_free(disk, ta, tb, wrap))
    assert np.array_equal(lazy_.usable, eager.usable)
    # not vacuous: both blocked and free points, and free arcs, occur
    assert 0 < eager.ends_valid(disk, th).mean() < 1 and eager.arcs_free(disk, ta, tb, wrap).any()


def test_lazy_search_builds_few_arc_tables():
    """In a walled-off 10 000-disk world the lazy search builds the blocked runs of few disks."""
    from hybridplan import random_scenario
    from hybridplan.search.oracle import lazy, problem

    sc = random_scenario(10000, seed=0)
    prob, S, G = problem.prepare(sc, 1e-10)
    lz = lazy._Lazy(prob, S, G)
    n_nodes, edges = lz.search()
    assert edges is None  # unreachable (proved by exhausting the start's component)
    assert 0 < prob.arcs.n_slots < prob.m // 10


@pytest.mark.parametrize("c", [0.0, 0.3, 0.5])
def test_lazy_equals_full_with_ends_on_grown_circles(c):
    """Start and goal on the grown boundaries of circles (contact is legal): their tangents there have
    length zero and the path may leave either way round. The lazy search gives the full graph's
    length (and a real detour in most of them)."""
    circles = (Circle((5.0, 5.0), 2.0), Circle((15.0, 5.5), 2.5), Circle((10.0, 5.3), 1.5))
    r0, r1 = 2.0 + c, 2.5 + c
    detours = 0
    for a0, a1 in ((0.0, math.pi), (0.5, 2.5), (-0.4, 3.6), (math.pi / 2, math.pi / 2), (2.0, 1.0)):
        sc = None
        for nudge in (0.0, 1e-12):  # (where rounding puts the point a hair inside, it is refused)
            start = (5.0 + (r0 + nudge) * math.cos(a0), 5.0 + (r0 + nudge) * math.sin(a0))
            goal = (15.0 + (r1 + nudge) * math.cos(a1), 5.5 + (r1 + nudge) * math.sin(a1))
            try:
                sc = Scenario("contact-ends", World((0.0, 0.0, 20.0, 11.0), circles), start, goal, clearance=c)
                break
            except ScenarioError:
                continue
        full = _same_answer(sc)
        assert full.solved
        detours += full.length > math.dist(start, goal) + 1e-3
    assert detours >= 3  # not straight lines


@pytest.mark.parametrize("sc_args", [(400, 0, 0.0), (300, 3, 0.4)])
def test_dominance_pruning_changes_no_answer(sc_args, monkeypatch):
    """Skipping nodes dominated along a free arc gives the same length (and status) as expanding
    them, and it does skip expansions in crowded worlds."""
    from hybridplan import random_scenario
    from hybridplan.search.oracle import lazy

    n, seed, c = sc_args
    sc = random_scenario(n, seed=seed, clearance=c)
    counts = []
    real_search = lazy._Lazy.search

    def counting(self):
        out = real_search(self)
        counts.append(self.n_dominated)
        return out

    monkeypatch.setattr(lazy._Lazy, "search", counting)
    pruned = shortest_path(sc)
    monkeypatch.setattr(lazy._Lazy, "prune_dominated", False)
    plain = shortest_path(sc)
    assert pruned.status == plain.status == "solved"
    assert math.isclose(pruned.length, plain.length, rel_tol=1e-12)
    assert counts[0] > 0 and counts[1] == 0


def _every_bin_reach(prob, center, radius, disk, idx):
    """Reach table bounded by circles ``idx``, every bin tested (the reach module's conditions)."""
    from hybridplan.search.oracle import reach

    m = reach.margin(prob)
    dpsi = 2 * math.pi / reach.BINS
    psi = (np.arange(reach.BINS) + 0.5) * dpsi
    cs, sn = np.cos(psi), np.sin(psi)
    idx = idx[idx != disk]
    r = prob.R[idx] - prob.eps - m
    idx, r = idx[r > 0], r[r > 0]
    dx = prob.C[idx] - center
    slack = (0.5 * dpsi) * np.hypot(dx[:, 0], dx[:, 1])[:, None]
    tau = dx[:, :1] * cs + dx[:, 1:] * sn
    cr = dx[:, :1] * sn - dx[:, 1:] * cs
    T = np.full((reach.BINS, 2), np.inf)
    for side, sgn in ((0, 1.0), (1, -1.0)):
        cover = (tau - slack >= m) & (np.abs(sgn * cr - radius) < r[:, None] - slack)
        T[:, side] = np.min(np.where(cover, tau + slack, np.inf), axis=0)
    return T


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("k", range(4))
def test_reach_by_intervals_equals_every_bin(k, compiled, monkeypatch):
    """The reach tables, built by evaluating each circle on the bins of its direction interval
    only (compiled loops or NumPy passes), equal the tables of the same circles tested on every
    bin (bit for bit)."""
    from hybridplan.search.oracle import problem, reach

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    monkeypatch.setattr(reach, "COMPILED", compiled)
    monkeypatch.setattr(reach, "NEAR", (40,))  # one round: the same blockers for both
    sc = list(_reach_worlds())[k]
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(k)
    circ, _ = reach._trees(prob)
    disks = rng.choice(prob.m, 10, replace=False)
    # arcs never lower a reach below 0 and only set bins to 0: compare where they do not
    T = reach.reach_tables(prob, prob.C[disks], prob.R[disks], -np.ones(len(disks), dtype=np.int64))
    n_fin = 0
    for a, d in enumerate(disks):
        _, idx = circ.query(prob.C[d], k=min(40, prob.ncirc))
        ref = _every_bin_reach(prob, prob.C[d], float(prob.R[d]), -1, np.atleast_1d(idx))
        assert np.array_equal(T[a], ref)
        n_fin += int(np.isfinite(ref).sum())
    assert n_fin > 1000  # not vacuous


@pytest.mark.parametrize("k", range(4))
def test_tables_do_not_depend_on_their_batch(k, monkeypatch):
    """A disk's table built alone equals the one built in a batch with other disks."""
    from hybridplan.search.oracle import lazy, problem, reach, tables

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    sc = list(_reach_worlds())[k]
    rng = np.random.default_rng(k)
    prob, S, G = problem.prepare(sc, 1e-10)
    disks = [int(d) for d in rng.choice(prob.m, 12, replace=False)]
    one = lazy._Lazy(prob, S, G)
    for d in disks:
        tables.build_tables(one, [d])
    batch = lazy._Lazy(*problem.prepare(sc, 1e-10))
    tables.build_tables(batch, disks[::-1])
    n_rows = 0
    for d in disks:
        t1, t2 = one.tables[d], batch.tables[d]
        for name in tables._ROWS + ("h",):
            assert np.array_equal(getattr(t1, name), getattr(t2, name)), name
        n_rows += len(t1.theta)
    assert n_rows > 50


@pytest.mark.parametrize("seed", range(8))
def test_lazy_equals_full_with_narrow_reach_rounds(seed, monkeypatch):
    """Reach bounds from few blockers per round (several rounds, the later ones only on the
    intervals that meet an open bin) and batched tables change no answer, on circle worlds with and
    without clearance and on mixed worlds (polygons)."""
    from hybridplan import random_scenario
    from hybridplan.search.oracle import lazy, reach

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    monkeypatch.setattr(reach, "NEAR", (3, 8, 20))
    monkeypatch.setattr(lazy, "TABLE_BATCH", 1 + seed % 3 * 4)
    _same_answer(random_scenario(120 + 20 * seed, seed=seed, clearance=0.3 * (seed % 2)))
    _same_answer(mixed_world(seed))


@pytest.mark.parametrize("complete", [False, True])
@pytest.mark.parametrize("k", range(4))
def test_near_test_of_table_rows_is_exact(k, complete, monkeypatch):
    """Rows proved free at table build (their blockers all among the nearest circles, or all rows
    with ``COMPLETE`` = 1) are free by brute force over every circle, and the rows dropped as blocked
    are blocked. With polygons (world 3) no row is proved free there: the polygons are left to the
    search's test."""
    from hybridplan.search.oracle import lazy, problem, reach, tables

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    monkeypatch.setattr(tables, "NEAR_TEST", 12)  # small: both covered and uncovered rows
    monkeypatch.setattr(tables, "COMPLETE", 1.0 if complete else -1.0)
    sc = list(_reach_worlds())[k]
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(k)
    disks = rng.choice(prob.m, 10, replace=False)
    lz = lazy._Lazy(prob, S, G)
    seen = {}
    real = tables._near_test

    def spy(prob_, rows, *args):
        keep = real(prob_, rows, *args)
        seen["dropped"] = ~keep
        seen["rows"] = rows
        return keep

    monkeypatch.setattr(tables, "_near_test", spy)
    tables.build_tables(lz, disks)
    n_free = 0
    for d in disks:
        t = lz.tables[int(d)]
        free = t.status == 1
        assert not np.any(_brute_blocked(prob, t.A[free], t.B[free]))
        if not prob.polys:
            assert np.all(prob.segments_free(t.A[free], t.B[free]))
        n_free += int(free.sum())
    rows, dropped = seen["rows"], seen["dropped"]
    assert np.all(_brute_blocked(prob, rows["A"][dropped], rows["B"][dropped]))
    status = np.concatenate([lz.tables[int(d)].status for d in disks])
    assert dropped.any()
    if prob.polys:
        assert n_free == 0
    else:
        assert n_free > 0 and (np.all(status == 1) if complete else np.any(status < 0))


# the compiled loops of crowded worlds (hybridplan.search.oracle.compiled) against the NumPy passes


def _both_ways(monkeypatch, fn):
    """``fn()`` with the compiled loops, then with the NumPy passes."""
    from hybridplan.search.oracle import reach

    out = []
    for compiled in (True, False):
        monkeypatch.setattr(reach, "COMPILED", compiled)
        out.append(fn())
    return out


def _search_record(sc):
    res = shortest_path(sc)
    return res.status, res.length, res.pieces, res.n_nodes, res.n_edges


@pytest.mark.parametrize("k", range(5))
def test_compiled_oracle_finds_the_numpy_path(k, monkeypatch):
    """The compiled loops give the same search as the NumPy passes: the same pieces, bit for bit,
    and the same numbers of nodes and edges (so the same tables and tests), also with polygons
    (reach bounds forced on small mixed worlds)."""
    from hybridplan.search.oracle import reach

    sc = list(_reach_worlds())[k]
    if k >= 3:
        monkeypatch.setattr(reach, "MIN_DISKS", 0)
    fast, ref = _both_ways(monkeypatch, lambda: _search_record(sc))
    assert fast == ref
    assert ref[0] == "solved" and len(ref[2]) > 3  # a real detour, not a straight line


@pytest.mark.parametrize("k", range(5))
def test_compiled_tables_are_the_numpy_tables(k, monkeypatch):
    """A batch's tables built by the compiled passes (the row filters, the reach rounds, the nearest
    circles, the assembly) are the NumPy passes' column by column, bit for bit: batches of one disk
    and of many, circles with and without clearance and polygons (reach bounds forced)."""
    from hybridplan.search.oracle import lazy, problem, reach, tables

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    sc = list(_reach_worlds())[k]
    rng = np.random.default_rng(k)
    prob0, _, _ = problem.prepare(sc, 1e-10)
    batches = [rng.choice(prob0.m, size, replace=False) for size in (1, 24, 7)]

    def build():
        prob, S, G = problem.prepare(sc, 1e-10)
        lz = lazy._Lazy(prob, S, G)
        out = []
        for disks in batches:
            cols = tables.build_tables(lz, [int(d) for d in disks if int(d) not in lz.tables])
            out.append(cols)
            out.append({name: [getattr(lz.tables[int(d)], name) for d in disks] for name in tables._ROWS})
        return out

    fast, ref = _both_ways(monkeypatch, build)
    n_rows = 0
    for got, want in zip(fast, ref):
        assert got.keys() == want.keys()
        for name in want:
            x, y = got[name], want[name]
            if isinstance(y, list) and y and isinstance(y[0], np.ndarray):
                assert all(u.dtype == v.dtype and u.tobytes() == v.tobytes() for u, v in zip(x, y)), name
            elif isinstance(y, np.ndarray):
                assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
                n_rows += len(y) if name == "theta" else 0
            else:
                assert x == y, name
    assert n_rows > 100


@pytest.mark.parametrize("k", range(3))
def test_compiled_segment_test_is_the_numpy_test(k, monkeypatch):
    """The compiled segment test (every sub-segment, the end ones only, the inner ones only)
    answers like the NumPy one on random segments of every length, blocked and free; so does the
    compiled point test."""
    from hybridplan.search.oracle import problem

    sc = list(_reach_worlds())[k]
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(k)
    x0, y0, x1, y1 = prob.bounds
    n = 4000
    A = rng.uniform([x0, y0], [x1, y1], size=(n, 2))
    ang = rng.uniform(0, 2 * np.pi, n)
    length = rng.uniform(0, 0.5 * (x1 - x0), n)
    B = np.clip(A + length[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1), [x0, y0], [x1, y1])
    for kw in ({}, {"ends_only": True}, {"ends_done": True}):
        fast, ref = _both_ways(monkeypatch, lambda: prob.segments_free_batch(A, B, **kw))
        assert np.array_equal(fast, ref), kw
        assert 0.05 < ref.mean() < 0.95  # both answers occur
        if not kw:  # the whole test agrees with brute force over every circle (no polygons here)
            assert np.array_equal(~fast, _brute_blocked(prob, A, B))
    # the point test too (points inside, outside and beyond the bounds)
    P = rng.uniform([x0 - 1, y0 - 1], [x1 + 1, y1 + 1], size=(n, 2))
    fast, ref = _both_ways(monkeypatch, lambda: prob.points_blocked(P))
    assert np.array_equal(fast, ref) and 0.05 < ref.mean() < 0.95


@pytest.mark.parametrize("share", [0.0, 1.0])
@pytest.mark.parametrize("k", range(3))
def test_compiled_candidate_disks_are_the_numpy_ones(k, share, monkeypatch):
    """The compiled candidate disks of a batch of tables are the NumPy passes' pairs, whether they
    look at every disk (``NEAR_SHARE = 0``) or, for every table without an open bin, only at those
    the k-d tree finds within its largest reach (``NEAR_SHARE = 1``)."""
    from hybridplan.search.oracle import problem, reach

    monkeypatch.setattr(reach, "NEAR_SHARE", share)
    sc = list(_reach_worlds())[k]
    prob, S, G = problem.prepare(sc, 1e-10)
    disks = np.random.default_rng(k).choice(prob.m, 24, replace=False)
    C, R = prob.C[disks], prob.R[disks]
    T = reach.reach_tables(prob, C, R, disks)
    fast, ref = _both_ways(monkeypatch, lambda: reach.candidate_pairs(prob, T, C, R, disks))
    assert np.array_equal(fast[0], ref[0]) and np.array_equal(fast[1], ref[1])
    assert 0 < len(ref[0]) < 0.5 * len(disks) * prob.m  # most far disks are left out


def test_the_tree_lookup_of_candidates_keeps_the_search(monkeypatch):
    """In a world of 4000 small circles most tables look their candidate disks up in the k-d tree;
    the search is the same as when every table looks at every disk (same path, nodes and edges)."""
    from hybridplan import random_scenario
    from hybridplan.search.oracle import clear_caches, problem, reach

    looked_up = []
    real = reach._near_candidates

    def counting(*args):
        out = real(*args)
        looked_up.append(((out[1] >= 0).sum(), len(out[1])))
        return out

    monkeypatch.setattr(reach, "_near_candidates", counting)
    sc = random_scenario(4000, seed=3, radius_range=(0.25, 1.0))
    clear_caches()
    ref = _search_record(sc)
    tree, tables = np.sum(looked_up, axis=0)
    assert tree > 0.5 * tables
    clear_caches()
    monkeypatch.setattr(reach, "NEAR_SHARE", 0.0)
    assert _search_record(sc) == ref
    clear_caches()
    assert ref[0] == "solved" and len(ref[2]) > 10
    # and a batch of tables of disks in the middle: the tree's candidates give the NumPy pairs
    monkeypatch.setattr(reach, "NEAR_SHARE", 0.1)
    prob, S, G = problem.prepare(sc, 1e-10)
    disks = np.argsort(np.hypot(*(prob.C - 50.0).T))[:24]
    C, R = prob.C[disks], prob.R[disks]
    T = reach.reach_tables(prob, C, R, disks)
    first, count, _ = reach._near_candidates(prob, T, C, R, np.arange(prob.m), reach.margin(prob))
    assert (count >= 0).sum() >= 12 and count.max() < prob.m // 8
    fast, ref = _both_ways(monkeypatch, lambda: reach.candidate_pairs(prob, T, C, R, disks))
    assert np.array_equal(fast[0], ref[0]) and np.array_equal(fast[1], ref[1]) and len(ref[0]) > 24
    # and among a subset of the disks (every third, shuffled)
    some = np.random.default_rng(1).permutation(np.arange(0, prob.m, 3))
    fast, ref = _both_ways(monkeypatch, lambda: reach.candidate_pairs(prob, T, C, R, disks, some))
    assert np.array_equal(fast[0], ref[0]) and np.array_equal(fast[1], ref[1]) and len(ref[0]) > 8
