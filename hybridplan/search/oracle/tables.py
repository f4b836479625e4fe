"""The lazy search's disk tables: the candidate tangent segments leaving a disk, built in batches.

A disk's *table* holds every candidate tangent segment with an end on the disk (bitangents to the
other disks, the goal's tangents) whose tangent points are both free and which is not provably
blocked (longer than its reach, :mod:`.reach`, or blocked near one of its ends); the search tests
the rest for collisions lazily. A table is a pure function of the disk, so several are built at once
(:func:`build_tables`): a batch costs about as many array operations as one table, and the search
asks for the tables of the disks it is about to expand together (see :meth:`.lazy._Lazy.table`).
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import _KEY, _bitangent_angles, _point_tangents, _unit, pair_angles, stable_order
from . import reach
from .disk_grid import nearest_circles
from .reach import _trees, candidate_pairs, reach_table, reach_tables, rows_reachable, rows_reachable_of

_GOAL = -2
_START = -1
#: circles looked up around each disk for the exact test of its short rows (:func:`_near_test`)
NEAR_TEST = 96
#: without polygons, also test the other rows at build (every row of a table is then free) when
#: they are at most this share of the rows (in sparser worlds the search needs few of them)
COMPLETE = 1.0
#: the near test (and ``COMPLETE``) only in worlds with reach bounds: the tables of sparser ones
#: have many rows, few of which the search needs
NEAR_ONLY_WITH_REACH = True


def reach_active(prob):
    """Whether the tables of ``prob`` are pruned by reach bounds (enough disks, some circles)."""
    return prob.m >= reach.MIN_DISKS and prob.ncirc > 0
#: the per-row arrays of a table
_ROWS = ("theta", "length", "tgt", "tgt_disk", "tgt_theta", "dep", "arr", "seg", "A", "B", "own")


def _bitangents_of(C, R, i, J):
    """Bitangents of disk ``i`` with each disk of ``J`` (``i`` not in ``J``).

    Computed for the pairs ``(min, max)`` with :func:`.geometry._bitangent_angles`,
    like :func:`.geometry._bitangents`, so the tangent points equal the full graph's. Returns
    ``(lo, hi, typ, t_lo, t_hi)`` (type 0/1 outer, 2/3 inner).
    """
    return _bitangent_angles(C, R, np.minimum(i, J), np.maximum(i, J))


class _Table:
    """Candidate tangent segments leaving one disk (or the start), both tangent points free."""

    __slots__ = ("theta", "left", "right", "length", "tgt", "tgt_disk", "tgt_theta", "dep", "arr", "h",
                 "seg", "A", "B", "status", "beg", "end", "own", "best", "row_of")


def _prefilter(prob, rows, reachable):
    """Keep the rows (dict of arrays) no longer than their reach (:mod:`.reach`) and not blocked
    near one of their ends (one vectorised test): the others are blocked."""
    keep = _screen(prob, rows, reachable)
    return rows if keep.all() else {k: v[keep] for k, v in rows.items()}


def _screen(prob, rows, reachable):
    """:func:`_prefilter`'s mask of the rows it keeps (``reachable``, updated)."""
    ii = np.nonzero(reachable)[0]
    reachable[ii] = prob.segments_free_batch(rows["A"][ii], rows["B"][ii], ends_only=True)
    return reachable


