"""The lazy search of a world with reach bounds, run by the compiled A* loop
(:func:`.compiled_search.run`).

:class:`KernelSearch` holds the search's state as flat arrays, builds what the kernel asks for (a
batch of tables, the collision answers of a step's rows, more room) and resumes it. Tables are
built by :func:`.tables.build_tables` as for the Python loop, and their rows copied into the
kernel's row arrays; the answers that :meth:`.lazy._Lazy.test` writes into a table are copied
after it. The result is the Python loop's: the same nodes expanded in the same order, the same path.
"""

from __future__ import annotations

import math

import numpy as np

from . import compiled_search as K
from .geometry import _KEY
from .tables import build_tables

#: the first size of the search's arrays (a power of two; they grow by doubling)
ROOM = 1024
#: the row columns the kernel reads, and their types
_COLUMNS = (("theta", np.float64), ("length", np.float64), ("h", np.float64), ("tgt_theta", np.float64),
            ("left", np.int64), ("right", np.int64), ("tgt", np.int64), ("tgt_disk", np.int64), ("own", np.int64),
            ("status", np.int8))


class KernelSearch:
    """One lazy search (of :class:`.lazy._Lazy` ``lz``) by the compiled loop; :meth:`run` returns
    ``(n_nodes, edges)`` as :meth:`.lazy._Lazy.search` does.

    The tables' rows are copied into one array per column (grown by doubling) as their batches are
    built, and the collision answers that :meth:`.lazy._Lazy.test` writes into a table's
    ``status`` after it; ``best`` (the arc costs reached per row) is the kernel's own."""

    def __init__(self, lz, batch_max, slack, min_batch):
        self.lz = lz
        self.params = (batch_max, slack, min_batch)
        m = lz.prob.m
        self.iv = np.zeros(K.N_IV, dtype=np.int64)
        self.iv[K.IV_WAIT] = self.iv[K.IV_GOAL] = -1
        n = ROOM
        self.hf, self.hi = np.zeros((n, 3)), np.zeros((n, 5), dtype=np.int64)
        self.nfl, self.nin = np.zeros((n, 3)), np.zeros((n, 6), dtype=np.int64)
        self.closed = np.zeros(n, dtype=np.bool_)
        self.node_map = _empty_map(2 * n)
        self.steps = np.zeros((n, 5), dtype=np.int64)
        self.pools = [np.zeros(4 * n, dtype=np.int64)] + [np.zeros(4 * n) for _ in range(3)]  # order, fs, sweep, cost
        self.tab = np.zeros((n, 6), dtype=np.int64)
        self.tab_of_disk = np.full(m, -1, dtype=np.int64)
        self.tables = []  # by table id
        self.rows = {name: np.zeros(4 * n, dtype=dt) for name, dt in _COLUMNS}
        # the least g + arc with which an expanded node of its disk reaches each row's tangent point
        self.rows["best"] = np.full(4 * n, math.inf)
        self.n_rows = 0
        self.own_map = _empty_map(8 * n)
        self.fmin_val, self.fmin_ord = np.full(m, math.inf), np.zeros(m, dtype=np.int64)
        self.out = np.zeros(64, dtype=np.int64)
        self.fc = np.zeros(64)  # (scratch of the kernel, as long as ``out``)

    # -- tables ---------------------------------------------------------------------------------
    def _add_rows(self, cols, disks, pos):
        """Register a batch's tables (``disks``: -1 for the start's): their rows and extents."""
        cut = np.asarray(cols["cut"], dtype=np.int64)
        n0, n = self.n_rows, int(cut[-1])
        if n0 + n > len(self.rows["status"]):
            self.rows = {name: _grown(a, n0 + n, math.inf if name == "best" else 0) for name, a in self.rows.items()}
        for name, _ in _COLUMNS:
            self.rows[name][n0:n0 + n] = cols[name]
        self.n_rows = n0 + n
        if 2 * self.n_rows > len(self.own_map[0]):  # (the own-end map at most half full)
            self.own_map = _rehashed(self.own_map, 2 * self.n_rows)
        t0 = len(self.tables)
        if t0 + len(disks) > len(self.tab):
            self.tab = _grown(self.tab, t0 + len(disks))
        sizes = np.diff(cut)
        self.tab[t0:t0 + len(disks)] = np.column_stack([n0 + cut[:-1], sizes, cols["beg"], cols["end"], disks, pos])
        for tid, disk in enumerate(disks, start=t0):
            self.tables.append(self.lz.tables[disk] if disk >= 0 else self.start)
            if disk >= 0:
                self.tab_of_disk[disk] = tid
        if len(disks) and len(self.out) < int(sizes.max()) + 64:
            self.out = np.zeros(2 * (int(sizes.max()) + 64), dtype=np.int64)
            self.fc = np.zeros(len(self.out))

    def _start(self):
        lz = self.lz
        t = self.start = lz.start_table()
        n = len(t.theta)
        zeros = np.zeros(n, dtype=np.int64)
        self._add_rows({"cut": [0, n], "beg": [0], "end": [0], "theta": t.theta, "length": t.length, "h": t.h,
                        "tgt_theta": t.tgt_theta, "left": zeros, "right": zeros, "tgt": t.tgt,
                        "tgt_disk": t.tgt_disk, "own": t.own, "status": t.status}, [-1], [0])
        # the start: node 0 (key -1, no disk), its entry first (sequence 0)
        K.map_put(*self.node_map, -1, 0)
        self.nin[0] = (-1, -1, -1, -1, -1, -1)
        self.nfl[0] = (0.0, 0.0, 0.0)
        self.hf[0] = (float(np.linalg.norm(lz.S - lz.G)), 0.0, 0.0)
        self.hi[0] = (0, 0, -1, -1, -1)
        self.iv[K.IV_HEAP], self.iv[K.IV_SEQ], self.iv[K.IV_NODES] = 1, 1, 1

    # -- room ----------------------------------------------------------------------------------
    def _grow(self, need):
        """Make room for a step of ``need`` rows (heap entries, nodes, a step and its pool)."""
        iv = self.iv
        heap, nodes = int(iv[K.IV_HEAP]) + need + 1, int(iv[K.IV_NODES]) + need
        if heap > len(self.hf):
            self.hf, self.hi = _grown(self.hf, heap), _grown(self.hi, heap)
        if nodes > len(self.nfl):
            self.nfl, self.nin, self.closed = _grown(self.nfl, nodes), _grown(self.nin, nodes), _grown(self.closed, nodes)
        if 2 * nodes > len(self.node_map[0]):
            self.node_map = _rehashed(self.node_map, 2 * nodes)
        if iv[K.IV_STEPS] + 1 > len(self.steps):
            self.steps = _grown(self.steps, int(iv[K.IV_STEPS]) + 1)
        if iv[K.IV_POOL] + need > len(self.pools[0]):
            self.pools = [_grown(p, int(iv[K.IV_POOL]) + need) for p in self.pools]

    # -- the search ------------------------------------------------------------------------------
    def run(self):
        lz = self.lz
        prob = lz.prob
        self._start()
        batch_max, slack, min_batch = self.params
        while True:
            r = self.rows
            code = K.run(self.iv, self.hf, self.hi, self.nfl, self.nin, self.closed, self.steps, *self.pools, self.fc,
                         self.tab, self.tab_of_disk, len(self.tables), r["theta"], r["length"], r["h"], r["tgt_theta"],
                         r["best"], r["left"], r["right"], r["tgt"], r["tgt_disk"], r["own"], r["status"],
                         *self.node_map, *self.own_map, self.fmin_val, self.fmin_ord, prob.is_point, prob.R,
                         prob.run_start, prob.arcs.slot, _KEY, lz.prune_dominated, batch_max, slack, min_batch,
                         0, self.out)
            k = int(self.iv[K.IV_OUT])
            if code == K.NEED_TABLES:
                disks = self.out[:k].tolist()
                cols = build_tables(lz, disks)
                lz._count(int(cols["cut"][-1]))
                self._add_rows(cols, disks, cols["pos"])
            elif code == K.NEED_TESTS:
                tid = int(self.steps[self.iv[K.IV_WAIT], K.S_TAB])
                t, rows = self.tables[tid], self.out[:k].copy()
                lz.test(t, rows)
                r["status"][self.tab[tid, K.T_S0] + rows] = t.status[rows]
            elif code == K.NEED_SPACE:
                self._grow(int(self.out[0]))
            else:
                break
        lz.n_dominated = int(self.iv[K.IV_DOM])
        n_nodes = int(self.iv[K.IV_NODES])
        if code == K.EMPTY:
            return n_nodes, None
        edges = []
        node = int(self.iv[K.IV_GOAL])
        while node != 0:
            prev, tid, row = (int(x) for x in self.nin[node, K.N_PN:K.N_PR + 1])
            at = None if prev == 0 else (int(self.nin[prev, K.N_DISK]), float(self.nfl[prev, K.NF_THETA]))
            edges.append((at, self.tables[tid], row, float(self.nfl[node, K.NF_SW])))
            node = prev
        edges.reverse()
        return n_nodes, edges


def _empty_map(size):
    """An empty open-addressing map of ``size`` slots (a power of two): ``(keys, values)``."""
    return np.full(size, K.EMPTY_KEY, dtype=np.int64), np.zeros(size, dtype=np.int64)


def _rehashed(kv, need):
    """The map ``kv`` in at least ``need`` slots (doubled)."""
    size = len(kv[0])
    while size < need:
        size *= 2
    out = _empty_map(size)
    K.rehash(*kv, *out)
    return out


def _grown(a, need, fill=0):
    """``a`` with at least ``need`` rows (doubled), the first rows kept, the new ones ``fill``."""
    size = len(a)
    while size < need:
        size *= 2
    out = np.full((size,) + a.shape[1:], fill, dtype=a.dtype)
    out[: len(a)] = a
    return out
