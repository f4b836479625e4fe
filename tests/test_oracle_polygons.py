"""The oracle's batched polygon pass (`hybridplan.search.oracle.polygon_pass`) against the
per-polygon test it replaces (`_Problem._polygon_blocks`): the same blocked / free answer for every
segment, on random convex and non-convex polygons in both orientations, with the segments that
make the test hard (touching and grazing vertices, running along edges, ending on edges, of zero
length) and with clearance zero, below the tolerance and positive."""

from __future__ import annotations

import numpy as np
import pytest

from hybridplan.scenario import Scenario
from hybridplan.search.oracle.problem import _Problem
from hybridplan.world import Polygon, World, point_segment_distance


def _convex(rng, centre, size):
    ang = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 9)))
    r = size * rng.uniform(0.6, 1.0)
    return centre + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _star(rng, centre, size):
    k = int(rng.integers(5, 13))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    ang = np.unique(ang)
    r = size * rng.uniform(0.25, 1.0, len(ang))
    return centre + r[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _grid_shape(rng, centre, size):
    """A rectangle or an L on a grid of quarters: exact collinear edges and shared coordinates."""
    x0, y0 = np.round(centre * 4) / 4
    w, h = (rng.integers(1, 5, 2) / 4) * max(size, 0.5)
    if rng.random() < 0.5:
        return np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]])
    return np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h / 2], [x0 + w / 2, y0 + h / 2],
                     [x0 + w / 2, y0 + h], [x0, y0 + h]])


def random_polygons(rng, n, span):
    polys = []
    makers = (_convex, _star, _grid_shape)
    while len(polys) < n:
        centre = rng.uniform(0.15 * span, 0.85 * span, 2)
        v = makers[len(polys) % 3](rng, centre, span * rng.uniform(0.05, 0.2))
        if rng.random() < 0.5:
            v = v[::-1]  # clockwise: the oracle reverses it, its contains / distances do not
        poly = Polygon(tuple(map(tuple, v)))
        if poly.is_simple() and poly.area > 0:
            polys.append(poly)
    return polys


def hard_segments(rng, polys, span, c, n_random=300):
    """Random segments plus the degenerate ones: vertex to vertex, along (extended / partial) edges,
    through a vertex, passing a vertex at the clearance, ending on edges, zero length."""
    A, B = [rng.uniform(0, span, (n_random, 2))], [rng.uniform(0, span, (n_random, 2))]
    allv = np.concatenate([np.asarray(p.vertices) for p in polys])
    for p in polys:
        v = np.asarray(p.vertices)
        w = np.roll(v, -1, axis=0)
        d = w - v
        A += [v, v - 0.5 * d, v + 0.3 * d, v, v + 0.5 * d]
        B += [w, w + 0.7 * d, v + 0.7 * d, np.roll(v, 2, axis=0), allv[rng.integers(0, len(allv), len(v))]]
        u = rng.normal(size=(len(v), 2))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        s1, s2 = rng.uniform(0.01, 0.5, (2, len(v), 1)) * span
        A.append(v - s1 * u)  # through the vertex
        B.append(v + s2 * u)
        nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
        for off in (c, c * (1 + 1e-9), c * (1 - 1e-9), 1e-12 * span, -1e-12 * span):
            A.append(v + off * nrm - s1 * u)  # grazing the vertex at about the clearance
            B.append(v + off * nrm + s2 * u)
        m = v.mean(axis=0)
        A.append(0.8 * v + 0.2 * m)  # inside (convex polygons), touching nothing
        B.append(0.8 * np.roll(v, 2, axis=0) + 0.2 * m)
        A += [v, v + 0.5 * d]  # zero length
        B += [v, v + 0.5 * d]
        t = rng.uniform(0, 1, (len(v), 1))
        A.append(v + t * d)  # from a point on an edge
        B.append(rng.uniform(0, span, (len(v), 2)))
    return np.concatenate(A), np.concatenate(B)


def _problem(polys, span, clearance):
    world = World((0.0, 0.0, span, span), tuple(polys))
    return _Problem(world, clearance, 1e-10)


