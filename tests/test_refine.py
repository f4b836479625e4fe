"""Tests of :mod:`hybridplan.search.refine`: the NLP refinement, its certificate-backed results and its cache
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridplan.datasets.builtin import load_builtin, random_scenario
from hybridplan.certify import certify_curve
from hybridplan.curves import BSplineCurve
from hybridplan.errors import OptionsError
from hybridplan.scenario import Scenario
from hybridplan.search import refine as R
from hybridplan.world import Circle, Polygon, World

BUILTINS = ["yarpiz", "seed-env1", "seed-env2", "seed-env3"]


def _pso_curve(scenario, seed=0):
    from hybridplan.methods.swarm import search

    s = search(scenario, seed=seed)
    return s.family.curve(s.best_points)


def _single_disk(r=2.0, d=8.0):
    """Start and goal ``d`` from a disk's centre, on opposite sides: closed-form shortest path."""
    world = World((0.0, 0.0, 20.0, 20.0), (Circle((10.0, 10.0), r),))
    scen = Scenario("single-disk", world, (10.0 - d, 10.0), (10.0 + d, 10.0))
    exact = 2.0 * math.sqrt(d * d - r * r) + r * (math.pi - 2.0 * math.acos(r / d))
    return scen, exact


def _dense_curvature(curve, n=20001):
    u = np.linspace(0.0, 1.0, n)
    return np.nanmax(np.abs(curve.curvature(u)))


# -- the core property: refined paths are certified, and never longer than a certified start --------


@pytest.mark.parametrize("name", BUILTINS)
def test_refined_builtin_is_certified_and_not_longer(name):
    scen = load_builtin(name)
    init = _pso_curve(scen)
    out = R.refine(scen, init)
    assert out.certified, out.message
    # independent check, not the outcome's own flag
    cert = certify_curve(out.curve, scen.world, scen.clearance, scen.max_curvature)
    assert cert.feasible
    assert out.ipopt_status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert out.n_control_points > len(init.control_points)  # finer than the PSO spline
    if certify_curve(init, scen.world, scen.clearance).feasible:
        assert out.length <= init.length + 1e-9
    np.testing.assert_allclose(out.curve.control_points[0], scen.start)
    np.testing.assert_allclose(out.curve.control_points[-1], scen.goal)


@pytest.mark.parametrize("n,seed", [(15, 0), (30, 1), (40, 2)])
def test_refined_random_world_is_certified(n, seed):
    scen = random_scenario(n, seed=seed, radius_range=(2.0, 5.0))
    init = _pso_curve(scen, seed=seed)
    out = R.refine(scen, init)
    assert out.certified, out.message
    assert certify_curve(out.curve, scen.world, scen.clearance).feasible
    # dense samples keep the clearance (certified means every point does)
    assert scen.world.clearance(out.curve.sample(5000)).min() >= scen.clearance
    if certify_curve(init, scen.world, scen.clearance).feasible:
        assert out.length <= init.length + 1e-9


def test_clearance_is_respected():
    base = load_builtin("seed-env1")
    scen = base.replace(clearance=0.3)
    out = R.refine(scen, _pso_curve(scen))
    assert out.certified, out.message
    assert out.certificate.min_clearance >= 0.3
    assert scen.world.clearance(out.curve.sample(5000)).min() >= 0.3


@pytest.mark.slow  # IPOPT with the curvature constraints: seconds
def test_curvature_bound_certified_and_dense():
    base = load_builtin("seed-env1")
    kmax = 0.8  # the obstacles have radius 0.8: hugging one would need curvature 1.25
    scen = base.replace(max_curvature=kmax)
    out = R.refine(scen, _pso_curve(scen))
    assert out.certified, out.message
    assert out.certificate.curvature_ok
    assert out.certificate.max_curvature <= kmax
    assert _dense_curvature(out.curve) <= kmax  # independently of the certificate
    # and the bound is not trivially slack: without it the path bends harder
    free = R.refine(base, _pso_curve(base))
    assert _dense_curvature(free.curve) > kmax


# -- the certificate is strict between samples ------------------------------------------------------


