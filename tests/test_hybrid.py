"""Tests of the composite methods ``hybrid``, ``refine`` and ``graph+refine``."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import hybridplan.methods.refine as H
from hybridplan.curves import BSplineCurve
from hybridplan.datasets.builtin import load_builtin, random_scenario
from hybridplan.certify import certify_curve
from hybridplan.errors import OptionsError
from hybridplan.planner import plan
from hybridplan.result import Status
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World

BUILTINS = ["yarpiz", "seed-env1", "seed-env2", "seed-env3"]
TIMINGS = ("graph", "corridor", "certify", "total")
METRICS = ("ipopt_iterations", "qp_iterations", "n_control_points", "route", "corridor_status")
ALWAYS = {"global_search": "always"}


@pytest.mark.parametrize("name", BUILTINS)
def test_hybrid_builtin_certified_and_not_longer_than_pso(name):
    res = plan(name, "hybrid", seed=1, options=ALWAYS)
    assert res.feasible and res.status == Status.SOLVED, res.message
    cert = certify_curve(res.curve, load_builtin(name).world)
    assert cert.feasible and cert.proof == "convex hull"  # feasible by construction
    pso = res.stages["pso"]
    assert pso.method == "pso" and res.stages["refine"].method == "corridor"
    if pso.feasible:
        assert res.length <= pso.length + 1e-9
    for k in TIMINGS + ("pso",):
        assert k in res.timings
    for k in METRICS:
        assert k in res.metrics
    assert res.metrics["gap_pct"] < 0.3


@pytest.mark.parametrize("name", BUILTINS)
def test_global_search_skipped_where_the_exact_route_settles_the_plan(name):
    """By default the PSO runs only where it can change the plan: on these worlds the refined exact
    route wins whether it runs or not, so skipping it gives the same curve, independent of the seed."""
    lazy = plan(name, "hybrid", seed=1)
    always = plan(name, "hybrid", seed=1, options=ALWAYS)
    assert lazy.feasible and "pso" not in lazy.stages and "pso" not in lazy.timings
    assert lazy.metrics["pso_length"] is None and lazy.metrics["route"] == "exact"
    assert "PSO not needed" in lazy.message
    np.testing.assert_array_equal(lazy.curve.control_points, always.curve.control_points)
    np.testing.assert_array_equal(plan(name, "hybrid", seed=5).curve.control_points, lazy.curve.control_points)
    for k in TIMINGS:
        assert k in lazy.timings


def test_global_search_runs_where_it_can_change_the_plan():
    """With a curvature bound the PSO's class is tried too, so the search runs."""
    res = plan(load_builtin("seed-env1").replace(max_curvature=2.0), "hybrid", seed=0)
    assert "pso" in res.stages and "pso" in res.timings and res.metrics["pso_length"] is not None


def test_unreachable_needs_no_global_search():
    wall = Polygon(((4.0, -1.0), (6.0, -1.0), (6.0, 11.0), (4.0, 11.0)))
    walled = Scenario(name="walled", world=World(bounds=(0, 0, 10, 10), obstacles=(wall,)), start=(1, 5), goal=(9, 5))
    res = plan(walled, "hybrid", seed=0)
    assert res.status == Status.INFEASIBLE and not res.feasible, res.message
    assert "unreachable" in res.message and "pso" not in res.stages


@pytest.mark.parametrize("seed", [0, 1])
def test_hybrid_random_world(seed):
    scen = random_scenario(25, seed=seed, radius_range=(2.0, 5.0))
    res = plan(scen, "hybrid", seed=seed, options=ALWAYS)
    assert res.feasible, res.message
    if res.stages["pso"].feasible:
        assert res.length <= res.stages["pso"].length + 1e-9


def test_same_seed_same_result():
    a = plan("seed-env2", "hybrid", seed=7)
    b = plan("seed-env2", "hybrid", seed=7)
    np.testing.assert_array_equal(a.curve.control_points, b.curve.control_points)
    assert a.length == b.length and a.feasible == b.feasible
    assert a.metrics["qp_iterations"] == b.metrics["qp_iterations"]


