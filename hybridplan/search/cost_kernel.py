"""The seed cost of a swarm as one compiled loop (Numba), bit for bit :class:`~.cost.SeedCost`'s.

The NumPy kernels of :mod:`.cost` screen the sample-obstacle pairs in a dozen array passes of
5 000-50 000 elements each; on the seed's worlds most of a swarm evaluation's time is those passes
and their temporaries, not arithmetic. This kernel walks each path once: its length, then per
circle and per polygon the chunks of consecutive samples whose box can reach the obstacle, and the
exact terms of their samples.

Every float operation is the NumPy kernels' own, in their order, so the cost is bit-identical:

- the samples are summed as :meth:`~.cost.SwarmCost.samples` sums them on these worlds: the free
  points' terms in turn, then the ends' share (a fixed order, unlike a matrix product's);
- the length is NumPy's pairwise sum of the step lengths (the algorithm of ``np.add.reduce`` along
  a contiguous axis: 8 accumulators up to 128 terms, halves above);
- a path's terms are added circle by circle, then polygon by polygon, samples in order, each sum
  starting at 0 (as ``np.bincount`` adds them), and the polygons' sums in turn;
- a screen skips only pairs whose term is exactly 0 (the box bounds every sample's coordinate
  difference from below, rounding included), and adding 0 changes no sum;
- the bounds term (a sample outside the bounds) is added under NumPy's own condition, the batch's
  extreme coordinates, NaN included.

Numba compiles without fast-math, so no product is fused into an FMA and no sum is reordered.
``tests/test_cost.py`` checks the agreement with the NumPy kernels on circle, polygon and mixed
worlds for every curve family.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["swarm_cost", "swarm_cost_into", "work_arrays"]


@njit(cache=True, nogil=True)
def _block_sum(a, lo, n):
    """NumPy's pairwise sum of ``a[lo:lo + n]`` for ``n <= 128``: 8 accumulators, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    end = n - n % 8
    while i < end:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def _pairwise_sum(a, n):
    """``np.add.reduce(a[:n])`` exactly: NumPy's pairwise summation.

    Above 128 terms NumPy sums the two halves (the first rounded down to a multiple of 8)
    recursively; the recursion runs here on an explicit stack (Numba cannot cache a recursive
    function).
    """
    if n <= 128:
        return _block_sum(a, 0, n)
    start = np.empty(64, np.int64)    # a stack of the halves being summed: first term, count,
    count = np.empty(64, np.int64)    # stage (0 new, 1 first half pending, 2 second half pending)
    stage = np.zeros(64, np.int64)    # and the first half's sum
    first = np.empty(64)
    top = 0
    start[0], count[0], stage[0] = 0, n, 0
    while True:
        if count[top] > 128:
            half = count[top] // 2
            half -= half % 8
            stage[top] = 1
            top += 1
            start[top], count[top], stage[top] = start[top - 1], half, 0
            continue
        res = _block_sum(a, start[top], count[top])
        top -= 1
        while top >= 0:
            if stage[top] == 1:
                half = count[top] // 2
                half -= half % 8
                first[top], stage[top] = res, 2
                top += 1
                start[top], count[top], stage[top] = start[top - 1] + half, count[top - 1] - half, 0
                break
            res = first[top] + res
            top -= 1
        if top < 0:
            return res


@njit(cache=True, nogil=True)
def _gap(lo, hi, c):
    """A lower bound, exact in floating point, of ``|r - c|`` over ``r`` in ``[lo, hi]``."""
    return max(max(lo - c, c - hi), 0.0)


@njit(cache=True, nogil=True)
def _union(boxes, n):
    """The box ``(low x, low y, high x, high y)`` around the first ``n`` boxes (columns) of ``boxes``."""
    lx, ly, hx, hy = boxes[0, 0], boxes[1, 0], boxes[2, 0], boxes[3, 0]
    for j in range(1, n):
        lx, ly = min(lx, boxes[0, j]), min(ly, boxes[1, j])
        hx, hy = max(hx, boxes[2, j]), max(hy, boxes[3, j])
    return lx, ly, hx, hy


