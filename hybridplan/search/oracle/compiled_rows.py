"""A batch of the lazy oracle's tables as compiled loops (Numba): its first row filters, runs and assembly.

:func:`screened_bitangents` turns a batch's candidate pairs (:func:`.reach.candidate_pairs`) into
the bitangent rows that pass the two tests that need no tangent point: the row's end on its own
disk is free (:meth:`.problem._Problem.ends_valid_on`) and the screen by reach
(:func:`.compiled.maybe_within`). It replaces :func:`.geometry._bitangent_angles`' four flat
arrays of every pair's bitangents, the per-row selections and both tests' passes (a dozen NumPy
calls on arrays four times the pairs' length, most of whose rows both tests drop) with one loop
over the pairs that writes only the surviving rows.

The angles are those of :func:`.geometry._bitangent_angles` bit for bit: the per-pair ``arctan2``
and ``arccos`` stay NumPy's (:func:`.geometry.pair_angles`); the loop only adds, subtracts and
wraps them as that function does, and the rows come in its order (by type, then as the pairs).
The end test counts the batch's runs below and at the key as ``np.searchsorted`` does, among the
runs of the batch's disks (:func:`runs_subset`, :meth:`.problem._Problem.runs_of` as one loop);
:func:`angles_free` tests points on any built disks among that disk's runs alone.

:func:`assemble_rows` writes every column of a batch's kept rows (after the near test), each
table's rows together, in one pass: the NumPy assembly's dozen concatenations, its stable sort by
table and gathers, and its run lookups over all runs.
``tests/test_oracle_passes.py`` compares both with the NumPy functions'.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .compiled import count_at_most, count_below, maybe_within
from .geometry import _KEY, _TWO_PI

__all__ = ["screened_bitangents", "runs_subset", "angles_free", "assemble_rows"]


@njit(cache=True, nogil=True)
def _wrap(x):
    """:func:`.geometry._wrap_angle` of one angle in ``[-2 pi, 4 pi)``."""
    if x < 0.0:
        return x + _TWO_PI
    if x >= _TWO_PI:
        return x - _TWO_PI
    return x + 0.0


@njit(cache=True, nogil=True)
def screened_bitangents(I, J, tag, phi, bo, bi, outer_ok, both_pt, inner, disks, base, starts, ends, is_point,
                        point_ok, T, C, R, m, lo, hi, typ, i_lo, other, th_i, th_o, a):
    """The bitangent rows of the pairs ``(I, J)`` (``I < J``; pair ``p`` from table ``tag[p]``, the
    table of disk ``disks[tag[p]]``, which is ``I[p]`` or ``J[p]``) whose own end is free and which
    the screen by reach keeps, written to the first entries of the output arrays (each at least
    four per pair long); returns their number.

    ``phi, bo, bi, outer_ok, both_pt, inner``: :func:`.geometry.pair_angles` of the pairs. The
    outputs are :func:`.tables._bitangent_rows`' columns: the pair's disks ``lo, hi``, the type, whether
    the own disk is ``lo``, the other disk, the angles on the own and the other disk, the table.
    The own end's key ``base[table] + angle`` is free when no more of the batch's run starts
    (``starts``, sorted) than run ends (``ends``) lie at or below it; a point-disk's end by
    ``point_ok``. ``T, C, R, m``: the batch's reach tables, the disks and the margin of the screen."""
    n = len(I)
    c = 0
    for t in range(4):
        for p in range(n):
            if t == 0:
                ok = outer_ok[p]
            elif t == 1:
                ok = outer_ok[p] and not both_pt[p]
            else:
                ok = inner[p]
            if not ok:
                continue
            if t == 0:
                x = phi[p] + bo[p]
            elif t == 1:
                x = phi[p] - bo[p]
            elif t == 2:
                x = phi[p] + bi[p]
            else:
                x = phi[p] - bi[p]
            t_lo = _wrap(x)
            t_hi = t_lo if t < 2 else _wrap(x + math.pi)
            q = tag[p]
            own = disks[q]
            mine = I[p] == own
            oth = J[p] if mine else I[p]
            ti = t_lo if mine else t_hi
            if is_point[own]:
                if not point_ok[own]:
                    continue
            else:
                key = base[q] + ti
                if count_below(starts, key) > count_at_most(ends, key):
                    continue
            if not maybe_within(T, q, own, oth, t, mine, ti, C, R, m):
                continue
            lo[c], hi[c], typ[c], i_lo[c], other[c], a[c] = I[p], J[p], t, mine, oth, q
            th_i[c], th_o[c] = ti, t_hi if mine else t_lo
            c += 1
    return c


@njit(cache=True, nogil=True)
def runs_subset(run_start, run_end, base):
    """:meth:`.problem._Problem.runs_of`: the runs (sorted keys ``run_start``, ``run_end``) of the
    built disks with key bases ``base``, as ``(starts, ends, every)``; ``every`` (and no arrays)
    when those are at least a quarter of all runs, which are then looked up instead."""
    nb = len(base)
    lo = np.empty(nb, np.int64)
    cnt = np.empty(nb, np.int64)
    total = 0
    for i in range(nb):
        lo[i] = count_below(run_start, base[i] - 1.5)
        cnt[i] = count_below(run_start, base[i] + 7.5) - lo[i]
        total += cnt[i]
    if 4 * total >= len(run_start):
        return run_start[:0], run_end[:0], True
    order = np.arange(nb)
    for i in range(1, nb):  # (a few disks: an insertion sort by first run, stable)
        v, j = order[i], i - 1
        while j >= 0 and lo[order[j]] > lo[v]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = v
    starts, ends = np.empty(total), np.empty(total)
    c = 0
    for i in order:
        for q in range(lo[i], lo[i] + cnt[i]):
            starts[c], ends[c] = run_start[q], run_end[q]
            c += 1
    return starts, ends, False


