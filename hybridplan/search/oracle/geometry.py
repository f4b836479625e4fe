"""Geometry kernels of the oracle: the bucket grid of disks, circle/segment crossings, tangents."""

from __future__ import annotations

import math
from itertools import chain

import numpy as np

from ...geometry.arcs import line_circle_params

_TWO_PI = 2.0 * math.pi
#: spacing of the per-disk angle keys ``disk * _KEY + angle``; angles used live in [-1, 2 pi + 1]
_KEY = 16.0

# ------------------------------------------------------------------------------------------------
# geometry helpers
# ------------------------------------------------------------------------------------------------
def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _unit(theta):
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def stable_order(keys, bound):
    """``np.argsort(keys, kind="stable")`` for integer keys in ``[0, bound)``, faster: a radix sort of
    16-bit keys where they fit, else a sort of the distinct keys ``key * n + index`` (the same order)."""
    n = len(keys)
    if bound <= 1 << 16:
        return np.argsort(keys.astype(np.uint16), kind="stable")
    if bound * max(n, 1) < 1 << 62:
        return np.sort(keys * n + np.arange(n)) % n
    return np.argsort(keys, kind="stable")


class _DiskBuckets:
    """Uniform bucket grid over the bounds; each disk is listed in every cell its bounding box meets.

    Used to find the disks that may contain a point or cross a short sub-segment without testing
    all of them: a disk that contains a point ``p`` (inside the bounds) is listed in ``p``'s cell.
    """

    def __init__(self, bounds, centers, radii, h, extents=None):
        """``extents`` ``(n, 2)``: list boxes of these half-sides instead (not squares of ``radii``)."""
        self.x0, self.y0 = bounds[0], bounds[1]
        self.h = h
        self.nx = max(1, int(math.ceil((bounds[2] - bounds[0]) / h)))
        self.ny = max(1, int(math.ceil((bounds[3] - bounds[1]) / h)))
        n = len(radii)
        if n == 0:
            self._lists = (np.zeros(self.nx * self.ny + 1, dtype=np.int64), np.zeros(0, dtype=np.int64))
            self.span = np.zeros((4, 0), dtype=np.int64)
            return
        half = radii[:, None] if extents is None else extents
        ix0, iy0 = self.cell_xy(centers - half)
        ix1, iy1 = self.cell_xy(centers + half)
        # the cells of disk k are the block span[0, k] .. span[2, k] (x) by span[1, k] .. span[3, k] (y)
        self.span = np.stack([ix0, iy0, ix1, iy1])
        self._lists = None  # the cells' lists, built when first gathered (small worlds use span)

    @property
    def lists(self):
        """``(start, items)``: the disks of cell ``c`` are ``items[start[c] : start[c + 1]]``."""
        if self._lists is None:
            ix0, iy0, ix1, iy1 = self.span
            wx, wy = ix1 - ix0 + 1, iy1 - iy0 + 1
            cnt = wx * wy
            disk = np.repeat(np.arange(len(cnt)), cnt)
            local = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            cx = ix0[disk] + local % wx[disk]
            cy = iy0[disk] + local // wx[disk]
            cell = cx * self.ny + cy
            nc = self.nx * self.ny
            order = stable_order(cell, nc)
            self._lists = (np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=nc))]), disk[order])
        return self._lists

    def cell_xy(self, pts):
        # (np.minimum / np.maximum: np.clip's value, without its Python-level dispatch)
        ix = np.minimum(np.maximum(np.floor((pts[..., 0] - self.x0) / self.h), 0), self.nx - 1).astype(np.int64)
        iy = np.minimum(np.maximum(np.floor((pts[..., 1] - self.y0) / self.h), 0), self.ny - 1).astype(np.int64)
        return ix, iy

    def listed(self, ix0, iy0, ix1, iy1):
        """Whether each disk is listed in some cell of the block ``ix0 .. ix1`` by ``iy0 .. iy1``
        (arrays ``(n,)``): ``(n, disks)``, the pairs :meth:`gather` would give for those cells,
        as one mask (for few disks)."""
        sp = self.span
        return ((ix0[:, None] <= sp[2]) & (ix1[:, None] >= sp[0])
                & (iy0[:, None] <= sp[3]) & (iy1[:, None] >= sp[1]))

    def gather(self, cells, owner):
        """Expand ``(owner, cell)`` pairs into ``(owner, disk)`` pairs for the disks of each cell."""
        start, items = self.lists
        s = start[cells]
        cnt = start[cells + 1] - s
        tot = int(cnt.sum())
        if tot == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        own = np.repeat(owner, cnt)
        pos = np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(s, cnt)
        return own, items[pos]


