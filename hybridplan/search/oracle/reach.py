"""Reach bounds: how far a tangent ray leaving a disk can go before a nearby circle surely blocks it.

Every candidate segment of a disk's table leaves the disk *tangentially*: from the tangent point
``P = C + R n`` in a direction ``w`` perpendicular to ``n``. Such a ray is fixed by its direction
``psi`` and its *side* ``s`` (``s = +1`` when ``n = u(psi - pi / 2)``, i.e. ``cross(n, w) > 0``).
For a circle ``k`` with collision threshold ``r_k`` (its grown radius less the tolerance), let
``tau_k`` be the position along the ray of the foot of the perpendicular from its centre and
``delta_k`` the ray line's distance from the centre. When ``|delta_k| < r_k`` and
``0 < tau_k < L``, the segment of length ``L`` passes closer than ``r_k`` to the centre: the
exact segment test (:meth:`.problem._Problem.segments_free`) finds it blocked.

The directions are cut into :data:`BINS` bins. On a bin of width ``dpsi`` both ``tau_k`` and
``delta_k`` move by at most ``|C_k - C| dpsi / 2`` from their values at the bin's centre, so a
circle whose centre-values clear the conditions by that much (and by a margin ``m`` well above the
rounding error) blocks *every* tangent ray of the bin and side at some ``tau <= T``; the least such
``T`` over the nearby circles is the bin's *reach*. A candidate segment with ``L >= reach + m`` is
then blocked, and dropping it changes nothing in the graph. Bins where no nearby circle blocks every
ray have an infinite reach; on a positive-radius disk, a bin whose tangent points all lie on a
blocked arc has reach 0 (its rows are dropped by the end-point test anyway).

The tables are computed for several disks at once (:func:`reach_tables`), each circle only on the
bins of the one interval of directions it can cover (:func:`_cover_bins`): the 24 nearest circles
first, then, for the tables with a bin left open, the next nearest ones (96, then 384), screened to
those whose direction cone meets an open bin.

Far disks need not be looked at: a segment from disk ``i`` to disk ``j`` (``d = |C_j - C_i| > R_i +
R_j``) points within ``asin((R_i + R_j) / d)`` of ``C_j - C_i`` and is at least ``sqrt(d^2 - (R_i +
R_j)^2)`` long, so :func:`candidate_disks` keeps only the disks whose direction cone holds a bin of
reach above that length (and, for a table with no open bin, only those within its largest finite
reach: the far end of a segment of length ``L`` is at most ``sqrt(R_i^2 + L^2) + R_j`` from ``C_i``).
Where that disc is a small part of the world, the compiled pass looks only at the disks a k-d tree
finds in it (:func:`_near_candidates`): at 10 000 circles a table's candidates cost O(k), not O(n).
With an open bin, a disk beyond the disc of the largest *finite* reach is kept only if its cone holds
an open bin (the compiled pass drops the others by the wedges of open bins, without trigonometry).
The tables that would look at every disk look only at those of the cells of a uniform grid
(:func:`.disk_grid.disk_cells`) that meet that disc or a wedge: the cells skipped hold only disks it drops.
"""

from __future__ import annotations

import math
from functools import lru_cache
from itertools import chain

import numpy as np
from scipy.spatial import cKDTree

from .disk_grid import disk_cells
from .geometry import _KEY, _TWO_PI

#: number of direction bins of a reach table
BINS = 256
#: number of nearest circles tried as blockers, round by round (a wider round while a bin stays open)
NEAR = (24, 96, 384)
#: a table with more open bins than this after a round is not bounded by the next round
OPEN_MAX = BINS
#: with fewer disks than this a table is built whole (the bounds would cost more than they save)
MIN_DISKS = 150
#: in worlds with reach bounds, run the lazy search's hot loops compiled (:mod:`.compiled`, Numba:
#: these bounds, the tables' tests and the arc sweeps, bit for bit the NumPy passes and several
#: times faster); False runs the NumPy passes everywhere
COMPILED = True


def _trees(prob):
    """k-d trees of the circle centres (blockers) and of all disk centres (candidates), built once."""
    tr = getattr(prob, "_reach_trees", None)
    if tr is None:
        nc = prob.ncirc
        circ = cKDTree(prob.C[:nc]) if nc else None
        disks = cKDTree(prob.C) if prob.m else None
        tr = prob._reach_trees = (circ, disks)
    return tr


_NO_OPEN = np.zeros((0, BINS, 2), dtype=bool)