@pytest.mark.slow  # every refinement round fails before INFEASIBLE is proved: seconds
def test_walled_off_goal_infeasible():
    wall = tuple(Circle((10.0, float(y)), 0.8) for y in range(0, 21))
    scen = Scenario("walled", World((0.0, 0.0, 20.0, 20.0), wall), (3.0, 10.0), (17.0, 10.0))
    for method, kw in (("hybrid", {"seed": 0}), ("refine", {}), ("graph+refine", {})):
        res = plan(scen, method, optimality_gap=False, **kw)
        assert not res.feasible, method
        assert res.status != Status.SOLVED
        if method == "graph+refine" or _has_oracle():
            # with the exact oracle available, "no path exists" is proved and reported as such
            assert res.status == Status.INFEASIBLE, (method, res.status, res.message)


def _has_oracle() -> bool:
    try:
        import hybridplan.search.oracle  # noqa: F401
    except ImportError:
        return False
    return True


def test_single_disk_gap_closed_form():
    r, d = 2.0, 8.0
    scen = Scenario("disk", World((0.0, 0.0, 20.0, 20.0), (Circle((10.0, 10.0), r),)), (2.0, 10.0), (18.0, 10.0))
    exact = 2.0 * math.sqrt(d * d - r * r) + r * (math.pi - 2.0 * math.acos(r / d))
    res = plan(scen, "hybrid", seed=0)
    assert res.feasible
    assert 0.0 <= 100.0 * (res.length / exact - 1.0) < 1.0
    if res.metrics.get("optimal_length") is not None:
        assert res.metrics["optimal_length"] == pytest.approx(exact, rel=1e-9)


def test_refine_method_default_and_given_initial():
    scen = load_builtin("seed-env1")
    res = plan(scen, "refine")
    assert res.feasible, res.message
    cps = [(5.0, 5.0), (6.0, 9.0), (11.0, 14.0), (15.0, 15.0)]
    res2 = plan(scen, "refine", options={"initial_control_points": cps})
    assert res2.feasible
    assert res2.options["initial_control_points"] == tuple(cps)
    assert res2.seed is None


def test_graph_refine_close_to_oracle():
    pytest.importorskip("hybridplan.search.oracle")
    res = plan("seed-env2", "graph+refine")
    assert res.feasible, res.message
    assert res.metrics["gap_pct"] < 1.0
    assert "graph" in res.stages


def test_curvature_bounded_hybrid():
    scen = load_builtin("seed-env3").replace(max_curvature=0.7)
    res = plan(scen, "hybrid", seed=2)
    assert res.feasible, res.message
    assert res.certificate.max_curvature <= 0.7
    u = np.linspace(0.0, 1.0, 20001)
    assert np.nanmax(np.abs(res.curve.curvature(u))) <= 0.7


def test_multistart_never_worse_and_distinct_classes():
    from hybridplan.methods.swarm import search

    scen = load_builtin("yarpiz")
    one = plan(scen, "hybrid", seed=3, options={"multistart": 1})
    three = plan(scen, "hybrid", seed=3, options={"multistart": 3})
    assert three.feasible
    assert three.length <= one.length + 1e-9
    s = search(scen, seed=3)
    cands = H.distinct_candidates(s, scen, 4)
    sample = s.family.sample_matrix(200)
    sigs = [H.homotopy_signature(sample @ c, scen) for c in cands]
    assert len(set(sigs)) == len(sigs)
    np.testing.assert_array_equal(cands[0], s.best_points)


def test_homotopy_signature_sides_of_disk():
    scen = Scenario("disk", World((0.0, 0.0, 20.0, 20.0), (Circle((10.0, 10.0), 2.0),)), (2.0, 10.0), (18.0, 10.0))
    above = np.array([[2, 10], [10, 13], [18, 10]], dtype=float)
    below = np.array([[2, 10], [10, 7], [18, 10]], dtype=float)
    above2 = np.array([[2, 10], [6, 14], [14, 14], [18, 10]], dtype=float)
    assert H.homotopy_signature(above, scen) != H.homotopy_signature(below, scen)
    assert H.homotopy_signature(above, scen) == H.homotopy_signature(above2, scen)


def _broken_corridor(scenario, route, options=None, *, deadline=None, degree=3, hold_ends=(False, False)):
    """A corridor refinement that 'fails': the straight line start -> goal, through the obstacles."""
    from hybridplan.search.corridor_refine import CorridorOutcome

    line = BSplineCurve.clamped(np.array([scenario.start, scenario.goal]), 1)
    return CorridorOutcome(line, 0, "qp_failed", "pretend failure", 0.0, [], 2)


