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

Far disks need not be looked at: a segment from disk ``i`` to disk ``j`` (``d = |C_j - C_i| > R_i +
R_j``) points within ``asin((R_i + R_j) / d)`` of ``C_j - C_i`` and is at most ``sqrt(R_i^2 + L^2) +
R_j`` from ``C_i`` at its far end, so :func:`candidate_disks` keeps only the disks within the
largest finite reach, plus those whose direction cone meets a bin of infinite reach.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .geometry import _TWO_PI

#: number of direction bins of a reach table
BINS = 256
#: number of nearest circles tried as blockers (a second, wider round is tried if a few bins stay open)
NEAR = (24, 96)
#: with fewer disks than this a table is built whole (the bounds would cost more than they save)
MIN_DISKS = 150


def _trees(prob):
    """k-d trees of the circle centres (blockers) and of all disk centres (candidates), built once."""
    tr = getattr(prob, "_reach_trees", None)
    if tr is None:
        nc = prob.ncirc
        circ = cKDTree(prob.C[:nc]) if nc else None
        disks = cKDTree(prob.C) if prob.m else None
        tr = prob._reach_trees = (circ, disks)
    return tr


def _bin_dirs():
    """Unit directions ``(cos, sin)`` of the bins' centres."""
    psi = (np.arange(BINS) + 0.5) * (_TWO_PI / BINS)
    return np.cos(psi), np.sin(psi)


def margin(prob):
    """Margin of the reach tests: above the rounding error of the geometry, at least ``eps``."""
    return max(prob.eps, 1e-11 * prob.scale)


def reach_table(prob, center, radius, disk=-1):
    """Reach of the tangent rays of the disk ``(center, radius)``: array ``(BINS, 2)`` (sides +1, -1).

    ``disk`` is the disk's index (-1 for the start point); it is never its own blocker, and for a
    positive-radius disk its blocked arcs give reach 0.
    """
    T = np.full((BINS, 2), np.inf)
    if prob.m < MIN_DISKS or prob.ncirc == 0:
        return T
    circ, _ = _trees(prob)
    m = margin(prob)
    dpsi = _TWO_PI / BINS
    cs_all, sn_all = _bin_dirs()
    center = np.asarray(center, dtype=float)
    cols = np.arange(BINS)
    k_done = 0
    for k_near in NEAR:
        k = min(k_near, prob.ncirc)
        _, idx = circ.query(center, k=k)
        # a wider round adds only the circles beyond the previous round's, and only on the bins
        # left open: a bound from any subset of blockers is valid (the finite bins keep theirs)
        idx = np.atleast_1d(idx)[k_done:]
        idx = idx[idx != disk]
        r = prob.R[idx] - prob.eps - m
        keep = r > 0
        idx, r = idx[keep], r[keep]
        if len(idx) == 0:
            break
        cs, sn = cs_all[cols], sn_all[cols]
        dx = prob.C[idx] - center
        dist = np.hypot(dx[:, 0], dx[:, 1])
        slack = (0.5 * dpsi) * dist[:, None]
        tau = dx[:, :1] * cs + dx[:, 1:] * sn  # (K, bins)
        cr = dx[:, :1] * sn - dx[:, 1:] * cs  # n_+ . dx, with n_+ = u(psi - pi / 2)
        ahead = tau - slack >= m
        reach = tau + slack
        rr = r[:, None] - slack
        for side, sgn in ((0, 1.0), (1, -1.0)):
            cover = ahead & (np.abs(sgn * cr - radius) < rr)
            T[cols, side] = np.minimum(T[cols, side], np.min(np.where(cover, reach, np.inf), axis=0))
        k_done = k
        # wider rounds only pay when a few bins are left open (in open space, more blockers close none)
        open_ = np.isinf(T).any(axis=1)
        n_open = int(open_.sum())
        if n_open == 0 or n_open > BINS // 4 or k >= prob.ncirc:
            break
        cols = np.nonzero(open_)[0]
    if disk >= 0 and not prob.is_point[disk]:
        prob.ensure_arcs([disk])
        base = prob.arc_base(disk)
    if disk >= 0 and not prob.is_point[disk] and len(prob.run_start):
        # tangent points of a bin: theta = psi - s pi / 2 over the bin; a bin wholly on one blocked
        # run has no valid row (bins that straddle angle 0 are left alone)
        for side, shift in ((0, -0.5 * math.pi), (1, 0.5 * math.pi)):
            ta = np.mod(np.arange(BINS) * dpsi + shift, _TWO_PI)
            tb = ta + dpsi
            ka, kb = base + ta, base + tb
            j = np.searchsorted(prob.run_start, ka, side="right") - 1
            jj = np.maximum(j, 0)
            # (strictly: a run is open, its end angles are free)
            inside = (j >= 0) & (prob.run_start[jj] < ka - 1e-9) & (prob.run_end[jj] > kb + 1e-9) & (tb <= _TWO_PI)
            T[inside, side] = 0.0
    return T