def use_compiled(prob):
    """Whether ``prob`` runs the compiled loops: :data:`COMPILED`, in a world with reach bounds
    (at least :data:`MIN_DISKS` disks and some circles; smaller ones never load Numba)."""
    return COMPILED and prob.m >= MIN_DISKS and prob.ncirc > 0


def _bin_dirs():
    """Unit directions ``(cos, sin)`` of the bins' centres."""
    return _dirs(BINS)


@lru_cache(maxsize=4)
def _dirs(bins):
    psi = (np.arange(bins) + 0.5) * (_TWO_PI / bins)
    return np.cos(psi), np.sin(psi)


@lru_cache(maxsize=4)
def _bin_tangent_angles(bins):
    """The tangent points' angles ``theta = psi - s pi / 2`` at the start and the end of each bin
    (wrapped to ``[0, 2 pi)`` at the start): two read-only arrays ``(bins, 2)`` (sides +1, -1)."""
    dpsi = _TWO_PI / bins
    ta = np.mod(np.arange(bins)[:, None] * dpsi + np.array([-0.5 * math.pi, 0.5 * math.pi]), _TWO_PI)
    tb = ta + dpsi
    ta.flags.writeable = tb.flags.writeable = False
    return ta, tb


def margin(prob):
    """Margin of the reach tests: above the rounding error of the geometry, at least ``eps``."""
    return max(prob.eps, 1e-11 * prob.scale)


def reach_table(prob, center, radius, disk=-1):
    """Reach of the tangent rays of the disk ``(center, radius)``: array ``(BINS, 2)`` (sides +1, -1).

    ``disk`` is the disk's index (-1 for the start point); it is never its own blocker, and for a
    positive-radius disk its blocked arcs give reach 0. One table of :func:`reach_tables`.
    """
    return reach_tables(prob, np.asarray(center, dtype=float)[None], np.array([float(radius)]),
                        np.array([int(disk)]))[0]


def reach_tables(prob, centers, radii, disks, nearest=None, runs=None):
    """:func:`reach_table` of several disks at once: array ``(len(disks), BINS, 2)``.

    ``centers`` ``(n, 2)``, ``radii`` ``(n,)`` and ``disks`` ``(n,)`` (index, or -1 for a point that
    is no disk). Every table is bounded by its :data:`NEAR` ``[0]`` nearest circles; the tables left
    with a few open bins are then bounded by the next nearest ones as well (on every bin: a bound
    from any subset of blockers is valid, and the minimum of valid bounds is one). ``nearest``: the
    indices ``(n, k)`` of the ``k`` circles nearest to each centre, nearest first, if known; ``runs``:
    the blocked runs ``(starts, ends)`` of ``disks`` (:meth:`.problem._Problem.runs_of`), if known.
    """
    nd = len(disks)
    T = np.full((nd, BINS, 2), np.inf)
    if prob.m < MIN_DISKS or prob.ncirc == 0 or nd == 0:
        return T
    circ, _ = _trees(prob)
    m = margin(prob)
    Tf = T.reshape(-1)
    compiled = use_compiled(prob)
    if compiled:
        from .compiled import cover_bins, open_counts

    ks = []
    for k_near in NEAR:  # (the rounds' numbers of nearest circles, up to all circles)
        ks.append(min(k_near, prob.ncirc))
        if ks[-1] >= prob.ncirc:
            break
    if compiled and nearest is not None and nearest.shape[1] >= ks[-1]:
        # every round and the blocked bins in one compiled pass
        from .compiled import reach_batch

        pos, base, starts, ends = _blocked_runs(prob, disks, runs)
        reach_batch(prob.C, prob.R, prob.eps, centers, radii, disks, nearest, np.array(ks, dtype=np.int64), OPEN_MAX,
                    m, _NO_OPEN, *_bin_dirs(), pos, base, starts, ends, *_bin_tangent_angles(BINS), T)
        return T
    sel = np.arange(nd)
    k_done = 0
    for k_near in NEAR:
        k = min(k_near, prob.ncirc)
        if nearest is not None and k <= nearest.shape[1]:
            idx = nearest[sel, :k]
        else:
            _, idx = circ.query(centers[sel], k=k)
        # a wider round adds only the circles beyond the previous round's
        idx = np.asarray(idx).reshape(len(sel), -1)[:, k_done:]
        tb, ci, open_ = np.repeat(sel, idx.shape[1]), idx.reshape(-1), None if k_done == 0 else np.isinf(T)
        if compiled:
            cover_bins(prob.C, prob.R, prob.eps, centers, radii, disks, tb, ci, m,
                       _NO_OPEN if open_ is None else open_, open_ is not None, *_bin_dirs(), T)
        else:
            _cover_bins(prob, Tf, centers, radii, disks, tb, ci, m, open_)
        k_done = k
        if k >= prob.ncirc:
            break
        # wider rounds only pay when not too many bins are left open (in open space, more blockers
        # close none)
        if compiled:
            n_open = np.empty(len(sel), dtype=np.int64)
            open_counts(T, sel, n_open)
        else:
            n_open = np.isinf(T[sel]).any(axis=2).sum(axis=1)
        sel = sel[(n_open > 0) & (n_open <= OPEN_MAX)]
        if not len(sel):
            break
    # a bin wholly on one blocked run has no valid row (bins that straddle angle 0 are left
    # alone). Both sides at once: ``(disks, BINS, 2)``, like ``T``.
    pos, base, starts, ends = _blocked_runs(prob, disks, runs)
    if len(starts):
        ta, tb = _bin_tangent_angles(BINS)
        ka, kb = base[:, None, None] + ta, base[:, None, None] + tb
        j = np.searchsorted(starts, ka, side="right") - 1
        jj = np.maximum(j, 0)
        # (strictly: a run is open, its end angles are free)
        inside = (j >= 0) & (starts[jj] < ka - 1e-9) & (ends[jj] > kb + 1e-9) & (tb <= _TWO_PI)
        sub = T[pos]
        sub[inside] = 0.0
        T[pos] = sub
    return T


