"""The exact oracle on occupancy grids (:mod:`hybridplan.search.oracle.grid_cover`).

Checked against independent computations: with a clearance, the polygon oracle on the same cells
given one by one as square polygons (every vertex a node, no rectangles, no corner filter); at
clearance zero, where contact is legal and a path may pass along a wall or through a pinch but not
along the seam between two occupied cells, a brute-force visibility graph over every grid corner
whose segments are judged by the grid's own exact union distance (``OccupancyGrid.segment_distance``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import hybridplan as hp
from hybridplan.geometry.occupancy import OccupancyGrid
from hybridplan.scenario import Scenario
from hybridplan.search import oracle
from hybridplan.search.lattice import grid_search
from hybridplan.search.oracle import GRID_WORK_LIMIT, problem, shortest_path
from hybridplan.world import Polygon, World


def _grid(rng, ny, nx, density, res, origin):
    occ = rng.random((ny, nx)) < density
    return OccupancyGrid.from_array(occ, res, origin)


def _free_point(rng, grid, bounds, c):
    x0, y0, x1, y1 = bounds
    for _ in range(1000):
        p = rng.uniform((x0, y0), (x1, y1))
        if grid.signed_distance(p[None])[0] > c + 1e-6:
            return tuple(float(v) for v in p)
    raise AssertionError("no free point")


def _cells_as_squares(grid):
    r = grid.resolution
    x0, y0 = grid.origin
    out = []
    for i, j in np.argwhere(grid.occupied):
        a, b = x0 + j * r, y0 + i * r
        out.append(Polygon(((a, b), (a + r, b), (a + r, b + r), (a, b + r))))
    return tuple(out)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("c", [0.05, 0.23])
def test_grid_oracle_is_the_oracle_of_its_cells_as_square_polygons(seed, c):
    rng = np.random.default_rng(seed)
    res, origin = 0.2, (-0.3, 0.1)
    g = _grid(rng, 12, 15, 0.3, res, origin)
    bounds = (-0.3, 0.1, -0.3 + 15 * res, 0.1 + 12 * res)
    S, G = _free_point(rng, g, bounds, c), _free_point(rng, g, bounds, c)
    on_grid = shortest_path(Scenario("g", World(bounds, (g,)), S, G, clearance=c))
    as_squares = shortest_path(Scenario("p", World(bounds, _cells_as_squares(g)), S, G, clearance=c))
    assert on_grid.status == as_squares.status
    if as_squares.solved:
        assert on_grid.length == pytest.approx(as_squares.length, rel=1e-9, abs=1e-12)
        # and the dense path keeps the clearance from the union, by the grid's own exact distance
        assert g.segment_distance(on_grid.path[:-1], on_grid.path[1:]).min() >= c - 1e-9


def _brute_force_zero_clearance(grid, bounds, S, G):
    """Shortest path at clearance 0 on the visibility graph of every grid corner in the bounds."""
    r = grid.resolution
    x0, y0 = grid.origin
    ny, nx = grid.occupied.shape
    jj, ii = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1))
    corners = np.stack([x0 + jj.ravel() * r, y0 + ii.ravel() * r], axis=1)
    bx0, by0, bx1, by1 = bounds
    inside = ((corners[:, 0] >= bx0) & (corners[:, 0] <= bx1) & (corners[:, 1] >= by0) & (corners[:, 1] <= by1))
    pts = np.vstack([np.asarray(S)[None], np.asarray(G)[None], corners[inside]])
    pts = pts[grid.signed_distance(pts) >= 0.0]         # corners inside the union are never touched
    n = len(pts)
    I, J = np.triu_indices(n, 1)
    ok = grid.segment_distance(pts[I], pts[J]) >= 0.0   # contact allowed, entering the union not
    w = np.linalg.norm(pts[I] - pts[J], axis=1)
    graph = csr_matrix((w[ok], (I[ok], J[ok])), shape=(n, n))
    return float(dijkstra(graph, directed=False, indices=0)[1])


@pytest.mark.parametrize("seed", range(12))
def test_grid_oracle_at_clearance_zero_is_the_brute_force_visibility_graph(seed):
    rng = np.random.default_rng(100 + seed)
    res, bounds = 0.5, (0.0, 0.0, 5.0, 4.0)
    if seed % 2:
        # scattered cells, start and goal anywhere free
        g = _grid(rng, 8, 10, 0.35, res, (0.0, 0.0))
        S, G = _free_point(rng, g, bounds, 0.0), _free_point(rng, g, bounds, 0.0)
    else:
        # overlapping blocks of cells (walls that touch, plateaus, seams), start and goal on grid
        # corners on one grid line: the segment between them may run along a wall or a seam
        occ = np.zeros((8, 10), dtype=bool)
        for _ in range(5):
            i, j = rng.integers(0, 7), rng.integers(0, 9)
            occ[i:i + rng.integers(1, 4), j:j + rng.integers(1, 5)] = True
        g = OccupancyGrid.from_array(occ, res, (0.0, 0.0))
        pts = np.argwhere(np.ones((9, 11)))[:, ::-1] * res
        pts = pts[g.signed_distance(pts) >= 0.0]
        S = pts[rng.integers(len(pts))]
        axis = (seed // 2) % 2
        line = pts[(pts[:, axis] == S[axis]) & (pts[:, 1 - axis] != S[1 - axis])]
        G = line[rng.integers(len(line))] if len(line) else pts[0]
        S, G = tuple(S.tolist()), tuple(G.tolist())
    got = shortest_path(Scenario("g", World(bounds, (g,)), S, G, clearance=0.0))
    want = _brute_force_zero_clearance(g, bounds, S, G)
    if math.isinf(want):
        assert got.status == "unreachable"
    else:
        assert got.solved and got.length == pytest.approx(want, rel=1e-9)


def test_a_path_along_a_seam_between_occupied_cells_is_blocked():
    # row 1: columns 0..5 occupied; row 2: columns 1..4. Start and goal on the line y = 2 (the top of
    # row 1), which is a wall's top at columns 0 and 5 but the seam between rows 1 and 2 in between
    occ = np.zeros((5, 8), dtype=bool)
    occ[1, 0:6] = True
    occ[2, 1:5] = True
    g = OccupancyGrid.from_array(occ, 1.0, (0.0, 0.0))
    sc = Scenario("seam", World((0.0, 0.0, 8.0, 5.0), (g,)), (0.0, 2.0), (6.0, 2.0), clearance=0.0)
    res = shortest_path(sc)
    # over the plateau: up to (1, 3), along its top to (5, 3), down to the goal
    assert res.solved
    assert res.length == pytest.approx(2 * math.sqrt(2.0) + 4.0, rel=1e-12)
    assert res.length == pytest.approx(_brute_force_zero_clearance(g, sc.world.bounds, sc.start, sc.goal), rel=1e-12)
    # points on the seam and at an inner corner are inside the union; on the wall's top, at a
    # reflex corner and on the outer sides they are not
    prob = problem._Problem(sc.world, sc.clearance, 1e-10)
    np.testing.assert_array_equal(prob.points_blocked(np.array([[3.5, 2.0], [2.0, 2.0], [0.5, 2.0], [1.0, 2.0],
                                                                [5.5, 2.0], [3.0, 3.0], [3.0, 1.0]])),
                                  [True, True, False, False, False, False, False])


def test_a_pinch_between_diagonal_cells_is_passable_only_at_clearance_zero():
    # cells (0, 0) and (1, 1) of a 2 x 2 world touch at (1, 1): the two free cells meet only there
    g = OccupancyGrid.from_array(np.array([[True, False], [False, True]]), 1.0, (0.0, 0.0))
    world = World((0.0, 0.0, 2.0, 2.0), (g,))
    res = shortest_path(Scenario("pinch", world, (0.5, 1.5), (1.5, 0.5), clearance=0.0))
    assert res.solved and res.length == pytest.approx(math.sqrt(2.0), rel=1e-12)
    # bending at the pinch
    res = shortest_path(Scenario("pinch", world, (0.2, 1.5), (1.5, 0.8), clearance=0.0))
    assert res.solved and res.length == pytest.approx(math.hypot(0.8, 0.5) + math.hypot(0.5, 0.2), rel=1e-12)
    assert shortest_path(Scenario("pinch", world, (0.5, 1.5), (1.5, 0.5), clearance=0.01)).status == "unreachable"


def test_grid_nodes_are_the_convex_corners_of_the_union_and_the_pinches():
    rng = np.random.default_rng(7)
    g = _grid(rng, 20, 25, 0.4, 0.1, (0.0, 0.0))
    occ = np.pad(g.occupied, 1)
    want = {True: set(), False: set()}   # by clearance zero
    for i in range(g.occupied.shape[0] + 1):
        for j in range(g.occupied.shape[1] + 1):
            sw, se, nw, ne = occ[i, j], occ[i, j + 1], occ[i + 1, j], occ[i + 1, j + 1]
            k = int(sw) + int(se) + int(nw) + int(ne)
            if k == 1:
                want[True].add((i, j))
                want[False].add((i, j))
            elif k == 2 and sw == ne:
                want[True].add((i, j))
    for c in (0.0, 0.05):
        b = (0.0, 0.0, 2.5, 2.0)
        sc = Scenario("n", World(b, (g,)), _free_point(rng, g, b, c), _free_point(rng, g, b, c), clearance=c)
        prob = problem._Problem(sc.world, sc.clearance, 1e-10)
        got = [tuple(v) for v in np.rint(prob.C[:, ::-1] / 0.1).astype(int).tolist()]
        assert len(got) == len(set(got))            # each corner once
        assert set(got) == want[c == 0.0]


def test_the_oracle_stops_at_its_work_limit_and_the_planner_falls_back(monkeypatch):
    rng = np.random.default_rng(3)
    occ = rng.random((60, 60)) < 0.03                 # speckles: four corners each
    occ[:3, :3] = occ[-3:, -3:] = False
    g = OccupancyGrid.from_array(occ, 0.1, (0.0, 0.0))
    sc = Scenario("speckles", World((0.0, 0.0, 6.0, 6.0), (g,)), (0.1, 0.1), (5.9, 5.9), clearance=0.02)
    full = shortest_path(sc)
    assert full.solved
    m = problem.prepare(sc, 1e-10)[0].m
    assert 2 * m > 200 and shortest_path(sc, work_limit=200).status == "work_limit"     # at once
    stopped = shortest_path(sc, work_limit=2 * m)                                        # in the search
    assert stopped.status == "work_limit" and "rows" in stopped.message
    assert shortest_path(sc, work_limit=200, method="full").status == "work_limit"
    # the planners' limit: under it the oracle answers, over it they use the lattice (and no gap)
    assert oracle.supports(sc) and GRID_WORK_LIMIT > 200
    oracle.cached_shortest_path.cache_clear()
    monkeypatch.setattr(oracle, "GRID_WORK_LIMIT", 200)
    try:
        assert not oracle.supports(sc)
        res = hp.plan(sc, seed=0)
        # the lattice finds no route from these corners; the longer search's exact route is refined,
        # and its optimum gives the gap
        assert res.feasible and res.metrics["route"] == "exact"
        assert full.length - 1e-9 <= res.length <= full.length * 1.01
        assert res.metrics["optimal_length"] == full.length and 0.0 <= res.metrics["gap_pct"] <= 1.0
        # a plan that did not need the longer search reports no gap past the limit
        assert oracle.known_shortest_path(sc).solved
        oracle.clear_caches()
        assert oracle.known_shortest_path(sc).status == "work_limit"
        assert hp.optimal_length(sc) is None
    finally:
        oracle.cached_shortest_path.cache_clear()


@pytest.mark.parametrize("seed", range(4))
def test_the_table_bound_screens_give_the_rectangles_answers(seed, monkeypatch):
    """With a clearance, the grids' table bounds decide most points and segment pieces before the
    rectangles are measured: the answers are those of the rectangles alone, for points and
    segments anywhere (also beyond the bounds, where cells left out of the rectangles lie), with
    two grids of other resolutions and origins."""
    from hybridplan.search.oracle.grid_cover import GridCover

    rng = np.random.default_rng(seed)
    grids = (_grid(rng, 40, 50, 0.08, 0.1, (-0.23, 0.11)), _grid(rng, 12, 14, 0.1, 0.37, (0.4, -0.6)))
    bounds = (0.0, 0.0, 4.5, 3.5)
    c = (0.05, 0.1, 0.2, 0.37)[seed]
    cover = GridCover(grids, bounds, c, 1e-9)
    pts = rng.uniform((-0.5, -0.5), (5.0, 4.0), (4000, 2))
    A, B = rng.uniform((-0.3, -0.3), (4.8, 3.8), (2, 1500, 2))
    B[:500] = A[:500] + rng.normal(0.0, 0.3, (500, 2))          # short segments too
    screened_pts = cover.points_blocked(pts)
    screened_seg = np.ones(len(A), dtype=bool)
    cover.mark(A, B, screened_seg)
    # the bounds decided most of them (not vacuous)
    blocked, lo = cover._screen(pts)
    assert blocked.sum() > 200 and (lo >= c - 1e-9).sum() > 200
    # the rectangles alone: a screen that decides nothing
    monkeypatch.setattr(GridCover, "_screen",
                        lambda self, q: (np.zeros(len(q), dtype=bool), np.full(len(q), -np.inf)))
    plain_seg = np.ones(len(A), dtype=bool)
    cover.mark(A, B, plain_seg)
    assert np.array_equal(cover.points_blocked(pts), screened_pts)
    assert np.array_equal(plain_seg, screened_seg)
    assert 0 < plain_seg.sum() < len(A)


def test_past_the_work_limit_a_door_the_lattice_cannot_pass_is_found_by_a_longer_search(monkeypatch):
    """The oracle stops at its work limit and the lattice finds no route (a door of one cell, wider
    than twice the clearance but narrower than the lattice's margins): the planner searches again
    with the larger limit instead of failing, and its plan is certified and near the optimum."""
    rng = np.random.default_rng(7)
    occ = rng.random((40, 60)) < 0.01                 # speckles: many corners
    occ[:, 29:31] = True                              # a wall ...
    occ[23, 29:31] = False                            # ... with a door one cell wide
    occ[:4, :4] = occ[-4:, -4:] = False
    g = OccupancyGrid.from_array(occ, 0.1, (0.0, 0.0))
    sc = Scenario("door", World((0.0, 0.0, 6.0, 4.0), (g,)), (0.2, 0.2), (5.8, 3.8), clearance=0.04)
    best = shortest_path(sc)
    assert best.solved
    oracle.clear_caches()
    monkeypatch.setattr(oracle, "GRID_WORK_LIMIT", 200)
    try:
        assert not oracle.supports(sc)                          # the first search stops ...
        assert not grid_search(sc).solved                       # ... and the lattice finds no route
        again = oracle.patient_shortest_path(sc)                # the longer search: the same optimum
        assert again.solved and again.length == best.length
        res = hp.plan(sc, seed=0)
        assert res.feasible and res.metrics["route"] == "exact"
        assert best.length - 1e-9 <= res.length <= best.length * 1.01
        # the exact method itself: the oracle's path (its clearance grown by a hair)
        exact = hp.plan(sc, "graph")
        assert exact.feasible and math.isclose(exact.metrics["exact_length"], best.length, rel_tol=1e-6)
        # with no route at all the message says why, not "along the headings"
        monkeypatch.setattr(oracle, "GRID_RETRY_LIMIT", 200)
        oracle.clear_caches()
        failed = hp.plan(sc, seed=0)
        assert not failed.feasible and failed.status == hp.Status.FAILED
        assert "work limit" in failed.message and "headings" not in failed.message
        assert hp.plan(sc, "graph").status == hp.Status.FAILED
    finally:
        oracle.clear_caches()


def test_past_the_work_limit_an_uncertified_lattice_curve_gives_way_to_the_longer_search(monkeypatch):
    """Where the lattice route's curve is certified the longer search is never run; where it is not
    (forced here), the planner refines the exact route of the longer search."""
    import dataclasses

    from hybridplan.methods import hybrid

    rng = np.random.default_rng(3)
    occ = rng.random((60, 60)) < 0.03
    occ[5:15, 5:15] = occ[-15:-5, -15:-5] = False
    g = OccupancyGrid.from_array(occ, 0.1, (0.0, 0.0))
    sc = Scenario("speckles", World((0.0, 0.0, 6.0, 6.0), (g,)), (1.0, 1.0), (5.0, 5.0), clearance=0.02)
    best = shortest_path(sc)

    searches = []
    search = oracle.shortest_path

    def counted(scenario, **kw):
        searches.append(kw.get("work_limit"))
        return search(scenario, **kw)

    def patient_calls():
        return searches.count(oracle.GRID_RETRY_LIMIT)

    oracle.clear_caches()
    monkeypatch.setattr(oracle, "shortest_path", counted)
    monkeypatch.setattr(oracle, "GRID_WORK_LIMIT", 200)
    try:
        assert not oracle.supports(sc)
        plain = hp.plan(sc, seed=0)                    # the lattice route's curve is certified
        assert plain.feasible and plain.metrics["route"] == "lattice" and patient_calls() == 0
        refine = hybrid._corridor_candidate

        def lattice_fails(scenario, name, route, *args, **kw):
            res, out = refine(scenario, name, route, *args, **kw)
            if name == "lattice":
                res = dataclasses.replace(res, status=hp.Status.APPROXIMATE, feasible=False)
            return res, out

        monkeypatch.setattr(hybrid, "_corridor_candidate", lattice_fails)
        oracle.clear_caches()
        res = hp.plan(sc, seed=0)
        assert patient_calls() > 0 and res.feasible and res.metrics["route"] == "exact"
        assert best.length - 1e-9 <= res.length <= best.length * 1.01 < plain.length
    finally:
        oracle.clear_caches()


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("c", [0.0, 0.12])
def test_default_plans_on_grids_are_certified_and_near_the_optimum(seed, c):
    rng = np.random.default_rng(50 + seed)
    occ = np.zeros((60, 80), dtype=bool)
    for _ in range(9):                                # rectangles, touching or not
        i, j = rng.integers(0, 55), rng.integers(0, 75)
        occ[i:i + rng.integers(2, 15), j:j + rng.integers(2, 15)] = True
    g = OccupancyGrid.from_array(occ, 0.1, (0.0, 0.0))
    bounds = (0.0, 0.0, 8.0, 6.0)
    S, G = _free_point(rng, g, bounds, c), _free_point(rng, g, bounds, c)
    sc = Scenario("rects", World(bounds, (g,)), S, G, clearance=c)
    opt = shortest_path(sc)
    res = hp.plan(sc, seed=0)
    if not opt.solved:
        assert res.status == hp.Status.INFEASIBLE
        return
    assert res.feasible, res.message
    assert res.metrics["optimal_length"] == pytest.approx(opt.length, rel=1e-12)
    assert opt.length - 1e-9 <= res.length <= opt.length * 1.01


@pytest.mark.parametrize("kind,full", [("grid", False), ("grid", True), ("circles", False), ("circles", True)])
def test_queries_sharing_a_prepared_world_answer_as_alone(kind, full, monkeypatch):
    # later queries on one world and clearance share its prepared problem (blocked runs, bitangent
    # answers and rows); each must answer exactly as it does on a freshly prepared world, also when
    # the shared stores are full
    from hybridplan.search.oracle import lazy, tables

    if full:
        monkeypatch.setattr(tables, "SHARED_ROWS", 300)
        monkeypatch.setattr(lazy, "SHARED_ANSWERS", 50)
    rng = np.random.default_rng(11)
    if kind == "grid":
        occ = np.zeros((50, 70), dtype=bool)
        for _ in range(12):
            i, j = rng.integers(0, 48), rng.integers(0, 68)
            occ[i:i + rng.integers(2, 12), j:j + rng.integers(2, 12)] = True
        g = OccupancyGrid.from_array(occ, 0.1, (0.0, 0.0))
        def free():
            return _free_point(rng, g, (0.0, 0.0, 7.0, 5.0), 0.08)

        base = Scenario("q", World((0.0, 0.0, 7.0, 5.0), (g,)), free(), free(), clearance=0.08)
    else:
        base = hp.random_scenario(300, seed=2)

        def free():
            for _ in range(1000):
                p = rng.uniform(base.world.bounds[:2], base.world.bounds[2:])
                if base.world.clearance(p[None])[0] > base.clearance:
                    return tuple(p.tolist())
    queries = [base.replace(start=free(), goal=free()) for _ in range(6)]
    problem._shared.cache_clear()
    shared = [shortest_path(q) for q in queries]
    for q, r in zip(queries, shared):
        problem._shared.cache_clear()
        alone = shortest_path(q)
        assert (r.status, r.length, r.n_nodes, r.n_edges, r.pieces) == (
            alone.status, alone.length, alone.n_nodes, alone.n_edges, alone.pieces)


def test_queries_on_one_world_in_threads_answer_as_alone():
    # threads querying one world share its prepared problem (and take turns on its lock: races
    # without it are rare, so this checks the answers, not that the lock is needed)
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(5)
    occ = rng.random((40, 60)) < 0.08
    g = OccupancyGrid.from_array(occ, 0.1, (0.0, 0.0))
    b = (0.0, 0.0, 6.0, 4.0)
    queries = [Scenario("t", World(b, (g,)), _free_point(rng, g, b, 0.05), _free_point(rng, g, b, 0.05),
                        clearance=0.05) for _ in range(8)]
    problem._shared.cache_clear()
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(shortest_path, queries))
    for q, r in zip(queries, threaded):
        problem._shared.cache_clear()
        alone = shortest_path(q)
        assert (r.status, r.length, r.n_nodes, r.n_edges) == (alone.status, alone.length, alone.n_nodes, alone.n_edges)
