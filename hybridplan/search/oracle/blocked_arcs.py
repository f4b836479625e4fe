"""Blocked arcs of the disks, built lazily: only for the disks a query touches, a batch at a time.

Each positive-radius disk's circle is split at every angle where it may cross an obstacle boundary
(other disks, offset polygon edges, the sides of the bounds, and for a polygon's vertex disk the two
edge normals that bound the exposed part); the midpoint of every piece is tested, and runs of
blocked pieces are shrunk by the angular tolerance ``eps / R`` (kept whole at angle 0 and 2 pi only
where a run continues across the cut: the disk's first and last pieces are both blocked).

The runs of all built disks live in two sorted key arrays, ``run_start`` and ``run_end``, with key
``slot * 16 + angle``: a disk's *slot* is the order in which it was built, so the runs of a new batch
are appended after the old ones and every key array stays sorted (positions into it stay valid).
With every disk built at once (:meth:`ArcRuns.build_all`, the full graph) the slot of a disk is its
index. Building the runs of one disk costs O(k) for k neighbours, so a lazy search that touches a few
hundred disks of a 10 000-disk world pays for those few hundred only.
"""

from __future__ import annotations

import math
from itertools import chain

import numpy as np
from scipy.spatial import cKDTree

from .geometry import _KEY, _TWO_PI, _circle_segment_angles, _unit, box_pairs

#: with at most this many positive-radius disks, the crossing disks are found among all of them
#: (one broadcast) instead of by a k-d tree query
SMALL = 64
#: once this share of a world's disks have their runs, the others are built at once: a search
#: that has come this far touches most of them, and one batch costs a third of many small ones
#: (random worlds of 1000 and 10 000 circles: 4 and 47 ms at once, against 13 and 88 ms lazily)
ALL_AFTER = 0.125


