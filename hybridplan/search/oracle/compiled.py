"""The lazy oracle's hot loops in crowded worlds as compiled code (Numba).

In worlds with reach bounds (:func:`.reach.use_compiled`: a few hundred disks and more) most of a
lazy search's time was array passes over every (table, circle), (table, disk), (row, circle) and
(sub-segment, circle) pair, each a dozen NumPy calls on small arrays. These loops do the same work
per element:

- :func:`cover_bins`: :func:`.reach._cover_bins`, each circle evaluated on the bins of its direction
  interval (widened by a bin either way against rounding) with the exact cover conditions, the
  least ``tau + slack`` kept per bin (as ``np.minimum.at`` does); :func:`open_counts` the open bins
  left after a round; :func:`reach_batch` every round of a batch and its blocked bins in one call;
- :func:`.compiled_candidates.kept_pairs` (a module of its own): :func:`.reach.candidate_pairs`;
- :func:`rows_within_reach`: :func:`.reach.rows_reachable_of`; :func:`maybe_within`, a screen of
  one row before it that needs no tangent point (it drops only rows the exact test drops; run by
  :mod:`.compiled_rows`); :func:`count_below` and :func:`count_at_most`, ``np.searchsorted``'s
  counts for the run lookups;
- :func:`near_blocked`: the exact part of :func:`.tables._near_test`;
- :func:`segments_hit` and :func:`points_in_circles`: the grown circles' part of
  :meth:`.problem._Problem.segments_free_batch` and :meth:`.problem._Problem.points_blocked`;
- :func:`arc_rows`: :meth:`.lazy._Lazy.arc_sweeps` and an expansion's costs, keys and order.

They compute the same conditions with the same arithmetic (no fast-math, so no fused products), so
the tables, the collision answers and the path are the NumPy passes' bit for bit. The directions'
bins come from ``arcsin`` and ``arctan2``, whose last bit may differ between NumPy's and the C
library's; they only choose which bins are evaluated or looked at, with bins of margin either way,
so every bound stays a valid one. ``tests/test_oracle.py`` checks the reach bounds by brute force
and every loop against the NumPy passes (``reach.COMPILED = False`` runs those);
``tests/test_oracle_passes.py`` the screen against the exact reach test.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["cover_bins", "open_counts", "reach_batch", "count_below", "count_at_most", "rows_within_reach",
           "maybe_within", "near_blocked", "segments_hit",
           "points_in_circles", "arc_rows"]


@njit(cache=True, nogil=True)
def _open_sums(open_):
    """Running counts of the open bins of each table over three turns: ``(3, tables, 3 BINS + 1)``
    for side 0, side 1 and either side, so that a range of bins is counted in O(1)."""
    nt, bins = open_.shape[0], open_.shape[1]
    cum = np.zeros((3, nt, 3 * bins + 1), np.int64)
    for t in range(nt):
        for b in range(3 * bins):
            o0, o1 = open_[t, b % bins, 0], open_[t, b % bins, 1]
            cum[0, t, b + 1] = cum[0, t, b] + o0
            cum[1, t, b + 1] = cum[1, t, b] + o1
            cum[2, t, b + 1] = cum[2, t, b] + (o0 or o1)
    return cum


@njit(cache=True, nogil=True)
def cover_bins(C, R, eps, centers, radii, disks, tb, ci, m, open_, use_open, cs, sn, T):
    """Lower the reaches ``T`` ``(tables, BINS, 2)`` by circles ``ci`` of tables ``tb``, in place.

    :func:`.reach._cover_bins`'s conditions: circle ``k`` with threshold ``r = R_k - eps - m`` at
    distance ``D`` from the table's centre covers bin ``b`` of side ``s`` when ``tau - slack >= m``
    and ``|s cr - R| < r - slack`` at the bin's centre direction (``cs``, ``sn``), and then bounds its
    reach by ``tau + slack``. With ``use_open`` only the intervals that meet an open bin of their
    side (``open_``) are evaluated, after a screen of the circle's whole cone.
    """
    bins = T.shape[1]
    dpsi = 2.0 * math.pi / bins
    cum = _open_sums(open_) if use_open else np.zeros((3, 0, 0), np.int64)
    for e in range(len(tb)):
        t, k = tb[e], ci[e]
        r = R[k] - eps - m
        dx = C[k, 0] - centers[t, 0]
        dy = C[k, 1] - centers[t, 1]
        D = math.hypot(dx, dy)
        sl = (0.5 * dpsi) * D
        rr = r - sl
        if not (rr > 0 and D > 0 and k != disks[t]):
            continue
        rad = radii[t]
        phi = math.atan2(dy, dx)
        if use_open:
            w = math.asin(min(1.0, (rad + rr) / D))
            lo_b = min(max(int(np.floor((phi - w) / dpsi)) - 2 + bins, 0), 3 * bins)
            hi_b = min(max(int(np.floor((phi + w) / dpsi)) + 3 + bins, 0), 3 * bins)
            if cum[2, t, hi_b] - cum[2, t, lo_b] <= 0:
                continue
        lo0 = (rad - rr) / D
        hi0 = (rad + rr) / D
        for side in range(2):
            xl, xh = (lo0, hi0) if side == 0 else (-hi0, -lo0)
            if not (xl < 1.0 and xh > -1.0):
                continue
            al = phi + math.asin(min(max(xl, -1.0), 1.0))
            ah = phi + math.asin(min(max(xh, -1.0), 1.0))
            b0 = int(np.floor(al / dpsi - 0.5)) - 1
            b1 = int(np.ceil(ah / dpsi - 0.5)) + 1
            cnt = min(b1 - b0 + 1, bins)
            if use_open:
                lo_b = min(max(b0 + bins, 0), 2 * bins)
                if cum[side, t, lo_b + cnt] - cum[side, t, lo_b] <= 0:
                    continue
            sgn = 1.0 if side == 0 else -1.0
            for j in range(cnt):
                b = (b0 + j) % bins
                c, s_ = cs[b], sn[b]
                tau = dx * c + dy * s_
                cr = dx * s_ - dy * c
                if tau - sl >= m and abs(sgn * cr - rad) < rr:
                    v = tau + sl
                    if v < T[t, b, side]:
                        T[t, b, side] = v


@njit(cache=True, nogil=True)
def near_blocked(a, A, B, Cd, dist, idx, disk_rows, rmax, pad, n_circles, covered, blocked):
    """:func:`.tables._near_test`'s exact test, in place: ``covered[r]`` when every circle that can
    block row ``r`` (centre within ``max(|A - C|, |B - C|) + rmax + pad`` of its table's centre
    ``C = Cd[a[r]]``) is among the table's nearest circles ``idx`` (distances ``dist``, sorted), and
    then ``blocked[r]`` when one of them passes closer to the segment ``[A, B]`` than its threshold
    (``disk_rows``: centre and squared threshold)."""
    K = dist.shape[1]
    for r in range(len(a)):
        t = a[r]
        ax, ay, bx, by = A[r, 0], A[r, 1], B[r, 0], B[r, 1]
        rho = max(math.hypot(ax - Cd[t, 0], ay - Cd[t, 1]), math.hypot(bx - Cd[t, 0], by - Cd[t, 1]))
        bound = rho + rmax + pad
        kr = 0
        for c in range(K):
            if dist[t, c] < bound:
                kr += 1
        covered[r] = kr < K or K == n_circles
        blocked[r] = False
        if not covered[r]:
            continue
        dx, dy = bx - ax, by - ay
        L = math.sqrt(dx * dx + dy * dy)
        inv = max(L, 1e-300)
        ux, uy = dx / inv, dy / inv
        for c in range(kr):
            if _within(disk_rows, idx[t, c], ax, ay, ux, uy, L):
                blocked[r] = True
                break


@njit(cache=True, nogil=True)
def _within(disk_rows, k, ax, ay, ux, uy, L):
    """Whether the segment from ``(ax, ay)`` along the unit ``(ux, uy)`` for ``L`` passes closer
    to circle ``k``'s centre than its threshold (``disk_rows[k]``: centre, squared threshold)."""
    wx = disk_rows[k, 0] - ax
    wy = disk_rows[k, 1] - ay
    s = min(max(wx * ux + wy * uy, 0.0), L)
    qx = wx - s * ux
    qy = wy - s * uy
    return qx * qx + qy * qy < disk_rows[k, 2]


