"""Robustness: every bad input gets a clear error, every fault an honest status, nothing claimed that isn't true.

* a table of bad calls to the public entry points, each asserting the error type and that the
  message names the field;
* property-based tests (hypothesis) on random worlds and queries: a result marked feasible passes an
  independent check written here (exact segment distances and dense curve samples), every result has
  every key of the result format, and planning raises nothing but the documented errors;
* scale: huge (1e6) and tiny (1e-6) coordinates plan as well as unit ones.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

import hybridplan as hp
from hybridplan.errors import HybridPlanError, OptionsError, ScenarioError, UnknownMethodError
from hybridplan.curves import curve_family

REQUIRED_KEYS = {"scenario", "method", "feasible", "length", "path", "timings"}
CURVE_KEYS = {"control_points", "degree", "knots"}
FAST_PSO = {"pso": {"n_particles": 20, "max_iter": 30}}
NAN = float("nan")


def _yarpiz_dict(**changes):
    d = hp.load_builtin("yarpiz").to_dict()
    d.update(changes)
    return d


# ---------------------------------------------------------------------------------------------
# bad input: (label, call, error type, field named in the message)

BAD_CALLS = [
    ("unknown method", lambda: hp.plan("yarpiz", "astar"), UnknownMethodError, "method"),
    ("method not a string", lambda: hp.plan("yarpiz", 3), UnknownMethodError, "method"),
    ("unknown option", lambda: hp.plan("yarpiz", "pso", options={"n_particle": 5}), OptionsError, "n_particle"),
    ("unknown nested option", lambda: hp.plan("yarpiz", "pso", options={"pso": {"iters": 3}}), OptionsError, "pso.iters"),
    ("zero particles", lambda: hp.plan("yarpiz", "pso", options={"pso": {"n_particles": 0}}), OptionsError, "pso.n_particles"),
    ("float iterations", lambda: hp.plan("yarpiz", "pso", options={"pso": {"max_iter": 2.5}}), OptionsError, "pso.max_iter"),
    ("bool iterations", lambda: hp.plan("yarpiz", "pso", options={"pso": {"max_iter": True}}), OptionsError, "pso.max_iter"),
    ("unknown variant", lambda: hp.plan("yarpiz", "pso", options={"pso": {"variant": "ring"}}), OptionsError, "pso.variant"),
    ("damping above 1", lambda: hp.plan("yarpiz", "pso", options={"pso": {"inertia_damping": 1.5}}), OptionsError, "pso.inertia_damping"),
    ("nan c1", lambda: hp.plan("yarpiz", "pso", options={"pso": {"c1": NAN}}), OptionsError, "pso.c1"),
    ("zero velocity clamp", lambda: hp.plan("yarpiz", "pso", options={"pso": {"velocity_clamp": 0.0}}), OptionsError, "pso.velocity_clamp"),
    ("unknown curve", lambda: hp.plan("yarpiz", "pso", options={"curve": "nurbs"}), OptionsError, "curve"),
    ("negative n_free", lambda: hp.plan("yarpiz", "pso", options={"n_free": -1}), OptionsError, "n_free"),
    ("one sample", lambda: hp.plan("yarpiz", "pso", options={"n_samples": 1}), OptionsError, "n_samples"),
    ("nan beta", lambda: hp.plan("yarpiz", "pso", options={"beta": NAN}), OptionsError, "beta"),
    ("negative margin", lambda: hp.plan("yarpiz", "pso", options={"margin": -0.1}), OptionsError, "margin"),
    ("options a list", lambda: hp.plan("yarpiz", "pso", options=[1, 2]), OptionsError, "options"),
    ("pso options a string", lambda: hp.plan("yarpiz", "pso", options={"pso": "fast"}), OptionsError, "pso"),
    ("negative seed", lambda: hp.plan("yarpiz", "pso", seed=-1), OptionsError, "seed"),
    ("float seed", lambda: hp.plan("yarpiz", "pso", seed=1.5), OptionsError, "seed"),
    ("bool seed", lambda: hp.plan("yarpiz", "pso", seed=True), OptionsError, "seed"),
    ("string seed", lambda: hp.plan("yarpiz", "pso", seed="0"), OptionsError, "seed"),
    ("zero time limit", lambda: hp.plan("yarpiz", "pso", time_limit=0), OptionsError, "time_limit"),
    ("negative time limit", lambda: hp.plan("yarpiz", "pso", time_limit=-1.0), OptionsError, "time_limit"),
    ("nan time limit", lambda: hp.plan("yarpiz", "pso", time_limit=NAN), OptionsError, "time_limit"),
    ("infinite time limit", lambda: hp.plan("yarpiz", "pso", time_limit=math.inf), OptionsError, "time_limit"),
    ("string time limit", lambda: hp.plan("yarpiz", "pso", time_limit="1"), OptionsError, "time_limit"),
    ("callback not callable", lambda: hp.plan("yarpiz", "pso", callback=3), OptionsError, "callback"),
    ("unknown scenario name", lambda: hp.plan("nowhere", "pso"), ScenarioError, "scenario"),
    ("scenario of wrong type", lambda: hp.plan(42, "pso"), ScenarioError, "scenario"),
    ("missing scenario file", lambda: hp.plan("no/such/file.json", "pso"), ScenarioError, "scenario"),
    ("graph zero angle step", lambda: hp.plan("yarpiz", "graph", options={"max_angle_step": 0.0}), OptionsError, "max_angle_step"),
    ("graph unknown option", lambda: hp.plan("yarpiz", "graph", options={"step": 0.1}), OptionsError, "step"),
    ("ompl negative budget", lambda: hp.plan("yarpiz", "rrtstar", options={"time_limit": -1.0}), OptionsError, "time_limit"),
    ("ompl goal bias above 1", lambda: hp.plan("yarpiz", "rrtstar", options={"goal_bias": 2.0}), OptionsError, "goal_bias"),
    ("ompl unknown isolation", lambda: hp.plan("yarpiz", "rrtstar", options={"isolation": "thread"}), OptionsError, "isolation"),
    ("ompl unknown motion check", lambda: hp.plan("yarpiz", "bitstar", options={"motion_check": "fast"}), OptionsError, "motion_check"),
    ("ompl unknown option", lambda: hp.plan("yarpiz", "prmstar", options={"budget": 1.0}), OptionsError, "budget"),
    ("scenario dict NaN clearance", lambda: hp.plan(_yarpiz_dict(clearance=NAN), "pso"), ScenarioError, "clearance"),
    ("scenario dict huge clearance", lambda: hp.plan(_yarpiz_dict(clearance=1e6), "pso"), ScenarioError, "start"),
    ("scenario dict start equals goal", lambda: hp.plan(_yarpiz_dict(goal=[0.0, 0.0]), "pso"), ScenarioError, "goal"),
    ("scenario dict inverted bounds", lambda: hp.plan(_yarpiz_dict(bounds=[10, 10, -10, -10]), "pso"), ScenarioError, "bounds"),
    ("scenario dict zero radius", lambda: hp.plan(_yarpiz_dict(obstacles=[{"type": "circle", "center": [3, 3], "radius": 0}]), "pso"),
     ScenarioError, "obstacles[0].radius"),
    ("scenario dict self-intersecting polygon",
     lambda: hp.plan(_yarpiz_dict(obstacles=[{"type": "polygon", "vertices": [[2, 2], [3, 3], [3, 2], [2, 3]]}]), "pso"),
     ScenarioError, "obstacles[0].vertices"),
    ("random scenario negative count", lambda: hp.random_scenario(-1, seed=0), OptionsError, "n_circles"),
    ("random scenario bad radii", lambda: hp.random_scenario(3, seed=0, radius_range=(2.0, 1.0)), OptionsError, "radius_range"),
    ("curve family unknown kind", lambda: curve_family("nurbs", 5), OptionsError, "curve"),
    ("curve family one point", lambda: curve_family("bspline", 1), OptionsError, "n_points"),
    ("bspline wrong knot count", lambda: hp.BSplineCurve(np.zeros((4, 2)), 3, np.zeros(5)), OptionsError, "knots"),
    ("bspline 3-d control points", lambda: hp.BSplineCurve(np.zeros((4, 3)), 3, np.zeros(8)), OptionsError, "control_points"),
]


def _hybrid_cases():
    if "hybrid" not in hp.method_names():
        return []
    return [
        ("hybrid unknown option", lambda: hp.plan("yarpiz", "hybrid", options={"polish": True}), OptionsError, "polish"),
        ("hybrid zero multistart", lambda: hp.plan("yarpiz", "hybrid", options={"multistart": 0}), OptionsError, "multistart"),
        ("hybrid bad refine degree", lambda: hp.plan("yarpiz", "hybrid", options={"refine": {"degree": 0}}), OptionsError, "degree"),
        ("hybrid unknown refine option", lambda: hp.plan("yarpiz", "hybrid", options={"refine": {"speed": 1}}), OptionsError, "speed"),
    ]


ALL_BAD = BAD_CALLS + _hybrid_cases()


def test_table_has_at_least_40_cases():
    assert len(ALL_BAD) >= 40


@pytest.mark.parametrize("label,call,error,field", ALL_BAD, ids=[c[0] for c in ALL_BAD])
def test_bad_input_is_rejected_naming_the_field(label, call, error, field):
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, ValueError)
    assert field in str(info.value), f"{label}: message {str(info.value)!r} does not name {field!r}"


# ---------------------------------------------------------------------------------------------
# independent feasibility check, written here (no hybridplan geometry)

def _point_segment(p, a, b):
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _segments_cross(a, b, c, d):
    d1, d2 = _cross(b - a, c - a), _cross(b - a, d - a)
    d3, d4 = _cross(d - c, a - c), _cross(d - c, b - c)
    return (d1 * d2 <= 0) & (d3 * d4 <= 0)


def _inside(poly, p):
    x, y = p[..., 0], p[..., 1]
    inside = np.zeros(x.shape, dtype=bool)
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        crosses = ((y1 > y) != (y2 > y)) & (x < x1 + (y - y1) * (x2 - x1) / ((y2 - y1) if y2 != y1 else 1e-300))
        inside ^= crosses
    return inside


def independent_check(scenario: hp.Scenario, path: np.ndarray) -> tuple[bool, str]:
    """Exact segment distances of a polyline to every circle and polygon, bounds and endpoints."""
    path = np.asarray(path, dtype=float)
    a, b = path[:-1], path[1:]
    c = scenario.clearance
    x0, y0, x1, y1 = scenario.world.bounds
    if not (np.all(path[:, 0] >= x0) and np.all(path[:, 0] <= x1) and np.all(path[:, 1] >= y0) and np.all(path[:, 1] <= y1)):
        return False, "leaves the bounds"
    scale = max(scenario.world.size, np.abs(scenario.world.bounds).max())
    if np.linalg.norm(path[0] - scenario.start) > 1e-9 * scale or np.linalg.norm(path[-1] - scenario.goal) > 1e-9 * scale:
        return False, "does not join start and goal"
    for k, o in enumerate(scenario.world.obstacles):
        if isinstance(o, hp.Circle):
            d = _point_segment(np.asarray(o.center), a, b) - o.radius
            if d.min() < c:
                return False, f"segment within {d.min():.3g} of circle {k}"
        else:
            v = np.asarray(o.vertices, dtype=float)
            va, vb = v, np.roll(v, -1, axis=0)
            if np.any(_inside(v, path)):
                return False, f"vertex inside polygon {k}"
            A, B = a[:, None], b[:, None]
            if np.any(_segments_cross(A, B, va[None], vb[None])):
                return False, f"segment crosses polygon {k}"
            d = np.minimum.reduce([_point_segment(A, va[None], vb[None]), _point_segment(B, va[None], vb[None]),
                                   _point_segment(va[None], A, B), _point_segment(vb[None], A, B)])
            if d.min() < c:
                return False, f"segment within {d.min():.3g} of polygon {k}"
    return True, ""


def _dense_curve_ok(scenario, result) -> bool:
    """A certified curve also keeps the clearance on 20000 samples (a necessary condition)."""
    if result.curve is None:
        return True
    k = np.asarray(result.curve.knots)
    p = int(result.curve.degree)
    u = np.linspace(k[p], k[-p - 1], 20000)
    pts = BSpline(k, np.asarray(result.curve.control_points), p)(u)
    for o in scenario.world.obstacles:
        if isinstance(o, hp.Circle):
            if (np.linalg.norm(pts - np.asarray(o.center), axis=1) - o.radius).min() < scenario.clearance:
                return False
    return True


def _check_result(scenario, result):
    d = result.to_dict()
    assert REQUIRED_KEYS <= set(d)
    assert isinstance(d["feasible"], bool)
    assert isinstance(result.status, hp.Status)
    if result.curve is not None:
        assert CURVE_KEYS <= set(d)
    if result.feasible:
        assert result.status == hp.Status.SOLVED
        ok, why = independent_check(scenario, result.path)
        assert ok, f"{result.method} marked feasible but {why}"
        assert _dense_curve_ok(scenario, result)
        if len(result.path) and result.curve is not None:
            assert len(result.path) >= 200
    else:
        assert result.status != hp.Status.SOLVED


# ---------------------------------------------------------------------------------------------
# property-based: random worlds and queries

@st.composite
def worlds(draw):
    size = draw(st.sampled_from([1e-3, 1.0, 20.0, 1e4]))
    n = draw(st.integers(0, 7))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    obstacles = []
    for _ in range(n):
        obstacles.append({"type": "circle", "center": (rng.uniform(0.1, 0.9, 2) * size).tolist(),
                          "radius": float(rng.uniform(0.03, 0.15) * size)})
    for _ in range(draw(st.integers(0, 2))):
        c = rng.uniform(0.2, 0.8, 2) * size
        r = rng.uniform(0.03, 0.12) * size
        m = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0, 2 * np.pi, m))
        if np.max(np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]]))) > np.pi:  # keep it non-degenerate
            ang = np.linspace(0, 2 * np.pi, m, endpoint=False) + ang[0]
        verts = c + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        obstacles.append({"type": "polygon", "vertices": verts.tolist()})
    start = (rng.uniform(0.02, 0.3, 2) * size).tolist()
    goal = (rng.uniform(0.7, 0.98, 2) * size).tolist()
    clearance = draw(st.sampled_from([0.0, 0.01])) * size
    return {"name": "prop", "bounds": [0.0, 0.0, size, size], "start": start, "goal": goal,
            "obstacles": obstacles, "clearance": clearance}


def _scenario_or_none(d):
    try:
        return hp.Scenario.from_dict(d)
    except ScenarioError:
        return None  # a documented rejection (e.g. start drawn inside an obstacle)


PROPERTY_METHODS = [("pso", FAST_PSO), ("pso-bezier", FAST_PSO), ("graph", None)]


@pytest.mark.slow  # 25 plans of random worlds
@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.integers(0, 1000))
def test_nothing_claimed_that_isnt_true(d, seed):
    scenario = _scenario_or_none(d)
    if scenario is None:
        return
    for method, options in PROPERTY_METHODS:
        result = hp.plan(scenario, method, options=options, seed=seed)
        _check_result(scenario, result)


@pytest.mark.slow  # 6 hybrid plans of random worlds
@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.integers(0, 1000))
def test_nothing_claimed_that_isnt_true_hybrid(d, seed):
    if "hybrid" not in hp.method_names():
        pytest.skip("hybrid not registered")
    scenario = _scenario_or_none(d)
    if scenario is None:
        return
    result = hp.plan(scenario, "hybrid", options={"pso": FAST_PSO}, seed=seed)
    _check_result(scenario, result)
    for stage in result.stages.values():
        _check_result(scenario, stage)


@settings(max_examples=4, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.integers(0, 1000))
def test_nothing_claimed_that_isnt_true_ompl(d, seed):
    scenario = _scenario_or_none(d)
    if scenario is None:
        return
    result = hp.plan(scenario, "rrtconnect", options={"isolation": "none"}, seed=seed, time_limit=0.1)
    _check_result(scenario, result)


# ---------------------------------------------------------------------------------------------
# faults become statuses

def _walled_off():
    wall = [{"type": "circle", "center": [10.0, y], "radius": 0.8} for y in np.arange(0.0, 20.1, 1.0)]
    return hp.Scenario.from_dict({"name": "walled", "bounds": [0, 0, 20, 20], "start": [3.0, 10.0],
                                  "goal": [17.0, 10.0], "obstacles": wall})


@pytest.mark.parametrize("method", ["pso", "graph", "hybrid", "rrtconnect"])
def test_unreachable_goal_is_never_feasible(method):
    if method not in hp.method_names():
        pytest.skip(f"{method} not registered")
    options = {"pso": FAST_PSO} if method == "hybrid" else (FAST_PSO if method == "pso" else None)
    if method == "rrtconnect":
        options = {"isolation": "none"}
    result = hp.plan(_walled_off(), method, options=options, seed=0, time_limit=0.3)
    assert not result.feasible
    assert result.status != hp.Status.SOLVED
    assert REQUIRED_KEYS <= set(result.to_dict())
    if method == "graph":
        assert result.status == hp.Status.INFEASIBLE
        assert len(result.path) == 0


def test_time_limit_stops_pso_early():
    result = hp.plan("seed-env2", "pso", options={"pso": {"max_iter": 100000}}, seed=0, time_limit=0.2)
    assert result.metrics["iterations"] < 100000
    assert "time_limit" in result.message


# ---------------------------------------------------------------------------------------------
# scale: 1e6 and 1e-6

@pytest.mark.parametrize("factor", [1e-6, 1e6])
@pytest.mark.parametrize("method", ["pso", "graph", "hybrid"])
def test_huge_and_tiny_coordinates(factor, method):
    if method not in hp.method_names():
        pytest.skip(f"{method} not registered")
    base = hp.load_builtin("seed-env1")
    d = base.to_dict()
    d["name"] = f"seed-env1-x{factor:g}"
    d["bounds"] = [v * factor for v in d["bounds"]]
    d["start"] = [v * factor for v in d["start"]]
    d["goal"] = [v * factor for v in d["goal"]]
    d["obstacles"] = [{"type": "circle", "center": [v * factor for v in o["center"]], "radius": o["radius"] * factor}
                      for o in d["obstacles"]]
    scaled = hp.Scenario.from_dict(d)
    ref = hp.plan(base, method, seed=0)
    res = hp.plan(scaled, method, seed=0)
    _check_result(scaled, res)
    assert res.feasible == ref.feasible
    if res.feasible:
        assert res.length / factor == pytest.approx(ref.length, rel=2e-2)
