"""Families with circles and open fields: ``bounds-endpoints``, ``circles-contact``, ``slit``, ``dense-*``."""

from __future__ import annotations

import math

import numpy as np

from ..errors import OptionsError
from ._common import (build, check_fraction, check_scale, check_seed, circle, far_from, inside, place, rect,
                      world_name)

#: the slit's extra width over ``2 * clearance``, as fractions of the world size (bounds' diagonal)
SLIT_EPS: tuple[float, ...] = (0.04, 1e-2, 1e-3, 1e-4)
#: clearances of the slit family, as fractions of the world size
SLIT_CLEARANCES: tuple[float, ...] = (0.0, 0.002, 0.01)


def bounds_endpoints(seed: int, scale: float = 1.0):
    """Start and goal exactly on the bounds (edges and corners) of an open field.

    A 10 x H box (H in 4-16, origin drawn in [-10, 10]^2); start and goal on the boundary: two
    corners, a corner and an edge point, points on opposite edges or on the same edge (then the
    shortest path runs along the boundary). 0-6 circles and rectangles kept at least
    ``clearance + 0.05 * min(W, H)`` from the straight segment, so it is the optimum. Clearance
    0 (half the worlds) or 0.001-0.05 of the width.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    rng = np.random.default_rng(seed)
    W, H = 10.0, float(rng.uniform(4.0, 16.0))
    x0, y0 = (float(v) for v in rng.uniform(-10.0, 10.0, 2))
    x1, y1 = x0 + W, y0 + H
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]

    def edge(side: int, t: float):
        return [(x0 + t * W, y0), (x1, y0 + t * H), (x1 - t * W, y1), (x0, y1 - t * H)][side]

    kind = int(rng.integers(4))
    if kind == 0:  # two corners (adjacent: along an edge; opposite: the diagonal)
        i, j = rng.choice(4, 2, replace=False)
        start, goal = corners[i], corners[j]
    elif kind == 1:  # a corner and a point on an edge
        start = corners[int(rng.integers(4))]
        goal = edge(int(rng.integers(4)), float(rng.uniform(0.2, 0.8)))
    elif kind == 2:  # opposite edges
        side = int(rng.integers(4))
        start, goal = edge(side, float(rng.uniform(0.05, 0.95))), edge((side + 2) % 4, float(rng.uniform(0.05, 0.95)))
    else:  # the same edge: the path lies on the boundary
        side = int(rng.integers(4))
        t = np.sort(rng.uniform(0.0, 1.0, 2))
        if t[1] - t[0] < 0.3:
            t = np.array([0.1, 0.9]) if t[0] < 0.5 else np.array([0.0, 0.75])
        start, goal = edge(side, float(t[0])), edge(side, float(t[1]))
    if rng.uniform() < 0.5:
        start, goal = goal, start
    clearance = 0.0 if rng.uniform() < 0.5 else float(rng.choice([0.001, 0.01, 0.05])) * W
    m = min(W, H)
    line = [[start, goal]]

    def make(g):
        cx, cy = g.uniform([x0, y0], [x1, y1])
        if g.uniform() < 0.5:
            return circle(cx, cy, g.uniform(0.03, 0.12) * m)
        w, h = g.uniform(0.05, 0.2, 2) * m
        return rect(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)

    obstacles = []
    for _ in range(int(rng.integers(0, 7))):
        o = place(rng, make, lambda o: inside(o, (x0 + 0.01 * m, y0 + 0.01 * m, x1 - 0.01 * m, y1 - 0.01 * m))
                  and far_from(o, line, clearance + 0.05 * m))
        if o is not None:
            obstacles.append(o)
    return build(world_name("bounds-endpoints", seed, scale), (x0, y0, x1, y1), start, goal, obstacles,
                 clearance, scale)


def circles_contact(seed: int, scale: float = 1.0):
    """2-11 circles at clearance 0 that the shortest path must touch, some touching each other.

    A 10 x H box (H in 6-10); start and goal at x = 0.5 and 9.5. 1-4 *blockers* (radius 0.3-1)
    cross the straight segment, so the shortest path bends around, tangent to, some of them; 1-3
    of the blockers get a chain of one or two circles touching it (centre distance exactly
    ``r1 + r2``) roughly along the start-goal direction, where the zero-width contact is not a
    shortcut; the rest are random. Every circle lies in the inner box ``[0.15, 0.85]`` of the
    bounds, so the strips along the bounds stay free and a path exists.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    rng = np.random.default_rng(seed)
    W, H = 10.0, float(rng.uniform(6.0, 10.0))
    box = (0.15 * W, 0.15 * H, 0.85 * W, 0.85 * H)
    start = (0.05 * W, float(rng.uniform(0.3, 0.7)) * H)
    goal = (0.95 * W, float(rng.uniform(0.3, 0.7)) * H)
    S, G = np.asarray(start), np.asarray(goal)
    d = (G - S) / np.linalg.norm(G - S)
    nrm = np.array([-d[1], d[0]])
    heading = math.atan2(d[1], d[0])
    n_total = int(rng.integers(2, 12))
    n_block = int(rng.integers(1, min(4, n_total - 1) + 1))
    circles: list[dict] = []

    def blocker(g):
        r = g.uniform(0.3, 1.0)
        c = S + g.uniform(0.25, 0.75) * (G - S) + g.uniform(-0.6, 0.6) * r * nrm
        return circle(c[0], c[1], r)

    blockers = []
    for _ in range(n_block):
        o = place(rng, blocker, lambda o: inside(o, box))
        if o is not None:
            blockers.append(o)
    circles.extend(blockers)
    n_chains = int(rng.integers(1, min(3, len(blockers)) + 1)) if blockers else 0
    for b in blockers[:n_chains]:
        base = b
        for _ in range(int(rng.integers(1, 3))):
            if len(circles) >= n_total:
                break
            for attempt in range(100):
                r2 = float(rng.uniform(0.2, 0.8))
                if attempt < 50:  # along the start-goal direction (forwards or backwards)
                    ang = heading + (0.0 if rng.uniform() < 0.5 else math.pi) + rng.uniform(-0.35, 0.35)
                else:
                    ang = rng.uniform(0.0, 2.0 * math.pi)
                dist = base["radius"] + r2
                c2 = np.asarray(base["center"]) + dist * np.array([math.cos(ang), math.sin(ang)])
                o = circle(c2[0], c2[1], r2)
                if inside(o, box):
                    circles.append(o)
                    base = o
                    break

    def free(g):
        r = g.uniform(0.2, 0.8)
        c = g.uniform(box[:2], box[2:])
        return circle(c[0], c[1], r)

    while len(circles) < n_total:
        o = place(rng, free, lambda o: inside(o, box))
        if o is None:
            break
        circles.append(o)
    return build(world_name("circles-contact", seed, scale), (0.0, 0.0, W, H), start, goal, circles, 0.0, scale)


