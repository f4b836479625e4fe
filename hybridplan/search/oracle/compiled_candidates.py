"""The candidate disks of the lazy oracle's tables as one compiled loop (Numba): :func:`kept_pairs`.

:func:`.reach.candidate_pairs`'s test per (table, disk): the largest reach over a disk's direction
cone read by a loop over the cone's bins instead of a sparse table of window maxima (the same
maximum), after a screen by the widened eighth of the turn that holds the cone. A table without an
open bin looks only at the disks the k-d tree finds within its largest reach
(:func:`.reach._near_candidates`); the other tables look at the disks of the cells of a uniform
grid (:func:`.disk_grid.disk_cells`) that may hold a disk the test keeps: a cell is skipped only when
every point of it is beyond the disc of the table's largest (finite) reach and, for a table with
open bins, outside every wedge of open bins widened by the cell's half-diagonal. The disks it holds
are then dropped by the test anyway, so the pairs are those of a look at every disk.

Same conditions and arithmetic as the NumPy pass (see :mod:`.compiled`); ``tests/test_oracle.py``
and ``tests/test_oracle_passes.py`` compare them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["kept_pairs"]


@njit(cache=True, nogil=True)
def kept_pairs(T, centers, radii, own, C, R, disks, first, count, col, m, cell_box, cell_start, cell_items):
    """:func:`.reach.candidate_pairs`'s pairs ``(a, j)``: table ``a`` and the position ``j`` in ``disks``
    of each disk it keeps, sorted (as ``np.nonzero`` of a dense ``(tables, len(disks))`` mask gives
    them). Table ``a`` looks at the disks ``disks[col[first[a]:first[a] + count[a]]]``,
    or at every disk of ``disks`` where ``count[a] < 0`` (:func:`.reach._near_candidates`): then at
    those of the cells that may hold one it keeps (:func:`_cells_ahead`), given ``cell_box``,
    ``cell_start`` and ``cell_items``, a grid of the positions into ``disks`` (:func:`.disk_grid.disk_cells`;
    with no cell, ``cell_start`` of length 1, at every disk).

    Table ``a`` keeps disk ``j`` unless it lies beyond the table's largest finite reach and no bin
    of its direction cone is open, or every bin of that cone (widened by two bins either way) has a
    reach below the shortest segment to it; disks that overlap or touch the table's are kept, its
    own disk is not. Beyond the largest finite reach, a disk that meets no *wedge* of open bins
    (widened by bins against rounding) has no open bin in its cone: it is dropped without a square
    root or trigonometry (:func:`_open_wedges`, :func:`_in_wedges`).
    """
    nd, bins = T.shape[0], T.shape[1]
    dpsi = 2.0 * math.pi / bins
    Rmax = R.max() if len(R) else 0.0
    Tm = np.empty(bins)
    sector = bins // 8
    wide = np.empty(8)
    wedges = np.empty((_WEDGES, 4))
    n_cells = len(cell_start) - 1
    look = np.empty(len(disks) if n_cells > 0 else 0, np.int64)
    row = np.zeros(len(disks), np.bool_)  # the kept disks of the current table (reset after it)
    buf = np.empty(len(disks), np.int64)
    out_a = np.empty(max(16, 4 * len(disks)), np.int64)
    out_j = np.empty(len(out_a), np.int64)
    n_out = 0
    for a in range(nd):
        bounded = False
        tf = -np.inf
        t_fin = -np.inf
        for b in range(bins):
            v = max(T[a, b, 0], T[a, b, 1])
            Tm[b] = v
            if v != np.inf:
                bounded = True
                if v > t_fin:
                    t_fin = v
            if v > tf:
                tf = v
        # the largest reach over each eighth of the directions widened by half an eighth either
        # way: it bounds the cone of every disk whose direction lies in that eighth and whose cone
        # is narrower than a sixteenth (sin of its half-width at most 0.19: asin(x) <= pi x / 2)
        for o in range(8):
            w = -np.inf
            for b in range(o * sector - sector // 2, (o + 1) * sector + sector // 2):
                w = max(w, Tm[b % bins])
            wide[o] = w
        every = count[a] < 0
        n_look = len(disks) if every else count[a]
        rho = math.sqrt(radii[a] * radii[a] + tf * tf) + Rmax + 2 * m if tf != np.inf else np.inf
        is_open = bounded and tf == np.inf
        rho_fin = math.sqrt(radii[a] * radii[a] + t_fin * t_fin) + Rmax + 2 * m if bounded else np.inf
        n_wedges = _open_wedges(Tm, wedges) if is_open else -1
        # (squared, widened against rounding: a disk beyond is surely beyond rho_fin)
        far2 = rho_fin * rho_fin * (1 + 1e-12)
        cx, cy = centers[a, 0], centers[a, 1]
        walk = every and bounded and (n_wedges >= 0 or not is_open) and n_cells > 0
        if walk:
            reach = max(rho_fin if is_open else rho, (radii[a] + Rmax) * (1 + 1e-9) + m)
            n_look = _cells_ahead(cell_box, cell_start, cell_items, cx, cy, reach, radii[a] + Rmax, wedges,
                                  n_wedges if is_open else 0, look)
        for i in range(n_look):
            e = look[i] if walk else i if every else col[first[a] + i]
            dj = disks[e]
            if dj == own[a] or not bounded:
                row[e] = dj != own[a]
                continue
            dx = C[dj, 0] - cx
            dy = C[dj, 1] - cy
            Rs = radii[a] + R[dj]
            if n_wedges >= 0:
                # the far disks that meet no wedge (and surely do not touch the table's), found
                # without a square root: the tests below drop them as well
                d2 = dx * dx + dy * dy
                if d2 > far2:
                    lim = Rs * (1 + 1e-9) + m
                    if d2 > lim * lim * (1 + 1e-12) and not _in_wedges(dx, dy, Rs, wedges, n_wedges):
                        continue
            row[e] = True
            d = math.hypot(dx, dy)
            if d > rho:
                row[e] = False
                continue
            if not d > Rs * (1 + 1e-9) + m:
                continue  # overlapping or touching: kept
            lmin = math.sqrt(max(d * d - Rs * Rs, 0.0)) * (1 - 1e-9)
            if Rs <= 0.19 * d and lmin >= wide[_eighth(dx, dy)] + 2 * m:
                row[e] = False  # (every bin of its cone has a smaller reach: no trigonometry)
                continue
            far = is_open and d > rho_fin
            if far and n_wedges >= 0 and not _in_wedges(dx, dy, Rs, wedges, n_wedges):
                row[e] = False  # (far, and no open bin in its cone)
                continue
            phi = math.atan2(dy, dx)
            al = math.asin(min(1.0, Rs / d)) + 1e-9
            lo = int(np.floor((phi - al) / dpsi)) - 2 + bins
            hi = int(np.floor((phi + al) / dpsi)) + 2 + bins
            if hi - lo + 1 >= bins:
                continue
            lo, hi = max(lo, 0), min(hi, 3 * bins - 1)
            top = -np.inf
            for b in range(lo, max(hi, lo) + 1):
                v = Tm[b % bins]
                if v > top:
                    top = v
            # (beyond the largest finite reach only an open bin reaches it)
            row[e] = lmin < top + 2 * m and not (far and top != np.inf)
        # this table's pairs, in the order of the disks, and the row cleared for the next table
        k = 0
        for i in range(n_look):
            e = look[i] if walk else i if every else col[first[a] + i]
            if row[e]:
                buf[k] = e
                k += 1
                row[e] = False
        if walk or not every:
            buf[:k].sort()
        if n_out + k > len(out_a):
            grown = max(2 * len(out_a), n_out + k)
            out_a = _grown(out_a, grown)
            out_j = _grown(out_j, grown)
        for i in range(k):
            out_a[n_out + i] = a
            out_j[n_out + i] = buf[i]
        n_out += k
    return out_a[:n_out], out_j[:n_out]


@njit(cache=True, nogil=True)
def _grown(x, n):
    y = np.empty(n, x.dtype)
    y[:len(x)] = x
    return y


#: the most wedges of open bins a table is screened by (:func:`_open_wedges`)
_WEDGES = 8


@njit(cache=True, nogil=True)
def _open_wedges(Tm, out):
    """The runs of open bins of a reach table (``Tm``: the larger reach of the two sides, per bin)
    as wedges of directions from its centre, widened by four bins either way (the cone test's two,
    its rounding bin, and one more): rows ``(cos, sin)`` of their two edges in ``out``. Returns their
    number, or -1 when they are more than :data:`_WEDGES` or one is as wide as 0.9 half-turns (no
    screen then)."""
    bins = len(Tm)
    dpsi = 2.0 * math.pi / bins
    pad = 4 * dpsi + 1e-9
    start = -1
    for b in range(bins):  # a run starts after a closed bin (so none wraps through the start)
        if Tm[b] != np.inf:
            start = b
            break
    if start < 0:
        return -1
    n = 0
    b = 0
    while b < bins:
        if Tm[(start + b) % bins] != np.inf:
            b += 1
            continue
        e = b
        while e + 1 < bins and Tm[(start + e + 1) % bins] == np.inf:
            e += 1
        a0 = (start + b) * dpsi - pad
        a1 = (start + e + 1) * dpsi + pad
        if n == _WEDGES or a1 - a0 >= 0.9 * math.pi:
            return -1
        out[n, 0], out[n, 1] = math.cos(a0), math.sin(a0)
        out[n, 2], out[n, 3] = math.cos(a1), math.sin(a1)
        n += 1
        b = e + 1
    return n


@njit(cache=True, nogil=True)
def _in_wedges(dx, dy, rs, wedges, n):
    """Whether the disk of radius ``rs`` centred at ``(dx, dy)`` (from the wedges' apex, farther than
    ``rs``) may meet one of the ``n`` wedges (each narrower than half a turn): its centre is within
    ``rs`` (and a rounding tolerance) of the inner side of both edges. The directions of a disk's
    cone are those of the wedge it meets, so a disk that meets none has no open bin in its cone."""
    tol = rs + 1e-9 * (abs(dx) + abs(dy))
    for w in range(n):
        if wedges[w, 0] * dy - wedges[w, 1] * dx >= -tol and dx * wedges[w, 3] - dy * wedges[w, 2] >= -tol:
            return True
    return False


@njit(cache=True, nogil=True)
def _eighth(dx, dy):
    """The eighth ``o`` (0-7) of the turn holding the direction ``(dx, dy)``: its angle lies in
    ``[o, o + 1] pi / 4`` (up to rounding at the ends, which the widened windows absorb)."""
    if dy >= 0.0:
        if dx >= 0.0:
            return 0 if dy <= dx else 1
        return 2 if dy >= -dx else 3
    if dx < 0.0:
        return 4 if -dy <= -dx else 5
    return 6 if -dy >= dx else 7


@njit(cache=True, nogil=True)
def _cells_ahead(cell_box, cell_start, cell_items, cx, cy, reach, rs_max, wedges, n_wedges, look):
    """The disks (positions, written to ``look``; returns their number) of the grid's cells that may
    hold a disk a table centred at ``(cx, cy)`` keeps: the cells with a point within ``reach`` of the
    centre and, with ``n_wedges`` wedges of open bins, those that meet a wedge widened by ``rs_max``
    (the largest radius sum). Every point of a cell is within its half-diagonal ``hr`` of the cell's
    centre, and each side of :func:`_in_wedges`'s test moves by at most that much between a disk's
    centre and its cell's, so a cell skipped holds only disks farther than ``reach`` and outside
    every wedge widened by their own radius sum (both bounds widened further against rounding).

    ``cell_box``: ``(x0, y0, h, nx, ny)``; cell ``ix * ny + iy`` is the square of side ``h`` from
    ``(x0 + ix h, y0 + iy h)`` and holds ``cell_items[cell_start[c]:cell_start[c + 1]]``."""
    x0, y0, h = cell_box[0], cell_box[1], cell_box[2]
    nx, ny = int(cell_box[3]), int(cell_box[4])
    # (the half-diagonal, widened against the rounding of the cells' corners and centres)
    hr = 0.5 * math.sqrt(2.0) * h * (1 + 1e-9) + 1e-12 * (abs(x0) + abs(y0) + (nx + ny) * h)
    near = (reach + hr) * (1 + 1e-9)
    near2 = near * near
    rs = rs_max * (1 + 1e-9) + hr * (1 + 1e-6)
    n = 0
    for ix in range(nx):
        dx = x0 + (ix + 0.5) * h - cx
        for iy in range(ny):
            dy = y0 + (iy + 0.5) * h - cy
            if dx * dx + dy * dy > near2 and (n_wedges == 0 or not _in_wedges(dx, dy, rs, wedges, n_wedges)):
                continue
            c = ix * ny + iy
            for k in range(cell_start[c], cell_start[c + 1]):
                look[n] = cell_items[k]
                n += 1
    return n