_NO_RUNS = (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros(0))


def _blocked_runs(prob, disks, runs=None):
    """The positive-radius tables of ``disks`` (-1: a point) and their runs, for the blocked bins of
    :func:`reach_tables`: ``(pos, base, starts, ends)``, the positions in ``disks``, their key bases
    and the runs of those disks (:meth:`.problem._Problem.runs_of`: the same run as among all runs,
    or none that can hold a bin; ``runs`` if given, those of all of ``disks``, which are the same:
    a point-disk has none), built now; no runs when there are none."""
    pos = np.nonzero((disks >= 0) & ~prob.is_point[np.maximum(disks, 0)])[0]
    if len(pos):
        prob.ensure_arcs(disks[pos])
    if not (len(pos) and len(prob.run_start)):
        return _NO_RUNS
    base = prob.arcs.slot[disks[pos]] * _KEY
    return (pos, base) + tuple(prob.runs_of(base) if runs is None else runs)


def _cover_bins(prob, Tf, centers, radii, disks, tb, ci, m, open_=None):
    """Lower the reaches ``Tf`` (flat ``(tables, BINS, 2)``) by circles ``ci`` of tables ``tb``.

    A circle covers the bins of a side where ``|s cr - R| < r - slack`` and ``tau - slack >= m`` at
    the bin's centre (module docstring), which lie in one interval of directions: ``sin(psi - phi)``
    in ``s (R -+ (r - slack)) / D`` with ``cos(psi - phi) > 0``. Only the bins of that interval
    (widened by a bin either way against rounding) are evaluated, with the conditions themselves,
    so the reaches are those of a test of every bin. With ``open_`` (``(tables, BINS, 2)``, the
    open bins) only the intervals that meet an open bin of their side are evaluated (the finite
    bins then keep the bounds they have: any bound is valid). Both sides are handled in one pass
    (arrays ``(2, circles)``: side 0 is ``s = +1``).
    """
    dpsi = _TWO_PI / BINS
    cs, sn = _bin_dirs()
    r = prob.R[ci] - prob.eps - m
    dx = prob.C[ci] - centers[tb]
    D = np.hypot(dx[:, 0], dx[:, 1])
    slack = (0.5 * dpsi) * D
    rr = r - slack
    # (rr > 0 implies r > 0: the slack is not negative)
    ok = np.nonzero((rr > 0) & (D > 0) & (ci != disks[tb]))[0]
    tb = tb[ok]
    # the circles' values, one row each: dx, dy, slack, R of the table's disk, r - slack, D
    P = np.stack([dx[ok, 0], dx[ok, 1], slack[ok], radii[tb], rr[ok], D[ok]])
    dxx, dyy, sl, rad, rr, D = P
    phi = np.arctan2(dyy, dxx)
    if open_ is not None:
        # open bins of side 0, side 1 and either side, counted over three turns (an interval is one
        # range of them)
        o3 = np.moveaxis(open_, 2, 0)
        o3 = np.concatenate([o3, (o3[0] | o3[1])[None]])
        cum = np.zeros((3, len(open_), 3 * BINS + 1), dtype=np.int64)
        np.cumsum(np.tile(o3, (1, 1, 3)), axis=2, out=cum[:, :, 1:])
        # first a cheap screen: the circle's whole cone (both sides, a bin wider either way)
        # meets an open bin of either side
        w = np.arcsin(np.minimum(1.0, (rad + rr) / D))
        lo_b = np.minimum(np.maximum(np.floor((phi - w) / dpsi).astype(np.int64) - 2 + BINS, 0), 3 * BINS)
        hi_b = np.minimum(np.maximum(np.floor((phi + w) / dpsi).astype(np.int64) + 3 + BINS, 0), 3 * BINS)
        keep = np.nonzero(cum[2, tb, hi_b] - cum[2, tb, lo_b] > 0)[0]
        tb, P, phi = tb[keep], P[:, keep], phi[keep]
        dxx, dyy, sl, rad, rr, D = P
    # sin(psi - phi) in [lo, hi]: side 0 (s = +1) (R - rr, R + rr) / D, side 1 the negated ones
    lo0 = (rad - rr) / D
    hi0 = (rad + rr) / D
    X = np.stack([lo0, hi0, -hi0, -lo0])
    A = phi + np.arcsin(np.minimum(np.maximum(X, -1.0), 1.0))
    b0 = np.floor(A[0::2] / dpsi - 0.5).astype(np.int64) - 1  # (2, circles)
    b1 = np.ceil(A[1::2] / dpsi - 0.5).astype(np.int64) + 1
    cnt = np.minimum(b1 - b0 + 1, BINS)
    valid = (X[0::2] < 1.0) & (X[1::2] > -1.0)
    if open_ is not None:
        lo_b = np.minimum(np.maximum(b0 + BINS, 0), 2 * BINS)
        sd = np.arange(2)[:, None]
        valid &= cum[sd, tb, lo_b + cnt] - cum[sd, tb, lo_b] > 0
    side, q = np.nonzero(valid)
    b0, cnt = b0[side, q], cnt[side, q]
    # one element per (circle, side, bin) of the intervals
    tot = int(cnt.sum())
    e = np.repeat(np.arange(len(q)), cnt)
    b = (np.arange(tot) + np.repeat(b0 - (np.cumsum(cnt) - cnt), cnt)) % BINS
    p = q[e]
    dxx, dyy, sl, rad, rr = dxx[p], dyy[p], sl[p], rad[p], rr[p]
    sgn = np.where(side == 0, 1.0, -1.0)[e]
    c, s_ = cs[b], sn[b]
    tau = dxx * c + dyy * s_
    cr = dxx * s_ - dyy * c  # n_+ . dx, with n_+ = u(psi - pi / 2)
    cover = (tau - sl >= m) & (np.abs(sgn * cr - rad) < rr)
    flat = (tb * (2 * BINS))[q][e] + 2 * b + side[e]
    np.minimum.at(Tf, flat[cover], (tau + sl)[cover])


