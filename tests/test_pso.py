"""PSO on known functions, its options, and the seed method end to end through ``hybridplan.plan``."""

import json
import sys

import numpy as np
import pytest
from scipy.interpolate import BSpline

import hybridplan as hp
from hybridplan.datasets.builtin import builtin_names, load_builtin
from hybridplan.errors import OptionsError
from hybridplan.search.pso import PSOOptions, _group_best, pso

CENTRE = np.array([1.0, -2.0, 0.5, 3.0])
LO, HI = -5.0 * np.ones(4), 5.0 * np.ones(4)


def sphere(x):
    return np.sum((x - CENTRE) ** 2, axis=1)


OPTS = PSOOptions(n_particles=30, max_iter=200)


@pytest.mark.parametrize("variant", ["gbest", "dms"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sphere_optimum_found(variant, seed):
    opts = PSOOptions(n_particles=30, max_iter=250, variant=variant)
    out = pso(sphere, LO, HI, opts, rng=np.random.default_rng(seed))
    assert out.fun < 1e-8
    np.testing.assert_allclose(out.x, CENTRE, atol=1e-4)
    assert out.fun == pytest.approx(float(sphere(out.x[None])[0]), abs=1e-15)
    assert out.nit == 250 and out.stop_reason == "max_iter"
    assert out.nfev == 30 * 251
    assert out.personal_best_x.shape == (30, 4) and out.personal_best_f.shape == (30,)
    np.testing.assert_allclose(out.personal_best_f, sphere(out.personal_best_x), atol=1e-12)
    assert out.fun == out.personal_best_f.min()


def test_shifted_sphere_in_asymmetric_box():
    lo, hi = np.array([10.0, -1.0]), np.array([30.0, 0.0])
    c = np.array([17.3, -0.25])
    out = pso(lambda x: np.sum(((x - c) / (hi - lo)) ** 2, axis=1), lo, hi, OPTS, rng=np.random.default_rng(5))
    assert np.all(np.abs(out.x - c) <= 1e-4 * (hi - lo))


def test_same_seed_same_outcome_and_different_seeds_differ():
    a = pso(sphere, LO, HI, OPTS, rng=np.random.default_rng(42))
    b = pso(sphere, LO, HI, OPTS, rng=np.random.default_rng(42))
    c = pso(sphere, LO, HI, OPTS, rng=np.random.default_rng(43))
    np.testing.assert_array_equal(a.x, b.x)
    assert a.best_cost_history == b.best_cost_history
    np.testing.assert_array_equal(a.personal_best_x, b.personal_best_x)
    assert a.best_cost_history != c.best_cost_history
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("variant", ["gbest", "dms"])
def test_history_non_increasing(variant):
    def rastrigin(x):
        return 10 * x.shape[1] + np.sum(x**2 - 10 * np.cos(2 * np.pi * x), axis=1)

    out = pso(rastrigin, LO, HI, PSOOptions(n_particles=20, max_iter=80, variant=variant), rng=np.random.default_rng(0))
    h = np.array(out.best_cost_history)
    assert len(h) == out.nit == 80
    assert np.all(np.diff(h) <= 0)
    assert h[-1] == out.fun


def test_target_cost_stops_early():
    target = 1e-3
    out = pso(sphere, LO, HI, PSOOptions(n_particles=30, max_iter=500, target_cost=target), rng=np.random.default_rng(1))
    assert out.stop_reason == "target_cost"
    assert out.fun <= target
    assert out.nit < 500
    assert len(out.best_cost_history) == out.nit
    assert out.best_cost_history[-2] > target  # stopped at the first iteration reaching it
    assert out.nfev == 30 * (out.nit + 1)


def test_stall_iterations_stops_early():
    calls = []

    def flat(x):
        calls.append(len(x))
        return np.zeros(len(x))

    out = pso(flat, LO, HI, PSOOptions(n_particles=10, max_iter=100, stall_iterations=7), rng=np.random.default_rng(0))
    assert out.stop_reason == "stall"
    assert out.nit == 7
    assert len(calls) == 8  # initial swarm + 7 iterations
    # on a sphere the swarm stalls once it has converged to machine precision
    out2 = pso(sphere, LO, HI, PSOOptions(n_particles=20, max_iter=5000, stall_iterations=10), rng=np.random.default_rng(0))
    assert out2.stop_reason == "stall"
    assert out2.nit < 5000
    h = out2.best_cost_history
    assert h[-1] >= h[-11] - 1e-12 * max(1.0, abs(h[-11])) - 1e-300  # no real improvement in the last 10
    assert out2.fun < 1e-8


def test_callback_stops():
    seen = []

    def cb(it, best):
        seen.append((it, best))
        return it == 4

    out = pso(sphere, LO, HI, OPTS, rng=np.random.default_rng(0), callback=cb)
    assert out.stop_reason == "callback" and out.nit == 4
    assert [s[0] for s in seen] == [1, 2, 3, 4]
    assert [s[1] for s in seen] == out.best_cost_history


def test_positions_stay_in_box():
    lo, hi = np.array([-1.0, 2.0, 0.0]), np.array([1.0, 3.0, 10.0])
    seen = []

    def linear(x):
        seen.append(x.copy())
        return x @ np.array([1.0, -1.0, 1.0])  # optimum at the corner (lo, hi, lo)

    out = pso(linear, lo, hi, PSOOptions(n_particles=15, max_iter=60), rng=np.random.default_rng(3))
    allx = np.concatenate(seen)
    assert allx.shape == (15 * 61, 3)
    assert np.all(allx >= lo) and np.all(allx <= hi)
    np.testing.assert_allclose(out.x, [-1.0, 3.0, 0.0], atol=1e-9)
    # particles were pushed against the faces (the minimum is on the boundary)
    assert np.any(allx[:, 0] == lo[0]) and np.any(allx[:, 1] == hi[1])


def test_velocity_clamp_limits_steps():
    seen = []

    def rec(x):
        seen.append(x.copy())
        return sphere(x)

    pso(rec, LO, HI, PSOOptions(n_particles=10, max_iter=20, velocity_clamp=0.05), rng=np.random.default_rng(0))
    steps = np.abs(np.diff(np.stack(seen), axis=0))
    assert steps.max() <= 0.05 * 10 + 1e-12


@pytest.mark.parametrize("variant", ["gbest", "dms"])
@pytest.mark.parametrize("objective", ["sphere", "corner", "nan", "ties"])
def test_compiled_update_is_the_numpy_update(variant, objective):
    # the compiled update moves every particle exactly as the NumPy one: velocities, the mirror
    # at the box's faces, personal bests (ties, NaN costs) and the global best, iteration by iteration
    lo, hi = np.array([-1.0, 2.0, 0.0, -3.0]), np.array([1.0, 3.0, 10.0, 3.0])
    funs = {
        "sphere": sphere,
        "corner": lambda x: x @ np.array([1.0, -1.0, 1.0, 0.5]),     # optimum on the faces
        "nan": lambda x: np.where(x[:, 0] > 0.5, np.nan, sphere(x)),  # some costs are NaN
        "ties": lambda x: np.floor(4.0 * sphere(x) / 100.0),         # many equal costs
    }
    runs = []
    for compiled in (False, True):
        seen = []

        def fun(x):
            seen.append(x.copy())
            return funs[objective](x)

        opts = PSOOptions(n_particles=17, max_iter=40, variant=variant, velocity_clamp=0.3)
        runs.append((pso(fun, lo, hi, opts, rng=np.random.default_rng(11), compiled=compiled), np.stack(seen)))
    (a, xa), (b, xb) = runs
    np.testing.assert_array_equal(xa, xb)
    np.testing.assert_array_equal(a.personal_best_x, b.personal_best_x)
    np.testing.assert_array_equal(a.personal_best_f, b.personal_best_f)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.best_cost_history == b.best_cost_history
    assert (a.nit, a.nfev, a.stop_reason) == (b.nit, b.nfev, b.stop_reason)
    if objective == "corner":
        assert np.any(xa == lo) and np.any(xa == hi)  # the mirror was exercised
    if objective == "nan":  # a NaN cost counts as inf: it neither wins nor stalls the swarm
        assert np.isfinite(a.fun) and a.x[0] <= 0.5 and np.isinf(a.personal_best_f).sum() < 17


def test_group_best_matches_bruteforce():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(2, 30))
        pbest_f = rng.integers(0, 5, size=n).astype(float)  # ties on purpose
        pbest_x = rng.normal(size=(n, 3))
        groups = rng.permutation(n) // 3
        got = _group_best(pbest_x, pbest_f, groups)
        for i in range(n):
            members = np.nonzero(groups == groups[i])[0]
            best = members[np.argmin(pbest_f[members])]  # first best by index
            np.testing.assert_array_equal(got[i], pbest_x[best])


BAD_OPTIONS = [
    ({"n_particles": 0}, "n_particles"),
    ({"n_particles": 2.5}, "n_particles"),
    ({"n_particles": True}, "n_particles"),
    ({"max_iter": 0}, "max_iter"),
    ({"inertia": -0.1}, "inertia"),
    ({"inertia": float("nan")}, "inertia"),
    ({"inertia_damping": 0.0}, "inertia_damping"),
    ({"inertia_damping": 1.5}, "inertia_damping"),
    ({"c1": -1.0}, "c1"),
    ({"c2": "1.5"}, "c2"),
    ({"velocity_clamp": 0.0}, "velocity_clamp"),
    ({"target_cost": float("inf")}, "target_cost"),
    ({"stall_iterations": 0}, "stall_iterations"),
    ({"variant": "ring"}, "variant"),
    ({"dms_swarm_size": 0}, "dms_swarm_size"),
    ({"dms_regroup_period": 0}, "dms_regroup_period"),
    ({"dms_global_fraction": 1.5}, "dms_global_fraction"),
]


@pytest.mark.parametrize("kw,field", BAD_OPTIONS, ids=[f for _, f in BAD_OPTIONS])
def test_invalid_pso_options(kw, field):
    with pytest.raises(OptionsError) as info:
        PSOOptions(**kw)
    assert info.value.field == field  # bare: the options object names its own field
    assert isinstance(info.value, ValueError)
    # through plan() too, before any work
    with pytest.raises(OptionsError) as info2:
        hp.plan("yarpiz", method="pso", seed=0, options={"pso": kw}, optimality_gap=False)
    assert info2.value.field == f"pso.pso.{field}"  # method, nested options, field


@pytest.mark.parametrize(
    "options,field",
    [
        ({"bogus": 1}, "pso.bogus"),
        ({"pso": {"bogus": 1}}, "pso.pso.bogus"),
        ({"n_free": -1}, "n_free"),
        ({"n_samples": 1}, "n_samples"),
        ({"curve": "nurbs"}, "curve"),
        ({"beta": -1.0}, "beta"),
        ({"margin": -0.1}, "margin"),
        ([1, 2], "options"),
    ],
)
def test_invalid_plan_options(options, field):
    with pytest.raises(OptionsError) as info:
        hp.plan("yarpiz", method="pso", seed=0, options=options, optimality_gap=False)
    assert field in str(info.value)


def test_invalid_seed_and_method():
    with pytest.raises(OptionsError, match="seed"):
        hp.plan("yarpiz", method="pso", seed=-1)
    with pytest.raises(OptionsError, match="seed"):
        hp.plan("yarpiz", method="pso", seed=1.5)
    with pytest.raises(OptionsError, match="time_limit"):
        hp.plan("yarpiz", method="pso", seed=0, time_limit=0)
    with pytest.raises(hp.UnknownMethodError, match="method"):
        hp.plan("yarpiz", method="no-such-method", seed=0)


# --------------------------------------------------------------------------------------------
# the seed method through hybridplan.plan

REQUIRED = ("scenario", "method", "feasible", "length", "path", "timings")
CURVE_KEYS = ("control_points", "degree", "knots")


def _seg_circle_distance(path, circles):
    """(n_segments, n_circles) exact distance from each segment to each circle surface."""
    a, b = path[:-1, None, :], path[1:, None, :]
    c = circles[None, :, :2]
    ab = b - a
    denom = np.sum(ab * ab, axis=-1)
    t = np.clip(np.sum((c - a) * ab, axis=-1) / np.where(denom > 0, denom, 1.0), 0, 1)
    q = a + t[..., None] * ab
    return np.linalg.norm(c - q, axis=-1) - circles[None, :, 2]


def _check_result(result, scen, method, seed):
    d = result.to_dict()
    json.dumps(d, allow_nan=False)  # plain JSON
    for k in REQUIRED + CURVE_KEYS + ("seed",):
        assert k in d, k
    assert d["scenario"] == scen.name and d["method"] == method and d["seed"] == seed
    assert isinstance(d["feasible"], bool) and d["feasible"] == result.feasible
    assert "total" in d["timings"] and d["timings"]["total"] >= 0
    path = np.asarray(d["path"])
    assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 200
    np.testing.assert_allclose(path[0], scen.start, atol=1e-12)
    np.testing.assert_allclose(path[-1], scen.goal, atol=1e-12)
    # the B-spline of the result reproduces the path (evenly spaced parameters over the domain)
    k = d["degree"]
    t = np.asarray(d["knots"])
    spl = BSpline(t, np.asarray(d["control_points"]), k)
    u = np.linspace(t[k], t[-k - 1], len(path))
    np.testing.assert_allclose(spl(u), path, atol=1e-9)
    # length is the curve's arc length, a little above the polyline's
    poly_len = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    assert d["length"] >= poly_len - 1e-9
    assert d["length"] == pytest.approx(poly_len, rel=1e-3)
    if result.feasible:
        circles = np.array([[o.center[0], o.center[1], o.radius] for o in scen.world.obstacles])
        assert _seg_circle_distance(path, circles).min() >= scen.clearance
        x0, y0, x1, y1 = scen.world.bounds
        assert np.all((path[:, 0] >= x0) & (path[:, 0] <= x1) & (path[:, 1] >= y0) & (path[:, 1] <= y1))
        # and the continuous curve, densely sampled, keeps the clearance too
        dense = spl(np.linspace(t[k], t[-k - 1], 20001))
        dd = np.hypot(dense[:, None, 0] - circles[:, 0], dense[:, None, 1] - circles[:, 1]) - circles[:, 2]
        assert dd.min() >= scen.clearance
        assert result.status == hp.Status.SOLVED
    return d


@pytest.mark.parametrize("name", [n if n == "yarpiz" else pytest.param(n, marks=pytest.mark.slow)
                                  for n in builtin_names()])
def test_pso_feasible_on_builtins_for_most_seeds(name):
    scen = load_builtin(name)
    feasible = 0
    for seed in range(10):
        r = hp.plan(name, method="pso", seed=seed, optimality_gap=False)
        _check_result(r, scen, "pso", seed)
        feasible += r.feasible
    assert feasible >= 7, f"{name}: only {feasible}/10 seeds feasible"


def test_pso_feasible_with_clearance():
    scen = load_builtin("yarpiz").replace(clearance=0.2, name="yarpiz-c")
    feasible = 0
    for seed in range(5):
        r = hp.plan(scen, method="pso", seed=seed, optimality_gap=False)
        _check_result(r, scen, "pso", seed)
        feasible += r.feasible
    assert feasible >= 3


@pytest.mark.parametrize("method", ["pso", "dms-pso", "pso-bezier"])
def test_compiled_and_numpy_plans_are_the_same(method):
    # the compiled loops (the default) and the NumPy kernels give the same plan, bit for bit
    scen = hp.family_scenario("nonconvex", 2)  # circles and nonconvex polygons
    a = hp.plan(scen, method=method, seed=5, optimality_gap=False)
    b = hp.plan(scen, method=method, seed=5, optimality_gap=False, options={"compiled": False})
    np.testing.assert_array_equal(a.path, b.path)
    assert a.history == b.history and a.metrics["cost"] == b.metrics["cost"]
    assert "numba" in sys.modules


def test_same_seed_same_result():
    a = hp.plan("seed-env2", method="pso", seed=3, optimality_gap=False)
    b = hp.plan("seed-env2", method="pso", seed=3, optimality_gap=False)
    c = hp.plan("seed-env2", method="pso", seed=4, optimality_gap=False)
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.curve.control_points, b.curve.control_points)
    assert a.length == b.length and a.history == b.history
    assert not np.array_equal(a.curve.control_points, c.curve.control_points)


