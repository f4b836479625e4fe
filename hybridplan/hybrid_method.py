"""Method ``hybrid`` (the default): global search, candidate routes, corridor refinement, one certificate.

1. **Global search.** The seed method's PSO over B-spline control points
   (:func:`hybridplan.global_search.search`), as published.
2. **Routes.** Free polylines from start to goal, each a homotopy class: the exact tangent-graph
   route (:mod:`hybridplan.oracle`, which also proves a walled-off goal unreachable), and the
   PSO's own route when its curve is certified and it goes round the obstacles another way
   (:mod:`hybridplan.search.routes`). The shortest comes first.
3. **Corridor refinement.** Each route becomes a cubic B-spline whose every iterate is collision-free
   by construction (:mod:`hybridplan.search.corridor_refine`): convex cells around the current
   curve, linear constraints on each span's Bezier points, a QP per iteration.
4. **Curvature.** With ``max_curvature`` set, a refined curve that does not meet the bound is
   polished by the IPOPT refinement (:func:`hybridplan.refine.refine`) and kept only if certified.
5. **No dead ends.** When a route's curve cannot be certified the next route is tried; when none can,
   the certified exact route itself is returned (tangent segments and arcs: G1, feasible when no
   curvature bound is set) and the message says so.

Every candidate is certified once, by :func:`hybridplan.assemble.finish`; the winner's result is
returned as it is. Worlds with occupancy grids go through :func:`hybridplan.hybrid.run_nlp_hybrid`
(lattice route, IPOPT refinement with the grid's smooth distance field).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from .assemble import finish
from .global_search import outcome_result, search
from .grid_search import grid_search
from .hybrid import PSO_TIME_SHARE, HybridOptions, run_nlp_hybrid
from .registry import coerce_options, register_method
from .result import PlanResult, Status
from .scenario import Scenario
from .search.corridor_refine import corridor_refine
from .search.homotopy import homotopy_signature
from .search.routes import exact_route, taut_route

__all__ = ["run_hybrid"]


def _corridor_candidate(scenario: Scenario, name: str, route: np.ndarray, options: HybridOptions,
                        deadline: float | None) -> tuple[PlanResult, Any]:
    out = corridor_refine(scenario, route, options.corridor, deadline=deadline)
    t1 = time.perf_counter()
    res = finish(scenario, "hybrid", curve=out.curve, message=f"{name} route refined in its corridor ({out.message})",
                 timings={"corridor": out.seconds},
                 metrics={"route": name, "corridor_status": out.status, "qp_iterations": out.iterations,
                          "n_control_points": out.n_control_points},
                 history={"corridor_length": out.history})
    res.timings["certify"] = time.perf_counter() - t1
    return res, out


def _polish_curvature(scenario: Scenario, res: PlanResult, options: HybridOptions, deadline: float | None) -> PlanResult:
    """IPOPT with the curvature bound, warm-started from a corridor curve; the certified result or ``res``."""
    from .refine import refine

    out = refine(scenario, res.curve, options.refine, deadline=deadline)
    if out.curve is None or not out.certified:
        res.metrics["curvature_polish"] = f"not certified ({out.message})"
        return res
    t1 = time.perf_counter()
    pol = finish(scenario, "hybrid", curve=out.curve,
                 message=f"{res.metrics['route']} route refined in its corridor, then IPOPT with the curvature "
                         f"bound ({out.ipopt_status})",
                 timings={**res.timings, "nlp_build": out.timings.get("nlp_build", 0.0),
                          "solve": out.timings.get("solve", 0.0)},
                 metrics={**{k: v for k, v in res.metrics.items() if k in ("route", "corridor_status", "qp_iterations")},
                          "ipopt_iterations": out.ipopt_iterations, "ipopt_status": out.ipopt_status,
                          "n_control_points": out.n_control_points, "curvature_polish": "certified"},
                 history=res.history)
    pol.timings["certify"] = res.timings.get("certify", 0.0) + time.perf_counter() - t1
    return pol if pol.feasible else res


@register_method("hybrid", HybridOptions, randomised=True,
                 description="PSO global search, candidate routes (PSO and exact tangent graph), corridor "
                             "refinement feasible by construction, certified")
def run_hybrid(scenario: Scenario, options: HybridOptions, *, seed: int, time_limit: float | None = None,
               callback=None) -> PlanResult:
    """Run method ``hybrid`` (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
    options : HybridOptions
    seed : int
        Seed of the PSO (everything after it is deterministic).
    time_limit : float, optional
        Seconds; the PSO may use 60 % of it, later stages start no new iteration after it.
    callback : callable, optional
        Passed to the PSO: ``callback(iteration, best_cost)``.

    Returns
    -------
    PlanResult
        ``stages["pso"]`` holds the global search's own result and ``stages["refine"]`` the
        winning refinement's.
    """
    options = coerce_options(HybridOptions, options)
    from .oracle import cached_shortest_path, supports

    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    s = search(scenario, options.pso, seed=seed,
               time_limit=None if time_limit is None else PSO_TIME_SHARE * time_limit, callback=callback)
    pso_res = outcome_result(scenario, "pso", options.pso, seed, s)
    timings: dict[str, float] = {"pso": s.seconds, "certify": pso_res.timings.get("certify", 0.0)}
    t1 = time.perf_counter()
    common = dict(seed=seed, options=options, stages={"pso": pso_res})
    base_metrics = {"pso_length": pso_res.length, "pso_feasible": pso_res.feasible}
    routes: list[tuple[str, np.ndarray]] = []
    if supports(scenario):
        orc = cached_shortest_path(scenario)
        verdict, why_unreachable = orc.status, "the exact oracle proves the goal unreachable"
        exact = exact_route(scenario, orc)
        if exact is not None:
            routes.append(("exact", exact))
    else:
        orc = None
        gs = grid_search(scenario)
        verdict = gs.status
        why_unreachable = ("the grid search proves the goal unreachable (start and goal are separated even in its "
                           "over-approximation of the free space)")
        exact = None
        if gs.solved:
            routes.append(("lattice", np.asarray(gs.path)))
    timings["graph"] = time.perf_counter() - t1
    if verdict == "unreachable":
        return finish(scenario, "hybrid", curve=pso_res.curve, status=Status.INFEASIBLE, message=why_unreachable,
                      timings=timings, metrics={**base_metrics, "route": None},
                      history={"best_cost": s.history.get("best_cost", [])}, **common)

    if pso_res.feasible:
        pso_route = taut_route(scenario, pso_res.path)
        if exact is None or homotopy_signature(pso_route, scenario) != homotopy_signature(exact, scenario):
            routes.append(("pso", pso_route))

    candidates: list[PlanResult] = []
    for name, route in routes:
        if deadline is not None and time.perf_counter() >= deadline:
            break
        res, _ = _corridor_candidate(scenario, name, route, options, deadline)
        if not res.feasible and scenario.max_curvature is not None and res.certificate is not None \
                and res.certificate.clearance_ok and res.certificate.bounds_ok:
            res = _polish_curvature(scenario, res, options, deadline)
        candidates.append(res)
        # the exact route is the shortest class: once certified, other classes cannot win without
        # a curvature bound
        if res.feasible and name == "exact" and scenario.max_curvature is None:
            break
    certified = [r for r in candidates if r.feasible]
    for k in ("corridor", "certify", "nlp_build", "solve"):
        timings[k] = timings.get(k, 0.0) + sum(r.timings.get(k, 0.0) for r in candidates)
    history = {"best_cost": list(s.history.get("best_cost", []))}
    if certified and pso_res.feasible and pso_res.length < min(r.length for r in certified):
        return finish(scenario, "hybrid", curve=pso_res.curve, timings=timings, history=history,
                      message=f"every refined route is longer than the certified PSO path "
                              f"({min(r.length for r in certified):.6g} > {pso_res.length:.6g}); returning the PSO path",
                      metrics={**base_metrics, "route": "pso-curve", "ipopt_iterations": 0}, **common)
    if certified:
        best = min(certified, key=lambda r: r.length)
        best.timings = {**timings, **{k: v for k, v in best.timings.items() if k not in timings}}
        best.metrics.update(base_metrics)
        best.metrics.update({"routes": [n for n, _ in routes], "certified_candidates": len(certified)})
        best.metrics.setdefault("ipopt_iterations", 0)
        best.history = {**history, **best.history}
        best.message = f"PSO ({s.nit} iterations); " + best.message
        best.seed, best.options = seed, dataclasses.asdict(options)
        best.stages = {"pso": pso_res, "refine": dataclasses.replace(best, method="corridor", stages={})}
        return best
    if pso_res.feasible:
        why = candidates[0].message if candidates else "no route was refined"
        return finish(scenario, "hybrid", curve=pso_res.curve, timings=timings, history=history,
                      message=f"no refined route was certified ({why}); returning the certified PSO path",
                      metrics={**base_metrics, "route": "pso-curve", "ipopt_iterations": 0}, **common)
    if orc is None:
        # occupancy grids: the sampled-constraint NLP on the grid's smooth field, from the lattice route
        return run_nlp_hybrid(scenario, options, seed=seed,
                              time_limit=None if deadline is None else max(deadline - time.perf_counter(), 1e-3),
                              callback=callback)
    if orc.solved and scenario.max_curvature is None:
        from .reference import GraphOptions, run_graph

        g = run_graph(scenario, GraphOptions())
        if g.feasible:
            g.timings = {**timings, "graph": timings["graph"] + g.timings.get("graph", 0.0)}
            g.metrics.update({**base_metrics, "route": "exact-polyline", "ipopt_iterations": 0})
            why = candidates[0].message if candidates else "no route was refined"
            g.message = (f"no smooth curve was certified ({why}); returning the certified exact tangent-graph "
                         f"route (segments and arcs, G1, not curvature-continuous)")
            return dataclasses.replace(g, method="hybrid", seed=seed, options=dataclasses.asdict(options),
                                       stages={"pso": pso_res}, history=history)
    timed_out = deadline is not None and time.perf_counter() >= deadline
    shown = candidates[0] if candidates else pso_res
    return finish(scenario, "hybrid", curve=shown.curve, timings=timings, history=history,
                  status=Status.TIMEOUT if timed_out else None,
                  message=f"no certified path found ({shown.message})",
                  metrics={**base_metrics, "route": None, "ipopt_iterations": 0}, **common)