@njit(cache=True, nogil=True)
def _cell(v, v0, h, n):
    """:meth:`.geometry._DiskBuckets.cell_xy` of one coordinate."""
    return int(min(max(np.floor((v - v0) / h), 0), n - 1))


@njit(cache=True, nogil=True)
def segments_hit(A, B, grid, start, items, disk_rows, part, alive):
    """The grown circles' part of :meth:`.problem._Problem.segments_free_batch`, in place: a segment
    ``[A[r], B[r]]`` meeting a circle's threshold gets ``alive[r] = False``.

    Each segment is cut into ``floor(L / h) + 1`` sub-segments; each is tested against the circles
    listed in the (at most 2 x 2) bucket cells of its box (``grid``: ``x0, y0, h, nx, ny``; cell
    ``c`` lists ``items[start[c]:start[c + 1]]``), with the same point-segment arithmetic as the
    NumPy test. ``part``: 0 every sub-segment, 1 only the two end ones, 2 only the inner ones.
    """
    x0, y0, h = grid[0], grid[1], grid[2]
    nx, ny = int(grid[3]), int(grid[4])
    for r in range(len(A)):
        if not alive[r]:
            continue
        ax, ay = A[r, 0], A[r, 1]
        dx, dy = B[r, 0] - ax, B[r, 1] - ay
        L = math.sqrt(dx * dx + dy * dy)
        inv = max(L, 1e-300)
        ux, uy = dx / inv, dy / inv
        ns = int(np.floor(L / h)) + 1
        for k in range(ns):
            end = k == 0 or k == ns - 1
            if (part == 1 and not end) or (part == 2 and end):
                continue
            f0, f1 = k / ns, (k + 1) / ns
            px0, py0 = ax + f0 * dx, ay + f0 * dy
            px1, py1 = ax + f1 * dx, ay + f1 * dy
            ix0, iy0 = _cell(min(px0, px1), x0, h, nx), _cell(min(py0, py1), y0, h, ny)
            ix1, iy1 = _cell(max(px0, px1), x0, h, nx), _cell(max(py0, py1), y0, h, ny)
            if _cells_hit(ix0, iy0, min(ix1, ix0 + 1), min(iy1, iy0 + 1), ny, start, items, disk_rows,
                          ax, ay, ux, uy, L):
                alive[r] = False
                break


