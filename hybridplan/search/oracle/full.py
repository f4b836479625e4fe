"""The full tangent graph: every free bitangent of every pair of disks, searched by Dijkstra.

O(n^2) candidate segments; kept as the reference of the lazy solver (``method="full"``).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .geometry import _TWO_PI, _bitangents, _point_tangents
from .result import OracleResult, finish

#: number of disk pairs whose bitangents are built and checked at once (bounds the memory)
_PAIR_CHUNK = 50_000


def solve_full(scenario, prob, S, G, max_angle_step) -> OracleResult:
    """Shortest path on the full tangent graph of a prepared problem (see :func:`problem.prepare`)."""
    C, R, m = prob.C, prob.R, prob.m
    prob.arcs.build_all()  # every disk is looked at: build all blocked runs at once (slot = disk)
    ends_valid = prob.ends_valid

    # candidate segments, as (P, Q, endpoint disk or -1 start / -2 goal, angles); checked in chunks
    seg_P, seg_Q, seg_dp, seg_dq, seg_tp, seg_tq = [], [], [], [], [], []

    def check(P, Q, dp, dq, tp, tq):
        ok = np.ones(len(P), dtype=bool)
        mp, mq = dp >= 0, dq >= 0
        ok[mp] &= ends_valid(dp[mp], tp[mp])
        ok[mq] &= ends_valid(dq[mq], tq[mq])
        ii = np.nonzero(ok)[0]
        free = prob.segments_free(P[ii], Q[ii])
        ii = ii[free]
        for lst, arr in zip((seg_P, seg_Q, seg_dp, seg_dq, seg_tp, seg_tq), (P, Q, dp, dq, tp, tq)):
            lst.append(arr[ii])

    all_disks = np.arange(m)
    # direct segment and tangents from start and goal
    check(S[None], G[None], np.array([-1]), np.array([-2]), np.zeros(1), np.zeros(1))
    for P0, lab in ((S, -1), (G, -2)):
        if m:
            Qt, dt, tt = _point_tangents(P0, C, R, all_disks)
            n = len(Qt)
            check(np.repeat(P0[None], n, axis=0), Qt, np.full(n, lab), dt, np.zeros(n), tt)
    # bitangents, pair chunk by pair chunk; disks with no free point at all are skipped
    usable = prob.usable
    ids = np.nonzero(usable)[0]
    if len(ids) > 1:
        iu, ju = np.triu_indices(len(ids), k=1)
        for s0 in range(0, len(iu), _PAIR_CHUNK):
            I = ids[iu[s0:s0 + _PAIR_CHUNK]]
            J = ids[ju[s0:s0 + _PAIR_CHUNK]]
            P, Q, dI, dJ, tI, tJ = _bitangents(C, R, I, J)
            check(P, Q, dI, dJ, tI, tJ)

    P = np.concatenate(seg_P)
    Q = np.concatenate(seg_Q)
    dp = np.concatenate(seg_dp)
    dq = np.concatenate(seg_dq)
    tp = np.concatenate(seg_tp)
    tq = np.concatenate(seg_tq)
    ns = len(P)

    # nodes: 0 start, 1 goal, 2 + k the point-disk k, then one node per segment end on a real disk
    def node_ids(d, base):
        out = np.empty(len(d), dtype=np.int64)
        out[d == -1] = 0
        out[d == -2] = 1
        isd = d >= 0
        pt = np.zeros(len(d), dtype=bool)
        pt[isd] = prob.is_point[d[isd]]
        out[pt] = 2 + d[pt]
        real = isd & ~pt
        out[real] = base + np.arange(len(d))[real]
        return out, real

    base_p = 2 + m
    base_q = base_p + ns
    u_p, real_p = node_ids(dp, base_p)
    u_q, real_q = node_ids(dq, base_q)
    n_total = base_q + ns
    xy = np.zeros((n_total, 2))
    xy[0], xy[1] = S, G
    xy[2:2 + m] = C
    xy[u_p] = P
    xy[u_q] = Q
    node_disk = np.full(n_total, -1, dtype=np.int64)
    node_theta = np.zeros(n_total)
    node_disk[u_p[real_p]], node_theta[u_p[real_p]] = dp[real_p], tp[real_p]
    node_disk[u_q[real_q]], node_theta[u_q[real_q]] = dq[real_q], tq[real_q]

    eu = [u_p]
    ev = [u_q]
    ew = [np.linalg.norm(Q - P, axis=1)]
    earc = [np.full(ns, -1, dtype=np.int64)]  # disk of an arc edge, -1 for a line
    esweep = [np.zeros(ns)]

    # arcs between consecutive tangent points of each disk
    rn = np.concatenate([u_p[real_p], u_q[real_q]])
    if len(rn):
        rd, rt = node_disk[rn], node_theta[rn]
        order = np.lexsort((rt, rd))
        rn, rd, rt = rn[order], rd[order], rt[order]
        same = rd[1:] == rd[:-1]
        a, b = np.nonzero(same)[0], np.nonzero(same)[0] + 1
        first = np.concatenate([[True], ~same])
        last = np.concatenate([~same, [True]])
        fi, li = np.nonzero(first)[0], np.nonzero(last)[0]
        multi = li > fi
        fi, li = fi[multi], li[multi]
        A_ = np.concatenate([a, li])
        B_ = np.concatenate([b, fi])
        wrap = np.concatenate([np.zeros(len(a), bool), np.ones(len(li), bool)])
        dsk = rd[A_]
        ta, tb = rt[A_], rt[B_]
        free = prob.arcs_free(dsk, ta, tb, wrap)
        sweep = np.where(wrap, tb + _TWO_PI - ta, tb - ta)
        A_, B_, dsk, sweep = A_[free], B_[free], dsk[free], sweep[free]
        eu.append(rn[A_])
        ev.append(rn[B_])
        ew.append(R[dsk] * sweep)
        earc.append(dsk)
        esweep.append(sweep)

    eu = np.concatenate(eu)
    ev = np.concatenate(ev)
    ew = np.concatenate(ew)
    earc = np.concatenate(earc)
    esweep = np.concatenate(esweep)
    # both directions; a reversed arc sweeps backwards
    U = np.concatenate([eu, ev])
    V = np.concatenate([ev, eu])
    W = np.concatenate([ew, ew])
    EID = np.concatenate([np.arange(len(eu)), np.arange(len(eu))])
    DIR = np.concatenate([np.ones(len(eu)), -np.ones(len(eu))])
    keep = U != V
    U, V, W, EID, DIR = U[keep], V[keep], W[keep], EID[keep], DIR[keep]
    # duplicates would be summed by the sparse matrix: keep the shortest edge of each (u, v)
    order = np.lexsort((W, V, U))
    U, V, W, EID, DIR = U[order], V[order], W[order], EID[order], DIR[order]
    firsts = np.concatenate([[True], (U[1:] != U[:-1]) | (V[1:] != V[:-1])])
    U, V, W, EID, DIR = U[firsts], V[firsts], W[firsts], EID[firsts], DIR[firsts]
    used = np.zeros(n_total, dtype=bool)
    used[U] = True
    used[:2] = True
    n_nodes = int(used.sum())
    n_edges = int(len(U) // 2)
    graph = csr_matrix((np.maximum(W, 1e-300), (U, V)), shape=(n_total, n_total))
    dist, pred = dijkstra(graph, directed=True, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return OracleResult("unreachable", "the goal is not reachable from the start: the grown obstacles "
                            "and the bounds separate them", n_nodes=n_nodes, n_edges=n_edges)
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(pred[chain[-1]]))
    chain = chain[::-1]
    keys = U * n_total + V
    pieces = []
    for x, y in zip(chain[:-1], chain[1:]):
        k = int(np.searchsorted(keys, x * n_total + y))
        e_id, direction = EID[k], DIR[k]
        dsk = earc[e_id]
        if dsk < 0:
            p, q = xy[x], xy[y]
            if np.any(p != q):
                pieces.append(("line", (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))))
            continue
        t0 = node_theta[x]
        sw = float(esweep[e_id] * direction)
        cen = (float(C[dsk, 0]), float(C[dsk, 1]))
        if pieces and pieces[-1][0] == "arc" and pieces[-1][1] == cen and pieces[-1][2] == float(R[dsk]) \
                and (pieces[-1][4] - pieces[-1][3]) * sw > 0:
            # a node in the middle of a turn: merge the two arcs into one
            prev = pieces.pop()
            pieces.append(("arc", cen, float(R[dsk]), prev[3], prev[4] + sw))
        else:
            pieces.append(("arc", cen, float(R[dsk]), float(t0), float(t0) + sw))
    return finish(scenario, S, G, pieces, n_nodes, n_edges, max_angle_step, "tangent graph")
