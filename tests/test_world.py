"""World geometry against independent computations (brute force in numpy, matplotlib's Path)."""

import math

import numpy as np
import pytest
from matplotlib.path import Path

from hybridplan.world import Circle, Polygon, World, point_segment_distance, segments_intersect

# --------------------------------------------------------------------------------------------
# independent reference geometry (written here, not taken from world.py)


def ref_point_segment(p, a, b):
    """Distance from points p (m, 2) to the single segment [a, b], by projection."""
    p = np.asarray(p, float)
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    ab = b - a
    L2 = float(ab @ ab)
    t = np.clip(((p - a) @ ab) / L2, 0.0, 1.0)
    q = a + t[:, None] * ab
    return np.hypot(p[:, 0] - q[:, 0], p[:, 1] - q[:, 1])


def ref_boundary_distance(p, verts):
    verts = np.asarray(verts, float)
    n = len(verts)
    return np.min([ref_point_segment(p, verts[i], verts[(i + 1) % n]) for i in range(n)], axis=0)


def ref_polygon_sd(p, verts):
    p = np.asarray(p, float).reshape(-1, 2)
    d = ref_boundary_distance(p, verts)
    inside = Path(np.asarray(verts, float)).contains_points(p)
    return np.where(inside, -d, d)


SQUARE = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]
L_SHAPE = [(0.0, 0.0), (3.0, 0.0), (3.0, 1.0), (1.0, 1.0), (1.0, 3.0), (0.0, 3.0)]
TRIANGLE = [(0.0, 0.0), (4.0, 0.0), (1.0, 2.5)]


def star(n=5, r_out=2.0, r_in=0.8, centre=(1.0, -1.0)):
    ang = np.pi / 2 + np.arange(2 * n) * np.pi / n
    r = np.where(np.arange(2 * n) % 2 == 0, r_out, r_in)
    return [(centre[0] + ri * np.cos(a), centre[1] + ri * np.sin(a)) for ri, a in zip(r, ang)]


POLYS = {
    "square_ccw": SQUARE,
    "square_cw": SQUARE[::-1],
    "L_ccw": L_SHAPE,
    "L_cw": L_SHAPE[::-1],
    "star_ccw": star(),
    "star_cw": star()[::-1],
    "triangle": TRIANGLE,
}


def _points_around(verts, n, rng, pad=1.0):
    v = np.asarray(verts, float)
    lo, hi = v.min(0) - pad, v.max(0) + pad
    return rng.uniform(lo, hi, size=(n, 2))


# --------------------------------------------------------------------------------------------
# circles


def test_circle_signed_distance_matches_hypot():
    rng = np.random.default_rng(0)
    c = Circle((1.5, -2.0), 0.7)
    p = rng.uniform(-4, 4, size=(500, 2))
    ref = np.hypot(p[:, 0] - 1.5, p[:, 1] + 2.0) - 0.7
    np.testing.assert_allclose(c.signed_distance(p), ref, rtol=0, atol=1e-14)
    # sign convention: negative inside, zero on the surface, positive outside
    assert c.signed_distance(np.array([1.5, -2.0])) == pytest.approx(-0.7)
    assert c.signed_distance(np.array([2.2, -2.0])) == pytest.approx(0.0, abs=1e-15)
    assert c.signed_distance(np.array([3.5, -2.0])) == pytest.approx(1.3)
    assert c.depth == 0.7


def test_circle_signed_distance_shape():
    c = Circle((0.0, 0.0), 1.0)
    p = np.random.default_rng(1).normal(size=(3, 4, 5, 2))
    out = c.signed_distance(p)
    assert out.shape == (3, 4, 5)
    np.testing.assert_allclose(out, np.linalg.norm(p, axis=-1) - 1.0, atol=1e-14)


# --------------------------------------------------------------------------------------------
# polygons


@pytest.mark.parametrize("name", sorted(POLYS))
def test_polygon_signed_distance_matches_bruteforce(name):
    verts = POLYS[name]
    poly = Polygon(tuple(verts))
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    p = _points_around(verts, 3000, rng)
    # keep away from the boundary, where "inside" is a matter of rounding
    p = p[ref_boundary_distance(p, verts) > 1e-9]
    ref = ref_polygon_sd(p, verts)
    got = poly.signed_distance(p)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    # both signs must be exercised
    assert (ref < 0).sum() > 50 and (ref > 0).sum() > 50
    np.testing.assert_array_equal(poly.contains(p), Path(np.asarray(verts)).contains_points(p))


