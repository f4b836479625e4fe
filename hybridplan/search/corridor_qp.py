"""The convex subproblem of the corridor refinement: a QP over the control points.

.. math::

    \\min_{P_1..P_{n-2}} \\sum_i |P_{i+1} - P_i|^2 + w \\sum_i |P_{i+1} - 2 P_i + P_{i-1}|^2
    \\quad\\text{s.t.}\\quad n_{jk} \\cdot P_j \\ge b_{jk}, \\; lo_j \\le P_j \\le hi_j,

``P_0`` and ``P_{n-1}`` fixed (start and goal). The control polygon's energy is minimised by evenly
spaced points on the shortest polygon, and a clamped B-spline is never longer than its control
polygon, so the objective shortens the curve; ``w`` adds a little bending energy for smoothness.
(``M_s`` maps span ``s``'s control points to its Bezier points). Each span has exactly ``k``
half-planes, each binding all its Bezier points (unused planes are ``0 >= -1``), so the sparsity
depends only on ``(n, k, p)`` and its structure is built once per shape and reused.

The length objective of the refinement reweights the first sum by the current segments
(``seg_weights``) and lowers each segment's curvature along its own direction (``seg_along``):
a quadratic model of the polygon's length between the majoriser of iteratively reweighted least
squares and Newton's model.

Solvers: PIQP (a sparse proximal interior-point method, the default: the problem is banded, and
its sparse factorisation takes about 3 ms where the dense active-set solvers take 30-50 ms at 120
control points), or a CasADi conic plugin (``daqp``, ``highs``, ``qpoases``). Whatever the solver
returns is checked against every plane by the caller; interior-point solutions lie strictly
inside their constraints.
"""

from __future__ import annotations

import threading
from functools import lru_cache

import numpy as np

from .corridor import PAD

__all__ = ["solve_corridor_qp", "qp_solver"]

_LOCK = threading.Lock()

#: weight of the proximal term that makes the Hessian definite
PROX = 1e-6


def _energy_matrix(n: int, weight: float) -> np.ndarray:
    d1 = np.diff(np.eye(n), axis=0)
    m = d1.T @ d1
    if weight > 0 and n >= 3:
        d2 = np.diff(np.eye(n), n=2, axis=0)
        m = m + weight * (d2.T @ d2)
    return m


@lru_cache(maxsize=64)
def qp_solver(n: int, n_spans: int, k: int, degree: int, weight: float, solver: str):
    """The conic solver and fixed data for ``n`` control points and ``k`` planes per span (cached).

    Returns ``(conic, H, a_sparsity, a_order, rows, cols)``: the rows of span ``s``, plane ``j`` and
    Bezier point ``r`` touch the coordinates of control points ``s .. s + degree``.
    """
    import casadi as ca

    m = _energy_matrix(n, weight)
    # the energy of a free chain is singular (moving all points together); the fixed ends remove
    # that, but dual active-set solvers factor H itself, so a proximal term PROX |P - P_now|^2
    # makes it definite
    h = np.kron(2.0 * (m + PROX * np.eye(n)), np.eye(2))
    p1 = degree + 1
    # entry (s, j, r, i, d): row (s * k + j) * p1 + r, column 2 (s + i) + d
    s_, j_, r_, i_, d_ = np.meshgrid(np.arange(n_spans), np.arange(k), np.arange(p1), np.arange(p1),
                                     np.arange(2), indexing="ij")
    rows = (((s_ * k + j_) * p1 + r_)).ravel()
    cols = (2 * (s_ + i_) + d_).ravel()
    order = np.lexsort((rows, cols))                  # CSC order: by column, then row
    rs, cs = rows[order], cols[order]
    indptr = np.searchsorted(cs, np.arange(2 * n + 1))
    a_sp = ca.Sparsity(n_spans * k * p1, 2 * n, indptr.tolist(), rs.tolist())
    opts = {"error_on_fail": False}
    if solver == "daqp":
        opts["daqp"] = {"primal_tol": 1e-12}
    elif solver == "highs":
        opts["highs"] = {"output_flag": False}
    elif solver == "qpoases":
        opts.update({"printLevel": "none", "sparse": True})
    conic = ca.conic("corridor_qp", solver, {"h": ca.DM(h).sparsity(), "a": a_sp}, opts)
    return conic, ca.DM(h), a_sp, order


