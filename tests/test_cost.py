"""The seed cost: known figures, batch agreement and an independent computation of the formula."""

import numpy as np
import pytest
from matplotlib.path import Path

from hybridplan.datasets.builtin import load_builtin
from hybridplan.search.cost import DEFAULT_BETA, seed_cost
from hybridplan.world import Circle, Polygon, World


def _line(a, b, n):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return np.asarray(a, float) + t * (np.asarray(b, float) - np.asarray(a, float))


def test_yarpiz_straight_line_figures():
    s = load_builtin("yarpiz")
    p = _line(s.start, s.goal, 100)
    terms = seed_cost(p, s.world, s.clearance)
    assert DEFAULT_BETA == 100.0
    assert float(terms.length) == pytest.approx(7.211103, abs=5e-7)
    assert float(terms.violation) == pytest.approx(0.040604, abs=5e-7)
    assert float(terms.cost) == pytest.approx(36.4910, abs=5e-5)
    assert terms.cost.shape == terms.length.shape == terms.violation.shape == ()
    # cost = L (1 + beta v)
    assert float(terms.cost) == pytest.approx(float(terms.length) * (1 + 100 * float(terms.violation)), rel=1e-14)


def test_yarpiz_straight_line_independent():
    # the seed's own formula for circles: mean over samples and circles of max(0, 1 - d / r)
    s = load_builtin("yarpiz")
    p = _line(s.start, s.goal, 100)
    circles = np.array([[1.5, 4.5, 1.5], [4.0, 3.0, 1.0], [1.2, 1.5, 0.8]])
    d = np.hypot(p[:, None, 0] - circles[:, 0], p[:, None, 1] - circles[:, 1])
    v = np.maximum(0.0, 1.0 - d / circles[:, 2]).mean()
    L = np.hypot(4.0, 6.0)
    terms = seed_cost(p, s.world)
    assert float(terms.violation) == pytest.approx(v, rel=1e-12)
    assert float(terms.length) == pytest.approx(L, rel=1e-12)
    assert float(terms.cost) == pytest.approx(L * (1 + 100 * v), rel=1e-12)


# --------------------------------------------------------------------------------------------
# independent violation formula, polygons with known inradius and clearance > 0

RECT = [(3.0, 3.0), (7.0, 3.0), (7.0, 5.0), (3.0, 5.0)]  # 4 x 2: inradius 1
TRI = [(1.0, 6.0), (1.0, 10.0), (4.0, 6.0)]  # right triangle, legs 4 and 3: inradius 1
CIRCLES = [((8.0, 8.0), 1.2), ((2.0, 2.0), 0.5)]


def _world():
    obs = (Circle(*CIRCLES[0]), Polygon(tuple(RECT)), Circle(*CIRCLES[1]), Polygon(tuple(TRI)))
    return World((0.0, 0.0, 10.0, 10.0), obs)


def _seg_dist(p, a, b):
    ab = np.subtract(b, a)
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
    q = np.asarray(a) + t[:, None] * ab
    return np.linalg.norm(p - q, axis=1)


def _poly_sd(p, verts):
    v = np.asarray(verts, float)
    d = np.min([_seg_dist(p, v[i], v[(i + 1) % len(v)]) for i in range(len(v))], axis=0)
    return np.where(Path(v).contains_points(p), -d, d)


def _reference(samples, clearance, beta, size=np.hypot(10, 10), bounds=(0, 0, 10, 10)):
    """cost, length, violation of one path (n, 2), straight from the cost.py docstring."""
    pen = []
    for (c, r) in CIRCLES[:1]:
        sd = np.hypot(samples[:, 0] - c[0], samples[:, 1] - c[1]) - r
        pen.append(np.maximum(0, (clearance - sd) / (r + clearance)))
    pen.append(np.maximum(0, (clearance - _poly_sd(samples, RECT)) / (1.0 + clearance)))
    c, r = CIRCLES[1]
    sd = np.hypot(samples[:, 0] - c[0], samples[:, 1] - c[1]) - r
    pen.append(np.maximum(0, (clearance - sd) / (r + clearance)))
    pen.append(np.maximum(0, (clearance - _poly_sd(samples, TRI)) / (1.0 + clearance)))
    v = np.mean(pen)
    x0, y0, x1, y1 = bounds
    margin = np.minimum(np.minimum(samples[:, 0] - x0, x1 - samples[:, 0]), np.minimum(samples[:, 1] - y0, y1 - samples[:, 1]))
    v += np.mean(np.maximum(0, -margin) / (0.01 * size))
    L = np.sum(np.linalg.norm(np.diff(samples, axis=0), axis=1))
    return L * (1 + beta * v), L, v


def test_polygon_depths_are_the_known_inradii():
    w = _world()
    np.testing.assert_allclose(w.depths, [1.2, 1.0, 0.5, 1.0], rtol=1e-6)


