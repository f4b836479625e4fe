"""Certificates: clipping between samples is caught, bounds are sound, curvature bounds are tight."""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from hybridplan.certify import certify_curve, certify_polyline, menger_curvature
from hybridplan.curves import BSplineCurve
from hybridplan.world import Circle, Polygon, World

N_INITIAL = 512  # certify_curve's default initial grid


def _line_curve(degree, a=(0.0, 0.0), b=(10.0, 0.0)):
    """A straight B-spline from a to b with x linear in the parameter (equally spaced control points)."""
    cp = np.linspace(a, b, degree + 1)
    return BSplineCurve.clamped(cp, degree)


def _dense_clearance(curve, circles, n=200001):
    pts = BSpline(curve.knots, curve.control_points, curve.degree)(np.linspace(*curve.domain, n))
    c = np.asarray(circles, float)
    return float((np.hypot(pts[:, None, 0] - c[:, 0], pts[:, None, 1] - c[:, 1]) - c[:, 2]).min())


@pytest.mark.parametrize("degree", [1, 3])
@pytest.mark.parametrize("clearance", [0.0, 0.1])
def test_clip_between_samples_is_rejected(degree, clearance):
    curve = _line_curve(degree)
    # a disk whose (grown) boundary the line crosses on a chord of half-width 0.004, centred midway
    # between two samples of the initial grid (spacing 10 / 512 ~ 0.0195)
    r, w = 1.0, 0.004
    R = r + clearance
    xc = 10.0 * (N_INITIAL // 2 + 0.5) / N_INITIAL
    yc = np.sqrt(R**2 - w**2)
    world = World((-1.0, -3.0, 11.0, 3.0), (Circle((xc, yc), r),))
    # every initial sample keeps the clearance ...
    grid = curve(np.linspace(0, 1, N_INITIAL + 1))
    assert np.all(np.hypot(grid[:, 0] - xc, grid[:, 1] - yc) - r >= clearance)
    # ... but the curve does not
    assert _dense_clearance(curve, [(xc, yc, r)]) < clearance
    cert = certify_curve(curve, world, clearance)
    assert not cert.feasible
    assert not cert.clearance_ok
    assert cert.min_clearance < clearance
    assert cert.min_clearance == pytest.approx(yc - r, abs=1e-6)  # the bisection finds the dip


@pytest.mark.parametrize("degree", [1, 3])
def test_clip_polygon_corner_between_samples_is_rejected(degree):
    curve = _line_curve(degree)
    xc = 10.0 * (N_INITIAL // 2 + 0.5) / N_INITIAL
    # a triangle whose apex pokes 1e-5 below y = 0 between two samples
    tri = Polygon(((xc - 0.5, 1.0), (xc + 0.5, 1.0), (xc, -1e-5)))
    world = World((-1.0, -3.0, 11.0, 3.0), (tri,))
    grid = curve(np.linspace(0, 1, N_INITIAL + 1))
    assert np.all(tri.signed_distance(grid) > 0)
    cert = certify_curve(curve, world, 0.0)
    assert not cert.feasible and not cert.clearance_ok


def test_far_curve_certified_with_sound_lower_bound():
    cp = np.array([[1.0, 1.0], [3.0, 0.5], [5.0, 3.2], [7.0, 2.0], [9.0, 1.0]])
    curve = BSplineCurve.clamped(cp, 3)
    circles = [(5.0, 5.0, 1.0), (8.0, 3.6, 0.5)]
    world = World((0.0, 0.0, 10.0, 10.0), tuple(Circle((x, y), r) for x, y, r in circles))
    cert = certify_curve(curve, world, 0.2)
    assert cert.feasible and cert.clearance_ok and cert.bounds_ok
    assert cert.curvature_ok is None and cert.max_curvature is None
    assert cert.message == "certified"
    true_min = _dense_clearance(curve, circles)
    assert true_min > 0.2
    assert cert.min_clearance <= true_min + 1e-12  # a lower bound ...
    assert cert.min_clearance >= 0.2  # ... that proves the clearance
    assert true_min - cert.min_clearance <= 0.02  # ... and is close


def test_far_curve_with_polygon_certified():
    cp = np.array([[0.5, 0.5], [2.0, 4.0], [6.0, 4.5], [9.5, 9.5]])
    curve = BSplineCurve.clamped(cp, 3)
    sq = Polygon(((5.0, 0.5), (8.0, 0.5), (8.0, 3.0), (5.0, 3.0)))
    world = World((0.0, 0.0, 10.0, 10.0), (sq,))
    cert = certify_curve(curve, world, 0.1)
    assert cert.feasible
    pts = curve(np.linspace(0, 1, 20001))
    true_min = float(sq.signed_distance(pts).min())
    assert cert.min_clearance <= true_min + 1e-12
    assert true_min - cert.min_clearance <= 0.05


def test_curve_through_obstacle_rejected():
    curve = _line_curve(3)
    world = World((-1.0, -3.0, 11.0, 3.0), (Circle((5.0, 0.3), 1.0),))
    cert = certify_curve(curve, world)
    assert not cert.feasible and not cert.clearance_ok
    assert cert.min_clearance == pytest.approx(-0.7, abs=1e-3)


def test_tangent_curve_is_certified_and_cutting_one_is_not():
    # tangent to the disk at (5, 0): distance exactly 0 = clearance, contact is legal and the
    # convex-hull proof (the control points lie on the tangent line) proves it
    curve = _line_curve(3)
    world = World((-1.0, -3.0, 11.0, 3.0), (Circle((5.0, 1.0), 1.0),))
    cert = certify_curve(curve, world, 0.0)
    assert cert.feasible and cert.proof == "convex hull"
    assert cert.min_clearance == pytest.approx(0.0, abs=1e-12)
    # the Lipschitz proof alone can never prove a tangency
    assert not cert_lipschitz_only(curve, world, 0.0)
    # moved into the line by a hundredth, it is refuted
    world2 = World((-1.0, -3.0, 11.0, 3.0), (Circle((5.0, 0.99), 1.0),))
    bad = certify_curve(curve, world2, 0.0)
    assert not bad.feasible and bad.min_clearance < 0


def cert_lipschitz_only(curve, world, clearance):
    from hybridplan.certify import _lipschitz_clearance, _initial_grid

    ok, bounds_ok, *_ = _lipschitz_clearance(curve, world, clearance, _initial_grid(curve, 512), 14)
    return ok and bounds_ok


def test_curve_leaving_bounds_rejected():
    cp = np.array([[1.0, 1.0], [5.0, 12.0], [9.0, 1.0]])  # apex at y = 6.5, control point outside
    curve = BSplineCurve.clamped(cp, 2)
    assert certify_curve(curve, World((0.0, 0.0, 10.0, 7.0), ())).feasible
    cert = certify_curve(curve, World((0.0, 0.0, 10.0, 6.0), ()))
    assert not cert.feasible and not cert.bounds_ok and cert.clearance_ok


def test_parabola_curvature_certificate():
    # y = x^2 on [-1, 1]: max curvature 2 at the vertex
    curve = BSplineCurve.clamped(np.array([[-1.0, 1.0], [0.0, -1.0], [1.0, 1.0]]), 2)
    world = World((-2.0, -2.0, 2.0, 2.0), ())
    ok = certify_curve(curve, world, 0.0, max_curvature=2.2)
    assert ok.feasible and ok.curvature_ok
    assert 2.0 - 1e-9 <= ok.max_curvature <= 2.2
    bad = certify_curve(curve, world, 0.0, max_curvature=1.9)
    assert not bad.feasible and bad.curvature_ok is False
    assert "curvature" in bad.message


def test_cubic_curvature_certificate_is_tight():
    cp = np.array([[0.0, 0.0], [2.0, 3.0], [4.0, -1.0], [6.0, 2.0], [8.0, 0.0]])
    curve = BSplineCurve.clamped(cp, 3)
    u = np.linspace(0, 1, 200001)
    spl = BSpline(curve.knots, cp, 3)
    d1, d2 = spl(u, 1), spl(u, 2)
    kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3
    kmax = float(kappa.max())
    world = World((-1.0, -2.0, 9.0, 4.0), ())
    ok = certify_curve(curve, world, max_curvature=1.05 * kmax)
    assert ok.feasible and ok.curvature_ok
    assert kmax - 1e-9 <= ok.max_curvature <= 1.05 * kmax
    bad = certify_curve(curve, world, max_curvature=0.95 * kmax)
    assert not bad.feasible and bad.curvature_ok is False


def test_degree1_corner_curvature():
    world = World((-1.0, -1.0, 11.0, 11.0), ())
    straight = BSplineCurve.clamped(np.array([[0.0, 0.0], [5.0, 5.0], [10.0, 10.0]]), 1)
    corner = BSplineCurve.clamped(np.array([[0.0, 0.0], [5.0, 5.0], [10.0, 0.0]]), 1)
    assert certify_curve(straight, world, max_curvature=0.1).curvature_ok is True
    c = certify_curve(corner, world, max_curvature=100.0)
    assert c.curvature_ok is False and not c.feasible


@pytest.mark.parametrize("degree", [2, 3, 4, 5])
def test_certificates_are_sound_on_random_curves(degree):
    """Whatever is certified must hold on a dense independent sample (non-uniform knots too)."""
    rng = np.random.default_rng(degree)
    n_cert = n_kappa = 0
    for trial in range(12):
        n = degree + 1 + int(rng.integers(1, 5))
        cp = rng.uniform(0.5, 9.5, size=(n, 2))
        inner = np.sort(rng.uniform(0, 1, n - degree - 1))
        knots = np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])
        curve = BSplineCurve(cp, degree, knots)
        circles = [(*rng.uniform(0, 10, 2), rng.uniform(0.2, 0.8)) for _ in range(3)]
        world = World((0.0, 0.0, 10.0, 10.0), tuple(Circle((x, y), r) for x, y, r in circles))
        spl = BSpline(knots, cp, degree)
        u = np.linspace(0, 1, 40001)
        pts = spl(u)
        c = np.asarray(circles)
        true_min = float((np.hypot(pts[:, None, 0] - c[:, 0], pts[:, None, 1] - c[:, 1]) - c[:, 2]).min())
        d1, d2 = spl(u, 1), spl(u, 2)
        kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3
        # alternately a bound that holds with a margin and one that the curve breaks
        kbound = float(1.1 * kappa.max()) if trial % 2 else float(np.quantile(kappa, 0.98))
        cert = certify_curve(curve, world, 0.05, max_curvature=kbound)
        if cert.clearance_ok:
            n_cert += 1
            assert true_min >= 0.05
            assert cert.min_clearance <= true_min + 1e-12
        else:
            assert cert.min_clearance <= true_min + 1e-12 or true_min < 0.05
        if cert.curvature_ok:
            n_kappa += 1
            assert kappa.max() <= kbound
            assert cert.max_curvature >= kappa.max() - 1e-9
        if trial % 2 == 0:
            assert cert.curvature_ok is False  # never certify a bound the curve breaks
        assert cert.feasible == (cert.clearance_ok and cert.bounds_ok and bool(cert.curvature_ok))
    assert n_cert >= 1
    assert n_kappa >= 3