def test_polygon_orientation_does_not_matter():
    rng = np.random.default_rng(2)
    for verts in (SQUARE, L_SHAPE, star()):
        p = _points_around(verts, 500, rng)
        a = Polygon(tuple(verts)).signed_distance(p)
        b = Polygon(tuple(verts[::-1])).signed_distance(p)
        c = Polygon(tuple(verts[2:] + verts[:2])).signed_distance(p)  # different starting vertex
        np.testing.assert_allclose(a, b, atol=1e-14)
        np.testing.assert_allclose(a, c, atol=1e-14)


def test_polygon_known_values():
    sq = Polygon(tuple(SQUARE))
    assert float(sq.signed_distance(np.array([1.0, 1.0]))) == pytest.approx(-1.0)
    assert float(sq.signed_distance(np.array([1.0, 0.5]))) == pytest.approx(-0.5)
    assert float(sq.signed_distance(np.array([3.0, 1.0]))) == pytest.approx(1.0)
    assert float(sq.signed_distance(np.array([3.0, 3.0]))) == pytest.approx(np.sqrt(2.0))
    L = Polygon(tuple(L_SHAPE))
    # the notch of the L is outside: (2, 2) is 1 from both inner edges, (1.2, 1.1) is 0.1 from y = 1
    assert float(L.signed_distance(np.array([2.0, 2.0]))) == pytest.approx(1.0)
    assert float(L.signed_distance(np.array([1.2, 1.1]))) == pytest.approx(0.1)
    assert float(L.signed_distance(np.array([0.5, 2.0]))) == pytest.approx(-0.5)
    assert sq.area == pytest.approx(4.0)
    assert L.area == pytest.approx(5.0)


def test_polygon_signed_distance_shape():
    poly = Polygon(tuple(L_SHAPE))
    p = np.random.default_rng(3).uniform(-1, 4, size=(2, 3, 7, 2))
    out = poly.signed_distance(p)
    assert out.shape == (2, 3, 7)
    np.testing.assert_allclose(out.reshape(-1), ref_polygon_sd(p.reshape(-1, 2), L_SHAPE), atol=1e-12)


@pytest.mark.parametrize("side", [1.0, 2.0, 7.5])
def test_square_depth_is_half_side(side):
    sq = Polygon(((0.0, 0.0), (side, 0.0), (side, side), (0.0, side)))
    assert sq.depth == pytest.approx(side / 2, rel=1e-8)


def test_polygon_depth_known_inradius():
    # right triangle with legs 3 and 4: inradius (3 + 4 - 5) / 2 = 1
    tri = Polygon(((0.0, 0.0), (3.0, 0.0), (0.0, 4.0)))
    assert tri.depth == pytest.approx(1.0, rel=1e-8)
    rect = Polygon(((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 2.0)))
    assert rect.depth == pytest.approx(1.0, rel=1e-8)
    # an L of arms 1 wide and 4 long: the largest disk sits in the corner, touching both inner
    # edges and the reflex vertex (1, 1): r = 2 - sqrt(2)
    ell = Polygon(((0.0, 0.0), (4.0, 0.0), (4.0, 1.0), (1.0, 1.0), (1.0, 4.0), (0.0, 4.0)))
    assert ell.depth == pytest.approx(2.0 - math.sqrt(2.0), rel=1e-8)
    # and it is no smaller than the depth of any point of a dense sample (an independent check)
    xs = np.stack(np.meshgrid(np.linspace(0, 4, 401), np.linspace(0, 4, 401)), axis=-1).reshape(-1, 2)
    assert ell.depth >= -ell.signed_distance(xs).min() - 1e-9


def test_is_simple():
    bowtie = Polygon(((0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 2.0)))
    assert not bowtie.is_simple()
    for verts in POLYS.values():
        assert Polygon(tuple(verts)).is_simple()
    # a spike folding back along an edge is not simple either
    fold = Polygon(((0.0, 0.0), (2.0, 0.0), (1.0, 0.0), (1.0, 1.0)))
    assert not fold.is_simple()


# --------------------------------------------------------------------------------------------
# World: vectorised shapes and columns


def _mixed_world():
    return World(
        (-5.0, -5.0, 5.0, 5.0),
        (
            Circle((-2.0, -2.0), 0.5),
            Polygon(tuple(L_SHAPE)),
            Circle((2.5, -3.0), 1.0),
            Polygon(tuple(star(centre=(-3.0, 2.0), r_out=1.5, r_in=0.6))),
        ),
    )