def test_certificate_rejects_curve_clipping_obstacle_between_samples():
    # a straight, constant-speed line from (0, 5) to (10, 5): samples at u = k/10 fall on x = k
    cp = np.column_stack([np.linspace(0.0, 10.0, 4), np.full(4, 5.0)])
    curve = BSplineCurve.clamped(cp, 3)
    world = World((0.0, 0.0, 10.0, 10.0), (Circle((4.5, 5.0), 0.3),))
    samples = curve.sample(11)
    np.testing.assert_allclose(samples[:, 0], np.arange(11.0), atol=1e-12)
    assert world.clearance(samples).min() > 0.19  # every sample is clear ...
    cert = certify_curve(curve, world)
    assert not cert.feasible and not cert.clearance_ok  # ... but the curve is not
    assert cert.min_clearance < 0


# -- infeasible problems are never reported feasible -------------------------------------------------


def _walled():
    wall = tuple(Circle((10.0, float(y)), 0.8) for y in range(0, 21))
    return Scenario("walled", World((0.0, 0.0, 20.0, 20.0), wall), (3.0, 10.0), (17.0, 10.0))


@pytest.mark.slow  # IPOPT fails every round before giving up: seconds
def test_walled_off_goal_is_not_certified():
    scen = _walled()
    out = R.refine(scen, np.array([scen.start, scen.goal]))
    assert not out.certified
    if out.curve is not None:
        assert not certify_curve(out.curve, scen.world).feasible


# -- the NLP cache ----------------------------------------------------------------------------------


def test_nlp_built_once_per_shape():
    opts = R.RefineOptions(n_ctrl=20, samples_per_ctrl=4, k_nearest=3)
    a = random_scenario(12, seed=11, radius_range=(2.0, 5.0))
    b = random_scenario(25, seed=12, radius_range=(2.0, 5.0))  # different world, same shape
    line = lambda s: np.array([s.start, s.goal])  # noqa: E731
    first = R.refine(a, line(a), opts)
    info1 = R.solver_cache_info()
    second = R.refine(b, line(b), opts)
    third = R.refine(a, line(a), opts)
    info2 = R.solver_cache_info()
    assert second.n_builds == 0 and third.n_builds == 0
    assert info2["builds"] == info1["builds"]
    assert info2["size"] == info1["size"]
    assert info2["hits"] >= info1["hits"] + 2
    assert second.timings["nlp_build"] == 0.0
    assert first.n_control_points == second.n_control_points == 20
    # deterministic: the same problem gives the same curve
    again = R.refine(a, line(a), opts)
    np.testing.assert_array_equal(again.curve.control_points, third.curve.control_points)


# -- optimality: closed form and oracle -------------------------------------------------------------


def test_gap_single_disk_closed_form():
    scen, exact = _single_disk()
    # an initial guess above the disk (the straight line runs through its centre)
    init = BSplineCurve.clamped(np.array([scen.start, (10.0, 13.5), scen.goal]), 2)
    out = R.refine(scen, init)
    assert out.certified, out.message
    gap = 100.0 * (out.length / exact - 1.0)
    assert 0.0 <= gap < 1.0, gap
    # and from the straight line through the centre (the warm start is repaired to one side)
    out2 = R.refine(scen, np.array([scen.start, scen.goal]))
    assert out2.certified
    assert 100.0 * (out2.length / exact - 1.0) < 1.0


def test_gap_to_oracle_on_builtin():
    oracle = pytest.importorskip("hybridplan.search.oracle")
    scen = load_builtin("seed-env1")
    orc = oracle.shortest_path(scen)
    assert orc.status == "solved"
    out = R.refine(scen, orc.path)
    assert out.certified
    assert out.length >= orc.length * (1 - 1e-6)  # the oracle is a lower bound
    assert 100.0 * (out.length / orc.length - 1.0) < 1.0


# -- polygons, headings, warm start --------------------------------------------------------------


def test_convex_pieces_cover_polygon():
    L = Polygon(((0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)))
    pieces = R.convex_pieces(L)
    assert len(pieces) == 4  # an ear-clipping triangulation of the hexagon
    area = sum(Polygon(tuple(map(tuple, p))).area for p in pieces)
    assert area == pytest.approx(L.area)
    square = Polygon(((0, 0), (1, 0), (1, 1), (0, 1)))
    assert len(R.convex_pieces(square)) == 1  # convex: kept whole


