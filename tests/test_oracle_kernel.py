"""Tests of the lazy search's compiled loop (`hybridplan.search.oracle.lazy_compiled`, the kernel in
`compiled_search`) against the Python loop it replaces in worlds with reach bounds: the same path,
the same nodes reached and the same edges, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from hybridplan import random_scenario
from hybridplan.scenario import Scenario, ScenarioError
from hybridplan.search.oracle import clear_caches, compiled_search, lazy, lazy_compiled, shortest_path
from hybridplan.world import Circle, Polygon, World


def _crowded_world(seed):
    """150 to 400 circles and up to five convex polygons in a 40 x 30 box, clearance 0 to 0.3, the
    start or the goal on the bounds in some."""
    rng = np.random.default_rng(seed)
    bounds = (0.0, 0.0, 40.0, 30.0)
    obs = [Circle((float(x), float(y)), float(r))
           for x, y, r in zip(rng.uniform(0, 40, 400), rng.uniform(0, 30, 400), rng.uniform(0.2, 1.8, 400))]
    obs = obs[: int(rng.integers(150, 400))]
    for _ in range(int(rng.integers(0, 6))):
        ang = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 8))))
        pts = rng.uniform([3, 3], [37, 27]) + rng.uniform(0.5, 2.5) * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        obs.append(Polygon(tuple((float(x), float(y)) for x, y in pts[ConvexHull(pts).vertices])))
    world = World(bounds, tuple(obs))
    c = float(rng.choice([0.0, 0.1, 0.3]))
    for _ in range(200):
        ends = rng.uniform([0, 0], [40, 30], (2, 2))
        ends[rng.uniform(size=2) < 0.3, 0] = 0.0
        if float(np.min(world.clearance(ends))) >= c:
            try:
                return Scenario(f"crowded-{seed}", world, tuple(map(float, ends[0])), tuple(map(float, ends[1])),
                                clearance=c)
            except ScenarioError:
                continue
    raise AssertionError("no free ends")


def _answer(sc):
    clear_caches()
    res = shortest_path(sc)
    return res.status, res.length, res.pieces, res.n_nodes, res.n_edges


def _both_loops(sc, monkeypatch):
    """The answers of the compiled loop and of the Python loop, and the number of kernel calls."""
    calls = []
    real = compiled_search.run

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(compiled_search, "run", counted)
    compiled = _answer(sc)
    monkeypatch.setattr(lazy, "COMPILED_SEARCH", False)
    plain = _answer(sc)
    monkeypatch.setattr(lazy, "COMPILED_SEARCH", True)
    return compiled, plain, len(calls)


def test_compiled_loop_is_the_python_loop_on_crowded_worlds(monkeypatch):
    statuses = set()
    for seed in range(8):
        compiled, plain, calls = _both_loops(_crowded_world(seed), monkeypatch)
        assert compiled == plain
        assert calls > 1  # the kernel ran, and came back for tables or tests
        statuses.add(compiled[0])
    assert statuses == {"solved", "unreachable"}  # (not vacuous: both ends of a search)


def _lattice(nx, ny, c, start, goal):
    """Unit squares on a lattice of pitch 2 (their corners are point-disks at integer coordinates:
    many segments of exactly equal length, so exact ties of ``f``), and one small circle."""
    obs = [Polygon(((2 * i + 1.0, 2 * j + 1.0), (2 * i + 2.0, 2 * j + 1.0), (2 * i + 2.0, 2 * j + 2.0),
                    (2 * i + 1.0, 2 * j + 2.0))) for i in range(nx) for j in range(ny)]
    obs.append(Circle((2 * nx + 1.5, 0.5), 0.25))
    return Scenario("lattice", World((0.0, 0.0, 2 * nx + 2.0, 2 * ny + 1.0), tuple(obs)), start, goal, clearance=c)


@pytest.mark.parametrize("case", [(12, 8, 0.0, (0.0, 0.0), (24.0, 16.0)), (12, 8, 0.0, (0.0, 8.0), (26.0, 8.0)),
                                  (10, 10, 0.25, (0.5, 0.5), (20.5, 20.5))])
def test_compiled_loop_breaks_ties_as_the_python_loop(case, monkeypatch):
    """Ties of ``f`` are broken by the push order in both loops (the middle case fails when the
    kernel's heap compares ``f`` alone)."""
    compiled, plain, _ = _both_loops(_lattice(*case), monkeypatch)
    assert compiled == plain and compiled[0] == "solved"


def test_compiled_loop_grows_its_arrays(monkeypatch):
    """From one row of room (every array and map grown, the maps rehashed, many times)."""
    monkeypatch.setattr(lazy_compiled, "ROOM", 1)
    compiled, plain, _ = _both_loops(random_scenario(1000, seed=1, clearance=0.2), monkeypatch)
    assert compiled == plain and compiled[0] == "solved"


def test_compiled_loop_without_pruning(monkeypatch):
    monkeypatch.setattr(lazy._Lazy, "prune_dominated", False)
    compiled, plain, _ = _both_loops(random_scenario(300, seed=4, clearance=0.1), monkeypatch)
    assert compiled == plain and compiled[0] == "solved"


def test_open_addressing_map_is_a_dict():
    """Keys of every sign, and many that collide (multiples of the size), put twice, then rehashed."""
    rng = np.random.default_rng(3)
    keys = np.concatenate([rng.integers(-(1 << 62), 1 << 62, 300), np.arange(-5, 5), 64 * np.arange(200)])
    ref = {}
    kv = lazy_compiled._empty_map(1024)
    for k in keys.tolist() + keys[:100].tolist():
        v = int(rng.integers(0, 1 << 40))
        compiled_search.map_put(*kv, k, v)
        ref[k] = v
    grown = lazy_compiled._rehashed(kv, 4096)
    for m in (kv, grown):
        assert all(compiled_search.map_get(*m, k) == v for k, v in ref.items())
        assert compiled_search.map_get(*m, 12345) == -1 and compiled_search.map_get(*m, -(1 << 61)) == -1
        assert int(np.sum(m[0] != compiled_search.EMPTY_KEY)) == len(ref)
