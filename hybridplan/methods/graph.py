"""Method ``graph``: the exact oracle's own path (tangent segments and arcs) returned as a plan.

On an occupancy grid past the oracle's work limit the longer search
(:func:`hybridplan.search.oracle.patient_shortest_path`) decides whether the world is solved.

A C1 reference: exact length, but its curvature jumps between 0 on segments and 1/r on arcs. The
oracle's segments are tangent to the grown obstacles, i.e. they touch the clearance boundary; the
plan is computed with the clearance grown by a hair (``margin``, default 1e-9 of the world's scale)
so that the exact polyline certificate, which is strict, can accept it.
"""

from __future__ import annotations

import time

from ..certified_result import certified_result
from ..errors import ScenarioError
from ..options import Real, option, options_dataclass
from .registry import register_method
from ..result import PlanResult, Status
from ..scenario import Scenario

__all__ = ["GraphOptions", "run_graph"]


@options_dataclass
class GraphOptions:
    """Options of method ``graph``.

    Attributes
    ----------
    max_angle_step : float, default 0.02
        Largest angle, radians, that one polyline chord spans on an arc (arcs are sampled with
        circumscribed chords, so the polyline stays outside the grown obstacles).
    margin : float or None, default None
        Extra clearance, metres; ``None`` means 1e-9 of the world's scale.
    """

    max_angle_step: float = option(0.02, Real(0.0, 0.5, open_low=True))
    margin: float | None = option(None, Real(0.0, optional=True))


_STATUS = {"unreachable": Status.INFEASIBLE, "start_blocked": Status.INVALID_QUERY, "goal_blocked": Status.INVALID_QUERY}


@register_method("graph", GraphOptions, randomised=False,
                 description="the exact shortest path (tangent graph of grown obstacles): segments and arcs")
def run_graph(scenario: Scenario, options: GraphOptions, *, seed=None, time_limit=None, callback=None) -> PlanResult:
    """Plan with the exact oracle (see :mod:`hybridplan.search.oracle`)."""
    from ..search.oracle import handles_obstacles, patient_shortest_path, sample, shortest_path, supports

    # past the work limit on a grid, the longer search decides (it is cached for the planners)
    if not handles_obstacles(scenario) or (not supports(scenario)
                                           and patient_shortest_path(scenario).status == "work_limit"):
        return certified_result(scenario, "graph", status=Status.FAILED, options=options,
                      message="the exact oracle does not solve this world (its tangent graph passes the work limit)")
    t0 = time.perf_counter()
    x0, y0, x1, y1 = scenario.world.bounds
    margin = options.margin if options.margin is not None else 1e-9 * max(scenario.world.size, abs(x0), abs(y0), abs(x1), abs(y1))
    try:
        grown = scenario.replace(clearance=scenario.clearance + margin)
    except ScenarioError:  # start or goal sits within the hair of the clearance boundary
        grown = scenario
    res = shortest_path(grown, max_angle_step=options.max_angle_step)
    seconds = time.perf_counter() - t0
    if not res.solved:
        return certified_result(scenario, "graph", status=_STATUS.get(res.status, Status.FAILED), message=res.message,
                      timings={"graph": seconds}, options=options)
    path = sample(res, options.max_angle_step, scenario=grown)
    return certified_result(scenario, "graph", path=path, message=res.message, timings={"graph": seconds}, options=options,
                  metrics={"exact_length": res.length, "graph_nodes": res.n_nodes, "graph_edges": res.n_edges})