def rows_reachable(prob, T, center, dep, arr):
    """Whether each candidate segment ``dep -> arr`` (tangent at ``dep`` to the disk at ``center``)
    is shorter than its bin's reach (rows where this is False are surely blocked)."""
    return rows_reachable_of(prob, T[None], np.zeros(len(dep), dtype=np.int64), center, dep, arr)


def rows_reachable_of(prob, T, a, center, dep, arr):
    """:func:`rows_reachable` with several tables ``T`` ``(n, BINS, 2)``: row ``r`` is tangent to
    the disk at ``center[r]`` (or ``center``) and uses table ``a[r]``."""
    if np.isinf(T).all():
        return np.ones(len(dep), dtype=bool)
    if use_compiled(prob):
        from .compiled import rows_within_reach

        out = np.empty(len(dep), dtype=bool)
        rows_within_reach(T, np.asarray(a, dtype=np.int64), np.asarray(center, dtype=float).reshape(-1, 2),
                          dep, arr, margin(prob), out)
        return out
    D = arr - dep
    L = np.hypot(D[:, 0], D[:, 1])
    psi = np.mod(np.arctan2(D[:, 1], D[:, 0]), _TWO_PI)
    b = np.minimum((psi / (_TWO_PI / BINS)).astype(np.int64), BINS - 1)
    n = dep - center
    side = np.where(n[:, 0] * D[:, 1] - n[:, 1] * D[:, 0] >= 0.0, 0, 1)
    # the largest reach of the bin and its two neighbours: a direction computed from rounded points
    # may fall one bin off (only for segments near the margin in length, which are kept anyway)
    tw = np.maximum(np.maximum(T[a, b, side], T[a, b - 1, side]), T[a, (b + 1) % BINS, side])
    return L < tw + margin(prob)