def test_seed_recorded_when_drawn():
    r = hp.plan("yarpiz", method="pso", optimality_gap=False, options={"pso": {"max_iter": 5}})
    assert isinstance(r.seed, int)
    again = hp.plan("yarpiz", method="pso", seed=r.seed, optimality_gap=False, options={"pso": {"max_iter": 5}})
    np.testing.assert_array_equal(r.path, again.path)


@pytest.mark.parametrize("method", ["pso-bezier", "pso-spline", "dms-pso"])
def test_other_seed_methods(method):
    assert method in hp.method_names()
    scen = load_builtin("seed-env1")
    feasible = 0
    for seed in (0, 1, 2):
        r = hp.plan("seed-env1", method=method, seed=seed, optimality_gap=False)
        _check_result(r, scen, method, seed)
        feasible += r.feasible
    assert feasible >= 1


def test_history_and_metrics_of_pso_result():
    r = hp.plan("yarpiz", method="pso", seed=0, optimality_gap=False)
    h = r.history["best_cost"]
    assert len(h) == 100  # the seed's max_iter
    assert np.all(np.diff(h) <= 0)
    assert r.metrics["iterations"] == 100
    assert r.metrics["evaluations"] == 50 * 101
    assert r.metrics["cost"] >= r.metrics["sampled_length"]
    # the straight line is blocked: the result is longer than it
    assert r.length > np.hypot(4, 6)