@njit(cache=True, nogil=True)
def _polygon_term(px, py, table, q, n_edges, clearance, depth):
    """``max(0, (clearance - sd) / depth)`` of a point and polygon ``q`` of the edge table.

    Only the polygon's ``n_edges`` real edges are read: the table's padding repeats edge 0 and
    never crosses, so it changes neither the minimum nor the parity.
    """
    dmin = np.inf
    inside = False
    for e in range(n_edges):
        ax, ay, abx, aby = table[0, e, q], table[1, e, q], table[2, e, q], table[3, e, q]
        apx = px - ax
        apy = py - ay
        s = apx * abx + apy * aby
        s = s / table[4, e, q]
        if s < 0.0:
            s = 0.0
        if s > 1.0:
            s = 1.0
        ex = px - (s * abx + ax)
        ey = py - (s * aby + ay)
        d2 = ex * ex + ey * ey
        if d2 < dmin:
            dmin = d2
        # even-odd crossing test (padded edges are horizontal: they never cross)
        if (ay > py) != (table[5, e, q] > py):
            if px < apy * abx / table[6, e, q] + ax:
                inside = not inside
    d = np.sqrt(dmin)
    pen = clearance - (-d if inside else d)
    pen = pen / depth
    if pen < 0.0:
        pen = 0.0
    return pen


@njit(cache=True, nogil=True)
def swarm_cost(x, free_t, base, chunk, circles, poly_table, poly_box, params, out):
    """Seed cost of a swarm's paths: ``out`` ``(3, batch)`` gets cost, length, violation.

    The paths are :meth:`~.cost.SwarmCost.samples` of particles ``x`` ``(batch, 2 * n_free)``,
    summed in the same fixed order: ``free_t`` ``(n_free, m)`` holds the free points' sample weights
    and ``base`` ``(2, m)`` the fixed ends' share of the samples.

    ``circles`` ``(4, n_circles)``: centres about the world's centre, radii grown by the clearance
    and the squared screen radius (grown radius squared plus slack). ``poly_table``
    ``(7, n_edges, n_polygons)`` is :class:`~.cost.SeedCost`'s edge table and ``poly_box``
    ``(6, n_polygons)`` its grown boxes (low x, low y, high x, high y), grown depths and edge counts.
    ``params``: the bounds (4), the world's centre (2), the clearance, ``m`` times the obstacle
    count (0: no obstacle), ``beta`` and the world's diagonal.
    """
    swarm_cost_into(x, free_t, base, chunk, circles, poly_table, poly_box, params, out,
                    work_arrays(x.shape[0], free_t.shape[1], chunk))


@njit(cache=True, nogil=True)
def work_arrays(nb, m, chunk):
    """The work arrays of :func:`swarm_cost_into` for ``nb`` paths of ``m`` samples in chunks of
    ``chunk`` (a loop that evaluates many swarms allocates them once)."""
    n_chunks = m // chunk
    return (np.empty(max(m - 1, 1)), np.empty(m), np.empty(nb), np.empty(nb, np.bool_), np.empty(m),
            np.empty(m), np.empty((4, n_chunks)), np.empty((4, n_chunks)), np.empty(m), np.empty(m))


