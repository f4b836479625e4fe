"""The IPOPT hybrid: PSO, then the sampled-constraint NLP refinement (:mod:`hybridplan.search.refine`).

The default method ``hybrid`` (:mod:`hybridplan.methods.hybrid`) uses :func:`run_nlp_hybrid` as its
fallback on worlds with occupancy grids when no corridor curve is certified: PSO over a few
B-spline control points finds a homotopy class, IPOPT refines it on a finer spline (the best of
``multistart`` classes), the exact tangent-graph or lattice path seeds it when the PSO path is not
certified, and the result is certified. If the refinement fails or comes back longer than the
certified PSO path, the PSO path is returned (the message says so). The helpers here also serve
the methods ``refine`` and ``graph+refine`` (:mod:`hybridplan.methods.refine`).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from ..certified_result import certified_result
from .swarm import outcome_result, search
from .hybrid_options import PSO_TIME_SHARE, HybridOptions
from ..options import coerce
from ..result import PlanResult, Status
from ..scenario import Scenario
from ..search.homotopy import distinct_candidates
from ..search.refine import RefineOutcome, refine

__all__ = ["run_nlp_hybrid", "global_stage"]


def global_stage(scenario: Scenario, options: HybridOptions, seed: int, time_limit: float | None, callback):
    """The seed method's PSO as a hybrid's first stage: ``(deadline, search outcome, its PlanResult)``.

    Of a ``time_limit`` the PSO may use :data:`~hybridplan.methods.hybrid_options.PSO_TIME_SHARE`; the
    deadline is a ``time.perf_counter()`` value (``None`` without a limit).
    """
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    s = search(scenario, options.pso, seed=seed,
               time_limit=None if time_limit is None else PSO_TIME_SHARE * time_limit, callback=callback)
    return deadline, s, outcome_result(scenario, "pso", options.pso, seed, s)


def _remaining(deadline: float | None) -> float | None:
    return None if deadline is None else deadline - time.perf_counter()


def _refine_metrics(out: RefineOutcome) -> dict[str, Any]:
    return {
        "ipopt_iterations": out.ipopt_iterations,
        "ipopt_status": out.ipopt_status,
        "n_control_points": out.n_control_points,
        "n_samples": out.n_samples,
        "refine_rounds": out.rounds,
        "refine_margin": out.margin,
        "nlp_builds": out.n_builds,
    }


def _refine_timings(out: RefineOutcome) -> dict[str, float]:
    t = out.timings
    return {"nlp_build": t.get("nlp_build", 0.0), "solve": t.get("solve", 0.0),
            "certify": t.get("certify", 0.0), "refine_setup": t.get("setup", 0.0)}


def _oracle_verdict(scenario: Scenario) -> str | None:
    """``"unreachable"`` (or another unsolved status) when the exact oracle proves it, else ``None``."""
    from ..search.oracle import cached_shortest_path, supports

    if not supports(scenario):
        return None
    res = cached_shortest_path(scenario)
    return res.status if not res.solved else None


def _graph_warm_start(scenario: Scenario) -> tuple[np.ndarray | None, float, str | None]:
    """The oracle's shortest path as a warm start: ``(polyline or None, seconds, status if unsolved)``.

    Worlds the oracle does not solve (an occupancy grid past its work limit) get the shortcut lattice path of
    :func:`~hybridplan.search.lattice.grid_search`; its status ``"unreachable"`` is a proof,
    ``"not_found"`` is not.
    """
    from ..search.oracle import cached_shortest_path, supports

    if not supports(scenario):
        from ..search.lattice import grid_search

        gs = grid_search(scenario)
        return (np.asarray(gs.path) if gs.solved else None), gs.seconds, (None if gs.solved else gs.status)
    t0 = time.perf_counter()
    res = cached_shortest_path(scenario)
    seconds = time.perf_counter() - t0
    if not res.solved:
        return None, seconds, res.status
    return np.asarray(res.path), seconds, None


#: why a goal is unreachable, by whether the exact oracle supports the world
_UNREACHABLE = {
    True: "the exact oracle proves the goal unreachable",
    False: "the grid search proves the goal unreachable (start and goal are separated even in its "
           "over-approximation of the free space)",
}


def _supported(scenario: Scenario) -> bool:
    from ..search.oracle import supports

    return bool(supports(scenario))


def _route_gap(scenario: Scenario, outs: list[RefineOutcome], options: HybridOptions) -> float | None:
    """How far (fraction) the best certified refinement lies above the exact optimum, when that is
    more than ``options.route_tolerance`` and the oracle applies; else ``None``."""
    if options.route_tolerance is None or options.fallback != "graph" or not _supported(scenario):
        return None
    certified = [o.length for o in outs if o.certified]
    if not certified:
        return None
    from ..search.oracle import cached_shortest_path

    opt = cached_shortest_path(scenario)
    if not opt.solved:
        return None
    gap = min(certified) / opt.length - 1.0
    return gap if gap > options.route_tolerance else None


def _refine_result(scenario: Scenario, method: str, out: RefineOutcome, options, extra_timings=None,
                   message: str = "", status: Status | None = None) -> PlanResult:
    """Certified :class:`PlanResult` of a refinement outcome."""
    timings = dict(extra_timings or {})
    timings.update(_refine_timings(out))
    if out.curve is None:
        return certified_result(scenario, method, status=status or Status.FAILED, message=message or out.message,
                      timings=timings, options=options, metrics=_refine_metrics(out),
                      history={"refine": out.history})
    t1 = time.perf_counter()
    res = certified_result(scenario, method, curve=out.curve, status=status, message=message or out.message,
                 timings=timings, options=options, metrics=_refine_metrics(out), history={"refine": out.history})
    res.timings["certify"] = res.timings.get("certify", 0.0) + time.perf_counter() - t1
    return res


# ---------------------------------------------------------------------------------------------
# methods
# ---------------------------------------------------------------------------------------------


def run_nlp_hybrid(scenario: Scenario, options: HybridOptions, *, seed: int, time_limit: float | None = None,
                   callback=None) -> PlanResult:
    """PSO -> sampled-constraint NLP refinement (best of ``multistart`` homotopy classes) -> certify.

    The default method ``hybrid`` (:mod:`hybridplan.methods.hybrid`) uses this on worlds with
    occupancy grids, whose cells the corridor refinement does not separate yet.

    Parameters
    ----------
    scenario : Scenario
    options : HybridOptions
    seed : int
        Seed of the PSO (the refinement is deterministic).
    time_limit : float, optional
        Seconds; the PSO may use 60 % of it, IPOPT is stopped at the deadline.
    callback : callable, optional
        Passed to the PSO: ``callback(iteration, best_cost)``.

    Returns
    -------
    PlanResult
        ``stages["pso"]`` and ``stages["refine"]`` hold the stages' own results.
    """
    options = coerce(HybridOptions, options)
    deadline, s, pso_res = global_stage(scenario, options, seed, time_limit, callback)
    cands = distinct_candidates(s, scenario, options.multistart)
    graph_path, t_graph, verdict = None, 0.0, None
    if options.fallback == "graph" and not pso_res.feasible:
        graph_path, t_graph, verdict = _graph_warm_start(scenario)
        if verdict == "unreachable":
            return certified_result(scenario, "hybrid", curve=pso_res.curve, status=Status.INFEASIBLE,
                          message=_UNREACHABLE[_supported(scenario)],
                          timings={"pso": s.seconds, "graph": t_graph}, history={"best_cost": s.history.get("best_cost", [])},
                          seed=seed, options=options, stages={"pso": pso_res},
                          metrics={"pso_length": pso_res.length, "pso_feasible": False, "fallback": "graph"})

    outs: list[RefineOutcome] = []
    # an uncertified PSO path (it grazes or clips obstacles between its samples, typically in dense
    # worlds) is a slow warm start for a local method: with the exact route at hand, refine that
    pso_starts = [] if graph_path is not None else cands
    for pts in pso_starts:
        if deadline is not None and time.perf_counter() >= deadline:
            break
        outs.append(refine(scenario, s.family.curve(pts), options.refine, deadline=deadline))
    used_fallback = False
    route_gap = _route_gap(scenario, outs, options)
    if route_gap is not None:
        graph_path, t_graph, _ = _graph_warm_start(scenario)
    if graph_path is not None and (route_gap is not None or not any(o.certified for o in outs)):
        if deadline is None or time.perf_counter() < deadline:
            outs.append(refine(scenario, graph_path, options.refine, deadline=deadline))
            used_fallback = True
    timed_out = deadline is not None and time.perf_counter() >= deadline
    certified = [o for o in outs if o.certified]
    best = min(certified, key=lambda o: o.length) if certified else None
    # the outcome reported as "the refinement": the winner, else the first candidate's attempt
    shown = best if best is not None else (outs[0] if outs else None)

    timings = {"pso": s.seconds, "nlp_build": 0.0, "solve": 0.0, "certify": 0.0, "refine_setup": 0.0}
    if t_graph:
        timings["graph"] = t_graph
    for o in outs:
        for k, v in _refine_timings(o).items():
            timings[k] += v
    timings["certify"] += pso_res.timings.get("certify", 0.0)
    metrics: dict[str, Any] = {
        "pso_length": pso_res.length,
        "pso_feasible": pso_res.feasible,
        "multistart_candidates": len(cands),
        "refined_candidates": len(outs),
        "certified_candidates": len(certified),
        "ipopt_iterations": sum(o.ipopt_iterations for o in outs),
        "fallback": "graph" if used_fallback else None,
    }
    if shown is not None:
        metrics.update({k: v for k, v in _refine_metrics(shown).items() if k != "ipopt_iterations"})
        metrics["refined_length"] = shown.length
    else:
        metrics.update({"ipopt_status": "not_run", "n_control_points": 0, "n_samples": 0, "refine_rounds": 0})
    history = {"best_cost": list(s.history.get("best_cost", [])),
               "refine": [o.history for o in outs]}
    common = dict(timings=timings, history=history, seed=seed, options=options, metrics=metrics)

    use_refined = best is not None and (not pso_res.feasible or best.length <= pso_res.length)
    if use_refined:
        t1 = time.perf_counter()
        msg = f"PSO ({s.nit} iterations) then IPOPT ({best.ipopt_status}, {best.rounds} round(s))"
        if used_fallback and best is outs[-1]:
            what = "the exact tangent-graph path" if _supported(scenario) else "the shortcut grid-search path"
            why = (f"the refined PSO route was {100 * route_gap:.2f} % above the exact optimum"
                   if route_gap is not None else "PSO found no certified path")
            msg = (f"PSO ({s.nit} iterations); {why}, so {what} was refined "
                   f"(IPOPT {best.ipopt_status}, {best.rounds} round(s))")
        if len(cands) > 1:
            msg += f"; best of {len(certified)} certified refinements of {len(cands)} homotopy classes"
        final = certified_result(scenario, "hybrid", curve=best.curve, message=msg, **common)
        final.timings["certify"] += time.perf_counter() - t1
        ref_stage = dataclasses.replace(
            final, method="refine", stages={}, message=best.message, seed=None,
            timings=_refine_timings(best), metrics={**final.metrics, **_refine_metrics(best)},
            history={"refine": best.history}, options=dataclasses.asdict(options.refine),
        )
        final.stages = {"pso": pso_res, "refine": ref_stage}
        return final

    # the refinement did not give a better certified path
    if shown is not None:
        ref_stage = _refine_result(scenario, "refine", shown, options.refine)
    else:
        ref_stage = certified_result(scenario, "refine", status=Status.TIMEOUT if timed_out else Status.FAILED,
                           message="no refinement ran (time limit)" if timed_out else "no refinement ran",
                           options=options.refine)
    stages = {"pso": pso_res, "refine": ref_stage}
    if best is not None:
        why = f"the refined path ({best.length:.6g}) is longer than the certified PSO path ({pso_res.length:.6g})"
    elif shown is not None:
        why = f"the refinement was not certified ({shown.message}; IPOPT: {shown.ipopt_status})"
    else:
        why = "no refinement ran" + (" (time limit)" if timed_out else "")
    if pso_res.feasible:
        final = certified_result(scenario, "hybrid", curve=pso_res.curve, message=f"{why}; returning the certified PSO path",
                       stages=stages, **common)
        return final
    # neither stage is certified: report the better-looking uncertified curve, never as feasible
    verdict = verdict or _oracle_verdict(scenario)
    if verdict == "unreachable":
        status, note = Status.INFEASIBLE, _UNREACHABLE[_supported(scenario)]
    elif timed_out:
        status, note = Status.TIMEOUT, "the time limit ran out"
    elif verdict == "not_found":
        # the lattice's margins may close a passage the continuous problem has: no proof
        status, note = None, "no certified path found (no path found on the search grid either; not a proof)"
    else:
        status, note = None, "no certified path found"
    curve = shown.curve if shown is not None and shown.curve is not None else pso_res.curve
    return certified_result(scenario, "hybrid", curve=curve, status=status, message=f"{why}; {note}",
                  stages=stages, **common)