class ArcRuns:
    """The blocked runs of the disks of a :class:`.problem._Problem`, built on demand."""

    def __init__(self, prob):
        self.prob = prob
        m = prob.m
        self.slot = np.full(m, -1, dtype=np.int64)
        self.built = prob.is_point.copy()  # point-disks have no runs
        self.covered = np.zeros(m, dtype=bool)  # wholly blocked (valid where built)
        self.n_slots = 0
        self.run_start = np.zeros(0)
        self.run_end = np.zeros(0)
        # the runs of slot s are run_start[first[s]:first[s + 1]] (the slots' keys are increasing)
        self.first = np.zeros(1, dtype=np.int64)
        self._pos = np.nonzero(~prob.is_point)[0]
        self._tree = None  # k-d tree of the positive-radius disks, built when first needed
        self._poly = None  # the polygons' edge data, built when first needed
        self._rmax = float(prob.R[self._pos].max()) if len(self._pos) else 0.0

    def _neighbours(self):
        if self._tree is None:
            self._tree = cKDTree(self.prob.C[self._pos])
        return self._tree

    def _polygon_data(self):
        """The polygons' grown boxes ``(P, 4)``, their offset edges ``sa -> sb`` (every edge moved out
        by ``cp`` along its outward normal when ``cp > 0``, the edges themselves otherwise) grouped by
        polygon (:func:`_edge_groups`), and per disk the angles of the outward normals of the two
        edges at its vertex (NaN for other disks).

        Computed for all polygons at once with the arithmetic of a per-polygon pass: every value is
        the same, and the runs depend only on the set of cuts, not on their order."""
        if self._poly is not None:
            return self._poly
        prob = self.prob
        vs = [v for v, _, _ in prob.polys]
        k = np.array([len(v) for v in vs])
        first = np.cumsum(k) - k
        pid = np.repeat(np.arange(len(vs)), k)
        local = np.arange(int(k.sum())) - first[pid]
        a = np.concatenate(vs)
        b = a[first[pid] + (local + 1) % k[pid]]
        ed = b - a
        nrm = np.stack([ed[:, 1], -ed[:, 0]], axis=1) / np.linalg.norm(ed, axis=1)[:, None]  # outward (ccw)
        if prob.cp > 0:
            # the grown polygon's boundary is made of these outer offsets and the arcs of its convex
            # vertices' disks (a point at distance cp whose nearest point lies inside an edge is on
            # the edge's outer side; one nearest to a reflex vertex does not exist), so the circle's
            # crossings with them (and with the other disks) are every angle where its blocked
            # state can change
            sa, sb, pe = a + prob.cp * nrm, b + prob.cp * nrm, pid
        else:
            sa, sb, pe = a, b, pid
        n_out = np.full(prob.m, np.nan)
        n_in = np.full(prob.m, np.nan)
        own = np.nonzero((prob.owner >= 0) & ~prob.is_point)[0]
        if len(own):
            # which vertex each vertex disk sits on (the nearest vertex of its polygon, the first
            # of equals: vertices padded with inf), and the normals of its two edges
            po = prob.owner[own]
            vpad = np.full((len(vs), int(k.max()), 2), np.inf)
            vpad[pid, local] = a
            vid = np.argmin(np.linalg.norm(prob.C[own][:, None, :] - vpad[po], axis=2), axis=1)
            no = nrm[first[po] + vid]
            ni = nrm[first[po] + (vid - 1) % k[po]]
            n_out[own] = np.arctan2(no[:, 1], no[:, 0])
            n_in[own] = np.arctan2(ni[:, 1], ni[:, 0])
        box = np.stack([bx for _, bx, _ in prob.polys])
        self._poly = (box, sa, sb, _edge_groups(pe), n_out, n_in)
        return self._poly

    def build_all(self):
        """Build every disk's runs (slot = disk order)."""
        self.ensure(np.arange(self.prob.m))

    def ensure(self, disks):
        """Build the runs of the disks of ``disks`` (indices, any order, repeats allowed) not built yet;
        once :data:`ALL_AFTER` of the disks are built, build all the others with them."""
        disks = np.asarray(disks, dtype=np.int64).reshape(-1)
        new = disks[~self.built[disks]]
        if len(new):
            if self.n_slots + len(new) >= ALL_AFTER * self.prob.m:
                new = np.nonzero(~self.built)[0]
            self._build(np.unique(new))

    def _build(self, disks):
        prob = self.prob
        slots = self.n_slots + np.arange(len(disks))
        self.slot[disks] = slots
        self.built[disks] = True
        self.n_slots += len(disks)
        s, en, covered = self._runs(disks, slots)
        self.covered[disks] = covered
        self.first = np.concatenate([self.first[:-1], len(self.run_start) + np.searchsorted(s, slots * _KEY - 1.5),
                                     [len(self.run_start) + len(s)]])
        self.run_start = np.concatenate([self.run_start, s])
        self.run_end = np.concatenate([self.run_end, en])
        prob.run_start, prob.run_end = self.run_start, self.run_end

    def _runs(self, disks, slots):
        """Blocked runs (sorted start and end keys) of positive-radius ``disks``, and which are covered."""
        prob = self.prob
        e = prob.eps
        n = len(disks)
        C, R = prob.C[disks], prob.R[disks]
        idx_list, ang_list = [], []
        # disk-disk crossings: the pairs that cross are found the same way among all disks (few)
        # or among the k-d tree's neighbours (a superset of the crossing ones: the ball has slack e)
        I = J = None
        if len(self._pos) > 1 and len(self._pos) <= SMALL:
            I = np.repeat(np.arange(n), len(self._pos))
            J = np.tile(self._pos, n)
        elif len(self._pos) > 1:
            nb = self._neighbours().query_ball_point(C, R + self._rmax + e, return_sorted=False)
            lens = np.fromiter(map(len, nb), dtype=np.int64, count=n)
            I = np.repeat(np.arange(n), lens)
            J = self._pos[np.fromiter(chain.from_iterable(nb), dtype=np.int64, count=int(lens.sum()))]
        if I is not None:
            keep = disks[I] != J
            I, J = I[keep], J[keep]
            dv = prob.C[J] - C[I]
            d = np.hypot(dv[:, 0], dv[:, 1])
            RI, RJ = R[I], prob.R[J]
            m = (d < RI + RJ) & (d > np.abs(RI - RJ)) & (d > 0)
            I, dv, d, RI, RJ = I[m], dv[m], d[m], RI[m], RJ[m]
            phi = np.arctan2(dv[:, 1], dv[:, 0])
            al = np.arccos(np.clip((RI ** 2 + d ** 2 - RJ ** 2) / (2 * RI * d), -1.0, 1.0))
            idx_list += [I, I]
            ang_list += [phi - al, phi + al]
        # the sides of the bounds, all four at once: x = x0, x1 (arccos) and y = y0, y1 (arcsin)
        x0, y0, x1, y1 = prob.bounds
        q = (np.array([x0, x1, y0, y1]) - C[:, [0, 0, 1, 1]]) / R[:, None]
        ii, col = np.nonzero(np.abs(q) <= 1)  # (no clipping needed: |q| <= 1)
        q = q[ii, col]
        isx = col < 2
        ac, asn = np.arccos(q), np.arcsin(q)
        idx_list += [ii, ii]
        ang_list += [np.where(isx, ac, asn), np.where(isx, -ac, math.pi - asn)]
        # polygons: crossings with the (offset) edges of the polygons whose grown box each disk
        # meets, all (disk, edge) pairs at once; own vertex disks: the edge normals
        if prob.polys:
            box, sa, sb, groups, n_out, n_in = self._polygon_data()
            ii, kk = box_pairs(C - R[:, None], C + R[:, None], box[:, :2], box[:, 2:])
            ii, ee = _edges_of(ii, kk, groups)
            if len(ii):
                (w1, w2), (g1, g2) = _circle_segment_angles(C[ii], R[ii], sa[ee], sb[ee])
                idx_list += [ii[w1[0]], ii[w2[0]]]
                ang_list += [g1, g2]
            own = np.nonzero(prob.owner[disks] >= 0)[0]
            if len(own):
                idx_list += [own, own]
                ang_list += [n_out[disks[own]], n_in[disks[own]]]
        # always cut at 0 and 2 pi so that no piece wraps
        idx_list += [np.arange(n), np.arange(n)]
        ang_list += [np.zeros(n), np.full(n, _TWO_PI)]
        idx = np.concatenate(idx_list).astype(np.int64)
        ang = np.concatenate(ang_list)
        isend = ang == _TWO_PI
        ang = np.where(isend, _TWO_PI, np.mod(ang, _TWO_PI))
        order = np.lexsort((ang, idx))
        idx, ang = idx[order], ang[order]
        # pieces between consecutive cuts of the same disk
        same = idx[1:] == idx[:-1]
        pa, pb, pd = ang[:-1][same], ang[1:][same], idx[:-1][same]
        nonzero = pb > pa  # zero-length pieces neither start nor end runs
        pa, pb, pd = pa[nonzero], pb[nonzero], pd[nonzero]
        mpts = C[pd] + R[pd][:, None] * _unit(0.5 * (pa + pb))
        blocked = prob.points_blocked(mpts)
        prev_b = np.concatenate([[False], blocked[:-1] & (pd[1:] == pd[:-1])])
        next_b = np.concatenate([blocked[1:] & (pd[1:] == pd[:-1]), [False]])
        run_s = blocked & ~prev_b
        run_e = blocked & ~next_b
        tol_ang = np.minimum(e / np.maximum(R[pd], 1e-300), 0.1)
        # a run is kept whole at angle 0 (2 pi) only where it really continues across the cut, i.e.
        # the disk's last (first) piece is blocked too. A run that merely *starts* at 0 or *ends*
        # at 2 pi is shrunk like any other: on an axis-aligned polygon the edge normal at angle 0
        # bounds the exposed arc of a vertex disk, and the tangent point there (a segment along a
        # vertical grown edge) must stay valid.
        first_b = np.zeros(n, dtype=bool)
        last_b = np.zeros(n, dtype=bool)
        at0 = pa <= 0.0
        at2pi = pb >= _TWO_PI
        first_b[pd[at0]] = blocked[at0]
        last_b[pd[at2pi]] = blocked[at2pi]
        s = np.where((pa[run_s] <= 0.0) & last_b[pd[run_s]], -1.0, pa[run_s] + tol_ang[run_s])
        en = np.where((pb[run_e] >= _TWO_PI) & first_b[pd[run_e]], _TWO_PI + 1.0, pb[run_e] - tol_ang[run_e])
        d_s = pd[run_s]
        keep = s < en
        # a disk is wholly covered when one run goes from its first piece to its last
        covered = np.zeros(n, dtype=bool)
        covered[d_s[keep & (s <= -1.0) & (en >= _TWO_PI + 1.0)]] = True
        base = slots[d_s[keep]] * _KEY
        return np.sort(base + s[keep]), np.sort(base + en[keep]), covered


def _edge_groups(pe):
    """The edges of each polygon, edge ``e`` belonging to polygon ``pe[e]``: ``(edges sorted by
    polygon, then index; the first position of each polygon's; their counts)``."""
    counts = np.bincount(pe)
    return np.argsort(pe, kind="stable"), np.cumsum(counts) - counts, counts


def _edges_of(disk, poly, groups):
    """The ``(disk, edge)`` pairs of the ``(disk, polygon)`` pairs (``groups``: :func:`_edge_groups`),
    in row-major order (disk, then edge): what ``np.nonzero(near[:, pe])`` gives for the dense
    ``(disks, polygons)`` table ``near`` of those pairs."""
    by_poly, first, counts = groups
    n = counts[poly]
    d = np.repeat(disk, n)
    at = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    e = by_poly[np.repeat(first[poly], n) + at]
    order = np.lexsort((e, d))
    return d[order], e[order]
