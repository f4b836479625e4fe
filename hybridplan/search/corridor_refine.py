"""Corridor refinement: a route made short and smooth by convex iterations that never leave free space.

:func:`corridor_refine` turns a free route (a polyline whose segments keep the clearance) into a
cubic B-spline:

1. the route becomes control points tracing it exactly (:func:`~hybridplan.search.corridor.route_control_points`):
   the start is feasible by construction;
2. each iteration separates every span's control points from each nearby grown obstacle by a
   half-plane (:mod:`hybridplan.geometry.separation`), keeps the tightest ``rows_per_point``
   planes of each control point with a trust region that makes the dropped ones unreachable
   (:func:`~hybridplan.search.corridor.point_constraints`), and solves the QP of
   :mod:`hybridplan.search.corridor_qp` (control-polygon energy, linear constraints);
3. it stops when the energy no longer drops.

The default objective is the curve's length. Each QP minimises a quadratic model of the control
polygon's length at the current points: mostly Newton's model, which lets the points slide along
the curve (``newton_share``), with the reweighted majoriser's curvature kept for a tenth. Newton's
model can overshoot, so a step that brings no new best is followed by one with the majoriser alone
(the cautious step of iteratively reweighted least squares). Where routes wrap obstacles this
takes a few QPs where the majoriser alone took dozens (rect-passages: 9.3 -> 5.2 per plan on
average, the office grid map 24 -> 12), and it ends shorter.

Every iterate satisfies every plane, so by the convex-hull property every iterate's curve keeps
the clearance and the bounds as a continuous curve (contact allowed); this is the *convex feasible
set* scheme of Liu et al., with the safe corridors of Liu et al. 2017 rebuilt around the current
curve at each step. All work is done in normalised coordinates ``(p - centre) / D``, ``D`` the
world's diagonal, and every plane and bound is tightened by ``margin * D`` so that the solver's
rounding never crosses one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..curves import BSplineCurve, bezier_length, bezier_matrices, clamped_uniform_knots
from ..geometry.separation import convex_obstacles, separating_planes
from ..options import Int, OneOf, Real, fail, option, options_dataclass
from ..scenario import Scenario
from .corridor import route_control_points, span_constraints, span_sets
from .corridor_qp import energy, solve_corridor_qp

__all__ = ["CorridorOptions", "CorridorOutcome", "corridor_refine"]

_QP_SOLVERS = ("piqp", "daqp", "highs", "qpoases")

#: rounding slack (normalised units) of the check that a QP solution keeps every plane; the
#: certificate's own slack is 1e-12 of the world's scale
ROUNDING = 1e-14

#: iterations without a new best curve length after which the length objective stops
PATIENCE = 2


@options_dataclass
class CorridorOptions:
    """Options of the corridor refinement.

    Attributes
    ----------
    control_spacing : float, default 0.02
        Largest spacing of the initial control points along the route, as a fraction of the
        world's diagonal (at least 24 spans in all; the route's corners add points of their own).
    rows_per_point : int, default 12
        Half-planes kept per control point and iteration.
    reach : float, default 0.01
        Obstacles within this fraction of the world's diagonal of a span get a plane; the trust
        region never lets a point move farther.
    max_iterations : int, default 60
        Most QP solves.
    tol : float, default 1e-5
        Stop when an iteration lowers the energy by less than this fraction.
    smoothing : float, default 0.01
        Weight of the control polygon's bending energy beside its length energy.
    margin : float, default 1e-8
        Every plane and bound is tightened by this fraction of the world's diagonal.
    qp_solver : {"piqp", "daqp", "highs", "qpoases"}, default "piqp"
        QP solver: PIQP, or a CasADi conic plugin.
    objective : {"length", "energy"}, default "length"
        What the iterations lower: ``"length"``, the curve's length (segment-reweighted QPs,
        stopping on the curve's own length; needs ``qp_solver="piqp"``), or ``"energy"``, the
        control polygon's length and bending energies.
    newton_share : float in [0, 1], default 0.9
        With ``objective="length"``: how far each QP's model of the length goes from the
        reweighted majoriser (0: iteratively reweighted least squares, which holds the points back
        from sliding along the curve and converges in dozens of iterations where the route wraps
        obstacles) towards Newton's model (1: no curvature along a segment). Segments shorter than
        a quarter of the mean keep the majoriser, and so does the QP after an iteration without a
        new best. Every iterate stays feasible whatever the value: only the objective changes.
    """

    control_spacing: float = option(0.02, Real(0.0, open_low=True))
    rows_per_point: int = option(12, Int(1))
    reach: float = option(0.01, Real(0.0, open_low=True))
    max_iterations: int = option(60, Int(0))
    tol: float = option(1e-5, Real(0.0))
    smoothing: float = option(0.01, Real(0.0))
    margin: float = option(1e-8, Real(0.0))
    qp_solver: str = option("piqp", OneOf(_QP_SOLVERS))
    objective: str = option("length", OneOf(("length", "energy")))
    newton_share: float = option(0.9, Real(0.0, 1.0))

    def _check(self):
        if self.objective == "length" and self.qp_solver != "piqp":
            fail("objective", "'energy' with a CasADi QP solver (reweighting needs PIQP)", self.objective)


@dataclass
class CorridorOutcome:
    """What :func:`corridor_refine` did.

    Attributes
    ----------
    curve : BSplineCurve or None
        The final curve (world coordinates, exact start and goal); ``None`` when the route was empty.
    iterations : int
        QP solves.
    status : str
        ``"converged"``, ``"max_iterations"``, ``"time_limit"``, ``"qp_failed"`` or ``"qp_inexact"``
        (its solution crossed a plane); then ``curve`` is the last accepted iterate, possibly the
        route itself.
    message : str
    seconds : float
    history : list of float
        Control-polygon length (world units) after each iteration, the route's first.
    n_control_points : int
    """

    curve: BSplineCurve | None
    iterations: int
    status: str
    message: str
    seconds: float
    history: list[float] = field(default_factory=list)
    n_control_points: int = 0


def _segment_lengths(p: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(p, axis=0), axis=1)


def _polygon_length(p: np.ndarray) -> float:
    return float(np.sum(_segment_lengths(p)))


def corridor_refine(scenario: Scenario, route: np.ndarray, options: CorridorOptions | None = None, *,
                    deadline: float | None = None, degree: int = 3, hold_ends: tuple[bool, bool] = (False, False)
                    ) -> CorridorOutcome:
    """Refine a free route into a B-spline whose every iterate keeps the clearance.

    Parameters
    ----------
    scenario : Scenario
        Circles, polygons and occupancy grids (their boundary cells merged into rectangles,
        :mod:`hybridplan.geometry.separation`) are separated exactly.
    route : ndarray (m, 2)
        A polyline from start to goal whose segments keep the clearance (contact allowed). A route
        that clips an obstacle still gives a result, but then the first iterate is not feasible
        and the certificate decides.
    options : CorridorOptions, optional
    deadline : float, optional
        ``time.perf_counter()`` value after which no further iteration starts.
    degree : int, default 3
    hold_ends : (bool, bool)
        Hold the second (and the last but one) control point at the route's second (last but one)
        vertex: a route whose first leg runs along the start heading (last leg along the goal
        heading) then fixes the curve's end tangent to that heading exactly.
    """
    t0 = time.perf_counter()
    options = options or CorridorOptions()
    world = scenario.world
    x0, y0, x1, y1 = world.bounds
    centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    scale = world.size
    route = np.asarray(route, dtype=float)
    if route.ndim != 2 or len(route) < 2:
        return CorridorOutcome(None, 0, "qp_failed", "no route to refine", time.perf_counter() - t0)
    length = _polygon_length(route)
    spacing = min(options.control_spacing * scale, max(length, 1e-300 * scale) / 24.0)
    P = (route_control_points(route, max(spacing, 1e-12 * scale), degree, hold_ends) - centre) / scale
    hold = tuple(i for i, on in ((1, hold_ends[0]), (len(P) - 2, hold_ends[1])) if on)
    obs = convex_obstacles(world, centre, scale)
    bez = bezier_matrices(clamped_uniform_knots(len(P), degree), degree)
    c = scenario.clearance / scale
    reach = options.reach
    delta = options.margin
    blo = (np.array([x0, y0]) - centre) / scale + delta
    bhi = (np.array([x1, y1]) - centre) / scale - delta
    seg = _segment_lengths(P)       # of the current iterate: the reweighting and the history use them
    history = [float(np.sum(seg)) * scale]
    reweight = options.objective == "length"

    def objective(Q, Q_sets):
        # the length objective stops on the curve's own length: its control polygon's length can
        # rise while the curve still shortens
        return bezier_length(Q_sets) if reweight else energy(Q, options.smoothing)

    # the best iterate is a QP's answer, never the route itself: the route may touch obstacles
    # exactly (an oracle route at clearance 0), every QP answer keeps the margin from its planes
    best_P, best_e, stall = None, np.inf, 0
    share = options.newton_share
    status, message, it = "max_iterations", "", 0
    # the spans' Bezier points of the current iterate, computed once per iterate: they feed the
    # planes, the constraint selection, the check of the QP's answer and the objective
    P_sets = span_sets(P, bez)
    for it in range(1, options.max_iterations + 1):
        if deadline is not None and time.perf_counter() >= deadline:
            status, message, it = "time_limit", "the time limit ran out", it - 1
            break
        si, nn, bb = separating_planes(P_sets, obs, c, reach)
        rows_n, rows_b, rho = span_constraints(P, bez, si, nn, bb, options.rows_per_point, reach, sets=P_sets)
        step = rho / np.sqrt(2.0)
        lo = np.maximum(blo, P - step[:, None])
        hi = np.minimum(bhi, P + step[:, None])
        lo = np.minimum(lo, hi)
        seg_w = seg_a = None
        if reweight:
            floor = 0.25 * max(float(seg.mean()), 1e-300)
            seg_w = floor * 4.0 / np.maximum(seg, floor)  # ~1 for typical segments
            seg_a = np.where(seg >= floor, share, 0.0)
        Pn, ok, qp_status = solve_corridor_qp(P, bez, rows_n, rows_b, lo, hi, tighten=delta,
                                              weight=options.smoothing, solver=options.qp_solver, hold=hold,
                                              seg_weights=seg_w, seg_along=seg_a)
        if not ok:
            # the tightening can close a passage exactly 2 * clearance wide: try without it once
            Pn, ok, qp_status = solve_corridor_qp(P, bez, rows_n, rows_b, np.minimum(lo, P), np.maximum(hi, P),
                                                  weight=options.smoothing, solver=options.qp_solver, hold=hold,
                                                  seg_weights=seg_w, seg_along=seg_a)
        if not ok:
            status, message, it = "qp_failed", f"the QP failed ({qp_status})", it - 1
            break
        # the solver's answer is trusted only where it keeps every plane (its tolerances are not ours)
        Pn_sets = span_sets(Pn, bez)
        if len(si) and float((np.einsum("qd,qrd->qr", nn, Pn_sets[si]) - bb[:, None]).min()) < -ROUNDING:
            status, message, it = "qp_inexact", "the QP's solution crossed a plane; the last feasible iterate kept", it - 1
            break
        e_new = objective(Pn, Pn_sets)
        P, P_sets = Pn, Pn_sets
        seg = _segment_lengths(P)
        history.append(float(np.sum(seg)) * scale)
        # reweighting is not monotone from one step to the next: stop after `patience` steps
        # without a new best (the energy objective is monotone: patience 1), keep the best iterate
        if best_P is None or e_new < best_e * (1.0 - options.tol):
            best_P, best_e, stall = P, e_new, 0
            share = options.newton_share
        else:
            stall += 1
            share = 0.0
            if e_new < best_e:
                best_P, best_e = P, e_new
        if stall >= (PATIENCE if reweight else 1):
            status = "converged"
            break
    if best_P is not None:
        P = best_P
    ctrl = P * scale + centre
    ctrl[0], ctrl[-1] = scenario.start, scenario.goal
    # held points exactly where the route puts them (the normalisation round trip rounds)
    if hold_ends[0]:
        ctrl[1] = route[1]
    if hold_ends[1]:
        ctrl[-2] = route[-2]
    curve = BSplineCurve.clamped(ctrl, degree)
    if not message:
        message = f"{status} after {it} QP iteration(s)"
    return CorridorOutcome(curve, it, status, message, time.perf_counter() - t0, history, len(ctrl))
