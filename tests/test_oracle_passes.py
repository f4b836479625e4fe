"""Tests of the lazy oracle's faster passes against the plain ones they replace.

Each pass must give the same answer, bit for bit, as a reference written here in the plain form (the
bitangent angles, the wrap of angles, the end-point test on a batch's own runs) or as the pass it
screens (the reach screen drops only rows the exact reach test drops; the grid walk of candidate
disks gives the pairs of a look at every disk).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridplan import random_scenario
from hybridplan.search.oracle import clear_caches, disk_grid, geometry, problem, reach, shortest_path

from test_oracle import mixed_world


def _bitangent_angles_reference(C, R, I, J, tag=None):
    """The bitangents as first written: the four types' masks and angles stacked, selected by
    ``np.nonzero``, wrapped by ``np.mod``."""
    dv = C[J] - C[I]
    d = np.linalg.norm(dv, axis=1)
    phi = np.arctan2(dv[:, 1], dv[:, 0])
    differ, add = R[I] - R[J], R[I] + R[J]
    point_i, point_j = R[I] == 0, R[J] == 0
    outer, inner = (np.arccos(np.clip(x / np.where(d > 0, d, 1.0), -1.0, 1.0)) for x in (differ, add))
    exists = [d > np.abs(differ), d > np.abs(differ), d > add, d > add]
    exists[1] &= ~(point_i & point_j)  # (two points: one segment)
    exists[2] &= ~(point_i | point_j)  # (with a point, the inner ones are the outer ones)
    exists[3] &= ~(point_i | point_j)
    typ, col = np.nonzero(np.stack(exists))
    th = np.stack([phi + outer, phi - outer, phi + inner, phi - inner])[typ, col]
    th_j = np.where(typ >= 2, th + math.pi, th)
    out = (I[col], J[col], typ, np.mod(th, 2 * math.pi), np.mod(th_j, 2 * math.pi))
    return out + (tag[col],) if tag is not None else out


def _disks(rng, m, kind):
    C = rng.uniform(-5, 5, (m, 2))
    if kind == "grid":  # coincident, collinear and axis-aligned centres
        C = np.round(C * 2) / 2
    R = {"points": np.zeros(m), "equal": np.full(m, 0.3), "mixed": rng.choice([0.0, 0.3, 1.7], m),
         "grid": rng.uniform(0, 2, m)}[kind]
    if kind == "equal":  # pairs that touch, and pairs of coincident disks
        k = np.arange(0, m - 1, 4)
        C[k + 1] = C[k] + np.array([0.6, 0.0])
        k = np.arange(2, m - 1, 4)
        C[k + 1] = C[k]
    return C, R


@pytest.mark.parametrize("kind", ["points", "equal", "mixed", "grid"])
def test_bitangent_angles_are_the_stacked_formulas_bit_for_bit(kind):
    rng = np.random.default_rng(len(kind))
    for trial in range(30):
        m = int(rng.integers(2, 200))
        C, R = _disks(rng, m, kind)
        P = int(rng.integers(0, 2500))
        I, J = rng.integers(0, m, P), rng.integers(0, m, P)
        keep = I != J
        I, J = np.minimum(I, J)[keep], np.maximum(I, J)[keep]
        tag = rng.integers(0, 10, len(I))
        got, ref = geometry._bitangent_angles(C, R, I, J, tag), _bitangent_angles_reference(C, R, I, J, tag)
        for x, y in zip(got, ref):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    assert len(ref[0]) > 0


def test_angle_wrap_is_numpys_mod_on_its_range():
    two_pi = 2 * math.pi
    edges = np.array([-two_pi, -0.0, 0.0, two_pi, 2 * two_pi - 1e-15, -1e-300, 1e-300, math.pi])
    near = np.concatenate([np.nextafter(edges, np.inf), np.nextafter(edges, -np.inf), edges])
    x = np.concatenate([near[(near >= -two_pi) & (near < 2 * two_pi)],
                        np.random.default_rng(0).uniform(-two_pi, 2 * two_pi, 100000)])
    assert geometry._wrap_angle(x).tobytes() == np.mod(x, two_pi).tobytes()


def _batch_rows(prob, rng, nd):
    """A batch of ``nd`` usable disks and random angles on them: ``(disks, a, theta)``."""
    disks = rng.choice(np.nonzero(prob.usable)[0], nd, replace=False)
    a = rng.integers(0, nd, 5000)
    theta = np.where(rng.random(5000) < 0.2, rng.choice([0.0, math.pi / 2, math.pi], 5000),
                     rng.uniform(0, 2 * math.pi, 5000))
    return disks, a, theta


@pytest.mark.parametrize("world", ["circles", "points"])
def test_end_test_on_a_batchs_own_runs_is_the_global_one(world, monkeypatch):
    """Looking an angle up among its batch's runs only gives :meth:`ends_valid`'s answer: on a few
    disks and on many (then every run is searched), with point-disks too (clearance 0), and at the
    runs' own end angles."""
    monkeypatch.setattr(problem, "SUBSET_KEYS", 0)
    monkeypatch.setattr(problem, "SUBSET_RUNS", 0)
    sc = random_scenario(600, seed=2, clearance=0.2) if world == "circles" else mixed_world(0)
    prob, S, G = problem.prepare(sc, 1e-10)
    assert prob.has_points == (world == "points")
    rng = np.random.default_rng(0)
    answers = []
    for nd in (1, 3, 12, prob.m // 2):
        disks, a, theta = _batch_rows(prob, rng, nd)
        # and angles on the runs' ends exactly
        k = np.nonzero(prob.arcs.built[disks] & ~prob.is_point[disks])[0][:1]
        if len(k):
            base = prob.arcs.slot[disks[k[0]]] * geometry._KEY
            ends = np.concatenate([prob.run_start, prob.run_end]) - base
            ends = ends[(ends >= 0) & (ends < 2 * math.pi)]
            a, theta = np.concatenate([a, np.full(len(ends), k[0])]), np.concatenate([theta, ends])
        got = prob.ends_valid_on(disks, a, theta)
        assert np.array_equal(got, prob.ends_valid(disks[a], theta))
        answers.append(got)
    assert 0.02 < np.concatenate(answers).mean() < 0.98


def test_reach_tables_bins_on_blocked_runs_use_the_batchs_runs(monkeypatch):
    """The reach tables' bins wholly on a blocked run (reach 0), looked up among the batch's runs,
    are those of a lookup among every run: batches of 1 to 24 disks, with many disks built."""
    sc = random_scenario(1000, seed=3, clearance=0.3)
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(1)
    prob.ensure_arcs(rng.choice(prob.m, 600, replace=False))
    n_zero = 0
    for nd in (1, 5, 24):
        disks = rng.choice(prob.m, nd, replace=False)
        Cd, Rd = prob.C[disks], prob.R[disks]
        got = reach.reach_tables(prob, Cd, Rd, disks)
        with monkeypatch.context() as mp:
            mp.setattr(type(prob), "runs_of", lambda self, base: (self.run_start, self.run_end))
            every = reach.reach_tables(prob, Cd, Rd, disks)
        assert np.array_equal(got, every)
        n_zero += int(np.sum(got == 0.0))
    assert n_zero > 0


@pytest.mark.parametrize("cells", [True, False])
def test_grid_walk_of_candidate_disks_gives_every_disks_pairs(cells, monkeypatch):
    """Tables that look at every disk find the same candidate pairs when they look only at the disks
    of the grid cells near their reach and their wedges of open bins, and the same as the NumPy
    passes: in a crowded world where many tables keep open bins, and with the k-d tree lookup off
    (every table walks the grid)."""
    monkeypatch.setattr(reach, "CELLS", cells)
    sc = random_scenario(4000, seed=5, radius_range=(0.2, 0.8))
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(3)
    n_open = 0
    for share in (0.1, 0.0):
        monkeypatch.setattr(reach, "NEAR_SHARE", share)
        for _ in range(3):
            disks = rng.choice(prob.m, 24, replace=False)
            C, R = prob.C[disks], prob.R[disks]
            T = reach.reach_tables(prob, C, R, disks)
            n_open += int(np.isinf(T).any(axis=(1, 2)).sum())
            fast = reach.candidate_pairs(prob, T, C, R, disks)
            monkeypatch.setattr(reach, "COMPILED", False)
            ref = reach.candidate_pairs(prob, T, C, R, disks)
            monkeypatch.setattr(reach, "COMPILED", True)
            assert np.array_equal(fast[0], ref[0]) and np.array_equal(fast[1], ref[1])
            assert len(ref[0]) < 0.2 * len(disks) * prob.m  # (most far disks are left out)
    assert n_open >= 10


def test_grid_walk_keeps_the_search(monkeypatch):
    """A crowded world searched with and without the grid walk: the same path, nodes and edges."""
    sc = random_scenario(3000, seed=7, radius_range=(0.5 / 3 ** 0.5, 2.0 / 3 ** 0.5))
    out = []
    for cells in (True, False):
        monkeypatch.setattr(reach, "CELLS", cells)
        clear_caches()
        res = shortest_path(sc)
        out.append((res.status, res.length, res.pieces, res.n_nodes, res.n_edges))
    clear_caches()
    assert out[0] == out[1] and out[0][0] == "solved"


def _table_rows(prob, disks):
    """The bitangent rows of a batch of tables whose own end is free (as :func:`.tables._bitangent_rows`
    has them before the reach tests), with the reach tables."""
    C, R = prob.C, prob.R
    Cd, Rd = C[disks], R[disks]
    T = reach.reach_tables(prob, Cd, Rd, disks)
    a, J = reach.candidate_pairs(prob, T, Cd, Rd, disks)
    own = disks[a]
    lo, hi, typ, tlo, thi, a = geometry._bitangent_angles(C, R, np.minimum(own, J), np.maximum(own, J), tag=a)
    own = disks[a]
    i_lo = lo == own
    other = np.where(i_lo, hi, lo)
    th_i, th_o = np.where(i_lo, tlo, thi), np.where(i_lo, thi, tlo)
    ok = prob.ends_valid_on(disks, a, th_i)
    return T, a[ok], i_lo[ok], other[ok], typ[ok], th_i[ok], th_o[ok]


def _screened(prob, T, a, disks, i_lo, other, typ, th_i):
    """The reach screen's answer (:func:`.compiled.maybe_within`) for each row, one row at a time."""
    from hybridplan.search.oracle.compiled import maybe_within

    m = reach.margin(prob)
    return np.array([maybe_within(T, t, int(disks[t]), j, ty, il, th, prob.C, prob.R, m) for t, j, ty, il, th
                     in zip(a.tolist(), other.tolist(), typ.tolist(), i_lo.tolist(), th_i.tolist())], dtype=bool)


#: the worlds of the screen's tests: circles with and without clearance, a crowded world, polygons
#: with point-disks (clearance 0)
_SCREEN_WORLDS = (lambda: random_scenario(1000, seed=1, clearance=0.3), lambda: random_scenario(400, seed=0),
                  lambda: random_scenario(5000, seed=2, radius_range=(0.5 * 0.2 ** 0.5, 2.0 * 0.2 ** 0.5)),
                  lambda: mixed_world(0), lambda: mixed_world(2))


@pytest.mark.parametrize("k", range(5))
def test_reach_screen_drops_only_rows_the_exact_test_drops(k, monkeypatch):
    """The screen before the tangent points are computed drops no row that the exact reach test
    keeps, and most of those it drops: circles with and without clearance, a crowded world, and
    polygons with point-disks (clearance 0)."""
    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    prob, S, G = problem.prepare(_SCREEN_WORLDS[k](), 1e-10)
    rng = np.random.default_rng(k)
    kept = dropped = exact_dropped = 0
    for _ in range(4):
        disks = rng.choice(prob.m, min(24, prob.m), replace=False)
        T, a, i_lo, other, typ, th_i, th_o = _table_rows(prob, disks)
        maybe = _screened(prob, T, a, disks, i_lo, other, typ, th_i)
        own = disks[a]
        dep = prob.C[own] + prob.R[own][:, None] * geometry._unit(th_i)
        arr = prob.C[other] + prob.R[other][:, None] * geometry._unit(th_o)
        exact = reach.rows_reachable_of(prob, T, a, prob.C[own], dep, arr)
        assert not np.any(exact & ~maybe)
        kept += int(exact.sum())
        dropped += int((~maybe).sum())
        exact_dropped += int((~exact).sum())
    assert kept > 0 and dropped >= 0.75 * exact_dropped > 0


@pytest.mark.parametrize("k", range(5))
def test_screened_rows_are_the_numpy_rows_both_tests_keep(k, monkeypatch):
    """The compiled pass of a batch's first row filters (:func:`.tables._screened_rows`) gives, bit for
    bit and in the same order, the rows of :func:`.geometry._bitangent_angles` whose own end
    :meth:`ends_valid_on` finds free and which :func:`.compiled.maybe_within` keeps:
    circles with and without clearance, a crowded world, polygons with point-disks (clearance 0),
    batches of one disk and of many. Most pairs' rows are dropped by one test or the other."""
    from hybridplan.search.oracle import tables

    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    prob, S, G = problem.prepare(_SCREEN_WORLDS[k](), 1e-10)
    rng = np.random.default_rng(k)
    rows = dropped = 0
    for size in (1, 24, 24, 7):
        disks = rng.choice(prob.m, min(size, prob.m), replace=False)
        T = reach.reach_tables(prob, prob.C[disks], prob.R[disks], disks)
        pa, J = reach.candidate_pairs(prob, T, prob.C[disks], prob.R[disks], disks)
        own = disks[pa]
        I, J = np.minimum(own, J), np.maximum(own, J)
        lo, hi, typ, tlo, thi, a = geometry._bitangent_angles(prob.C, prob.R, I, J, tag=pa)
        i_lo = lo == disks[a]
        other, th_i, th_o = np.where(i_lo, hi, lo), np.where(i_lo, tlo, thi), np.where(i_lo, thi, tlo)
        ok = prob.ends_valid_on(disks, a, th_i)
        keep = ok & _screened(prob, T, a, disks, i_lo, other, typ, th_i)
        want = (lo, hi, typ, i_lo, other, th_i, th_o, a)
        got = tables._screened_rows(prob, T, disks, I, J, pa)
        for x, y in zip(got, want):
            assert x.dtype.kind == y.dtype.kind and x.tobytes() == y[keep].tobytes()
        rows += int(keep.sum())
        dropped += int((~keep).sum())
    assert rows > 0 and dropped > rows


def test_compiled_run_counts_are_searchsorted():
    """The compiled end test's run counts are ``np.searchsorted``'s, left and right, on keys equal to
    entries (a tangent point at a run's end is free), between them and beyond both ends."""
    from hybridplan.search.oracle.compiled import count_at_most, count_below

    rng = np.random.default_rng(0)
    for n in (0, 1, 2, 7, 64):
        a = np.sort(rng.integers(0, 6, n).astype(float))
        keys = np.concatenate([a, rng.uniform(-1.0, 7.0, 20), [-np.inf, np.inf]])
        assert [count_below(a, k) for k in keys] == np.searchsorted(a, keys, side="left").tolist()
        assert [count_at_most(a, k) for k in keys] == np.searchsorted(a, keys, side="right").tolist()


@pytest.mark.parametrize("k", range(3))
def test_compiled_runs_of_a_batch_are_the_numpy_ones(k, monkeypatch):
    """:meth:`runs_of` as one compiled loop gives the NumPy pass's runs, in the same order, or all
    runs where the batch's are a large share: batches of 1 to 400 disks, repeats, point-disks."""
    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    sc = [random_scenario(1000, seed=1, clearance=0.3), mixed_world(2), random_scenario(300, seed=4)][k]
    prob, S, G = problem.prepare(sc, 1e-10)
    prob.arcs.build_all()
    rng = np.random.default_rng(k)
    every = 0
    for size in (1, 2, 7, 24, 60, 400, 24):
        disks = rng.choice(prob.m, min(size, prob.m), replace=size != 24)
        base = prob.arcs.slot[disks] * geometry._KEY
        got = prob.runs_of(base)
        monkeypatch.setattr(reach, "COMPILED", False)
        want = prob.runs_of(base)
        monkeypatch.setattr(reach, "COMPILED", True)
        assert all(x.tobytes() == y.tobytes() for x, y in zip(got, want))
        every += got[0] is prob.run_start
    assert 0 < every < 7


@pytest.mark.parametrize("k", range(3))
def test_compiled_angle_test_is_the_numpy_one(k, monkeypatch):
    """The end-point test among each disk's own runs gives the NumPy test's answers among all runs:
    random angles and the runs' own ends (free: the runs are open), on disks built in several
    batches (so slots of later batches follow those of earlier ones)."""
    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    sc = [random_scenario(1000, seed=1, clearance=0.3), mixed_world(2), random_scenario(300, seed=4)][k]
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(k)
    pos = np.nonzero(~prob.is_point)[0]
    for part in np.array_split(rng.permutation(pos), 5)[:4]:
        prob.ensure_arcs(part)
    built = pos[prob.arcs.built[pos]]
    disks = rng.choice(built, 3000)
    theta = rng.uniform(0.0, 2 * math.pi, 3000)
    # the runs' ends of some disks, exactly
    ends = np.concatenate([prob.run_start, prob.run_end])
    slot_of = np.full(prob.arcs.n_slots, -1)
    slot_of[prob.arcs.slot[built]] = built
    on = ends[(ends >= -0.5) & (np.floor((ends + 1.5) / geometry._KEY) >= 0)][:500]
    s = np.floor((on + 1.5) / geometry._KEY).astype(np.int64)
    keep = (s < len(slot_of)) & (on - s * geometry._KEY >= 0.0) & (on - s * geometry._KEY < 2 * math.pi)
    disks = np.concatenate([disks, slot_of[s[keep]]])
    theta = np.concatenate([theta, on[keep] - s[keep] * geometry._KEY])
    got = prob.angle_valid(disks, theta)
    monkeypatch.setattr(reach, "COMPILED", False)
    want = prob.angle_valid(disks, theta)
    assert np.array_equal(got, want) and keep.sum() > 50 and 0 < want.sum() < len(want)


def test_assembled_rows_count_runs_as_searchsorted():
    """The compiled assembly's ``left`` / ``right`` of a row (the runs starting below / at most at its
    key) and a table's ``beg`` / ``end`` are ``np.searchsorted``'s among all runs, also for keys
    exactly at a run's start and for a point-disk's table (slot -1); three slots of runs."""
    from hybridplan.search.oracle.compiled_rows import assemble_rows

    K = geometry._KEY
    run_start = np.array([0.5, 2.0, 2.0, K + 1.0, 2 * K - 1.0, 2 * K + 3.0])
    first = np.array([0, 3, 4, 6])
    slot = np.array([1, 0, 2, -1])  # the tables' slots
    theta = np.array([1.0, 0.5, 2.0, 3.0, 0.0, 1.0, 3.0, 6.0, 0.25])
    a = np.array([0, 1, 1, 1, 1, 0, 2, 2, 3])
    n = len(a)
    i64, f = np.zeros(n, dtype=np.int64), np.zeros(n)
    pts = np.zeros((n, 2))
    out_f, out_p, out_i = np.empty((4, n)), np.empty((4, n, 2)), np.empty((8, n), dtype=np.int64)
    cut, beg, end = np.empty(5, dtype=np.int64), np.empty(4, dtype=np.int64), np.empty(4, dtype=np.int64)
    k = assemble_rows(4, np.ones(n, dtype=bool), np.ones(n, dtype=np.int8), a, i64, i64, i64, np.ones(n, dtype=bool),
                      i64, theta, f, pts, pts, i64[:0], f[:0], pts[:0], i64[:0], np.zeros(2), 3,
                      np.zeros(4, dtype=bool), slot, first, run_start, -2, out_f, out_p, out_i, cut, beg, end)
    order = np.argsort(a, kind="stable")
    keys = np.where(slot[a] >= 0, slot[a] * K + theta, -K + theta)[order]
    assert k == n and np.array_equal(out_f[0], theta[order]) and cut.tolist() == [0, 2, 6, 8, 9]
    assert np.array_equal(out_i[6], np.searchsorted(run_start, keys, side="left"))
    assert np.array_equal(out_i[7], np.searchsorted(run_start, keys, side="right"))
    bases = np.where(slot >= 0, slot * K, -K)
    assert np.array_equal(beg, np.searchsorted(run_start, bases - 1.5, side="left"))
    assert np.array_equal(end, np.searchsorted(run_start, bases + 7.5, side="left"))
    assert np.any(out_i[6] != out_i[7])


def _circle_lattice(n):
    """``n`` by ``n`` equal circles at integer coordinates: many neighbours at exactly equal distances."""
    from hybridplan.scenario import Scenario
    from hybridplan.world import Circle, World

    obs = tuple(Circle((float(i), float(j)), 0.3) for i in range(n) for j in range(n))
    return Scenario("circle-lattice", World((-1.0, -1.0, n + 0.0, n + 0.0), obs), (-0.5, -0.5), (n - 0.5, n - 0.5))


@pytest.mark.parametrize("k", range(5))
def test_nearest_circles_are_a_kd_trees(k, monkeypatch):
    """The grid walk's nearest circles (:func:`.disk_grid.nearest_circles`) are a k-d tree's: the same
    sorted distances for the first columns, the same distances (as a multiset) for all ``k``, distinct
    circles only. Circles with and without clearance, a crowded world, a lattice of equal distances,
    polygons (point-disks, some outside the circles' bounding box) and fewer circles than ``k``."""
    monkeypatch.setattr(reach, "MIN_DISKS", 0)
    sc = [random_scenario(1000, seed=1, clearance=0.3),
          random_scenario(5000, seed=2, radius_range=(0.5 * 0.2 ** 0.5, 2.0 * 0.2 ** 0.5)),
          _circle_lattice(30), mixed_world(2), random_scenario(200, seed=3)][k]
    prob, S, G = problem.prepare(sc, 1e-10)
    rng = np.random.default_rng(k)
    disks = rng.choice(prob.m, min(60, prob.m), replace=False)
    want_k = min(384, prob.ncirc)
    dist, idx = disk_grid.nearest_circles(prob, prob.C[disks], want_k, min(96, want_k))
    kd, ki = reach._trees(prob)[0].query(prob.C[disks], k=want_k)
    kd = np.asarray(kd).reshape(len(disks), -1)
    d_all = np.hypot(*(prob.C[idx] - prob.C[disks][:, None]).transpose(2, 0, 1))
    assert np.allclose(dist, kd[:, : dist.shape[1]], rtol=1e-12, atol=0.0)
    assert np.allclose(d_all[:, : dist.shape[1]], dist, rtol=1e-12, atol=0.0)
    assert np.allclose(np.sort(d_all, axis=1), kd, rtol=1e-12, atol=0.0)
    assert all(len(set(row)) == want_k for row in idx.tolist()) and idx.max() < prob.ncirc
    if k == 2:  # (the lattice: ties at the last distance kept)
        assert np.any(np.sum(kd == kd[:, -1:], axis=1) > 1)


@pytest.mark.parametrize("bound", [1, 7, 1 << 16, (1 << 16) + 1, 1 << 40, 1 << 61])
def test_stable_order_is_a_stable_argsort(bound):
    """The bucket lists' and the tables' sort gives ``np.argsort(kind="stable")``'s order: 16-bit
    keys, wider ones (distinct keys ``key * n + index``), and keys too wide for those."""
    rng = np.random.default_rng(bound % 1000)
    for n in (0, 1, 5, 3000):
        keys = rng.integers(0, min(bound, 50), n) if n % 2 else rng.integers(0, bound, n)
        got = geometry.stable_order(keys.astype(np.int64), bound)
        assert np.array_equal(got, np.argsort(keys, kind="stable"))
