"""The default method on random occupancy-grid worlds, with the exact oracle's route and without it.

Two families (``--family``), seeded:

``rooms`` (:func:`grid_world`)
    40-120 x 40-120 cells of 0.05, 0.1 or 1 m; 1-3 walls each way, 1-2 cells thick, with 1-2 doors
    of 1-7 cells (some too narrow for the clearance: those worlds are infeasible); up to 7 blocks
    of 1-5 cells, touching walls and each other or not; speckle noise (0.2 % of the cells) in a
    third of the worlds; clearance 0, 1 or 2.5 cells; start and goal at random free points, on the
    bounds in 30 % of the cases, and at clearance 0 snapped to grid corners (touching walls) in 30 %.
``mixed`` (:func:`mixed_world`)
    a 30 x 20 m grid of 0.1, 0.25 or 0.5 m cells (origin offset by up to half a cell in half the
    worlds) with 1-3 walls with 1-2 doors and up to 7 blocks; in 40 % of the worlds a second,
    coarser grid of speckles (1-3 %) at another origin over it; 5, 60, 200 or 400 circles of radius
    0.05-0.5 anywhere (over walls, in doors); 0-4 polygons, convex or star-shaped; clearance 0, 0.1
    or 0.3; start and goal at random free points, on the bounds in 30 % of the cases. Crowded
    worlds pass the oracle's work limit on grids.

Rows, in the same run: the default method (the oracle routes grids; past its work limit the lattice
route, and where the lattice finds no route or its curve is not certified, a longer search:
``oracle.GRID_RETRY_LIMIT``); without that longer search (``GRID_RETRY_LIMIT = 0``, the behaviour
before it); and the lattice route alone (both limits 0, as before the oracle took grids). Every
certified path is checked again by the world's exact distances (``World.segment_clearance`` and
``World.bounds_margin``); gaps are against the exact optimum (the oracle, unlimited). Every plan
starts from a fresh world (``oracle.clear_caches()``).

Usage::

    python benchmarks/bench_grid_worlds.py                        # rooms, seeds 1000-1199 (a few minutes)
    python benchmarks/bench_grid_worlds.py --worlds 40 --first 5000
    python benchmarks/bench_grid_worlds.py --family mixed --worlds 200 --first 0
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from scipy.spatial import ConvexHull

import hybridplan as hp
import hybridplan.search.oracle as oracle
from hybridplan.errors import ScenarioError
from hybridplan.geometry.occupancy import OccupancyGrid
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World


def grid_world(seed: int) -> Scenario | None:
    """World ``seed`` (see the module docstring), or ``None`` when no valid start or goal was drawn."""
    rng = np.random.default_rng(seed)
    ny, nx = (int(v) for v in rng.integers(40, 120, 2))
    r = float(rng.choice([0.05, 0.1, 1.0]))
    occ = np.zeros((ny, nx), dtype=bool)
    for _ in range(int(rng.integers(1, 4))):           # vertical walls with doors
        j, t = int(rng.integers(5, nx - 5)), int(rng.integers(1, 3))
        occ[:, j:j + t] = True
        for _ in range(int(rng.integers(1, 3))):
            i = int(rng.integers(0, ny - 3))
            occ[i:i + int(rng.integers(1, 8)), j:j + t] = False
    for _ in range(int(rng.integers(1, 4))):           # horizontal walls with doors
        i, t = int(rng.integers(5, ny - 5)), int(rng.integers(1, 3))
        occ[i:i + t, :] = True
        for _ in range(int(rng.integers(1, 3))):
            j = int(rng.integers(0, nx - 3))
            occ[i:i + t, j:j + int(rng.integers(1, 8))] = False
    for _ in range(int(rng.integers(0, 8))):           # blocks
        i, j = int(rng.integers(0, ny)), int(rng.integers(0, nx))
        occ[i:i + int(rng.integers(1, 6)), j:j + int(rng.integers(1, 6))] = True
    occ |= rng.random(occ.shape) < float(rng.choice([0.0, 0.0, 0.002]))
    c = float(rng.choice([0.0, 1.0, 2.5])) * r
    grid = OccupancyGrid.from_array(occ, r, (0.0, 0.0))
    w, h = nx * r, ny * r

    def free(on_bound):
        for _ in range(5000):
            p = rng.uniform((0.0, 0.0), (w, h))
            if on_bound:
                k = int(rng.integers(4))
                p[k % 2] = 0.0 if k < 2 else (w if k % 2 == 0 else h)
            if grid.signed_distance(p[None])[0] >= c:
                return p
        return None

    S, G = free(rng.random() < 0.3), free(rng.random() < 0.3)
    if S is None or G is None:
        return None
    if c == 0 and rng.random() < 0.3:
        S, G = np.round(S / r) * r, np.round(G / r) * r
    try:
        return Scenario(f"grid-world-{seed}", World((0.0, 0.0, w, h), (grid,)), tuple(S.tolist()),
                        tuple(G.tolist()), clearance=c)
    except ScenarioError:        # a snapped point inside the union
        return None


def mixed_world(seed: int) -> Scenario | None:
    """World ``seed`` of the ``mixed`` family (see the module docstring), or ``None`` when no valid
    start or goal was drawn."""
    rng = np.random.default_rng(seed)
    r = float(rng.choice([0.1, 0.25, 0.5]))
    w, h = 30.0, 20.0
    nx, ny = int(w / r), int(h / r)
    occ = np.zeros((ny, nx), dtype=bool)
    for _ in range(int(rng.integers(1, 4))):           # walls with doors
        j, t = int(rng.integers(5, nx - 5)), int(rng.integers(1, 3))
        occ[:, j:j + t] = True
        for _ in range(int(rng.integers(1, 3))):
            i = int(rng.integers(0, ny - 3))
            occ[i:i + int(rng.integers(2, 12)), j:j + t] = False
    for _ in range(int(rng.integers(0, 8))):           # blocks
        i, j = int(rng.integers(0, ny)), int(rng.integers(0, nx))
        occ[i:i + int(rng.integers(1, 6)), j:j + int(rng.integers(1, 6))] = True
    origin = rng.uniform(-0.5, 0.5, 2) * r if rng.random() < 0.5 else np.zeros(2)
    obstacles = [OccupancyGrid.from_array(occ, r, tuple(origin.tolist()))]
    if rng.random() < 0.4:                            # speckles on a second, coarser grid
        r2 = float(rng.choice([0.2, 0.3, 1.0]))
        occ2 = rng.random((int(h / r2), int(w / r2))) < float(rng.choice([0.01, 0.03]))
        obstacles.append(OccupancyGrid.from_array(occ2, r2, tuple(rng.uniform(-1, 1, 2).tolist())))
    c = float(rng.choice([0.0, 0.1, 0.3]))
    for _ in range(int(rng.choice([5, 60, 200, 400]))):
        p = rng.uniform((0.0, 0.0), (w, h))
        obstacles.append(Circle((float(p[0]), float(p[1])), float(rng.uniform(0.05, 0.5))))
    for _ in range(int(rng.integers(0, 5))):
        p, k = rng.uniform((2.0, 2.0), (w - 2, h - 2)), int(rng.integers(3, 8))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        v = p + rng.uniform(0.3, 2.0) * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        if rng.random() < 0.5:
            v = v[ConvexHull(v).vertices]
        obstacles.append(Polygon(tuple((float(x), float(y)) for x, y in v)))
    world = World((0.0, 0.0, w, h), tuple(obstacles))
    S, G = (_free_point(rng, world, c, rng.random() < 0.3) for _ in range(2))
    if S is None or G is None:
        return None
    try:
        return Scenario(f"mixed-world-{seed}", world, tuple(S.tolist()), tuple(G.tolist()), clearance=c)
    except ScenarioError:
        return None


def _free_point(rng, world, c, on_bound):
    x0, y0, x1, y1 = world.bounds
    for _ in range(3000):
        p = rng.uniform((x0, y0), (x1, y1))
        if on_bound:
            k = int(rng.integers(4))
            p[k % 2] = (x0, y0)[k % 2] if k < 2 else (x1, y1)[k % 2]
        if world.clearance(p[None])[0] >= c:
            return p
    return None


def _row(label, worlds, optimum):
    solvable = [k for k in worlds if math.isfinite(optimum[k])]
    cert = proved = false = 0
    gaps, times = [], []
    for k, sc in worlds.items():
        oracle.clear_caches()          # a fresh world: nothing prepared by the optimum's oracle run
        t0 = time.perf_counter()
        res = hp.plan(sc, seed=0, time_limit=30)
        times.append(time.perf_counter() - t0)
        if res.feasible:
            p = np.asarray(res.path)
            tol = 1e-9 * sc.world.size
            if (sc.world.segment_clearance(p[:-1], p[1:]).min() < sc.clearance - tol
                    or sc.world.bounds_margin(p).min() < -tol):
                false += 1
            cert += 1
            gaps.append(100.0 * (res.length / optimum[k] - 1.0))
        elif res.status == hp.Status.INFEASIBLE:
            proved += 1
    n_inf = len(worlds) - len(solvable)
    q = statistics.quantiles(times, n=10)
    return [label, f"{cert}/{len(solvable)}", f"{proved}/{n_inf}", false,
            (f"{statistics.median(gaps):.4f} / {statistics.quantiles(gaps, n=10)[-1]:.4f} / {max(gaps):.4f}"
             if gaps else "n/a"),
            f"{1e3 * statistics.median(times):.0f} / {1e3 * q[-1]:.0f} / {1e3 * max(times):.0f}"]


FAMILIES = {"rooms": grid_world, "mixed": mixed_world}
#: the rows: (label, GRID_WORK_LIMIT, GRID_RETRY_LIMIT); None keeps the library's value
ROWS = (("default (oracle routes grids, a longer search where needed)", None, None),
        ("without the longer search (`GRID_RETRY_LIMIT = 0`)", None, 0),
        ("lattice route (both limits 0)", 0, 0))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=sorted(FAMILIES), default="rooms", help="the world family (default rooms)")
    ap.add_argument("--worlds", type=int, default=200, help="number of world seeds (default 200)")
    ap.add_argument("--first", type=int, default=1000, help="the first world seed (default 1000)")
    args = ap.parse_args()
    seeds = range(args.first, args.first + args.worlds)
    make = FAMILIES[args.family]
    worlds = {k: sc for k in seeds if (sc := make(k)) is not None}
    optimum = {k: oracle.shortest_path(sc).length for k, sc in worlds.items()}
    hp.plan(next(iter(worlds.values())), seed=0)       # warm up (imports, caches)
    rows = []
    limits = oracle.GRID_WORK_LIMIT, oracle.GRID_RETRY_LIMIT
    for label, first, retry in ROWS:
        oracle.GRID_WORK_LIMIT = limits[0] if first is None else first
        oracle.GRID_RETRY_LIMIT = limits[1] if retry is None else retry
        try:
            rows.append(_row(label, worlds, optimum))
        finally:
            oracle.GRID_WORK_LIMIT, oracle.GRID_RETRY_LIMIT = limits
            oracle.clear_caches()
    print(f"# bench_grid_worlds: {len(worlds)} {args.family} worlds (seeds {seeds.start} to {seeds.stop - 1})\n")
    head = ["method", "certified / solvable", "proved infeasible / infeasible", "false claims",
            "gap % median / p90 / max", "plan ms median / p90 / max"]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(str(v) for v in r) + " |")


if __name__ == "__main__":
    main()
