"""Robot poses in the default method: headings, a turning radius, Dubins lengths and lower bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.certify import heading_errors
from hybridplan.geometry.dubins import dubins_length, dubins_path
from hybridplan.result import Status
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World


def _tangent_angle(curve, u):
    d = curve(np.array([u]), 1)[0]
    return math.atan2(d[1], d[0])


def _angle_diff(a, b):
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


@pytest.mark.parametrize("hs,hg", [(0.0, math.pi / 2), pytest.param(math.pi, 0.0, marks=pytest.mark.slow), (-2.0, None),
                                   pytest.param(None, 2.5, marks=pytest.mark.slow)])
def test_end_tangents_equal_the_headings(hs, hg):
    sc = hp.load_builtin("seed-env1").replace(start_heading=hs, goal_heading=hg)
    res = hp.plan(sc, seed=0)
    assert res.feasible, res.message
    lo, hi = res.curve.domain
    if hs is not None:
        assert _angle_diff(_tangent_angle(res.curve, lo), hs) <= 1e-9
    if hg is not None:
        assert _angle_diff(_tangent_angle(res.curve, hi), hg) <= 1e-9
    # an independent dense check of the clearance of the sampled path
    p = res.path
    assert sc.world.segment_clearance(p[:-1], p[1:]).min() >= sc.clearance - 1e-9


def test_heading_forcing_an_immediate_turn_keeps_the_curvature_bound():
    """Start 1.5 m before a wall, heading straight at it, turning radius 1 m: the path must turn at
    once, never tighter than the bound."""
    wall = Polygon(((5.0, -1.0), (5.5, -1.0), (5.5, 7.0), (5.0, 7.0)))  # sealed to the bottom side
    sc = Scenario("wall-ahead", World((0.0, 0.0, 12.0, 10.0), (wall,)), (3.5, 3.0), (9.0, 3.0),
                  max_curvature=1.0, start_heading=0.0, goal_heading=-math.pi / 2)
    res = hp.plan(sc, seed=0)
    assert res.feasible, res.message
    assert res.certificate.max_curvature <= 1.0
    u = np.linspace(*res.curve.domain, 40001)
    assert np.nanmax(np.abs(res.curve.curvature(u))) <= 1.0 + 1e-6
    assert max(heading_errors(res.curve.control_points, 0.0, -math.pi / 2)) <= 1e-9
    # it really turns: the heading changes by more than 90 degrees within 3 m of the start
    pts = res.curve(u)
    near = np.cumsum(np.r_[0, np.linalg.norm(np.diff(pts, axis=0), axis=1)]) <= 3.0
    ang = np.unwrap(np.arctan2(*res.curve(u[near], 1)[:, ::-1].T))
    assert np.ptp(ang) > math.pi / 2
    assert res.metrics["lower_bound_gap_pct"] is not None and res.metrics["gap_pct"] is None


def test_goal_heading_that_cannot_be_met_in_the_bounds_is_not_feasible():
    # the goal lies on the right side of the bounds; arriving while moving left means coming from
    # outside the box
    sc = Scenario("outside", World((0.0, 0.0, 10.0, 10.0), ()), (2.0, 5.0), (10.0, 5.0), goal_heading=math.pi)
    res = hp.plan(sc, seed=0)
    assert not res.feasible
    assert res.status in (Status.FAILED, Status.INFEASIBLE)
    assert "goal heading" in res.message


def test_a_polyline_never_meets_a_heading_it_does_not_start_along():
    sc = Scenario("h", World((0.0, 0.0, 10.0, 10.0), ()), (1.0, 1.0), (9.0, 9.0), start_heading=0.0)
    res = hp.plan(sc, method="graph")
    assert not res.feasible and "heading" in res.message


# -- Dubins ------------------------------------------------------------------------------------


def test_dubins_closed_forms():
    # straight ahead: the distance
    assert dubins_length((0, 0, 0), (5, 0, 0), 1.0) == pytest.approx(5.0, abs=1e-12)
    # a half turn to the left onto the parallel lane 2 rho away: a half circle
    assert dubins_length((0, 0, 0), (0, 2, math.pi), 1.0) == pytest.approx(math.pi, abs=1e-12)
    # a quarter turn: a quarter circle
    assert dubins_length((0, 0, 0), (1, 1, math.pi / 2), 1.0) == pytest.approx(math.pi / 2, abs=1e-12)


def test_dubins_paths_end_at_the_goal_pose_and_have_their_length():
    rng = np.random.default_rng(3)
    for _ in range(300):
        s, g = rng.uniform(-4, 4, 3), rng.uniform(-4, 4, 3)
        rho = rng.uniform(0.2, 2.0)
        path = dubins_path(s, g, rho)
        pts = path.sample(0.005)
        assert np.hypot(*(pts[-1, :2] - g[:2])) <= 1e-9
        assert _angle_diff(pts[-1, 2], g[2]) <= 1e-9
        chords = float(np.sum(np.hypot(*np.diff(pts[:, :2], axis=0).T)))
        assert path.length * (1 - 1e-4) <= chords <= path.length + 1e-9
        # no Dubins path is shorter than the straight distance
        assert path.length >= np.hypot(*(g[:2] - s[:2])) - 1e-12


def test_dubins_agrees_with_ompl():
    ob = pytest.importorskip("ompl.base")
    space = ob.DubinsStateSpace(0.7)
    rng = np.random.default_rng(5)
    for _ in range(100):
        s, g = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
        a, b = space.allocState(), space.allocState()
        a.setX(s[0]); a.setY(s[1]); a.setYaw(s[2])
        b.setX(g[0]); b.setY(g[1]); b.setYaw(g[2])
        assert dubins_length(s, g, 0.7) == pytest.approx(space.distance(a, b), rel=1e-9, abs=1e-9)


@pytest.mark.slow  # a curvature-bounded plan around a disk: seconds
def test_lower_bound_is_the_larger_of_oracle_and_dubins():
    sc = Scenario("lb", World((0.0, 0.0, 20.0, 20.0), (Circle((10.0, 10.0), 1.0),)), (2.0, 10.0), (18.0, 10.0),
                  max_curvature=0.5, start_heading=math.pi, goal_heading=math.pi)
    bound, kind = hp.planner.lower_bound(sc)
    d = dubins_length((2.0, 10.0, math.pi), (18.0, 10.0, math.pi), 2.0)
    assert bound == pytest.approx(max(d, hp.optimal_length(sc)))
    assert "Dubins" in kind
    res = hp.plan(sc, seed=0)
    assert res.metrics["optimal_length"] is None and res.metrics["gap_pct"] is None
    assert res.metrics["lower_bound_length"] == pytest.approx(bound)
    if res.feasible:
        assert res.length >= bound - 1e-9
        assert res.metrics["lower_bound_gap_pct"] == pytest.approx(100 * (res.length / bound - 1))