def _old_pass(prob, A, B, alive):
    """``_Problem._polygon_pass`` before the batched pass: polygon by polygon, box-screened."""
    lo, hi = np.minimum(A, B), np.maximum(A, B)
    for v, box, poly in prob.polys:
        cand = alive & np.all(hi >= box[:2], axis=1) & np.all(lo <= box[2:], axis=1)
        ii = np.nonzero(cand)[0]
        if len(ii):
            alive[ii[prob._polygon_blocks(v, poly, A[ii], B[ii])]] = False


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("rel_clearance", [0.0, 1e-13, 0.01, 0.06])
@pytest.mark.parametrize("span", [10.0, 1000.0])
@pytest.mark.parametrize("screen", [0, 10**9])  # the line screen always / never on
def test_batched_pass_agrees_with_per_polygon_test(seed, rel_clearance, span, screen, monkeypatch):
    from hybridplan.search.oracle import polygon_pass

    monkeypatch.setattr(polygon_pass, "_SCREEN_PAIRS", screen)
    rng = np.random.default_rng(seed)
    polys = random_polygons(rng, 9, span)
    prob = _problem(polys, span, rel_clearance * span)
    assert (prob.cp > 0) == (rel_clearance > 1e-12)
    A, B = hard_segments(rng, polys, span, prob.cp)
    # pair by pair, every segment against every polygon (no box screen)
    n_blocked = 0
    for pi, (v, _, poly) in enumerate(prob.polys):
        old = prob._polygon_blocks(v, poly, A, B)
        new = prob.poly_pass.blocks(A, B, np.full(len(A), pi))
        np.testing.assert_array_equal(new, old)
        n_blocked += int(old.sum())
    assert 0 < n_blocked < len(A) * len(polys)
    # the whole pass, with some segments dead on entry
    alive = rng.random(len(A)) < 0.9
    a_old, a_new = alive.copy(), alive.copy()
    _old_pass(prob, A, B, a_old)
    prob._polygon_pass(A, B, a_new)
    np.testing.assert_array_equal(a_new, a_old)
    assert np.any(a_new) and np.any(alive & ~a_new)


def test_hard_segments_reach_every_branch():
    """The clearance-zero test's branches are all exercised: proper crossings, untouched segments
    whose midpoint decides, and segments touching vertices whose pieces decide (blocked and not)."""
    rng = np.random.default_rng(0)
    span = 10.0
    polys = random_polygons(rng, 9, span)
    prob = _problem(polys, span, 0.0)
    A, B = hard_segments(rng, polys, span, 0.0)
    e = prob.eps
    seen = {"touch_blocked": 0, "touch_free": 0, "mid_blocked": 0}
    for pi, (v, _, poly) in enumerate(prob.polys):
        blocked = prob.poly_pass.blocks(A, B, np.full(len(A), pi))
        ab = B - A
        t = np.stack([np.einsum("ij,ij->i", vv - A, ab) for vv in v]) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        d = np.stack([point_segment_distance(vv, A, B) for vv in v])
        touching = np.any((d <= e) & (t > 0) & (t < 1), axis=0)  # a vertex touched inside the segment
        inside_mid = poly.contains(0.5 * (A + B))
        seen["touch_blocked"] += int(np.sum(touching & blocked))
        seen["touch_free"] += int(np.sum(touching & ~blocked))
        seen["mid_blocked"] += int(np.sum(~touching & blocked & inside_mid))
    assert all(v > 0 for v in seen.values()), seen


def test_no_polygons_is_a_no_op():
    from hybridplan.world import Circle

    world = World((0.0, 0.0, 10.0, 10.0), (Circle((5.0, 5.0), 1.0),))
    prob = _Problem(world, 0.0, 1e-10)
    A = np.array([[0.0, 0.0], [1.0, 1.0]])
    alive = np.ones(2, dtype=bool)
    prob._polygon_pass(A, A[::-1], alive)
    assert alive.all()


