"""Composite methods built on :func:`hybridplan.refine.refine`.

``hybrid``
    PSO over a few B-spline control points (:func:`hybridplan.global_search.search`) finds the
    homotopy class; IPOPT refines it on a finer spline; the result is certified. With
    ``multistart=k`` the best ``k`` PSO solutions of *distinct homotopy classes* (personal bests;
    see :func:`homotopy_signature`) are refined and the shortest certified one is kept. If the
    refinement fails or comes back longer than the certified PSO path, the PSO path is returned
    (the message says so); an uncertified path is never marked feasible.
``refine``
    Refinement of a user-supplied curve (or of the straight line start -> goal).
``graph+refine``
    Refinement of the exact oracle's shortest path (:mod:`hybridplan.oracle`): a spline fitted to
    the polyline of tangent segments and arcs, then smoothed and certified. With a curvature bound
    this is the oracle's homotopy class made drivable. On worlds the oracle does not support
    (occupancy grids, also mixed with circles and polygons) the lattice search of
    :mod:`hybridplan.grid_search` gives the path instead (a warm start, not an optimum).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .assemble import finish
from .curves import BSplineCurve
from .errors import OptionsError
from .global_search import SeedPlannerOptions, outcome_result, search
from .refine import RefineOptions, RefineOutcome, refine
from .registry import coerce_options, register_method
from .result import PlanResult, Status
from .scenario import Scenario
from .search.corridor_refine import CorridorOptions
from .search.homotopy import distinct_candidates, homotopy_signature
from .validation import check_float

__all__ = [
    "HybridOptions",
    "RefineMethodOptions",
    "GraphRefineOptions",
    "run_nlp_hybrid",
    "run_refine",
    "run_graph_refine",
    "homotopy_signature",
    "distinct_candidates",
]

#: share of a time limit the PSO may use in ``hybrid`` (the rest is left for the refinement)
PSO_TIME_SHARE = 0.6


def _coerce(value: Any, typ: type, name: str):
    if value is None or isinstance(value, Mapping):
        return coerce_options(typ, value, name)
    if not isinstance(value, typ):
        raise OptionsError(name, f"a {typ.__name__} or a dict of its fields", value)
    return value


@dataclass(frozen=True)
class HybridOptions:
    """Options of method ``hybrid`` (:mod:`hybridplan.hybrid_method`).

    Attributes
    ----------
    pso : SeedPlannerOptions
        The global search (defaults: the seed paper's PSO over 3 free B-spline control points).
    corridor : CorridorOptions
        The corridor refinement of every route (see
        :class:`hybridplan.search.corridor_refine.CorridorOptions`).
    refine : RefineOptions
        The IPOPT refinement (see :class:`hybridplan.refine.RefineOptions`): the curvature polish,
        the refinement of Dubins-joined routes, and the fallback on occupancy grids.

    The remaining options steer only that IPOPT fallback (:func:`run_nlp_hybrid`, used when no
    corridor curve is certified on a world with occupancy grids):

    multistart : int, default 1
        PSO solutions of distinct homotopy classes to refine (the best of each class, by PSO cost);
        the shortest certified refinement wins.
    fallback : {"graph", "none"}, default "graph"
        What seeds the refinement when the PSO finds no certified path (dense worlds, narrow
        passages, doors and aisles: three free control points cannot thread them): ``"graph"``
        refines the exact tangent-graph path instead on circle and polygon worlds (the oracle also
        proves a walled-off goal unreachable at once), and on worlds with occupancy grids (which
        the oracle does not support) the shortcut lattice path of
        :func:`hybridplan.grid_search.grid_search`; that search proves a goal unreachable only when
        start and goal are separated even in its over-approximation of the free space, and
        otherwise reports "no path found on the search grid" (the result is then ``APPROXIMATE`` or
        ``FAILED``, never ``INFEASIBLE``). ``"none"`` refines the colliding PSO path and hopes.
    route_tolerance : float or None, default 0.005
        Where the exact oracle applies, a certified refinement more than this fraction longer than
        the exact optimum means the PSO chose a longer route around the obstacles, which a local
        refinement cannot change: the tangent-graph route is then refined too and the shorter
        certified path kept. ``None`` turns the check off (the seed method's route stands).
    """

    pso: SeedPlannerOptions = field(default_factory=SeedPlannerOptions)
    refine: RefineOptions = field(default_factory=RefineOptions)
    multistart: int = 1
    fallback: str = "graph"
    route_tolerance: float | None = 0.005
    corridor: CorridorOptions = field(default_factory=CorridorOptions)

    def __post_init__(self):
        object.__setattr__(self, "pso", _coerce(self.pso, SeedPlannerOptions, "pso"))
        object.__setattr__(self, "corridor", _coerce(self.corridor, CorridorOptions, "corridor"))
        object.__setattr__(self, "refine", _coerce(self.refine, RefineOptions, "refine"))
        m = self.multistart
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or not (1 <= m <= 64):
            raise OptionsError("multistart", "an integer in [1, 64]", m)
        if self.fallback not in ("graph", "none"):
            raise OptionsError("fallback", "'graph' or 'none'", self.fallback)
        if self.route_tolerance is not None:
            check_float(self.route_tolerance, "route_tolerance", 0.0)


@dataclass(frozen=True)
class RefineMethodOptions:
    """Options of method ``refine``.

    Attributes
    ----------
    initial_control_points : sequence of (x, y) or None, default None
        Control points of the initial clamped uniform B-spline (``None``: the straight line from
        start to goal). Its ends are replaced by the scenario's start and goal.
    degree : int, default 3
        Degree of the initial B-spline.
    refine : RefineOptions
    """

    initial_control_points: Any = None
    degree: int = 3
    refine: RefineOptions = field(default_factory=RefineOptions)

    def __post_init__(self):
        object.__setattr__(self, "refine", _coerce(self.refine, RefineOptions, "refine"))
        d = self.degree
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 1:
            raise OptionsError("degree", "an integer >= 1", d)
        cp = self.initial_control_points
        if cp is not None:
            try:
                arr = np.asarray(cp, dtype=float)
            except (TypeError, ValueError):
                raise OptionsError("initial_control_points", "a sequence of (x, y) points", cp) from None
            if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2:
                raise OptionsError("initial_control_points", "an array of shape (n, 2), n >= 2", arr.shape)
            if not np.all(np.isfinite(arr)):
                raise OptionsError("initial_control_points", "finite coordinates", cp)
            if len(arr) < d + 1 and len(arr) != 2:
                raise OptionsError("initial_control_points", f"at least degree + 1 = {d + 1} points", len(arr))
            # stored as nested tuples: hashable, and JSON-friendly in the result's options
            object.__setattr__(self, "initial_control_points", tuple((float(x), float(y)) for x, y in arr))


@dataclass(frozen=True)
class GraphRefineOptions:
    """Options of method ``graph+refine``.

    Attributes
    ----------
    refine : RefineOptions
    """

    refine: RefineOptions = field(default_factory=RefineOptions)

    def __post_init__(self):
        object.__setattr__(self, "refine", _coerce(self.refine, RefineOptions, "refine"))


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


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
    from .oracle import cached_shortest_path, supports

    if not supports(scenario):
        return None
    res = cached_shortest_path(scenario)
    return res.status if not res.solved else None


def _graph_warm_start(scenario: Scenario) -> tuple[np.ndarray | None, float, str | None]:
    """The oracle's shortest path as a warm start: ``(polyline or None, seconds, status if unsolved)``.

    Worlds the oracle does not support (occupancy grids) get the shortcut lattice path of
    :func:`~hybridplan.grid_search.grid_search`; its status ``"unreachable"`` is a proof,
    ``"not_found"`` is not.
    """
    from .oracle import cached_shortest_path, supports

    if not supports(scenario):
        from .grid_search import grid_search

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
    from .oracle import supports

    return bool(supports(scenario))


def _route_gap(scenario: Scenario, outs: list[RefineOutcome], options: HybridOptions) -> float | None:
    """How far (fraction) the best certified refinement lies above the exact optimum, when that is
    more than ``options.route_tolerance`` and the oracle applies; else ``None``."""
    if options.route_tolerance is None or options.fallback != "graph" or not _supported(scenario):
        return None
    certified = [o.length for o in outs if o.certified]
    if not certified:
        return None
    from .oracle import cached_shortest_path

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
        return finish(scenario, method, status=status or Status.FAILED, message=message or out.message,
                      timings=timings, options=options, metrics=_refine_metrics(out),
                      history={"refine": out.history})
    t1 = time.perf_counter()
    res = finish(scenario, method, curve=out.curve, status=status, message=message or out.message,
                 timings=timings, options=options, metrics=_refine_metrics(out), history={"refine": out.history})
    res.timings["certify"] = res.timings.get("certify", 0.0) + time.perf_counter() - t1
    return res


# ---------------------------------------------------------------------------------------------
# methods
# ---------------------------------------------------------------------------------------------


def run_nlp_hybrid(scenario: Scenario, options: HybridOptions, *, seed: int, time_limit: float | None = None,
                   callback=None) -> PlanResult:
    """PSO -> sampled-constraint NLP refinement (best of ``multistart`` homotopy classes) -> certify.

    The default method ``hybrid`` (:mod:`hybridplan.hybrid_method`) uses this on worlds with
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
    options = coerce_options(HybridOptions, options)
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    s = search(scenario, options.pso, seed=seed,
               time_limit=None if time_limit is None else PSO_TIME_SHARE * time_limit, callback=callback)
    pso_res = outcome_result(scenario, "pso", options.pso, seed, s)
    cands = distinct_candidates(s, scenario, options.multistart)
    graph_path, t_graph, verdict = None, 0.0, None
    if options.fallback == "graph" and not pso_res.feasible:
        graph_path, t_graph, verdict = _graph_warm_start(scenario)
        if verdict == "unreachable":
            return finish(scenario, "hybrid", curve=pso_res.curve, status=Status.INFEASIBLE,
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
        final = finish(scenario, "hybrid", curve=best.curve, message=msg, **common)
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
        ref_stage = finish(scenario, "refine", status=Status.TIMEOUT if timed_out else Status.FAILED,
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
        final = finish(scenario, "hybrid", curve=pso_res.curve, message=f"{why}; returning the certified PSO path",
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
    return finish(scenario, "hybrid", curve=curve, status=status, message=f"{why}; {note}",
                  stages=stages, **common)


@register_method("refine", RefineMethodOptions, randomised=False,
                 description="CasADi/IPOPT refinement of a given initial B-spline (default: the straight line), certified")
def run_refine(scenario: Scenario, options: RefineMethodOptions, *, seed=None, time_limit: float | None = None,
               callback=None) -> PlanResult:
    """Run method ``refine`` on ``options.initial_control_points`` (default: the straight line).

    Parameters
    ----------
    scenario : Scenario
    options : RefineMethodOptions
    seed : None
        Unused (the method is deterministic).
    time_limit : float, optional
    callback : None
        Unused.
    """
    options = coerce_options(RefineMethodOptions, options)
    deadline = None if time_limit is None else time.perf_counter() + time_limit
    if options.initial_control_points is None:
        initial: Any = np.array([scenario.start, scenario.goal], dtype=float)
    else:
        cp = np.array(options.initial_control_points, dtype=float)
        cp[0], cp[-1] = scenario.start, scenario.goal
        initial = BSplineCurve.clamped(cp, min(options.degree, len(cp) - 1))
    out = refine(scenario, initial, options.refine, deadline=deadline)
    status = Status.TIMEOUT if (not out.certified and deadline is not None and time.perf_counter() >= deadline) else None
    if not out.certified and status is None and _oracle_verdict(scenario) == "unreachable":
        status = Status.INFEASIBLE
    return _refine_result(scenario, "refine", out, options, status=status)


@register_method("graph+refine", GraphRefineOptions, randomised=False,
                 description="the exact tangent-graph shortest path, fitted by a B-spline and refined by IPOPT, certified")
def run_graph_refine(scenario: Scenario, options: GraphRefineOptions, *, seed=None, time_limit: float | None = None,
                     callback=None) -> PlanResult:
    """Run method ``graph+refine``: the oracle's shortest path, fitted and refined.

    On worlds the oracle does not support (occupancy grids) the shortcut lattice path of
    :func:`hybridplan.grid_search.grid_search` is refined instead; ``INFEASIBLE`` only when that
    search proves the goal unreachable, ``FAILED`` when it merely finds no path on its lattice.

    Parameters
    ----------
    scenario : Scenario
    options : GraphRefineOptions
    seed, callback : None
        Unused.
    time_limit : float, optional
    """
    options = coerce_options(GraphRefineOptions, options)
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    try:
        from .oracle import shortest_path, supports
    except ImportError:
        return finish(scenario, "graph+refine", status=Status.FAILED, message="the oracle is not available",
                      options=options)
    if not supports(scenario):
        return _grid_graph_refine(scenario, options, t0, deadline)
    orc = shortest_path(scenario)
    t_graph = time.perf_counter() - t0
    if orc.status != "solved":
        status = Status.INFEASIBLE if orc.status == "unreachable" else Status.INVALID_QUERY
        return finish(scenario, "graph+refine", status=status, message=f"oracle: {orc.message}",
                      timings={"graph": t_graph}, options=options)
    graph_res = finish(scenario, "graph", path=orc.path, message=orc.message, timings={"graph": t_graph})
    out = refine(scenario, np.asarray(orc.path), options.refine, deadline=deadline)
    status = Status.TIMEOUT if (not out.certified and deadline is not None and time.perf_counter() >= deadline) else None
    res = _refine_result(scenario, "graph+refine", out, options, extra_timings={"graph": t_graph}, status=status,
                         message=f"oracle path ({orc.length:.6g}) refined: {out.message}")
    res.metrics["graph_length"] = orc.length
    res.stages = {"graph": graph_res}
    return res


def _grid_graph_refine(scenario: Scenario, options: GraphRefineOptions, t0: float, deadline: float | None) -> PlanResult:
    """``graph+refine`` on a world with occupancy grids: the grid search's path, refined."""
    from .grid_search import grid_search

    gs = grid_search(scenario)
    t_graph = time.perf_counter() - t0
    metrics = {"graph_cell_size": gs.cell_size, "graph_margin": gs.margin, "graph_nodes": gs.n_nodes}
    if not gs.solved:
        status = Status.INFEASIBLE if gs.status == "unreachable" else Status.FAILED
        return finish(scenario, "graph+refine", status=status, message=f"grid search: {gs.message}",
                      timings={"graph": t_graph}, options=options, metrics=metrics)
    graph_res = finish(scenario, "graph", path=gs.path, message=gs.message, timings={"graph": t_graph})
    out = refine(scenario, np.asarray(gs.path), options.refine, deadline=deadline)
    status = Status.TIMEOUT if (not out.certified and deadline is not None and time.perf_counter() >= deadline) else None
    res = _refine_result(scenario, "graph+refine", out, options, extra_timings={"graph": t_graph}, status=status,
                         message=f"grid-search path ({gs.length:.6g}, a warm start, not an optimum) refined: {out.message}")
    res.metrics.update(metrics)
    res.metrics["graph_length"] = gs.length
    res.stages = {"graph": graph_res}
    return res