def _circle_segment_angles(o, r, a, b):
    """Angles on circles ``(o, r)`` where they meet segments ``[a, b]`` (pairs broadcast), flat arrays."""
    d = b - a
    t = line_circle_params(a, b, o, r)
    out_idx, out_ang = [], []
    for k in (0, 1):
        tk = t[..., k]
        m = (tk >= -1e-12) & (tk <= 1 + 1e-12)  # false where NaN (no meeting)
        p = a + np.where(m, tk, 0.0)[..., None] * d - o
        out_idx.append(np.nonzero(m))
        out_ang.append(np.arctan2(p[..., 1], p[..., 0])[m])
    return out_idx, out_ang



# ------------------------------------------------------------------------------------------------
# tangents
# ------------------------------------------------------------------------------------------------
def _point_tangents(P, C, R, disks):
    """Tangent segments from point ``P`` to disks (indices ``disks``): (Q, disk, theta).

    The tangents at ``phi + al`` of every disk first, then those at ``phi - al`` (a point-disk has
    one tangent, to itself); both sets are computed in one array and selected with one mask."""
    Cd, Rd = C[disks], R[disks]
    v = P - Cd
    d = np.linalg.norm(v, axis=1)
    phi = np.arctan2(v[:, 1], v[:, 0])
    ok = d > 0
    al = np.arccos(np.clip(Rd / np.where(ok, d, 1.0), 0.0, 1.0))
    th = np.mod(np.stack([phi + al, phi - al]), _TWO_PI)
    sgn, col = np.nonzero(np.stack([ok, ok & (Rd != 0)]))
    th = th[sgn, col]
    return Cd[col] + Rd[col][:, None] * _unit(th), disks[col], th


def _wrap_angle(x):
    """``np.mod(x, 2 pi)`` for ``x`` in ``[-2 pi, 4 pi)``, the same values with fewer passes: there
    ``fmod`` is ``x`` or ``x - 2 pi``, both exact, and a negative ``x`` gets ``2 pi`` added (rounded, as
    ``np.mod`` does); zeros come out positive, as from ``np.mod``."""
    return np.where(x < 0.0, x + _TWO_PI, np.where(x >= _TWO_PI, x - _TWO_PI, x + 0.0))


def pair_angles(C, R, I, J):
    """The angles of the bitangents of disk pairs ``(I, J)``, per pair: ``(phi, bo, bi, outer_ok,
    both_pt, inner)``. The outer ones are at ``phi +- bo`` on both disks, the inner ones at ``phi +-
    bi`` on disk ``I`` and opposite on disk ``J`` (before wrapping into ``[0, 2 pi)``); ``outer_ok``:
    the pair has outer bitangents (both when ``~both_pt``, one for two point-disks), ``inner``: inner
    ones (none with a point-disk: they coincide with the outer ones)."""
    x, y = C[:, 0], C[:, 1]
    dx = x[J] - x[I]
    dy = y[J] - y[I]
    d = np.sqrt(dx * dx + dy * dy)  # what np.linalg.norm(C[J] - C[I], axis=1) computes
    phi = np.arctan2(dy, dx)
    RI, RJ = R[I], R[J]
    both_pt = (RI == 0) & (RJ == 0)
    any_pt = (RI == 0) | (RJ == 0)
    outer_ok = d > np.abs(RI - RJ)
    dd = np.where(d > 0, d, 1.0)
    bo = np.arccos(np.clip((RI - RJ) / dd, -1.0, 1.0))
    inner_ok = d > RI + RJ
    bi = np.arccos(np.clip((RI + RJ) / dd, -1.0, 1.0))
    # outer: the same normal at both ends, a pair of points needs only one segment; inner:
    # opposite normals, with a point-disk they coincide with the outer ones
    return phi, bo, bi, outer_ok, both_pt, inner_ok & ~any_pt