@lru_cache(maxsize=64)
def _structure(n: int, n_spans: int, k: int, degree: int, weight: float, fixed: tuple):
    """The fixed data of one QP shape (cached, read-only): the constraint matrix's sparsity split into
    the free points' columns (in CSC order) and the held points' columns (moved to the right-hand
    side), the free points' Hessian and the held points' block of the energy matrix (for the linear
    term), and where the entries of both sit in the energy's band (for reweighted energies).

    Index arrays handed to ``scipy.sparse`` are ``int32``: its constructor then keeps them as they
    are instead of checking their contents for a narrower type."""
    import scipy.sparse as sp

    p1 = degree + 1
    s_, j_, r_, i_, d_ = np.meshgrid(np.arange(n_spans), np.arange(k), np.arange(p1), np.arange(p1),
                                     np.arange(2), indexing="ij")
    rows = ((s_ * k + j_) * p1 + r_).ravel()
    point = (s_ + i_).ravel()
    coord = d_.ravel()
    m = _energy_matrix(n, weight)
    fixed_idx = np.array(fixed, dtype=np.intp)
    free = np.setdiff1d(np.arange(n), fixed_idx)
    slot = np.full(n, -1)
    slot[free] = np.arange(len(free))
    is_free = slot[point] >= 0
    col = 2 * slot[point] + coord                       # column among the free coordinates
    f_idx = np.flatnonzero(is_free)
    order = f_idx[np.lexsort((rows[f_idx], col[f_idx]))]
    indptr = np.searchsorted(col[order], np.arange(2 * len(free) + 1))
    h_free = sp.csc_matrix(np.kron(2.0 * (m[np.ix_(free, free)] + PROX * np.eye(len(free))), np.eye(2)))
    # the band of the free points' Hessian for any pentadiagonal energy: pairs (a, b) of free slots
    # with |free[a] - free[b]| <= 2, each for x and y, in CSC order of the interleaved coordinates;
    # entry (r, c) of the energy is entry (r, 2 + c - r) of its (n, 5) band
    fa, fb = np.nonzero(np.abs(free[:, None] - free[None, :]) <= 2)
    ha, hb = np.repeat(fa, 2), np.repeat(fb, 2)
    hr, hc = 2 * ha + np.tile([0, 1], len(fa)), 2 * hb + np.tile([0, 1], len(fa))
    h_perm = np.lexsort((hr, hc))
    h_indptr = np.searchsorted(hc[h_perm], np.arange(2 * len(free) + 1))
    h_band = (5 * free[ha] + 2 + free[hb] - free[ha])[h_perm]
    h_prox = (2.0 * PROX * (ha == hb))[h_perm]
    # the free points' rows of the held points' columns, dense (the linear term's matrix), and its
    # entries within the band
    g_block = m[np.ix_(free, fixed_idx)]
    gr, gc = np.nonzero(np.abs(free[:, None] - fixed_idx[None, :]) <= 2)
    held = np.flatnonzero(~is_free)
    hslot = np.full(n, -1)
    hslot[fixed_idx] = np.arange(len(fixed))
    held_pos = 2 * hslot[point[held]] + coord[held]     # position in the held points' coordinates
    entry_col = np.repeat(np.arange(2 * len(free)), np.diff(indptr))   # column of each entry, CSC order
    # the same band with both coordinates coupled (x-y entries too), for energies whose segment
    # terms are not isotropic: each entry's place in the isotropic band (``-1`` off the diagonal
    # blocks' diagonals) and in the (n, 3, 2, 2) band of 2 x 2 blocks (``-1`` two points apart).
    # Isotropic energies keep the narrower pattern above (with the coupled one and zero blocks the
    # same answers took 7 % longer)
    qa, qb = np.repeat(fa, 4), np.repeat(fb, 4)
    qx, qy = np.tile([0, 0, 1, 1], len(fa)), np.tile([0, 1, 0, 1], len(fa))
    qr, qc = 2 * qa + qx, 2 * qb + qy
    q_perm = np.lexsort((qr, qc))
    step = free[qb] - free[qa]
    q_iso = np.where(qx == qy, 5 * free[qa] + 2 + step, -1)[q_perm]
    q_blk = np.where(np.abs(step) <= 1, ((3 * free[qa] + 1 + step) * 2 + qx) * 2 + qy, -1)[q_perm]
    q_prox = (2.0 * PROX * (qr == qc))[q_perm]
    out = dict(order=order, indices=rows[order].astype(np.int32), indptr=indptr.astype(np.int32),
               entry_col=entry_col, n_rows=n_spans * k * p1, free=free, fixed=fixed_idx,
               h_free=h_free, g_block=g_block, g_at=gr * len(fixed) + gc, g_band=5 * free[gr] + 2 + fixed_idx[gc] - free[gr],
               held=held, held_rows=rows[held], held_pos=held_pos,
               h_band=h_band, h_prox=h_prox, h_indices=hr[h_perm].astype(np.int32),
               h_indptr=h_indptr.astype(np.int32), h_shape=h_free.shape,
               q_iso=q_iso, q_blk=q_blk, q_prox=q_prox, q_indices=qr[q_perm].astype(np.int32),
               q_indptr=np.searchsorted(qc[q_perm], np.arange(2 * len(free) + 1)).astype(np.int32))
    # read-only, except the index arrays handed to PIQP as they are (its bindings want writeable ones)
    for key in ("order", "entry_col", "free", "fixed", "g_block", "g_at", "g_band", "held", "held_rows",
                "held_pos", "h_band", "h_prox", "q_iso", "q_blk", "q_prox"):
        out[key].flags.writeable = False
    return out