@pytest.mark.parametrize("clearance,beta", [(0.0, 100.0), (0.3, 100.0), (0.75, 7.0)])
def test_violation_matches_independent_formula(clearance, beta):
    w = _world()
    rng = np.random.default_rng(int(clearance * 100))
    for _ in range(6):
        # wiggly paths through the obstacles (some samples outside the bounds too)
        ctrl = rng.uniform(-0.5, 10.5, size=(5, 2))
        t = np.linspace(0, 1, 80)
        samples = np.stack([np.interp(t, np.linspace(0, 1, 5), ctrl[:, k]) for k in range(2)], axis=1)
        samples += rng.normal(scale=0.05, size=samples.shape)
        ref_cost, ref_L, ref_v = _reference(samples, clearance, beta)
        terms = seed_cost(samples, w, clearance, beta)
        assert float(terms.length) == pytest.approx(ref_L, rel=1e-12)
        # polygon depths are computed numerically (to ~1e-6 of their size)
        assert float(terms.violation) == pytest.approx(ref_v, rel=1e-5, abs=1e-12)
        assert float(terms.cost) == pytest.approx(ref_cost, rel=1e-5)
        assert ref_v > 0


def test_circle_penetration_near_surface():
    # samples just inside and just outside a grown circle: the screening must not drop any
    w = World((-10.0, -10.0, 10.0, 10.0), (Circle((0.3, -0.2), 2.0),))
    clearance = 0.5
    ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    for dr in (-1e-6, -1e-9, 1e-9, 1e-6):
        R = 2.5 + dr
        p = np.stack([0.3 + R * np.cos(ang), -0.2 + R * np.sin(ang)], axis=1)
        ref = np.maximum(0, 1 - np.hypot(p[:, 0] - 0.3, p[:, 1] + 0.2) / 2.5).mean()
        got = float(seed_cost(p, w, clearance).violation)
        assert got == pytest.approx(ref, rel=1e-6, abs=1e-15)
        assert (got > 0) == (dr < 0)


def test_batch_equals_per_path():
    w = _world()
    rng = np.random.default_rng(1)
    batch = rng.uniform(-0.5, 10.5, size=(3, 4, 60, 2))
    terms = seed_cost(batch, w, 0.2)
    assert terms.cost.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            one = seed_cost(batch[i, j], w, 0.2)
            assert float(terms.cost[i, j]) == pytest.approx(float(one.cost), rel=1e-13)
            assert float(terms.violation[i, j]) == pytest.approx(float(one.violation), rel=1e-13, abs=1e-15)
            assert float(terms.length[i, j]) == pytest.approx(float(one.length), rel=1e-13)


def test_batch_equals_per_path_circles_only():
    s = load_builtin("seed-env1")
    rng = np.random.default_rng(2)
    batch = rng.uniform(0, 20, size=(25, 100, 2))
    terms = seed_cost(batch, s.world, 0.1)
    circles = s.world.circles
    for i in range(25):
        p = batch[i]
        d = np.hypot(p[:, None, 0] - circles[:, 0], p[:, None, 1] - circles[:, 1])
        v = np.maximum(0, 1 - d / (circles[:, 2] + 0.1)).mean()
        assert float(terms.violation[i]) == pytest.approx(v, rel=1e-12, abs=1e-15)
        assert float(seed_cost(p, s.world, 0.1).cost) == pytest.approx(float(terms.cost[i]), rel=1e-13)


def test_zero_violation_far_from_obstacles():
    w = _world()
    p = _line((5.0, 0.5), (9.5, 0.5), 100)  # along the bottom, far from every obstacle
    terms = seed_cost(p, w, 0.3)
    assert float(terms.violation) == 0.0
    assert float(terms.cost) == pytest.approx(4.5, rel=1e-13)
    assert float(terms.cost) == float(terms.length)


def test_no_obstacles():
    w = World((0.0, 0.0, 1.0, 1.0), ())
    p = np.random.default_rng(0).uniform(0, 1, size=(2, 30, 2))
    terms = seed_cost(p, w, 0.5)
    np.testing.assert_array_equal(terms.violation, 0.0)
    np.testing.assert_allclose(terms.cost, terms.length)


def test_out_of_bounds_term():
    w = World((0.0, 0.0, 10.0, 10.0), ())
    p = _line((-1.0, 5.0), (3.0, 5.0), 5)  # x = -1, 0, 1, 2, 3: one sample 1 outside
    terms = seed_cost(p, w)
    assert float(terms.violation) == pytest.approx((1.0 / (0.01 * np.hypot(10, 10))) / 5, rel=1e-13)
    assert float(terms.length) == pytest.approx(4.0)


