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
from ..grid_search import shortcut_polyline
from ..scenario import Scenario

__all__ = ["exact_route", "taut_route", "ARC_STEP"]

#: angle (radians) each circumscribed chord of an oracle arc spans in a route
ARC_STEP = 0.4


def exact_route(scenario: Scenario, oracle_result, arc_step: float = ARC_STEP) -> np.ndarray | None:
    """The oracle's shortest path as a route: ``(m, 2)``, or ``None`` when it found none."""
    from ..oracle import sample

    if not oracle_result.solved:
        return None
    route = sample(oracle_result, arc_step, scenario)
    return route if len(route) >= 2 else None


def taut_route(scenario: Scenario, path: np.ndarray) -> np.ndarray:
    """A free polyline pulled taut (greedy farthest visible vertex, exact segment clearances)."""
    path = np.asarray(path, dtype=float)
    required = np.full(len(path), scenario.clearance - contact_tolerance(scenario.world))
    return shortcut_polyline(scenario.world, path, required)
