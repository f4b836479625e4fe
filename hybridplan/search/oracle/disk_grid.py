"""Uniform grids of the disk centres (built once per problem) and the circles nearest to a disk.

The lazy oracle's tables look at the disks near a table's disk in two ways that a uniform grid of
the centres serves: the candidate disks of a table (:func:`.reach.candidate_pairs`, whose compiled
pass walks the cells that may hold one) and the circles nearest to it (:func:`nearest_circles`,
for the near test and the reach bounds' rounds).
"""

from __future__ import annotations

import math

import numpy as np

#: disks per cell of the grid, on average
CELL_DISKS = 8


def disk_cells(prob):
    """A uniform grid of the disk centres, built once per problem: ``(box, start, items)`` with
    ``box = (x0, y0, h, nx, ny)`` (cells of side ``h`` over the centres' bounding box, about
    :data:`CELL_DISKS` disks each) and cell ``ix * ny + iy`` holding the disks
    ``items[start[c]:start[c + 1]]``."""
    cells = getattr(prob, "_disk_cells", None)
    if cells is None:
        cells = prob._disk_cells = _cells(prob.C, CELL_DISKS)
    return cells


def circle_cells(prob):
    """:func:`disk_cells` of the circles alone (the blockers of :func:`nearest_circles`; the same
    grid without point-disks). Finer cells (2 or 4 circles) walk fewer circles but more cells:
    slower at 1000 and 10 000 circles (measured)."""
    if prob.ncirc == prob.m:
        return disk_cells(prob)
    cells = getattr(prob, "_circle_cells", None)
    if cells is None:
        cells = prob._circle_cells = _cells(prob.C[: prob.ncirc], CELL_DISKS)
    return cells


def _cells(C, per_cell):
    """The grid of :func:`disk_cells` of the centres ``C`` (at least one), ``per_cell`` a cell."""
    x, y = C[:, 0], C[:, 1]
    x0, y0 = float(x.min()), float(y.min())
    w, ht = float(x.max()) - x0, float(y.max()) - y0
    n = max(1, len(C) // per_cell)
    h = math.sqrt(max(w * ht, 1e-300) / n) if w > 0 and ht > 0 else max(w, ht, 1e-300) / n
    h = max(h, max(w, ht) / 4096, 1e-300)  # (at most 4096 cells a side)
    nx, ny = int(w / h) + 1, int(ht / h) + 1
    # (a centre on a cell's edge may land in either cell: the walks allow for rounding)
    ix = np.minimum(((x - x0) * (1.0 / h)).astype(np.int64), nx - 1)
    iy = np.minimum(((y - y0) * (1.0 / h)).astype(np.int64), ny - 1)
    c = ix * ny + iy
    items = np.argsort(c)  # (the walks sort the disks they keep: any order in a cell)
    start = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=nx * ny))])
    return np.array([x0, y0, h, nx, ny], dtype=float), start, items


def nearest_circles(prob, centers, k, k_sorted):
    """The ``k`` circles nearest to each of ``centers`` (disk centres): ``(dist, idx)``, ``idx`` of
    shape ``(n, k)`` and the distances ``(n, k_sorted)`` of its first ``k_sorted`` columns, which are
    nearest first (the others follow in any order). A walk of :func:`circle_cells`' grid
    (:func:`.compiled_near.nearest_circles`): what a k-d tree query gives, up to the order of equal
    distances and beyond ``k_sorted``."""
    from .compiled_near import nearest_circles as walk

    box, start, items = circle_cells(prob)
    nd = len(centers)
    dist, idx = np.empty((nd, k_sorted)), np.empty((nd, k), dtype=np.int64)
    walk(np.ascontiguousarray(centers, dtype=float), k, k_sorted, prob.C, prob.ncirc, box, start, items, dist, idx)
    return dist, idx
