"""The lazy search's A* loop as one compiled kernel (Numba), for worlds with reach bounds.

:meth:`.lazy._Lazy.search` spends about a quarter of a crowded world's time in its Python loop: a
heap pop, a few dictionary lookups per expansion and per candidate row. :func:`run` is the same
loop over flat arrays (the search's state lives in :class:`.lazy_compiled.KernelSearch`); it stops
and returns to Python whenever it needs what only Python builds:

- ``NEED_TABLES``: the node on top of the heap lies on a disk without a table. The kernel has chosen
  the batch (that disk and the others :meth:`.lazy._Lazy.table` would choose, from the same least
  ``f`` per disk, ties in the same order) and left the node on the heap;
- ``NEED_TESTS``: rows of an expansion step have no collision answer yet; the step waits (its state
  is kept) until Python has written the answers into the rows' ``status``;
- ``NEED_SPACE``: an array is too small for the next step (the node is still on the heap).

It runs the same arithmetic in the same order, with the same tie-breaking (``f``, then the push
sequence), so the nodes expanded, their order and the path are the Python loop's bit for bit;
``tests/test_oracle_kernel.py`` checks that.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .compiled import arc_rows

__all__ = ["run", "map_get", "map_put", "rehash", "DONE", "EMPTY", "NEED_TABLES", "NEED_TESTS", "NEED_SPACE"]

DONE, EMPTY, NEED_TABLES, NEED_TESTS, NEED_SPACE = 0, 1, 2, 3, 4

# scalars of the state (``iv``, int64): heap size, push sequence, nodes, steps, pool use, dominated
# nodes, step waiting for tests, fmin insertions, goal node, tables indexed, output count, its stop
IV_HEAP, IV_SEQ, IV_NODES, IV_STEPS, IV_POOL, IV_DOM, IV_WAIT, IV_FORD, IV_GOAL, IV_INDEXED, IV_OUT, IV_STOP = range(12)
N_IV = 12
# columns: heap ints (seq, node, parent node, parent table, parent row), heap floats (f, g, sweep);
# node ints (key, disk, parent node, parent table, parent row, step), node floats (best, theta,
# sweep); steps (table, pool offset, rows in order, cursor, node); tables (first row in the row
# arrays, rows, first run, last run, disk, positive radius)
H_SEQ, H_NODE, H_PN, H_PT, H_PR = range(5)
HF_F, HF_G, HF_SW = range(3)
N_KEY, N_DISK, N_PN, N_PT, N_PR, N_STEP = range(6)
NF_BEST, NF_THETA, NF_SW = range(3)
S_TAB, S_OFF, S_N, S_CUR, S_NODE = range(5)
T_S0, T_N, T_BEG, T_END, T_DISK, T_POS = range(6)
_GOAL = -2


#: an empty slot of the hash maps (no node or row key is this)
EMPTY_KEY = np.iinfo(np.int64).min


@njit(cache=True, nogil=True)
def _slot(keys, key):
    """The slot of ``key`` in the open-addressing map ``keys`` (size a power of two): where it is, or
    the empty slot where it goes."""
    mask = len(keys) - 1
    i = (key * -7046029254386353131) & mask  # (Fibonacci hashing, wrapping)
    while keys[i] != key and keys[i] != EMPTY_KEY:
        i = (i + 1) & mask
    return i


@njit(cache=True, nogil=True)
def map_get(keys, vals, key):
    """The value of ``key`` in the map ``(keys, vals)``, -1 when it has none."""
    i = _slot(keys, key)
    return vals[i] if keys[i] == key else -1


@njit(cache=True, nogil=True)
def map_put(keys, vals, key, val):
    i = _slot(keys, key)
    keys[i] = key
    vals[i] = val


@njit(cache=True, nogil=True)
def rehash(keys, vals, new_keys, new_vals):
    """Enter every entry of ``(keys, vals)`` in the empty, larger map ``(new_keys, new_vals)``."""
    for i in range(len(keys)):
        if keys[i] != EMPTY_KEY:
            map_put(new_keys, new_vals, keys[i], vals[i])


@njit(cache=True, nogil=True)
def _less(hf, hi, a, b):
    """Heap order of entries ``a`` and ``b``: ``(f, seq)``, as the Python loop's tuples compare."""
    fa, fb = hf[a, HF_F], hf[b, HF_F]
    return fa < fb or (fa == fb and hi[a, H_SEQ] < hi[b, H_SEQ])