def test_longer_path_costs_more_without_obstacles():
    w = World((0.0, 0.0, 10.0, 10.0), ())
    a = seed_cost(_line((1, 1), (9, 1), 50), w)
    b = seed_cost(_line((1, 1), (9, 9), 50), w)
    assert float(b.cost) > float(a.cost)


# --------------------------------------------------------------------------------------------
# the screened kernels (chunk balls, batched polygons, KD-tree) against brute force


def _brute_cost(xy, world, clearance, beta):
    """Cost of paths ``xy`` (2, batch, m): every sample against every obstacle, no screening."""
    pts = np.stack([xy[0], xy[1]], axis=-1)
    pen = []
    for o in world.obstacles:
        sd = o.signed_distance(pts)
        pen.append(np.maximum(0.0, (clearance - sd) / (o.depth + clearance)))
    v = np.sum(pen, axis=(0, 2)) / (pts.shape[1] * len(world.obstacles)) if pen else 0.0
    v = v + np.mean(np.maximum(0.0, -world.bounds_margin(pts)) / (0.01 * world.size), axis=-1)
    L = np.hypot(np.diff(xy[0], axis=1), np.diff(xy[1], axis=1)).sum(axis=1)
    return L * (1 + beta * v)


def _circles_world(n, seed):
    rng = np.random.default_rng(seed)
    obs = tuple(Circle(tuple(rng.uniform(0, 10, 2)), float(rng.uniform(0.1, 0.8))) for _ in range(n))
    return World((0.0, 0.0, 10.0, 10.0), obs)


def _mixed_world():
    star = [(5 + (2.0 if k % 2 == 0 else 0.8) * np.cos(k * np.pi / 5),
             5 + (2.0 if k % 2 == 0 else 0.8) * np.sin(k * np.pi / 5)) for k in range(10)]
    obs = (Polygon(tuple(RECT)), Polygon(tuple(TRI)), Polygon(tuple(star)), Circle((8.0, 8.0), 1.2),
           Polygon(((6.0, 0.5), (9.5, 0.5), (9.5, 2.5), (8.5, 2.5), (8.5, 1.5), (6.0, 1.5))))
    return World((0.0, 0.0, 10.0, 10.0), obs)


WORLDS = {
    "few-circles": lambda: _circles_world(5, 0),
    "circles": lambda: _circles_world(30, 1),
    "many-circles": lambda: _circles_world(150, 2),
    "mixed": _mixed_world,
    "nonconvex-family": lambda: __import__("hybridplan.datasets", fromlist=["x"]).family_scenario("nonconvex", 1).world,
}


@pytest.mark.parametrize("world_name", sorted(WORLDS))
@pytest.mark.parametrize("kind", ["bspline", "bezier", "spline"])
@pytest.mark.parametrize("clearance", [0.0, 0.25])
def test_swarm_cost_matches_brute_force(world_name, kind, clearance):
    from hybridplan.curves import curve_family
    from hybridplan.search.cost import SwarmCost, seed_cost_xy

    w = WORLDS[world_name]()
    x0, y0, x1, y1 = w.bounds
    s = curve_family(kind, 5, 3).sample_matrix(100)
    start, goal = np.array([x0 + 0.1, y0 + 0.2]), np.array([x1 - 0.3, y1 - 0.1])
    rng = np.random.default_rng(7)
    lo, hi = np.tile([x0, y0], 3), np.tile([x1, y1], 3)
    x = rng.uniform(lo, hi, size=(40, 6))
    x[:5] = np.clip(x[:5] * 0.01 + np.tile([5.0, 5.0], 3), lo, hi)   # bunched near the middle
    x[5:8] = np.where(rng.random((3, 6)) < 0.5, lo, hi)              # on the box's faces
    f = SwarmCost(w, s, start, goal, clearance, 100.0)
    got = f(x)
    xy = f.samples(x)
    ref = _brute_cost(xy, w, clearance, 100.0)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
    # the same paths given as samples (chunk balls from the samples' boxes): bit for bit the same
    np.testing.assert_array_equal(seed_cost_xy(xy[0], xy[1], w, clearance, 100.0).cost, got)
    assert np.any(ref > _brute_cost(xy, World(w.bounds, ()), clearance, 100.0))  # some paths collide


