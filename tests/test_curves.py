"""Curves against scipy.interpolate and closed forms."""

import numpy as np
import pytest
from scipy.interpolate import BSpline, CubicSpline

from hybridplan.curves import BSplineCurve, basis_matrix, clamped_uniform_knots, curve_family
from hybridplan.errors import OptionsError


def _random_knots(rng, n_ctrl, degree, lo=0.0, hi=1.0, repeat=False):
    """Clamped knots with random (non-uniform) interior knots on [lo, hi]."""
    n_inner = n_ctrl - degree - 1
    inner = np.sort(rng.uniform(lo, hi, n_inner))
    if repeat and n_inner >= 2 and degree >= 2:
        inner[1] = inner[0]  # a double interior knot
    return np.concatenate([np.full(degree + 1, lo), inner, np.full(degree + 1, hi)])


def _params(knots, degree, m=257):
    a, b = knots[degree], knots[-degree - 1]
    u = np.linspace(a, b, m)
    inner = knots[(knots > a) & (knots < b)]
    return np.unique(np.concatenate([u, inner]))  # include the knots themselves


def _close(got, ref, rel=1e-12):
    scale = max(1.0, float(np.abs(ref).max()))
    np.testing.assert_allclose(got, ref, rtol=0, atol=rel * scale)


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("kind", ["uniform", "nonuniform", "repeated", "shifted"])
def test_bspline_matches_scipy(degree, kind):
    rng = np.random.default_rng(100 * degree + len(kind))
    n = degree + 1 + int(rng.integers(2, 7))
    cp = rng.uniform(-10, 10, size=(n, 2))
    if kind == "uniform":
        knots = clamped_uniform_knots(n, degree)
    elif kind == "nonuniform":
        knots = _random_knots(rng, n, degree)
    elif kind == "repeated":
        knots = _random_knots(rng, n, degree, repeat=True)
    else:  # a domain other than [0, 1]
        knots = _random_knots(rng, n, degree, lo=-2.0, hi=3.5)
    curve = BSplineCurve(cp, degree, knots)
    ref = BSpline(knots, cp, degree)
    u = _params(knots, degree)
    _close(curve(u), ref(u))
    for nu in range(1, min(degree, 2) + 1):
        _close(curve(u, nu), ref(u, nu))
    if degree == 1:
        np.testing.assert_array_equal(curve(u, 2), 0.0)
    assert curve.domain == (knots[degree], knots[-degree - 1])
    # to_scipy is the same spline
    s = curve.to_scipy()
    np.testing.assert_array_equal(s.t, knots)
    np.testing.assert_array_equal(s.c, cp)
    assert s.k == degree


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_derivative_matches_scipy(degree):
    rng = np.random.default_rng(degree)
    n = degree + 5
    cp = rng.normal(size=(n, 2)) * 3
    knots = _random_knots(rng, n, degree, lo=0.5, hi=2.0)
    curve = BSplineCurve(cp, degree, knots)
    d = curve.derivative()
    assert d.degree == degree - 1
    ref = BSpline(knots, cp, degree).derivative()
    u = _params(knots, degree)
    _close(d(u), ref(u))
    _close(d(u), curve(u, 1))
    if degree >= 2:
        _close(d.derivative()(u), BSpline(knots, cp, degree).derivative(2)(u))


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_basis_partition_of_unity(degree):
    rng = np.random.default_rng(7 + degree)
    n = degree + 6
    for knots in (clamped_uniform_knots(n, degree), _random_knots(rng, n, degree, repeat=True)):
        u = _params(knots, degree, 501)
        B = basis_matrix(knots, degree, u)
        assert B.shape == (len(u), n)
        assert np.all(B >= -1e-15)
        np.testing.assert_allclose(B.sum(axis=1), 1.0, atol=1e-13)
        # derivative bases sum to zero
        np.testing.assert_allclose(basis_matrix(knots, degree, u, 1).sum(axis=1), 0.0, atol=1e-9)
        # each basis function against scipy's own
        for i in (0, n // 2, n - 1):
            e = np.zeros(n)
            e[i] = 1.0
            np.testing.assert_allclose(B[:, i], BSpline(knots, e, degree)(u), atol=1e-13)


def test_clamped_uniform_knots():
    np.testing.assert_allclose(clamped_uniform_knots(4, 3), [0, 0, 0, 0, 1, 1, 1, 1])
    np.testing.assert_allclose(clamped_uniform_knots(6, 3), [0, 0, 0, 0, 1 / 3, 2 / 3, 1, 1, 1, 1])
    np.testing.assert_allclose(clamped_uniform_knots(3, 1), [0, 0, 0.5, 1, 1])
    with pytest.raises(OptionsError, match="n_ctrl"):
        clamped_uniform_knots(3, 3)


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_clamped_endpoint_interpolation(degree):
    rng = np.random.default_rng(40 + degree)
    cp = rng.uniform(-5, 5, size=(degree + 4, 2))
    c = BSplineCurve.clamped(cp, degree)
    ends = c(np.array([0.0, 1.0]))
    np.testing.assert_allclose(ends[0], cp[0], atol=1e-13)
    np.testing.assert_allclose(ends[1], cp[-1], atol=1e-13)
    s = c.sample(11)
    np.testing.assert_allclose(s[0], cp[0], atol=1e-13)
    np.testing.assert_allclose(s[-1], cp[-1], atol=1e-13)
    # end tangents point along the first and last legs of the control polygon: C'(0) = p (P1 - P0) / t_{p+1}
    t = c.knots
    np.testing.assert_allclose(c(np.array([0.0]), 1)[0], degree * (cp[1] - cp[0]) / (t[degree + 1] - t[1]), atol=1e-10)


def test_parabola_curvature():
    # the quadratic Bezier (-1, 1), (0, -1), (1, 1) is y = x^2 with x = 2u - 1
    c = BSplineCurve.clamped(np.array([[-1.0, 1.0], [0.0, -1.0], [1.0, 1.0]]), 2)
    u = np.linspace(0, 1, 101)
    p = c(u)
    x = 2 * u - 1
    np.testing.assert_allclose(p[:, 0], x, atol=1e-14)
    np.testing.assert_allclose(p[:, 1], x**2, atol=1e-14)
    np.testing.assert_allclose(c.curvature(u), 2.0 / (1.0 + 4.0 * x**2) ** 1.5, rtol=1e-12)
    # reversed direction flips the sign of the signed curvature
    r = BSplineCurve.clamped(np.array([[1.0, 1.0], [0.0, -1.0], [-1.0, 1.0]]), 2)
    np.testing.assert_allclose(r.curvature(u), -2.0 / (1.0 + 4.0 * (1 - 2 * u) ** 2) ** 1.5, rtol=1e-12)
    # arc length of y = x^2 on [-1, 1]: sqrt(5) + asinh(2) / 2
    assert c.length == pytest.approx(np.sqrt(5.0) + np.arcsinh(2.0) / 2.0, rel=1e-12)


def test_straight_curve_has_zero_curvature_and_exact_length():
    cp = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 4.0], [3.0, 6.0], [4.0, 8.0]])
    c = BSplineCurve.clamped(cp, 3)
    np.testing.assert_allclose(c.curvature(np.linspace(0, 1, 50)), 0.0, atol=1e-12)
    assert c.length == pytest.approx(np.hypot(4.0, 8.0), rel=1e-13)


