"""Geometry kernels of the oracle: the bucket grid of disks, circle/segment crossings, tangents."""

from __future__ import annotations

import math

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


class _DiskBuckets:
    """Uniform bucket grid over the bounds; each disk is listed in every cell its bounding box meets.

    Used to find the disks that may contain a point or cross a short sub-segment without testing
    all of them: a disk that contains a point ``p`` (inside the bounds) is listed in ``p``'s cell.
    """

    def __init__(self, bounds, centers, radii, h):
        self.x0, self.y0 = bounds[0], bounds[1]
        self.h = h
        self.nx = max(1, int(math.ceil((bounds[2] - bounds[0]) / h)))
        self.ny = max(1, int(math.ceil((bounds[3] - bounds[1]) / h)))
        n = len(radii)
        if n == 0:
            self.start = np.zeros(self.nx * self.ny + 1, dtype=np.int64)
            self.items = np.zeros(0, dtype=np.int64)
            return
        ix0, iy0 = self.cell_xy(centers - radii[:, None])
        ix1, iy1 = self.cell_xy(centers + radii[:, None])
        wx, wy = ix1 - ix0 + 1, iy1 - iy0 + 1
        cnt = wx * wy
        disk = np.repeat(np.arange(n), cnt)
        local = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        cx = ix0[disk] + local % wx[disk]
        cy = iy0[disk] + local // wx[disk]
        cell = cx * self.ny + cy
        order = np.argsort(cell, kind="stable")
        self.items = disk[order]
        self.start = np.searchsorted(cell[order], np.arange(self.nx * self.ny + 1))

    def cell_xy(self, pts):
        ix = np.clip(np.floor((pts[..., 0] - self.x0) / self.h), 0, self.nx - 1).astype(np.int64)
        iy = np.clip(np.floor((pts[..., 1] - self.y0) / self.h), 0, self.ny - 1).astype(np.int64)
        return ix, iy

    def gather(self, cells, owner):
        """Expand ``(owner, cell)`` pairs into ``(owner, disk)`` pairs for the disks of each cell."""
        s = self.start[cells]
        cnt = self.start[cells + 1] - s
        tot = int(cnt.sum())
        if tot == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        own = np.repeat(owner, cnt)
        pos = np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(s, cnt)
        return own, self.items[pos]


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
    """Tangent segments from point ``P`` to disks (indices ``disks``): (Q, disk, theta)."""
    Cd, Rd = C[disks], R[disks]
    v = P - Cd
    d = np.linalg.norm(v, axis=1)
    phi = np.arctan2(v[:, 1], v[:, 0])
    ok = d > 0
    al = np.arccos(np.clip(Rd / np.where(ok, d, 1.0), 0.0, 1.0))
    pt = Rd == 0
    qs, ds, ts = [], [], []
    for sgn in (1.0, -1.0):
        m = ok if sgn > 0 else ok & ~pt  # a point-disk has one tangent, to itself
        th = np.mod(phi[m] + sgn * al[m], _TWO_PI)
        qs.append(Cd[m] + Rd[m][:, None] * _unit(th))
        ds.append(disks[m])
        ts.append(th)
    return np.concatenate(qs), np.concatenate(ds), np.concatenate(ts)


def _bitangent_angles(C, R, I, J, tag=None):
    """The bitangents of disk pairs ``(I, J)`` as angles: ``(I, J, typ, thI, thJ)`` per bitangent,
    where ``typ`` is 0/1 for the outer ones and 2/3 for the inner ones, and ``thI`` / ``thJ`` are the
    tangent points' angles on disks ``I`` / ``J`` in ``[0, 2 pi)``. With ``tag`` (one value per
    pair) the tag of each bitangent's pair is returned too, as a sixth array."""
    dv = C[J] - C[I]
    d = np.linalg.norm(dv, axis=1)
    phi = np.arctan2(dv[:, 1], dv[:, 0])
    RI, RJ = R[I], R[J]
    both_pt = (RI == 0) & (RJ == 0)
    any_pt = (RI == 0) | (RJ == 0)
    outer_ok = d > np.abs(RI - RJ)
    bo = np.arccos(np.clip((RI - RJ) / np.where(d > 0, d, 1.0), -1.0, 1.0))
    inner_ok = d > RI + RJ
    bi = np.arccos(np.clip((RI + RJ) / np.where(d > 0, d, 1.0), -1.0, 1.0))
    out = []
    for typ, sgn in ((0, 1.0), (1, -1.0)):
        # outer: the same normal at both ends; a pair of points needs only one segment
        m = outer_ok & ~(both_pt & (sgn < 0))
        th = phi[m] + sgn * bo[m]
        out.append((I[m], J[m], np.full(int(m.sum()), typ), th, th, m))
    for typ, sgn in ((2, 1.0), (3, -1.0)):
        # inner: opposite normals; with a point-disk they coincide with the outer ones
        m = inner_ok & ~any_pt
        th = phi[m] + sgn * bi[m]
        out.append((I[m], J[m], np.full(int(m.sum()), typ), th, th + math.pi, m))
    dI = np.concatenate([o[0] for o in out])
    dJ = np.concatenate([o[1] for o in out])
    typ = np.concatenate([o[2] for o in out])
    tI = np.mod(np.concatenate([o[3] for o in out]), _TWO_PI)
    tJ = np.mod(np.concatenate([o[4] for o in out]), _TWO_PI)
    if tag is not None:
        return dI, dJ, typ, tI, tJ, np.concatenate([tag[o[5]] for o in out])
    return dI, dJ, typ, tI, tJ


def _bitangents(C, R, I, J):
    """Outer and inner bitangents of disk pairs ``(I, J)``: (P, Q, dI, dJ, thI, thJ)."""
    dI, dJ, _, tI, tJ = _bitangent_angles(C, R, I, J)
    P = C[dI] + R[dI][:, None] * _unit(tI)
    Q = C[dJ] + R[dJ][:, None] * _unit(tJ)
    return P, Q, dI, dJ, tI, tJ