@njit(cache=True, nogil=True)
def _swap(hf, hi, a, b):
    for c in range(hf.shape[1]):
        hf[a, c], hf[b, c] = hf[b, c], hf[a, c]
    for c in range(hi.shape[1]):
        hi[a, c], hi[b, c] = hi[b, c], hi[a, c]


@njit(cache=True, nogil=True)
def _push(iv, hf, hi, f, node, g, pn, pt, pr, sw):
    k = iv[IV_HEAP]
    iv[IV_HEAP] = k + 1
    hf[k, HF_F], hf[k, HF_G], hf[k, HF_SW] = f, g, sw
    hi[k, H_SEQ], hi[k, H_NODE], hi[k, H_PN], hi[k, H_PT], hi[k, H_PR] = iv[IV_SEQ], node, pn, pt, pr
    iv[IV_SEQ] += 1
    while k > 0:
        p = (k - 1) >> 1
        if not _less(hf, hi, k, p):
            break
        _swap(hf, hi, k, p)
        k = p


@njit(cache=True, nogil=True)
def _pop(iv, hf, hi):
    """Remove the top entry (it has been read)."""
    n = iv[IV_HEAP] - 1
    iv[IV_HEAP] = n
    if n == 0:
        return
    _swap(hf, hi, 0, n)
    k = 0
    while True:
        a, b = 2 * k + 1, 2 * k + 2
        s = k
        if a < n and _less(hf, hi, a, s):
            s = a
        if b < n and _less(hf, hi, b, s):
            s = b
        if s == k:
            return
        _swap(hf, hi, k, s)
        k = s


@njit(cache=True, nogil=True)
def _choose_batch(disk, f, fmin_val, fmin_ord, batch_max, slack, out):
    """:meth:`.lazy._Lazy.table`'s batch: ``disk``, then up to ``batch_max - 1`` disks without a table
    of least pushed ``f`` (ties by first insertion, as ``heapq.nsmallest`` over a dict) at most
    ``f + slack``; their entries are removed. Returns the batch's size (written to ``out``)."""
    fmin_val[disk] = np.inf
    out[0] = disk
    nb = 1
    if batch_max > 1:
        present = np.flatnonzero(fmin_val < np.inf)
        if len(present):
            present = present[np.argsort(fmin_ord[present])]
            present = present[np.argsort(fmin_val[present], kind="mergesort")][: batch_max - 1]
            lim = f + slack
            for d in present:
                if fmin_val[d] <= lim:
                    out[nb] = d
                    nb += 1
            for k in range(1, nb):
                fmin_val[out[k]] = np.inf
    return nb


@njit(cache=True, nogil=True)
def _index_tables(iv, tab, r_own, own_keys, own_vals, n_tabs):
    """Enter the own-end node keys of the new positive-radius tables in the map ``own``: their row."""
    for tid in range(iv[IV_INDEXED], n_tabs):
        if tab[tid, T_POS]:
            s0 = tab[tid, T_S0]
            for r in range(s0, s0 + tab[tid, T_N]):
                if r_own[r] >= 0:  # (the goal's tangents have none)
                    map_put(own_keys, own_vals, r_own[r], r)
    iv[IV_INDEXED] = n_tabs


