"""World datasets: seeded generators of hard world families (:mod:`hybridplan.datasets.families`).

::

    from hybridplan.datasets import FAMILIES, family_scenario
    sc = family_scenario("slit", seed=3, scale=1e-3)
"""

from .families import (FAMILIES, SLIT_CLEARANCES, SLIT_EPS, bounds_endpoints, circles_contact, dense, dense_1000,
                       dense_clearance, family_names, family_scenario, family_worlds, maze, mixed_random, nonconvex,
                       rect_passages, slit, slit_parameters)

__all__ = [
    "FAMILIES", "family_names", "family_scenario", "family_worlds", "bounds_endpoints", "circles_contact",
    "rect_passages", "maze", "slit", "slit_parameters", "dense", "dense_clearance", "dense_1000", "nonconvex",
    "mixed_random", "SLIT_EPS", "SLIT_CLEARANCES",
]
