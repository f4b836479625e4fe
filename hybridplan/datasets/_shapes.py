"""Families of general polygons: ``nonconvex`` and ``mixed-random``."""

from __future__ import annotations

import math

import numpy as np

from ._common import (blob, build, check_scale, check_seed, circle, convex, far_from, lshape, place, polygon,
                      shape, star, transform, ushape, world_name)


def _mirror(v: np.ndarray, W: float, H: float, corner: int) -> np.ndarray:
    """Map a shape drawn at the bottom-left corner to ``corner`` (0 bl, 1 br, 2 tr, 3 tl)."""
    v = np.array(v, float)
    if corner in (1, 2):
        v[:, 0] = W - v[:, 0]
    if corner in (2, 3):
        v[:, 1] = H - v[:, 1]
    return v


def _random_shape(g, kind: str, size: float, center) -> np.ndarray:
    if kind == "L":
        a, b = size * g.uniform(0.8, 1.2, 2)
        v = lshape(a, b, g.uniform(0.25, 0.5) * b, g.uniform(0.25, 0.5) * a) - [a / 2, b / 2]
    elif kind == "U":
        w, h = size * g.uniform(0.8, 1.3, 2)
        v = ushape(w, h, g.uniform(0.15, 0.3) * min(w, h)) - [w / 2, h / 2]
    elif kind == "star":
        outer = 0.6 * size
        v = star(g, int(g.integers(5, 8)), outer, g.uniform(0.35, 0.6) * outer)
    elif kind == "convex":
        v = convex(g, int(g.integers(3, 8)), 0.5 * size)
    else:  # "blob": non-convex, star-shaped
        v = blob(g, int(g.integers(6, 11)), 0.6 * size)
    return transform(v, g.uniform(0.0, 2.0 * math.pi), center)


def _touching_circle(g, poly: dict, m: float):
    """A circle touching ``poly`` at one vertex (along the vertex's direction from the centroid)."""
    v = np.asarray(poly["vertices"], float)
    centroid = v.mean(axis=0)
    k = int(np.argmax(np.linalg.norm(v - centroid, axis=1)))  # the farthest vertex is convex
    u = (v[k] - centroid) / np.linalg.norm(v[k] - centroid)
    r = float(g.uniform(0.03, 0.06)) * m
    c = v[k] + r * u
    if float(shape(poly).signed_distance(c)) < r * (1 - 1e-12):
        return None  # another part of the polygon is nearer than the vertex
    return circle(c[0], c[1], r)