@pytest.mark.parametrize("clearance", [0.0, 0.05])
def test_line_screen_on_scattered_rectangles(clearance, monkeypatch):
    """Many small rectangles and long segments (the line screen's case): the same answers as the
    per-polygon test, and most box-screened pairs are separated."""
    from hybridplan.search.oracle import polygon_pass

    monkeypatch.setattr(polygon_pass, "_SCREEN_PAIRS", 0)
    rng = np.random.default_rng(7)
    polys = []
    for _ in range(80):
        x, y = rng.uniform(0.5, 19.0, 2)
        w, h = rng.uniform(0.1, 0.6, 2)
        polys.append(Polygon(((x, y), (x + w, y), (x + w, y + h), (x, y + h))))
    prob = _problem(polys, 20.0, clearance)
    A, B = hard_segments(rng, polys, 20.0, prob.cp, n_random=2000)
    alive = np.ones(len(A), dtype=bool)
    s, k = prob.poly_pass.pairs(A, B, alive)
    sep = prob.poly_pass.separated(A[s], B[s], k, prob.cp + prob.eps)
    assert sep.mean() > 0.5
    a_old, a_new = alive.copy(), alive.copy()
    _old_pass(prob, A, B, a_old)
    prob._polygon_pass(A, B, a_new)
    np.testing.assert_array_equal(a_new, a_old)
    assert 0 < np.count_nonzero(a_new) < len(A)


@pytest.mark.parametrize("seed", range(6))
def test_indexed_box_pairs_are_the_dense_table(seed, monkeypatch):
    """`box_pairs` through its k-d tree gives exactly the pairs, in the order, of the dense table:
    random boxes of mixed sizes, points (zero-size boxes), and boxes that touch exactly."""
    from hybridplan.search.oracle import geometry

    rng = np.random.default_rng(seed)
    n, p = int(rng.integers(1, 2500)), int(rng.integers(1, 1500))
    ql = rng.uniform(0, 100, (n, 2))
    qh = ql + rng.uniform(0, [0.0, 1.0, 30.0][seed % 3], (n, 2))
    bl = rng.uniform(0, 100, (p, 2))
    bh = bl + rng.exponential([0.5, 5.0][seed % 2], (p, 2))
    m = min(n, p) // 2
    bl[:m] = qh[:m]                                   # corners on corners
    bh[m: 2 * m, 0] = ql[m: 2 * m, 0]                 # edges on edges
    dense = np.nonzero((qh[:, None, 0] >= bl[None, :, 0]) & (qh[:, None, 1] >= bl[None, :, 1])
                       & (ql[:, None, 0] <= bh[None, :, 0]) & (ql[:, None, 1] <= bh[None, :, 1]))
    monkeypatch.setattr(geometry, "DENSE_BOX_PAIRS", 0)
    i, k = geometry.box_pairs(ql, qh, bl, bh)
    assert len(dense[0]) > 0
    np.testing.assert_array_equal(i, dense[0])
    np.testing.assert_array_equal(k, dense[1])


@pytest.mark.parametrize("clearance", [0.0, 0.05])
@pytest.mark.parametrize("method", ["lazy", "full"])
def test_oracle_with_indexed_boxes_is_the_dense_oracle(clearance, method, monkeypatch):
    """The oracle's point tests and blocked arcs screen (point, polygon) and (disk, polygon) pairs
    through `box_pairs`: with the k-d tree forced on, the same path piece for piece, and the same
    graph, as with the dense tables (a grid of touching rectangles, a wall with a door, and
    random rectangles)."""
    from hybridplan.search.oracle import geometry, shortest_path

    rng = np.random.default_rng(11)
    polys = [Polygon(((x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)))
             for x in (4.0, 5.0, 6.0) for y in (4.0, 5.0, 6.0)]            # touching squares
    polys += [Polygon(((10.0, 0.0), (10.5, 0.0), (10.5, 9.0), (10.0, 9.0))),
              Polygon(((10.0, 9.8), (10.5, 9.8), (10.5, 20.0), (10.0, 20.0)))]   # a door at y = 9..9.8
    for _ in range(40):
        x, y = rng.uniform(12.0, 19.0), rng.uniform(0.5, 19.0)
        w, h = rng.uniform(0.1, 0.6, 2)
        polys.append(Polygon(((x, y), (x + w, y), (x + w, y + h), (x, y + h))))
    sc = Scenario("boxes", World((0.0, 0.0, 20.0, 20.0), tuple(polys)), (1.0, 1.0), (19.5, 19.5),
                  clearance=clearance)
    dense = shortest_path(sc, method=method)
    monkeypatch.setattr(geometry, "DENSE_BOX_PAIRS", 0)
    tree = shortest_path(sc, method=method)
    assert dense.status == "solved"
    assert tree.pieces == dense.pieces
    assert (tree.n_nodes, tree.n_edges) == (dense.n_nodes, dense.n_edges)