def candidate_disks(prob, T, center, radius, disks):
    """The disks of ``disks`` that may hold the far end of a segment shorter than its reach."""
    if len(disks) == 0 or np.isinf(T).all():
        return disks
    _, j = candidate_pairs(prob, T[None], np.asarray(center, dtype=float)[None], np.array([float(radius)]),
                           np.array([-1]), disks)
    return disks[j]


#: a table's candidate disks are looked up in the k-d tree (:func:`_near_candidates`) when its
#: largest reach's disc covers less than this share of the bounds' area
NEAR_SHARE = 0.1


def _near_candidates(prob, T, centers, radii, disks, m):
    """The disks of ``disks`` that :func:`.compiled_candidates.kept_pairs` looks at for each table, as
    ``(first, count, col)``: table ``a``'s are ``disks[col[first[a]:first[a] + count[a]]]``, or every
    disk where ``count[a] < 0``.

    A table without an open bin keeps no disk beyond ``rho = sqrt(R^2 + tf^2) + Rmax + 2 m`` (``tf``
    its largest reach): where that disc covers less than :data:`NEAR_SHARE` of the bounds' area,
    its candidates are those the k-d tree of the disk centres finds within ``rho`` widened against
    rounding (the mask tests ``rho`` itself); the other tables look at every disk.
    """
    nd, nj = len(T), len(disks)
    first, count = np.zeros(nd, dtype=np.int64), np.full(nd, -1, dtype=np.int64)
    tf = np.maximum(T[:, :, 0], T[:, :, 1]).max(axis=1)
    rho = np.sqrt(radii * radii + tf * tf) + float(prob.R.max()) + 2 * m
    x0, y0, x1, y1 = prob.bounds
    share = np.pi * rho * rho / max((x1 - x0) * (y1 - y0), 1e-300)
    near = np.nonzero(np.isfinite(rho) & (share < NEAR_SHARE))[0]
    if not len(near):
        return first, count, np.zeros(0, dtype=np.int64)
    # (unsorted: the kernel sorts each table's pairs, whatever order it looks at its disks in)
    found = _trees(prob)[1].query_ball_point(centers[near], rho[near] * (1 + 1e-9) + 1e-9 * prob.scale,
                                             return_sorted=False)
    lens = np.fromiter(map(len, found), dtype=np.int64, count=len(near))
    col = np.fromiter(chain.from_iterable(found), dtype=np.int64, count=int(lens.sum()))
    if nj != prob.m or not np.array_equal(disks, np.arange(nj)):
        pos = np.full(prob.m, -1, dtype=np.int64)
        pos[disks] = np.arange(nj)
        col = pos[col]
        ok = col >= 0  # (the disks of ``disks`` only)
        col = col[ok]
        lens = np.bincount(np.repeat(np.arange(len(near)), lens)[ok], minlength=len(near))
    count[near] = lens
    first[near] = np.cumsum(lens) - lens
    return first, count, col


#: tables that would look at every disk look only at those of the cells of a uniform grid that may
#: hold a candidate (:func:`.disk_grid.disk_cells`, :func:`.compiled_candidates.kept_pairs`); False: at every disk
CELLS = True
_NO_CELLS = (np.zeros(5), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64))


