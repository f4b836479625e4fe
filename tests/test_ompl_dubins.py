"""Arc geometry, Dubins / Reeds--Shepp pieces and the curvature-bounded OMPL methods.

The geometry tests need no OMPL; the planner tests run in-process with short budgets, the ones
that start child processes are marked ``slow``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridplan.geometry.arcs import (arc_bbox, arc_in_bounds, arc_points, arc_world_clearance,
                                       point_arc_distance, segment_arc_distance)
from hybridplan.geometry.steering import pieces_end, shortest_pieces
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World


def _brute_seg_arc(a, b, c, r, a0, sw, n=20001):
    pts = arc_points(c, r, a0, sw, n)
    ab = b - a
    t = np.clip(((pts - a) @ ab) / (ab @ ab), 0, 1)
    return float(np.min(np.hypot(*(pts - (a + t[:, None] * ab)).T)))


# -- arcs ----------------------------------------------------------------------------------------


def test_point_and_segment_distances_match_dense_sampling():
    rng = np.random.default_rng(0)
    for _ in range(200):
        c = rng.normal(size=2)
        r = rng.uniform(0.2, 2.0)
        a0 = rng.uniform(-math.pi, math.pi)
        sw = rng.uniform(-2 * math.pi, 2 * math.pi)
        p = rng.normal(size=(5, 2)) * 2
        dense = arc_points(c, r, a0, sw, 20001)
        brute = np.min(np.hypot(*(p[:, None, :] - dense[None]).transpose(2, 0, 1)), axis=1)
        assert np.allclose(point_arc_distance(p, c, r, a0, sw), brute, atol=1e-3 * r)
        a, b = rng.normal(size=(2, 2)) * 2
        got = float(segment_arc_distance(a[None], b[None], c, r, a0, sw)[0])
        assert got == pytest.approx(_brute_seg_arc(a, b, c, r, a0, sw), abs=1e-3 * r)
        assert got <= _brute_seg_arc(a, b, c, r, a0, sw) + 1e-12  # never above the truth


def test_bbox_uses_axis_extremes():
    lo, hi = arc_bbox((0.0, 0.0), 1.0, -0.5 * math.pi, math.pi)  # right half-circle through (1, 0)
    assert np.allclose(lo, [0.0, -1.0]) and np.allclose(hi, [1.0, 1.0])
    w = World((-2.0, -2.0, 0.99, 2.0))
    assert not arc_in_bounds(w, (0.0, 0.0), 1.0, -0.5 * math.pi, math.pi)  # its end points are inside


def test_polygon_crossing_is_negative_and_touching_is_zero():
    square = Polygon(((0.5, -0.2), (2.0, -0.2), (2.0, 0.2), (0.5, 0.2)))
    w = World((-5.0, -5.0, 5.0, 5.0), (square,))
    assert arc_world_clearance(w, (0.0, 0.0), 1.0, -0.5 * math.pi, math.pi) < 0  # crosses the square
    touch = Polygon(((1.0, -0.2), (2.0, -0.2), (2.0, 0.2), (1.0, 0.2)))  # its left edge is tangent
    w2 = World((-5.0, -5.0, 5.0, 5.0), (touch,))
    assert arc_world_clearance(w2, (0.0, 0.0), 1.0, -0.5 * math.pi, math.pi) == pytest.approx(0.0, abs=1e-12)


# -- steering ------------------------------------------------------------------------------------


@pytest.mark.parametrize("reverse", [False, True])
def test_pieces_reach_the_goal_pose(reverse):
    rng = np.random.default_rng(1)
    for _ in range(300):
        q1 = rng.uniform([-3, -3, -math.pi], [3, 3, math.pi])
        q2 = rng.uniform([-3, -3, -math.pi], [3, 3, math.pi])
        P = shortest_pieces(q1, q2, 0.8, reverse)
        e = pieces_end(P, q1)
        assert math.hypot(e[0] - q2[0], e[1] - q2[1]) < 1e-9
        assert abs(math.remainder(e[2] - q2[2], 2 * math.pi)) < 1e-9
        assert reverse or all(p.length >= 0 for p in P)


# -- the motion validator ----------------------------------------------------------------------------


def _half_turn_world(disk):
    return World((-3.0, -3.0, 3.0, 3.0), (disk,))


def _motion_ok(world, q1, q2, rho, clearance=0.0):
    from hybridplan.methods.ompl.validators import WorldChecker, curved_motion_ok

    return curved_motion_ok(shortest_pieces(q1, q2, rho, False), WorldChecker(world, clearance))


# the shortest Dubins path from (0, 0, 0) to (0, 2, pi) with radius 1 is a left half-circle about (0, 1)
Q1, Q2 = (0.0, 0.0, 0.0), (0.0, 2.0, math.pi)


def test_validator_rejects_an_arc_that_clips_a_disk_between_samples():
    ang = math.pi / 16  # between the samples at eighth steps of the half turn
    disk = Circle((math.cos(ang), 1.0 + math.sin(ang)), 0.02)
    w = _half_turn_world(disk)
    pieces = shortest_pieces(Q1, Q2, 1.0, False)
    assert [p.kind for p in pieces] == ["L"]
    samples = pieces[0].at(np.linspace(0.0, pieces[0].length, 9))[:, :2]
    assert np.all(w.clearance(samples) > 0.1)  # every sampled state is free
    assert not _motion_ok(w, Q1, Q2, 1.0)


def test_validator_accepts_a_tangent_arc():
    disk = Circle((2.0, 1.0), 1.0)  # touches the half-circle at (1, 1)
    assert _motion_ok(_half_turn_world(disk), Q1, Q2, 1.0, clearance=0.0)
    assert not _motion_ok(_half_turn_world(disk), Q1, Q2, 1.0, clearance=1e-9)


def test_ompl_validator_agrees_and_rejects_the_clip():
    ob = pytest.importorskip("ompl.base")
    from hybridplan.methods.ompl.validators import WorldChecker, curved_motion_validator_class

    ang = math.pi / 16
    w = _half_turn_world(Circle((math.cos(ang), 1.0 + math.sin(ang)), 0.02))
    space = ob.DubinsStateSpace(1.0, False)
    b = ob.RealVectorBounds(2)
    b.setLow(-3.0)
    b.setHigh(3.0)
    space.setBounds(b)
    v = curved_motion_validator_class()(ob.SpaceInformation(space), space, WorldChecker(w, 0.0), 1.0, False)
    s1, s2 = space.allocState(), space.allocState()
    s1.setX(Q1[0]), s1.setY(Q1[1]), s1.setYaw(Q1[2])
    s2.setX(Q2[0]), s2.setY(Q2[1]), s2.setYaw(Q2[2])
    assert v.pieces(s1, s2) is not None  # our pieces are OMPL's path
    assert not v.checkMotion(s1, s2)
    del v, space, s1, s2  # (nanobind may report these OMPL objects as leaked at exit: harmless)


# -- the methods ---------------------------------------------------------------------------------


def _scenario(max_curvature=0.5):
    obs = (Circle((10.0, 10.0), 2.0), Circle((6.0, 13.0), 1.0), Polygon(((12.0, 3.0), (15.0, 3.0), (15.0, 6.0))))
    return Scenario("dubins-test", World((0.0, 0.0, 20.0, 20.0), obs), (3.0, 3.0), (17.0, 17.0),
                    clearance=0.2, max_curvature=max_curvature)


# the anytime planners use their whole time budget: the quick loop keeps RRT-Connect for both spaces
@pytest.mark.parametrize("method", ["rrtconnect-dubins", "rrtconnect-reedsshepp"] + [
    pytest.param(m, marks=pytest.mark.slow)
    for m in ("rrtstar-dubins", "informed_rrtstar-dubins", "bitstar-dubins", "rrtstar-reedsshepp")])
def test_curved_methods_in_process(method):
    pytest.importorskip("ompl")
    import hybridplan as hp

    r = hp.plan(_scenario(), method, seed=0, time_limit=0.3, options={"isolation": "none"})
    assert r.status != hp.Status.FAILED, r.message
    if len(r.path):
        m = r.metrics
        assert m["dubins_certified"] is True
        assert not r.feasible  # the polyline certificate refuses turning vertices under a curvature bound
        assert m["turning_radius"] == pytest.approx(2.0)
        poses = np.asarray(getattr(r, "poses", None) if getattr(r, "poses", None) is not None else m["poses"])
        assert poses.shape[1] == 3 and np.allclose(poses[0, :2], (3.0, 3.0)) and np.allclose(poses[-1, :2], (17.0, 17.0))
        # independent check of the dense polyline: it keeps the clearance
        w = r.path
        assert _scenario().world.polyline_clearance(w) >= 0.2 - 1e-9
        assert "dubins_certified" in r.message


def test_default_radius_without_curvature_bound():
    pytest.importorskip("ompl")
    import hybridplan as hp

    r = hp.plan(_scenario(None), "rrtconnect-dubins", seed=1, time_limit=0.3, options={"isolation": "none"})
    assert r.metrics["turning_radius"] == pytest.approx(0.05 * math.hypot(20.0, 20.0))


@pytest.mark.slow  # a child process per plan
def test_curved_method_isolated_and_seeded_reproducible():
    pytest.importorskip("ompl")
    import hybridplan as hp

    a = hp.plan(_scenario(), "rrtconnect-dubins", seed=4, time_limit=0.5)
    b = hp.plan(_scenario(), "rrtconnect-dubins", seed=4, time_limit=0.5)
    assert a.metrics["isolation"] == "spawn"
    assert np.array_equal(a.path, b.path)