def _near_test(prob, rows, Cd, near):
    """Collision-test the rows (dict of arrays) whose possible blockers are all among the
    :data:`NEAR_TEST` circles nearest to their table's disk: the mask of the rows kept (the
    blocked ones are dropped).

    Every point of a row is within ``rho = max(|A - C|, |B - C|)`` of the disk's centre ``C``, so a
    circle that blocks it has its centre within ``rho + Rmax`` of ``C``; when fewer than all the
    nearest circles are that close, they include every such circle. Each row is tested against
    those, with the arithmetic of :meth:`.problem._Problem.segments_free_batch` (which tests a
    superset of the same blockers): the same answer. The other rows are screened near their ends
    (:func:`_screen`) and left to the search's lazy test (or, without polygons and when they
    are few, see :data:`COMPLETE`, tested now). ``near``: ``(dist, idx)`` of those circles,
    nearest first. Adds ``status``: 1 for the rows proved free (with no polygon to test), -1 for
    the rows still to be tested.
    """
    n = len(rows["a"])
    status = np.full(n, -1, dtype=np.int8)
    if prob.ncirc == 0 or n == 0 or (NEAR_ONLY_WITH_REACH and not reach_active(prob)):
        rows["status"] = status
        return _screen(prob, rows, np.ones(n, dtype=bool))
    dist, idx = near  # the circles nearest to each table's disk, nearest first
    a, A, B = rows["a"], rows["A"], rows["B"]
    rmax, pad = float(prob.R[: prob.ncirc].max()), 1e-9 * prob.scale
    if reach.use_compiled(prob):
        from .compiled import near_blocked

        covered, blocked = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
        near_blocked(a, A, B, Cd, dist, idx, prob._disk_rows(), rmax, pad, prob.ncirc, covered, blocked)
    else:
        covered, blocked = _near_blocked(prob, a, A, B, Cd, dist, idx, rmax, pad)
    keep = ~blocked
    unc = keep & ~covered
    # the rows not covered, of the tables where they are few (no polygons): tested now, in one batch
    # (cheaper than one test per expansion); the others are screened near their ends and tested by
    # the search if it needs them. Decided per table: a table does not depend on its batch.
    nt = len(Cd)
    now = np.zeros(n, dtype=bool)
    if not prob.polys and reach_active(prob):
        few = np.bincount(a[unc], minlength=nt) <= COMPLETE * np.bincount(a, minlength=nt)
        now = unc & few[a]
    later = np.nonzero(unc & ~now)[0]
    keep[later] = prob.segments_free_batch(A[later], B[later], ends_only=True)
    now = np.nonzero(now)[0]
    keep[now] = prob.segments_free_batch(A[now], B[now])
    status[now] = 1  # the blocked ones are dropped below
    if not prob.polys:
        status[covered] = 1
    rows["status"] = status
    return keep


def _near_blocked(prob, a, A, B, Cd, dist, idx, rmax, pad):
    """The rows covered by their table's nearest circles, and those of them blocked (NumPy passes;
    :func:`.compiled.near_blocked` is the same test as compiled loops)."""
    K = dist.shape[1]
    ctr = Cd[a]
    rho = np.maximum(np.hypot(A[:, 0] - ctr[:, 0], A[:, 1] - ctr[:, 1]),
                     np.hypot(B[:, 0] - ctr[:, 0], B[:, 1] - ctr[:, 1]))
    bound = rho + rmax + pad
    kr = np.sum(dist[a] < bound[:, None], axis=1)
    covered = (kr < K) | (K == prob.ncirc)
    ii = np.nonzero(covered)[0]
    cnt = kr[ii]
    own = np.repeat(ii, cnt)
    col = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    disk = idx[a[own], col]
    D = B - A
    L = np.sqrt(np.einsum("ij,ij->i", D, D))
    sr = np.column_stack([A, D / np.maximum(L, 1e-300)[:, None], L])[own]
    dr = prob._disk_rows()[disk]
    wx = dr[:, 0] - sr[:, 0]
    wy = dr[:, 1] - sr[:, 1]
    t = np.clip(wx * sr[:, 2] + wy * sr[:, 3], 0.0, sr[:, 4])
    qx = wx - t * sr[:, 2]
    qy = wy - t * sr[:, 3]
    blocked = np.zeros(len(a), dtype=bool)
    blocked[own[qx * qx + qy * qy < dr[:, 2]]] = True
    return covered, blocked


def _finish(t, G, n):
    t.h = np.linalg.norm(t.arr - G, axis=1)
    t.status = np.full(n, -1, dtype=np.int8)
    # best[r]: the least g + arc with which an expanded node of this disk reaches the tangent
    # point of row r; row_of: the row whose own end is a given node (see :meth:`.lazy._Lazy.search`)
    t.best = np.full(n, math.inf)
    return t


#: the most bitangent rows a prepared world keeps for later queries (:func:`build_tables`; about
#: 50 bytes a row)
SHARED_ROWS = 1 << 20


