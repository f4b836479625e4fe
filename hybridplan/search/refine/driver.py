"""The refinement driver: :func:`refine` and its rounds of NLP solves.

One call fits the warm start (:mod:`.warm_start`), fetches the solver of its shape from the cache
(:mod:`.cache`), and solves in rounds: *continuation* solves that grow back the circles an
infeasible warm start enters, *trust-region* rounds after the per-sample obstacle sets change, and
certificate-driven retries with denser samples and a larger margin. The shortest certified curve of
all rounds is returned (see the package docstring for the NLP itself).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...certify import Certificate, certify_curve
from ...curves import BSplineCurve
from ...options import fail
from ...geometry.distance_field import SMOOTH_CUBIC_ERROR
from ...scenario import Scenario
from .cache import _get_solver, _grid_crop, _grid_field
from .geometry import _circle_sets, _Geometry, _geometry, _piece_sets, _sample_violation, _trust_boxes
from .nlp import _GridField, _param_vector, _Shape
from .options import RefineOptions, RefineOutcome
from .warm_start import _initial_points, _warm_start

#: IPOPT return statuses whose point is a (local) solution
_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _continuation(geo: _Geometry, warm: BSplineCurve, n_s: int, r_full: np.ndarray) -> tuple[np.ndarray, int]:
    """Start radii of the circles for the continuation solves, and their number ``n_grow``.

    Circles the warm start enters start at ``0.9`` times its distance from their centre and grow
    back to ``r_full`` (normalised) over ``n_grow = 3`` solves; with none entered, ``n_grow = 0``.
    """
    r_start = r_full.copy()
    n_grow = 0
    if len(geo.circles):
        dense_n = geo.to_norm(warm.sample(max(400, 2 * n_s)))[1:-1]
        dist = np.full(len(geo.circles), np.inf)
        _, idx = geo.tree.query(dense_n, k=min(len(geo.circles), 8))
        idx = np.asarray(idx).reshape(len(dense_n), -1)
        dc = np.hypot(dense_n[:, None, 0] - geo.circles[idx, 0], dense_n[:, None, 1] - geo.circles[idx, 1])
        np.minimum.at(dist, idx.ravel(), dc.ravel())
        inside = dist < r_full
        if np.any(inside):
            r_start[inside] = 0.9 * dist[inside]
            n_grow = 3
    return r_start, n_grow


def _auto_margin(scenario: Scenario, length: float, n_samples: int) -> float:
    h = length / max(n_samples - 1, 1)
    world = scenario.world
    radii = list(world.circles[:, 2] + scenario.clearance) if len(world.circles) else []
    if world.polygons or world.grids:
        # a polygon's (mitred) offset and a grid's squares have corners; use a radius of the
        # sample spacing there
        radii.append(max(scenario.clearance, h))
    r_min = min(radii) if radii else math.inf
    sag = h * h / (8.0 * r_min) if math.isfinite(r_min) else 0.0
    return 1.5 * sag + 1e-5 * world.size


def _heading(angle: float | None) -> np.ndarray | None:
    return None if angle is None else np.array([math.cos(angle), math.sin(angle)])


def refine(
    scenario: Scenario,
    initial: BSplineCurve | np.ndarray,
    options: RefineOptions = RefineOptions(),
    *,
    deadline: float | None = None,
) -> RefineOutcome:
    """Refine an initial curve into a short, smooth, certified B-spline (see :mod:`hybridplan.search.refine`).

    Parameters
    ----------
    scenario : Scenario
    initial : BSplineCurve or ndarray (k, 2)
        The initial curve (e.g. the PSO result) or a polyline from start to goal.
    options : RefineOptions
    deadline : float, optional
        ``time.perf_counter()`` value by which to stop: passed to IPOPT (it stops at the next
        iteration) and checked between rounds.

    Returns
    -------
    RefineOutcome
        Plain data; the curve is certified only if ``certified`` is true.
    """
    if not isinstance(options, RefineOptions):
        fail("options", "a RefineOptions", options)
    t_setup = time.perf_counter()
    timings = {"setup": 0.0, "nlp_build": 0.0, "solve": 0.0, "certify": 0.0}
    world = scenario.world
    geo = _geometry(world)
    start = np.asarray(scenario.start, dtype=float)
    goal = np.asarray(scenario.goal, dtype=float)
    deg = options.degree
    init_pts = _initial_points(initial)
    n_ctrl, n_s, cp = _warm_start(scenario, initial, init_pts, options)
    warm = BSplineCurve.clamped(cp, deg)
    margin = options.margin if options.margin is not None else _auto_margin(scenario, max(warm.length, float(np.linalg.norm(goal - start))), n_s)
    kmax = scenario.max_curvature
    hs, hg = _heading(options.start_heading), _heading(options.goal_heading)
    # the speed bound: gamma times the longer of the warm start and 1.5 x the straight line
    seg_max_n = options.max_speed_ratio * max(warm.length, 1.5 * float(np.linalg.norm(goal - start))) / geo.scale
    box_lo, box_hi = geo.bounds[:2].copy(), geo.bounds[2:].copy()
    timings["setup"] += time.perf_counter() - t_setup
    # occupancy grids: each one's smooth field over a crop around the warm start (cached per map
    # and crop), and the box of the crops for the control points
    gfields: dict[tuple, _GridField] = {}
    gkeys: list[tuple] = []
    g_err: list[float] = []
    n_field_builds = 0
    if world.grids:
        tb = time.perf_counter()
        reach = np.vstack([init_pts, warm.sample(400), cp])
        for grid in world.grids:
            gf, built_f = _grid_field(grid, _grid_crop(grid, world, reach))
            n_field_builds += int(built_f)
            gfields[gf.key] = gf
            gkeys.append(gf.key)
            g_err.append(SMOOTH_CUBIC_ERROR * gf.resolution)
            box_lo = np.maximum(box_lo, geo.to_norm(gf.lo))
            box_hi = np.minimum(box_hi, geo.to_norm(gf.hi))
        timings["nlp_build"] += time.perf_counter() - tb
        cp[1:-1] = geo.to_world(np.clip(geo.to_norm(cp[1:-1]), box_lo + 1e-9, box_hi - 1e-9))
        warm = BSplineCurve.clamped(cp, deg)
    lbx = np.tile(box_lo + 1e-9, n_ctrl - 2)
    ubx = np.tile(box_hi - 1e-9, n_ctrl - 2)

    best: tuple[float, BSplineCurve, Certificate, str, int, int, float] | None = None
    last: tuple[BSplineCurve, Certificate | None, str, int, float] | None = None
    total_iter = 0
    rounds = 0
    n_builds = n_field_builds
    history: list[dict] = []
    message = ""
    max_samples = 4 * n_s
    trust = False  # trust-region rounds: see below
    k_cur = options.k_nearest
    stuck = 0
    clear_n = scenario.clearance / geo.scale
    # Continuation for an infeasible warm start: circles the warm start enters start shrunk to
    # where it passes and grow back to full size over `n_grow` solves, so the path is pushed out
    # gradually, the whole crossing to one side, instead of being split across the obstacle.
    r_full = geo.circles[:, 2] + clear_n + margin / geo.scale if len(geo.circles) else np.zeros(0)
    r_start, n_grow = _continuation(geo, warm, n_s, r_full)
    grow_step = 0
    while rounds < options.max_rounds + n_grow:
        if deadline is not None and time.perf_counter() >= deadline:
            message = "time limit reached"
            break
        t1 = time.perf_counter()
        shape = _Shape(
            n_ctrl, deg, n_s,
            k_cur if len(geo.circles) else 0,
            options.k_polygon if len(geo.pieces) else 0,
            geo.n_edges if len(geo.pieces) else 0,
            kmax is not None, hs is not None, hg is not None, tuple(gkeys),
        )
        timings["setup"] += time.perf_counter() - t1
        tb = time.perf_counter()
        solver, built = _get_solver(shape, options, gfields)
        if built:
            n_builds += 1
            timings["nlp_build"] += time.perf_counter() - tb
        t1 = time.perf_counter()
        cpn = geo.to_norm(cp)
        pts_n = solver.B0 @ cpn
        csets, cbeyond = _circle_sets(geo, pts_n, shape.k_circle) if shape.k_circle else (None, np.full(n_s, np.inf))
        psets, pbeyond = _piece_sets(geo, pts_n, shape.k_piece) if shape.k_piece else (None, np.full(n_s, np.inf))
        margin_n = margin / geo.scale
        r_extra = clear_n + margin_n
        pvec = _param_vector(
            geo, shape, cpn[0], cpn[-1], seg_max_n, csets, psets, r_extra, r_extra,
            options.polygon_sharpness, options.bending_weight,
            None if kmax is None else options.curvature_safety * kmax * geo.scale, hs, hg,
            radii=None if grow_step >= n_grow else r_start + (r_full - r_start) * (grow_step + 1) / (n_grow + 1),
            # the certificate uses the exact distance: the field's error is added to the margin
            grid_rhs=[scenario.clearance + margin + e for e in g_err],
        )
        lb, ub = lbx, ubx
        if trust:
            # Trust region: each control point may move only so far that no sample can reach an
            # obstacle outside its active set, so the solution is feasible at every sample for
            # every obstacle (when the start is). A floor of a quarter sample spacing keeps the
            # rounds moving where the start itself is too close.
            h_n = max(warm.length, 1e-12) / geo.scale / (n_s - 1)
            slack = np.maximum(np.minimum(cbeyond, pbeyond) - r_extra, options.trust_floor * h_n)
            delta = np.repeat(_trust_boxes(solver.B0, slack)[1:-1], 2)
            lb = np.maximum(lbx, cpn[1:-1].ravel() - delta)
            ub = np.minimum(ubx, cpn[1:-1].ravel() + delta)
        timings["setup"] += time.perf_counter() - t1
        t1 = time.perf_counter()
        with solver.lock:
            solver.deadline.at = deadline if deadline is not None else math.inf
            sol = solver.solver(x0=np.clip(cpn[1:-1].ravel(), lb, ub), p=pvec, lbx=lb, ubx=ub,
                                lbg=solver.lbg, ubg=solver.ubg)
            stats = solver.solver.stats()
            solver.deadline.at = math.inf
        timings["solve"] += time.perf_counter() - t1
        rounds += 1
        status = str(stats.get("return_status", "unknown"))
        iters = int(stats.get("iter_count", 0))
        total_iter += iters
        xs = np.asarray(sol["x"]).ravel()
        if not np.all(np.isfinite(xs)):
            history.append({"status": status, "iterations": iters, "length": math.inf, "certified": False,
                            "n_samples": n_s, "margin": margin, "trust": trust})
            message = f"IPOPT returned a non-finite point ({status})"
            break
        box_active = bool(trust and np.any(((xs - lb < 1e-7) & (lb > lbx)) | ((ub - xs < 1e-7) & (ub < ubx))))
        new_cp = geo.to_world(np.vstack([cpn[0], xs.reshape(-1, 2), cpn[-1]]))
        new_cp[0], new_cp[-1] = start, goal
        curve = BSplineCurve.clamped(new_cp, deg)
        t1 = time.perf_counter()
        cert = certify_curve(curve, world, scenario.clearance, kmax)
        timings["certify"] += time.perf_counter() - t1
        length = curve.length
        history.append({"status": status, "iterations": iters, "length": length, "certified": cert.feasible,
                        "n_samples": n_s, "margin": margin, "trust": trust})
        last = (curve, cert, status, n_s, margin)
        if grow_step < n_grow and cert.feasible:
            # certified against the real obstacles already: a feasible warm start for the rest
            best = (length, curve, cert, status, n_ctrl, n_s, margin)
            grow_step = n_grow
            cp = new_cp
            message = "certified during continuation"
            continue
        if grow_step < n_grow:
            # a continuation step: move on with the grown obstacles whatever the outcome
            grow_step += 1
            cp = new_cp
            message = "continuation"
            if grow_step == n_grow:
                # full size next: from a start that still violates a little, a free solve can
                # wander off (IPOPT's restoration phase); trust-region rounds cannot
                v_now = _sample_violation(world, solver.B0 @ cp, scenario.clearance + 0.5 * margin)
                trust = bool(np.any(v_now > 0))
            continue
        if cert.feasible and (best is None or length < best[0]):
            best = (length, curve, cert, status, n_ctrl, n_s, margin)
        if status == "User_Requested_Stop":
            message = "time limit reached during the IPOPT solve"
            break
        if cert.feasible and not box_active:
            # every sample keeps every obstacle (the curve is certified) and no trust box binds,
            # so the solution of the reduced NLP is a solution of the full one
            message = f"certified after {rounds} round(s)"
            break
        if cert.feasible:
            cp = new_cp  # certified but held back by a trust box: move on from here
            message = "certified; trust region binding"
            continue
        required = scenario.clearance + 0.5 * margin
        v_new = float(_sample_violation(world, solver.B0 @ new_cp, required).sum())
        missed = v_new > 0
        failed = status not in _SUCCESS
        if missed or failed:
            # A sample crossed an obstacle outside its active set (or IPOPT failed).
            v_old = float(_sample_violation(world, solver.B0 @ cp, required).sum())
            message = "active sets changed" if missed else f"IPOPT: {status}"
            if trust:
                if v_new < v_old or (not missed and v_old > 0):
                    cp = new_cp
                else:
                    message += "; no progress in the trust region"
                    break
            elif v_old == 0:
                # the warm start is feasible at every sample: go back to it and continue with
                # trust-region rounds, which keep every sample feasible
                trust = True
            else:
                # an infeasible warm start: continue from the better point with twice the
                # obstacles per sample, so the constraints that held the last solution stay
                if v_new < v_old:
                    cp = new_cp
                else:
                    stuck += 1
                    if stuck >= 1:
                        # the warm start's homotopy class is blocked (e.g. it threads between
                        # overlapping obstacles): a local method cannot leave it
                        message += "; no progress from an infeasible warm start"
                        break
                k_cur = min(2 * k_cur, 2 * options.k_nearest)
        elif box_active:
            cp = new_cp
            message = "trust region binding"
        else:
            # the samples are feasible and the point is a local solution, so the violation lies
            # between samples: denser samples and a larger margin
            cp = new_cp
            message = f"not certified: {cert.message}"
            if 2 * n_s - 1 <= max_samples:
                n_s = 2 * n_s - 1
            margin *= 2.0

    if best is not None:
        _, curve, cert, status, nc, ns, mg = best
        return RefineOutcome(curve, True, cert, status, total_iter, rounds, nc, ns, mg, warm, timings,
                             n_builds, message or "certified", history)
    if last is not None:
        curve, cert, status, ns, mg = last
        why = cert.message if cert is not None else ""
        return RefineOutcome(curve, False, cert, status, total_iter, rounds, n_ctrl, ns, mg, warm, timings,
                             n_builds, f"{message}; not certified: {why}" if message else f"not certified: {why}",
                             history)
    return RefineOutcome(None, False, None, "not_run", 0, 0, n_ctrl, n_s, margin, warm, timings, n_builds,
                         message or "no solve ran", history)
