"""Method ``hybrid`` (the default): global search, candidate routes, corridor refinement, one certificate.

1. **Global search.** The seed method's PSO over B-spline control points
   (:func:`hybridplan.methods.swarm.search`), as published; by default run only where it can change
   the plan (not when the exact route's refinement settles it: option ``global_search``).
2. **Routes.** Free polylines from start to goal, each a homotopy class: the exact tangent-graph
   route (:mod:`hybridplan.search.oracle`, which also proves a walled-off goal unreachable), and the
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

The PSO's curve is certified only when the plan depends on it (its route is tried after the exact
one, or it is shorter than every certified refinement yet not than the exact optimum, or nothing
else is certified). Every
candidate is certified once, by :func:`hybridplan.certified_result.certified_result`; the winner's
result is returned as it is. Occupancy grids are routed by the oracle like any world; where it
stops at its work limit (grids with very many corners) the lattice route stands in for the exact
one; where the lattice finds no route (a passage narrower than its margins) or its curve is not
certified, the oracle searches again with a larger limit
(:func:`hybridplan.search.oracle.patient_shortest_path`) and its exact route is refined; and when
no corridor curve is certified even so, the plan goes through
:func:`hybridplan.methods.hybrid_nlp.run_nlp_hybrid` (IPOPT refinement with the grid's smooth
distance field).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from ..certified_result import certified_result
from .hybrid_nlp import run_nlp_hybrid
from .hybrid_routes import candidate_routes
from .swarm import outcome_result, outcome_uncertified, search
from .hybrid_options import PSO_TIME_SHARE, HybridOptions
from ..options import coerce
from .registry import register_method
from ..result import PlanResult, Status
from ..scenario import Scenario
from ..search.corridor_refine import corridor_refine

__all__ = ["run_hybrid"]




def _nlp_candidate(scenario: Scenario, name: str, route: np.ndarray, options: HybridOptions,
                   deadline: float | None) -> PlanResult:
    """IPOPT (curvature bound, headings) warm-started from a route."""
    from ..search.refine import refine

    hs, hg = getattr(scenario, "start_heading", None), getattr(scenario, "goal_heading", None)
    ropts = dataclasses.replace(options.refine, start_heading=hs, goal_heading=hg)
    out = refine(scenario, route, ropts, deadline=deadline)
    t1 = time.perf_counter()
    res = certified_result(scenario, "hybrid", curve=out.curve,
                 message=f"{name} route refined by IPOPT with the curvature bound and headings ({out.ipopt_status})",
                 timings={"nlp_build": out.timings.get("nlp_build", 0.0), "solve": out.timings.get("solve", 0.0)},
                 metrics={"route": name, "ipopt_iterations": out.ipopt_iterations, "ipopt_status": out.ipopt_status,
                          "n_control_points": out.n_control_points, "qp_iterations": 0})
    res.timings["certify"] = time.perf_counter() - t1
    return res


class _PSOStage:
    """The global search, run when something first needs it, its result certified only once something
    needs to know whether it is feasible.

    With ``global_search="always"`` the search runs at once; with ``"when_needed"`` on first use of
    :attr:`result`, :attr:`curve` or :attr:`length` (a plan that the exact route settles never runs
    it). When it ran, the plan mostly returns a refined exact route all the same, shorter than the
    PSO's curve; its certificate is then never looked at, and :meth:`stages` holds the uncertified
    result (:func:`~hybridplan.methods.swarm.outcome_uncertified`: never feasible, the message says so).
    """

    def __init__(self, scenario: Scenario, options: HybridOptions, seed: int, time_limit: float | None,
                 callback, deadline: float | None):
        self.scenario, self.options, self.seed = scenario, options, seed
        self._time_limit, self._callback, self._deadline = time_limit, callback, deadline
        self.search = None
        self._result: PlanResult | None = None
        if options.global_search == "always":
            self._run()

    def _run(self):
        limit = self._time_limit
        if limit is not None:
            # run late, the PSO still gets at most its share, and never more than what is left
            limit = max(min(PSO_TIME_SHARE * limit, self._deadline - time.perf_counter()), 1e-3)
        s = search(self.scenario, self.options.pso, seed=self.seed, time_limit=limit, callback=self._callback)
        self.search = s
        self._curve = s.family.curve(s.best_points)
        self._length = float(self._curve.length)

    @property
    def ran(self) -> bool:
        return self.search is not None

    @property
    def curve(self):
        if self.search is None:
            self._run()
        return self._curve

    @property
    def length(self) -> float:
        if self.search is None:
            self._run()
        return self._length

    @property
    def result(self) -> PlanResult:
        """The certified result (the search run and certified on first use)."""
        if self._result is None:
            if self.search is None:
                self._run()
            self._result = outcome_result(self.scenario, "pso", self.options.pso, self.seed, self.search)
        return self._result

    def stages(self) -> dict[str, PlanResult]:
        """``{"pso": ...}``: the certified result if it was needed, else the uncertified one; empty
        when the search never ran."""
        if self._result is not None:
            return {"pso": self._result}
        if self.search is None:
            return {}
        return {"pso": outcome_uncertified(self.scenario, "pso", self.options.pso, self.seed, self.search)}

    @property
    def seconds(self) -> float:
        return self.search.seconds if self.search is not None else 0.0

    @property
    def certify_seconds(self) -> float:
        return self._result.timings.get("certify", 0.0) if self._result is not None else 0.0

    def history(self) -> dict[str, list]:
        return {"best_cost": list(self.search.history.get("best_cost", [])) if self.search is not None else []}

    def metrics(self) -> dict[str, Any]:
        """``pso_length`` (``None`` when the search never ran), and ``pso_feasible`` (``None`` when
        the certificate was not needed)."""
        return {"pso_length": self._length if self.search is not None else None,
                "pso_feasible": None if self._result is None else self._result.feasible}


def _corridor_candidate(scenario: Scenario, name: str, route: np.ndarray, options: HybridOptions,
                        deadline: float | None, hold: tuple[bool, bool] = (False, False)) -> tuple[PlanResult, Any]:
    out = corridor_refine(scenario, route, options.corridor, deadline=deadline, hold_ends=hold)
    t1 = time.perf_counter()
    res = certified_result(scenario, "hybrid", curve=out.curve, message=f"{name} route refined in its corridor ({out.message})",
                 timings={"corridor": out.seconds},
                 metrics={"route": name, "corridor_status": out.status, "qp_iterations": out.iterations,
                          "n_control_points": out.n_control_points},
                 history={"corridor_length": out.history})
    res.timings["certify"] = time.perf_counter() - t1
    return res, out


def _polish_curvature(scenario: Scenario, res: PlanResult, options: HybridOptions, deadline: float | None) -> PlanResult:
    """IPOPT with the curvature bound, warm-started from a corridor curve; the certified result or ``res``."""
    from ..search.refine import refine

    ropts = options.refine
    hs, hg = getattr(scenario, "start_heading", None), getattr(scenario, "goal_heading", None)
    if hs is not None or hg is not None:
        ropts = dataclasses.replace(ropts, start_heading=hs, goal_heading=hg)
    out = refine(scenario, res.curve, ropts, deadline=deadline)
    if out.curve is None or not out.certified:
        res.metrics["curvature_polish"] = f"not certified ({out.message})"
        return res
    t1 = time.perf_counter()
    pol = certified_result(scenario, "hybrid", curve=out.curve,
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
                 description="PSO global search (where it can change the plan), candidate routes (exact tangent "
                             "graph and PSO), corridor "
                             "refinement feasible by construction, certified")
def run_hybrid(scenario: Scenario, options: HybridOptions, *, seed: int, time_limit: float | None = None,
               callback=None) -> PlanResult:
    """Run method ``hybrid`` (see the module docstring) with the PSO seeded by ``seed`` (everything
    after it is deterministic). The PSO runs only where it can change the plan unless
    ``options.global_search == "always"`` (see :class:`~hybridplan.methods.hybrid_options.HybridOptions`).
    Of a ``time_limit`` (seconds) the PSO may use 60 %, and no more than is left; later stages start
    no new iteration after it. ``callback(iteration, best_cost)`` follows the PSO (never called when
    it does not run).
    ``stages["pso"]`` of the result holds the global search's own result (when it ran) and ``stages["refine"]``
    the winning refinement's. The PSO's curve is certified only where the plan depends on it (its
    route is tried, or it is shorter than every certified refinement but not shorter than the
    exact optimum, or nothing else is certified); otherwise its stage is uncertified (never
    feasible) and the metric ``pso_feasible`` is ``None``.
    """
    options = coerce(HybridOptions, options)
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    pso = _PSOStage(scenario, options, seed, time_limit, callback, deadline)
    timings: dict[str, float] = {"certify": 0.0}
    t1 = time.perf_counter()

    def pso_seconds():
        # the search's own time and certificate, wherever they were spent
        return pso.seconds + pso.certify_seconds

    def common():
        # the PSO's certificate is added to the plan's wherever it was needed
        timings["certify"] = certify_candidates + pso.certify_seconds
        if pso.ran:
            timings["pso"] = pso.seconds
        return dict(seed=seed, options=options, stages=pso.stages())

    certify_candidates = 0.0
    before = pso_seconds()
    routes, verdict, why_unreachable, orc, hold, why_not, later = candidate_routes(scenario, pso)
    timings["graph"] = time.perf_counter() - t1 - (pso_seconds() - before)
    if verdict == "unreachable" or why_not:
        # a proof needs no path: the PSO's (colliding) curve is shown only when it ran anyway
        c = common()
        return certified_result(scenario, "hybrid", curve=pso.curve if pso.ran else None,
                                status=Status.INFEASIBLE if verdict == "unreachable" else Status.FAILED,
                                message=why_unreachable if verdict == "unreachable" else why_not,
                                timings=timings, metrics={**pso.metrics(), "route": None},
                                history=pso.history(), **c)

    candidates: list[PlanResult] = []
    queue, names = list(routes), [n for n, _ in routes]
    while queue or later:
        if deadline is not None and time.perf_counter() >= deadline:
            break
        if not queue:
            # the other routes did not settle the plan: now the next later route is wanted (the
            # longer search only as a last resort: no curve is certified yet)
            name, fetch = later.pop(0)
            if name == "exact" and any(r.feasible for r in candidates):
                continue
            t2, before = time.perf_counter(), pso_seconds()
            route, found = fetch()
            timings["graph"] += time.perf_counter() - t2 - (pso_seconds() - before)
            orc = orc if found is None else found
            if route is None:
                continue
            queue.append((name, route))
            names.append(name)
        name, route = queue.pop(0)
        if name.startswith("dubins"):
            cand = _nlp_candidate(scenario, name, route, options, deadline)
            candidates.append(cand)
            if cand.feasible:
                break  # refining the next anchors costs seconds; the first certified one is kept
            continue
        res, _ = _corridor_candidate(scenario, name, route, options, deadline, hold)
        if not res.feasible and scenario.max_curvature is not None and res.certificate is not None \
                and res.certificate.clearance_ok and res.certificate.bounds_ok:
            res = _polish_curvature(scenario, res, options, deadline)
        candidates.append(res)
        # the exact route is the shortest class: once certified, other classes cannot win without
        # a curvature bound
        if res.feasible and name == "exact" and scenario.max_curvature is None:
            break
    certified = [r for r in candidates if r.feasible]
    for k in ("corridor", "nlp_build", "solve"):
        if k in timings or any(k in r.timings for r in candidates):
            timings[k] = timings.get(k, 0.0) + sum(r.timings.get(k, 0.0) for r in candidates)
    certify_candidates = sum(r.timings.get("certify", 0.0) for r in candidates)
    # the PSO's curve can only win when it is shorter, and no feasible curve is shorter than the
    # exact optimum: its certificate is wanted only between the two. A search that never ran is
    # run for this only when the best refinement is more than `route_tolerance` above the optimum
    pso_wins = False
    tol = options.route_tolerance
    far = (orc is not None and orc.solved and tol is not None and certified
           and min(r.length for r in certified) > orc.length * (1.0 + tol))
    if certified and (pso.ran or far):
        below_optimum = orc is not None and orc.solved and pso.length < orc.length * (1.0 - 1e-9)
        pso_wins = pso.length < min(r.length for r in certified) and not below_optimum and pso.result.feasible
    history = pso.history()
    if pso_wins:
        c = common()
        return certified_result(scenario, "hybrid", curve=pso.curve, timings=timings, history=history,
                                message=f"every refined route is longer than the certified PSO path "
                                        f"({min(r.length for r in certified):.6g} > {pso.length:.6g}); "
                                        f"returning the PSO path",
                                metrics={**pso.metrics(), "route": "pso-curve", "ipopt_iterations": 0}, **c)
    if certified:
        best = min(certified, key=lambda r: r.length)
        c = common()
        best.timings = {**timings, **{k: v for k, v in best.timings.items() if k not in timings}}
        best.metrics.update(pso.metrics())
        best.metrics.update({"routes": names, "certified_candidates": len(certified)})
        best.metrics.setdefault("ipopt_iterations", 0)
        best.history = {**history, **best.history}
        best.message = (f"PSO ({pso.search.nit} iterations); " if pso.ran
                        else "PSO not needed (the exact route settles the plan); ") + best.message
        best.seed, best.options = seed, dataclasses.asdict(options)
        best.stages = {**c["stages"], "refine": dataclasses.replace(best, method="corridor", stages={})}
        return best
    if pso.result.feasible:
        why = candidates[0].message if candidates else "no route was refined"
        c = common()
        return certified_result(scenario, "hybrid", curve=pso.curve, timings=timings, history=history,
                                message=f"no refined route was certified ({why}); returning the certified PSO path",
                                metrics={**pso.metrics(), "route": "pso-curve", "ipopt_iterations": 0}, **c)
    if orc is None:
        # a grid past the oracle's work limit: the sampled-constraint NLP on the grid's smooth field,
        # from the lattice route
        return run_nlp_hybrid(scenario, options, seed=seed,
                              time_limit=None if deadline is None else max(deadline - time.perf_counter(), 1e-3),
                              callback=callback)
    if orc.solved and scenario.max_curvature is None:
        from .graph import GraphOptions, run_graph

        g = run_graph(scenario, GraphOptions())
        if g.feasible:
            c = common()
            g.timings = {**timings, "graph": timings["graph"] + g.timings.get("graph", 0.0)}
            g.metrics.update({**pso.metrics(), "route": "exact-polyline", "ipopt_iterations": 0})
            why = candidates[0].message if candidates else "no route was refined"
            g.message = (f"no smooth curve was certified ({why}); returning the certified exact tangent-graph "
                         f"route (segments and arcs, G1, not curvature-continuous)")
            return dataclasses.replace(g, method="hybrid", seed=seed, options=dataclasses.asdict(options),
                                       stages=c["stages"], history=history)
    timed_out = deadline is not None and time.perf_counter() >= deadline
    shown = candidates[0] if candidates else pso.result
    c = common()
    return certified_result(scenario, "hybrid", curve=shown.curve, timings=timings, history=history,
                            status=Status.TIMEOUT if timed_out else None,
                            message=f"no certified path found ({shown.message})",
                            metrics={**pso.metrics(), "route": None, "ipopt_iterations": 0}, **c)