def _bitangent_rows(prob, disks, Cd, Rd, T, runs=None):
    """The bitangent rows of the tables of ``disks``: ``(lo, hi, typ, i_lo, other, th_i, th_o, a)``
    of the bitangents to the candidate disks (all others without reach tables ``T``) whose two
    tangent points are free (and, with ``T``, within reach); ``a`` is the row's table (its index in
    ``disks``), and the rows of each table come in the same order whatever the other disks. With
    ``T`` the rows' tangent points on this disk and on the other one follow, as two more arrays.
    ``runs``: the blocked runs of ``disks`` (:meth:`.problem._Problem.runs_of`), if known."""
    C, R, m = prob.C, prob.R, prob.m
    if T is not None:
        a, J = candidate_pairs(prob, T, Cd, Rd, disks)
    else:  # no bounds: every other disk
        a, J = np.nonzero(disks[:, None] != np.arange(m)[None])
    own = disks[a]
    I, J = np.minimum(own, J), np.maximum(own, J)
    # row filters, cheapest first: this disk's end free, the segment within its reach (screened
    # before its points are computed), then the far end free (which builds the far disks' blocked
    # runs: only those of reachable rows)
    if T is not None and reach.use_compiled(prob):
        lo, hi, typ, i_lo, other, th_i, th_o, a = _screened_rows(prob, T, disks, I, J, a, runs)
        sel = np.arange(len(lo))
    else:
        lo, hi, typ, tlo, thi, a = _bitangent_angles(C, R, I, J, tag=a)
        own = disks[a]
        i_lo = lo == own
        other = np.where(i_lo, hi, lo)
        th_i = np.where(i_lo, tlo, thi)
        th_o = np.where(i_lo, thi, tlo)
        ok = prob.ends_valid_on(disks, a, th_i)
        if T is None:
            ok[ok] = prob.ends_valid(other[ok], th_o[ok])
            return lo[ok], hi[ok], typ[ok], i_lo[ok], other[ok], th_i[ok], th_o[ok], a[ok]
        sel = np.flatnonzero(ok)
    ao, oo = a[sel], other[sel]
    dep = Cd[ao] + Rd[ao][:, None] * _unit(th_i[sel])
    arr = C[oo] + R[oo][:, None] * _unit(th_o[sel])
    ok = rows_reachable_of(prob, T, ao, Cd[ao], dep, arr)
    ok[ok] = prob.ends_valid(oo[ok], th_o[sel[ok]])
    sel = sel[ok]
    return lo[sel], hi[sel], typ[sel], i_lo[sel], other[sel], th_i[sel], th_o[sel], a[sel], dep[ok], arr[ok]


def _screened_rows(prob, T, disks, I, J, tag, runs=None):
    """The bitangent rows of the pairs ``(I, J)`` of tables ``tag`` (of ``disks``) whose own end is
    free and which the reach screen keeps (:func:`.compiled_rows.screened_bitangents`: the rows
    those tests keep of :func:`.geometry._bitangent_angles`', in its order), as the columns ``(lo, hi,
    typ, i_lo, other, th_i, th_o, a)``. ``runs``: :meth:`.problem._Problem.runs_of` of ``disks``, if known."""
    from .compiled_rows import screened_bitangents

    prob.arcs.ensure(disks)
    base = prob.arcs.slot[disks] * _KEY
    starts, ends = prob.runs_of(base) if runs is None else runs
    n = 4 * len(I)
    lo, hi, typ, other, a = (np.empty(n, dtype=np.int64) for _ in range(5))
    i_lo = np.empty(n, dtype=bool)
    th_i, th_o = np.empty(n), np.empty(n)
    k = screened_bitangents(I, J, tag, *pair_angles(prob.C, prob.R, I, J), disks, base, starts, ends,
                            prob.is_point, prob.point_ok, T, prob.C, prob.R, reach.margin(prob),
                            lo, hi, typ, i_lo, other, th_i, th_o, a)
    return lo[:k], hi[:k], typ[:k], i_lo[:k], other[:k], th_i[:k], th_o[:k], a[:k]


