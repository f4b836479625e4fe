"""The seed configuration (50 particles, 100 iterations, w = 1 damped by 0.98, c1 = c2 = 1.5,
3 free B-spline control points) on every built-in scenario over 20 seeds.

Prints a Markdown table: median / min / max of length, seed cost, violation and time (the PSO stage
alone, and the whole ``plan()`` call with certification), the share of seeds whose path is
collision-free at its samples (violation 0, the seed's criterion) and the share certified feasible
as a continuous curve.

    python benchmarks/bench_pso.py [--seeds 20] [--method pso] [--scenarios yarpiz,seed-env1]
"""

from __future__ import annotations

import argparse

import numpy as np

import hybridplan as hp


def _mmm(values, fmt):
    v = np.asarray(values, dtype=float)
    return f"{fmt.format(np.median(v))} / {fmt.format(v.min())} / {fmt.format(v.max())}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--method", default="pso")
    parser.add_argument("--scenarios", default=",".join(hp.builtin_names()))
    args = parser.parse_args(argv)

    names = [s for s in args.scenarios.split(",") if s]
    # warm-up: basis matrices are cached per curve family, imports are loaded once
    hp.plan(names[0], args.method, seed=0, optimality_gap=False)
    print(f"method `{args.method}`, {args.seeds} seeds per scenario; median / min / max\n")
    print("| scenario | length [m] | seed cost | violation | PSO time [ms] | plan() time [ms] | collision-free at samples | certified |")
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        rows = [hp.plan(name, args.method, seed=s, optimality_gap=False) for s in range(args.seeds)]
        length = [r.length for r in rows]
        cost = [r.metrics["cost"] for r in rows]
        viol = [r.metrics["violation"] for r in rows]
        t_pso = [1e3 * r.timings["pso"] for r in rows]
        t_all = [1e3 * r.timings["total"] for r in rows]
        free = np.mean([v == 0 for v in viol])
        cert = np.mean([r.feasible for r in rows])
        print(f"| {name} | {_mmm(length, '{:.4f}')} | {_mmm(cost, '{:.4f}')} | {_mmm(viol, '{:.2e}')} | "
              f"{_mmm(t_pso, '{:.1f}')} | {_mmm(t_all, '{:.1f}')} | {100 * free:.0f} % | {100 * cert:.0f} % |")


if __name__ == "__main__":
    main()
