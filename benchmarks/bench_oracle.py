"""Time :func:`hybridplan.search.oracle.shortest_path` against the number of circles, lazy A* and full graph.

Seeded random 100 x 100 worlds of circles with radii 0.5-2.0 (circles within 1 m of the start
(1, 1) or the goal (99, 99) are left out), timed with ``time.perf_counter``; prints a Markdown table
of the median, min and max wall time over the repeats with the graph size, the status and the path
length. From about 3000 circles these worlds are walled off (the answer is ``unreachable``);
``--scaled`` shrinks the radii by ``sqrt(300 / n)`` instead, so that the covered fraction stays that
of 300 circles and large worlds stay solvable.

Run as ``python benchmarks/bench_oracle.py [--repeats N] [--sizes 10 30 ...] [--methods lazy full]
[--scaled]``. The machine may be shared: compare medians, and repeat.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from hybridplan.search.oracle import shortest_path
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, World

START, GOAL = (1.0, 1.0), (99.0, 99.0)


def random_scenario(n: int, seed: int = 0, scaled: bool = False) -> Scenario:
    """A 100 x 100 world of ``n`` random circles that leave start and goal free."""
    rng = np.random.default_rng(seed)
    f = math.sqrt(300.0 / n) if scaled and n > 300 else 1.0
    circles = []
    while len(circles) < n:
        c = rng.uniform(0.0, 100.0, 2)
        r = float(rng.uniform(0.5, 2.0)) * f
        if min(np.hypot(*(c - START)), np.hypot(*(c - GOAL))) < r + 1.0:
            continue
        circles.append(Circle((float(c[0]), float(c[1])), r))
    return Scenario(f"random-{n}", World((0.0, 0.0, 100.0, 100.0), tuple(circles)), START, GOAL)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per size (full graph, >= 1000 circles: at most 3)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 100, 300, 1000, 3000, 10000])
    ap.add_argument("--methods", nargs="+", default=["lazy", "full"], choices=["lazy", "full"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scaled", action="store_true", help="radii shrink as sqrt(300 / n): constant coverage")
    args = ap.parse_args(argv)
    print("| n circles | method | median ms | min ms | max ms | nodes | edges | status | length |")
    print("|---:|---|---:|---:|---:|---:|---:|---|---:|")
    for n in args.sizes:
        sc = random_scenario(n, args.seed, args.scaled)
        for method in args.methods:
            reps = max(1, min(args.repeats, 3) if (n >= 1000 and method == "full") else args.repeats)
            shortest_path(sc, method=method)  # warm-up (imports, caches)
            times = []
            for _ in range(reps):
                t0 = time.perf_counter()
                res = shortest_path(sc, method=method)
                times.append(time.perf_counter() - t0)
            print(f"| {n} | {method} | {1e3 * statistics.median(times):.1f} | {1e3 * min(times):.1f} "
                  f"| {1e3 * max(times):.1f} | {res.n_nodes} | {res.n_edges} | {res.status} | {res.length:.6f} |",
                  flush=True)


if __name__ == "__main__":
    main()
