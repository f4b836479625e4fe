"""Planning on occupancy grids: grid constraints in the NLP, the grid search warm start, reference lengths.

The geometry checks here are independent of the library: the occupied squares are taken from the
grid's boolean array and distances to them are computed with the plain formulas below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.datasets.example_maps import example_map_names, load_example
from hybridplan.geometry.occupancy import OccupancyGrid, rasterize
from hybridplan.io.maps import MOVINGAI_REFERENCE_KIND
from hybridplan.io.movingai import load_movingai_scen
from hybridplan.search.lattice import grid_search
from hybridplan.search.oracle import shortest_path
from hybridplan.scenario import Scenario
from hybridplan.search.refine import solver_cache_info
from hybridplan.world import Circle, World


# --------------------------------------------------------------------------------------------
# independent geometry: exact distance from segments to axis-aligned squares


def _pt_seg(p, a, b):
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _orient(a, b, c):
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])


def _seg_seg(a, b, c, d):
    """Distance between segments [a, b] and [c, d] (broadcast; 0 where they cross)."""
    dist = np.minimum(np.minimum(_pt_seg(a, c, d), _pt_seg(b, c, d)), np.minimum(_pt_seg(c, a, b), _pt_seg(d, a, b)))
    cross = (_orient(a, b, c) * _orient(a, b, d) < 0) & (_orient(c, d, a) * _orient(c, d, b) < 0)
    return np.where(cross, 0.0, dist)


def _pt_box(p, c, h):
    q = np.maximum(np.abs(p - c) - h, 0.0)
    return np.hypot(q[..., 0], q[..., 1])


def seg_square_distance(a, b, c, h):
    """Exact distance between segments ``a, b`` ``(k, 2)`` and squares of centre ``c`` ``(k, 2)``,
    half-side ``h``: the endpoints to the square and the square's four edges to the segment (a
    segment meeting the square either has an endpoint in it or crosses an edge)."""
    d = np.minimum(_pt_box(a, c, h), _pt_box(b, c, h))
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    for k in range(4):
        e0, e1 = c + corners[k], c + corners[(k + 1) % 4]
        d = np.minimum(d, _seg_seg(a, b, e0, e1))
    return d


def brute_clearance(path, grid: OccupancyGrid, reach: float) -> float:
    """Least distance from the polyline to the occupied squares within ``reach`` of it (KD-tree of
    occupied cell centres; exact segment-to-square distances)."""
    from scipy.spatial import cKDTree

    rows, cols = np.nonzero(grid.occupied)
    r = grid.resolution
    centres = np.stack([grid.origin[0] + (cols + 0.5) * r, grid.origin[1] + (rows + 0.5) * r], axis=1)
    tree = cKDTree(centres)
    a, b = path[:-1], path[1:]
    mid = 0.5 * (a + b)
    half = 0.5 * np.linalg.norm(b - a, axis=1)
    lists = tree.query_ball_point(mid, half + reach + r)
    owner = np.repeat(np.arange(len(a)), [len(x) for x in lists])
    cells = np.concatenate([np.asarray(x, dtype=int) for x in lists]) if len(owner) else np.zeros(0, int)
    if not len(cells):
        return math.inf
    return float(seg_square_distance(a[owner], b[owner], centres[cells], 0.5 * r).min())


# --------------------------------------------------------------------------------------------
# example maps


@pytest.mark.skipif(not example_map_names(), reason="example maps not generated")
# office and warehouse take seconds each (IPOPT on a large map); field keeps the quick loop's check
@pytest.mark.parametrize("name", [pytest.param("office", marks=pytest.mark.slow),
                                  pytest.param("warehouse", marks=pytest.mark.slow), "field"])
def test_hybrid_certifies_example_maps_and_brute_force_agrees(name):
    scen = load_example(name)
    res = hp.plan(scen, "hybrid", seed=0, time_limit=30)
    assert res.feasible and res.status == hp.Status.SOLVED, res.message
    path = np.asarray(res.path)
    assert np.allclose(path[0], scen.start) and np.allclose(path[-1], scen.goal)
    g = scen.world.grids[0]
    d = brute_clearance(path, g, reach=scen.clearance + 0.5)
    assert d >= scen.clearance - 1e-9
    # shorter than the lattice path it was refined from, longer than the straight line
    gs = grid_search(scen)
    assert gs.solved
    assert np.linalg.norm(np.subtract(scen.goal, scen.start)) <= res.length <= gs.length + 1e-9
    # the exact optimum is known (the oracle on the grid) and the plan is within 0.1 % of it
    opt = res.metrics["optimal_length"]
    assert opt is not None and opt <= res.length + 1e-9
    assert 0.0 <= res.metrics["gap_pct"] < 0.1


# --------------------------------------------------------------------------------------------
# rasterised circles track the circle oracle


def test_rasterised_circles_give_oracle_like_lengths():
    circles = (Circle((3.0, 3.2), 1.0), Circle((6.0, 2.0), 0.8), Circle((5.5, 5.0), 1.1))
    bounds = (0.0, 0.0, 9.0, 7.0)
    cworld = World(bounds, circles)
    r = 0.05
    # conservative: every cell meeting a circle is occupied; the cells lie within r sqrt2 of them
    g = rasterize(cworld.clearance, bounds, r)
    clr = 0.1
    start, goal = (0.6, 0.8), (8.4, 6.3)
    gscen = Scenario("raster", World(bounds, (g,)), start, goal, clearance=clr)
    res = hp.plan(gscen, "hybrid", seed=1, time_limit=30)
    assert res.feasible, res.message
    lower = shortest_path(Scenario("c", cworld, start, goal, clearance=clr)).length
    # the grid lies within r sqrt2 of the circles; the NLP adds the field's error (1 r) and a
    # sagitta margin: compare with circles grown by 3 r, plus 1 %
    grown = World(bounds, tuple(Circle(c.center, c.radius + 3 * r) for c in circles))
    upper = shortest_path(Scenario("g", grown, start, goal, clearance=clr)).length
    assert lower - 1e-6 <= res.length <= 1.01 * upper, (lower, res.length, upper)


# --------------------------------------------------------------------------------------------
# grid search: doors, walls, honesty


def _room(door: float | None, r: float = 0.05):
    """A 10 x 6 m room split by a wall at x = 5 (0.2 m thick) with a door of width ``door``
    centred at y = 3 (``None``: closed)."""
    nx, ny = int(10 / r), int(6 / r)
    occ = np.zeros((ny, nx), dtype=bool)
    xs = (np.arange(nx) + 0.5) * r
    ys = (np.arange(ny) + 0.5) * r
    wall = (xs > 4.9) & (xs < 5.1)
    col = np.ones(ny, dtype=bool)
    if door is not None:
        col &= ~(np.abs(ys - 3.0) < door / 2)
    occ[np.ix_(col, wall)] = True
    return OccupancyGrid.from_array(occ, r)


def test_grid_search_finds_the_door_and_reports_a_closed_wall():
    clr = 0.25
    scen = Scenario("door", World((0, 0, 10, 6), (_room(1.0),)), (1.0, 1.0), (9.0, 1.0), clearance=clr)
    gs = grid_search(scen)
    assert gs.solved and gs.seconds < 1.0
    path = gs.path
    # it crosses the wall through the door, keeping the clearance (independent check)
    k = np.flatnonzero((path[:-1, 0] < 5.0) & (path[1:, 0] >= 5.0))[0]
    t = (5.0 - path[k, 0]) / (path[k + 1, 0] - path[k, 0])
    y = path[k, 1] + t * (path[k + 1, 1] - path[k, 1])
    assert abs(y - 3.0) < 0.5 - clr + 1e-9
    assert brute_clearance(path, scen.world.grids[0], clr + 0.5) >= clr - 1e-9
    res = hp.plan(scen, "hybrid", seed=0, time_limit=30)
    assert res.feasible, res.message
    assert brute_clearance(np.asarray(res.path), scen.world.grids[0], clr + 0.5) >= clr - 1e-9
    gr = hp.plan(scen, "graph+refine")
    assert gr.feasible, gr.message

    closed = scen.replace(world=World((0, 0, 10, 6), (_room(None),)))
    gs = grid_search(closed)
    assert gs.status == "unreachable" and gs.proved and gs.path is None
    res = hp.plan(closed, "hybrid", seed=0, time_limit=30)
    assert res.status == hp.Status.INFEASIBLE and not res.feasible
    assert hp.plan(closed, "graph+refine").status == hp.Status.INFEASIBLE


def test_a_door_narrower_than_the_search_margins_is_not_called_infeasible():
    # 0.6 m door, clearance 0.25: passable (0.05 m to spare each side) but not on the lattice with
    # its margins; the answer must not claim infeasibility
    scen = Scenario("slit", World((0, 0, 10, 6), (_room(0.6),)), (1.0, 1.0), (9.0, 1.0), clearance=0.25)
    gs = grid_search(scen)
    assert gs.status == "not_found" and not gs.proved
    assert "search grid" in gs.message
    res = hp.plan(scen, "hybrid", seed=0, time_limit=20)
    assert res.status != hp.Status.INFEASIBLE
    if res.feasible:  # a certified path is fine too, if it really keeps the clearance
        assert brute_clearance(np.asarray(res.path), scen.world.grids[0], 0.75) >= 0.25 - 1e-9
    # the exact oracle sees the door, so the graph method routes through it (and never claims
    # a path it has not certified)
    gr = hp.plan(scen, "graph+refine")
    assert gr.status in (hp.Status.SOLVED, hp.Status.APPROXIMATE)
    assert gr.feasible == (gr.status == hp.Status.SOLVED)
    if gr.feasible:
        assert brute_clearance(np.asarray(gr.path), scen.world.grids[0], 0.75) >= 0.25 - 1e-9


def test_mixed_world_grid_and_circles():
    g = _room(1.2)
    world = World((0, 0, 10, 6), (g, Circle((3.0, 3.0), 0.6), Circle((7.0, 3.0), 0.6)))
    scen = Scenario("mixed", world, (1.0, 3.0), (9.0, 3.0), clearance=0.2)
    res = hp.plan(scen, "hybrid", seed=0, time_limit=30)
    assert res.feasible, res.message
    path = np.asarray(res.path)
    assert brute_clearance(path, g, 0.7) >= 0.2 - 1e-9
    for c in world.circles:
        assert _pt_seg(c[:2], path[:-1], path[1:]).min() - c[2] >= 0.2 - 1e-9


# --------------------------------------------------------------------------------------------
# NLP cache


@pytest.mark.slow  # two IPOPT plans on the office map
@pytest.mark.skipif(not example_map_names(), reason="example maps not generated")
def test_second_plan_on_the_same_map_reuses_the_solver():
    scen = load_example("office")
    first = hp.plan(scen, "graph+refine")
    assert first.feasible
    before = solver_cache_info()["builds"]
    other = scen.replace(start=(4.0, 6.0), goal=(30.0, 21.0))
    second = hp.plan(other, "graph+refine")
    assert second.feasible, second.message
    assert solver_cache_info()["builds"] == before
    assert second.metrics["nlp_builds"] == 0


# --------------------------------------------------------------------------------------------
# MovingAI reference lengths


def test_movingai_reference_length_round_trip(tmp_path):
    w, h = 40, 30
    rows = [["."] * w for _ in range(h)]
    for y in range(5, 25):          # a block in the middle
        for x in range(15, 25):
            rows[y][x] = "@"
    (tmp_path / "blk.map").write_text("type octile\nheight %d\nwidth %d\nmap\n" % (h, w)
                                      + "\n".join("".join(r) for r in rows) + "\n")
    (tmp_path / "blk.map.scen").write_text("version 1\n0\tblk.map\t40\t30\t2\t15\t37\t15\t39.5\n")
    (q,) = load_movingai_scen(tmp_path / "blk.map.scen")
    scen = q.scenario
    assert scen.reference_length == pytest.approx(39.5)
    assert scen.reference_kind == MOVINGAI_REFERENCE_KIND
    d = scen.to_dict()
    assert d["reference_length"] == pytest.approx(39.5) and d["reference_kind"] == scen.reference_kind
    res = hp.plan(scen, "hybrid", seed=0, time_limit=30)
    assert res.feasible, res.message
    m = res.metrics
    # the exact optimum at clearance 0 goes round the block's lower corners (15, 5) and (25, 5),
    # touching its lower side
    exact = 2 * math.hypot(12.5, 9.5) + 10.0
    assert m["optimal_length"] == pytest.approx(exact, rel=1e-12)
    assert res.length >= exact - 1e-9 and m["gap_pct"] == pytest.approx(100 * (res.length / exact - 1))
    assert m["reference_length"] == pytest.approx(39.5)
    assert m["reference_kind"] == MOVINGAI_REFERENCE_KIND
    assert m["reference_gap_pct"] == pytest.approx(100 * (res.length / 39.5 - 1))
    with pytest.raises(hp.ScenarioError if hasattr(hp, "ScenarioError") else ValueError):
        scen.replace(reference_length=-1.0)


def test_grid_search_is_cached_per_map_and_query():
    # a later plan on the same map reuses the lattice and the route; the caller's copy is its own
    scen = load_example("office")
    a = grid_search(scen)
    b = grid_search(scen)
    assert a.status == b.status == "solved"
    np.testing.assert_array_equal(a.path, b.path)
    assert a.length == b.length
    b.path[:] = 0.0
    np.testing.assert_array_equal(grid_search(scen).path, a.path)
    # another query on the same map: the lattice is shared, the route is new and still free
    other = scen.replace(goal=tuple(np.asarray(scen.start, dtype=float) + 0.5 * (np.asarray(scen.goal) - scen.start)))
    c = grid_search(other)
    if c.solved:
        d = scen.world.segment_clearance(c.path[:-1], c.path[1:])
        assert np.all(d >= scen.clearance - 1e-9)