def _weighted_band(n: int, weight: float, seg_w: np.ndarray) -> np.ndarray:
    """``sum w_i |P_{i+1} - P_i|^2 + weight sum |second differences|^2`` as its ``(n, 5)`` band:
    entry ``(r, c)`` of the (pentadiagonal) matrix is ``band[r, 2 + c - r]``; the places outside the
    matrix are left zero. Each entry is rounded as in the dense sum ``D1^T diag(w) D1 + weight D2^T D2``."""
    w = np.asarray(seg_w, dtype=float)
    band = np.zeros((n, 5))
    # D1^T diag(w) D1: w_i + w_{i-1} on the diagonal, -w_i beside it
    band[:-1, 2] = w
    band[1:, 2] += w
    band[:-1, 3] = 0.0 - w
    band[1:, 1] = 0.0 - w
    if weight > 0 and n >= 3:
        band += weight * _second_difference_band(n)
    return band


@lru_cache(maxsize=64)
def _second_difference_band(n: int) -> np.ndarray:
    """``D2^T D2`` of ``n`` points as its ``(n, 5)`` band (cached, read-only; zero outside the matrix)."""
    d2 = np.diff(np.eye(n), n=2, axis=0)
    dense = d2.T @ d2
    out = np.zeros((n, 5))
    for off in range(-2, 3):
        diag = np.diagonal(dense, off)
        if off >= 0:
            out[: n - off, 2 + off] = diag
        else:
            out[-off:, 2 + off] = diag
    out.flags.writeable = False
    return out


def _differences_transposed(v: np.ndarray) -> np.ndarray:
    """``D1^T v`` for per-segment vectors ``v`` (n - 1, 2): the first differences' transpose."""
    out = np.zeros((len(v) + 1, 2))
    out[:-1] -= v
    out[1:] += v
    return out


def _along_terms(ctrl: np.ndarray, seg_w: np.ndarray, seg_along: np.ndarray, fixed_idx: np.ndarray):
    """The terms ``- sum_i w_i a_i (u_i . d_i)^2 + 2 sum_i w_i a_i d0_i . d_i`` of the length model
    (``d_i = P_{i+1} - P_i``, ``d0_i`` its current value, ``u_i`` its direction): the Hessian's
    ``(n, 3, 2, 2)`` band of 2 x 2 blocks (block ``(r, r + j - 1)`` at ``[r, j]``) and the linear
    term (n, 2), the held points' share included."""
    d0 = np.diff(ctrl, axis=0)
    length = np.linalg.norm(d0, axis=1)
    u = d0 / np.where(length > 0.0, length, 1.0)[:, None]
    wa = seg_w * np.where(length > 0.0, seg_along, 0.0)
    g = wa[:, None, None] * (u[:, :, None] * u[:, None, :])
    blk = np.zeros((len(ctrl), 3, 2, 2))
    blk[:-1, 1] -= g
    blk[1:, 1] -= g
    blk[:-1, 2] += g
    blk[1:, 0] += g
    held = np.zeros_like(ctrl)
    held[fixed_idx] = ctrl[fixed_idx]
    dh = np.diff(held, axis=0)
    # the gradient of the linear term, and the held points' share of the quadratic one
    lin = _differences_transposed(2.0 * wa[:, None] * d0
                                  - 2.0 * wa[:, None] * u * np.sum(u * dh, axis=1)[:, None])
    return blk, lin


