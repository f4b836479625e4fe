"""The heading side of the contract (formats.md): ``poses`` in results, their yaw, reading them back,
the heading arrows of the plots and the heading columns of benchmark rows."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.certified_result import dense_path
from hybridplan.bench.rows import METRIC_COLUMNS, RunSpec, error_row, execute, heading_columns, row_from_result
from hybridplan.curves import BSplineCurve
from hybridplan.errors import HybridPlanError
from hybridplan.io.json_files import load_result, save_result
from hybridplan.poses import curve_end_tangent, end_tangents, path_poses
from hybridplan.result import PlanResult, Status
from hybridplan.scenario import Scenario
from hybridplan.world import World

START, GOAL = (1.0, 1.0), (9.0, 4.0)
YAW = math.atan2(GOAL[1] - START[1], GOAL[0] - START[0])


def empty(**kw) -> Scenario:
    return Scenario("empty", World((0.0, 0.0, 10.0, 10.0), ()), START, GOAL, **kw)


def wrap(a):
    return np.abs(np.remainder(np.asarray(a) + np.pi, 2 * np.pi) - np.pi)


@pytest.fixture(scope="module")
def graph_result():
    return hp.plan(empty(), method="graph")


@pytest.fixture(scope="module")
def default_result():
    return hp.plan(empty(), seed=0)


# --------------------------------------------------------------------------------------------
# poses in the result JSON


def test_graph_straight_line_poses(graph_result, tmp_path):
    r = graph_result
    assert r.curve is None and r.feasible
    d = r.to_dict()
    poses = np.asarray(d["poses"])
    assert poses.shape == (len(d["path"]), 3)
    np.testing.assert_array_equal(poses[:, :2], np.asarray(d["path"]))
    np.testing.assert_allclose(poses[:, 2], YAW, atol=1e-12)
    # plain JSON, read back by load_result
    f = tmp_path / "r.json"
    save_result(r, f)
    back = load_result(f)
    assert isinstance(back, PlanResult)
    assert back.poses.tolist() == d["poses"] and back.to_dict() == d


def test_default_method_straight_line_poses(default_result):
    r = default_result
    assert r.curve is not None and r.feasible
    d = r.to_dict()
    poses = np.asarray(d["poses"])
    path = np.asarray(d["path"])
    assert poses.shape == (len(path), 3) and len(path) >= 200
    np.testing.assert_array_equal(poses[:, :2], path)
    # the analytic tangent of the straight line
    assert wrap(poses[:, 2] - YAW).max() <= 1e-6
    # and the curve's own derivative at the path's parameters (the sampling of dense_path)
    poly, _ = dense_path(r.curve, empty())
    np.testing.assert_array_equal(poly, r.path)
    lo, hi = r.curve.domain
    knots = np.unique(r.curve.knots[(r.curve.knots >= lo) & (r.curve.knots <= hi)])
    per = (len(path) - 1) // (len(knots) - 1)
    u = np.concatenate([np.linspace(a, b, per + 1)[:-1] for a, b in zip(knots[:-1], knots[1:])] + [[hi]])
    d1 = r.curve(u, 1)
    assert wrap(poses[1:-1, 2] - np.arctan2(d1[1:-1, 1], d1[1:-1, 0])).max() <= 1e-12


def test_curve_poses_analytic_arc():
    # a quadratic Bezier C(u) = (1-u)^2 P0 + 2u(1-u) P1 + u^2 P2: C'(u) = 2(1-u)(P1-P0) + 2u(P2-P1)
    p0, p1, p2 = np.array([0.0, 0.0]), np.array([2.0, 2.0]), np.array([4.0, 0.0])
    curve = BSplineCurve(np.array([p0, p1, p2]), 2, np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0]))

    def yaw(u):
        t = 2 * (1 - u)[:, None] * (p1 - p0) + 2 * u[:, None] * (p2 - p1)
        return np.arctan2(t[:, 1], t[:, 0])

    # the dense_path sampling (uniform in each knot span)
    u = np.linspace(0.0, 1.0, 201)
    poses = path_poses(curve(u), curve)
    assert wrap(poses[:, 2] - yaw(u)).max() <= 1e-12
    # any other sampling: each point projected on the curve
    rng = np.random.default_rng(0)
    u2 = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, 300)), [1.0]])
    poses2 = path_poses(curve(u2), curve)
    assert wrap(poses2[:, 2] - yaw(u2)).max() <= 1e-9
    np.testing.assert_array_equal(poses2[:, :2], curve(u2))


def test_curve_zero_speed_end_uses_the_limit_direction():
    # repeated first and last control points: C'(lo) = C'(hi) = 0; the unit tangent's limit is
    # the direction to the next distinct control point
    cp = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [3.0, 1.0], [4.0, 0.0], [4.0, 0.0]])
    curve = BSplineCurve.clamped(cp, 3)
    lo, hi = curve.domain
    assert np.allclose(curve(np.array([lo, hi]), 1), 0.0)
    t0, t1 = curve_end_tangent(curve, "start"), curve_end_tangent(curve, "goal")
    np.testing.assert_allclose(t0, np.array([1.0, 1.0]) / math.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(t1, np.array([1.0, -1.0]) / math.sqrt(2), atol=1e-12)
    poses = path_poses(curve(curve.parameters(300)), curve)
    assert np.all(np.isfinite(poses))
    assert abs(poses[0, 2] - math.pi / 4) <= 1e-12 and abs(poses[-1, 2] + math.pi / 4) <= 1e-12
    # continuous with the interior
    assert wrap(poses[:3, 2] - math.pi / 4).max() < 0.05


def test_polyline_poses_outgoing_incoming_and_repeated_points():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 2.0], [3.0, 4.0]])
    poses = path_poses(path)
    expected = [0.0, math.pi / 2, math.pi / 2, math.pi / 4, math.pi / 4]
    np.testing.assert_allclose(poses[:, 2], expected, atol=1e-15)
    # repeated last points: the incoming direction of the last real segment
    poses = path_poses(np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 1.0]]))
    np.testing.assert_allclose(poses[:, 2], [math.pi / 2] * 3)
    assert path_poses(np.zeros((0, 2))).shape == (0, 3)


def test_empty_path_result_has_empty_poses():
    r = PlanResult("x", "m", Status.FAILED, "none", np.zeros((0, 2)), False, float("inf"))
    d = r.to_dict()
    assert d["poses"] == [] and d["path"] == []
    json.dumps(d, allow_nan=False)


@pytest.mark.parametrize("poses,field", [({"a": 1}, "poses"), ([[0.0, 0.0]], "poses[0]"),
                                         ([[0.0, 0.0, 1.0], [0.0, "1", 0.0]], "poses[1]"),
                                         ([[0.0, 0.0, True]], "poses[0]")])
def test_load_result_rejects_malformed_poses(tmp_path, poses, field):
    f = tmp_path / "r.json"
    f.write_text(json.dumps({"scenario": "x", "method": "m", "feasible": False, "length": None, "path": [],
                             "timings": {"total": 0.0}, "poses": poses}))
    with pytest.raises(HybridPlanError) as info:
        load_result(f)
    assert info.value.field == field


def test_load_result_without_poses(tmp_path):
    f = tmp_path / "r.json"
    f.write_text(json.dumps({"scenario": "x", "method": "m", "feasible": False, "length": None, "path": [],
                             "timings": {"total": 0.0}}))
    back = load_result(f)
    assert back.recorded_poses is None and back.poses.shape == (0, 3)
    assert back.status is Status.FAILED and back.length == float("inf") and not back.feasible


def test_load_result_round_trips_a_curve_result(default_result, tmp_path):
    r = default_result
    f = tmp_path / "r.json"
    save_result(r, f)
    back = load_result(f)
    assert back.to_dict() == r.to_dict()
    assert back.status is r.status and back.feasible and back.certificate is None
    # the curve read back reproduces the path (the formats.md rule), independently of our sampler
    from scipy.interpolate import BSpline

    c = back.curve
    u = np.linspace(c.knots[c.degree], c.knots[-c.degree - 1], 50)
    np.testing.assert_allclose(BSpline(c.knots, c.control_points, c.degree)(u), r.curve(u), atol=1e-12)


@pytest.mark.parametrize("change,field", [({"feasible": "yes"}, "feasible"), ({"path": [[0, 0], [1]]}, "path[1]"),
                                          ({"length": "1"}, "length"), ({"status": "great"}, "status")])
def test_load_result_names_the_bad_key(tmp_path, change, field):
    f = tmp_path / "r.json"
    f.write_text(json.dumps({"scenario": "x", "method": "m", "feasible": False, "length": None, "path": [],
                             "timings": {"total": 0.0}, **change}))
    with pytest.raises(HybridPlanError) as info:
        load_result(f)
    assert info.value.field == field


# --------------------------------------------------------------------------------------------
# end tangents and the benchmark columns


def test_end_tangents(graph_result, default_result):
    for r in (graph_result, default_result):
        t0, t1 = end_tangents(r.path, r.curve)
        for t in (t0, t1):
            assert abs(math.atan2(t[1], t[0]) - YAW) <= 1e-6


def test_heading_columns(graph_result, default_result):
    assert {"start_heading", "goal_heading", "end_tangent_error"} <= set(METRIC_COLUMNS)
    free = heading_columns(empty(), graph_result)
    assert free == {"start_heading": None, "goal_heading": None, "end_tangent_error": None}
    sc = empty(start_heading=YAW + 0.1, goal_heading=YAW - 0.25)
    for r in (graph_result, default_result):
        cols = heading_columns(sc, r)
        assert cols["start_heading"] == sc.start_heading and cols["goal_heading"] == sc.goal_heading
        assert abs(cols["end_tangent_error"] - 0.25) <= 1e-6
    one = heading_columns(empty(goal_heading=YAW + 3.0), graph_result)
    assert one["start_heading"] is None and abs(one["end_tangent_error"] - 3.0) <= 1e-9
    # wrapping: the angle between the directions, at most pi
    opposite = heading_columns(empty(start_heading=YAW + math.pi), graph_result)
    assert abs(opposite["end_tangent_error"] - math.pi) <= 1e-9


def test_bench_rows_carry_heading_columns():
    sc = empty(start_heading=YAW, goal_heading=0.5)
    spec = RunSpec("empty", sc.to_dict(), 0, "graph", "{}", 0, optimality_gap=False)
    row = execute(spec)
    assert row["error"] == "" and row["length"] is not None
    assert row["start_heading"] == YAW and row["goal_heading"] == 0.5
    # the same figure as the direct plan's (the graph method is deterministic)
    r = hp.plan(sc, method="graph", optimality_gap=False)
    t0, t1 = end_tangents(r.path, r.curve)
    expected = max(float(wrap(math.atan2(t0[1], t0[0]) - YAW)), float(wrap(math.atan2(t1[1], t1[0]) - 0.5)))
    assert abs(row["end_tangent_error"] - expected) <= 1e-12
    # no scenario, no headings: empty columns
    assert row_from_result(spec, r)["end_tangent_error"] is None
    bad = error_row(spec, "boom")
    assert all(bad[c] is None for c in ("start_heading", "goal_heading", "end_tangent_error"))
    # a run that raises after the scenario loaded still reports the headings
    row = execute(RunSpec("empty", sc.to_dict(), 0, "no-such-method", "{}", 0))
    assert row["status"] == "error" and row["start_heading"] == YAW and row["end_tangent_error"] is None


# --------------------------------------------------------------------------------------------
# plots


def test_plot_draws_heading_arrows():
    from matplotlib.quiver import Quiver

    from hybridplan import plotting

    ax = plotting.plot_scenario(empty())
    assert not [c for c in ax.collections if isinstance(c, Quiver)]
    ax = plotting.plot_scenario(empty(start_heading=0.0, goal_heading=math.pi / 2))
    arrows = [c for c in ax.collections if isinstance(c, Quiver)]
    assert sorted(a.get_label() for a in arrows) == ["goal heading", "start heading"]
    for a in arrows:
        length = float(np.hypot(a.U[0], a.V[0]))
        assert abs(length - 0.04 * 10.0) <= 1e-12
    start = next(a for a in arrows if a.get_label() == "start heading")
    np.testing.assert_allclose(start.XY[0], START)
    assert abs(start.U[0] - 0.4) <= 1e-12 and abs(start.V[0]) <= 1e-12
    ax = plotting.plot_result(hp.plan(empty(goal_heading=1.0), method="graph", optimality_gap=False),
                              empty(goal_heading=1.0))
    assert len([c for c in ax.collections if isinstance(c, Quiver)]) == 1