# --------------------------------------------------------------------------------------------
# polylines (exact)


def _exact_polyline_circle(path, circles):
    a, b = path[:-1, None, :], path[1:, None, :]
    c = np.asarray(circles, float)[None, :, :]
    ab = b - a
    t = np.clip(np.sum((c[..., :2] - a) * ab, -1) / np.sum(ab * ab, -1), 0, 1)
    q = a + t[..., None] * ab
    return float((np.linalg.norm(c[..., :2] - q, axis=-1) - c[..., 2]).min())


def test_polyline_chord_cutting_disk_rejected():
    path = np.array([[0.0, 0.0], [4.0, 0.0], [6.0, 0.0], [10.0, 0.0]])
    circles = [(5.0, 0.6, 0.8)]
    world = World((-1.0, -3.0, 11.0, 3.0), (Circle((5.0, 0.6), 0.8),))
    assert np.all(np.hypot(path[:, 0] - 5.0, path[:, 1] - 0.6) > 0.8)  # every vertex outside
    cert = certify_polyline(path, world)
    assert not cert.feasible and not cert.clearance_ok
    assert cert.min_clearance == pytest.approx(-0.2, abs=1e-12)
    assert cert.min_clearance == pytest.approx(_exact_polyline_circle(path, circles), abs=1e-12)
    assert cert.n_intervals == 3