@njit(cache=True, nogil=True)
def run(iv, hf, hi, nfl, nin, closed, steps, p_order, p_fs, p_sweep, p_cost, fc_buf, tab, tab_of_disk, n_tabs,
        r_theta, r_length, r_h, r_tgt_theta, r_best, r_left, r_right, r_tgt, r_tgt_disk, r_own, r_status,
        node_keys, node_vals, own_keys, own_vals, fmin_val, fmin_ord, is_point, R, run_start, slot, key_unit, prune,
        batch_max, slack, min_batch, start_tab, out):
    """Run the search until it ends (``DONE``: the goal popped; ``EMPTY``: the heap is empty) or
    needs Python (see the module docstring); returns the code. ``out`` gets a table batch's disks or
    the rows to test (``iv[IV_OUT]`` of them); ``fc_buf`` is scratch for a step's keys (as long as
    the largest table). The tables' rows are in the ``r_*`` arrays (table
    ``t``: rows ``tab[t, T_S0]`` on); ``node`` maps node keys to node indices, ``own`` own-end node
    keys to rows (open-addressing maps, at most half full)."""
    _index_tables(iv, tab, r_own, own_keys, own_vals, n_tabs)
    wait = iv[IV_WAIT]
    if wait >= 0:  # a step whose rows have been tested
        iv[IV_WAIT] = -1
        _finish(iv, wait, iv[IV_STOP], hf, hi, nfl, nin, steps, p_order, p_fs, p_sweep, p_cost, tab, tab_of_disk,
                r_length, r_h, r_tgt_theta, r_best, r_tgt, r_tgt_disk, r_status, node_keys, node_vals, own_keys,
                own_vals, fmin_val, fmin_ord, prune)
    while iv[IV_HEAP] > 0:
        f, g = hf[0, HF_F], hf[0, HF_G]
        node = hi[0, H_NODE]
        if g >= 0.0:  # a node entry, not a resumed expansion
            if closed[node] or g > nfl[node, NF_BEST]:
                _pop(iv, hf, hi)
                continue
            disk = nin[node, N_DISK]
            if disk >= 0 and tab_of_disk[disk] < 0:
                iv[IV_OUT] = _choose_batch(disk, f, fmin_val, fmin_ord, batch_max, slack, out)
                return NEED_TABLES
            tid = start_tab if disk < 0 else tab_of_disk[disk]
            n = tab[tid, T_N]
            if _no_room(iv, hf, nfl, node_keys, n) or iv[IV_STEPS] + 1 > steps.shape[0] or iv[IV_POOL] + n > len(p_order):
                out[0] = n
                return NEED_SPACE
            pn, pt, pr, sw = hi[0, H_PN], hi[0, H_PT], hi[0, H_PR], hf[0, HF_SW]
            _pop(iv, hf, hi)
            closed[node] = True
            nin[node, N_PN], nin[node, N_PT], nin[node, N_PR], nfl[node, NF_SW] = pn, pt, pr, sw
            if node == iv[IV_GOAL]:
                return DONE
            s0 = tab[tid, T_S0]
            off = iv[IV_POOL]
            sweep, cost, fc, order = p_sweep[off:off + n], p_cost[off:off + n], fc_buf[:n], p_order[off:off + n]
            length, h = r_length[s0:s0 + n], r_h[s0:s0 + n]
            if disk < 0 or is_point[disk] or n == 0:
                for r in range(n):
                    sweep[r] = 0.0
                    cost[r] = 0.0
                    fc[r] = g + 0.0 + length[r] + h[r]
                    order[r] = r
                cnt = n
                if n > 1:
                    order[:] = np.argsort(fc, kind="mergesort")
            else:
                # dominated along a free arc by an expanded node of this disk (see .lazy)
                r0 = map_get(own_keys, own_vals, nin[node, N_KEY])
                if prune and r0 >= 0 and r_best[r0] <= g:
                    iv[IV_DOM] += 1
                    continue
                theta = nfl[node, NF_THETA]
                cnt = arc_rows(theta, g, R[disk], run_start, slot[disk] * key_unit + theta, r_theta[s0:s0 + n],
                               r_left[s0:s0 + n], r_right[s0:s0 + n], tab[tid, T_BEG], tab[tid, T_END], length, h,
                               r_best[s0:s0 + n], sweep, cost, fc, order)
            fs = p_fs[off:off + n]
            for k in range(cnt):
                fs[k] = fc[order[k]]
            st = iv[IV_STEPS]
            iv[IV_STEPS] = st + 1
            iv[IV_POOL] = off + n
            steps[st, S_TAB], steps[st, S_OFF], steps[st, S_N], steps[st, S_CUR], steps[st, S_NODE] = tid, off, cnt, 0, node
            nin[node, N_STEP] = st
        else:
            st = nin[node, N_STEP]
            tid, cnt, cur = steps[st, S_TAB], steps[st, S_N], steps[st, S_CUR]
            if _no_room(iv, hf, nfl, node_keys, cnt - cur):
                out[0] = cnt - cur
                return NEED_SPACE
            _pop(iv, hf, hi)
        off, cnt, cur = steps[st, S_OFF], steps[st, S_N], steps[st, S_CUR]
        stop = np.searchsorted(p_fs[off:off + cnt], f, side="right")
        stop = min(cnt, max(stop, cur + min_batch))
        s0 = tab[tid, T_S0]
        k_out = 0
        for k in range(cur, stop):
            r = p_order[off + k]
            if r_status[s0 + r] < 0:
                out[k_out] = r
                k_out += 1
        if k_out:
            iv[IV_OUT], iv[IV_WAIT], iv[IV_STOP] = k_out, st, stop
            return NEED_TESTS
        _finish(iv, st, stop, hf, hi, nfl, nin, steps, p_order, p_fs, p_sweep, p_cost, tab, tab_of_disk, r_length, r_h,
                r_tgt_theta, r_best, r_tgt, r_tgt_disk, r_status, node_keys, node_vals, own_keys, own_vals, fmin_val,
                fmin_ord, prune)
    return EMPTY


