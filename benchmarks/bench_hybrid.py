"""Benchmark of method ``hybrid`` (PSO -> routes -> corridor refinement -> certificate).

Worlds: the built-ins, 20 seeded random worlds of 10-40 circles (radii 2-5 m) in a 100 x 100 m box,
and one 300-circle 100 x 100 world (radii 0.5-2 m). For every world one plan warms the caches,
then ``--repeats`` timed plans with different seeds are made. Reported: median plan time
(``timings["total"]``: PSO + routes + corridor + certification, without the gap's oracle call),
the stages, the gap to the exact oracle, the certified share and the median number of corridor QPs.
``benchmarks/bench_families.py`` covers the hard families, ``bench_speed.py`` the speed targets.

Usage::

    PYTHONPATH=. python benchmarks/bench_hybrid.py [--repeats 3] [--details]
"""

from __future__ import annotations

import argparse
import statistics
import sys

import numpy as np

from hybridplan.datasets.builtin import load_builtin, random_scenario
from hybridplan.planner import optimal_length, plan


def worlds():
    out = [("built-ins", load_builtin(n)) for n in ("yarpiz", "seed-env1", "seed-env2", "seed-env3")]
    for i in range(20):
        n = 10 + round(30 * i / 19)
        out.append(("random 10-40", random_scenario(n, seed=100 + i, radius_range=(2.0, 5.0))))
    out.append(("300 circles", random_scenario(300, seed=7)))
    return out


def run(repeats: int, details: bool) -> str:
    rows = []
    for group, scen in worlds():
        opt = optimal_length(scen)
        plan(scen, "hybrid", seed=0, optimality_gap=False)  # warm
        for rep in range(repeats):
            res = plan(scen, "hybrid", seed=1 + rep, optimality_gap=False)
            gap = 100.0 * (res.length / opt - 1.0) if (opt and res.feasible) else None
            rows.append({
                "group": group, "name": scen.name, "time": res.timings["total"],
                "pso": res.timings.get("pso", 0.0), "graph": res.timings.get("graph", 0.0),
                "corridor": res.timings.get("corridor", 0.0), "certify": res.timings.get("certify", 0.0),
                "gap": gap, "feasible": res.feasible, "pso_feasible": res.stages["pso"].feasible if "pso" in res.stages else None,
                "iters": res.metrics.get("qp_iterations") or 0, "route": res.metrics.get("route"),
                "n_ctrl": res.metrics.get("n_control_points"), "message": res.message,
            })
            if details:
                r = rows[-1]
                print(f"{scen.name:16s} {r['time']*1e3:7.1f} ms (pso {r['pso']*1e3:5.1f}, corridor "
                      f"{r['corridor']*1e3:6.1f}, cert {r['certify']*1e3:5.1f}) QPs={r['iters']:3d} n={r['n_ctrl']} "
                      f"feasible={r['feasible']} route={r['route']} gap={'-' if gap is None else f'{gap:.3f}%'}",
                      file=sys.stderr, flush=True)

    def fmt_ms(x):
        return f"{1e3 * x:.0f}"

    lines = [
        f"hybrid benchmark: {repeats} timed plan(s) per world after one warm-up plan",
        "",
        "| worlds | plans | median time (ms) | median PSO / route / corridor / certify (ms) "
        "| gap median / worst (%) | certified | PSO certified | corridor QPs (median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    groups = ["built-ins", "random 10-40", "300 circles", "all"]

    def pso_share(sel):
        ran = [r["pso_feasible"] for r in sel if r["pso_feasible"] is not None]
        return f"{100 * np.mean(ran):.0f} % of {len(ran)} run" if ran else "not run"

    for g in groups:
        sel = [r for r in rows if g == "all" or r["group"] == g]
        gaps = [r["gap"] for r in sel if r["gap"] is not None]
        med = lambda key: fmt_ms(statistics.median(r[key] for r in sel))  # noqa: E731
        gap_txt = f"{statistics.median(gaps):.3f} / {max(gaps):.3f}" if gaps else "- / -"
        lines.append(
            f"| {g} | {len(sel)} | {med('time')} | {med('pso')} / {med('graph')} / {med('corridor')} / {med('certify')} "
            f"| {gap_txt} "
            f"| {100 * np.mean([r['feasible'] for r in sel]):.0f} % "
            f"| {pso_share(sel)} "
            f"| {statistics.median(r['iters'] for r in sel):.0f} |"
        )
    worst = max((r for r in rows if r["gap"] is not None), key=lambda r: r["gap"], default=None)
    if worst is not None:
        lines += ["", f"worst gap: {worst['name']} ({worst['gap']:.3f} %)"]
    failed = [r for r in rows if not r["feasible"]]
    if failed:
        lines += ["", "not certified:"] + [f"- {r['name']}: {r['message']}" for r in failed]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--details", action="store_true", help="one line per plan on stderr")
    a = ap.parse_args(argv)
    print(run(a.repeats, a.details))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