@njit(cache=True, nogil=True)
def _cells_hit(ix0, iy0, ix1, iy1, ny, start, items, disk_rows, ax, ay, ux, uy, L):
    """Whether a circle listed in a cell of the block ``ix0 .. ix1`` by ``iy0 .. iy1`` passes within
    its threshold of the segment (:func:`_within`)."""
    for cx in range(ix0, ix1 + 1):
        for cy in range(iy0, iy1 + 1):
            c = cx * ny + cy
            for q in range(start[c], start[c + 1]):
                if _within(disk_rows, items[q], ax, ay, ux, uy, L):
                    return True
    return False


@njit(cache=True, nogil=True)
def arc_rows(theta, g, radius, run_start, key, tc, left, right, beg, end, length, h, best, sweep, cost, fc, order):
    """:meth:`.lazy._Lazy.arc_sweeps` and the costs of an expansion, in place, for a node at angle
    ``theta`` (cost ``g``) on a disk of ``radius``: per row, the signed sweep of the shorter free arc
    to its tangent point, its cost ``radius |sweep|``, the least ``g + cost`` in ``best`` (free arcs
    only) and the key ``f = g + cost + length + h``; ``order`` gets the rows with a free arc, by
    their ``f`` (stable: ties in row order). Returns their number.

    ``key``: the node's key among the blocked runs' starts ``run_start`` (:meth:`.lazy._Lazy.run_keys`
    finds where it falls: ``rn`` / ``ln`` here); a row's ``left`` / ``right`` are those of its
    tangent point's, ``beg`` / ``end`` the disk's first and last run.
    """
    two_pi = 2.0 * math.pi
    rn = np.searchsorted(run_start, key, side="right")
    ln = np.searchsorted(run_start, key, side="left")
    n = 0
    for i in range(len(tc)):
        t = tc[i]
        if t >= theta:
            ccw_ok = left[i] == rn
            ccw = t - theta
        else:
            ccw_ok = rn == end and left[i] == beg
            ccw = t + two_pi - theta
        if theta >= t:
            cw_ok = ln == right[i]
            cw = theta - t
        else:
            cw_ok = right[i] == end and ln == beg
            cw = theta + two_pi - t
        s = ccw if ccw_ok and (not cw_ok or ccw <= cw) else -cw
        c = radius * abs(s)
        sweep[i] = s
        cost[i] = c
        fc[i] = g + c + length[i] + h[i]
        if ccw_ok or cw_ok:
            best[i] = min(best[i], g + c)
            order[n] = i
            n += 1
    if n > 1:
        order[:n] = order[:n][np.argsort(fc[order[:n]], kind="mergesort")]
    return n


