"""Bezier pieces of B-splines and the convex-hull clearance proof, checked against independent truth.

Truth is computed here without the code under test: curves are evaluated with
``scipy.interpolate.BSpline`` or the Bernstein form, and clearances by dense sampling with the
world's own point distances (``World.clearance`` / ``bounds_margin``). A dense sample only bounds
the true minimum from above, so the checks are one-sided where they must be:

* proved  => sampled clearance >= clearance - 1e-9 (the true minimum is below the sampled one);
* sampled clearance < clearance - 1e-6 => not proved (a sample is a point of the curve).
"""

from math import comb

import numpy as np
import pytest
from scipy.interpolate import BSpline

from hybridplan.certify_hull import contact_tolerance, prove_hull
from hybridplan.curves import BSplineCurve, bezier_matrices, clamped_uniform_knots
from hybridplan.geometry.occupancy import OccupancyGrid
from hybridplan.world import Circle, Polygon, World


# -- helpers ---------------------------------------------------------------------------------------
def bernstein_eval(bez: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Points of Bezier pieces ``bez (S, p + 1, 2)`` at local parameters ``tau (m,)`` -> ``(S, m, 2)``."""
    p = bez.shape[1] - 1
    tau = np.asarray(tau, dtype=float)
    basis = np.stack([comb(p, i) * tau**i * (1.0 - tau) ** (p - i) for i in range(p + 1)], axis=1)  # (m, p+1)
    return np.einsum("mi,sid->smd", basis, bez)


def cubic_line(a, b) -> np.ndarray:
    """One cubic Bezier piece of the straight segment ``a -> b`` (uniform speed), ``(1, 4, 2)``."""
    return np.linspace(np.asarray(a, float), np.asarray(b, float), 4)[None]


def elevate_quadratic(q0, q1, q2) -> np.ndarray:
    """The quadratic Bezier ``q0, q1, q2`` as a cubic piece ``(1, 4, 2)`` (exact degree elevation)."""
    q0, q1, q2 = (np.asarray(q, float) for q in (q0, q1, q2))
    return np.array([[q0, q0 / 3 + 2 * q1 / 3, 2 * q1 / 3 + q2 / 3, q2]])


def sampled_margins(world: World, bez: np.ndarray, n: int = 4001):
    """Dense samples of the pieces: ``(clearance min, bounds-margin min, max spacing of samples)``."""
    dense = bernstein_eval(bez, np.linspace(0.0, 1.0, n))
    pts = dense.reshape(-1, 2)
    steps = np.linalg.norm(np.diff(dense, axis=1), axis=-1)
    clear = float(world.clearance(pts).min()) if world.obstacles else np.inf
    return clear, float(world.bounds_margin(pts).min()), float(steps.max())


def random_clamped_knots(rng, n_ctrl: int, degree: int, repeats: bool) -> np.ndarray:
    """Random clamped knots; with ``repeats`` an interior knot of multiplicity ``min(2, degree)`` (the
    curve stays continuous: multiplicity at most ``degree``)."""
    inner = np.sort(rng.uniform(0.0, 1.0, n_ctrl - degree - 1))
    if repeats and degree >= 2 and len(inner) >= 2:
        inner[1] = inner[0]  # a zero-length span (a repeated interior knot)
    lo, hi = rng.uniform(-2.0, 0.0), rng.uniform(1.0, 3.0)
    inner = lo + (hi - lo) * inner
    return np.concatenate([np.full(degree + 1, lo), inner, np.full(degree + 1, hi)])


# -- 1. bezier_matrices ----------------------------------------------------------------------------
@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("knot_kind", ["uniform", "random", "repeated"])
def test_bezier_pieces_reproduce_the_bspline(degree, knot_kind):
    rng = np.random.default_rng(100 * degree + len(knot_kind))
    for trial in range(6):
        n = degree + 1 + int(rng.integers(0, 9))
        if knot_kind == "uniform":
            knots = clamped_uniform_knots(n, degree)
        else:
            knots = random_clamped_knots(rng, n, degree, knot_kind == "repeated")
        ctrl = rng.uniform(-50.0, 50.0, (n, 2))
        spline = BSpline(knots, ctrl, degree)
        m = bezier_matrices(knots, degree)
        assert m.shape == (n - degree, degree + 1, degree + 1)
        # rows are convex weights: the Bezier points are convex combinations of the span's points
        assert np.all(m >= -1e-13), m.min()
        np.testing.assert_allclose(m.sum(axis=2), 1.0, rtol=0, atol=1e-12)
        idx = np.arange(len(m))[:, None] + np.arange(degree + 1)[None, :]
        bez = np.einsum("sij,sjk->sik", m, ctrl[idx])
        curve = BSplineCurve(ctrl, degree, knots)
        np.testing.assert_allclose(curve.bezier_points(), bez, rtol=0, atol=1e-12)
        tau = np.linspace(0.0, 1.0, 37)
        pieces = bernstein_eval(bez, tau)
        n_nonempty = 0
        for s in range(len(m)):
            a, b = knots[s + degree], knots[s + degree + 1]
            if not b > a:
                np.testing.assert_array_equal(m[s], np.eye(degree + 1))
                continue
            n_nonempty += 1
            u = a + (b - a) * tau
            u[-1] = b
            truth = spline(u)
            np.testing.assert_allclose(pieces[s], truth, rtol=0, atol=1e-9)
            # the piece ends on the curve exactly where the span does (C0 joins)
            np.testing.assert_allclose(bez[s, 0], spline(a), rtol=0, atol=1e-10)
        assert n_nonempty >= 1
        # consecutive non-empty pieces join: end of one == start of the next
        ne = [s for s in range(len(m)) if knots[s + degree + 1] > knots[s + degree]]
        for s0, s1 in zip(ne[:-1], ne[1:]):
            np.testing.assert_allclose(bez[s0, -1], bez[s1, 0], rtol=0, atol=1e-10)


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_bezier_pieces_of_a_discontinuous_spline(degree):
    """An interior knot of multiplicity ``degree + 1`` (a jump, which ``BSplineCurve`` accepts): each
    piece's Bezier points are still those of its polynomial, whose end is the *left* limit at the
    knot. Their hull must contain the piece, or the hull proof is unsound."""
    p = degree
    knots = np.r_[[0.0] * (p + 1), [0.5] * (p + 1), [1.0] * (p + 1)]
    n = len(knots) - p - 1
    rng = np.random.default_rng(p)
    ctrl = rng.uniform(1.0, 9.0, (n, 2))
    m = bezier_matrices(knots, p)
    np.testing.assert_allclose(m.sum(axis=2), 1.0, rtol=0, atol=1e-12)
    spline = BSpline(knots, ctrl, p)
    bez = BSplineCurve(ctrl, p, knots).bezier_points()
    tau = np.linspace(0.0, 1.0, 21)
    u = 0.5 * tau
    u[-1] = 0.5 * (1 - 1e-13)  # the left limit at the jump
    np.testing.assert_allclose(bernstein_eval(bez[:1], tau)[0], spline(u), rtol=0, atol=1e-9)


def test_hull_proof_of_a_discontinuous_polyline_spline():
    """Degree 1, knots [0, 0, .5, .5, 1, 1]: the curve runs (1, 1) -> (9, 1), jumps, (9, 9) -> (1, 9).
    Its first segment crosses the disk at (6, 1): it must not be proved."""
    curve = BSplineCurve(np.array([[1.0, 1.0], [9.0, 1.0], [9.0, 9.0], [1.0, 9.0]]), 1, [0, 0, 0.5, 0.5, 1, 1])
    world = World((-1.0, -1.0, 10.0, 10.0), (Circle((6.0, 1.0), 0.5),))
    pts = BSpline(curve.knots, curve.control_points, 1)(np.linspace(0.0, 0.5 - 1e-9, 1001))
    assert world.clearance(pts).min() < -0.4
    assert not prove_hull(curve.bezier_points(), world, 0.0).proved


# -- 5. prove_hull ---------------------------------------------------------------------------------
SCALES = [1e-3, 1.0, 1e3]


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("angle", [0.0, 0.7, 2.3])
def test_tangent_line_touching_a_disk_is_proved(scale, angle):
    """A straight piece tangent to a disk at clearance 0 (contact is legal) is proved, no splits."""
    o = np.array([5.0, 5.0]) * scale
    r = 1.0 * scale
    nrm = np.array([np.cos(angle), np.sin(angle)])
    tan = np.array([-nrm[1], nrm[0]])
    touch = o + r * nrm
    bez = cubic_line(touch - 3.0 * scale * tan, touch + 3.0 * scale * tan)
    world = World((0.0, 0.0, 10.0 * scale, 10.0 * scale), (Circle(tuple(o), r),))
    proof = prove_hull(bez, world, 0.0)
    assert proof.proved and not proof.refuted and proof.bounds_ok
    assert abs(proof.min_clearance) <= 1e-9 * scale
    # independent truth: the line's distance to the disk is 0 at the touching point
    clear, _, _ = sampled_margins(world, bez, n=4001)
    assert clear >= -1e-12 * scale
    assert proof.min_clearance <= clear + 1e-12 * scale


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("clearance", [0.0, 0.25])
def test_line_pushed_into_the_grown_disk_is_refuted(scale, clearance):
    """The tangent line moved 1e-6 (of the scale) into the grown disk: a curve point violates it."""
    o = np.array([5.0, 5.0]) * scale
    r = 1.0 * scale
    c = clearance * scale
    y = o[1] + r + c
    world = World((0.0, 0.0, 10.0 * scale, 10.0 * scale), (Circle(tuple(o), r),))
    touching = cubic_line((o[0] - 3 * scale, y), (o[0] + 3 * scale, y))
    assert prove_hull(touching, world, c).proved
    pushed = touching - np.array([0.0, 1e-6 * scale])
    clear, _, _ = sampled_margins(world, pushed)
    assert clear < c - 0.5e-6 * scale  # truth: it violates
    proof = prove_hull(pushed, world, c)
    assert not proof.proved
    assert proof.refuted
    assert proof.min_clearance < c


@pytest.mark.parametrize("angle", [0.3, 1.1])
def test_tilted_pushed_line_is_refuted_with_enough_depth(angle):
    """An oblique line 1e-6 inside a disk (chord ~2.8e-3 long, off the dyadic split points)."""
    o, r = np.array([5.0, 5.0]), 1.0
    nrm = np.array([np.cos(angle), np.sin(angle)])
    tan = np.array([-nrm[1], nrm[0]])
    p = o + (r - 1e-6) * nrm
    bez = cubic_line(p - 2.1 * tan, p + 3.7 * tan)
    world = World((-5.0, -5.0, 15.0, 15.0), (Circle(tuple(o), r),))
    proof = prove_hull(bez, world, 0.0)
    assert not proof.proved
    deep = prove_hull(bez, world, 0.0, max_depth=16)
    assert not deep.proved and deep.refuted
    assert deep.min_clearance < 0.0


def test_curved_tangent_contact_is_proved_after_a_split():
    """A parabola touching a disk from outside at its apex (clearance 0): the hull of the whole piece
    dips into the disk, the halves split at the apex do not."""
    o, r = np.array([5.0, 5.0]), 1.0
    # y = 6 + 0.1 (x - 5)^2 for x in [3, 7]: quadratic Bezier (3, 6.4), (5, 5.6), (7, 6.4)
    bez = elevate_quadratic((3.0, 6.4), (5.0, 5.6), (7.0, 6.4))
    world = World((0.0, 0.0, 10.0, 10.0), (Circle(tuple(o), r),))
    xs = np.linspace(3, 7, 101)
    pts = bernstein_eval(bez, (xs - 3) / 4)[0]
    np.testing.assert_allclose(pts[:, 1], 6 + 0.1 * (pts[:, 0] - 5) ** 2, atol=1e-12)
    proof = prove_hull(bez, world, 0.0)
    assert proof.proved and not proof.refuted
    assert proof.n_hulls > len(bez)
    assert abs(proof.min_clearance) <= 1e-9
    # pushed 1e-6 into the disk: the apex is a split point, so a curve point proves the violation
    bad = prove_hull(bez - np.array([0.0, 1e-6]), world, 0.0)
    assert bad.refuted and not bad.proved


def test_samples_refute_before_any_split_but_never_a_contact():
    """``samples``: asked for once a piece fails before any split. A curve point closer than the
    clearance refutes the curve at once (no splits); a curve touching the disk, whose samples sit on
    the grown boundary up to rounding, is still proved by the splits."""
    o, r = np.array([5.0, 5.0]), 1.0
    world = World((0.0, 0.0, 10.0, 10.0), (Circle(tuple(o), r),))
    calls = []

    def samples_of(bez):
        def samples():
            calls.append(1)
            pts = bernstein_eval(bez, np.linspace(0.0, 1.0, 101))[0]   # the apex (t = 1/2) among them
            return world.clearance(pts), world.bounds_margin(pts)
        return samples

    # the parabola of the test above, touching the disk at its apex: its whole hull dips in
    touching = elevate_quadratic((3.0, 6.4), (5.0, 5.6), (7.0, 6.4))
    proof = prove_hull(touching, world, 0.0, samples=samples_of(touching))
    assert proof.proved and calls == [1]
    assert proof.n_hulls == prove_hull(touching, world, 0.0).n_hulls
    calls.clear()
    pushed = touching - np.array([0.0, 1e-3])
    plain = prove_hull(pushed, world, 0.0)
    fast = prove_hull(pushed, world, 0.0, samples=samples_of(pushed))
    assert plain.refuted and fast.refuted and not fast.proved and calls == [1]
    assert fast.n_hulls == len(pushed) < plain.n_hulls
    assert fast.min_clearance == pytest.approx(-1e-3, abs=1e-9)


@pytest.mark.parametrize("clearance", [0.0, 0.2])
def test_control_polygon_cuts_obstacle_but_curve_does_not(clearance):
    """The B-spline points (and the first Bezier hull) overlap a disk the curve keeps clear of."""
    ctrl = np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]])
    curve = BSplineCurve.clamped(ctrl, 3)
    disk = Circle((0.3, 9.0), 0.5)
    world = World((-1.0, -1.0, 11.0, 11.0), (disk,))
    bez = curve.bezier_points()
    # independent facts: the control polygon's first edge (x = 0) passes within 0.3 of the centre
    # (inside the disk); the curve stays well away
    assert abs(0.0 - disk.center[0]) < disk.radius
    clear, margin, _ = sampled_margins(world, bez)
    assert clear > clearance + 0.5 and margin >= 0.0
    proof = prove_hull(bez, world, clearance, tighten=0)
    assert proof.proved and not proof.refuted
    assert proof.n_hulls > len(bez)  # splits were needed: the first hull overlaps the disk
    assert clearance - 1e-12 <= proof.min_clearance <= clear + 1e-12


@pytest.mark.parametrize("clearance", [0.0, 0.1])
def test_square_inside_a_span_hull_needs_splits(clearance):
    """A two-span spline whose first Bezier hull (the triangle (1, 1), (1, 9), (5, 9) with (3, 9))
    contains a square the curve keeps 0.34 from; no segment between hull points meets the square."""
    ctrl = np.array([[1.0, 1.0], [1.0, 9.0], [5.0, 9.0], [9.0, 9.0], [9.0, 1.0]])
    curve = BSplineCurve.clamped(ctrl, 3)
    sq = Polygon(((1.1, 8.1), (1.9, 8.1), (1.9, 8.9), (1.1, 8.9)))
    world = World((0.0, 0.0, 10.0, 10.0), (sq,))
    bez = curve.bezier_points()
    # independent: the square lies inside the triangle (1, 1), (1, 9), (5, 9) (half-plane tests)
    v = np.asarray(sq.vertices)
    assert np.all(v[:, 0] > 1.0) and np.all(v[:, 1] < 9.0) and np.all(v[:, 1] - 1.0 > 2.0 * (v[:, 0] - 1.0))
    np.testing.assert_allclose(bez[0], [[1, 1], [1, 9], [3, 9], [5, 9]], atol=1e-12)
    clear, _, _ = sampled_margins(world, bez)
    assert clear > clearance + 0.2
    assert not prove_hull(bez, world, clearance, max_depth=0).proved
    proof = prove_hull(bez, world, clearance, tighten=0)
    assert proof.proved and proof.n_hulls > len(bez)
    assert clearance - 1e-12 <= proof.min_clearance <= clear + 1e-12


@pytest.mark.parametrize("scale", SCALES)
def test_ends_and_runs_on_the_bounds_are_proved(scale):
    s = scale
    world = World((0.0, 0.0, 10.0 * s, 10.0 * s), (Circle((8.0 * s, 2.0 * s), 0.5 * s),))
    cases = [
        # start and goal on opposite edges
        np.array([[[0.0, 2.0], [3.0, 2.0], [7.0, 8.0], [10.0, 8.0]]]) * s,
        # corner to corner
        np.array([[[0.0, 0.0], [0.0, 8.0], [2.0, 10.0], [10.0, 10.0]]]) * s,
        # a run along the top edge
        cubic_line((0.0, 10.0 * s), (10.0 * s, 10.0 * s)),
        # a run along the bottom edge
        cubic_line((0.0, 0.0), (10.0 * s, 0.0)),
    ]
    for bez in cases:
        clear, margin, _ = sampled_margins(world, bez)
        assert margin >= -1e-12 * s and clear > 0
        proof = prove_hull(bez, world, 0.0)
        assert proof.proved and proof.bounds_ok and not proof.refuted, bez


def test_leaving_the_bounds_is_refuted():
    world = World((0.0, 0.0, 10.0, 10.0), (Circle((5.0, 5.0), 1.0),))
    # ends on the bottom edge, the middle dips below it (y = -0.75 at the middle)
    bez = np.array([[[0.0, 0.0], [3.0, -1.0], [7.0, -1.0], [10.0, 0.0]]])
    _, margin, _ = sampled_margins(world, bez)
    assert margin < -0.5
    proof = prove_hull(bez, world, 0.0)
    assert not proof.proved and proof.refuted and not proof.bounds_ok
    # dipping by 1e-9 only (far beyond the 1e-11 contact slack): still not proved
    tiny = np.array([[[0.0, 0.0], [3.0, -4e-9 / 3], [7.0, -4e-9 / 3], [10.0, 0.0]]])
    assert sampled_margins(world, tiny)[1] < -5e-10
    assert not prove_hull(tiny, world, 0.0).proved


def _thin_wall_case(curved: bool):
    """A curve and a wall 1e-3 wide placed between two of its 200 evenly spaced samples."""
    if curved:
        bez = np.array([[[1.0, 2.0], [3.0, 8.0], [6.0, 8.0], [9.0, 3.0]]])
    else:
        bez = cubic_line((1.0, 5.0), (9.0, 5.0))
    samples = bernstein_eval(bez, np.linspace(0.0, 1.0, 200))[0]
    k = int(np.argmin(np.abs(samples[:, 0] - 4.3)))
    xm = 0.5 * (samples[k, 0] + samples[k + 1, 0])
    w = 1e-3
    wall = Polygon(((xm - w / 2, 0.5), (xm + w / 2, 0.5), (xm + w / 2, 9.5), (xm - w / 2, 9.5)))
    world = World((0.0, 0.0, 10.0, 10.0), (wall,))
    return bez, world, samples


@pytest.mark.parametrize("curved", [False, True])
def test_thin_wall_crossed_between_samples_is_not_proved(curved):
    bez, world, samples = _thin_wall_case(curved)
    # a sampling check with 200 points would pass: every sample is clear of the wall ...
    assert world.clearance(samples).min() > 0.0
    # ... but the curve crosses it (dense truth)
    clear, _, _ = sampled_margins(world, bez, n=200001)
    assert clear < -1e-4
    proof = prove_hull(bez, world, 0.0)
    assert not proof.proved
    deep = prove_hull(bez, world, 0.0, max_depth=18)
    assert not deep.proved and deep.refuted and deep.min_clearance < 0


ARCH = np.array([[[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]]])  # apex (5, 7.5)


def _small_obstacles(x, y, r):
    """A disk, a square and a 2 x 2 block of grid cells, each about ``(x, y)`` and ``r`` in size."""
    occ = np.zeros((2, 2), dtype=bool)
    occ[:] = True
    return [Circle((x, y), r), Polygon(((x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r))),
            OccupancyGrid.from_array(occ, r, (x - r, y - r))]


@pytest.mark.parametrize("clearance", [0.0, 0.1])
@pytest.mark.parametrize("kind", [0, 1, 2], ids=["circle", "square", "grid"])
def test_obstacle_inside_a_hull_off_the_curve(clearance, kind):
    """An obstacle strictly inside the piece's hull, touched by no segment between its points, off
    the curve: not proved by the first hull (it is not free), proved after splits."""
    obs = _small_obstacles(1.0, 8.5, 0.2)[kind]
    world = World((-1.0, -1.0, 11.0, 11.0), (obs,))
    clear, _, _ = sampled_margins(world, ARCH)
    assert clear > clearance + 0.5
    assert not prove_hull(ARCH, world, clearance, max_depth=0).proved
    proof = prove_hull(ARCH, world, clearance, tighten=0)
    assert proof.proved and proof.n_hulls > 1
    assert clearance - 1e-12 <= proof.min_clearance <= clear + 1e-12


@pytest.mark.parametrize("clearance", [0.0, 0.1])
@pytest.mark.parametrize("kind", [0, 1, 2], ids=["circle", "square", "grid"])
def test_obstacle_inside_a_hull_on_the_curve_is_never_proved(clearance, kind):
    """A small obstacle on the curve's apex (5, 7.5), deep inside the hull (no segment between hull
    points comes within 1.7 of it): the curve crosses it, so it must not be proved."""
    obs = _small_obstacles(5.0, 7.5, 0.05)[kind]
    world = World((-1.0, -1.0, 11.0, 11.0), (obs,))
    clear, _, _ = sampled_margins(world, ARCH)
    assert clear < -0.04
    proof = prove_hull(ARCH, world, clearance)
    assert not proof.proved, proof
    assert proof.refuted  # the apex is a split point (t = 1/2), a point of the curve inside


def test_proved_implies_reported_bound_keeps_the_clearance():
    """Whatever it proves, the reported lower bound is at least the clearance (up to the slack)."""
    for clearance in (0.0, 0.1):
        for obs in _small_obstacles(5.0, 7.5, 0.05) + _small_obstacles(1.0, 8.5, 0.2):
            world = World((-1.0, -1.0, 11.0, 11.0), (obs,))
            proof = prove_hull(ARCH, world, clearance)
            if proof.proved:
                assert proof.min_clearance >= clearance - contact_tolerance(world), (obs, clearance, proof)


def _random_world(seed: int):
    rng = np.random.default_rng(seed)
    obstacles = [Circle(tuple(rng.uniform(1.0, 9.0, 2)), float(rng.uniform(0.3, 1.0))) for _ in range(5)]
    # a rotated rectangle (convex), an L and a star (non-convex)
    th = rng.uniform(0, np.pi)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    rect = np.array([[-1.0, -0.2], [1.0, -0.2], [1.0, 0.2], [-1.0, 0.2]]) @ rot.T + rng.uniform(2, 8, 2)
    ell = np.array([[0, 0], [1.5, 0], [1.5, 0.4], [0.4, 0.4], [0.4, 1.5], [0, 1.5]]) + rng.uniform(1, 7, 2)
    k = np.arange(10)
    rad = np.where(k % 2 == 0, 1.0, 0.4)
    star = np.stack([rad * np.cos(k * np.pi / 5), rad * np.sin(k * np.pi / 5)], axis=1) + rng.uniform(2, 8, 2)
    obstacles += [Polygon(tuple(map(tuple, p))) for p in (rect, ell, star)]
    occ = rng.uniform(size=(6, 6)) < 0.3
    obstacles.append(OccupancyGrid.from_array(occ, 0.3, tuple(rng.uniform(1, 7, 2))))
    return World((0.0, 0.0, 10.0, 10.0), tuple(obstacles))


# dense truth for 50 curves takes a second or two per world: the quick loop keeps one
@pytest.mark.parametrize("seed,clearance", [(0, 0.15), pytest.param(1, 0.0, marks=pytest.mark.slow)])
def test_agrees_with_dense_truth_on_random_curves(seed, clearance):
    world = _random_world(seed)
    rng = np.random.default_rng(1000 + seed)
    counts = {"proved": 0, "refuted": 0, "unknown": 0}
    size = world.size
    for trial in range(50):
        n = int(rng.integers(4, 8))
        # mostly short curves (so that some are free), some that leave the bounds
        centre = rng.uniform(0.0, 10.0, 2)
        spread = rng.choice([0.5, 1.5, 4.0])
        ctrl = centre + spread * rng.uniform(-1.0, 1.0, (n, 2))
        curve = BSplineCurve.clamped(ctrl, 3)
        bez = curve.bezier_points()
        # truth from scipy's evaluation (independent of bezier_points) and the world's distances
        u = np.linspace(0.0, 1.0, 5001)
        pts = BSpline(curve.knots, ctrl, 3)(u)
        truth = float(world.clearance(pts).min())
        margin = float(world.bounds_margin(pts).min())
        spacing = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).max())
        g = min(truth - clearance, margin)
        proof = prove_hull(bez, world, clearance)
        assert not (proof.proved and proof.refuted)
        if proof.proved:
            counts["proved"] += 1
            assert truth >= clearance - 1e-9, (trial, ctrl)
            assert margin >= -1e-9, (trial, ctrl)
            # the reported bound is a lower bound of the truth, and close to it
            assert proof.min_clearance <= truth + 1e-12, (trial, proof.min_clearance, truth)
            assert proof.min_clearance >= truth - 0.01 * size, (trial, proof.min_clearance, truth)
        elif proof.refuted:
            counts["refuted"] += 1
            # a curve point violates: the true minimum is below the clearance (or outside the bounds),
            # so the dense sample is within half a sample step of that
            assert g < 0.5 * spacing + 1e-12, (trial, g, spacing)
            if proof.bounds_ok:
                assert proof.min_clearance < clearance
        else:
            counts["unknown"] += 1
        if g < -1e-6:
            assert not proof.proved, (trial, ctrl, g)
    # the sample is discriminating: both outcomes occur
    assert counts["proved"] >= 5 and counts["refuted"] >= 5, counts


@pytest.mark.slow  # up to 200 dense checks; the random-curve test also checks the bound's tightness
def test_min_clearance_is_a_tight_lower_bound():
    """On curves passing near obstacles of every kind, the reported bound is below and near the truth."""
    world = _random_world(3)
    rng = np.random.default_rng(5)
    n_checked = 0
    for _ in range(200):
        ctrl = rng.uniform(0.5, 9.5, 2) + 1.0 * rng.uniform(-1, 1, (5, 2))
        curve = BSplineCurve.clamped(ctrl, 3)
        proof = prove_hull(curve.bezier_points(), world, 0.0)
        if not proof.proved:
            continue
        pts = BSpline(curve.knots, ctrl, 3)(np.linspace(0, 1, 5001))
        truth = float(world.clearance(pts).min())
        assert proof.min_clearance <= truth + 1e-12
        assert truth - proof.min_clearance <= 0.01 * world.size
        if truth < 1.0:
            n_checked += 1
        if n_checked >= 25:
            break
    assert n_checked >= 10


def test_contact_tolerance_scales_with_the_world():
    for s in SCALES:
        w = World((0.0, 0.0, 3.0 * s, 4.0 * s), ())
        assert contact_tolerance(w) == pytest.approx(5e-12 * s)
    # far from the origin: the coordinates' magnitude sets the rounding
    w = World((1e6, 1e6, 1e6 + 3.0, 1e6 + 4.0), ())
    assert contact_tolerance(w) >= 1e-12 * 1e6


def test_an_island_inside_a_wide_hull_is_seen_on_a_large_grid():
    # a 1000 x 1000 grid with a small occupied island that a quadratic piece runs through, while its
    # hull's edges pass 13 m or more from it: only the inside test can see the island, however many
    # cells the hull covers (360 000 here)
    occ = np.zeros((1000, 1000), dtype=bool)
    occ[798:802, 498:502] = True  # cells around (50, 80) at 0.1 m
    world = World((0.0, 0.0, 100.0, 120.0), (OccupancyGrid(occ, 0.1, (0.0, 0.0)),))
    piece = np.array([[[20.0, 50.0], [50.0, 110.0], [80.0, 50.0]]])  # passes (50, 80) at t = 1/2
    proof = prove_hull(piece, world, 0.0)
    assert not proof.proved and proof.refuted
    # the same piece beside an island outside its hull is proved
    far = np.zeros((1000, 1000), dtype=bool)
    far[100:104, 100:104] = True
    assert prove_hull(piece, World(world.bounds, (OccupancyGrid(far, 0.1, (0.0, 0.0)),)), 0.0).proved