def test_optimality_gap_metrics():
    r = hp.plan("yarpiz", method="pso", seed=0)
    opt = r.metrics["optimal_length"]
    assert opt is not None and np.hypot(4, 6) < opt <= r.length + 1e-9
    assert r.metrics["gap_pct"] == pytest.approx(100 * (r.length / opt - 1))


def test_infeasible_result_keeps_every_key():
    # a one-iteration swarm of two particles: its best path on seed-env2 (seed 0) collides
    scen = load_builtin("seed-env2")
    r = hp.plan(scen, method="pso", seed=0, options={"pso": {"n_particles": 2, "max_iter": 1}}, optimality_gap=False)
    assert not r.feasible and r.status == hp.Status.APPROXIMATE
    d = _check_result(r, scen, "pso", 0)
    assert d["feasible"] is False
    # the verdict is justified: the path really enters an obstacle
    circles = np.array([[o.center[0], o.center[1], o.radius] for o in scen.world.obstacles])
    assert _seg_circle_distance(np.asarray(d["path"]), circles).min() < 0


def test_time_limit_stops_the_swarm():
    r = hp.plan("yarpiz", method="pso", seed=0, time_limit=1e-6, optimality_gap=False)
    assert r.metrics["iterations"] == 1
    assert "time_limit" in r.message
    _check_result(r, load_builtin("yarpiz"), "pso", 0)