def test_fallback_to_pso_when_refinement_not_certified(monkeypatch):
    import hybridplan.methods.hybrid as HM

    monkeypatch.setattr(HM, "corridor_refine", _broken_corridor)
    res = plan("seed-env1", "hybrid", seed=1)
    pso = res.stages["pso"]
    assert pso.feasible  # the seed method solves env1
    assert res.feasible
    np.testing.assert_array_equal(res.curve.control_points, pso.curve.control_points)
    assert "returning the certified PSO path" in res.message


def test_fallback_to_exact_route_when_nothing_smooth_is_certified(monkeypatch):
    """No dead end: with neither a refined curve nor the PSO path certified, the certified exact
    tangent-graph route (G1) comes back, and the message says which it is."""
    import hybridplan.methods.hybrid as HM

    monkeypatch.setattr(HM, "corridor_refine", _broken_corridor)
    scen = random_scenario(300, seed=1)  # three free PSO points cannot thread 300 circles
    res = plan(scen, "hybrid", seed=0, options={"pso": {"pso": {"max_iter": 5}}})
    assert not res.stages["pso"].feasible
    assert res.feasible and res.curve is None
    assert "exact tangent-graph route" in res.message
    assert res.metrics["route"] == "exact-polyline"
    assert res.metrics["gap_pct"] < 0.01


def test_pso_path_kept_when_every_refined_route_is_longer(monkeypatch):
    import hybridplan.methods.hybrid as HM

    real = HM.corridor_refine

    def detour(scenario, route, options=None, *, deadline=None, degree=3, hold_ends=(False, False)):
        # refine a certified detour far above the obstacles instead of the route
        up = np.array([scenario.start, [scenario.start[0], 19.5], [scenario.goal[0], 19.5], scenario.goal])
        return real(scenario, up, options, deadline=deadline, degree=degree, hold_ends=hold_ends)

    monkeypatch.setattr(HM, "corridor_refine", detour)
    res = plan("seed-env1", "hybrid", seed=1)
    assert res.stages["pso"].feasible and res.feasible
    assert "longer than the certified PSO path" in res.message
    np.testing.assert_array_equal(res.curve.control_points, res.stages["pso"].curve.control_points)


def test_time_limit_honoured():
    scen = random_scenario(40, seed=3, radius_range=(2.0, 5.0))
    t0 = time.perf_counter()
    res = plan(scen, "hybrid", seed=0, time_limit=0.05, optimality_gap=False)
    elapsed = time.perf_counter() - t0
    # the PSO and IPOPT stop at the deadline; certification of the answer comes on top
    assert elapsed < 2.0
    assert res.status in (Status.SOLVED, Status.APPROXIMATE, Status.TIMEOUT)
    if res.feasible:
        assert certify_curve(res.curve, scen.world).feasible


@pytest.mark.parametrize(
    "opts,field",
    [({"multistart": 0}, "multistart"), ({"multistart": 1.5}, "multistart"), ({"bogus": 1}, "bogus"),
     ({"refine": {"k_nearest": -1}}, "k_nearest"), ({"refine": 3}, "refine"), ({"pso": {"n_free": -1}}, "n_free")],
)
def test_invalid_hybrid_options(opts, field):
    with pytest.raises(OptionsError) as e:
        plan("seed-env1", "hybrid", seed=0, options=opts)
    assert field in str(e.value)


def test_invalid_refine_method_options():
    with pytest.raises(OptionsError):
        H.RefineMethodOptions(initial_control_points=[[0, 0, 0]])
    with pytest.raises(OptionsError):
        H.RefineMethodOptions(initial_control_points=[[0, 0], [float("nan"), 1]])
    with pytest.raises(OptionsError):
        H.RefineMethodOptions(degree=0)


def test_hybrid_options_accept_dicts():
    o = H.HybridOptions(pso={"n_free": 4}, refine={"n_ctrl": 32}, multistart=2)
    assert o.pso.n_free == 4 and o.refine.n_ctrl == 32


def test_casadi_not_imported_by_package_import():
    import subprocess
    import sys

    code = "import sys, hybridplan, hybridplan.methods, hybridplan.methods.registry, hybridplan.search.refine; print('casadi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