def test_polyline_clear_is_certified_with_exact_clearance():
    path = np.column_stack([np.linspace(0, 10, 30), 0.3 * np.sin(np.linspace(0, 6, 30))])
    circles = [(5.0, 2.0, 1.0), (2.0, -2.0, 0.7)]
    world = World((-1.0, -4.0, 11.0, 4.0), tuple(Circle((x, y), r) for x, y, r in circles))
    cert = certify_polyline(path, world, 0.3)
    ref = _exact_polyline_circle(path, circles)
    assert cert.feasible
    assert cert.min_clearance == pytest.approx(ref, abs=1e-12)
    assert not certify_polyline(path, world, ref + 1e-6).feasible
    assert certify_polyline(path, world, ref - 1e-6).feasible


def test_polyline_crossing_polygon_corner_rejected():
    sq = Polygon(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)))
    world = World((-5.0, -5.0, 5.0, 5.0), (sq,))
    path = np.array([[1.0, 3.0 - 1e-3], [3.3, 0.7 - 1e-3]])  # cuts the corner (2, 2)
    cert = certify_polyline(path, world)
    assert not cert.feasible and cert.min_clearance < 0
    ok = certify_polyline(np.array([[1.0, 3.1], [3.1, 1.0]]), world)
    assert ok.feasible and ok.min_clearance == pytest.approx(0.1 / np.sqrt(2), abs=1e-12)


