"""Tests of the OMPL baselines (``hybridplan.methods.ompl``).

Budgets are 0.2-0.4 s so the whole file runs in well under a minute. Feasibility claims are checked
here independently of the project's certifier (exact segment distances written in this file).
Tests that start a child interpreter per plan (the default isolation) are marked ``slow``; the quick
loop (``pytest -m "not slow"``) covers every planner in-process.
"""

from __future__ import annotations

import multiprocessing as mp
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

pytest.importorskip("ompl")

import hybridplan.methods.ompl as ompl_module  # noqa: E402
from hybridplan.certified_result import certified_result  # noqa: E402
from hybridplan.methods.ompl import PLANNERS, OMPLOptions  # noqa: E402
from hybridplan.errors import OptionsError  # noqa: E402
from hybridplan.planner import plan  # noqa: E402
from hybridplan.methods.registry import method_names  # noqa: E402
from hybridplan.result import Status  # noqa: E402
from hybridplan.scenario import Scenario  # noqa: E402
from hybridplan.world import Circle, Polygon, World  # noqa: E402

ALL = sorted(PLANNERS)
ANYTIME = [p for p in ALL if PLANNERS[p][1]]
BUDGET = 0.3
#: budget of the tests that need a path found (not only the limit honoured)
SOLVE_BUDGET = 1.0


# -- scenarios ---------------------------------------------------------------------------------


def circles_scenario() -> Scenario:
    circles = tuple(Circle((c, c), 0.8) for c in (7.0, 8.8, 10.0, 11.2, 13.0))
    return Scenario("diag-circles", World((0.0, 0.0, 20.0, 20.0), circles), (5.0, 5.0), (15.0, 15.0), clearance=0.1)


def polygon_scenario() -> Scenario:
    wall = Polygon(((6.0, 9.0), (14.0, 9.0), (14.0, 11.0), (6.0, 11.0)))
    obstacles = (wall, Circle((12.0, 14.0), 1.0), Circle((8.0, 6.0), 1.0))
    return Scenario("polygon", World((0.0, 0.0, 20.0, 20.0), obstacles), (5.0, 5.0), (15.0, 15.0), clearance=0.2)


def walled_scenario() -> Scenario:
    """A wall 0.04 m thick across the whole world: no path exists, but a coarse check clips it."""
    wall = Polygon(((0.0, 9.98), (20.0, 9.98), (20.0, 10.02), (0.0, 10.02)))
    return Scenario("walled", World((0.0, 0.0, 20.0, 20.0), (wall,)), (5.0, 5.0), (15.0, 15.0))


# -- an independent exact checker ----------------------------------------------------------------


def _pt_seg(p, a, b):
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * ab)))


def _cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def _seg_seg(a, b, c, d):
    d1, d2 = _cross(b - a, c - a), _cross(b - a, d - a)
    d3, d4 = _cross(d - c, a - c), _cross(d - c, b - c)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return -1.0  # a proper crossing of a polygon edge enters the polygon
    return min(_pt_seg(a, c, d), _pt_seg(b, c, d), _pt_seg(c, a, b), _pt_seg(d, a, b))


