"""Candidate routes for the corridor refinement: free polylines from start to goal.

A *route* is a polyline whose every segment keeps the clearance (contact allowed). Routes come
from the exact tangent-graph oracle (the shortest path, its arcs replaced by coarse circumscribed
polygons, whose edges touch the grown disks from outside), from a certified sample of the global
search's curve (pulled taut), and from the lattice search on occupancy grids. Each is a homotopy
class the refinement can make smooth without leaving it.
"""

from __future__ import annotations

import numpy as np

from ..certify_hull import contact_tolerance
from .lattice import shortcut_polyline
from ..scenario import Scenario

__all__ = ["exact_route", "taut_route", "heading_legs", "dubins_route", "ARC_STEP"]

#: angle (radians) each circumscribed chord of an oracle arc spans in a route
ARC_STEP = 0.4


def exact_route(scenario: Scenario, oracle_result, arc_step: float = ARC_STEP) -> np.ndarray | None:
    """The oracle's shortest path as a route: ``(m, 2)``, or ``None`` when it found none."""
    from .oracle import sample

    if not oracle_result.solved:
        return None
    route = sample(oracle_result, arc_step, scenario)
    return route if len(route) >= 2 else None


def taut_route(scenario: Scenario, path: np.ndarray) -> np.ndarray:
    """A free polyline pulled taut (greedy farthest visible vertex, exact segment clearances)."""
    path = np.asarray(path, dtype=float)
    required = np.full(len(path), scenario.clearance - contact_tolerance(scenario.world))
    return shortcut_polyline(scenario.world, path, required)


def heading_legs(scenario: Scenario, step: float) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """First and last legs along the headings: ``(A, B, why)``.

    ``A = start + l (cos h_s, sin h_s)`` and ``B = goal - l (cos h_g, sin h_g)`` with the largest
    ``l <= step`` (halved down to ``1e-6`` of the world's size) whose leg keeps the clearance and
    the bounds (contact allowed along the leg; its far end strictly valid, since it becomes an end
    of the inner route); ``None`` for a free heading. ``why`` names a heading with no free leg
    (the path cannot leave or arrive along it, as far as that resolution can tell), else ``""``.
    """
    world, tol = scenario.world, contact_tolerance(scenario.world)
    out = []
    for point, h, sign, name in ((scenario.start, getattr(scenario, "start_heading", None), 1.0, "start"),
                                 (scenario.goal, getattr(scenario, "goal_heading", None), -1.0, "goal")):
        if h is None:
            out.append(None)
            continue
        p = np.asarray(point, dtype=float)
        u = sign * np.array([np.cos(h), np.sin(h)])
        length, found = float(step), None
        while length >= 1e-6 * world.size:
            q = p + length * u
            free = bool(world.bounds_margin(q) >= 0)
            if free and world.obstacles:
                free = (float(world.segment_clearance(p, q)) >= scenario.clearance - tol
                        and float(world.clearance(q)) >= scenario.clearance)
            if free:
                found = q
                break
            length *= 0.5
        if found is None:
            return None, None, f"no free leg along the {name} heading"
        out.append(found)
    return out[0], out[1], ""


def _point_at(route: np.ndarray, s: float) -> tuple[np.ndarray, float, int]:
    """The point at arc length ``s`` along ``route``, the direction there, and its segment index."""
    seg = np.linalg.norm(np.diff(route, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    t = 0.0 if seg[k] == 0 else (s - cum[k]) / seg[k]
    d = route[k + 1] - route[k]
    return route[k] + t * d, float(np.arctan2(d[1], d[0])), k


def _free(scenario: Scenario, poly: np.ndarray) -> bool:
    world, tol = scenario.world, contact_tolerance(scenario.world)
    if np.any(world.bounds_margin(poly) < -tol):
        return False
    return not world.obstacles or float(world.segment_clearance(poly[:-1], poly[1:]).min()) >= scenario.clearance - tol


def dubins_route(scenario: Scenario, route: np.ndarray, rho: float,
                 joins: tuple[float, ...] = (3.0, 6.0, 1.5, 10.0)) -> np.ndarray | None:
    """``route`` with its ends replaced by Dubins manoeuvres of radius ``rho`` from the start pose and
    into the goal pose (where headings are set): a free polyline whose ends turn no tighter than
    the robot can, or ``None`` when no tried manoeuvre is free.

    The manoeuvres join the route at arc length ``w`` from its ends, tangentially, for ``w`` in
    ``joins`` times ``rho`` (the first free one wins); arcs are sampled every ``rho / 8``.
    """
    from ..geometry.dubins import dubins_path

    hs, hg = getattr(scenario, "start_heading", None), getattr(scenario, "goal_heading", None)
    route = np.asarray(route, dtype=float)
    total = float(np.sum(np.linalg.norm(np.diff(route, axis=0), axis=1)))
    step = rho / 8.0
    for w in (f * rho for f in joins):
        if (hs is not None) + (hg is not None) == 2 and 2 * w >= total or w >= total:
            direct = dubins_path((*scenario.start, hs if hs is not None else 0.0),
                                 (*scenario.goal, hg if hg is not None else 0.0), rho).sample(step)[:, :2]
            if hs is not None and hg is not None and _free(scenario, direct):
                return direct
            continue
        head, tail = route[:1], route[-1:]
        k0, k1 = 0, len(route) - 1
        if hs is not None:
            p, th, k0 = _point_at(route, w)
            head = dubins_path((*scenario.start, hs), (*p, th), rho).sample(step)[:, :2]
        if hg is not None:
            p, th, k1 = _point_at(route, total - w)
            tail = dubins_path((*p, th), (*scenario.goal, hg), rho).sample(step)[:, :2]
            k1 += 1
        middle = route[k0 + 1 : k1] if k1 > k0 + 1 else route[:0]
        cand = np.vstack([head, middle, tail])
        if _free(scenario, cand):
            return cand
    return None