def test_curvature_nan_where_speed_zero():
    c = BSplineCurve.clamped(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]), 2)  # C'(0) = 0
    assert np.isnan(c.curvature(np.array([0.0]))[0])


@pytest.mark.parametrize("degree", [2, 3, 5])
def test_length_vs_dense_polyline(degree):
    rng = np.random.default_rng(degree * 11)
    n = degree + 5
    cp = rng.uniform(0, 10, size=(n, 2))
    c = BSplineCurve(cp, degree, _random_knots(rng, n, degree))
    pts = BSpline(c.knots, cp, degree)(np.linspace(*c.domain, 200001))
    poly = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    assert c.length == pytest.approx(poly, rel=1e-7)
    assert c.length >= poly  # a chord never exceeds its arc


def test_bsplinecurve_validates():
    with pytest.raises(OptionsError, match="control_points"):
        BSplineCurve(np.zeros((4, 3)), 3, clamped_uniform_knots(4, 3))
    with pytest.raises(OptionsError, match="knots"):
        BSplineCurve(np.zeros((4, 2)), 3, np.zeros(7))
    with pytest.raises(OptionsError, match="knots"):
        BSplineCurve(np.zeros((4, 2)), 3, np.array([0, 0, 0, 1, 0.5, 1, 1, 1.0]))
    c = BSplineCurve.clamped(np.zeros((4, 2)), 3)
    assert not c.control_points.flags.writeable


# --------------------------------------------------------------------------------------------
# curve families