def test_polygon_world_is_certified():
    L = Polygon(((7, 6), (13, 6), (13, 8), (9, 8), (9, 14), (7, 14)))
    box = Polygon(((12, 11), (15, 11), (15, 13), (12, 13)))
    scen = Scenario("polys", World((0.0, 0.0, 20.0, 20.0), (L, box, Circle((5.0, 12.0), 1.0))), (3.0, 3.0), (17.0, 17.0))
    # a rough polyline around the L (the straight line cuts the L, and local refinement cannot
    # choose a side of a non-convex obstacle it starts inside: that is the global search's job)
    init = np.array([scen.start, (14.0, 5.0), (16.0, 9.0), scen.goal])
    out = R.refine(scen, init)
    assert out.certified, out.message
    assert scen.world.clearance(out.curve.sample(5000)).min() >= 0.0
    oracle = pytest.importorskip("hybridplan.search.oracle")
    orc = oracle.shortest_path(scen)
    assert out.length >= orc.length * (1 - 1e-6)
    assert 100.0 * (out.length / orc.length - 1.0) < 2.0


def test_start_heading():
    scen = load_builtin("seed-env1")
    out = R.refine(scen, _pso_curve(scen), R.RefineOptions(start_heading=0.0, goal_heading=math.pi / 2))
    assert out.certified, out.message
    d0 = out.curve(np.array([0.0]), 1)[0]
    d1 = out.curve(np.array([1.0]), 1)[0]
    assert abs(math.atan2(d0[1], d0[0])) < 1e-5
    assert abs(math.atan2(d1[1], d1[0]) - math.pi / 2) < 1e-5


def test_fit_curve_keeps_ends_and_shape():
    init = BSplineCurve.clamped(np.array([[0.0, 0.0], [3.0, 4.0], [6.0, -1.0], [9.0, 2.0]]), 3)
    cp = R.fit_curve(init, 24, 3, np.array([0.0, 0.0]), np.array([9.0, 2.0]))
    fit = BSplineCurve.clamped(cp, 3)
    np.testing.assert_allclose(cp[[0, -1]], [[0.0, 0.0], [9.0, 2.0]])
    dense = init.sample(4000)
    d = np.min(np.linalg.norm(fit.sample(400)[:, None] - dense[None], axis=2), axis=1)
    assert d.max() < 1e-2 * init.length
    assert fit.length == pytest.approx(init.length, rel=1e-3)


def test_time_limit_deadline_stops_ipopt():
    import time

    scen = random_scenario(60, seed=5, radius_range=(1.0, 3.0))
    t0 = time.perf_counter()
    out = R.refine(scen, np.array([scen.start, scen.goal]), R.RefineOptions(n_ctrl=48), deadline=t0 + 1e-4)
    assert time.perf_counter() - t0 < 5.0  # (an NLP build may be included)
    assert out.rounds <= 1


# -- options ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kw",
    [dict(k_nearest=0), dict(degree=1), dict(n_ctrl=3), dict(margin=-1.0), dict(bending_weight=float("nan")),
     dict(curvature_safety=1.5), dict(max_rounds=0), dict(samples_per_ctrl=True), dict(start_heading="north")],
)
def test_invalid_options_raise(kw):
    with pytest.raises(OptionsError) as e:
        R.RefineOptions(**kw)
    assert next(iter(kw)) in str(e.value)


def test_auto_n_ctrl_grows_with_obstacles_and_is_bucketed():
    few = random_scenario(5, seed=0)
    many = random_scenario(300, seed=0)
    line = lambda s: np.linspace(s.start, s.goal, 200)  # noqa: E731
    a = R.auto_n_ctrl(few, line(few))
    b = R.auto_n_ctrl(many, line(many))
    assert a in R.N_CTRL_BUCKETS and b in R.N_CTRL_BUCKETS
    assert b > a


def test_package_import_does_not_import_casadi():
    import subprocess
    import sys

    code = ("import sys, hybridplan.search.refine, hybridplan.search.refine.driver; "
            "print('casadi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
