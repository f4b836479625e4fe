"""The default method on random occupancy-grid worlds, with the exact oracle's route and without it.

Worlds (seeded, :func:`grid_world`): 40-120 x 40-120 cells of 0.05, 0.1 or 1 m; 1-3 walls each way, 1-2
cells thick, with 1-2 doors of 1-7 cells (some too narrow for the clearance: those worlds are
infeasible); up to 7 blocks of 1-5 cells, touching walls and each other or not; speckle noise
(0.2 % of the cells) in a third of the worlds; clearance 0, 1 or 2.5 cells; start and goal at
random free points, on the bounds in 30 % of the cases, and at clearance 0 snapped to grid corners
(touching walls) in 30 %.

Two rows, in the same run: the default method (the oracle routes grids) and the default method with
the oracle's grid work limit set to 0 (``oracle.GRID_WORK_LIMIT = 0``: the lattice route, as before
the oracle took grids). Every certified path is checked again by the grid's exact distance
(``OccupancyGrid.segment_distance``); gaps are against the exact optimum (the oracle, unlimited).
Every plan starts from a fresh world (``oracle.clear_caches()``).

Usage::

    python benchmarks/bench_grid_worlds.py                        # seeds 1000-1199 (a few minutes)
    python benchmarks/bench_grid_worlds.py --worlds 40 --first 5000
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

import hybridplan as hp
import hybridplan.search.oracle as oracle
from hybridplan.errors import ScenarioError
from hybridplan.geometry.occupancy import OccupancyGrid
from hybridplan.scenario import Scenario
from hybridplan.world import World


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
            if sc.world.grids[0].segment_distance(p[:-1], p[1:]).min() < sc.clearance - 1e-9 * sc.world.size:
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=200, help="number of world seeds (default 200)")
    ap.add_argument("--first", type=int, default=1000, help="the first world seed (default 1000)")
    args = ap.parse_args()
    seeds = range(args.first, args.first + args.worlds)
    worlds = {k: sc for k in seeds if (sc := grid_world(k)) is not None}
    optimum = {k: oracle.shortest_path(sc).length for k, sc in worlds.items()}
    hp.plan(next(iter(worlds.values())), seed=0)       # warm up (imports, caches)
    rows = []
    limit = oracle.GRID_WORK_LIMIT
    for label, lim in (("default (oracle routes grids)", limit), ("lattice route (`GRID_WORK_LIMIT = 0`)", 0)):
        oracle.GRID_WORK_LIMIT = lim
        try:
            rows.append(_row(label, worlds, optimum))
        finally:
            oracle.GRID_WORK_LIMIT = limit
            oracle.clear_caches()
    print(f"# bench_grid_worlds: {len(worlds)} worlds (seeds {seeds.start} to {seeds.stop - 1})\n")
    head = ["method", "certified / solvable", "proved infeasible / infeasible", "false claims",
            "gap % median / p90 / max", "plan ms median / p90 / max"]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(str(v) for v in r) + " |")


if __name__ == "__main__":
    main()