def _seg_seg_distance(p, q, a, b):
    """Distance between segments [p_i, q_i] (m, 2) and one segment [a, b], 0 where they cross."""

    def psd(x, s, e):
        se = e - s
        t = np.clip(np.sum((x - s) * se, -1) / np.maximum(np.sum(se * se, -1), 1e-300), 0, 1)
        return np.linalg.norm(x - (s + t[..., None] * se), axis=-1)

    def orient(u, v, w):
        return np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0]))

    a = np.broadcast_to(a, p.shape)
    b = np.broadcast_to(b, p.shape)
    cross = (orient(p, q, a) * orient(p, q, b) < 0) & (orient(a, b, p) * orient(a, b, q) < 0)
    d = np.minimum(np.minimum(psd(p, a, b), psd(q, a, b)), np.minimum(psd(a, p, q), psd(b, p, q)))
    return np.where(cross, 0.0, d)


def test_pso_on_world_with_polygons_and_clearance():
    from matplotlib.path import Path

    d = {
        "name": "poly",
        "bounds": [0.0, 0.0, 10.0, 10.0],
        "start": [1.0, 1.0],
        "goal": [9.0, 9.0],
        "obstacles": [
            {"type": "polygon", "vertices": [[3.0, 3.0], [7.0, 3.5], [6.5, 7.0], [4.5, 5.0], [3.2, 6.8]]},
            {"type": "circle", "center": [7.5, 8.0], "radius": 0.6},
        ],
        "clearance": 0.25,
    }
    scen = hp.Scenario.from_dict(d)
    verts = np.asarray(d["obstacles"][0]["vertices"])
    n_feasible = 0
    for seed in range(4):
        r = hp.plan(scen, method="pso", seed=seed, optimality_gap=False)
        res = r.to_dict()
        path = np.asarray(res["path"])
        assert len(path) >= 200
        if not r.feasible:
            continue
        n_feasible += 1
        assert not Path(verts).contains_points(path).any()
        p, q = path[:-1], path[1:]
        dmin = min(_seg_seg_distance(p, q, verts[i], verts[(i + 1) % len(verts)]).min() for i in range(len(verts)))
        assert dmin >= scen.clearance
        c = np.array([[7.5, 8.0, 0.6]])
        assert _seg_circle_distance(path, c).min() >= scen.clearance
    assert n_feasible >= 2


