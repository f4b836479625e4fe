"""Methods ``refine`` and ``graph+refine``, built on :func:`hybridplan.search.refine.refine`.

``refine``
    Refinement of a user-supplied curve (or of the straight line start -> goal).
``graph+refine``
    Refinement of the exact oracle's shortest path (:mod:`hybridplan.search.oracle`): a spline fitted to
    the polyline of tangent segments and arcs, then smoothed and certified. With a curvature bound
    this is the oracle's homotopy class made drivable. On worlds the oracle does not solve (an
    occupancy grid whose tangent graph passes the oracle's work limit, e.g. speckle noise) the
    lattice search of :mod:`hybridplan.search.lattice` gives the path instead (a warm start, not an
    optimum).

The default method ``hybrid`` lives in :mod:`hybridplan.methods.hybrid`, its options in
:mod:`hybridplan.methods.hybrid_options` and its IPOPT fallback in :mod:`hybridplan.methods.hybrid_nlp`; their
names are re-exported here for existing callers.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..certified_result import certified_result
from ..curves import BSplineCurve
from .hybrid_nlp import _oracle_verdict, _refine_result, run_nlp_hybrid
from .hybrid_options import PSO_TIME_SHARE, GraphRefineOptions, HybridOptions, RefineMethodOptions
from ..options import coerce
from .registry import register_method
from ..result import PlanResult, Status
from ..scenario import Scenario
from ..search.homotopy import distinct_candidates, homotopy_signature
from ..search.refine import refine

__all__ = [
    "HybridOptions",
    "RefineMethodOptions",
    "GraphRefineOptions",
    "PSO_TIME_SHARE",
    "run_nlp_hybrid",
    "run_refine",
    "run_graph_refine",
    "homotopy_signature",
    "distinct_candidates",
]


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
    options = coerce(RefineMethodOptions, options)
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

    On worlds the oracle does not solve (:func:`hybridplan.search.oracle.supports`: a grid past its
    work limit) the shortcut lattice path of
    :func:`hybridplan.search.lattice.grid_search` is refined instead; ``INFEASIBLE`` only when that
    search proves the goal unreachable, ``FAILED`` when it merely finds no path on its lattice.

    Parameters
    ----------
    scenario : Scenario
    options : GraphRefineOptions
    seed, callback : None
        Unused.
    time_limit : float, optional
    """
    options = coerce(GraphRefineOptions, options)
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    try:
        from ..search.oracle import shortest_path, supports
    except ImportError:
        return certified_result(scenario, "graph+refine", status=Status.FAILED, message="the oracle is not available",
                      options=options)
    if not supports(scenario):
        return _grid_graph_refine(scenario, options, t0, deadline)
    orc = shortest_path(scenario)
    t_graph = time.perf_counter() - t0
    if orc.status != "solved":
        status = Status.INFEASIBLE if orc.status == "unreachable" else Status.INVALID_QUERY
        return certified_result(scenario, "graph+refine", status=status, message=f"oracle: {orc.message}",
                      timings={"graph": t_graph}, options=options)
    graph_res = certified_result(scenario, "graph", path=orc.path, message=orc.message, timings={"graph": t_graph})
    out = refine(scenario, np.asarray(orc.path), options.refine, deadline=deadline)
    status = Status.TIMEOUT if (not out.certified and deadline is not None and time.perf_counter() >= deadline) else None
    res = _refine_result(scenario, "graph+refine", out, options, extra_timings={"graph": t_graph}, status=status,
                         message=f"oracle path ({orc.length:.6g}) refined: {out.message}")
    res.metrics["graph_length"] = orc.length
    res.stages = {"graph": graph_res}
    return res


def _grid_graph_refine(scenario: Scenario, options: GraphRefineOptions, t0: float, deadline: float | None) -> PlanResult:
    """``graph+refine`` on a world the oracle does not solve: the grid search's path, refined."""
    from ..search.lattice import grid_search

    gs = grid_search(scenario)
    t_graph = time.perf_counter() - t0
    metrics = {"graph_cell_size": gs.cell_size, "graph_margin": gs.margin, "graph_nodes": gs.n_nodes}
    if not gs.solved:
        status = Status.INFEASIBLE if gs.status == "unreachable" else Status.FAILED
        return certified_result(scenario, "graph+refine", status=status, message=f"grid search: {gs.message}",
                      timings={"graph": t_graph}, options=options, metrics=metrics)
    graph_res = certified_result(scenario, "graph", path=gs.path, message=gs.message, timings={"graph": t_graph})
    out = refine(scenario, np.asarray(gs.path), options.refine, deadline=deadline)
    status = Status.TIMEOUT if (not out.certified and deadline is not None and time.perf_counter() >= deadline) else None
    res = _refine_result(scenario, "graph+refine", out, options, extra_timings={"graph": t_graph}, status=status,
                         message=f"grid-search path ({gs.length:.6g}, a warm start, not an optimum) refined: {out.message}")
    res.metrics.update(metrics)
    res.metrics["graph_length"] = gs.length
    res.stages = {"graph": graph_res}
    return res
