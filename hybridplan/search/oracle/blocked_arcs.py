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

import numpy as np
from scipy.spatial import cKDTree

from .geometry import _KEY, _TWO_PI, _circle_segment_angles, _unit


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
        self._pos = np.nonzero(~prob.is_point)[0]
        self._tree = cKDTree(prob.C[self._pos]) if len(self._pos) > 1 else None
        self._rmax = float(prob.R[self._pos].max()) if len(self._pos) else 0.0

    def build_all(self):
        """Build every disk's runs (slot = disk order)."""
        self.ensure(np.arange(self.prob.m))

    def ensure(self, disks):
        """Build the runs of the disks of ``disks`` (indices, any order, repeats allowed) not built yet."""
        disks = np.asarray(disks, dtype=np.int64).reshape(-1)
        new = disks[~self.built[disks]]
        if len(new):
            self._build(np.unique(new))

    def _build(self, disks):
        prob = self.prob
        slots = self.n_slots + np.arange(len(disks))
        self.slot[disks] = slots
        self.built[disks] = True
        self.n_slots += len(disks)
        s, en, covered = self._runs(disks, slots)
        self.covered[disks] = covered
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
        # disk-disk crossings
        if self._tree is not None:
            nb = self._tree.query_ball_point(C, R + self._rmax + e, return_sorted=False)
            lens = np.fromiter((len(x) for x in nb), dtype=np.int64, count=n)
            I = np.repeat(np.arange(n), lens)
            J = self._pos[np.fromiter((j for x in nb for j in x), dtype=np.int64, count=int(lens.sum()))]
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
        # the sides of the bounds
        x0, y0, x1, y1 = prob.bounds
        for k, val in ((0, x0), (0, x1), (1, y0), (1, y1)):
            q = (val - C[:, k]) / R
            m = np.abs(q) <= 1
            base = np.arccos(np.clip(q[m], -1, 1)) if k == 0 else np.arcsin(np.clip(q[m], -1, 1))
            ii = np.nonzero(m)[0]
            idx_list += [ii, ii]
            ang_list += [base, -base] if k == 0 else [base, math.pi - base]
        # polygons: crossings with the (offset) edges; own vertex disks: the edge normals
        owner = prob.owner[disks]
        for pi, (v, box, poly) in enumerate(prob.polys):
            near = np.all(C + R[:, None] >= box[:2], axis=1) & np.all(C - R[:, None] <= box[2:], axis=1)
            ii = np.nonzero(near)[0]
            if len(ii) == 0:
                continue
            a, b = v, np.roll(v, -1, axis=0)
            ed = b - a
            nrm = np.stack([ed[:, 1], -ed[:, 0]], axis=1) / np.linalg.norm(ed, axis=1)[:, None]  # outward (ccw)
            if prob.cp > 0:
                sa = np.concatenate([a + prob.cp * nrm, a - prob.cp * nrm])
                sb = np.concatenate([b + prob.cp * nrm, b - prob.cp * nrm])
            else:
                sa, sb = a, b
            (w1, w2), (g1, g2) = _circle_segment_angles(C[ii][:, None, :], R[ii][:, None], sa[None], sb[None])
            idx_list += [ii[w1[0]], ii[w2[0]]]
            ang_list += [g1, g2]
            own = np.nonzero(owner == pi)[0]
            if len(own):
                # which vertex each own disk sits on, and the normals of its two edges
                vid = np.argmin(np.linalg.norm(C[own][:, None, :] - v[None], axis=2), axis=1)
                n_out = nrm[vid]
                n_in = nrm[(vid - 1) % len(v)]
                idx_list += [own, own]
                ang_list += [np.arctan2(n_out[:, 1], n_out[:, 0]), np.arctan2(n_in[:, 1], n_in[:, 0])]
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