def test_world_signed_distances_shape_and_columns():
    w = _mixed_world()
    p = np.random.default_rng(4).uniform(-5, 5, size=(4, 6, 2))
    sd = w.signed_distances(p)
    assert sd.shape == (4, 6, 4)
    flat = p.reshape(-1, 2)
    ref = np.stack(
        [
            np.hypot(flat[:, 0] + 2.0, flat[:, 1] + 2.0) - 0.5,
            ref_polygon_sd(flat, L_SHAPE),
            np.hypot(flat[:, 0] - 2.5, flat[:, 1] + 3.0) - 1.0,
            ref_polygon_sd(flat, star(centre=(-3.0, 2.0), r_out=1.5, r_in=0.6)),
        ],
        axis=-1,
    ).reshape(4, 6, 4)
    np.testing.assert_allclose(sd, ref, atol=1e-12)
    cl = w.clearance(p)
    assert cl.shape == (4, 6)
    np.testing.assert_allclose(cl, ref.min(-1), atol=1e-12)
    # a single point gives one value per obstacle
    assert w.signed_distances(np.array([0.0, 0.0])).shape == (4,)


def test_world_all_circles_shape():
    w = World((0.0, 0.0, 10.0, 10.0), (Circle((2.0, 2.0), 1.0), Circle((7.0, 5.0), 2.0)))
    p = np.random.default_rng(5).uniform(0, 10, size=(3, 5, 2))
    sd = w.signed_distances(p)
    assert sd.shape == (3, 5, 2)
    np.testing.assert_allclose(sd[..., 1], np.hypot(p[..., 0] - 7, p[..., 1] - 5) - 2.0, atol=1e-13)
    np.testing.assert_allclose(w.depths, [1.0, 2.0])
    np.testing.assert_allclose(w.circles, [[2, 2, 1], [7, 5, 2]])


def test_empty_world_is_infinitely_clear():
    w = World((0.0, 0.0, 1.0, 1.0), ())
    p = np.zeros((3, 2, 2))
    assert w.clearance(p).shape == (3, 2)
    assert np.all(np.isinf(w.clearance(p)))
    assert np.all(np.isinf(w.segment_clearance(p[:, 0], p[:, 1])))


def test_bounds_margin():
    w = World((0.0, -1.0, 4.0, 3.0), ())
    p = np.array([[2.0, 1.0], [0.5, 1.0], [2.0, 2.9], [-1.0, 1.0], [2.0, 5.0]])
    np.testing.assert_allclose(w.bounds_margin(p), [2.0, 0.5, 0.1, -1.0, -2.0])
    assert w.size == pytest.approx(np.hypot(4, 4))


# --------------------------------------------------------------------------------------------
# segments: exact vs dense sampling


def _dense_min(world_or_obs, a, b, n=4097):
    t = np.linspace(0.0, 1.0, n)
    pts = a + t[:, None] * (b - a)
    if isinstance(world_or_obs, World):
        return float(world_or_obs.clearance(pts).min())
    return float(world_or_obs.signed_distance(pts).min())


def test_point_segment_distance_and_intersection_helpers():
    rng = np.random.default_rng(6)
    p = rng.normal(size=(200, 2))
    a = rng.normal(size=(200, 2))
    b = rng.normal(size=(200, 2))
    got = point_segment_distance(p, a, b)
    ref = np.array([ref_point_segment(p[i : i + 1], a[i], b[i])[0] for i in range(200)])
    np.testing.assert_allclose(got, ref, atol=1e-13)
    assert segments_intersect(np.array([0.0, 0.0]), np.array([2.0, 2.0]), np.array([0.0, 2.0]), np.array([2.0, 0.0]))
    assert not segments_intersect(np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([1.0, 1.0]))
    # touching at an endpoint counts
    assert segments_intersect(np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([1.0, 0.0]), np.array([1.0, 1.0]))


def test_circle_segment_clearance_exact_vs_sampling():
    rng = np.random.default_rng(7)
    w = World((-5.0, -5.0, 5.0, 5.0), (Circle((0.0, 0.0), 1.0), Circle((2.0, 1.5), 0.6)))
    a = rng.uniform(-4, 4, size=(150, 2))
    b = rng.uniform(-4, 4, size=(150, 2))
    exact = w.segment_clearance(a, b)
    assert exact.shape == (150,)
    for i in range(150):
        sampled = _dense_min(w, a[i], b[i])
        h = np.linalg.norm(b[i] - a[i]) / 4096
        assert sampled >= exact[i] - 1e-12
        assert sampled <= exact[i] + h  # distance is 1-Lipschitz
    # both signs are exercised
    assert (exact < 0).sum() > 10 and (exact > 0).sum() > 10