def build_tables(lz, disks):
    """Build the tables of ``disks`` (distinct, none built yet) into ``lz.tables``, all at once."""
    prob = lz.prob
    C, R, m, G = prob.C, prob.R, lz.m, lz.G
    disks = np.asarray(disks, dtype=np.int64)
    nd = len(disks)
    Cd, Rd = C[disks], R[disks]
    pos = ~prob.is_point[disks]
    prob.ensure_arcs(disks[pos])
    # only the disks that a segment shorter than its reach can end on (see :mod:`.reach`)
    near = nearest = None
    active = reach_active(prob)
    if prob.ncirc and (active or not NEAR_ONLY_WITH_REACH):
        # one query for the near test and every round of the reach bounds (most tables of a batch
        # take the last one)
        k = min(NEAR_TEST, prob.ncirc)
        kk = min(max(k, reach.NEAR[-1]) if active else k, prob.ncirc)
        if reach.use_compiled(prob):
            dist, nearest = nearest_circles(prob, Cd, kk, k)
        else:
            dist, nearest = _trees(prob)[0].query(Cd, k=kk)
            dist, nearest = np.asarray(dist).reshape(nd, -1), np.asarray(nearest).reshape(nd, -1)
        near = (np.ascontiguousarray(dist[:, :k]), np.ascontiguousarray(nearest[:, :k]))
    # the blocked runs of the batch's disks, looked up by the reach tables and the end test
    runs = prob.runs_of(prob.arcs.slot[disks] * _KEY) if active and reach.use_compiled(prob) else None
    T = reach_tables(prob, Cd, Rd, disks, nearest, runs) if active else None
    if prob.ncirc == 0:
        # without circles (no reach bounds, no near test) a disk's bitangent rows depend on the
        # world alone: they are kept on the problem, which later queries on it share
        kept = prob.__dict__.setdefault("bitangent_rows", {})
        new = np.asarray([d for d in disks.tolist() if d not in kept], dtype=np.int64)
        fresh = {}
        if len(new):
            rows_new = _bitangent_rows(prob, new, C[new], R[new], None)
            for j, d in enumerate(new.tolist()):
                sel = rows_new[-1] == j
                fresh[d] = tuple(x[sel] for x in rows_new[:-1])
            room = SHARED_ROWS - prob.__dict__.get("bitangent_rows_kept", 0)
            for d, part in fresh.items():
                if len(part[0]) <= room:
                    kept[d] = part
                    room -= len(part[0])
            prob.bitangent_rows_kept = SHARED_ROWS - room
        parts = [fresh[d] if d in fresh else kept[d] for d in disks.tolist()]
        lo, hi, typ, i_lo, other, th_i, th_o = (np.concatenate([p[i] for p in parts]) for i in range(7))
        a = np.repeat(np.arange(nd), [len(p[0]) for p in parts])
    elif T is None:
        lo, hi, typ, i_lo, other, th_i, th_o, a = _bitangent_rows(prob, disks, Cd, Rd, T)
    else:  # (the reach test computed the tangent points already, as below)
        lo, hi, typ, i_lo, other, th_i, th_o, a, dep, arr = _bitangent_rows(prob, disks, Cd, Rd, T, runs)
    own = disks[a]
    if T is None:
        # the points, as the full graph computes them: C[d] + R[d] * unit(theta)
        dep = C[own] + R[own][:, None] * _unit(th_i)
        arr = C[other] + R[other][:, None] * _unit(th_o)
    A = np.where(i_lo[:, None], dep, arr)
    B = np.where(i_lo[:, None], arr, dep)
    # the goal's tangents of the disks (segment from G to the tangent point, as in the full graph)
    where = np.full(m, -1, dtype=np.int64)
    where[disks] = np.arange(nd)
    gq, gd, gt = _point_tangents(G, C, R, disks)
    ga = where[gd]
    okg = prob.ends_valid_on(disks, ga, gt)
    gq, gd, gt, ga = gq[okg], gd[okg], gt[okg], ga[okg]
    gk = _goal_keys(lz, gd)
    Gs = np.repeat(G[None], len(gt), axis=0)
    if active:
        # within reach (the bitangent rows passed this test already, with the same points)
        okg = rows_reachable_of(prob, T, ga, Cd[ga], gq, Gs)
        if not okg.all():
            gq, gd, gt, ga, gk, Gs = gq[okg], gd[okg], gt[okg], ga[okg], gk[okg], Gs[okg]
    if active and reach.use_compiled(prob):
        # the near test's rows, then every column of the kept ones in one compiled pass
        tested = {"a": np.concatenate([a, ga]), "A": np.concatenate([A, Gs]), "B": np.concatenate([B, gq])}
        keep = _near_test(prob, tested, Cd, near)
        bitangents = (a, lo, hi, typ, i_lo, other, th_i, th_o, dep, arr)
        rows, cut, beg, end = _assembled(lz, disks, keep, tested["status"], bitangents, (ga, gt, gq, gk))
        left, right, h = rows["left"], rows["right"], rows["h"]
    else:
        seg = (lo * m + hi) * 4 + typ
        ng = len(gt)
        rows = {
            "theta": np.concatenate([th_i, gt]),
            "length": np.concatenate([np.linalg.norm(B - A, axis=1), np.linalg.norm(gq - G, axis=1)]),
            "tgt": np.concatenate([lz.node_key(seg, np.where(i_lo, 1, 0), other), np.full(ng, _GOAL)]),
            "tgt_disk": np.concatenate([other, np.full(ng, -1)]),
            "tgt_theta": np.concatenate([th_o, np.zeros(ng)]),
            "dep": np.concatenate([dep, gq]),
            "arr": np.concatenate([arr, Gs]),
            "seg": np.concatenate([seg, gk]),
            # the node at this disk's end (positive radius)
            "own": np.concatenate([seg * 2 + np.where(i_lo, 0, 1), np.full(ng, -1)]),
            "A": np.concatenate([A, Gs]),
            "B": np.concatenate([B, gq]),
            "a": np.concatenate([a, ga]),
        }
        # the rows kept, per table: its bitangents, then its goal tangents (stable)
        kept = np.flatnonzero(_near_test(prob, rows, Cd, near))
        if nd > 1:
            kept = kept[stable_order(rows["a"][kept], nd)]
        rows = {k: v[kept] for k, v in rows.items()}
        cut = np.searchsorted(rows["a"], np.arange(nd + 1))
        base = prob.arcs.slot[disks] * _KEY
        keys = base[rows["a"]] + rows["theta"]
        left = np.searchsorted(prob.run_start, keys, side="left")
        right = np.searchsorted(prob.run_start, keys, side="right")
        beg = np.searchsorted(prob.run_start, base - 1.5, side="left").tolist()
        end = np.searchsorted(prob.run_start, base + 7.5, side="left").tolist()
        h = np.linalg.norm(rows["arr"] - G, axis=1)
    best = np.full(len(h), math.inf)
    pos = pos.tolist()
    index_rows = lz.index_rows
    for k, disk in enumerate(disks.tolist()):
        s0, s1 = int(cut[k]), int(cut[k + 1])
        t = _Table()
        for name in _ROWS:
            setattr(t, name, rows[name][s0:s1])
        n = s1 - s0
        t.h = h[s0:s1]
        t.status = rows["status"][s0:s1]
        t.best = best[s0:s1]
        t.row_of = {}
        if pos[k]:
            t.left, t.right, t.beg, t.end = left[s0:s1], right[s0:s1], beg[k], end[k]
            if index_rows:
                t.row_of = dict(zip(t.own.tolist(), range(n)))
        lz.tables[disk] = t
    # the batch's rows, of which the tables are consecutive slices (:mod:`.lazy_compiled` copies them)
    return {"cut": cut, "beg": beg, "end": end, "pos": pos, "theta": rows["theta"], "length": rows["length"],
            "h": h, "tgt_theta": rows["tgt_theta"], "left": left, "right": right,
            "tgt": rows["tgt"], "tgt_disk": rows["tgt_disk"], "own": rows["own"], "status": rows["status"]}