def test_polyline_bounds_and_degenerate():
    world = World((0.0, 0.0, 10.0, 10.0), ())
    assert not certify_polyline(np.array([[1.0, 1.0], [11.0, 1.0]]), world).bounds_ok
    assert certify_polyline(np.array([[1.0, 1.0], [9.0, 1.0]]), world).feasible
    assert not certify_polyline(np.array([[1.0, 1.0]]), world).feasible
    assert not certify_polyline(np.array([[1.0, 1.0], [np.nan, 1.0]]), world).feasible


def test_menger_curvature_on_circle():
    R = 2.0
    ang = np.linspace(0, 2.0, 25)
    path = np.column_stack([R * np.cos(ang), R * np.sin(ang)])
    np.testing.assert_allclose(menger_curvature(path), 1 / R, rtol=1e-12)
    np.testing.assert_allclose(menger_curvature(np.array([[0, 0], [1, 1], [2, 2.0]])), 0.0)
    world = World((-3.0, -3.0, 3.0, 3.0), ())
    # a polyline turns abruptly at every vertex: whatever circle its vertices lie on, its own
    # curvature is unbounded there, so no curvature bound holds (the false claim of issue #14)
    for kmax in (0.6, 0.4, 1e6):
        bad = certify_polyline(path, world, max_curvature=kmax)
        assert not bad.feasible and bad.curvature_ok is False and bad.max_curvature == np.inf
        assert "unbounded" in bad.message
    # a straight polyline (collinear vertices, exact zero turn) has curvature 0 everywhere
    straight = np.array([[-2.0, -1.0], [0.0, 0.0], [2.0, 1.0]])
    ok = certify_polyline(straight, world, max_curvature=0.1)
    assert ok.feasible and ok.curvature_ok is True
    # without a bound the turning polyline is fine
    assert certify_polyline(path, world).feasible


def test_rrtstar_polyline_with_curvature_bound_is_never_feasible():
    """The false claim of issue #14: RRT*'s polylines turn at their vertices, so with a curvature
    bound they must come back not feasible, however gentle the circle through three vertices."""
    from hybridplan.certified_result import certified_result
    from hybridplan.scenario import Scenario

    scen = Scenario("gentle", World((0.0, 0.0, 10.0, 10.0), ()), (1.0, 1.0), (9.0, 2.0), max_curvature=2.0)
    # three distant vertices: the Menger curvature is tiny, but the vertex turns by ~20 degrees
    res = certified_result(scen, "rrtstar", path=np.array([[1.0, 1.0], [5.0, 2.5], [9.0, 2.0]]))
    assert not res.feasible and "unbounded" in res.message


def test_uncertified_result_is_never_feasible():
    """A stage whose certificate nothing needed is reported as unchecked, even for a free curve."""
    from hybridplan.certified_result import certified_result, uncertified_result
    from hybridplan.result import Status
    from hybridplan.scenario import Scenario

    world = World((-1.0, -5.0, 11.0, 5.0), (Polygon(((4.0, 1.0), (6.0, 1.0), (5.0, 3.0))),))
    scen = Scenario(name="line", world=world, start=(0.0, 0.0), goal=(10.0, 0.0))
    curve = _line_curve(3)
    checked = certified_result(scen, "pso", curve=curve)
    assert checked.feasible  # the curve is free: only the missing certificate makes the difference
    res = uncertified_result(scen, "pso", curve=curve, message="PSO stopped")
    assert not res.feasible and res.status == Status.APPROXIMATE and res.certificate is None
    assert "not certified" in res.message
    assert res.length == pytest.approx(checked.length) and len(res.path) >= 200
    np.testing.assert_array_equal(res.path[[0, -1]], [scen.start, scen.goal])
