"""Seeded generators of "hard" world families, for tests and benchmarks over worlds no planner was tuned on.

Every family is a function ``f(seed, scale=1.0) -> Scenario``: the same seed gives the same
scenario (only ``numpy.random.default_rng(seed)`` is used), and ``scale`` multiplies every
coordinate, radius and the clearance. Every world is a valid scenario (start and goal in the
closed bounds and at least ``clearance`` from every obstacle) and has a path *by construction*
(a corridor kept free, a carved spanning tree, strips left open); the exact oracle confirms it in
``tests/test_families.py``. Worlds are named ``NAME-sSEED`` (``NAME-sSEED-xSCALE`` at another scale).

============================  ======================================================================
family                        what it stresses
============================  ======================================================================
``bounds-endpoints``          start and goal exactly on the bounds (edges and corners), open field
``circles-contact``           clearance 0, the shortest path tangent to circles, circles touching
``rect-passages``             narrow passages between rectangles, rectangles touching
``maze``                      2-20 wall rectangles on a grid, a long winding solution
``slit``                      the only way through is a slit ``2 * clearance + eps`` wide
``dense-clearance``           300 circles in 100 x 100 at clearance 0.2
``dense-1000``                1000 circles in 100 x 100 at clearance 0.2
``nonconvex``                 L, U (pockets) and star polygons, touching the bounds and each other
``mixed-random``              circles and convex / non-convex polygons, world sizes 0.1 to 1000
============================  ======================================================================

A note on touching at clearance 0: the free space is closed (a path may touch an obstacle), so
two obstacles that merely touch, or an obstacle flush with a bound, leave a zero-width gap that a
path may legally slip through (the exact oracle does). The families only let obstacles touch where
such a gap is no shortcut (see each family); walls that must seal overlap instead.

Use :func:`family_scenario` (``family_scenario("maze", 3)``) or the :data:`FAMILIES` registry; in
benchmark suites the sources ``family:NAME[@K]`` and ``families[@K]`` (see
:mod:`hybridplan.bench.sources`).
"""

from __future__ import annotations

from typing import Callable

from ..errors import OptionsError
from ..scenario import Scenario
from ._common import check_scale, check_seed
from ._open import (SLIT_CLEARANCES, SLIT_EPS, bounds_endpoints, circles_contact, dense, dense_1000,
                    dense_clearance, slit, slit_parameters)
from ._shapes import mixed_random, nonconvex
from ._walls import maze, rect_passages

__all__ = [
    "FAMILIES", "family_names", "family_scenario", "family_worlds", "bounds_endpoints", "circles_contact",
    "rect_passages", "maze", "slit", "slit_parameters", "dense", "dense_clearance", "dense_1000", "nonconvex",
    "mixed_random", "SLIT_EPS", "SLIT_CLEARANCES",
]

#: family name -> generator ``f(seed, scale=1.0) -> Scenario``, in a fixed order
FAMILIES: dict[str, Callable[..., Scenario]] = {
    "bounds-endpoints": bounds_endpoints,
    "circles-contact": circles_contact,
    "rect-passages": rect_passages,
    "maze": maze,
    "slit": slit,
    "dense-clearance": dense_clearance,
    "dense-1000": dense_1000,
    "nonconvex": nonconvex,
    "mixed-random": mixed_random,
}


def family_names() -> list[str]:
    """The family names, in registry order."""
    return list(FAMILIES)


def _check_name(name) -> str:
    if not isinstance(name, str) or name not in FAMILIES:
        raise OptionsError("family", f"one of {', '.join(FAMILIES)}", name)
    return name


def family_scenario(name: str, seed: int, scale: float = 1.0) -> Scenario:
    """World ``seed`` of family ``name`` at ``scale``.

    Raises
    ------
    OptionsError
        For an unknown ``family`` name, a ``seed`` that is not an int >= 0, or a ``scale`` that is
        not a finite number > 0 (the error names the argument).
    """
    return FAMILIES[_check_name(name)](check_seed(seed), check_scale(scale))


def family_worlds(name: str, k: int = 20, scale: float = 1.0) -> list[Scenario]:
    """Worlds ``0 .. k-1`` of family ``name``."""
    _check_name(name)
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise OptionsError("k", "an integer >= 1", k)
    return [family_scenario(name, s, scale) for s in range(k)]