@pytest.mark.parametrize("shape", [(3, 4), (2,)])
def test_segment_clearance_broadcast_shape(shape):
    w = _mixed_world()
    a = np.random.default_rng(8).uniform(-5, 5, size=shape + (2,))
    if shape == (2,):
        a = np.array([[-4.0, 0.5], [4.5, 4.5]])  # both segments to b enter an obstacle
    b = np.array([0.3, -4.0])
    # documented: points (..., 2) broadcast; a fan of segments from one point must work
    out = w.segment_clearance(a, b)
    assert out.shape == shape
    ref = np.array([float(w.segment_clearance(ai, b)) for ai in a.reshape(-1, 2)]).reshape(shape)
    np.testing.assert_allclose(out, ref, atol=1e-12)


def test_segment_clearance_broadcast_shape_circles_only():
    w = World((-5.0, -5.0, 5.0, 5.0), (Circle((0.0, 0.0), 1.0),))
    a = np.random.default_rng(8).uniform(-5, 5, size=(3, 4, 2))
    b = np.array([0.3, -4.0])
    out = w.segment_clearance(a, b)
    ref = np.array([ref_point_segment(np.zeros((1, 2)), ai, b)[0] - 1.0 for ai in a.reshape(-1, 2)])
    np.testing.assert_allclose(out, ref.reshape(3, 4), atol=1e-12)


@pytest.mark.parametrize("name", ["square_ccw", "L_cw", "star_ccw", "triangle"])
def test_polygon_segment_distance_outside_is_exact(name):
    verts = POLYS[name]
    poly = Polygon(tuple(verts))
    rng = np.random.default_rng(9)
    a = _points_around(verts, 200, rng, pad=2.0)
    b = _points_around(verts, 200, rng, pad=2.0)
    got = poly.segment_distance(a, b)
    t = np.linspace(0.0, 1.0, 1025)
    dense = ref_polygon_sd((a[:, None] + t[:, None] * (b - a)[:, None]).reshape(-1, 2), verts).reshape(len(a), -1).min(1)
    n_pos = 0
    for i in range(len(a)):
        sampled = dense[i]
        h = np.linalg.norm(b[i] - a[i]) / 1024
        if got[i] > 0:
            n_pos += 1
            assert sampled >= got[i] - 1e-12
            assert sampled <= got[i] + h
        else:
            # documented: the sign is exact; the value is the deepest of 33 samples of each piece
            # between boundary crossings (>= the true minimum, which the 1-Lipschitz distance puts
            # within h / 2 of the dense sample)
            assert sampled <= got[i] + h
            assert got[i] <= sampled + np.linalg.norm(b[i] - a[i]) / 64 + 1e-12
            assert got[i] < 0
    assert n_pos > 30


def test_segment_crossing_polygon_is_negative():
    w = World((-5.0, -5.0, 5.0, 5.0), (Polygon(tuple(SQUARE)),))
    a, b = np.array([-1.0, 1.0]), np.array([3.0, 1.0])  # straight through the middle
    d = float(w.segment_clearance(a, b))
    assert d < 0
    assert d == pytest.approx(-1.0, abs=1e-12)  # midpoint (1, 1) is one of the 33 samples
    assert _dense_min(w, a, b) <= d + 1e-12


def test_segment_clipping_polygon_corner_between_samples_is_negative():
    # the segment cuts the corner (2, 2) of the square by 1e-4 while all 33 samples stay outside
    sq = Polygon(tuple(SQUARE))
    a, b = np.array([1.0, 3.0 - 1e-4]), np.array([3.3, 0.7 - 1e-4])  # line x + y = 4 - 1e-4
    t = np.linspace(0, 1, 33)
    assert np.all(sq.signed_distance(a + t[:, None] * (b - a)) > 0)
    tt = np.linspace(0.40, 0.47, 20001)
    assert np.min(ref_polygon_sd(a + tt[:, None] * (b - a), SQUARE)) < 0
    assert float(sq.segment_distance(a, b)) < 0
    w = World((-5.0, -5.0, 5.0, 5.0), (sq,))
    assert w.polyline_clearance(np.array([a, b])) < 0


