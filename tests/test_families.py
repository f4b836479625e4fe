"""Hard world families (`hybridplan.datasets`): the generators' properties, and the default planner on them.

The generator tests are fast and must always hold. The planner tests are the real target: on
worlds it has never seen, ``hp.plan(sc, method="hybrid", seed=0)`` must return a certified path,
which is checked here independently of ``hybridplan.certify`` (exact segment distances, bounds),
within 2 % of the exact optimum. The heavier ones are marked ``slow``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.datasets import FAMILIES, SLIT_EPS, family_scenario, slit, slit_parameters
from hybridplan.errors import OptionsError
from hybridplan.search.oracle import cached_shortest_path, shortest_path
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon

SEEDS = range(5)
SCALES = (1e-3, 1.0, 1e3)
LIGHT = [f for f in FAMILIES if f not in ("dense-clearance", "dense-1000")]


def _numbers(value):
    if isinstance(value, dict):
        return [x for k in sorted(value) if k != "name" for x in _numbers(value[k])]
    if isinstance(value, list):
        return [x for v in value for x in _numbers(v)]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return [float(value)]
    return []


# ------------------------------------------------------------------------------------------------
# generators
# ------------------------------------------------------------------------------------------------
# the quick loop checks every family at every seed at scale 1 and at every scale for seed 0
@pytest.mark.parametrize("family,seed,scale", [
    (f, s, x) if s == 0 or x == 1.0 else pytest.param(f, s, x, marks=pytest.mark.slow)
    for f in FAMILIES for s in SEEDS for x in SCALES])
def test_every_world_is_a_valid_scenario(family, seed, scale):
    sc = family_scenario(family, seed, scale)
    assert isinstance(sc, Scenario)
    assert sc.name == (f"{family}-s{seed}" if scale == 1.0 else f"{family}-s{seed}-x{scale:g}")
    again = Scenario.from_dict(sc.to_dict())  # the dict validates on its own
    assert again == sc
    x0, y0, x1, y1 = sc.world.bounds
    for p in (sc.start, sc.goal):
        assert x0 <= p[0] <= x1 and y0 <= p[1] <= y1
        if sc.world.obstacles:
            assert float(np.min(sc.world.signed_distances(np.asarray(p)))) >= sc.clearance
    assert all(isinstance(o, (Circle, Polygon)) for o in sc.world.obstacles)
    assert sc.max_curvature is None


# the two largest generators run with the slow tests
@pytest.mark.parametrize("family", [f if f not in ("dense-1000", "mixed-random") else pytest.param(f, marks=pytest.mark.slow)
                                    for f in FAMILIES])
def test_same_seed_same_dict_and_scale_multiplies_every_length(family):
    for seed in (0, 3):
        base = family_scenario(family, seed).to_dict()
        assert family_scenario(family, seed).to_dict() == base
        for scale in (1e-3, 1e3):
            scaled = family_scenario(family, seed, scale).to_dict()
            a, b = np.array(_numbers(base)), np.array(_numbers(scaled))
            assert a.shape == b.shape
            np.testing.assert_allclose(b, a * scale, rtol=1e-12, atol=0)
    dicts = [family_scenario(family, s).to_dict() for s in range(4)]
    assert len({repr(d["obstacles"]) + repr(d["start"]) for d in dicts}) == 4


@pytest.mark.parametrize("bad", [("nope", 0, 1.0, "family"), ("maze", -1, 1.0, "seed"), ("maze", 1.5, 1.0, "seed"),
                                 ("maze", True, 1.0, "seed"), ("maze", 0, 0.0, "scale"), ("maze", 0, math.inf, "scale"),
                                 ("maze", 0, -2.0, "scale"), ("maze", 0, "1", "scale")])
def test_bad_arguments_name_the_argument(bad):
    name, seed, scale, field = bad
    with pytest.raises(OptionsError) as info:
        family_scenario(name, seed, scale)
    assert info.value.field == field and isinstance(info.value, ValueError)
    if name in FAMILIES:
        with pytest.raises(OptionsError):
            FAMILIES[name](seed, scale)


def test_family_generators_use_only_lower_level_modules():
    import ast
    from pathlib import Path

    import hybridplan.datasets as ds

    allowed = {"scenario", "world", "errors", "_common", "_open", "_walls", "_shapes", "families"}
    generators = ("__init__.py", "_common.py", "_open.py", "_walls.py", "_shapes.py", "families.py")
    for path in (Path(ds.__file__).parent / name for name in generators):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                mod = (node.module or "").split(".")[0]
                assert mod in allowed, f"{path.name} imports .{node.module}"
            elif isinstance(node, ast.ImportFrom):
                assert node.module.split(".")[0] in ("__future__", "numpy", "math", "typing", "collections"), path.name
            elif isinstance(node, ast.Import):
                assert all(a.name.split(".")[0] in ("numpy", "math") for a in node.names), path.name


@pytest.mark.parametrize("scale", SCALES)
def test_bounds_endpoints_lie_on_the_bounds(scale):
    kinds = set()
    for seed in range(20):
        sc = family_scenario("bounds-endpoints", seed, scale)
        x0, y0, x1, y1 = sc.world.bounds
        for p in (sc.start, sc.goal):
            on_x, on_y = p[0] in (x0, x1), p[1] in (y0, y1)
            assert on_x or on_y, (seed, p)
            kinds.add("corner" if on_x and on_y else "edge")
        same_edge = any(sc.start[i] == sc.goal[i] and sc.start[i] in (sc.world.bounds[i], sc.world.bounds[i + 2])
                        for i in (0, 1))
        kinds.add("same-edge" if same_edge else "")
        kinds.add("positive clearance" if sc.clearance > 0 else "zero clearance")
    assert {"corner", "edge", "same-edge", "positive clearance", "zero clearance"} <= kinds


def _touching_pairs(sc, rel=1e-12):
    c = sc.world.circles
    size = sc.world.size
    out = []
    for i in range(len(c)):
        for j in range(i + 1, len(c)):
            d = math.hypot(c[i, 0] - c[j, 0], c[i, 1] - c[j, 1])
            if abs(d - (c[i, 2] + c[j, 2])) <= rel * size:
                out.append((i, j))
    return out


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("seed", SEEDS)
def test_circles_contact_touch_and_block_the_line(seed, scale):
    sc = family_scenario("circles-contact", seed, scale)
    assert sc.clearance == 0.0
    assert 2 <= len(sc.world.obstacles) <= 11
    assert all(isinstance(o, Circle) for o in sc.world.obstacles)
    assert _touching_pairs(sc), "no two circles touch"
    start, goal = np.asarray(sc.start), np.asarray(sc.goal)
    assert float(sc.world.segment_clearance(start, goal)) < 0  # the straight line is blocked
    res = cached_shortest_path(sc)
    assert res.solved
    # the shortest path bends, so it touches (is tangent to) some circle
    assert res.length > np.linalg.norm(goal - start) * (1 + 1e-9)
    assert any(p[0] == "arc" for p in res.pieces)


def _slit_width(sc):
    """The slit: the gaps between neighbouring circles of each row (same x) that are positive.

    Returns the smallest, the number of them and the slit centres."""
    c = sc.world.circles
    gaps, centres = [], []
    for x in sorted(set(c[:, 0])):
        row = c[c[:, 0] == x]
        row = row[np.argsort(row[:, 1])]
        for a, b in zip(row[:-1], row[1:]):
            gap = math.hypot(b[0] - a[0], b[1] - a[1]) - a[2] - b[2]
            if gap > 0:
                gaps.append(gap)
                centres.append((x, 0.5 * (a[1] + a[2] + b[1] - b[2])))
    return min(gaps), len(gaps), centres


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("seed", SEEDS)
def test_slit_width_is_two_clearances_plus_eps(seed, scale):
    sc = family_scenario("slit", seed, scale)
    par = slit_parameters(seed)
    assert par["eps"] in SLIT_EPS
    width, n_slits, _ = _slit_width(sc)
    assert n_slits == par["rows"]  # one slit per row, every other neighbour pair overlaps
    expected = 2 * sc.clearance + par["eps"] * sc.world.size
    assert abs(width - expected) <= 1e-12 * expected
    assert sc.clearance == pytest.approx(par["clearance"] * sc.world.size, rel=1e-12)


@pytest.mark.parametrize("eps", SLIT_EPS)
@pytest.mark.parametrize("clearance", [0.0, 0.01])
def test_slit_eps_control_and_the_slit_is_the_only_way(eps, clearance):
    for scale in SCALES:
        sc = slit(2, scale, eps=eps, clearance=clearance, rows=1)
        width, n, centres = _slit_width(sc)
        expected = 2 * sc.clearance + eps * sc.world.size
        assert n == 1 and abs(width - expected) <= 1e-12 * expected
        assert cached_shortest_path(sc).solved
        # a circle plugging the slit leaves no way through: the rows are sealed to the bounds
        data = sc.to_dict()
        data["obstacles"].append({"type": "circle", "center": list(centres[0]), "radius": width})
        assert shortest_path(Scenario.from_dict(data)).status == "unreachable"
    with pytest.raises(OptionsError, match="eps"):
        slit(0, eps=0.0)
    with pytest.raises(OptionsError, match="rows"):
        slit(0, rows=3)


def _is_axis_rect(o):
    if not isinstance(o, Polygon) or len(o.vertices) != 4:
        return False
    v = np.asarray(o.vertices)
    return len(set(v[:, 0])) == 2 and len(set(v[:, 1])) == 2


def _rect_box(o):
    v = np.asarray(o.vertices)
    return v[:, 0].min(), v[:, 1].min(), v[:, 0].max(), v[:, 1].max()


def _rects_touch(a, b):
    """Closed rectangles sharing a boundary segment without overlapping."""
    ax0, ay0, ax1, ay1 = a
    bx0, by0, bx1, by1 = b
    ox, oy = min(ax1, bx1) - max(ax0, bx0), min(ay1, by1) - max(ay0, by0)
    return (ox == 0 and oy > 0) or (oy == 0 and ox > 0)


def test_rect_passages_are_rectangles_touching_each_other_and_the_bounds():
    touch_each, touch_bounds, clearances = 0, 0, set()
    for seed in range(10):
        sc = family_scenario("rect-passages", seed)
        assert all(_is_axis_rect(o) for o in sc.world.obstacles)
        boxes = [_rect_box(o) for o in sc.world.obstacles]
        x0, y0, x1, y1 = sc.world.bounds
        touch_each += any(_rects_touch(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
        touch_bounds += any(b[0] == x0 or b[1] == y0 or b[2] == x1 or b[3] == y1 for b in boxes)
        clearances.add(sc.clearance > 0)
        assert cached_shortest_path(sc).solved
    assert touch_each >= 3 and touch_bounds >= 3 and clearances == {True, False}


def test_maze_walls():
    counts = []
    for seed in range(20):
        sc = family_scenario("maze", seed)
        n = len(sc.world.obstacles)
        counts.append(n)
        assert 2 <= n <= 20 and all(_is_axis_rect(o) for o in sc.world.obstacles)
    assert min(counts) <= 4 and max(counts) >= 12


def _convex(poly):
    v = np.asarray(poly.vertices)
    e = np.roll(v, -1, axis=0) - v
    cr = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    return bool(np.all(cr >= 0) or np.all(cr <= 0))


@pytest.mark.parametrize("seed", SEEDS)
def test_nonconvex_has_nonconvex_polygons_and_circles(seed):
    sc = family_scenario("nonconvex", seed)
    polys = sc.world.polygons
    assert any(not _convex(p) for p in polys)
    assert len(sc.world.circles) >= 1
    x0, y0, x1, y1 = sc.world.bounds
    flush = [p for p in polys if np.any(np.isin(np.asarray(p.vertices)[:, 0], (x0, x1)))
             or np.any(np.isin(np.asarray(p.vertices)[:, 1], (y0, y1)))]
    assert flush, "no polygon touches the bounds"


def test_mixed_random_spans_world_sizes_and_kinds():
    sizes, kinds, clearances = [], set(), set()
    for seed in range(20):
        sc = family_scenario("mixed-random", seed)
        x0, y0, x1, y1 = sc.world.bounds
        sizes.append(x1 - x0)
        clearances.add(round(sc.clearance / (x1 - x0), 6))
        for o in sc.world.obstacles:
            kinds.add("circle" if isinstance(o, Circle) else ("convex" if _convex(o) else "nonconvex"))
    assert 0.1 <= min(sizes) < 1.0 and 100.0 < max(sizes) <= 1000.0
    assert kinds == {"circle", "convex", "nonconvex"} and len(clearances) >= 3


@pytest.mark.parametrize("family,n", [("dense-clearance", 300), ("dense-1000", 1000)])
def test_dense_worlds(family, n):
    for scale in SCALES:
        sc = family_scenario(family, 0, scale)
        assert len(sc.world.circles) == n and sc.clearance == pytest.approx(0.2 * scale, rel=1e-12)
        assert sc.world.bounds == pytest.approx((0, 0, 100 * scale, 100 * scale), rel=1e-12)
        r = sc.world.circles[:, 2] / scale
        assert r.min() >= 0.5 and r.max() <= 2.0


# seeds 3 and 4 (the largest mazes among them) only in the full suite
@pytest.mark.parametrize("family,seed", [
    (f, s) if s < 3 else pytest.param(f, s, marks=pytest.mark.slow) for f in LIGHT for s in SEEDS])
def test_the_oracle_finds_a_path(family, seed):
    for scale in SCALES:
        sc = family_scenario(family, seed, scale)
        res = cached_shortest_path(sc)
        assert res.status == "solved", (sc.name, res.message)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_oracle_finds_a_path_dense_clearance(seed):
    assert cached_shortest_path(family_scenario("dense-clearance", seed)).status == "solved"


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_the_oracle_finds_a_path_dense(seed):
    for family in ("dense-clearance", "dense-1000"):
        assert cached_shortest_path(family_scenario(family, seed)).status == "solved"


# ten oracles and ten sealed oracles per family: the maze and the mixed worlds take a second
@pytest.mark.parametrize("family", [
    f if f not in ("maze", "mixed-random") else pytest.param(f, marks=pytest.mark.slow)
    for f in LIGHT if f != "bounds-endpoints"])
def test_touching_opens_no_zero_width_shortcut(family):
    """At clearance 0 touching obstacles leave zero-width gaps the closed free space lets a path use;
    the families only let obstacles touch where such a gap is no shortcut: a clearance of 1e-8 of the
    world size (which seals every such gap) changes the optimum by at most a few 1e-8."""
    checked = 0
    for seed in range(10):
        sc = family_scenario(family, seed)
        if sc.clearance > 0:
            continue
        base = cached_shortest_path(sc)
        sealed = shortest_path(sc.replace(clearance=1e-8 * sc.world.size))
        assert sealed.solved, (sc.name, sealed.message)
        assert sealed.length - base.length <= 1e-6 * base.length, sc.name
        checked += 1
    assert checked >= 2


def test_oracle_regressions():
    assert cached_shortest_path(family_scenario("maze", 19)).solved
    assert cached_shortest_path(family_scenario("maze", 5, 1e3)).solved
    sc = family_scenario("maze", 3)
    for c in (5.62e-8, 1e-6, 1e-3):
        assert shortest_path(sc.replace(clearance=c)).solved, c


# ------------------------------------------------------------------------------------------------
# the default planner on the families (the real target)
# ------------------------------------------------------------------------------------------------
def _check_path(sc, result):
    """Independent check of a plan: exact polyline clearance and bounds, ends, length."""
    path = np.asarray(result.path, dtype=float)
    size = sc.world.size
    tol = 1e-9 * size
    assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 2
    np.testing.assert_allclose(path[0], sc.start, rtol=0, atol=tol)
    np.testing.assert_allclose(path[-1], sc.goal, rtol=0, atol=tol)
    x0, y0, x1, y1 = sc.world.bounds
    assert path[:, 0].min() >= x0 - tol and path[:, 0].max() <= x1 + tol
    assert path[:, 1].min() >= y0 - tol and path[:, 1].max() <= y1 + tol
    if sc.world.obstacles:
        clr = sc.world.segment_clearance(path[:-1], path[1:])
        assert float(np.min(clr)) >= sc.clearance - tol, f"the path comes {float(np.min(clr)):.3g} from an obstacle"
    poly_len = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    assert result.length == pytest.approx(poly_len, rel=1e-3)
    return path


def _plan_and_check(sc):
    result = hp.plan(sc, method="hybrid", seed=0)
    assert result.feasible, f"{sc.name}: {result.status.value}: {result.message}"
    _check_path(sc, result)
    opt = cached_shortest_path(sc).length
    assert result.length >= opt * (1 - 1e-9), f"{sc.name}: shorter than the exact optimum"
    assert result.length <= 1.02 * opt, f"{sc.name}: {result.length:.6g} is {100 * (result.length / opt - 1):.2f} % above the optimum"
    return result


# (rect-passages 1 and maze 1 take a second or more: they run with the slow tests)
FAST_PLANS = [(f, s) if (f, s) not in (("rect-passages", 1), ("maze", 1)) else pytest.param(f, s, marks=pytest.mark.slow)
              for f in ("bounds-endpoints", "circles-contact", "rect-passages", "maze", "slit", "nonconvex") for s in (0, 1)]
SLOW_PLANS = [(f, s) for f in ("bounds-endpoints", "circles-contact", "rect-passages", "maze", "slit", "nonconvex")
              for s in (2, 3, 4)]
SLOW_PLANS += [(f, s) for f in ("mixed-random", "dense-clearance") for s in (0, 1, 2)] + [("dense-1000", 0)]


@pytest.mark.parametrize("family,seed", FAST_PLANS)
def test_hybrid_plans_every_family(family, seed):
    _plan_and_check(family_scenario(family, seed))


@pytest.mark.slow
@pytest.mark.parametrize("family,seed", SLOW_PLANS)
def test_hybrid_plans_every_family_more_seeds(family, seed):
    _plan_and_check(family_scenario(family, seed))


@pytest.mark.parametrize("scale", [1e-3, 1e3])
@pytest.mark.parametrize("family", ["maze", "slit", "bounds-endpoints"])
def test_hybrid_plans_at_every_scale(family, scale):
    _plan_and_check(family_scenario(family, 0, scale))


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1e-3, 1e3])
@pytest.mark.parametrize("family", ["circles-contact", "rect-passages", "nonconvex", "mixed-random"])
def test_hybrid_plans_at_every_scale_more_families(family, scale):
    _plan_and_check(family_scenario(family, 1, scale))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hybrid_certifies_a_path_touching_the_clearance_boundary(seed):
    """circles-contact at clearance 0: the optimum is tangent to circles. The default method's
    certified path hugs them (within 0.5 % of the world size, never inside), and the exact optimum
    itself, which touches them, is certified too (contact is legal)."""
    sc = family_scenario("circles-contact", seed)
    result = _plan_and_check(sc)
    path = np.asarray(result.path)
    d = float(np.min(sc.world.segment_clearance(path[:-1], path[1:])))
    assert -1e-9 * sc.world.size <= d <= 5e-3 * sc.world.size, f"closest approach {d:.3g}"
    exact = hp.plan(sc, method="graph", options={"margin": 0.0})
    pe = np.asarray(exact.path)
    touch = float(np.min(sc.world.segment_clearance(pe[:-1], pe[1:])))
    assert exact.feasible and abs(touch) <= 1e-9 * sc.world.size, f"graph path at {touch:.3g}"


@pytest.mark.parametrize("seed", range(4))
def test_hybrid_accepts_and_plans_start_and_goal_on_the_bounds(seed):
    sc = family_scenario("bounds-endpoints", seed)
    result = _plan_and_check(sc)  # ends checked to 1e-9 of the world size
    assert result.status.value == "solved"


# ------------------------------------------------------------------------------------------------
# bench sources
# ------------------------------------------------------------------------------------------------
def test_bench_sources_family_syntax():
    from hybridplan.bench.sources import FAMILY_WORLDS, resolve_scenarios, split_sources

    assert split_sources("family:maze,slit@3,yarpiz random:10,20 family:nonconvex") == [
        "family:maze,slit@3", "yarpiz", "random:10,20", "family:nonconvex"]
    entries = resolve_scenarios("family:maze@3")
    assert [e.label for e in entries] == ["maze-s0", "maze-s1", "maze-s2"]
    for s, e in enumerate(entries):
        assert e.ref == family_scenario("maze", s).to_dict() and e.scenario == family_scenario("maze", s)
        assert e.n_obstacles == len(e.scenario.world.obstacles) and e.source == "family:maze@3"
    assert [e.label for e in resolve_scenarios("family:maze,slit@2")] == ["maze-s0", "maze-s1", "slit-s0", "slit-s1"]
    assert len(resolve_scenarios("family:slit")) == FAMILY_WORLDS == 20
    every = resolve_scenarios("families@2")
    assert [e.label for e in every] == [f"{f}-s{s}" for f in FAMILIES for s in range(2)]
    assert [e.label for e in resolve_scenarios(["family:slit@1", "yarpiz"])] == ["slit-s0", "yarpiz"]
    for bad in ("family:nope", "family:maze@0", "families@0", "family:"):
        with pytest.raises(OptionsError, match="scenarios"):
            resolve_scenarios(bad)