def _solve_piqp(ctrl, bezier, normals, lba, lo, hi, weight, fixed, seg_w=None, seg_along=None):
    import piqp
    import scipy.sparse as sp

    n = len(ctrl)
    n_spans, k = normals.shape[:2]
    p1 = bezier.shape[1]
    st = _structure(n, n_spans, k, p1 - 1, float(weight), fixed)
    free, fixed_idx = st["free"], st["fixed"]
    h_free, g_block = st["h_free"], st["g_block"]
    lin = None
    if seg_w is not None:
        # the reweighted energy's Hessian and held block, gathered from its band into the cached patterns
        band = _weighted_band(n, weight, seg_w).ravel()
        if seg_along is not None and np.any(seg_along > 0.0):
            blk, lin = _along_terms(ctrl, seg_w, seg_along, fixed_idx)
            blk = np.append(blk.ravel(), 0.0)        # index -1: no block entry
            iso = np.append(band, 0.0)
            h_free = sp.csc_matrix((2.0 * (iso[st["q_iso"]] + blk[st["q_blk"]]) + st["q_prox"], st["q_indices"],
                                    st["q_indptr"]), shape=st["h_shape"])
        else:
            h_free = sp.csc_matrix((2.0 * band[st["h_band"]] + st["h_prox"], st["h_indices"], st["h_indptr"]),
                                   shape=st["h_shape"])
        g_block = np.zeros(st["g_block"].shape)
        g_block.flat[st["g_at"]] = band[st["g_band"]]
    vals = np.einsum("sjd,sri->sjrid", normals, bezier).ravel()
    ctrl_fixed = ctrl[fixed_idx]
    held = ctrl_fixed.reshape(-1)
    rhs = lba - np.bincount(st["held_rows"], weights=vals[st["held"]] * held[st["held_pos"]], minlength=len(lba))
    # the padding rows (x >= -PAD) are never active but cost the interior-point method about half
    # its iterations: the QP gets the real rows only (the same problem, the same solution)
    real = lba > -PAD
    n_cols = 2 * len(free)
    if real.all():
        a_free = sp.csc_matrix((vals[st["order"]], st["indices"], st["indptr"]), shape=(st["n_rows"], n_cols))
    else:
        kept = real[st["indices"]]
        new_row = np.cumsum(real, dtype=np.int32) - np.int32(1)
        indptr = np.zeros(n_cols + 1, dtype=np.int32)
        np.cumsum(np.bincount(st["entry_col"][kept], minlength=n_cols), out=indptr[1:])
        a_free = sp.csc_matrix((vals[st["order"][kept]], new_row[st["indices"][kept]], indptr),
                               shape=(int(new_row[-1]) + 1, n_cols))
        rhs = rhs[real]
    g = 2.0 * (g_block @ ctrl_fixed) - 2.0 * PROX * ctrl[free]
    if lin is not None:
        g = g + lin[free]
    g = g.reshape(-1)
    solver = piqp.SparseSolver()
    solver.settings.verbose = False
    # the variables run along the curve, so the KKT system is banded: PIQP's multistage
    # factorisation exploits that (a quarter faster at 240 control points, the same solution)
    solver.settings.kkt_solver = piqp.KKTSolver.sparse_multistage
    solver.settings.eps_abs = 1e-10
    solver.settings.eps_rel = 1e-10
    solver.setup(h_free, g, None, None, a_free, rhs, np.full(len(rhs), np.inf),
                 lo[free].reshape(-1), hi[free].reshape(-1))
    status = solver.solve()
    name = str(status).split(".")[-1]
    if name != "PIQP_SOLVED":
        return ctrl.copy(), False, name
    out = ctrl.copy()
    out[free] = np.asarray(solver.result.x).reshape(-1, 2)
    return out, True, name


