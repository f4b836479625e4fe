"""The circles nearest to a batch's disks as one compiled loop (Numba): :func:`nearest_circles`.

The tables of a batch look at the ``k`` circles nearest to each disk (:func:`.tables.build_tables`:
the near test reads the first :data:`.tables.NEAR_TEST` of them with their distances, nearest
first, and the rounds of :func:`.reach.reach_tables` the others as sets). A k-d tree query with
``k`` in the hundreds keeps a heap of ``k`` per point; here the disks' uniform grid
(:func:`.disk_grid.circle_cells`) is walked ring by ring around each disk until ``k`` circles are known to
be within the part of the plane the walked cells cover, and those are selected and ordered by
their squared distances.

Any set of the ``k`` nearest circles gives the same tables (the bounds of any set of blockers are
valid and the near test's rows are exact); ``tests/test_oracle_passes.py`` compares the circles and
distances with a k-d tree's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["nearest_circles"]


@njit(cache=True, nogil=True)
def nearest_circles(centers, k, k_sorted, C, n_circles, box, start, items, dist, idx):
    """The ``k`` circles (indices below ``n_circles`` of the centres ``C``) nearest to each of
    ``centers``, in place: ``idx[t, :k]`` and, for the first ``k_sorted`` of them, nearest first
    (ties in any order), ``dist[t, :k_sorted]``; the others in any order.

    ``box, start, items``: the grid of :func:`.disk_grid.circle_cells` (the centres of ``centers``
    may lie outside its bounding box: the walk then starts at the nearest cell). After ring ``r``
    of cells around a centre's cell the walked block holds every centre closer than its distance
    to the block's nearest edge inside the grid (less a margin for the grid's rounding of centres
    on cell edges); once ``k`` circles are that close, no other circle is nearer than the ``k``-th. The ``k`` least squared
    distances are selected, then the ``k_sorted`` least of those, which are sorted (a shell sort:
    NumPy's sorts cost seconds of compilation in Numba)."""
    x0, y0, h = box[0], box[1], box[2]
    nx, ny = int(box[3]), int(box[4])
    cand = np.empty(max(4 * k, 64), np.int64)
    d2 = np.empty(len(cand))
    for t in range(len(centers)):
        qx, qy = centers[t, 0], centers[t, 1]
        cx = min(max(int((qx - x0) / h), 0), nx - 1)
        cy = min(max(int((qy - y0) / h), 0), ny - 1)
        slack = 1e-9 * (h + abs(qx) + abs(qy) + abs(x0) + abs(y0))
        n = 0
        r = 0
        while True:
            for ix in range(max(cx - r, 0), min(cx + r, nx - 1) + 1):
                edge_x = ix == cx - r or ix == cx + r
                step = 1 if edge_x else 2 * r
                iy = cy - r
                while iy <= cy + r:
                    if 0 <= iy < ny:
                        c = ix * ny + iy
                        for q in range(start[c], start[c + 1]):
                            j = items[q]
                            if j >= n_circles:
                                continue
                            if n == len(cand):
                                cand, d2 = _grown(cand, d2)
                            dx, dy = C[j, 0] - qx, C[j, 1] - qy
                            cand[n] = j
                            d2[n] = dx * dx + dy * dy
                            n += 1
                    iy += step if r > 0 else 1
            # the distance within which every centre is in the walked block
            lo_x, hi_x = cx - r <= 0, cx + r >= nx - 1
            lo_y, hi_y = cy - r <= 0, cy + r >= ny - 1
            if lo_x and hi_x and lo_y and hi_y:
                break
            reach = np.inf
            if not lo_x:
                reach = min(reach, qx - (x0 + (cx - r) * h))
            if not hi_x:
                reach = min(reach, x0 + (cx + r + 1) * h - qx)
            if not lo_y:
                reach = min(reach, qy - (y0 + (cy - r) * h))
            if not hi_y:
                reach = min(reach, y0 + (cy + r + 1) * h - qy)
            reach -= slack
            if reach > 0.0 and n >= k:
                within = 0
                lim = reach * reach
                for e in range(n):
                    if d2[e] <= lim:
                        within += 1
                if within >= k:
                    break
            r += 1
        _select(d2, cand, 0, n, k)
        _select(d2, cand, 0, k, k_sorted)
        _shell_sort(d2, cand, k_sorted)
        for e in range(k):
            idx[t, e] = cand[e]
        for e in range(k_sorted):
            dist[t, e] = math.sqrt(d2[e])


@njit(cache=True, nogil=True)
def _grown(cand, d2):
    """The candidate buffers, twice as long."""
    c2, e2 = np.empty(2 * len(cand), np.int64), np.empty(2 * len(d2))
    c2[:len(cand)] = cand
    e2[:len(d2)] = d2
    return c2, e2


@njit(cache=True, nogil=True)
def _shell_sort(d2, cand, n):
    """Sort ``d2[:n]`` (and ``cand`` with it) ascending, in place (Ciura's gaps)."""
    for gap in (57, 23, 10, 4, 1):
        for i in range(gap, n):
            v, w = d2[i], cand[i]
            j = i
            while j >= gap and d2[j - gap] > v:
                d2[j], cand[j] = d2[j - gap], cand[j - gap]
                j -= gap
            d2[j], cand[j] = v, w


@njit(cache=True, nogil=True)
def _select(d2, cand, lo, hi, kth):
    """Reorder ``d2[lo:hi]`` (and ``cand`` with it) so that its first ``kth - lo`` entries are its
    least ones (a quickselect with three-way partitions: equal keys end it)."""
    while hi - lo > 16:
        a, b, c = d2[lo], d2[(lo + hi) >> 1], d2[hi - 1]
        pivot = max(min(a, b), min(max(a, b), c))  # the median of the three
        i, lt, gt = lo, lo, hi
        while i < gt:
            v = d2[i]
            if v < pivot:
                d2[i], d2[lt] = d2[lt], v
                cand[i], cand[lt] = cand[lt], cand[i]
                lt += 1
                i += 1
            elif v > pivot:
                gt -= 1
                d2[i], d2[gt] = d2[gt], v
                cand[i], cand[gt] = cand[gt], cand[i]
            else:
                i += 1
        # [lo, lt) below the pivot, [lt, gt) equal to it, [gt, hi) above
        if kth < lt:
            hi = lt
        elif kth <= gt:
            return
        else:
            lo = gt
    for i in range(lo + 1, hi):  # a few left: insertion sort
        v, w = d2[i], cand[i]
        j = i - 1
        while j >= lo and d2[j] > v:
            d2[j + 1], cand[j + 1] = d2[j], cand[j]
            j -= 1
        d2[j + 1], cand[j + 1] = v, w