@pytest.mark.parametrize("world_name", sorted(WORLDS))
@pytest.mark.parametrize("kind", ["bspline", "bezier"])
@pytest.mark.parametrize("clearance", [0.0, 0.25])
def test_compiled_swarm_cost_is_the_numpy_kernels(world_name, kind, clearance):
    # the compiled kernel (cost_kernel) gives the NumPy kernels' costs bit for bit: paths that
    # collide, graze the grown obstacles, leave the bounds (control points outside the box) and NaN
    from hybridplan.curves import curve_family
    from hybridplan.search.cost import SwarmCost, seed_cost_xy

    w = WORLDS[world_name]()
    x0, y0, x1, y1 = w.bounds
    s = curve_family(kind, 5, 3).sample_matrix(100)
    start, goal = np.array([x0, y0 + 0.2]), np.array([x1 - 0.3, y1])         # on the bounds
    rng = np.random.default_rng(3)
    lo, hi = np.tile([x0, y0], 3), np.tile([x1, y1], 3)
    swarms = [rng.uniform(lo, hi, size=(40, 6)) for _ in range(5)]
    swarms.append(np.where(rng.random((40, 6)) < 0.5, lo, hi))                 # on the box's faces
    swarms.append(rng.uniform(lo - 2.0, hi + 2.0, size=(40, 6)))               # outside the bounds
    bunched = rng.uniform(lo, hi, size=(40, 6))
    bunched[:10] = 5.0 + 1e-3 * rng.normal(size=(10, 6))
    swarms.append(bunched)
    with_nan = rng.uniform(lo, hi, size=(40, 6))
    with_nan[3, 0] = np.nan
    swarms.append(with_nan)
    f = SwarmCost(w, s, start, goal, clearance, 100.0)
    assert f.compiled
    got = [f(x) for x in swarms]
    samples = [f.samples(x) for x in swarms]
    f.compiled = False
    for g, x, xy in zip(got[:-1], swarms, samples):
        # the NumPy kernels from the samples' own chunk boxes, and from the control points' balls
        np.testing.assert_array_equal(g, seed_cost_xy(xy[0], xy[1], w, clearance, 100.0).cost)
        np.testing.assert_array_equal(g, f(x))
        np.testing.assert_allclose(g, _brute_cost(xy, w, clearance, 100.0), rtol=1e-12, atol=0)
    # a NaN particle costs NaN and leaves the others' costs alone (the NumPy kernels' screens
    # are not made for NaN: a control point's NaN makes every ball NaN, the KD-tree refuses it)
    assert np.isnan(got[-1][3])
    keep = np.arange(40) != 3
    xy = samples[-1][:, keep]
    np.testing.assert_array_equal(got[-1][keep], seed_cost_xy(xy[0], xy[1], w, clearance, 100.0).cost)


@pytest.mark.parametrize("n", [*range(0, 40), 99, 127, 128, 129, 135, 255, 256, 257, 1000, 1001, 4097])
def test_compiled_pairwise_sum_is_numpys(n):
    from hybridplan.search.cost_kernel import _pairwise_sum

    rng = np.random.default_rng(n)
    for scale in (1.0, 1e-8, 1e8):
        a = rng.random(n + 3) * scale * 10.0 ** rng.integers(-6, 7, size=n + 3)
        assert _pairwise_sum(a, n) == np.add.reduce(a[:n])


@pytest.mark.parametrize("full", [True, False])
def test_screened_circles_keep_pairs_at_the_surface(full, monkeypatch):
    # samples a hair inside and outside grown circles, screened by all pairs or by chunks
    from hybridplan.search.cost import SeedCost

    monkeypatch.setattr(SeedCost, "FULL_CIRCLES", 8 if full else 0)
    w = World((-10.0, -10.0, 10.0, 10.0), (Circle((0.3, -0.2), 2.0), Circle((-5.0, 5.0), 1.0)))
    clearance = 0.5
    ang = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    for dr in (-1e-9, 1e-9):
        R = 2.5 + dr
        p = np.stack([0.3 + R * np.cos(ang), -0.2 + R * np.sin(ang)], axis=1)
        ref = np.maximum(0, 1 - np.hypot(p[:, 0] - 0.3, p[:, 1] + 0.2) / 2.5).sum() / 200
        got = float(seed_cost(p, w, clearance).violation)
        assert got == pytest.approx(ref, rel=1e-5, abs=1e-18)  # 1 - d / R cancels: ~1e-7 relative
        assert (got > 0) == (dr < 0)


def test_polygon_kernel_at_vertices_and_edges():
    # samples on a polygon's vertices, edges and their grown offsets: the batched kernel is the
    # polygon's own signed distance
    w = _mixed_world()
    pts = []
    for p in w.polygons:
        v = p._v
        nxt = np.roll(v, -1, axis=0)
        for t in (0.0, 0.5, 1e-9):
            pts.append(v + t * (nxt - v))
    pts = np.concatenate(pts)
    pts = np.concatenate([pts, pts + 0.25, pts - 0.25 + 1e-12])
    pts = pts[: len(pts) // 10 * 10].reshape(-1, 10, 2)
    for clearance in (0.0, 0.25):
        got = seed_cost(pts, w, clearance).cost
        ref = _brute_cost(np.moveaxis(pts, -1, 0), w, clearance, DEFAULT_BETA)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
