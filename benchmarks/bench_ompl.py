"""Benchmark of the OMPL baselines against the project's own method, printed as a Markdown table.

Every OMPL planner runs at every budget on every built-in scenario with several seeds (each run in
a fresh worker process, the default isolation); beside them runs ``hybrid`` when it is registered,
else ``pso``, with the same budgets and seeds. Per (scenario, method, budget) the table gives the
share of certified runs and, over the certified runs, the median length, gap to the exact oracle
(when the oracle applies), solve time, and maximum / total turning angle.

Usage::

    PYTHONPATH=. python benchmarks/bench_ompl.py                       # full: 0.5, 1, 5 s x 5 seeds
    PYTHONPATH=. python benchmarks/bench_ompl.py --budgets 0.5,1 --seeds 2 --scenarios seed-env1

The full run takes roughly (sum of budgets + ~0.3 s start-up) x seeds x planners x scenarios.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

from hybridplan.methods.ompl import PLANNERS
from hybridplan.datasets.builtin import builtin_names, load_builtin
from hybridplan.planner import plan
from hybridplan.methods.registry import method_names


def _median(values):
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(vals) if vals else None


def _fmt(x, spec=".3f"):
    return "–" if x is None else format(x, spec)


def _reference_method() -> str | None:
    names = method_names()
    for m in ("hybrid", "pso"):
        if m in names:
            return m
    return None


def _run_one(scenario, method, seed, budget):
    try:
        return plan(scenario, method, seed=seed, time_limit=budget)
    except Exception as exc:  # a broken method must not stop the benchmark
        print(f"  {method} seed={seed} budget={budget}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return None


def _solve_time(res) -> float | None:
    # OMPL reports its planning time (without process start-up); other methods their total
    if res is None:
        return None
    return res.timings.get("solve", res.timings.get("total"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", default="0.5,1,5", help="comma-separated time budgets, seconds")
    ap.add_argument("--seeds", type=int, default=5, help="number of seeds (0 .. n-1)")
    ap.add_argument("--planners", default=",".join(PLANNERS), help="comma-separated OMPL methods")
    ap.add_argument("--scenarios", default="all", help="comma-separated built-in names, or 'all'")
    ap.add_argument("--no-reference", action="store_true", help="skip the hybrid/pso reference runs")
    args = ap.parse_args(argv)

    budgets = [float(b) for b in args.budgets.split(",") if b]
    seeds = list(range(args.seeds))
    planners = [p for p in args.planners.split(",") if p]
    for p in planners:
        if p not in PLANNERS:
            ap.error(f"unknown planner {p!r}; choose from {list(PLANNERS)}")
    scenarios = list(builtin_names()) if args.scenarios == "all" else [s for s in args.scenarios.split(",") if s]
    ref = None if args.no_reference else _reference_method()
    methods = planners + ([ref] if ref else [])

    rows = []
    t_start = time.perf_counter()
    for name in scenarios:
        scen = load_builtin(name)
        for method in methods:
            for budget in budgets:
                results = [_run_one(scen, method, s, budget) for s in seeds]
                ok = [r for r in results if r is not None and r.feasible]
                rows.append({
                    "scenario": name,
                    "method": method,
                    "budget": budget,
                    "certified": f"{len(ok)}/{len(results)}",
                    "length": _median([r.length for r in ok]),
                    "gap": _median([r.metrics.get("gap_pct") for r in ok]),
                    "solve": _median([_solve_time(r) for r in results]),
                    "max_turn": _median([math.degrees(r.metrics["max_turning_angle"]) for r in ok
                                         if r.metrics.get("max_turning_angle") is not None]),
                    "total_turn": _median([math.degrees(r.metrics["total_turning_angle"]) for r in ok
                                           if r.metrics.get("total_turning_angle") is not None]),
                    "first": _median([r.metrics.get("time_to_first_solution") for r in ok]),
                })
                print(f"  done {name} {method} {budget:g}s", file=sys.stderr)

    print(f"Budgets {budgets} s, seeds {seeds}, reference method: {ref or 'none'}; medians over certified runs; "
          f"turning angles in degrees; run time {time.perf_counter() - t_start:.0f} s.\n")
    print("| scenario | method | budget s | certified | median length | median gap % | median solve s "
          "| median 1st sol. s | median max turn ° | median total turn ° |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['scenario']} | {r['method']} | {r['budget']:g} | {r['certified']} | {_fmt(r['length'])} "
              f"| {_fmt(r['gap'], '.2f')} | {_fmt(r['solve'])} | {_fmt(r['first'])} | {_fmt(r['max_turn'], '.1f')} "
              f"| {_fmt(r['total_turn'], '.1f')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