@njit(cache=True, nogil=True)
def _no_room(iv, hf, nfl, node_keys, rows):
    """Whether a step of ``rows`` rows might not fit: its pushes in the heap, its new nodes in the
    node arrays and (half full at most) the node map."""
    nodes = iv[IV_NODES] + rows
    return iv[IV_HEAP] + rows + 1 > hf.shape[0] or nodes > nfl.shape[0] or 2 * nodes > len(node_keys)


@njit(cache=True, nogil=True)
def _finish(iv, st, stop, hf, hi, nfl, nin, steps, p_order, p_fs, p_sweep, p_cost, tab, tab_of_disk, r_length, r_h,
            r_tgt_theta, r_best, r_tgt, r_tgt_disk, r_status, node_keys, node_vals, own_keys, own_vals, fmin_val,
            fmin_ord, prune):
    """An expansion step's pushes: the resumed expansion (when rows are left), then each free row's
    target node whose ``g`` it improves and that is not dominated already, as the Python loop."""
    tid, off, cnt, cur, node = steps[st, S_TAB], steps[st, S_OFF], steps[st, S_N], steps[st, S_CUR], steps[st, S_NODE]
    steps[st, S_CUR] = stop
    if stop < cnt:
        _push(iv, hf, hi, p_fs[off + stop], node, -1.0, -1, -1, -1, 0.0)
    g = nfl[node, NF_BEST]
    s0 = tab[tid, T_S0]
    for k in range(cur, stop):
        r = p_order[off + k]
        q = s0 + r
        if r_status[q] != 1:
            continue
        gn = g + p_cost[off + r] + r_length[q]
        tg, td = r_tgt[q], r_tgt_disk[q]
        i = _slot(node_keys, tg)
        if node_keys[i] == tg:
            j = node_vals[i]
            if not gn < nfl[j, NF_BEST]:
                continue
        else:
            j = iv[IV_NODES]
            iv[IV_NODES] = j + 1
            node_keys[i], node_vals[i] = tg, j
            nin[j, N_KEY], nin[j, N_DISK], nin[j, N_STEP] = tg, td, -1
            nfl[j, NF_THETA] = r_tgt_theta[q]
            if tg == _GOAL:
                iv[IV_GOAL] = j
        nfl[j, NF_BEST] = gn
        if prune and td >= 0 and tab_of_disk[td] >= 0:
            r1 = map_get(own_keys, own_vals, tg)
            if r1 >= 0 and r_best[r1] <= gn:
                iv[IV_DOM] += 1
                continue
        fn = gn + r_h[q]
        _push(iv, hf, hi, fn, j, gn, node, tid, r, p_sweep[off + r])
        if td >= 0 and tab_of_disk[td] < 0 and fn < fmin_val[td]:
            if fmin_val[td] == np.inf:
                fmin_ord[td] = iv[IV_FORD]
                iv[IV_FORD] += 1
            fmin_val[td] = fn