def solve_corridor_qp(ctrl: np.ndarray, bezier: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
                      lo: np.ndarray, hi: np.ndarray, *, tighten: float = 0.0, weight: float = 0.0,
                      solver: str = "piqp", hold: tuple = (), seg_weights: np.ndarray | None = None,
                      seg_along: np.ndarray | None = None
                      ) -> tuple[np.ndarray, bool, str]:
    """One QP solve.

    Parameters
    ----------
    ctrl : ndarray (n, 2)
        Current control points; the first and last are held fixed.
    bezier : ndarray (n_spans, p + 1, p + 1)
        Span ``s``'s Bezier points are ``bezier[s] @ ctrl[s : s + p + 1]``.
    normals : ndarray (n_spans, k, 2), offsets : ndarray (n_spans, k)
        Every Bezier point ``b`` of span ``s`` must satisfy ``normals[s, j] . b >= offsets[s, j]``.
    tighten : float
        Added to every offset except those of the curve's two end points (the first Bezier point of
        the first span and the last of the last span are the fixed start and goal, which may sit
        exactly on a plane) and of padding rows.
    lo, hi : ndarray (n, 2)
        Box of each point (bounds and trust region); the ends are fixed regardless.
    hold : tuple of int
        Further control points held where they are (e.g. the second and last but one, which fix
        the end tangents to the headings).
    seg_weights : ndarray (n - 1,), optional
        Weights ``w_i`` of the control polygon's segments in the energy (PIQP only): with
        ``w_i = 1 / |P_{i+1} - P_i|`` of the current points the energy majorises the polygon's
        length, so repeated solves shorten the length itself (iteratively reweighted least
        squares) instead of also evening out the spacing.
    seg_along : ndarray (n - 1,) in [0, 1], optional
        With ``seg_weights``: lowers segment ``i``'s curvature along its own direction ``u_i`` by
        the fraction ``a_i``, the term ``w_i |d_i|^2`` becoming
        ``w_i (|d_i|^2 - a_i (u_i . d_i)^2 + 2 a_i d0_i . d_i)`` (``d0_i`` the current segment: the
        same gradient there). ``a_i = 0`` is the majoriser above; ``a_i = 1`` with
        ``w_i = 1 / |d0_i|`` is twice Newton's model of the length, whose curvature along a segment
        is zero (stretching a straight segment changes its length linearly). Between the two, a step moves
        points along the curve, where the majoriser's curvature holds them back, in a few solves
        instead of dozens.

    Returns
    -------
    ctrl : ndarray (n, 2)
        The new control points (the old ones when the solve failed).
    ok : bool
    status : str
    """
    n = len(ctrl)
    n_spans, k = normals.shape[:2]
    p1 = bezier.shape[1]
    lba = _row_bounds(offsets, p1, tighten).reshape(-1)
    fixed = tuple(sorted({0, n - 1, *(int(i) % n for i in hold)}))
    if solver == "piqp":
        return _solve_piqp(ctrl, bezier, normals, lba, lo, hi, weight, fixed, seg_weights, seg_along)
    import casadi as ca

    with _LOCK:
        conic, h_dm, a_sp, order = qp_solver(n, n_spans, k, p1 - 1, float(weight), solver)
    # value of entry (s, j, r, i, d) = normals[s, j, d] * bezier[s, r, i]
    vals = np.einsum("sjd,sri->sjrid", normals, bezier).ravel()[order]
    lo, hi = lo.copy(), hi.copy()
    lo[list(fixed)] = hi[list(fixed)] = ctrl[list(fixed)]
    sol = conic(h=h_dm, g=-2.0 * PROX * ctrl.reshape(-1), a=ca.DM(a_sp, vals),
                lba=lba, uba=np.inf,
                lbx=lo.reshape(-1), ubx=hi.reshape(-1), x0=ctrl.reshape(-1))
    stats = conic.stats()
    ok = bool(stats.get("success", False))
    status = str(stats.get("return_status", "success" if ok else "failed"))
    if not ok:
        return ctrl.copy(), False, status
    out = np.asarray(sol["x"]).reshape(-1, 2).copy()
    out[list(fixed)] = ctrl[list(fixed)]
    return out, True, status


def _row_bounds(offsets: np.ndarray, p1: int, tighten: float) -> np.ndarray:
    lba = np.repeat(offsets[..., None], p1, axis=-1)
    if tighten:
        add = np.where(offsets > -PAD, tighten, 0.0)[..., None] * np.ones(p1)
        add[0, :, 0] = 0.0
        add[-1, :, -1] = 0.0
        lba = lba + add
    return lba


def energy(ctrl: np.ndarray, weight: float = 0.0) -> float:
    """The QP's objective at ``ctrl``."""
    d1 = np.diff(ctrl, axis=0)
    e = float(np.sum(d1 * d1))
    if weight > 0 and len(ctrl) >= 3:
        d2 = np.diff(ctrl, n=2, axis=0)
        e += weight * float(np.sum(d2 * d2))
    return e