@njit(cache=True, nogil=True)
def swarm_cost_into(x, free_t, base, chunk, circles, poly_table, poly_box, params, out, work):
    """:func:`swarm_cost` with its work arrays given (:func:`work_arrays`)."""
    nb, nf, m = x.shape[0], free_t.shape[0], free_t.shape[1]
    n_chunks = m // chunk
    nc, npoly = circles.shape[1], poly_box.shape[1]
    x0, y0, x1, y1, cx, cy = params[0], params[1], params[2], params[3], params[4], params[5]
    clearance, per_path, beta = params[6], params[7], params[8]
    bounds_scale = 0.01 * params[9]
    # box: the chunks' samples about the centre (circles), raw: in raw coordinates (polygons)
    steps, far, bounds_term, has_term, rx, ry, box, raw, xs, ys = work
    nan_x = nan_y = out_x = out_y = False
    for p in range(nb):
        # the samples, as SwarmCost.samples sums them: the free points' terms in turn, then the ends
        if nf:
            px, py = x[p, 0], x[p, 1]
            for i in range(m):
                xs[i] = px * free_t[0, i]
                ys[i] = py * free_t[0, i]
            for k in range(1, nf):
                px, py = x[p, 2 * k], x[p, 2 * k + 1]
                for i in range(m):
                    xs[i] = xs[i] + px * free_t[k, i]
                    ys[i] = ys[i] + py * free_t[k, i]
            for i in range(m):
                xs[i] = xs[i] + base[0, i]
                ys[i] = ys[i] + base[1, i]
        else:
            xs[:] = base[0]
            ys[:] = base[1]
        for i in range(m - 1):
            dx = xs[i + 1] - xs[i]
            dy = ys[i + 1] - ys[i]
            steps[i] = np.sqrt(dx * dx + dy * dy)
        length = _pairwise_sum(steps, m - 1)
        inside = True
        for i in range(m):
            px, py = xs[i], ys[i]
            rx[i] = px - cx
            ry[i] = py - cy
            inside &= (px >= x0) & (px <= x1) & (py >= y0) & (py <= y1)
        has_term[p] = False
        if not inside:     # a sample outside the bounds, or NaN
            for i in range(m):
                px, py = xs[i], ys[i]
                nan_x |= px != px
                nan_y |= py != py
                out_x |= px < x0 or px > x1
                out_y |= py < y0 or py > y1
                has_term[p] |= px < x0 or px > x1 or py < y0 or py > y1
            if has_term[p]:
                # the bounds term: mean(max(0, -bounds margin) / (0.01 * diagonal)), as NumPy's
                for i in range(m):
                    px, py = xs[i], ys[i]
                    margin = min(min(px - x0, x1 - px), min(py - y0, y1 - py))
                    far[i] = max(0.0, -margin) / bounds_scale
                bounds_term[p] = _pairwise_sum(far, m) / m
        for j in range(n_chunks):
            lx, ly, hx, hy = xs[j * chunk], ys[j * chunk], xs[j * chunk], ys[j * chunk]
            for i in range(j * chunk + 1, (j + 1) * chunk):
                lx, hx, ly, hy = min(lx, xs[i]), max(hx, xs[i]), min(ly, ys[i]), max(hy, ys[i])
            raw[0, j], raw[1, j], raw[2, j], raw[3, j] = lx, ly, hx, hy
            # x - c is monotone in x: the box of the samples about the centre
            box[0, j], box[1, j], box[2, j], box[3, j] = lx - cx, ly - cy, hx - cx, hy - cy
        # the whole path's box about the centre: most circles of a large world are screened once
        blx, bly, bhx, bhy = _union(box, n_chunks)
        total = 0.0
        for k in range(nc):
            ccx, ccy, g, lim = circles[0, k], circles[1, k], circles[2, k], circles[3, k]
            gx = _gap(blx, bhx, ccx)
            gy = _gap(bly, bhy, ccy)
            if gx * gx + gy * gy >= lim:
                continue
            for j in range(n_chunks):
                gx = _gap(box[0, j], box[2, j], ccx)
                gy = _gap(box[1, j], box[3, j], ccy)
                if gx * gx + gy * gy >= lim:
                    continue
                for i in range(j * chunk, (j + 1) * chunk):
                    ex = rx[i] - ccx
                    ey = ry[i] - ccy
                    s = ex * ex + ey * ey
                    if s < lim:
                        pen = 1.0 - np.sqrt(s) / g
                        if pen < 0.0:
                            pen = 0.0
                        total += pen
        if npoly:
            rlx, rly, rhx, rhy = _union(raw, n_chunks)
            polygons = 0.0
            for q in range(npoly):
                lox, loy, hix, hiy = poly_box[0, q], poly_box[1, q], poly_box[2, q], poly_box[3, q]
                depth, n_edges = poly_box[4, q], int(poly_box[5, q])
                if rlx > hix or rhx < lox or rly > hiy or rhy < loy:
                    continue
                sq = 0.0
                for j in range(n_chunks):
                    if raw[0, j] > hix or raw[2, j] < lox or raw[1, j] > hiy or raw[3, j] < loy:
                        continue
                    for i in range(j * chunk, (j + 1) * chunk):
                        px, py = xs[i], ys[i]
                        if px >= lox and px <= hix and py >= loy and py <= hiy:
                            sq += _polygon_term(px, py, poly_table, q, n_edges, clearance, depth)
                polygons += sq
            total = total + polygons
        v = total / per_path if per_path else 0.0
        out[0, p] = length * (1.0 + beta * v)
        out[1, p] = length
        out[2, p] = v
    # NumPy adds the bounds term to every path once a coordinate of the batch leaves the bounds;
    # it tests the batch's smallest and largest coordinate, and a NaN among them fails the test
    if (out_x and not nan_x) or (out_y and not nan_y):
        for p in range(nb):
            if has_term[p]:
                v = out[2, p] + bounds_term[p]
                out[0, p] = out[1, p] * (1.0 + beta * v)
                out[2, p] = v