def _bitangent_angles(C, R, I, J, tag=None):
    """The bitangents of disk pairs ``(I, J)`` as angles: ``(I, J, typ, thI, thJ)`` per bitangent,
    where ``typ`` is 0/1 for the outer ones and 2/3 for the inner ones, and ``thI`` / ``thJ`` are the
    tangent points' angles on disks ``I`` / ``J`` in ``[0, 2 pi)``. With ``tag`` (one value per
    pair) the tag of each bitangent's pair is returned too, as a sixth array.

    Ordered by type, then as the pairs; the four types are computed in one flat array of
    ``4 * pairs`` and selected with one mask (the inner ones, types 2 and 3, come last)."""
    phi, bo, bi, outer_ok, both_pt, inner = pair_angles(C, R, I, J)
    n = len(phi)
    k = np.flatnonzero(np.concatenate([outer_ok, outer_ok & ~both_pt, inner, inner]))
    typ = k // max(n, 1)
    col = k - typ * n
    th = np.concatenate([phi + bo, phi - bo, phi + bi, phi - bi])[k]
    s = int(np.searchsorted(k, 2 * n))  # the inner ones: the other end is opposite
    tJ = np.concatenate([th[:s], th[s:] + math.pi])
    out = (I[col], J[col], typ, _wrap_angle(th), _wrap_angle(tJ))
    if tag is not None:
        return out + (tag[col],)
    return out


def _bitangents(C, R, I, J):
    """Outer and inner bitangents of disk pairs ``(I, J)``: (P, Q, dI, dJ, thI, thJ)."""
    dI, dJ, _, tI, tJ = _bitangent_angles(C, R, I, J)
    P = C[dI] + R[dI][:, None] * _unit(tI)
    Q = C[dJ] + R[dJ][:, None] * _unit(tJ)
    return P, Q, dI, dJ, tI, tJ


#: at most this many (query, box) comparisons are made as one dense table (:func:`box_pairs`)
DENSE_BOX_PAIRS = 1 << 18


def box_pairs(ql, qh, bl, bh):
    """Every query box ``[ql[i], qh[i]]`` and target box ``[bl[k], bh[k]]`` (``(n, 2)`` and ``(P, 2)``
    corners) that meet, ``qh >= bl`` and ``ql <= bh`` in both coordinates (closed boxes), as index
    arrays ``(i, k)`` in row-major order: what ``np.nonzero`` of the dense ``(n, P)`` table gives.

    Up to :data:`DENSE_BOX_PAIRS` comparisons the table is built as it is; beyond, a k-d tree of the
    query boxes' centres gives, for each target box, the queries whose bounding circles can meet its
    own (a superset, with slack for rounding), and only those pairs are compared, with the same
    comparisons. Either way the pairs are the same.
    """
    n, p = len(ql), len(bl)
    if n * p <= DENSE_BOX_PAIRS:
        near = ((qh[:, None, 0] >= bl[None, :, 0]) & (qh[:, None, 1] >= bl[None, :, 1])
                & (ql[:, None, 0] <= bh[None, :, 0]) & (ql[:, None, 1] <= bh[None, :, 1]))
        return np.nonzero(near)
    from scipy.spatial import cKDTree

    qc, tc = 0.5 * (ql + qh), 0.5 * (bl + bh)
    rq = 0.5 * np.hypot(qh[:, 0] - ql[:, 0], qh[:, 1] - ql[:, 1])
    rt = 0.5 * np.hypot(bh[:, 0] - bl[:, 0], bh[:, 1] - bl[:, 1])
    mag = max(float(np.max(np.abs(qc))), float(np.max(np.abs(tc))), float(rq.max()), float(rt.max()))
    hits = cKDTree(qc).query_ball_point(tc, rt + float(rq.max()) + 1e-9 * mag, return_sorted=False)
    lens = np.fromiter(map(len, hits), dtype=np.int64, count=p)
    k = np.repeat(np.arange(p), lens)
    i = np.fromiter(chain.from_iterable(hits), dtype=np.int64, count=int(lens.sum()))
    keep = ((qh[i, 0] >= bl[k, 0]) & (qh[i, 1] >= bl[k, 1]) & (ql[i, 0] <= bh[k, 0]) & (ql[i, 1] <= bh[k, 1]))
    i, k = i[keep], k[keep]
    order = np.lexsort((k, i))
    return i[order], k[order]