def test_segment_passing_polygon_corner():
    sq = Polygon(tuple(SQUARE))
    # line x + y = 4.4 passes the corner (2, 2) at distance 0.4 / sqrt(2)
    a, b = np.array([1.0, 3.4]), np.array([3.4, 1.0])
    d = float(sq.segment_distance(a, b))
    assert d == pytest.approx(0.4 / np.sqrt(2.0), abs=1e-14)
    assert _dense_min(sq, a, b) >= d - 1e-12
    # a segment ending short of the corner: the closest point is the segment's end
    a2, b2 = np.array([3.0, 4.0]), np.array([3.0, 3.0])
    assert float(sq.segment_distance(a2, b2)) == pytest.approx(np.sqrt(2.0), abs=1e-14)
    # reflex corner of the L-shape, passing the notch
    L = Polygon(tuple(L_SHAPE))
    # x + y = 5.5 passes the convex corners (3, 1) and (1, 3) at 1.5/sqrt(2) (the reflex corner at 3.5/sqrt(2))
    a3, b3 = np.array([1.5, 4.0]), np.array([4.0, 1.5])
    d3 = float(L.segment_distance(a3, b3))
    assert d3 == pytest.approx(1.5 / np.sqrt(2.0), abs=1e-14)
    assert _dense_min(L, a3, b3) >= d3 - 1e-12


def test_segment_with_endpoint_inside_polygon_is_negative():
    sq = Polygon(tuple(SQUARE))
    d = float(sq.segment_distance(np.array([1.0, 1.0]), np.array([1.2, 1.1])))  # wholly inside
    assert d < 0
    assert d == pytest.approx(float(np.min(ref_polygon_sd(np.linspace([1.0, 1.0], [1.2, 1.1], 33), SQUARE))), abs=1e-12)


def test_polyline_clearance_is_min_over_segments():
    w = _mixed_world()
    rng = np.random.default_rng(10)
    path = rng.uniform(-5, 5, size=(12, 2))
    ref = min(float(w.segment_clearance(path[i], path[i + 1])) for i in range(11))
    assert w.polyline_clearance(path) == pytest.approx(ref, abs=0)
    assert w.polyline_clearance(path[:1]) == pytest.approx(float(w.clearance(path[0])))


def test_to_dicts_roundtrip_values():
    w = _mixed_world()
    d = w.to_dicts()
    assert d[0] == {"type": "circle", "center": [-2.0, -2.0], "radius": 0.5}
    assert d[1]["type"] == "polygon" and d[1]["vertices"] == [list(v) for v in L_SHAPE]


# --------------------------------------------------------------------------------------------
# the batched polygon kernels (geometry/polygon_table.py) against the per-polygon methods


def _kernel_world():
    """Convex and nonconvex polygons of different edge counts (the table pads them), touching
    and overlapping one another, a circle among them."""
    shift = lambda vs, dx, dy: tuple((x + dx, y + dy) for x, y in vs)  # noqa: E731
    polys = [Polygon(tuple(SQUARE)), Polygon(shift(L_SHAPE, 3.0, 0.0)), Polygon(tuple(star())),
             Polygon(shift(TRIANGLE, -4.0, 1.0)), Polygon(shift(SQUARE, 2.0, 2.0)),   # touches the square's corner
             Polygon(shift(L_SHAPE[::-1], -1.5, -3.5))]
    return World((-6.0, -6.0, 7.0, 6.0), (polys[0], Circle((5.0, -3.0), 0.7), *polys[1:]))


def _kernel_points(w, rng, n=400):
    """Random points, every vertex, edge midpoints and points just off the edges."""
    verts = [np.asarray(p.vertices, float) for p in w.polygons]
    v = np.concatenate(verts)
    mids = np.concatenate([0.5 * (p + np.roll(p, -1, axis=0)) for p in verts])
    x0, y0, x1, y1 = w.bounds
    return np.concatenate([rng.uniform([x0, y0], [x1, y1], size=(n, 2)), v, mids, mids + 1e-9, mids - 1e-9])


def _kernel_segments(w, rng, n=400):
    """Random segments of every length, edges and half edges (run along the boundary), vertex to
    vertex (through the inside or along the outside), ending on an edge, wholly inside."""
    pts = _kernel_points(w, rng, n)
    a = pts[rng.integers(0, len(pts), n)]
    b = a + rng.normal(size=a.shape) * rng.choice([1e-3, 0.3, 3.0], size=(n, 1))
    segs = [(a, b)]
    for p in w.polygons:
        v = np.asarray(p.vertices, float)
        nxt = np.roll(v, -1, axis=0)
        segs += [(v, nxt), (v, 0.5 * (v + nxt)), (v, np.roll(v, -2, axis=0)), (v - (nxt - v), v),
                 (np.full_like(v, v.mean(axis=0)), 0.5 * (v + nxt))]
    return np.concatenate([s[0] for s in segs]), np.concatenate([s[1] for s in segs])


