"""The default method's candidate routes (:func:`candidate_routes`), shortest class first.

The exact tangent-graph route (:mod:`hybridplan.search.oracle`); where the oracle stops at its work
limit on a grid, the lattice route (:func:`hybridplan.search.lattice.grid_search`), and where the
lattice finds no route or its curve is not certified, the exact route of a longer search
(:func:`hybridplan.search.oracle.patient_shortest_path`); the PSO's own route when its curve is
certified and goes round the obstacles another way; with headings, legs along them, and with a
turning radius Dubins manoeuvres joining the poses to the route (:func:`dubins_routes`).
"""

from __future__ import annotations

import numpy as np

from ..scenario import Scenario
from ..search.homotopy import homotopy_signature
from ..search.lattice import grid_search
from ..search.routes import dubins_route, exact_route, heading_legs, taut_route
from .hybrid_nlp import _UNREACHABLE

__all__ = ["candidate_routes", "core_route", "dubins_routes", "patient_route", "pso_route"]


def core_route(scenario: Scenario):
    """The exact route (or the lattice route where the oracle does not solve the world): ``(polyline or
    None, oracle or None, status)``."""
    from ..search.oracle import cached_shortest_path, supports

    if supports(scenario):
        orc = cached_shortest_path(scenario)
        return exact_route(scenario, orc), orc, orc.status
    gs = grid_search(scenario)
    return (np.asarray(gs.path) if gs.solved else None), None, gs.status


def dubins_routes(scenario: Scenario, rho: float, most: int = 3):
    """Routes for headings with a turning radius (``candidate_routes``' tuple): the exact (or lattice) route
    between anchors a straight leg of ``0, rho, 2 rho`` along each heading away from the start and
    goal, its ends joined to the poses by Dubins manoeuvres; up to ``most`` distinct free ones, for
    the IPOPT refinement to try in turn (a docking or parking pose wants a straight final leg, an
    open field none)."""
    base = scenario.replace(start_heading=None, goal_heading=None)
    core, orc, verdict = core_route(base)
    if verdict == "unreachable":
        return [], verdict, _UNREACHABLE[orc is not None], orc, (False, False), "", []
    routes: list[tuple[str, np.ndarray]] = []
    for leg in (0.0, 1.0, 2.0):
        if leg == 0.0:
            inner, pre, post = base, [], []
        else:
            a, b, why = heading_legs(scenario, leg * rho)
            if why:
                continue
            changes = {"start_heading": None, "goal_heading": None}
            pre, post = [], []
            if a is not None:
                changes["start"], pre = tuple(a), [np.asarray(scenario.start, dtype=float)]
            if b is not None:
                changes["goal"], post = tuple(b), [np.asarray(scenario.goal, dtype=float)]
            inner = base.replace(**changes)
            inner = inner.replace(start_heading=scenario.start_heading if a is not None else None,
                                  goal_heading=scenario.goal_heading if b is not None else None)
        mid, _, status = (core, orc, verdict) if leg == 0.0 else core_route(inner.replace(start_heading=None,
                                                                                          goal_heading=None))
        if mid is None:
            continue
        joined = dubins_route(inner, mid, rho)
        if joined is not None:
            routes.append((f"dubins-leg{int(leg)}", np.vstack(pre + [joined] + post)))
        if len(routes) >= most:
            break
    why_not = "" if routes else ("no free Dubins manoeuvre joins the headings to the route "
                                 "(not a proof: the route's class may be the wrong one)")
    return routes, verdict, "", orc, (False, False), why_not, []


def pso_route(scenario: Scenario, pso, exact: np.ndarray | None) -> np.ndarray | None:
    """The PSO's own route when its curve is certified and goes round the obstacles another way."""
    if not pso.result.feasible:
        return None
    route = taut_route(scenario, pso.result.path)
    if exact is None or homotopy_signature(route, scenario) != homotopy_signature(exact, scenario):
        return route
    return None