@pytest.mark.parametrize("stop", [{}, {"stall_iterations": 4}, {"target_cost": "first-best"}])
def test_one_compiled_loop_is_the_python_loop(stop, monkeypatch):
    # with a compiled seed cost and no callback, the global-best swarm runs in one compiled loop
    # (pso_step.gbest_loop): the same swarm, bests, history, stop and evaluations as the Python
    # loop, and the generator left where the Python loop leaves it, also when the swarm stops early
    from hybridplan.curves import curve_family
    from hybridplan.search import pso_step
    from hybridplan.search.cost import SwarmCost

    scen = hp.family_scenario("nonconvex", 1)  # circles and nonconvex polygons
    fam = curve_family("bspline", 5, 3)
    f = SwarmCost(scen.world, fam.sample_matrix(100), scen.start, scen.goal, 0.05, 100.0)
    x0, y0, x1, y1 = scen.world.bounds
    lo, hi = np.tile([x0, y0], 3), np.tile([x1, y1], 3)
    opts = {k: v for k, v in stop.items() if k != "target_cost"}
    if "target_cost" in stop:  # a target met part-way: the best cost after 10 iterations
        first = pso(f, lo, hi, PSOOptions(max_iter=10), rng=np.random.default_rng(3))
        opts["target_cost"] = first.fun
    calls = []
    real = pso_step.gbest_loop
    monkeypatch.setattr(pso_step, "gbest_loop", lambda *a: calls.append(1) or real(*a))
    runs = []
    for compiled in (True, False):
        f.compiled = compiled  # False: the NumPy kernels and the Python loop
        rng = np.random.default_rng(3)
        out = pso(f, lo, hi, PSOOptions(**opts), rng=rng, compiled=compiled)
        runs.append((out, rng.random(4)))
    (a, ra), (b, rb) = runs
    assert calls == [1]
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.personal_best_x, b.personal_best_x)
    np.testing.assert_array_equal(a.personal_best_f, b.personal_best_f)
    assert a.fun == b.fun and a.best_cost_history == b.best_cost_history
    assert (a.nit, a.nfev, a.stop_reason) == (b.nit, b.nfev, b.stop_reason)
    np.testing.assert_array_equal(ra, rb)
    expected = {"stall_iterations": "stall", "target_cost": "target_cost"}.get(next(iter(stop), None), "max_iter")
    assert a.stop_reason == expected and (a.nit < 100) == (expected != "max_iter")


def test_swarm_samples_are_summed_in_a_fixed_order():
    # on worlds without grids SwarmCost.samples sums the free points' terms in turn, then the ends'
    # share (no matrix product, whose order and fused multiply-adds depend on the BLAS build)
    from hybridplan.curves import curve_family
    from hybridplan.search.cost import SwarmCost

    scen = load_builtin("seed-env2")
    S = curve_family("bspline", 6, 3).sample_matrix(60)
    f = SwarmCost(scen.world, S, scen.start, scen.goal, 0.0, 100.0)
    x = np.random.default_rng(0).uniform(0, 20, (7, 8))
    xy = f.samples(x)
    for p in range(7):
        for i in range(60):
            for c in range(2):
                s = x[p, c] * S[i, 1]
                for k in range(1, 4):
                    s = s + x[p, 2 * k + c] * S[i, k + 1]
                s = s + (S[i, 0] * scen.start[c] + S[i, 5] * scen.goal[c])
                assert xy[c, p, i] == s
