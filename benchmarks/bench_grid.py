"""Benchmark of method ``hybrid`` on large occupancy grids, against RRT* at equal time.

Maps: the example ``warehouse`` (1000 x 800 cells, 0.05 m) and a generated 1000 x 1000 map
(0.05 m cells, 50 x 50 m: 160 seeded circles and 12 walls, rasterised with ``grid.rasterize``).
For each map one warm-up plan builds the NLP and the field (reported as "first plan"), then
``--repeats`` plans with seeds 0.. are timed (``timings["total"]``). RRT* (OMPL) then gets the
hybrid's median time, at least 0.5 s, per seed. Reported: median time, median length and the share
of certified paths.

``--examples`` instead times the default method on the example maps (field, office, warehouse):
the first plan in a fresh process (import, load, first plan; wall and CPU seconds, the median of
``--repeats`` processes); the first plan on a new map in a warm process (the imports done by a plan
on another map; the map read from its files and planned, so every per-map table is built again;
the median of ``--repeats`` loads); and later plans on the loaded map (seeds 1, 2, 3; median), with
the certified length of seed 0.

Usage::

    PYTHONPATH=. python benchmarks/bench_grid.py [--repeats 5]
    PYTHONPATH=. python benchmarks/bench_grid.py --examples [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hybridplan.datasets.example_maps import load_example
from hybridplan.geometry.occupancy import rasterize
from hybridplan.io.maps import load_map, save_ros_map
from hybridplan.planner import plan
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World


def big_map(n: int = 1000, res: float = 0.05, seed: int = 3) -> Scenario:
    """A seeded ``n x n`` cell map: circles and wall segments, start and goal in opposite corners."""
    rng = np.random.default_rng(seed)
    size = n * res
    obs = []
    for _ in range(160):
        c = rng.uniform(0.08 * size, 0.92 * size, 2)
        obs.append(Circle(tuple(c), float(rng.uniform(0.3, 1.2))))
    for _ in range(12):
        x, y = rng.uniform(0.15 * size, 0.85 * size, 2)
        length, horiz = float(rng.uniform(4.0, 10.0)), bool(rng.integers(2))
        w, h = (length, 0.3) if horiz else (0.3, length)
        obs.append(Polygon(((x, y), (x + w, y), (x + w, y + h), (x, y + h))))
    shapes = World((0.0, 0.0, size, size), tuple(obs))
    grid = rasterize(shapes.clearance, (0.0, 0.0, size, size), res)
    # saved and loaded back: the OMPL baselines run in a worker process and pass the scenario as a
    # dict, which names the map file
    folder = Path(tempfile.mkdtemp(prefix="bench_grid_"))
    path = folder / "generated.yaml"
    save_ros_map(grid, path)
    grid = load_map(path, source=str(path))
    world = World((0.0, 0.0, size, size), (grid,))
    start, goal = np.array([1.0, 1.0]), np.array([size - 1.0, size - 1.0])
    return Scenario(f"generated-{n}x{n}", world, tuple(start), tuple(goal), clearance=0.3)


def _median(v):
    v = [x for x in v if np.isfinite(x)]
    return statistics.median(v) if v else float("nan")


def run(repeats: int) -> str:
    scens = [("warehouse", load_example("warehouse")), ("generated", big_map())]
    lines = ["| map | cells | method | time limit (s) | median time (s) | median length (m) | certified | first plan (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for label, scen in scens:
        g = scen.world.grids[0]
        cells = f"{g.shape[1]}x{g.shape[0]}"
        t0 = time.perf_counter()
        plan(scen, "hybrid", seed=1000)  # warm-up: NLP and field built here
        first = time.perf_counter() - t0
        times, lengths, ok = [], [], 0
        for seed in range(repeats):
            r = plan(scen, "hybrid", seed=seed)
            times.append(r.timings["total"])
            lengths.append(r.length if r.feasible else float("nan"))
            ok += bool(r.feasible)
        med = statistics.median(times)
        lines.append(f"| {label} | {cells} | hybrid | - | {med:.3f} | {_median(lengths):.3f} | {ok}/{repeats} | {first:.2f} |")
        limit = max(0.5, med)
        times, lengths, ok = [], [], 0
        for seed in range(repeats):
            r = plan(scen, "rrtstar", seed=seed, time_limit=limit)
            times.append(r.timings["total"])
            lengths.append(r.length if r.feasible else float("nan"))
            ok += bool(r.feasible)
        lines.append(f"| {label} | {cells} | rrtstar | {limit:.3f} | {statistics.median(times):.3f} | "
                     f"{_median(lengths):.3f} | {ok}/{repeats} | - |")
    return "\n".join(lines)


_FIRST = """
import json, sys, time
w0, c0 = time.perf_counter(), time.process_time()
import hybridplan as hp
from hybridplan.datasets.example_maps import load_example
scen = load_example(sys.argv[1])
r = hp.plan(scen)
w1, c1 = time.perf_counter(), time.process_time()
later, cpu = [], []
for seed in (1, 2, 3):
    a, b = time.perf_counter(), time.process_time()
    hp.plan(scen, seed=seed)
    later.append(time.perf_counter() - a)
    cpu.append(time.process_time() - b)
print(json.dumps({"first": w1 - w0, "first_cpu": c1 - c0, "later": later, "later_cpu": cpu, "length": r.length,
                  "feasible": r.feasible, "timings": r.timings}))
"""


def _new_map_seconds(name: str, repeats: int) -> float:
    """Median wall seconds of loading ``name`` from its files and planning it, in this (warm) process."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan(load_example(name), seed=0)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run_examples(repeats: int) -> str:
    """Fresh-process first plans, warm-process first plans on a new map and warm later plans of
    ``hybrid`` on the example maps."""
    lines = ["| map | first plan, fresh process (s) | its CPU (s) | first plan on a new map, warm process (s) "
             "| later plans (ms, median of seeds 1-3) | later CPU (ms) | length seed 0 (m) | certified |",
             "|---|---|---|---|---|---|---|---|"]
    names = ("field", "office", "warehouse")
    # the imports and the method's process-wide set-up, paid by a plan on another map
    plan(load_example(names[-1]), seed=0)
    for name in names:
        rows = [json.loads(subprocess.run([sys.executable, "-c", _FIRST, name], check=True, capture_output=True,
                                          text=True).stdout.splitlines()[-1]) for _ in range(repeats)]
        med = statistics.median
        warm = _new_map_seconds(name, repeats)
        lines.append(f"| {name} | {med(r['first'] for r in rows):.3f} | {med(r['first_cpu'] for r in rows):.3f} | "
                     f"{warm:.3f} | "
                     f"{1000 * med(med(r['later']) for r in rows):.0f} | {1000 * med(med(r['later_cpu']) for r in rows):.0f} | "
                     f"{rows[0]['length']:.6f} | {rows[0]['feasible']} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--examples", action="store_true", help="the example maps: first and later plans of hybrid")
    args = ap.parse_args()
    print(run_examples(args.repeats) if args.examples else run(args.repeats))


if __name__ == "__main__":
    main()
