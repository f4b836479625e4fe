"""The CasADi NLP of one problem *shape*, and its parameter vector (the only module importing casadi).

:func:`_build` poses the refinement NLP (see :mod:`hybridplan.search.refine`) with everything that
varies between plans of one shape -- start, goal, obstacle sets, margins, weights -- as parameters;
:func:`_param_vector` lays out those parameters in the order :func:`_build` declares them, so the two
change together. :func:`_build_grid_field` turns an occupancy grid's distance field into a CasADi
B-spline. casadi is imported inside the functions, so importing this module stays cheap; the caches
that keep built solvers and fields are in :mod:`.cache`.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...curves import basis_matrix, clamped_uniform_knots
from .geometry import _Geometry


@dataclass(frozen=True)
class _Shape:
    n_ctrl: int
    degree: int
    n_samples: int
    k_circle: int      # 0 without circles
    k_piece: int       # 0 without polygons
    n_edges: int       # edges per polygon piece (0 without polygons)
    curvature: bool
    start_heading: bool
    goal_heading: bool
    grids: tuple = ()  # one _GridField key per occupancy grid: (grid identity, crop)


class _Deadline:
    """Holds the wall-clock deadline the IPOPT iteration callback checks (set before each solve)."""

    def __init__(self):
        self.at = math.inf


@dataclass(eq=False)
class _Solver:
    shape: _Shape
    solver: Any
    n_x: int
    n_p: int
    lbg: np.ndarray
    ubg: np.ndarray
    deadline: _Deadline
    callback: Any
    build_time: float
    B0: np.ndarray
    lock: Any = field(default_factory=threading.Lock)


#: IPOPT settings of every refinement NLP (besides print_level, tol and max_iter)
_IPOPT_OPTIONS: dict[str, Any] = {
    "acceptable_tol": 1e-6,
    "constr_viol_tol": 1e-9,
    "mu_strategy": "monotone",
    "mu_init": 1e-4,
    "linear_solver": "mumps",
}


@dataclass(eq=False)
class _GridField:
    """A grid's smooth signed distance over a crop, as a CasADi function callable on SX.

    ``fn`` maps a world point ``(2,)`` to the interpolating bicubic spline of
    :meth:`OccupancyGrid.field` -- the spline :meth:`OccupancyGrid.smooth_distance` evaluates, so
    its error bound :data:`~hybridplan.grid.SMOOTH_CUBIC_ERROR` applies. ``lo``/``hi`` are the
    corners of the crop (world units): the NLP keeps every control point inside, hence (convex
    hull) the whole curve.
    """

    key: tuple
    fn: Any
    lo: np.ndarray
    hi: np.ndarray
    xs_range: tuple[float, float]
    ys_range: tuple[float, float]
    resolution: float
    build_time: float


def _build_grid_field(grid, crop: tuple[float, float, float, float], key: tuple, name: str) -> _GridField:
    """Build the :class:`_GridField` of ``grid`` over ``crop`` (never called for a cached one).

    ``key`` is the field's cache key and ``name`` the name of its CasADi function (see
    :func:`~hybridplan.search.refine.cache._grid_field`, which caches it).
    """
    import casadi as ca
    from scipy.interpolate import RectBivariateSpline

    t0 = time.perf_counter()
    xs, ys, values = grid.field(crop)
    # CasADi's own interpolant("bspline") fits the same not-a-knot interpolating spline, but its
    # linear solve scales badly (0.5 s at 200 x 200 samples, minutes at 1000 x 1000); FITPACK's
    # tensor-product fit takes 0.1 s at 1000 x 1000, and Function.bspline takes its coefficients.
    spl = RectBivariateSpline(xs, ys, values, kx=3, ky=3, s=0)
    tx, ty = spl.get_knots()
    coeffs = np.asarray(spl.get_coeffs()).reshape(len(tx) - 4, len(ty) - 4)
    bs = ca.Function.bspline("sdf_bspline", [list(map(float, tx)), list(map(float, ty))],
                             coeffs.ravel(order="F").tolist(), [3, 3], 1)
    X = ca.MX.sym("p", 2)
    # an MX BSpline node cannot be expanded into the SX graph of the NLP; "never_inline" makes
    # it a call node there (its derivatives are B-splines too, built once per field)
    fn = ca.Function(name, [X], [bs(X)], {"never_inline": True})
    return _GridField(key, fn, np.array(crop[:2], dtype=float), np.array(crop[2:], dtype=float),
                      (float(xs[0]), float(xs[-1])), (float(ys[0]), float(ys[-1])), float(grid.resolution),
                      time.perf_counter() - t0)


def _make_callback(deadline: _Deadline, n_x: int, n_g: int, n_p: int):
    import casadi as ca

    class _StopAtDeadline(ca.Callback):
        # IPOPT calls this every iteration; a non-zero return stops it ("User_Requested_Stop").
        # The deadline is mutable, so one cached solver honours every plan's time limit.
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("refine_deadline", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(n_x)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(n_g)
            if name == "lam_p":
                return ca.Sparsity.dense(n_p)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            return [1 if time.perf_counter() > deadline.at else 0]

    return _StopAtDeadline()


def _sparse_dm(a: np.ndarray):
    import casadi as ca
    from scipy.sparse import csc_matrix

    a = np.where(np.abs(a) < 1e-14, 0.0, a)
    return ca.DM(csc_matrix(a))


def _build(shape: _Shape, tol: float, max_iter: int, print_level: int, grid_fields=None) -> _Solver:
    """Build the NLP of one shape (never called for a cached shape).

    ``grid_fields`` maps each key of ``shape.grids`` to its :class:`_GridField`.
    """
    import casadi as ca

    t0 = time.perf_counter()
    n, p, m = shape.n_ctrl, shape.degree, shape.n_samples
    knots = clamped_uniform_knots(n, p)
    u = np.linspace(0.0, 1.0, m)
    B0 = basis_matrix(knots, p, u, 0)
    B1 = basis_matrix(knots, p, u, 1)
    B2 = basis_matrix(knots, p, u, 2)

    x = ca.SX.sym("x", 2 * (n - 2))               # interior control points, (x, y) interleaved
    ps, pg = ca.SX.sym("start", 2), ca.SX.sym("goal", 2)
    w_bend = ca.SX.sym("w_bend")
    params = [ps, pg, w_bend]
    C = ca.vertcat(ps.T, ca.reshape(x, 2, n - 2).T, pg.T)  # (n, 2)
    S = ca.mtimes(_sparse_dm(B0), C)                       # samples (m, 2)
    dS = S[1:, :] - S[:-1, :]
    energy = (m - 1) * ca.sumsqr(dS)
    D2 = ca.mtimes(_sparse_dm(B2), C)
    f = energy + w_bend * ca.sumsqr(D2) / m

    # speed bound: no sample segment longer than seg_max (normalised, times m - 1). The energy
    # optimum has about constant speed, so this binds only where the curve would "tunnel": leave
    # an obstacle between two far-apart samples that are both outside it.
    seg_max = ca.SX.sym("seg_max")
    params.append(seg_max)
    seg2 = (m - 1) ** 2 * (dS[:, 0] ** 2 + dS[:, 1] ** 2)
    g, lbg, ubg = [(seg_max**2 - seg2) / ca.fmax(seg_max**2, 1e-12)], [np.zeros(m - 1)], [np.full(m - 1, np.inf)]
    inner = slice(1, m - 1)  # the end samples are the fixed start and goal
    mi = m - 2
    Sx, Sy = S[inner, 0], S[inner, 1]
    if shape.k_circle:
        k = shape.k_circle
        cx, cy = ca.SX.sym("cx", mi, k), ca.SX.sym("cy", mi, k)
        rr, ww = ca.SX.sym("R", mi, k), ca.SX.sym("w", mi, k)   # R = r + clearance + margin, w = 1/(2R)
        params += [ca.vec(cx), ca.vec(cy), ca.vec(rr), ca.vec(ww)]
        X = ca.repmat(Sx, 1, k)
        Y = ca.repmat(Sy, 1, k)
        gc = ((X - cx) ** 2 + (Y - cy) ** 2 - rr**2) * ww
        g.append(ca.vec(gc))
        lbg.append(np.zeros(mi * k))
        ubg.append(np.full(mi * k, np.inf))
    if shape.k_piece:
        kp, e = shape.k_piece, shape.n_edges
        alpha, rhs = ca.SX.sym("alpha"), ca.SX.sym("rhs")   # sharpness, clearance + margin
        params += [alpha, rhs]
        rows = []
        for s in range(kp):
            nx, ny, bb = ca.SX.sym(f"nx{s}", mi, e), ca.SX.sym(f"ny{s}", mi, e), ca.SX.sym(f"b{s}", mi, e)
            params += [ca.vec(nx), ca.vec(ny), ca.vec(bb)]
            z = ca.repmat(Sx, 1, e) * nx + ca.repmat(Sy, 1, e) * ny - bb     # (mi, e)
            zmax = z[:, 0]
            for j in range(1, e):
                zmax = ca.fmax(zmax, z[:, j])
            # stable log-sum-exp: the same smooth function, without overflow
            lse = zmax + ca.log(ca.sum2(ca.exp(alpha * (z - ca.repmat(zmax, 1, e))))) / alpha
            rows.append(lse - math.log(e) / alpha - rhs)
        g.append(ca.vec(ca.horzcat(*rows)))
        lbg.append(np.zeros(mi * kp))
        ubg.append(np.full(mi * kp, np.inf))
    if shape.curvature:
        kap = ca.SX.sym("kappa")  # normalised bound, safety factor applied
        params.append(kap)
        D1 = ca.mtimes(_sparse_dm(B1), C)
        num = D1[:, 0] * D2[:, 1] - D1[:, 1] * D2[:, 0]
        sp2 = D1[:, 0] ** 2 + D1[:, 1] ** 2
        s3 = sp2 * ca.sqrt(sp2)
        g += [kap * s3 - num, kap * s3 + num]
        lbg += [np.zeros(m), np.zeros(m)]
        ubg += [np.full(m, np.inf), np.full(m, np.inf)]
    for flag, name, first in ((shape.start_heading, "hs", True), (shape.goal_heading, "hg", False)):
        if flag:
            h = ca.SX.sym(name, 2)
            params.append(h)
            d = (C[1, :] - C[0, :]).T if first else (C[n - 1, :] - C[n - 2, :]).T
            g += [d[0] * h[1] - d[1] * h[0], d[0] * h[0] + d[1] * h[1]]
            lbg += [np.zeros(1), np.full(1, 1e-6)]
            ubg += [np.zeros(1), np.full(1, np.inf)]
    if shape.grids:
        # occupancy grids: (sdf(D p + c) - rhs) / D >= 0 at the inner samples. The field is in
        # world metres, the NLP in normalised units, so the samples are mapped back to the world
        # (centre c and diagonal D are parameters: one NLP serves every world on the map) and the
        # residual is divided by D (normalised units again, like the circle rows).
        gcen, gscale = ca.SX.sym("gcentre", 2), ca.SX.sym("gscale")
        params += [gcen, gscale]
        Xw = gscale * Sx + gcen[0]
        Yw = gscale * Sy + gcen[1]
        for k, key in enumerate(shape.grids):
            gf = grid_fields[key]
            rhs_g = ca.SX.sym(f"grhs{k}")  # clearance + margin + field error, metres
            params.append(rhs_g)
            # clamped to the sampled field: the projection onto a box holding the cells is no
            # farther from them, so the clamped value is a lower bound there (and no extrapolation)
            xq = ca.fmin(ca.fmax(Xw, gf.xs_range[0]), gf.xs_range[1])
            yq = ca.fmin(ca.fmax(Yw, gf.ys_range[0]), gf.ys_range[1])
            val = gf.fn.map(mi)(ca.horzcat(xq, yq).T)
            g.append((val.T - rhs_g) / gscale)
            lbg.append(np.zeros(mi))
            ubg.append(np.full(mi, np.inf))
    gg = ca.vertcat(*g) if g else ca.SX(0, 1)
    pp = ca.vertcat(*params)
    n_g, n_p = int(gg.shape[0]), int(pp.shape[0])
    deadline = _Deadline()
    cb = _make_callback(deadline, len(x.nz), n_g, n_p)
    opts = {
        "ipopt": {
            "print_level": int(print_level),
            "sb": "yes",
            "tol": float(tol),
            "max_iter": int(max_iter),
            **_IPOPT_OPTIONS,
        },
        "print_time": False,
        "error_on_fail": False,
        "iteration_callback": cb,
    }
    solver = ca.nlpsol(f"refine_{n}_{m}", "ipopt", {"x": x, "f": f, "g": gg, "p": pp}, opts)
    lb = np.concatenate(lbg) if lbg else np.zeros(0)
    ub = np.concatenate(ubg) if ubg else np.zeros(0)
    return _Solver(shape, solver, len(x.nz), n_p, lb, ub, deadline, cb, time.perf_counter() - t0, B0)


# ---------------------------------------------------------------------------------------------
# the parameter vector (same order as the parameters of _build)
# ---------------------------------------------------------------------------------------------


_FAR = 10.0  # dummy circles sit 10 world diagonals away (normalised units)


def _param_vector(geo: _Geometry, shape: _Shape, start_n, goal_n, seg_max: float, csets, psets,
                  r_extra: float, rhs: float, alpha: float, w_bend: float, kappa_n: float | None,
                  hs: np.ndarray | None, hg: np.ndarray | None, radii: np.ndarray | None = None,
                  grid_rhs: Any = ()) -> np.ndarray:
    parts = [start_n, goal_n, [w_bend], [seg_max]]
    if shape.k_circle:
        cs = csets[1:-1]
        valid = cs >= 0
        c = geo.circles[np.where(valid, cs, 0)]
        cx = np.where(valid, c[..., 0], _FAR)
        cy = np.where(valid, c[..., 1], _FAR)
        full = c[..., 2] + r_extra if radii is None else radii[np.where(valid, cs, 0)]
        R = np.where(valid, full, 0.0)
        w = np.where(valid, 0.5 / np.maximum(R, 1e-9), 1.0)
        # casadi's vec() stacks columns (Fortran order)
        parts += [cx.ravel(order="F"), cy.ravel(order="F"), R.ravel(order="F"), w.ravel(order="F")]
    if shape.k_piece:
        parts += [[alpha], [rhs]]
        ps = psets[1:-1]
        for s in range(shape.k_piece):
            col = ps[:, s]
            valid = col >= 0
            hp = geo.pieces[np.where(valid, col, 0)]  # (mi, e, 3)
            # dummy piece: zero normals, b = -1 -> z = 1 for every edge: always satisfied
            nx = np.where(valid[:, None], hp[..., 0], 0.0)
            ny = np.where(valid[:, None], hp[..., 1], 0.0)
            bb = np.where(valid[:, None], hp[..., 2], -1.0)
            parts += [nx.ravel(order="F"), ny.ravel(order="F"), bb.ravel(order="F")]
    if shape.curvature:
        parts.append([kappa_n])
    if shape.start_heading:
        parts.append(hs)
    if shape.goal_heading:
        parts.append(hg)
    if shape.grids:
        parts += [geo.centre, [geo.scale], np.asarray(grid_rhs, dtype=float)]
    return np.concatenate([np.asarray(v, dtype=float).ravel() for v in parts])