@njit(cache=True, nogil=True)
def rows_within_reach(T, a, center, dep, arr, m, out):
    """:func:`.reach.rows_reachable_of`, in place: ``out[r]`` when segment ``dep[r] -> arr[r]``
    (tangent to the disk at ``center[r]``, or at ``center[0]`` when one is given) is shorter than the
    largest reach of its direction's bin and the two next to it, in table ``T[a[r]]``, plus ``m``."""
    bins = T.shape[1]
    two_pi = 2.0 * math.pi
    one = center.shape[0] == 1
    for r in range(len(a)):
        c = 0 if one else r
        dx, dy = arr[r, 0] - dep[r, 0], arr[r, 1] - dep[r, 1]
        L = math.hypot(dx, dy)
        psi = math.atan2(dy, dx) % two_pi
        b = min(int(psi / (two_pi / bins)), bins - 1)
        nx, ny = dep[r, 0] - center[c, 0], dep[r, 1] - center[c, 1]
        side = 0 if nx * dy - ny * dx >= 0.0 else 1
        t = a[r]
        tw = max(max(T[t, b, side], T[t, (b - 1) % bins, side]), T[t, (b + 1) % bins, side])
        out[r] = L < tw + m


@njit(cache=True, nogil=True)
def maybe_within(T, t, i, j, typ, i_lo, theta, C, R, m):
    """A screen of a bitangent row before its points are computed: False only where
    :func:`rows_within_reach` surely finds it too long. The row is of type ``typ``, from disk ``i``
    (the pair's lower disk when ``i_lo``) at angle ``theta`` to disk ``j``, in table ``t`` of ``T``.

    A bitangent's length is ``sqrt(d^2 - (R_i -+ R_j)^2)`` (outer / inner), and it leaves its tangent
    point along ``theta + s pi / 2``, perpendicular to the radius, with ``s = -1`` for types 0 and 2
    from the pair's lower disk and for types 1 and 2 from its upper one (:func:`.geometry._bitangent_angles`:
    the sign of ``cross(u(theta), C_j - C_i)``); on a positive-radius disk its side is ``s``'s
    (side 0 for ``s = +1``), on a point-disk side 0. The exact test reads the largest reach of the bin
    of the direction computed from the rounded points and of the two next to it; this one reads two
    more bins either way (a direction off by less than a bin), both sides where the segment is too
    short for a sure side, and allows the points' rounding (``slack``) in the length: it drops only
    what the exact test drops."""
    bins = T.shape[1]
    two_pi = 2.0 * math.pi
    dpsi = two_pi / bins
    dx, dy = C[j, 0] - C[i, 0], C[j, 1] - C[i, 1]
    d = math.hypot(dx, dy)
    rr = R[i] - R[j] if typ < 2 else R[i] + R[j]
    L = math.sqrt(max(d * d - rr * rr, 0.0))
    up = typ == 1 or typ == 3 if i_lo else typ == 0 or typ == 3
    psi = theta + (0.5 * math.pi if up else -0.5 * math.pi)
    if psi < 0.0:
        psi += two_pi
    elif psi >= two_pi:
        psi -= two_pi
    b = min(int(psi / dpsi), bins - 1)
    sure = L > 1e-6 * d
    side = 0 if up or R[i] == 0.0 else 1
    tw = -np.inf
    for q in range(b - 2, b + 3):
        kb = q + bins if q < 0 else q - bins if q >= bins else q
        v = T[t, kb, side] if sure else max(T[t, kb, 0], T[t, kb, 1])
        if v > tw:
            tw = v
    slack = 1e-9 * (d + R[i] + R[j]) + 1e-12 * (abs(C[i, 0]) + abs(C[i, 1]) + abs(C[j, 0]) + abs(C[j, 1]))
    return not L > tw + m + slack