def test_batched_point_distances_equal_per_polygon_ones():
    w = _kernel_world()
    p = _kernel_points(w, np.random.default_rng(21))
    ref = np.stack([o.signed_distance(p) for o in w.obstacles], axis=-1)
    # bit for bit: the batched pass does the per-polygon arithmetic
    np.testing.assert_array_equal(w.signed_distances(p), ref)
    np.testing.assert_array_equal(w.clearance(p), ref.min(axis=-1))
    m = len(p) - len(p) % 4
    np.testing.assert_array_equal(w.clearance(p[:m].reshape(-1, 4, 2)), ref[:m].min(axis=-1).reshape(-1, 4))
    assert np.any(ref == 0.0) and np.any(ref < 0)  # on-vertex and inside points were measured


def test_batched_segment_distances_equal_per_polygon_ones():
    w = _kernel_world()
    a, b = _kernel_segments(w, np.random.default_rng(22))
    per = np.stack([o.segment_distance(a, b) for o in w.obstacles], axis=-1)
    got = w.segment_clearance(a, b)
    np.testing.assert_array_equal(got, per.min(axis=-1))
    # touching (0, contact) and entering (< 0) both occur and are told apart as before
    assert np.any(got == 0.0) and np.any(got < 0) and np.any(got > 0)


def test_batched_crossing_depth_equals_per_polygon_one():
    w = _kernel_world()
    a, b = _kernel_segments(w, np.random.default_rng(23))
    tab = w.polygon_table
    for k, poly in enumerate(w.polygons):
        dist, inside = tab.segment_unsigned(a, b, np.full(len(a), k))
        bad = (dist <= 0) | inside
        assert np.any(bad)
        np.testing.assert_array_equal(tab.crossing_depth(a[bad], b[bad], np.full(int(bad.sum()), k)),
                                      poly._crossing_depth(a[bad], b[bad]))


def test_contact_with_one_obstacle_does_not_hide_entering_another():
    # the segment ends on the first square's edge (contact) and runs into the second square
    first, second = Polygon(tuple(SQUARE)), Polygon(((3.0, 0.0), (5.0, 0.0), (5.0, 2.0), (3.0, 2.0)))
    a, b = np.array([2.0, 1.0]), np.array([4.0, 1.0])
    for obstacles in ((first, second), (second, first), (Circle((3.0, 3.0), 2.0), second)):
        w = World((-6.0, -6.0, 6.0, 6.0), obstacles)
        assert float(w.segment_clearance(a, b)) < 0
        assert w.polyline_clearance(np.array([[2.0, -1.0], a, b])) < 0


def test_segment_clearance_floor_keeps_values_above_it_exact():
    w = _kernel_world()
    a, b = _kernel_segments(w, np.random.default_rng(24))
    exact = w.segment_clearance(a, b)
    for floor in (0.3, 1e-12, 0.0, -1e-12, -0.05):
        got = w.segment_clearance(a, b, floor=floor)
        above = exact >= floor
        np.testing.assert_array_equal(got[above], exact[above])
        # below the floor a value is only known to be below it (with a positive floor, a segment that
        # meets or enters a polygon gets 0)
        assert np.all(got[~above] < floor)


def test_segment_clearance_screens_many_circles_to_the_same_minimum():
    # beyond 64 circles the KD-tree screen measures only the circles that can be nearest: the
    # minimum must be the very number every pair gives, for short, long and zero-length segments
    from hybridplan.datasets.builtin import random_scenario
    from hybridplan.world import point_segment_distance

    w = random_scenario(400, seed=5, clearance=0.3).world
    c = w.circles
    rng = np.random.default_rng(3)
    a = rng.uniform(0.0, 100.0, size=(2000, 2))
    b = a + rng.normal(size=(2000, 2)) * rng.choice([0.0, 0.05, 2.0, 40.0], size=(2000, 1))
    every_pair = (point_segment_distance(c[:, :2], a[:, None, :], b[:, None, :]) - c[:, 2]).min(axis=-1)
    assert np.array_equal(w.segment_clearance(a, b), every_pair)
    assert np.array_equal(w.segment_clearance(a.reshape(40, 50, 2), b.reshape(40, 50, 2)),
                          every_pair.reshape(40, 50))
