"""Shared helpers of the world families: argument checks, shapes, distance tests and scaling.

Generators build every world at a unit scale as plain scenario dicts (``formats.md``), then
:func:`build` multiplies every coordinate, radius and the clearance by ``scale`` and validates the
result with :meth:`hybridplan.scenario.Scenario.from_dict`.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

import numpy as np

from ..errors import OptionsError
from ..scenario import Scenario
from ..world import Circle, Polygon

Obstacle = dict
Point = tuple[float, float]


# -- arguments ---------------------------------------------------------------------------------
def check_seed(seed: Any) -> int:
    """``seed`` as an int >= 0, else :class:`OptionsError` naming ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise OptionsError("seed", "an integer >= 0", seed)
    return int(seed)


def check_scale(scale: Any) -> float:
    """``scale`` as a finite float > 0, else :class:`OptionsError` naming ``scale``."""
    if isinstance(scale, bool) or not isinstance(scale, (int, float, np.integer, np.floating)):
        raise OptionsError("scale", "a finite number > 0", scale)
    s = float(scale)
    if not math.isfinite(s) or s <= 0:
        raise OptionsError("scale", "a finite number > 0", scale)
    return s


def check_fraction(value: Any, key: str, low: float, high: float) -> float:
    """A float in ``[low, high]`` (an option given as a fraction of the world size)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise OptionsError(key, f"a number in [{low:g}, {high:g}]", value)
    v = float(value)
    if not (math.isfinite(v) and low <= v <= high):
        raise OptionsError(key, f"a number in [{low:g}, {high:g}]", value)
    return v


def world_name(family: str, seed: int, scale: float) -> str:
    """``maze-s3`` at scale 1, ``maze-s3-x0.001`` otherwise."""
    return f"{family}-s{seed}" if scale == 1.0 else f"{family}-s{seed}-x{scale:g}"


# -- shapes (unit-scale dicts) ---------------------------------------------------------------
def circle(cx: float, cy: float, r: float) -> Obstacle:
    return {"type": "circle", "center": [float(cx), float(cy)], "radius": float(r)}


def polygon(vertices: Iterable[Sequence[float]]) -> Obstacle:
    return {"type": "polygon", "vertices": [[float(x), float(y)] for x, y in vertices]}


def rect(x0: float, y0: float, x1: float, y1: float) -> Obstacle:
    """Axis-aligned rectangle ``[x0, x1] x [y0, y1]`` (4 vertices, counter-clockwise)."""
    return polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def transform(vertices: np.ndarray, angle: float, center: Sequence[float]) -> np.ndarray:
    """Rotate ``vertices`` (n, 2) by ``angle`` about the origin, then translate by ``center``."""
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(vertices, float) @ rot.T + np.asarray(center, float)


def shape(obstacle: Obstacle):
    """The :mod:`hybridplan.world` object of an obstacle dict (for distance tests)."""
    if obstacle["type"] == "circle":
        return Circle(tuple(obstacle["center"]), obstacle["radius"])
    return Polygon(tuple(tuple(v) for v in obstacle["vertices"]))


def polyline_distance(obstacle: Obstacle, points: Sequence[Point]) -> float:
    """Exact signed distance from a polyline (or a single point) to an obstacle."""
    pts = np.asarray(points, float).reshape(-1, 2)
    sh = shape(obstacle)
    if len(pts) == 1:
        return float(sh.signed_distance(pts[0]))
    return float(np.min(sh.segment_distance(pts[:-1], pts[1:])))


def inside(obstacle: Obstacle, box: Sequence[float]) -> bool:
    """Whether an obstacle lies inside the closed box ``(x0, y0, x1, y1)``."""
    x0, y0, x1, y1 = box
    if obstacle["type"] == "circle":
        (cx, cy), r = obstacle["center"], obstacle["radius"]
        return x0 <= cx - r and cx + r <= x1 and y0 <= cy - r and cy + r <= y1
    v = np.asarray(obstacle["vertices"], float)
    return bool(v[:, 0].min() >= x0 and v[:, 0].max() <= x1 and v[:, 1].min() >= y0 and v[:, 1].max() <= y1)


def lshape(a: float, b: float, t1: float, t2: float) -> np.ndarray:
    """An L: ``[0, a] x [0, t1]`` joined with ``[0, t2] x [0, b]`` (corner at the origin)."""
    return np.array([(0, 0), (a, 0), (a, t1), (t2, t1), (t2, b), (0, b)], float)


def ushape(w: float, h: float, t: float) -> np.ndarray:
    """A U open upwards: outer ``[0, w] x [0, h]``, walls ``t`` thick."""
    return np.array([(0, 0), (w, 0), (w, h), (w - t, h), (w - t, t), (t, t), (t, h), (0, h)], float)


def star(rng: np.random.Generator, points: int, outer: float, inner: float) -> np.ndarray:
    """A star with ``points`` tips, centred at the origin (simple, star-shaped)."""
    k = 2 * points
    ang = (np.arange(k) + rng.uniform(-0.2, 0.2, k)) * (2 * math.pi / k)
    rad = np.where(np.arange(k) % 2 == 0, outer, inner) * rng.uniform(0.85, 1.0, k)
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)


def convex(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    """A convex polygon: ``n`` points on a circle at sorted random angles at least 0.3 rad apart."""
    while True:
        ang = np.sort(rng.uniform(0, 2 * math.pi, n))
        gaps = np.diff(np.append(ang, ang[0] + 2 * math.pi))
        if gaps.min() >= 0.3 and gaps.max() < math.pi:
            return np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1)


def blob(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    """A non-convex star-shaped polygon: ``n`` vertices at sorted angles, radii 0.3-1 of ``radius``."""
    ang = np.sort((np.arange(n) + rng.uniform(-0.3, 0.3, n)) * (2 * math.pi / n))
    rad = radius * rng.uniform(0.3, 1.0, n)
    rad[::2] = np.maximum(rad[::2], 0.8 * radius)
    rad[1::2] = np.minimum(rad[1::2], 0.55 * radius)
    return np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)


# -- building --------------------------------------------------------------------------------
def _scaled(value: Any, s: float) -> Any:
    if isinstance(value, list):
        return [_scaled(v, s) for v in value]
    return float(value) * s


def build(name: str, bounds: Sequence[float], start: Point, goal: Point, obstacles: list[Obstacle],
          clearance: float, scale: float) -> Scenario:
    """Scale a unit-scale world by ``scale`` and validate it as a :class:`Scenario`."""
    obs = []
    for o in obstacles:
        if o["type"] == "circle":
            obs.append({"type": "circle", "center": _scaled(o["center"], scale), "radius": float(o["radius"]) * scale})
        else:
            obs.append({"type": "polygon", "vertices": _scaled(o["vertices"], scale)})
    data = {
        "name": name,
        "bounds": _scaled(list(bounds), scale),
        "start": _scaled(list(start), scale),
        "goal": _scaled(list(goal), scale),
        "obstacles": obs,
        "clearance": float(clearance) * scale,
        "max_curvature": None,
    }
    return Scenario.from_dict(data)


def far_from(obstacle: Obstacle, lines: Sequence[Sequence[Point]], margin: float) -> bool:
    """Whether ``obstacle`` keeps at least ``margin`` from every polyline in ``lines``."""
    return all(polyline_distance(obstacle, line) >= margin for line in lines)


def place(rng: np.random.Generator, make, accept, tries: int = 200):
    """Draw ``make(rng)`` until ``accept(obstacle)``; ``None`` after ``tries`` draws."""
    for _ in range(tries):
        o = make(rng)
        if o is not None and accept(o):
            return o
    return None