def candidate_routes(scenario: Scenario, pso):
    """Candidate routes, shortest class first: ``(routes, verdict, why_unreachable, oracle, hold, why_not,
    later)``; ``later`` lists the routes to try after the others, in turn, each asked for only when
    the routes before it do not settle the plan: pairs ``(name, fetch)``, ``fetch()`` giving
    ``(route or None, oracle or None)``. They are the PSO's route (its curve is certified only then;
    when there is no other route it is asked for here) and, where the oracle stopped at its work
    limit and the lattice route stands in for the exact one, the exact route of a longer search
    (:func:`~hybridplan.search.oracle.patient_shortest_path`, which also gives the oracle), wanted
    only while no curve is certified.

    With headings each route starts (ends) with a short leg along the heading
    (:func:`~hybridplan.search.routes.heading_legs`) and the exact or lattice route runs between
    the legs' ends; ``hold`` says which end tangents the refinement must keep.
    """
    from ..search.oracle import cached_shortest_path, handles_obstacles, supports

    hs, hg = getattr(scenario, "start_heading", None), getattr(scenario, "goal_heading", None)
    inner, pre, post, hold = scenario, [], [], (False, False)
    kmax = scenario.max_curvature
    if (hs is not None or hg is not None) and kmax is not None:
        return dubins_routes(scenario, 1.0 / kmax)
    if hs is not None or hg is not None:
        step = 0.02 * scenario.world.size
        a, b, why = heading_legs(scenario, step)
        if why:
            return [], None, "", None, hold, f"{why}: the path cannot leave or arrive as required", []
        changes = {"start_heading": None, "goal_heading": None}
        if a is not None:
            changes["start"], pre = tuple(a), [np.asarray(scenario.start, dtype=float)]
        if b is not None:
            changes["goal"], post = tuple(b), [np.asarray(scenario.goal, dtype=float)]
        inner = scenario.replace(**changes)
        hold = (a is not None, b is not None)

    def legs(core):
        return np.vstack(pre + [core] + post) if core is not None else None

    routes: list[tuple[str, np.ndarray]] = []
    if supports(scenario):
        orc = cached_shortest_path(scenario)
        verdict, why_unreachable = orc.status, "the exact oracle proves the goal unreachable"
        core = exact_route(inner, orc if inner is scenario else cached_shortest_path(inner))
        exact = legs(core)
        if exact is not None:
            routes.append(("exact", exact))
    else:
        orc = None
        gs = grid_search(scenario)
        verdict = gs.status
        why_unreachable = ("the grid search proves the goal unreachable (start and goal are separated even in its "
                           "over-approximation of the free space)")
        exact = None
        gi = gs if inner is scenario else grid_search(inner)
        if gi.solved:
            routes.append(("lattice", legs(np.asarray(gi.path))))
        elif verdict != "unreachable" and handles_obstacles(scenario):
            # the oracle stopped at its work limit and the lattice found no route (a passage
            # narrower than its margins): rather than fail, the oracle searches again, longer
            found, route = patient_route(scenario, inner, legs)
            if found is not None:
                orc, verdict, why_unreachable = found, found.status, "the exact oracle proves the goal unreachable"
                if route is not None:
                    routes.append(("exact", route))
    later = []
    if inner is scenario:
        later.append(("pso", lambda: (pso_route(scenario, pso, exact), None)))
    if orc is None and routes and handles_obstacles(scenario):
        # where the lattice route's curve is not certified: the longer search's exact route
        later.append(("exact", lambda: patient_route(scenario, inner, legs)[::-1]))
    if later and not routes and verdict != "unreachable":
        route = later.pop(0)[1]()[0]
        if route is not None:
            routes.append(("pso", route))
    why_not = ("" if routes or verdict == "unreachable" else
               "no route along the headings was found" if inner is not scenario else
               "no route was found: the exact oracle stopped at its work limit, and neither the lattice search nor "
               "the PSO found one" if orc is None else f"no route was found (the exact oracle: {orc.message})")
    return routes, verdict, why_unreachable, orc, hold, why_not, later


def patient_route(scenario: Scenario, inner: Scenario, legs):
    """The oracle of a longer search (:func:`~hybridplan.search.oracle.patient_shortest_path`) and
    its exact route with the heading legs: ``(oracle, route or None)``, ``(None, None)`` where it
    stopped at its work limit too."""
    from ..search.oracle import patient_shortest_path

    found = patient_shortest_path(scenario)
    if found.status == "work_limit":
        return None, None
    core = exact_route(inner, found if inner is scenario else patient_shortest_path(inner))
    return found, legs(core)
