"""Time :func:`hybridplan.search.oracle.shortest_path` against the number of circles, and on families.

Scaling worlds: :func:`hybridplan.datasets.builtin.random_scenario` (100 x 100, radii 0.5-2.0, start
and goal 5 % inside opposite corners) for each size and seed; from about 3000 circles these worlds are
walled off (the answer is ``unreachable``, which the lazy search must prove by exhausting the start's
component). Families (``--families``): :func:`hybridplan.datasets.family_scenario` for each seed, e.g.
``dense-1000``, ``maze``, ``rect-passages``, ``nonconvex``. Each world is solved once to warm up and
then timed ``--repeats`` times with ``time.perf_counter``; prints a Markdown table of the median, min and
max wall time with the graph size, the status and the path length, and per size or family the median
of the per-world medians.

Run as ``python benchmarks/bench_oracle.py [--repeats N] [--sizes 100 300 ...] [--seeds 0 1 2 3 4]
[--families dense-1000 maze ...] [--methods lazy full]``. The machine may be shared: compare medians,
and repeat.
"""

from __future__ import annotations

import argparse
import statistics
import time

from hybridplan.datasets import family_scenario
from hybridplan.datasets.builtin import random_scenario
from hybridplan.search.oracle import shortest_path


def _time(sc, method, repeats):
    shortest_path(sc, method=method)  # warm-up (imports, caches)
    times = []
    res = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = shortest_path(sc, method=method)
        times.append(time.perf_counter() - t0)
    return times, res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per world (full graph, >= 1000 circles: at most 2)")
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 300, 1000, 3000, 10000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--families", nargs="*", default=["dense-1000", "maze", "rect-passages", "nonconvex"])
    ap.add_argument("--methods", nargs="+", default=["lazy"], choices=["lazy", "full"])
    args = ap.parse_args(argv)
    print("| world | seed | method | median ms | min ms | max ms | nodes | edges | status | length |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---|---:|")
    groups = [(f"random-{n}", n, lambda n, s: random_scenario(n, seed=s)) for n in args.sizes]
    groups += [(f, 1000 if f == "dense-1000" else 0, lambda f, s: family_scenario(f, s)) for f in args.families]
    summary = []
    for label, key, make in groups:
        for method in args.methods:
            medians = []
            for seed in args.seeds:
                sc = make(key if label.startswith("random-") else label, seed)
                n = len(sc.world.obstacles)
                reps = max(1, min(args.repeats, 2) if (n >= 1000 and method == "full") else args.repeats)
                times, res = _time(sc, method, reps)
                med = 1e3 * statistics.median(times)
                medians.append(med)
                print(f"| {label} | {seed} | {method} | {med:.1f} | {1e3 * min(times):.1f} | {1e3 * max(times):.1f} "
                      f"| {res.n_nodes} | {res.n_edges} | {res.status} | {res.length:.6f} |", flush=True)
            summary.append((label, method, statistics.median(medians), max(medians)))
    print()
    print("| world | method | median of medians ms | worst median ms |")
    print("|---|---|---:|---:|")
    for label, method, med, worst in summary:
        print(f"| {label} | {method} | {med:.1f} | {worst:.1f} |")


if __name__ == "__main__":
    main()