@njit(cache=True, nogil=True)
def reach_batch(C, R, eps, centers, radii, disks, nearest, ks, open_max, m, no_open, cs, sn, pos, base, starts,
                ends, ta, tb, T):
    """:func:`.reach.reach_tables`' rounds and blocked bins for one batch, in place on ``T`` (infinite).

    Round ``r`` lowers the reaches of the tables left by circles ``nearest[t, ks[r - 1]:ks[r]]``
    (:func:`cover_bins`; from the second round on only where a bin of the cone was open when the
    round began); a table goes on to the next round while it has an open bin, and at most
    ``open_max``. Then a bin of a positive-radius table ``pos[i]`` whose tangent points lie wholly
    on one of its blocked runs (``starts``, ``ends``: runs of the batch, key base ``base[i]``; ``ta``,
    ``tb``: the bins' tangent angles) gets reach 0, strictly inside the run."""
    nd = len(disks)
    sel = np.arange(nd)
    k_done = 0
    for r in range(len(ks)):
        w = ks[r] - k_done
        tb_ = np.empty(len(sel) * w, np.int64)
        ci = np.empty(len(sel) * w, np.int64)
        for i in range(len(sel)):
            for j in range(w):
                tb_[i * w + j] = sel[i]
                ci[i * w + j] = nearest[sel[i], k_done + j]
        if r == 0:
            cover_bins(C, R, eps, centers, radii, disks, tb_, ci, m, no_open, False, cs, sn, T)
        else:
            cover_bins(C, R, eps, centers, radii, disks, tb_, ci, m, np.isinf(T), True, cs, sn, T)
        k_done = ks[r]
        n_open = np.empty(len(sel), dtype=np.int64)
        open_counts(T, sel, n_open)
        sel = sel[(n_open > 0) & (n_open <= open_max)]
        if len(sel) == 0:
            break
    two_pi = 2.0 * math.pi
    for i in range(len(pos)):
        p = pos[i]
        for b in range(T.shape[1]):
            for s in range(2):
                if not tb[b, s] <= two_pi:
                    continue
                ka = base[i] + ta[b, s]
                j = count_at_most(starts, ka) - 1
                if j >= 0 and starts[j] < ka - 1e-9 and ends[j] > base[i] + tb[b, s] + 1e-9:
                    T[p, b, s] = 0.0


@njit(cache=True, nogil=True)
def count_below(a, key):
    """``np.searchsorted(a, key, side="left")``: the number of entries of sorted ``a`` below ``key``."""
    lo, hi = 0, len(a)
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True)
def count_at_most(a, key):
    """``np.searchsorted(a, key, side="right")``: the number of entries of sorted ``a`` at most ``key``."""
    lo, hi = 0, len(a)
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] <= key:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True)
def open_counts(T, sel, out):
    """``out[i]``: the number of bins of table ``sel[i]`` of ``T`` with an infinite reach on some side."""
    for i in range(len(sel)):
        n = 0
        for b in range(T.shape[1]):
            if T[sel[i], b, 0] == np.inf or T[sel[i], b, 1] == np.inf:
                n += 1
        out[i] = n


@njit(cache=True, nogil=True)
def points_in_circles(pts, grid, start, items, C, R, eps, bad):
    """The grown circles' part of :meth:`.problem._Problem.points_blocked`, in place: a point
    closer than ``R - eps`` to the centre of a circle listed in its bucket cell gets ``bad``."""
    x0, y0, h = grid[0], grid[1], grid[2]
    nx, ny = int(grid[3]), int(grid[4])
    for r in range(len(pts)):
        if bad[r]:
            continue
        px, py = pts[r, 0], pts[r, 1]
        c = _cell(px, x0, h, nx) * ny + _cell(py, y0, h, ny)
        for q in range(start[c], start[c + 1]):
            k = items[q]
            dx, dy = px - C[k, 0], py - C[k, 1]
            if math.sqrt(dx * dx + dy * dy) < R[k] - eps:
                bad[r] = True
                break
