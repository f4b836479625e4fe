"""Families of axis-aligned rectangles: ``rect-passages`` and ``maze``."""

from __future__ import annotations

from collections import deque

import numpy as np

from ._common import build, check_scale, check_seed, polyline_distance, rect, world_name

#: clearances of ``rect-passages`` as fractions of the width (reduced where the walls stand too close)
RECT_CLEARANCES: tuple[float, ...] = (0.0, 0.005, 0.02, 0.05)
#: clearances of ``maze`` as fractions of the smaller cell side
MAZE_CLEARANCES: tuple[float, ...] = (0.0, 0.02, 0.1)


def _free_point(rng, lo, hi, obstacles, margin, tries=500):
    for _ in range(tries):
        p = (float(rng.uniform(lo[0], hi[0])), float(rng.uniform(lo[1], hi[1])))
        if all(polyline_distance(o, [p]) >= margin for o in obstacles):
            return p
    raise RuntimeError("no free point found")  # pragma: no cover - the regions are built free


def _corner_block(rng, W, H, corner):
    """A staircase of one or two rectangles flush with the two bounds of ``corner`` (0-3)."""
    a1, b1 = rng.uniform(0.04, 0.1) * W, rng.uniform(0.08, 0.22) * H
    parts = [(0.0, 0.0, a1, b1)]
    if rng.uniform() < 0.6:  # a narrower rectangle on top, touching the first and the same bound
        a2, b2 = rng.uniform(0.3, 0.8) * a1, rng.uniform(0.05, 0.1) * H
        parts.append((0.0, b1, a2, b1 + b2))
    out = []
    for x0, y0, x1, y1 in parts:
        if corner in (1, 2):
            x0, x1 = W - x1, W - x0
        if corner in (2, 3):
            y0, y1 = H - y1, H - y0
        out.append(rect(x0, y0, x1, y1))
    return out