def _assembled(lz, disks, keep, status, bitangents, goal):
    """The columns of the kept rows of a batch (:func:`.compiled_rows.assemble_rows`: those of the
    NumPy assembly of :func:`build_tables`, each table's rows together): ``(rows, cut, beg, end)``,
    ``rows`` with ``left``, ``right`` and ``h`` too."""
    from .compiled_rows import assemble_rows

    prob, nd = lz.prob, len(disks)
    n = len(keep)
    out_f, out_p, out_i = np.empty((4, n)), np.empty((4, n, 2)), np.empty((8, n), dtype=np.int64)
    cut, beg, end = np.empty(nd + 1, dtype=np.int64), np.empty(nd, dtype=np.int64), np.empty(nd, dtype=np.int64)
    k = assemble_rows(nd, keep, status, *bitangents, *goal, lz.G, lz.m, prob.is_point, prob.arcs.slot[disks],
                      prob.arcs.first, prob.run_start, _GOAL, out_f, out_p, out_i, cut, beg, end)
    rows = dict(zip(("theta", "length", "tgt_theta", "h"), out_f[:, :k]))
    rows.update(zip(("dep", "arr", "A", "B"), out_p[:, :k]))
    rows.update(zip(("tgt", "tgt_disk", "seg", "own", "a", "status", "left", "right"), out_i[:, :k]))
    rows["status"] = rows["status"].astype(np.int8)
    return rows, cut, beg.tolist(), end.tolist()