@pytest.mark.parametrize("n", [2, 3, 4, 5, 7])
def test_bezier_family_interpolates_via_points_and_is_c1(n):
    rng = np.random.default_rng(n)
    W = rng.uniform(-5, 5, size=(n, 2))
    fam = curve_family("bezier", n)
    assert fam.kind == "bezier" and fam.degree == 3 and fam.n_points == n
    c = fam.curve(W)
    k = n - 1
    u = np.arange(n) / k
    np.testing.assert_allclose(c(u), W, atol=1e-12)
    # C1 at every joint: derivatives from the left and from the right agree
    d = c.derivative()
    eps = 1e-7
    for i in range(1, k):
        left = c(np.array([u[i] - eps]), 1)[0]
        right = c(np.array([u[i] + eps]), 1)[0]
        scale = np.abs(c(np.linspace(0, 1, 200), 2)).max()
        assert np.linalg.norm(left - right) <= 4 * eps * scale + 1e-9
        # exactly, from the Bezier control points: P_{3i} - P_{3i-1} == P_{3i+1} - P_{3i}
        P = c.control_points
        np.testing.assert_allclose(P[3 * i] - P[3 * i - 1], P[3 * i + 1] - P[3 * i], atol=1e-12)
        np.testing.assert_allclose(P[3 * i], W[i], atol=1e-12)
        # the documented tangent: C'(i/k) = k (W_{i+1} - W_{i-1}) / 2
        np.testing.assert_allclose(d(np.array([u[i]]))[0], k * (W[i + 1] - W[i - 1]) / 2, atol=1e-10)
    # and it is exactly scipy's B-spline with the same data
    uu = np.linspace(0, 1, 301)
    np.testing.assert_allclose(c(uu), BSpline(c.knots, c.control_points, 3)(uu), atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 9])
def test_spline_family_matches_cubicspline(n):
    rng = np.random.default_rng(50 + n)
    W = rng.uniform(-5, 5, size=(n, 2))
    c = curve_family("spline", n).curve(W)
    ref = CubicSpline(np.linspace(0, 1, n), W)  # not-a-knot
    u = np.linspace(0, 1, 401)
    _close(c(u), ref(u))
    _close(c(u, 1), ref(u, 1))
    if n > 2:
        _close(c(u, 2), ref(u, 2), rel=1e-11)
    np.testing.assert_allclose(c(np.linspace(0, 1, n)), W, atol=1e-12)


@pytest.mark.parametrize("n,degree", [(2, 3), (3, 3), (5, 3), (5, 2), (6, 5)])
def test_bspline_family(n, degree):
    fam = curve_family("bspline", n, degree)
    assert fam.degree == min(degree, n - 1)
    W = np.random.default_rng(n).normal(size=(n, 2))
    c = fam.curve(W)
    np.testing.assert_array_equal(c.control_points, W)
    np.testing.assert_allclose(c.knots, clamped_uniform_knots(n, fam.degree))


@pytest.mark.parametrize("kind", ["bspline", "bezier", "spline"])
def test_family_batch_samples_equal_per_set(kind):
    n, m = 5, 37
    fam = curve_family(kind, n)
    pts = np.random.default_rng(3).uniform(-3, 3, size=(4, 3, n, 2))
    batch = fam.samples(pts, m)
    assert batch.shape == (4, 3, m, 2)
    for i in range(4):
        for j in range(3):
            one = fam.curve(pts[i, j])
            np.testing.assert_allclose(batch[i, j], one.sample(m), atol=1e-12)
            ref = BSpline(one.knots, one.control_points, one.degree)(np.linspace(0, 1, m))
            np.testing.assert_allclose(batch[i, j], ref, atol=1e-12)
    # derivative sample matrices too
    d1 = fam.sample_matrix(m, 1) @ pts[0, 0]
    np.testing.assert_allclose(d1, fam.curve(pts[0, 0])(np.linspace(0, 1, m), 1), atol=1e-10)
    # every family interpolates start and goal
    np.testing.assert_allclose(batch[..., 0, :], pts[..., 0, :], atol=1e-12)
    np.testing.assert_allclose(batch[..., -1, :], pts[..., -1, :], atol=1e-12)


def test_curve_family_validates():
    with pytest.raises(OptionsError, match="curve"):
        curve_family("nurbs", 4)
    with pytest.raises(OptionsError, match="n_points"):
        curve_family("bspline", 1)
    with pytest.raises(OptionsError, match="degree"):
        curve_family("bspline", 4, 0)


def test_bezier_length_agrees_with_the_spline_length_and_a_straight_line():
    from hybridplan.curves import bezier_length

    rng = np.random.default_rng(7)
    for n, deg in [(4, 3), (9, 2), (30, 3), (12, 4)]:
        ctrl = rng.normal(size=(n, 2)) * 10.0
        c = BSplineCurve.clamped(ctrl, deg)
        assert bezier_length(c.bezier_points()) == pytest.approx(c.length, rel=1e-12)
    # a straight piece with unevenly placed points: its length is the chord, exactly
    line = np.array([[[0.0, 0.0], [0.3, 0.4], [2.1, 2.8], [3.0, 4.0]]])
    assert bezier_length(line) == pytest.approx(5.0, rel=1e-14)