def rows_reachable(prob, T, center, dep, arr):
    """Whether each candidate segment ``dep -> arr`` (tangent at ``dep`` to the disk at ``center``)
    is shorter than its bin's reach (rows where this is False are surely blocked)."""
    if np.isinf(T).all():
        return np.ones(len(dep), dtype=bool)
    D = arr - dep
    L = np.hypot(D[:, 0], D[:, 1])
    psi = np.mod(np.arctan2(D[:, 1], D[:, 0]), _TWO_PI)
    b = np.minimum((psi / (_TWO_PI / BINS)).astype(np.int64), BINS - 1)
    n = dep - center
    side = np.where(n[:, 0] * D[:, 1] - n[:, 1] * D[:, 0] >= 0.0, 0, 1)
    # the largest reach of the bin and its two neighbours: a direction computed from rounded points
    # may fall one bin off (only for segments near the margin in length, which are kept anyway)
    Tw = np.maximum(np.maximum(T, np.roll(T, 1, axis=0)), np.roll(T, -1, axis=0))
    return L < Tw[b, side] + margin(prob)


def candidate_disks(prob, T, center, radius, disks):
    """The disks of ``disks`` that may hold the far end of a segment shorter than its reach."""
    if len(disks) == 0 or np.isinf(T).all():
        return disks
    m = margin(prob)
    finite = np.isfinite(T)
    open_bins = (~finite).any(axis=1)
    Rmax = float(prob.R.max()) if prob.m else 0.0
    tf = float(T[finite].max()) if finite.any() else 0.0
    rho = math.sqrt(radius * radius + tf * tf) + Rmax + 2 * m
    C = prob.C[disks]
    dx = C - center
    d = np.hypot(dx[:, 0], dx[:, 1])
    keep = d <= rho
    if open_bins.any():
        Rs = radius + prob.R[disks]
        far = ~keep
        if open_bins.all():
            keep[:] = True
        elif far.any():
            df, Rf = d[far], Rs[far]
            phi = np.arctan2(dx[far, 1], dx[far, 0])
            wide = df <= Rf * (1 + 1e-9) + m
            al = np.arcsin(np.minimum(1.0, Rf / np.maximum(df, 1e-300))) + 1e-9
            dpsi = _TWO_PI / BINS
            ba = np.floor((phi - al) / dpsi).astype(np.int64) - 1
            bb = np.floor((phi + al) / dpsi).astype(np.int64) + 1
            # open bins counted over three turns, so that a cone through angle 0 is one range
            cum = np.concatenate([[0], np.cumsum(np.tile(open_bins, 3))])
            span = bb - ba >= BINS
            ba_c = np.clip(ba + BINS, 0, 3 * BINS)
            bb_c = np.clip(bb + BINS + 1, 0, 3 * BINS)
            hit = cum[bb_c] - cum[ba_c] > 0
            keep[far] = wide | span | hit
    return disks[keep]