def nonconvex(seed: int, scale: float = 1.0):
    """L, U and star-shaped non-convex polygons, plus circles.

    A 10 x H box (H in 6-10), start near the left side, goal near the right side, and a corridor
    (start, a waypoint in the middle, goal) kept ``clearance + 0.3`` free so a path exists. 1-2
    corners hold an L flush with both bounds (sometimes with a rectangle touching it inside its
    notch); 3-7 Ls, Us (pockets) and stars at random rotations; 2-5 circles. With a positive
    clearance a U also stands flush on the bottom or top bound and circles touch star tips (at
    clearance 0 only the corner pieces touch, where no zero-width shortcut can open). Clearance 0
    (half the worlds), 0.05 or 0.2.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    rng = np.random.default_rng(seed)
    W, H = 10.0, float(rng.uniform(6.0, 10.0))
    m = min(W, H)
    c = float(rng.choice([0.0, 0.0, 0.005, 0.02])) * W
    start = (float(rng.uniform(0.03, 0.08)) * W, float(rng.uniform(0.25, 0.75)) * H)
    goal = (float(rng.uniform(0.92, 0.97)) * W, float(rng.uniform(0.25, 0.75)) * H)
    way = (float(rng.uniform(0.4, 0.6)) * W, float(rng.uniform(0.2, 0.8)) * H)
    lines = [[start, way, goal]]
    margin = c + 0.03 * W
    obstacles: list[dict] = []

    def add(o):
        if o is not None and far_from(o, lines, margin):
            obstacles.append(o)
            return True
        return False

    for corner in rng.choice(4, int(rng.integers(1, 3)), replace=False):
        a, b = float(rng.uniform(0.12, 0.25)) * W, float(rng.uniform(0.15, 0.3)) * H
        t1, t2 = float(rng.uniform(0.25, 0.5)) * b, float(rng.uniform(0.25, 0.5)) * a
        if add(polygon(_mirror(lshape(a, b, t1, t2), W, H, int(corner)))) and rng.uniform() < 0.5:
            fx, fy = t2 + float(rng.uniform(0.3, 0.8)) * (a - t2), t1 + float(rng.uniform(0.3, 0.8)) * (b - t1)
            add(polygon(_mirror(np.array([(t2, t1), (fx, t1), (fx, fy), (t2, fy)]), W, H, int(corner))))
    stars = []
    for _ in range(int(rng.integers(3, 8))):
        kind = ("L", "U", "star")[int(rng.integers(3))]
        size = float(rng.uniform(0.1, 0.22)) * m
        o = place(rng, lambda g: polygon(_random_shape(g, kind, size, g.uniform([0, 0], [W, H]))),
                  lambda o: far_from(o, lines, margin), tries=100)
        if o is not None:
            obstacles.append(o)
            if kind == "star":
                stars.append(o)
    if c > 0:
        w, h = float(rng.uniform(0.1, 0.2)) * m, float(rng.uniform(0.1, 0.2)) * m
        x = float(rng.uniform(0.2 * W, 0.8 * W - w))
        v = ushape(w, h, 0.25 * min(w, h)) + [x, 0.0]
        add(polygon(v if rng.uniform() < 0.5 else _mirror(v, W, H, 3)))  # on the bottom or top bound
        for s in stars:
            add(_touching_circle(rng, s, m))
    for _ in range(int(rng.integers(2, 6))):
        o = place(rng, lambda g: circle(*g.uniform([0, 0], [W, H]), g.uniform(0.03, 0.07) * m),
                  lambda o: far_from(o, lines, margin), tries=100)
        if o is not None:
            obstacles.append(o)
    return build(world_name("nonconvex", seed, scale), (0.0, 0.0, W, H), start, goal, obstacles, c, scale)


def mixed_random(seed: int, scale: float = 1.0):
    """Random worlds of circles and convex and non-convex polygons, world sizes 0.1 to 1000.

    Width ``s = 10 ** U(-1, 3)``, height 0.5-1 s, origin drawn in ``[-s, s]^2``; clearance 0,
    0.002, 0.01 or 0.03 s; 5-30 obstacles (circles, convex polygons, non-convex blobs, Ls and
    stars, 0.04-0.16 s across, some crossing the bounds) kept ``clearance + 0.01 s`` off a random
    corridor from start (near the left side) through two waypoints to goal (near the right side),
    so a path exists.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    rng = np.random.default_rng(seed)
    s = float(10.0 ** rng.uniform(-1.0, 3.0))
    W, H = s, s * float(rng.uniform(0.5, 1.0))
    x0, y0 = (float(v) for v in rng.uniform(-1.0, 1.0, 2) * s)
    c = float(rng.choice([0.0, 0.002, 0.01, 0.03])) * s
    start = (x0 + float(rng.uniform(0.02, 0.1)) * W, y0 + float(rng.uniform(0.1, 0.9)) * H)
    goal = (x0 + float(rng.uniform(0.9, 0.98)) * W, y0 + float(rng.uniform(0.1, 0.9)) * H)
    way = [(x0 + float(rng.uniform(0.28, 0.38)) * W, y0 + float(rng.uniform(0.1, 0.9)) * H),
           (x0 + float(rng.uniform(0.62, 0.72)) * W, y0 + float(rng.uniform(0.1, 0.9)) * H)]
    lines = [[start, *way, goal]]
    margin = c + 0.01 * s
    kinds = ("circle", "convex", "blob", "L", "star")

    def make(g):
        kind = kinds[int(g.integers(len(kinds)))]
        size = float(g.uniform(0.04, 0.16)) * s
        centre = g.uniform([x0, y0], [x0 + W, y0 + H])
        if kind == "circle":
            return circle(centre[0], centre[1], size / 2)
        return polygon(_random_shape(g, kind, size, centre))

    obstacles = []
    for _ in range(int(rng.integers(5, 31))):
        o = place(rng, make, lambda o: far_from(o, lines, margin), tries=100)
        if o is not None:
            obstacles.append(o)
    return build(world_name("mixed-random", seed, scale), (x0, y0, x0 + W, y0 + H), start, goal, obstacles, c,
                 scale)


__all__ = ["nonconvex", "mixed_random"]
