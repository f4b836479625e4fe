"""Time :func:`hybridplan.search.oracle.shortest_path` against the number of circles, and on families.

Scaling worlds: :func:`hybridplan.datasets.builtin.random_scenario` (100 x 100, radii 0.5-2.0, start
and goal 5 % inside opposite corners) for each size and seed; from about 3000 circles these worlds are
walled off (the answer is ``unreachable``, which the lazy search must prove by exhausting the start's
component); ``--coverage-sizes`` gives worlds of those sizes with the radii shrunk by
``sqrt(n / 1000)``, the 1000-circle world's coverage (solvable at every size). Families (``--families``): :func:`hybridplan.datasets.family_scenario` for each seed, e.g.
``dense-1000``, ``maze``, ``rect-passages``, ``nonconvex``. Built-in worlds (``--builtins``):
:func:`hybridplan.load_builtin` by name, e.g. ``seed-env1`` (one world each, the seeds ignored). Each world is solved once to warm up and
then timed ``--repeats`` times with ``time.perf_counter``; prints a Markdown table of the median, min and
max wall time with the graph size, the status and the path length, and per size or family the median
of the per-world medians.

Run as ``python benchmarks/bench_oracle.py [--repeats N] [--sizes 100 300 ...] [--seeds 0 1 2 3 4]
[--families dense-1000 maze ...] [--builtins seed-env1 ...] [--methods lazy full] [--baseline DIR]``. The machine may be shared:
compare medians, and repeat. ``--baseline DIR`` compares with another checkout's oracle (e.g. ``git
archive main hybridplan/search/oracle | tar -x -C DIR``): its package ``DIR/hybridplan/search/oracle``
is loaded in the same process, beside this one, and the two are timed alternately on every world
(each run of one is followed by a run of the other), so that a changing load hits both alike; the
table then also gives the baseline's median, its status and length, and the speed-up.
"""

from __future__ import annotations

import argparse
import importlib.util
import pathlib
import statistics
import sys
import time

# this checkout's package, not an installed one (a script's own folder, not the current one, is on the path)
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from hybridplan import load_builtin  # noqa: E402
from hybridplan.datasets import family_scenario  # noqa: E402
from hybridplan.datasets.builtin import random_scenario  # noqa: E402
from hybridplan.search.oracle import clear_caches, shortest_path  # noqa: E402


def _load_baseline(root):
    """The oracle package of the checkout at ``root``, imported as ``hybridplan.search._oracle_baseline``
    (its relative imports of the rest of ``hybridplan`` resolve to this checkout's modules)."""
    pkg = pathlib.Path(root) / "hybridplan" / "search" / "oracle"
    name = "hybridplan.search._oracle_baseline"
    spec = importlib.util.spec_from_file_location(name, pkg / "__init__.py", submodule_search_locations=[str(pkg)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod.shortest_path, mod.clear_caches


def _time(sc, method, repeats, solvers):
    """Times of each solver ``(shortest_path, clear_caches)`` of ``solvers`` on ``sc``, run
    alternately; and their last results. Each run starts from a fresh world (the solver's own
    ``clear_caches``: no prepared problem of an earlier run)."""
    for f, _ in solvers:
        f(sc, method=method)  # warm-up (imports, caches)
    times = [[] for _ in solvers]
    res = [None] * len(solvers)
    for _ in range(repeats):
        for k, (f, clear) in enumerate(solvers):
            clear()
            t0 = time.perf_counter()
            res[k] = f(sc, method=method)
            times[k].append(time.perf_counter() - t0)
    return times, res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per world (full graph, >= 1000 circles: at most 2)")
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 300, 1000, 3000, 10000])
    ap.add_argument("--coverage-sizes", type=int, nargs="*", default=[3000, 10000],
                    help="random worlds with the radii shrunk by sqrt(n / 1000): the 1000-circle world's coverage, "
                         "solvable at every size")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--families", nargs="*", default=["dense-1000", "maze", "rect-passages", "nonconvex"])
    ap.add_argument("--builtins", nargs="*", default=[], help="built-in worlds by name (e.g. seed-env1)")
    ap.add_argument("--methods", nargs="+", default=["lazy"], choices=["lazy", "full"])
    ap.add_argument("--baseline", default=None, help="checkout whose oracle is timed alternately with this one")
    args = ap.parse_args(argv)
    print(f"timing {sys.modules[shortest_path.__module__].__file__}"
          + (f" against {args.baseline}" if args.baseline else ""))
    print()
    solvers = [(shortest_path, clear_caches)] + ([_load_baseline(args.baseline)] if args.baseline else [])
    extra = " base median ms | base status | base length | speed-up |" if args.baseline else ""
    print("| world | seed | method | median ms | min ms | max ms | nodes | edges | status | length |" + extra)
    print("|---|---:|---|---:|---:|---:|---:|---:|---|---:|" + ("---:|---|---:|---:|" if args.baseline else ""))
    groups = [(f"random-{n}", n, lambda n, s: random_scenario(n, seed=s)) for n in args.sizes]
    groups += [(f"random-{n}-coverage", n, lambda n, s: random_scenario(
        n, seed=s, radius_range=(0.5 * (1000 / n) ** 0.5, 2.0 * (1000 / n) ** 0.5))) for n in args.coverage_sizes]
    groups += [(f, 1000 if f == "dense-1000" else 0, lambda f, s: family_scenario(f, s)) for f in args.families]
    groups += [(b, -1, lambda b, s: load_builtin(b)) for b in args.builtins]
    summary = []
    for label, key, make in groups:
        for method in args.methods:
            medians, base_medians = [], []
            for seed in (args.seeds if key >= 0 else args.seeds[:1]):
                sc = make(key if label.startswith("random-") else label, seed)
                n = len(sc.world.obstacles)
                reps = max(1, min(args.repeats, 2) if (n >= 1000 and method == "full") else args.repeats)
                all_times, all_res = _time(sc, method, reps, solvers)
                times, res = all_times[0], all_res[0]
                med = 1e3 * statistics.median(times)
                medians.append(med)
                row = (f"| {label} | {seed} | {method} | {med:.1f} | {1e3 * min(times):.1f} | {1e3 * max(times):.1f} "
                       f"| {res.n_nodes} | {res.n_edges} | {res.status} | {res.length:.6f} |")
                if args.baseline:
                    bmed = 1e3 * statistics.median(all_times[1])
                    base_medians.append(bmed)
                    row += f" {bmed:.1f} | {all_res[1].status} | {all_res[1].length:.6f} | {bmed / med:.2f} |"
                print(row, flush=True)
            summary.append((label, method, statistics.median(medians), max(medians),
                            statistics.median(base_medians) if base_medians else None))
    print()
    print("| world | method | median of medians ms | worst median ms |" + (" baseline median of medians ms |"
                                                                           if args.baseline else ""))
    print("|---|---|---:|---:|" + ("---:|" if args.baseline else ""))
    for label, method, med, worst, base in summary:
        print(f"| {label} | {method} | {med:.1f} | {worst:.1f} |" + (f" {base:.1f} |" if base is not None else ""))


if __name__ == "__main__":
    main()
