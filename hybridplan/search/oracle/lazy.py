"""The lazy tangent graph: A* that builds a node's edges only when the node is expanded.

It searches the same graph as :mod:`.full` (same tangent points, same free-segment and free-arc
tests, same arithmetic), but only the part A* needs:

* a *node* is the end of a tangent segment on a disk (a point-disk is one node), the start or the
  goal. Arcs and lines are merged into one kind of edge: from a node on disk ``i`` along a free arc of
  ``i`` (either way round; the free arcs are the complement of the disk's blocked runs) to the start
  of another tangent segment of ``i``, then along that segment to its other end;
* the first time a node of disk ``i`` is expanded, the disk's *table* is built: every candidate
  tangent segment with an end on ``i`` (bitangents to every other usable disk, the goal's tangents),
  with both tangent points free -- cheap vectorised arithmetic, no collision test yet;
* expanding a node sorts its table by ``f = g + arc + segment + |end - goal|`` and tests segments for
  collisions only in that order, a batch at a time (*partial expansion*): the node goes back on the
  heap keyed by the ``f`` of its first untested candidate. Segments are tested once (results are
  shared by the tables of both end disks);
* the heuristic ``|x - goal|`` is admissible and consistent (an arc-and-segment edge is never shorter
  than the straight distance it covers), so the goal's first pop is optimal, and an empty heap means
  every edge of the reachable part of the graph was generated: ``unreachable`` is a proof, as with the
  full graph.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from .geometry import _TWO_PI, _bitangent_angles, _point_tangents, _unit
from .reach import candidate_disks, reach_table, rows_reachable
from .result import OracleResult, finish

#: smallest number of candidate segments collision-tested per expansion step (vectorisation)
_MIN_BATCH = 32
_GOAL = -2
_START = -1


def _bitangents_of(C, R, i, J):
    """Bitangents of disk ``i`` with each disk of ``J`` (``i`` not in ``J``).

    Computed for the pairs ``(min, max)`` with :func:`.geometry._bitangent_angles`,
    like :func:`.geometry._bitangents`, so the tangent points equal the full graph's. Returns
    ``(lo, hi, typ, t_lo, t_hi)`` (type 0/1 outer, 2/3 inner).
    """
    return _bitangent_angles(C, R, np.minimum(i, J), np.maximum(i, J))


class _Table:
    """Candidate tangent segments leaving one disk (or the start), both tangent points free."""

    __slots__ = ("theta", "left", "right", "length", "tgt", "tgt_disk", "tgt_theta", "dep", "arr", "h",
                 "seg", "A", "B", "status", "beg", "end", "own", "best", "row_of")


class _Lazy:
    def __init__(self, prob, S, G):
        self.prob, self.S, self.G = prob, S, G
        C, R, m = prob.C, prob.R, prob.m
        self.m = m
        self.ids = np.arange(m)
        # segment keys: bitangents (lo * m + hi) * 4 + type, then the goal's tangents, the start's
        self.kG = 4 * m * m
        self.kS = self.kG + 2 * m + 2
        self.seg_free = {}
        self.tables = {}
        self.n_tested = 0
        self.n_dominated = 0

    def node_key(self, seg, side, disk):
        """Node keys of segment ends: a point-disk's ends are one node ``-(10 + disk)``."""
        key = seg * 2 + side
        pt = self.prob.is_point[disk]
        return np.where(pt, -(10 + disk), key)

    # -- tables -------------------------------------------------------------------------------
    def _finish_table(self, t, disk):
        prob = self.prob
        if disk >= 0 and not prob.is_point[disk]:
            base = prob.arc_base(disk)
            keys = base + t.theta
            t.left = np.searchsorted(prob.run_start, keys, side="left")
            t.right = np.searchsorted(prob.run_start, keys, side="right")
            t.beg = int(np.searchsorted(prob.run_start, base - 1.5, side="left"))
            t.end = int(np.searchsorted(prob.run_start, base + 7.5, side="left"))
        t.h = np.linalg.norm(t.arr - self.G, axis=1)
        t.status = np.full(len(t.theta), -1, dtype=np.int8)
        # best[r]: the least g + arc with which an expanded node of this disk reaches the tangent
        # point of row r; row_of: the row whose own end is a given node (see :meth:`search`)
        t.best = np.full(len(t.theta), math.inf)
        t.row_of = dict(zip(t.own.tolist(), range(len(t.own)))) if disk >= 0 and not prob.is_point[disk] else {}
        return t

    def table(self, disk):
        t = self.tables.get(disk)
        if t is not None:
            return t
        prob = self.prob
        C, R, m, G = prob.C, prob.R, self.m, self.G
        t = _Table()
        # only the disks that a segment shorter than its reach can end on (see :mod:`.reach`)
        T = reach_table(prob, C[disk], float(R[disk]), disk)
        J = candidate_disks(prob, T, C[disk], float(R[disk]), self.ids[self.ids != disk])
        J = J[prob.usable_of(J)]  # disks with no free point at all are skipped
        lo, hi, typ, tlo, thi = _bitangents_of(C, R, disk, J)
        i_lo = lo == disk
        other = np.where(i_lo, hi, lo)
        th_i = np.where(i_lo, tlo, thi)
        th_o = np.where(i_lo, thi, tlo)
        dd = np.full(len(lo), disk)
        ok = prob.ends_valid(dd, th_i) & prob.ends_valid(other, th_o)
        lo, hi, typ, i_lo, other, th_i, th_o = lo[ok], hi[ok], typ[ok], i_lo[ok], other[ok], th_i[ok], th_o[ok]
        seg = (lo * m + hi) * 4 + typ
        # the points, as the full graph computes them: C[d] + R[d] * unit(theta)
        dep = C[disk] + R[disk] * _unit(th_i)
        arr = C[other] + R[other][:, None] * _unit(th_o)
        A = np.where(i_lo[:, None], dep, arr)
        B = np.where(i_lo[:, None], arr, dep)
        tgt = self.node_key(seg, np.where(i_lo, 1, 0), other)
        own = seg * 2 + np.where(i_lo, 0, 1)  # the node at this disk's end (positive radius)
        # the goal's tangents of this disk (segment from G to the tangent point, as in the full graph)
        gq, gd, gt = _point_tangents(G, C, R, np.array([disk]))
        okg = prob.ends_valid(gd, gt)
        gq, gt = gq[okg], gt[okg]
        ng = len(gt)
        t.theta = np.concatenate([th_i, gt])
        t.length = np.concatenate([np.linalg.norm(B - A, axis=1), np.linalg.norm(gq - self.G, axis=1)])
        t.tgt = np.concatenate([tgt, np.full(ng, _GOAL)])
        t.tgt_disk = np.concatenate([other, np.full(ng, -1)])
        t.tgt_theta = np.concatenate([th_o, np.zeros(ng)])
        t.dep = np.concatenate([dep, gq])
        t.arr = np.concatenate([arr, np.repeat(self.G[None], ng, axis=0)])
        t.seg = np.concatenate([seg, self.kG + 2 * disk + np.arange(ng)])
        t.own = np.concatenate([own, np.full(ng, -1)])
        t.A = np.concatenate([A, np.repeat(self.G[None], ng, axis=0)])
        t.B = np.concatenate([B, gq])
        self._prefilter(t, reachable=rows_reachable(prob, T, C[disk], t.dep, t.arr))
        self.tables[disk] = self._finish_table(t, disk)
        return t

    def _prefilter(self, t, reachable):
        """Drop the rows longer than their reach (:mod:`.reach`) and those whose segment is blocked
        near one of its ends (one vectorised test): both are blocked."""
        keep = reachable
        ii = np.nonzero(keep)[0]
        keep[ii] = self.prob.segments_free_batch(t.A[ii], t.B[ii], ends_only=True)
        for name in ("theta", "length", "tgt", "tgt_disk", "tgt_theta", "dep", "arr", "seg", "A", "B", "own"):
            setattr(t, name, getattr(t, name)[keep])

    def start_table(self):
        prob = self.prob
        C, R, m, S, G = prob.C, prob.R, self.m, self.S, self.G
        t = _Table()
        T = reach_table(prob, S, 0.0)
        if m:
            Qs, ds, ts = _point_tangents(S, C, R, candidate_disks(prob, T, S, 0.0, np.arange(m)))
            ok = prob.ends_valid(ds, ts)
            Qs, ds, ts = Qs[ok], ds[ok], ts[ok]
        else:
            Qs, ds, ts = np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0)
        n = len(Qs)
        seg = self.kS + np.arange(n + 1)
        t.theta = np.zeros(n + 1)
        t.tgt = np.concatenate([self.node_key(seg[:n], np.ones(n, dtype=np.int64), ds), [_GOAL]])
        t.tgt_disk = np.concatenate([ds, [-1]])
        t.tgt_theta = np.concatenate([ts, [0.0]])
        t.arr = np.concatenate([Qs, G[None]])
        t.dep = np.repeat(S[None], n + 1, axis=0)
        t.A = t.dep
        t.B = t.arr
        t.length = np.linalg.norm(t.B - t.A, axis=1)
        t.seg = seg
        t.own = np.full(n + 1, -1)
        self._prefilter(t, reachable=rows_reachable(prob, T, S, t.dep, t.arr))
        return self._finish_table(t, -1)

    # -- collision tests, shared between the tables of both end disks --------------------------
    def test(self, t, rows):
        st = t.status[rows]
        unk = rows[st < 0]
        if len(unk):
            cache = self.seg_free
            todo = []
            for r, s in zip(unk.tolist(), t.seg[unk].tolist()):
                v = cache.get(s)
                if v is None:
                    todo.append(r)
                else:
                    t.status[r] = v
            if todo:
                todo = np.asarray(todo, dtype=np.int64)
                free = self.prob.segments_free_batch(t.A[todo], t.B[todo], ends_done=True)
                self.n_tested += len(todo)
                t.status[todo] = free
                cache.update(zip(t.seg[todo].tolist(), free.tolist()))
        return rows[t.status[rows] == 1]

    # -- the search ---------------------------------------------------------------------------
    def search(self):
        prob = self.prob
        R = prob.R
        G = self.G
        best = {_START: 0.0}
        parent = {}
        info = self.info = {_START: (-1, 0.0)}  # node -> (disk, theta)
        closed = set()
        states = {}
        heap = [(float(np.linalg.norm(self.S - G)), 0, _START, 0.0)]
        seq = 1
        while heap:
            f, _, node, g = heapq.heappop(heap)
            if g >= 0.0:  # a node entry, not a resumed expansion
                if node in closed or g > best[node]:
                    continue
                closed.add(node)
                if node == _GOAL:
                    return best, parent
                disk, theta = info[node]
                if disk < 0:
                    t = self.start_table()
                    cost = np.zeros(len(t.theta))
                    sweep = cost
                    ok = np.ones(len(cost), dtype=bool)
                else:
                    t = self.table(disk)
                    if prob.is_point[disk] or len(t.theta) == 0:
                        cost = np.zeros(len(t.theta))
                        sweep = cost
                        ok = np.ones(len(cost), dtype=bool)
                    else:
                        # a node reached more cheaply along a free arc from an expanded node of
                        # the same disk is dominated: every edge it would generate was generated
                        # by that node at no greater cost, so its expansion is skipped
                        r0 = t.row_of.get(node)
                        if r0 is not None and t.best[r0] <= g:
                            self.n_dominated += 1
                            continue
                        sweep, ok = self.arc_sweeps(t, disk, theta)
                        cost = R[disk] * np.abs(sweep)
                        t.best[ok] = np.minimum(t.best[ok], g + cost[ok])
                fc = g + cost + t.length + t.h
                rows = np.nonzero(ok)[0]
                order = rows[np.argsort(fc[rows], kind="stable")]
                st = [t, order, fc[order], sweep, cost, 0]
                states[node] = st
            else:
                st = states[node]
            g = best[node]
            t, order, fs, sweep, cost, cur = st
            n = len(order)
            stop = int(np.searchsorted(fs, f, side="right"))
            stop = min(n, max(stop, cur + _MIN_BATCH))
            rows = self.test(t, order[cur:stop])
            st[5] = stop
            if stop < n:
                heapq.heappush(heap, (float(fs[stop]), seq, node, -1.0))
                seq += 1
            if len(rows) == 0:
                continue
            ng = g + cost[rows] + t.length[rows]
            for r, gn, tg in zip(rows.tolist(), ng.tolist(), t.tgt[rows].tolist()):
                if gn < best.get(tg, math.inf):
                    best[tg] = gn
                    parent[tg] = (node, t, r, float(sweep[r]))
                    if tg not in info:
                        info[tg] = (int(t.tgt_disk[r]), float(t.tgt_theta[r]))
                    heapq.heappush(heap, (gn + float(t.h[r]), seq, tg, gn))
                    seq += 1
        return best, None

    def arc_sweeps(self, t, disk, theta):
        """Signed sweep of the shorter free arc from ``theta`` to each candidate's tangent point."""
        prob = self.prob
        key = prob.arc_base(disk) + theta
        rn = int(np.searchsorted(prob.run_start, key, side="right"))
        ln = int(np.searchsorted(prob.run_start, key, side="left"))
        tc = t.theta
        fwd = tc >= theta
        # ccw from the node to the candidate (through 2 pi when the candidate's angle is smaller)
        ccw_ok = np.where(fwd, t.left == rn, (rn == t.end) & (t.left == t.beg))
        ccw = np.where(fwd, tc - theta, tc + _TWO_PI - theta)
        # cw from the node to the candidate = ccw from the candidate to the node
        bwd = theta >= tc
        cw_ok = np.where(bwd, ln == t.right, (t.right == t.end) & (ln == t.beg))
        cw = np.where(bwd, theta - tc, theta + _TWO_PI - tc)
        use_ccw = ccw_ok & (~cw_ok | (ccw <= cw))
        sweep = np.where(use_ccw, ccw, -cw)
        return sweep, ccw_ok | cw_ok