def slit(seed: int, scale: float = 1.0, *, eps: float | None = None, clearance: float | None = None,
         rows: int | None = None):
    """One (or two) rows of overlapping circles sealed to the bounds, each with one slit.

    A 10 x H box (H in 6-10) with the slits on the line y = 0 (the bounds span y0 < 0 < y1). A row
    is a vertical line of circles of radius r = 0.03-0.05 of the world size, 1.4 r apart (so they
    overlap), running past both bounds; the two circles beside the slit are ``2 r + w`` apart with
    the slit width ``w = 2 * clearance + eps`` exactly (to rounding; the slit is centred on y = 0,
    which keeps it exact to about 1e-13 relative at every scale). Start left of the rows, goal
    right of them, so the slits are the only way through.

    Parameters
    ----------
    seed : int
        World seed.
    scale : float
        Multiplies every length.
    eps : float, optional
        The slit's width over ``2 * clearance`` as a fraction of the world size (the bounds'
        diagonal), in (0, 0.1]; default drawn from :data:`SLIT_EPS`.
    clearance : float, optional
        Clearance as a fraction of the world size, in [0, 0.02]; default drawn from
        :data:`SLIT_CLEARANCES`.
    rows : int, optional
        1 or 2 rows; default drawn.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    rng = np.random.default_rng(seed)
    W, H = 10.0, float(rng.uniform(6.0, 10.0))
    size = math.hypot(W, H)
    eps_f = float(rng.choice(SLIT_EPS))
    clr_f = float(rng.choice(SLIT_CLEARANCES))
    n_rows = int(rng.integers(1, 3))
    if eps is not None:
        eps_f = check_fraction(eps, "eps", 0.0, 0.1)
        if eps_f <= 0:
            raise OptionsError("eps", "a number in (0, 0.1]", eps)
    if clearance is not None:
        clr_f = check_fraction(clearance, "clearance", 0.0, 0.02)
    if rows is not None:
        if isinstance(rows, bool) or rows not in (1, 2):
            raise OptionsError("rows", "1 or 2", rows)
        n_rows = int(rows)
    c = clr_f * size
    w = 2.0 * c + eps_f * size
    r = float(rng.uniform(0.03, 0.05)) * size
    y0 = -float(rng.uniform(0.3, 0.7)) * H
    y1 = y0 + H
    xs = [0.5 * W] if n_rows == 1 else [0.35 * W, 0.65 * W]
    obstacles = []
    a = r + 0.5 * w  # centre offset of the two slit circles from y = 0
    for x in xs:
        ys = [-a, a]
        y = -a
        while y > y0:
            y -= 1.4 * r
            ys.insert(0, y)
        y = a
        while y < y1:
            y += 1.4 * r
            ys.append(y)
        obstacles.extend(circle(x, yy, r) for yy in ys)
    keep = r + c + 0.02 * W
    start = (float(rng.uniform(0.03 * W, xs[0] - keep)), float(rng.uniform(y0 + 0.1 * H, y1 - 0.1 * H)))
    goal = (float(rng.uniform(xs[-1] + keep, 0.97 * W)), float(rng.uniform(y0 + 0.1 * H, y1 - 0.1 * H)))
    return build(world_name("slit", seed, scale), (0.0, y0, W, y1), start, goal, obstacles, c, scale)


def slit_parameters(seed: int, *, eps: float | None = None, clearance: float | None = None,
                    rows: int | None = None) -> dict:
    """The drawn parameters of :func:`slit` (``eps`` and ``clearance`` as fractions of the world size,
    ``rows``): the same draws as the generator, for tests and reports."""
    seed = check_seed(seed)
    rng = np.random.default_rng(seed)
    rng.uniform(6.0, 10.0)
    out = {"eps": float(rng.choice(SLIT_EPS)), "clearance": float(rng.choice(SLIT_CLEARANCES)),
           "rows": int(rng.integers(1, 3))}
    if eps is not None:
        out["eps"] = float(eps)
    if clearance is not None:
        out["clearance"] = float(clearance)
    if rows is not None:
        out["rows"] = int(rows)
    return out


def _corridor_distance(centers: np.ndarray, corridor: np.ndarray) -> np.ndarray:
    a, b = corridor[:-1], corridor[1:]
    ab = b - a
    t = np.einsum("nki,ki->nk", centers[:, None, :] - a, ab) / np.einsum("ki,ki->k", ab, ab)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(centers[:, None, :] - closest, axis=-1).min(axis=1)


def dense(seed: int, scale: float = 1.0, *, n_circles: int = 300, family: str = "dense-clearance"):
    """``n_circles`` circles (radius 0.5-2) in 100 x 100 at clearance 0.2, start and goal free.

    Start near the left side, goal near the right side; a random corridor (start, two waypoints at
    x ~ 33 and ~ 66, goal) is kept ``clearance + 0.3`` free of circles, so a path exists at any
    density. Circles may overlap each other.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    if isinstance(n_circles, bool) or not isinstance(n_circles, (int, np.integer)) or n_circles < 1:
        raise OptionsError("n_circles", "an integer >= 1", n_circles)
    rng = np.random.default_rng(seed)
    c, keep = 0.2, 0.3
    start = (float(rng.uniform(2, 10)), float(rng.uniform(5, 95)))
    goal = (float(rng.uniform(90, 98)), float(rng.uniform(5, 95)))
    way = [(float(rng.uniform(28, 38)), float(rng.uniform(10, 90))), (float(rng.uniform(62, 72)), float(rng.uniform(10, 90)))]
    corridor = np.array([start, *way, goal])
    kept = []
    n = 0
    while n < n_circles:
        cand = rng.uniform([0, 0, 0.5], [100, 100, 2.0], (2 * n_circles, 3))
        ok = _corridor_distance(cand[:, :2], corridor) >= cand[:, 2] + c + keep
        good = cand[ok][: n_circles - n]
        kept.append(good)
        n += len(good)
    circ = np.concatenate(kept)
    obstacles = [circle(x, y, r) for x, y, r in circ]
    return build(world_name(family, seed, scale), (0.0, 0.0, 100.0, 100.0), start, goal, obstacles, c, scale)


def dense_clearance(seed: int, scale: float = 1.0):
    """300 circles (radius 0.5-2) in 100 x 100, clearance 0.2 (see :func:`dense`)."""
    return dense(seed, scale, n_circles=300, family="dense-clearance")


def dense_1000(seed: int, scale: float = 1.0):
    """1000 circles (radius 0.5-2) in 100 x 100, clearance 0.2 (see :func:`dense`)."""
    return dense(seed, scale, n_circles=1000, family="dense-1000")