@njit(cache=True, nogil=True)
def angles_free(run_start, run_end, first, slot, disk, theta, out):
    """:meth:`.problem._Problem.angle_valid` in place: ``out[r]`` when the point at angle ``theta[r]``
    on disk ``disk[r]`` (built, positive radius) is on none of its blocked runs. Looked up among
    the disk's own runs (``first``: where each slot's begin), whose counts below and at the key
    differ from those among all runs by the same number: the runs of the slots before it."""
    for r in range(len(disk)):
        s = slot[disk[r]]
        lo, hi = first[s], first[s + 1]
        key = s * _KEY + theta[r]
        out[r] = count_below(run_start[lo:hi], key) <= count_at_most(run_end[lo:hi], key)


@njit(cache=True, nogil=True)
def assemble_rows(nd, keep, status, a, lo, hi, typ, i_lo, other, th_i, th_o, dep, arr, ga, gt, gq, gk, G, m,
                  is_point, slot, first, run_start, goal, out_f, out_p, out_i, cut, beg, end):
    """:func:`.tables.build_tables`' columns of a batch's kept rows (``keep``, over the bitangent rows
    and then the goal's tangents), in place, each table's rows together in their order (its
    bitangents, then its goal tangents), and the tables' slices ``cut`` and first and last runs
    ``beg``, ``end`` (``slot``: the tables' slots); returns the number of rows.

    ``out_f`` (4, rows): theta, length, tgt_theta, h; ``out_p`` (4, rows, 2): dep, arr, A, B;
    ``out_i`` (8, rows): tgt, tgt_disk, seg, own, a, status, left, right. The NumPy assembly's
    arithmetic (lengths and ``h`` as ``np.linalg.norm``'s two squares, node keys as
    :meth:`.lazy._Lazy.node_key`); a row's ``left`` / ``right`` (the runs starting below / at most at
    its key among all runs) and a table's ``beg`` / ``end`` are counted among its disk's own runs
    (``first``), which differ by the runs of the slots before it: the same numbers."""
    nb = len(a)
    counts = np.zeros(nd + 1, np.int64)
    for r in range(nb + len(ga)):
        if keep[r]:
            counts[(a[r] if r < nb else ga[r - nb]) + 1] += 1
    for t in range(nd):
        counts[t + 1] += counts[t]
        sl = slot[t]
        beg[t] = 0 if sl < 0 else first[sl]
        end[t] = 0 if sl < 0 else first[sl + 1]
    at = np.empty(nd, np.int64)
    for t in range(nd):
        at[t] = counts[t]
    for t in range(nd + 1):
        cut[t] = counts[t]
    for r in range(nb + len(ga)):
        if not keep[r]:
            continue
        if r < nb:
            t = a[r]
            w = at[t]
            theta = th_i[r]
            sg = (lo[r] * m + hi[r]) * 4 + typ[r]
            j = other[r]
            out_i[0, w] = -(10 + j) if is_point[j] else sg * 2 + (1 if i_lo[r] else 0)
            out_i[1, w] = j
            out_i[3, w] = sg * 2 + (0 if i_lo[r] else 1)
            out_f[2, w] = th_o[r]
            px, py, qx, qy = dep[r, 0], dep[r, 1], arr[r, 0], arr[r, 1]
            if i_lo[r]:
                ax, ay, bx, by = px, py, qx, qy
            else:
                ax, ay, bx, by = qx, qy, px, py
        else:
            e = r - nb
            t = ga[e]
            w = at[t]
            theta = gt[e]
            sg = gk[e]
            out_i[0, w] = goal
            out_i[1, w] = -1
            out_i[3, w] = -1
            out_f[2, w] = 0.0
            px, py, qx, qy = gq[e, 0], gq[e, 1], G[0], G[1]
            ax, ay, bx, by = qx, qy, px, py
        at[t] += 1
        dx, dy = bx - ax, by - ay
        hx, hy = qx - G[0], qy - G[1]
        out_f[0, w] = theta
        out_f[1, w] = math.sqrt(dx * dx + dy * dy)
        out_f[3, w] = math.sqrt(hx * hx + hy * hy)
        out_p[0, w, 0], out_p[0, w, 1], out_p[1, w, 0], out_p[1, w, 1] = px, py, qx, qy
        out_p[2, w, 0], out_p[2, w, 1], out_p[3, w, 0], out_p[3, w, 1] = ax, ay, bx, by
        out_i[2, w] = sg
        out_i[4, w] = t
        out_i[5, w] = status[r]
        sl = slot[t]
        if sl < 0:
            out_i[6, w] = 0
            out_i[7, w] = 0
        else:
            key = sl * _KEY + theta
            r0, r1 = first[sl], first[sl + 1]
            out_i[6, w] = r0 + count_below(run_start[r0:r1], key)
            out_i[7, w] = r0 + count_at_most(run_start[r0:r1], key)
    return counts[nd]
