"""Homotopy classes of paths among the obstacles: winding signatures, distinct PSO candidates."""

from __future__ import annotations

import numpy as np

from ..geometry.decompose import convex_pieces
from ..scenario import Scenario
from ..world import Circle, Polygon

__all__ = ["homotopy_signature", "distinct_candidates", "representatives"]


def representatives(scenario: Scenario) -> np.ndarray:
    """One interior point per circle or polygon ``(n, 2)``: circle centres, a polygon's first ear
    triangle's centroid (inside even a non-convex polygon).

    Occupancy grids get none: a grid is one obstacle of many connected pieces, and a single
    puncture point would not tell the sides of its walls apart, so homotopy classes are told apart
    by the circles and polygons only.
    """
    pts = []
    for o in scenario.world.obstacles:
        if isinstance(o, Circle):
            pts.append(o.center)
        elif isinstance(o, Polygon):
            pts.append(convex_pieces(o)[0].mean(axis=0))
    return np.asarray(pts, dtype=float).reshape(-1, 2)


def homotopy_signature(path: np.ndarray, scenario: Scenario, reps: np.ndarray | None = None) -> tuple[int, ...]:
    """Integer winding signature of a path relative to the straight line start -> goal.

    For each obstacle's representative point ``c`` the angle the path sweeps around ``c`` minus the
    angle the straight line sweeps is ``2 pi`` times the winding number of the closed loop
    (path, then the line backwards) around ``c``: an integer. Paths with equal signatures are
    homotopic in the plane punctured at the representatives; two paths passing on different sides
    of an obstacle differ in its entry.

    Parameters
    ----------
    path : ndarray (m, 2)
        A polyline from start to goal.
    scenario : Scenario
    reps : ndarray (n_obs, 2), optional
        Precomputed representatives.

    Returns
    -------
    tuple of int, length n_obs
    """
    if reps is None:
        reps = representatives(scenario)
    if not len(reps):
        return ()
    path = np.asarray(path, dtype=float)
    line = np.array([scenario.start, scenario.goal], dtype=float)

    def swept(poly):
        d = poly[None, :, :] - reps[:, None, :]
        ang = np.arctan2(d[..., 1], d[..., 0])
        step = np.diff(ang, axis=1)
        step = (step + np.pi) % (2 * np.pi) - np.pi
        return step.sum(axis=1)

    w = (swept(path) - swept(line)) / (2 * np.pi)
    return tuple(int(v) for v in np.rint(w))


def distinct_candidates(outcome, scenario: Scenario, k: int, n_samples: int = 200) -> list[np.ndarray]:
    """The best point sets of up to ``k`` distinct homotopy classes among the PSO's solutions.

    The global best comes first, then the particles' personal bests in order of cost; a point set
    is kept only if its curve's :func:`homotopy_signature` is new.

    Returns
    -------
    list of ndarray (n_points, 2)
    """
    cands = [np.asarray(outcome.best_points)]
    if k > 1:
        order = np.argsort(outcome.personal_best_costs, kind="stable")
        cands += [np.asarray(outcome.personal_best_points[i]) for i in order]
    reps = representatives(scenario)
    sample = outcome.family.sample_matrix(n_samples)
    seen: set = set()
    out: list[np.ndarray] = []
    for pts in cands:
        sig = homotopy_signature(sample @ pts, scenario, reps)
        if sig in seen:
            continue
        seen.add(sig)
        out.append(pts)
        if len(out) >= k:
            break
    return out