def solve_lazy(scenario, prob, S, G, max_angle_step) -> OracleResult:
    """Shortest path of a prepared problem by lazy A* (see the module docstring)."""
    lz = _Lazy(prob, S, G)
    best, parent = lz.search()
    n_nodes = len(best)
    n_edges = sum(1 for v in lz.seg_free.values() if v)
    if parent is None:
        return OracleResult("unreachable", "the goal is not reachable from the start: the grown obstacles "
                            "and the bounds separate them", n_nodes=n_nodes, n_edges=n_edges)
    C, R = prob.C, prob.R
    edges = []
    node = _GOAL
    while node != _START:
        edges.append(parent[node])
        node = parent[node][0]
    pieces = []
    for prev, t, r, sw in reversed(edges):
        p, q = t.dep[r], t.arr[r]
        if prev != _START and sw != 0.0:
            disk, t0 = lz.info[prev]
            cen = (float(C[disk, 0]), float(C[disk, 1]))
            pieces.append(("arc", cen, float(R[disk]), t0, t0 + sw))
        # segments are stored in their tested orientation; the path runs dep -> arr
        if np.any(p != q):
            pieces.append(("line", (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))))
    return finish(scenario, S, G, pieces, n_nodes, n_edges, max_angle_step, "lazy tangent graph")