def candidate_pairs(prob, T, centers, radii, own, disks=None):
    """:func:`candidate_disks` of several tables at once: the pairs ``(a, j)`` (sorted) such that
    table ``a`` (centre ``centers[a]``, radius ``radii[a]``, disk ``own[a]`` or -1) may have a row
    shorter than its reach ending on disk ``disks[j]`` (default: every disk; ``own[a]`` excluded).

    A segment from table ``a``'s disk to disk ``j`` (centre distance ``d``, radii sum ``Rs < d``)
    points within ``asin(Rs / d)`` of the centres' direction and is at least ``sqrt(d^2 - Rs^2)``
    long; :func:`rows_reachable` keeps it only if it is shorter than the largest reach of its bin and
    the two next to it (plus the margin). So disk ``j`` is kept only if some bin of its direction
    cone, widened by the rounding bin and those neighbours, has a reach above that length (the
    largest reach over the cone is read from a sparse table of window maxima, over three turns so
    that a cone through angle 0 is one range).
    """
    nd = len(T)
    if (prob.m if disks is None else len(disks)) == 0 or nd == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    m = margin(prob)
    if use_compiled(prob):
        from .compiled_candidates import kept_pairs

        every = disks is None
        disks = np.arange(prob.m) if every else np.asarray(disks, dtype=np.int64)
        centers = np.ascontiguousarray(centers, dtype=float)
        radii = np.ascontiguousarray(radii, dtype=float)
        first, count, col = _near_candidates(prob, T, centers, radii, disks, m)
        box, start, items = disk_cells(prob) if every and CELLS else _NO_CELLS
        return kept_pairs(T, centers, radii, np.asarray(own, dtype=np.int64), prob.C, prob.R, disks, first, count,
                          col, m, box, start, items)
    if disks is None:
        disks = np.arange(prob.m)
    keep = np.ones((nd, len(disks)), dtype=bool)
    ab = np.nonzero(~np.isinf(T).all(axis=(1, 2)))[0]
    if len(ab):
        Tm = np.maximum(T[ab, :, 0], T[ab, :, 1])  # the larger reach of the two sides, per bin
        Cj = prob.C[disks]
        dx = Cj[:, 0] - centers[ab, :1]  # (tables, disks)
        dy = Cj[:, 1] - centers[ab, 1:]
        d = np.hypot(dx, dy)
        Rs = radii[ab][:, None] + prob.R[disks]
        # a table with no open bin reaches no disk beyond its largest finite reach (module docstring)
        tf = Tm.max(axis=1)
        rho = np.where(np.isfinite(tf), np.sqrt(radii[ab] ** 2 + tf * tf) + float(prob.R.max()) + 2 * m, np.inf)
        beyond = d > rho[:, None]
        keep[ab] = ~beyond
        ai, ji = np.nonzero((d > Rs * (1 + 1e-9) + m) & ~beyond)  # the others overlap (or touch): kept
        df, Rf = d[ai, ji], Rs[ai, ji]
        phi = np.arctan2(dy[ai, ji], dx[ai, ji])
        al = np.arcsin(np.minimum(1.0, Rf / df)) + 1e-9
        dpsi = _TWO_PI / BINS
        lo = np.floor((phi - al) / dpsi).astype(np.int64) - 2 + BINS
        hi = np.floor((phi + al) / dpsi).astype(np.int64) + 2 + BINS
        span = hi - lo + 1 >= BINS
        lo, hi = np.maximum(lo, 0), np.minimum(hi, 3 * BINS - 1)
        ln = np.maximum(hi - lo + 1, 1)
        lev = np.frexp(ln)[1] - 1  # floor(log2(ln))
        # window maxima of the reach over three turns, only up to the widest level asked for:
        # lv[l, t, b] = max Tm[t, b : b + 2^l]
        top_lev = int(lev.max()) if len(lev) else 0
        lv = np.empty((top_lev + 1, len(ab), 3 * BINS))
        lv[0] = np.tile(Tm, (1, 3))
        for k in range(1, top_lev + 1):
            w = 1 << (k - 1)
            lv[k, :, -w:] = lv[k - 1, :, -w:]
            np.maximum(lv[k - 1, :, :-w], lv[k - 1, :, w:], out=lv[k, :, :-w])
        top = np.maximum(lv[lev, ai, lo], lv[lev, ai, hi - (1 << lev) + 1])
        lmin = np.sqrt(np.maximum(df * df - Rf * Rf, 0.0)) * (1 - 1e-9)
        # beyond the largest finite reach only an open bin of its cone reaches a disk
        t_fin = np.where(np.isinf(Tm), -np.inf, Tm).max(axis=1)
        rho_fin = np.sqrt(radii[ab] ** 2 + t_fin * t_fin) + float(prob.R.max()) + 2 * m
        far = df > rho_fin[ai]
        keep[ab[ai], ji] = span | ((lmin < top + 2 * m) & ~(far & np.isfinite(top)))
    keep &= disks[None] != own[:, None]
    return np.nonzero(keep)