def rect_passages(seed: int, scale: float = 1.0):
    """Narrow passages between axis-aligned rectangles (4-vertex polygons).

    A 10 x H box (H in 6-10). 1-3 vertical walls (thickness 0.2-0.6) between x = 3 and 7, each of
    two pieces with one passage between them of width ``2 * clearance + delta``, delta 0.1-0.5;
    a piece is sometimes two stacked rectangles, and with a positive clearance a passage may get
    lips (rectangles touching the piece beside the passage) that make it a channel. 0-2 corners hold
    a staircase of rectangles touching each other and two bounds. Clearance 0, 0.05, 0.2 or 0.5
    (lowered where walls stand too close for it).

    Touching at clearance 0 is only used where it cannot open a zero-width shortcut (the closed
    free space lets a path slip along a seam or between a rectangle and a bound it is flush with):
    at clearance 0 the wall pieces overlap the bounds and each other instead of touching them, and
    the corner staircases, whose seams only lead into the corner, are the touching rectangles.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    rng = np.random.default_rng(seed)
    W, H = 10.0, float(rng.uniform(6.0, 10.0))
    c = float(rng.choice(RECT_CLEARANCES)) * W
    m = int(rng.integers(1, 4))
    t = float(rng.uniform(0.02, 0.06)) * W
    if m == 1:
        xs = [float(rng.uniform(0.4, 0.6)) * W - t / 2]
    else:
        xs = list(np.linspace(0.3 * W, 0.7 * W - t, m) + rng.uniform(-0.01, 0.01, m) * W)
    lips = [float(rng.uniform(0.01, 0.04)) * W if rng.uniform() < 0.5 else 0.0 for _ in range(m)]
    strips = [xs[0] - 0.1 * W, 0.9 * W - (xs[-1] + t + lips[-1])]
    strips += [xs[i + 1] - (xs[i] + t + lips[i]) for i in range(m - 1)]
    while c > 0 and 2 * c + 0.03 * W > min(strips):
        c = max([v * W for v in RECT_CLEARANCES if v * W < c])
    if c == 0:
        lips = [0.0] * m
    ext = 0.0 if c > 0 else 0.05 * H  # flush with the bounds, or crossing them
    obstacles = []
    for xw, lip in zip(xs, lips):
        w = 2 * c + float(rng.uniform(0.01, 0.05)) * W
        g = float(rng.uniform(0.15 * H + w / 2, 0.85 * H - w / 2))
        lo, hi = g - w / 2, g + w / 2
        if rng.uniform() < 0.5:
            h = float(rng.uniform(0.3, 0.7)) * lo
            seam = 0.0 if c > 0 else 0.01 * H  # touching, or overlapping at clearance 0
            obstacles += [rect(xw, -ext, xw + t, h + seam), rect(xw, h, xw + t, lo)]
        else:
            obstacles.append(rect(xw, -ext, xw + t, lo))
        obstacles.append(rect(xw, hi, xw + t, H + ext))
        if lip > 0:
            hl = float(rng.uniform(0.03, 0.08)) * H
            obstacles += [rect(xw + t, lo - hl, xw + t + lip, lo), rect(xw + t, hi, xw + t + lip, hi + hl)]
    for corner in rng.choice(4, int(rng.integers(0, 3)), replace=False):
        obstacles += _corner_block(rng, W, H, int(corner))
    margin = c + 0.01 * W
    start = _free_point(rng, (0.03 * W, 0.35 * H), (xs[0] - margin, 0.65 * H), obstacles, margin)
    goal = _free_point(rng, (xs[-1] + t + lips[-1] + margin, 0.35 * H), (0.97 * W, 0.65 * H), obstacles, margin)
    return build(world_name("rect-passages", seed, scale), (0.0, 0.0, W, H), start, goal, obstacles, c, scale)


def _maze_shapes() -> list[tuple[int, int]]:
    return [(nx, ny) for nx in range(2, 7) for ny in range(2, 7) if 2 <= (nx - 1) * (ny - 1) <= 20]


def maze(seed: int, scale: float = 1.0):
    """A maze of 2-20 wall rectangles on a coarse grid, solvable by construction.

    An ``nx`` x ``ny`` grid of cells (2-6 each, with ``(nx - 1) * (ny - 1)`` in 2-20 walls), cells
    1-2 wide and high. A random spanning tree of the cells (Kruskal over shuffled edges) is carved;
    every other inner cell side becomes a wall rectangle of thickness 0.05-0.15 of the cell,
    lengthened by half its thickness at both ends so walls overlap at the grid nodes and cross the
    bounds (no zero-width seams). Start near the centre of a random cell, goal near the centre of
    the cell farthest from it in the tree. Clearance 0, 0.02 or 0.1 of the smaller cell side.
    """
    seed, scale = check_seed(seed), check_scale(scale)
    rng = np.random.default_rng(seed)
    shapes = _maze_shapes()
    nx, ny = shapes[int(rng.integers(len(shapes)))]
    cx, cy = (float(v) for v in rng.uniform(1.0, 2.0, 2))
    cell = min(cx, cy)
    t = float(rng.uniform(0.05, 0.15)) * cell
    c = float(rng.choice(MAZE_CLEARANCES)) * cell
    edges = [((i, j), (i + 1, j)) for i in range(nx - 1) for j in range(ny)]
    edges += [((i, j), (i, j + 1)) for i in range(nx) for j in range(ny - 1)]
    parent = {(i, j): (i, j) for i in range(nx) for j in range(ny)}

    def root(k):
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    tree, walls = [], []
    for e in (edges[k] for k in rng.permutation(len(edges))):
        ra, rb = root(e[0]), root(e[1])
        if ra != rb:
            parent[ra] = rb
            tree.append(e)
        else:
            walls.append(e)
    adj: dict = {k: [] for k in parent}
    for a, b in tree:
        adj[a].append(b)
        adj[b].append(a)
    first = (int(rng.integers(nx)), int(rng.integers(ny)))
    depth = {first: 0}
    queue = deque([first])
    while queue:
        k = queue.popleft()
        for n in sorted(adj[k]):
            if n not in depth:
                depth[n] = depth[k] + 1
                queue.append(n)
    last = max(sorted(depth), key=lambda k: depth[k])
    obstacles = []
    for (i, j), (i2, j2) in sorted(walls):
        if i2 == i + 1:  # vertical wall on x = (i + 1) cx
            x = (i + 1) * cx
            obstacles.append(rect(x - t / 2, j * cy - t / 2, x + t / 2, (j + 1) * cy + t / 2))
        else:  # horizontal wall on y = (j + 1) cy
            y = (j + 1) * cy
            obstacles.append(rect(i * cx - t / 2, y - t / 2, (i + 1) * cx + t / 2, y + t / 2))

    def near_centre(k):
        off = rng.uniform(-0.2, 0.2, 2) * cell
        return ((k[0] + 0.5) * cx + float(off[0]), (k[1] + 0.5) * cy + float(off[1]))

    start, goal = near_centre(first), near_centre(last)
    return build(world_name("maze", seed, scale), (0.0, 0.0, nx * cx, ny * cy), start, goal, obstacles, c, scale)