def _inside(p, verts):
    inside = False
    n = len(verts)
    for i in range(n):
        (x1, y1), (x2, y2) = verts[i], verts[(i + 1) % n]
        if (y1 > p[1]) != (y2 > p[1]) and p[0] < x1 + (p[1] - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def independent_clearance(path: np.ndarray, scenario: Scenario) -> float:
    """Minimum distance of a polyline to every obstacle (-1 if it enters a polygon), in plain loops."""
    best = np.inf
    for a, b in zip(path[:-1], path[1:]):
        for ob in scenario.world.obstacles:
            if isinstance(ob, Circle):
                best = min(best, _pt_seg(np.asarray(ob.center), a, b) - ob.radius)
            else:
                v = np.asarray(ob.vertices, dtype=float)
                if _inside(a, v) or _inside(b, v):
                    return -1.0
                d = min(_seg_seg(a, b, v[i], v[(i + 1) % len(v)]) for i in range(len(v)))
                best = min(best, d)
    return best


def assert_honest(res, scenario: Scenario) -> None:
    """Feasible implies an independent exact check; otherwise an honest status with no path."""
    if res.feasible:
        assert res.status == Status.SOLVED
        path = res.path
        assert path.shape[1] == 2 and len(path) >= 2
        assert tuple(path[0]) == scenario.start and tuple(path[-1]) == scenario.goal
        x0, y0, x1, y1 = scenario.world.bounds
        assert np.all((path[:, 0] >= x0) & (path[:, 0] <= x1) & (path[:, 1] >= y0) & (path[:, 1] <= y1))
        assert independent_clearance(path, scenario) >= scenario.clearance
        # the straight line is blocked in both scenarios, so a feasible path is longer than it
        assert res.length > np.hypot(10.0, 10.0)
    else:
        assert res.status in (Status.TIMEOUT, Status.APPROXIMATE)
        if res.status == Status.TIMEOUT:
            assert len(res.path) == 0


# -- options -------------------------------------------------------------------------------------


def test_methods_registered():
    names = method_names()
    for m in ("rrtstar", "informed_rrtstar", "bitstar", "prmstar", "rrtconnect"):
        assert m in names


@pytest.mark.parametrize(
    "field, value",
    [
        ("time_limit", 0), ("time_limit", -1.0), ("time_limit", float("nan")), ("time_limit", "1"),
        ("range", 0.0), ("range", True), ("goal_bias", 1.5), ("goal_bias", -0.1), ("objective", "clearance"),
        ("simplify", "yes"), ("isolation", "thread"), ("motion_check", "sampled"), ("check_resolution", 0.0),
        ("check_resolution", 2.0), ("interpolate", 1), ("interpolate", 2.5), ("max_iterations", 0),
        ("worker_slack", 0),
    ],
)
def test_bad_options_raise(field, value):
    with pytest.raises(OptionsError) as err:
        OMPLOptions(**{field: value})
    assert err.value.field == field


def test_defaults_documented():
    o = OMPLOptions()
    assert (o.time_limit, o.range, o.goal_bias, o.objective, o.simplify) == (1.0, None, None, "length", False)
    assert (o.isolation, o.motion_check, o.interpolate) == ("process", "exact", None)


def test_prmstar_rejects_max_iterations():
    with pytest.raises(OptionsError):
        plan(circles_scenario(), "prmstar", options={"max_iterations": 10}, seed=1, time_limit=0.2)


# -- planning ------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("scenario_fn", [circles_scenario, polygon_scenario], ids=["circles", "polygon"])
@pytest.mark.parametrize("method", ALL)
def test_planner_certified_or_honest(method, scenario_fn):
    scen = scenario_fn()
    # a time-limited planner's first solution depends on the machine: Informed RRT* needs about
    # 0.22 s on the polygon world on a slow 2-core machine, so the budget leaves room for load
    res = plan(scen, method, seed=11, time_limit=SOLVE_BUDGET, optimality_gap=False)
    assert_honest(res, scen)
    # these worlds are easy: every planner finds a path in the budget
    assert res.feasible, res.message
    assert res.metrics["motion_check"] == "exact"
    assert res.metrics["isolation"] == "spawn" and res.metrics["isolation_reason"] is None
    t1 = res.metrics["time_to_first_solution"]
    assert t1 is not None and 0 < t1 <= res.timings["solve"]
    for key in ("ompl_setup", "solve", "simplify", "worker_startup"):
        assert key in res.timings


@pytest.mark.slow
@pytest.mark.parametrize("method", ALL)
def test_time_budget_respected(method):
    # options.time_limit is 5 s; plan(time_limit=) must override it
    res = plan(circles_scenario(), method, options={"time_limit": 5.0}, seed=3, time_limit=BUDGET,
               optimality_gap=False)
    solve = res.timings["solve"]
    # far below the options' 5 s, with room for a loaded machine (this is not a speed test)
    assert solve <= BUDGET + 1.0
    if method in ("rrtstar", "informed_rrtstar", "prmstar"):
        # anytime planners with an unreachable cost threshold use the whole budget
        assert solve >= 0.9 * BUDGET
    assert res.timings["worker_startup"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("method", ANYTIME)
def test_best_cost_history(method):
    res = plan(circles_scenario(), method, seed=5, time_limit=BUDGET, optimality_gap=False)
    t = np.asarray(res.history["time"])
    c = np.asarray(res.history["best_cost"])
    assert len(t) == len(c) >= 1
    assert np.all(np.diff(t) >= 0) and np.all(np.diff(c) < 0)  # strictly improving records
    assert t[0] == pytest.approx(res.metrics["time_to_first_solution"])
    assert t[-1] <= res.timings["solve"]
    # the last best cost is the length of the returned (unsimplified) OMPL path
    assert c[-1] == pytest.approx(res.metrics["ompl_path_length"], rel=1e-9)
    assert res.length == pytest.approx(c[-1], rel=1e-6)
    # a cost is a path length: never below the straight line
    assert c[-1] >= np.hypot(10.0, 10.0)


@pytest.mark.slow
def test_callback_receives_progress():
    seen = []
    res = plan(circles_scenario(), "rrtstar", seed=5, time_limit=0.2, optimality_gap=False,
               callback=lambda t, c: seen.append((t, c)))
    assert seen == list(zip(res.history["time"], res.history["best_cost"]))


# -- seeding -------------------------------------------------------------------------------------


@pytest.mark.slow
def test_seeded_runs_reproducible_rrtconnect():
    scen = circles_scenario()
    a = plan(scen, "rrtconnect", seed=7, time_limit=BUDGET, optimality_gap=False)
    b = plan(scen, "rrtconnect", seed=7, time_limit=BUDGET, optimality_gap=False)
    c = plan(scen, "rrtconnect", seed=8, time_limit=BUDGET, optimality_gap=False)
    assert a.feasible and b.feasible and c.feasible
    assert a.metrics["seed_effective"] and b.metrics["seed_effective"]
    assert np.array_equal(a.path, b.path)
    assert not (a.path.shape == c.path.shape and np.array_equal(a.path, c.path))


@pytest.mark.slow
def test_seeded_runs_reproducible_anytime_with_iteration_cap():
    # a time budget makes the number of iterations machine-dependent; an iteration cap does not
    scen = polygon_scenario()
    opts = {"max_iterations": 300}
    a = plan(scen, "rrtstar", options=opts, seed=21, time_limit=3.0, optimality_gap=False)
    b = plan(scen, "rrtstar", options=opts, seed=21, time_limit=3.0, optimality_gap=False)
    c = plan(scen, "rrtstar", options=opts, seed=22, time_limit=3.0, optimality_gap=False)
    assert a.metrics["iterations"] == b.metrics["iterations"] == 300
    assert a.timings["solve"] < 3.0
    assert np.array_equal(a.path, b.path) and a.history["best_cost"] == b.history["best_cost"]
    assert not (a.path.shape == c.path.shape and np.array_equal(a.path, c.path))


# -- exactness of motion checks ------------------------------------------------------------------


@pytest.mark.slow
def test_coarse_ompl_motion_check_clips_and_is_reported_infeasible():
    scen = walled_scenario()
    res = plan(scen, "rrtconnect", options={"motion_check": "ompl", "check_resolution": 0.5}, seed=2,
               time_limit=BUDGET, optimality_gap=False)
    # OMPL's discrete check steps over the thin wall; the certifier catches it
    assert len(res.path) >= 2
    assert res.metrics["motion_check"] == "ompl"
    assert not res.feasible and res.status == Status.APPROXIMATE
    assert independent_clearance(res.path, scen) < 0
    assert res.metrics["min_clearance"] < 0


@pytest.mark.slow
def test_exact_motion_check_never_crosses_the_wall():
    scen = walled_scenario()
    res = plan(scen, "rrtconnect", seed=2, time_limit=0.2, optimality_gap=False)
    assert res.status == Status.TIMEOUT and not res.feasible
    assert len(res.path) == 0 and res.metrics["time_to_first_solution"] is None


def test_clipping_polyline_through_finish_is_infeasible():
    scen = circles_scenario()
    straight = np.array([scen.start, scen.goal])
    res = certified_result(scen, "rrtstar", path=straight, metrics={"motion_check": "ompl"})
    assert not res.feasible and res.status == Status.APPROXIMATE


# -- post-processing and results -------------------------------------------------------------------


@pytest.mark.slow
def test_simplify_keeps_certificate_and_shortens():
    scen = polygon_scenario()
    res = plan(scen, "rrtconnect", options={"simplify": True}, seed=4, time_limit=BUDGET, optimality_gap=False)
    assert_honest(res, scen)
    assert res.feasible
    assert res.metrics["simplified"] in ("smoothed", "shortcut", "raw")
    assert res.timings["simplify"] > 0
    assert res.length <= res.metrics["ompl_path_length"] + 1e-9


@pytest.mark.slow
def test_interpolate_densifies_same_polyline():
    scen = circles_scenario()
    res = plan(scen, "rrtconnect", options={"interpolate": 60}, seed=4, time_limit=BUDGET, optimality_gap=False)
    assert res.feasible and len(res.path) >= 60
    assert res.length == pytest.approx(res.metrics["ompl_path_length"], rel=1e-9)
    assert tuple(res.path[0]) == scen.start and tuple(res.path[-1]) == scen.goal


def test_in_process_isolation():
    scen = circles_scenario()
    res = plan(scen, "bitstar", options={"isolation": "none"}, seed=4, time_limit=0.2, optimality_gap=False)
    assert_honest(res, scen)
    assert isinstance(res.metrics["seed_effective"], bool)
    assert "worker_startup" not in res.timings
    assert res.metrics["isolation"] == "in-process"
    assert res.metrics["isolation_reason"] == "options.isolation='none'"
    # OMPL's seed is process-wide: a run after another in this process says it was not applied
    assert res.metrics["seed_effective"] or "not reproducible" in res.message


@pytest.mark.slow
def test_hung_worker_is_killed_and_reported_failed():
    # 10 ms of slack cannot cover the start-up of a fresh interpreter: the worker is killed
    res = plan(circles_scenario(), "rrtstar", options={"worker_slack": 0.01}, seed=1, time_limit=0.1,
               optimality_gap=False)
    assert res.status == Status.FAILED and not res.feasible
    assert "killed" in res.message
    assert res.timings["worker_startup"] < 5.0


@pytest.mark.slow
def test_to_dict_has_every_key():
    res = plan(circles_scenario(), "rrtstar", seed=9, time_limit=0.2)
    d = res.to_dict()
    for key in ("scenario", "method", "feasible", "length", "path", "timings", "metrics", "seed", "status", "message"):
        assert key in d
    assert d["seed"] == 9 and d["method"] == "rrtstar" and d["status"] == "solved"
    for key in ("motion_check", "time_to_first_solution", "ompl_status", "iterations", "min_clearance"):
        assert key in d["metrics"]
    assert "total" in d["timings"]
    assert d["path"][0] == [5.0, 5.0] and d["path"][-1] == [15.0, 15.0]


@pytest.mark.slow
def test_no_ompl_import_and_no_leak_warnings():
    # importing the registry must not import ompl; running every planner in-process must leave no
    # OMPL object alive at exit (nanobind prints "leaked" warnings otherwise)
    code = textwrap.dedent(
        """
        import sys
        import hybridplan.methods
        assert "ompl" not in sys.modules, "ompl imported eagerly"
        sys.path.insert(0, %r)
        from test_ompl import circles_scenario
        from hybridplan.planner import plan
        for m in %r:
            r = plan(circles_scenario(), m, options={"isolation": "none", "simplify": True}, seed=1,
                     time_limit=0.2, optimality_gap=False)
            assert r.status.value in ("solved", "timeout"), (m, r.message)
        print("ok")
        """
    ) % (str(__import__("pathlib").Path(__file__).parent), ALL)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"
    assert "leaked" not in proc.stderr, proc.stderr[:500]


# -- where a plan runs: in-process fallbacks -------------------------------------------------------


@pytest.mark.parametrize("method", ALL)
def test_every_planner_in_process(method):
    # the quick loop's coverage of every planner: in-process, under OMPL's own timer
    scen = circles_scenario()
    res = plan(scen, method, options={"isolation": "none"}, seed=11, time_limit=0.2, optimality_gap=False)
    assert_honest(res, scen)
    assert res.feasible, res.message
    assert res.metrics["isolation"] == "in-process"
    assert res.timings["solve"] <= 1.1 * 0.2


def test_daemonic_process_runs_in_process(monkeypatch):
    # a default Dask worker (or a multiprocessing.Pool worker) is daemonic: no child process there
    monkeypatch.setitem(mp.current_process()._config, "daemon", True)
    scen = circles_scenario()
    t0 = time.perf_counter()
    res = plan(scen, "rrtconnect", seed=5, time_limit=0.2, optimality_gap=False)
    assert time.perf_counter() - t0 < 5.0
    assert_honest(res, scen)
    assert res.feasible, res.message
    assert res.metrics["isolation"] == "in-process"
    assert "daemonic" in res.metrics["isolation_reason"]
    assert "worker_startup" not in res.timings
    assert res.metrics["seed_effective"] or "seed not applied" in res.message


def test_in_process_watchdog_reports_a_hang_as_failed(monkeypatch):
    release = threading.Event()

    def hang(*args, **kwargs):
        release.wait(30.0)
        return {"error": "released"}

    monkeypatch.setattr(ompl_module, "solve_ompl", hang)
    try:
        t0 = time.perf_counter()
        res = plan(circles_scenario(), "rrtstar", options={"isolation": "none", "worker_slack": 0.2}, seed=1,
                   time_limit=0.1, optimality_gap=False)
        assert time.perf_counter() - t0 < 3.0
    finally:
        release.set()
    assert res.status == Status.FAILED and not res.feasible
    assert "watchdog" in res.message and res.metrics["isolation"] == "in-process"


def test_child_that_cannot_start_falls_back_in_process(monkeypatch):
    def no_processes(*args, **kwargs):
        raise OSError("no processes here")

    monkeypatch.setattr(subprocess, "Popen", no_processes)
    scen = circles_scenario()
    res = plan(scen, "rrtconnect", seed=2, time_limit=0.2, optimality_gap=False)
    assert res.feasible, res.message
    assert res.metrics["isolation"] == "in-process"
    assert "could not be started" in res.metrics["isolation_reason"]
    assert "no processes here" in res.metrics["isolation_reason"]


@pytest.mark.slow
def test_script_without_main_guard_runs_once_and_plans(tmp_path):
    # the child interpreter never re-imports the caller's __main__, so no guard is needed
    script = tmp_path / "no_guard.py"
    script.write_text(textwrap.dedent(
        """
        import hybridplan as hp
        print("script body ran")
        r = hp.plan("yarpiz", method="rrtstar", seed=3, time_limit=0.3)
        print("result", r.status.value, r.feasible, r.metrics["isolation"], r.metrics["seed_effective"])
        """
    ))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("script body ran") == 1, proc.stdout
    assert "result solved True spawn True" in proc.stdout, proc.stdout + proc.stderr
