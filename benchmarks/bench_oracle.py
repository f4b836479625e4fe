"""Time :func:`hybridplan.oracle.shortest_path` against the number of circles.

Seeded random 100 x 100 worlds of circles with radii 0.5-2.0 (circles within 1 m of the start
(1, 1) or the goal (99, 99) are left out), timed with ``time.perf_counter``; prints a Markdown table
of the median, min and max time over the repeats with the graph size and the path length.

Run as ``python benchmarks/bench_oracle.py [--repeats N] [--sizes 10 30 ...]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from hybridplan.oracle import shortest_path
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, World

START, GOAL = (1.0, 1.0), (99.0, 99.0)


def random_scenario(n: int, seed: int = 0) -> Scenario:
    """A 100 x 100 world of ``n`` random circles that leave start and goal free."""
    rng = np.random.default_rng(seed)
    circles = []
    while len(circles) < n:
        c = rng.uniform(0.0, 100.0, 2)
        r = float(rng.uniform(0.5, 2.0))
        if min(np.hypot(*(c - START)), np.hypot(*(c - GOAL))) < r + 1.0:
            continue
        circles.append(Circle((float(c[0]), float(c[1])), r))
    return Scenario(f"random-{n}", World((0.0, 0.0, 100.0, 100.0), tuple(circles)), START, GOAL)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per size (1000 circles: at most 3)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 100, 300, 1000])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print("| n circles | median ms | min ms | max ms | nodes | edges | length |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in args.sizes:
        sc = random_scenario(n, args.seed)
        reps = max(1, min(args.repeats, 3) if n >= 1000 else args.repeats)
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            res = shortest_path(sc)
            times.append(time.perf_counter() - t0)
        print(f"| {n} | {1e3 * statistics.median(times):.1f} | {1e3 * min(times):.1f} | {1e3 * max(times):.1f} "
              f"| {res.n_nodes} | {res.n_edges} | {res.length:.6f} |", flush=True)


if __name__ == "__main__":
    main()
