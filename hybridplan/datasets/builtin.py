"""Built-in scenarios (JSON files shipped in ``hybridplan/scenarios``) and a seeded random-world generator."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

import numpy as np

from ..errors import OptionsError, ScenarioError
from ..options import Int
from ..scenario import Scenario
from ..world import Circle, World

__all__ = ["builtin_names", "load_builtin", "builtin_json", "random_scenario"]


def _files():
    return resources.files("hybridplan") / "scenarios"


@lru_cache(maxsize=1)
def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenarios, sorted."""
    return tuple(sorted(p.name[:-5] for p in _files().iterdir() if p.name.endswith(".json")))


def builtin_json(name: str) -> str:
    """The scenario JSON text of a built-in."""
    if name not in builtin_names():
        raise ScenarioError("scenario", f"one of the built-ins {list(builtin_names())}", name)
    return (_files() / f"{name}.json").read_text()


@lru_cache(maxsize=None)
def load_builtin(name: str) -> Scenario:
    """A built-in scenario by name (see :func:`builtin_names`)."""
    import json

    return Scenario.from_dict(json.loads(builtin_json(name)))


def random_scenario(
    n_circles: int,
    *,
    seed: int,
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 100.0, 100.0),
    radius_range: tuple[float, float] = (0.5, 2.0),
    clearance: float = 0.0,
    start: tuple[float, float] | None = None,
    goal: tuple[float, float] | None = None,
    max_curvature: float | None = None,
    name: str | None = None,
) -> Scenario:
    """A seeded random world of ``n_circles`` circles with start and goal kept free.

    Circles are drawn uniformly inside the bounds with radii uniform in ``radius_range``; a circle
    whose centre comes within its radius plus ``clearance`` plus 1 % of the world's diagonal of the
    start or the goal is drawn again, so both ends are valid (circles may overlap each other, and
    the goal may be walled off in dense worlds). Start and goal default to 5 % inside opposite corners.
    """
    Int(0)(n_circles, "n_circles")
    lo, hi = radius_range
    if not (0 < lo <= hi):
        raise OptionsError("radius_range", "0 < low <= high", radius_range)
    x0, y0, x1, y1 = bounds
    w, h = x1 - x0, y1 - y0
    start = start if start is not None else (x0 + 0.05 * w, y0 + 0.05 * h)
    goal = goal if goal is not None else (x1 - 0.05 * w, y1 - 0.05 * h)
    ends = np.array([start, goal], dtype=float)
    keep = 0.01 * float(np.hypot(w, h))
    rng = np.random.default_rng(seed)
    circles: list[Circle] = []
    attempts = 0
    while len(circles) < n_circles:
        attempts += 1
        if attempts > 1000 * (n_circles + 1):
            raise OptionsError("n_circles", "a number of circles that fits beside start and goal", n_circles)
        c = rng.uniform([x0, y0], [x1, y1])
        r = rng.uniform(lo, hi)
        if np.min(np.linalg.norm(ends - c, axis=1)) < r + clearance + keep:
            continue
        circles.append(Circle((float(c[0]), float(c[1])), float(r)))
    return Scenario(
        name=name or f"random-{n_circles}-s{seed}",
        world=World(tuple(float(b) for b in bounds), tuple(circles)),
        start=tuple(start),
        goal=tuple(goal),
        clearance=clearance,
        max_curvature=max_curvature,
    )