def _goal_keys(lz, gd):
    """Segment keys ``kG + 2 disk + rank`` of the goal tangents of disks ``gd`` (in the order of
    :func:`.geometry._point_tangents`: the rank of a tangent among the valid ones of its disk)."""
    first = {}
    out = np.empty(len(gd), dtype=np.int64)
    for i, d in enumerate(gd.tolist()):
        r = first.get(d, 0)
        first[d] = r + 1
        out[i] = lz.kG + 2 * d + r
    return out


def start_table(lz):
    """The table of the start: its tangents to every disk, and the direct segment to the goal."""
    prob = lz.prob
    C, R, m, S, G = prob.C, prob.R, lz.m, lz.S, lz.G
    t = _Table()
    # (without reach bounds every disk is a candidate and every row within reach)
    T = reach_table(prob, S, 0.0) if reach_active(prob) else None
    if m and T is None:
        Qs, ds, ts = _point_tangents(S, C, R, np.arange(m))
        ok = prob.ends_valid(ds, ts)
        Qs, ds, ts = Qs[ok], ds[ok], ts[ok]
    elif m:
        from .reach import candidate_disks

        Qs, ds, ts = _point_tangents(S, C, R, candidate_disks(prob, T, S, 0.0, np.arange(m)))
        # within reach first: the end test builds the blocked runs of the disks it looks at
        ok = rows_reachable(prob, T, S, np.repeat(S[None], len(Qs), axis=0), Qs)
        ok[ok] = prob.ends_valid(ds[ok], ts[ok])
        Qs, ds, ts = Qs[ok], ds[ok], ts[ok]
    else:
        Qs, ds, ts = np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0)
    n = len(Qs)
    seg = lz.kS + np.arange(n + 1)
    dep = np.repeat(S[None], n + 1, axis=0)
    arr = np.concatenate([Qs, G[None]])
    rows = {
        "theta": np.zeros(n + 1),
        "tgt": np.concatenate([lz.node_key(seg[:n], np.ones(n, dtype=np.int64), ds), [_GOAL]]),
        "tgt_disk": np.concatenate([ds, [-1]]),
        "tgt_theta": np.concatenate([ts, [0.0]]),
        "arr": arr, "dep": dep, "A": dep, "B": arr,
        "length": np.linalg.norm(arr - dep, axis=1),
        "seg": seg,
        "own": np.full(n + 1, -1),
    }
    rows = _prefilter(prob, rows, np.ones(n + 1, dtype=bool) if T is None else rows_reachable(prob, T, S, dep, arr))
    for name in _ROWS:
        setattr(t, name, rows[name])
    t.row_of = {}
    return _finish(t, G, len(t.theta))
