"""The default method and OMPL RRT* on the hard world families (:mod:`hybridplan.datasets`).

For every family, ``--worlds`` seeded worlds (world seeds ``0 .. K-1``) are planned with the
default method (``hp.plan(sc, method="hybrid", seed=k)``), warm: one plan of a small world is made
first so that the NLP and basis caches are built, and with OMPL's RRT* at ``--rrt-time`` seconds
(``method="rrtstar", time_limit=..., seed=k``). Reported per family: the certified share, the gap
to the exact optimum (``metrics["gap_pct"]``) median and worst, the warm plan time
(``timings["total"]``, without the oracle) median and max; RRT*'s certified share and median gap;
then every world that was not certified (family, seed, method, status, message). Medians only,
no assertions.

Usage::

    python benchmarks/bench_families.py [--families maze,slit] [--worlds 20] [--rrt-time 1.0] [--out table.md]
    python benchmarks/bench_families.py --worlds 3 --families maze,slit          # quick
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import hybridplan as hp
from hybridplan.datasets import FAMILIES, family_scenario


def _median(xs):
    return statistics.median(xs) if xs else None


def _fmt(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def _run(sc, method, seed, time_limit=None):
    try:
        return hp.plan(sc, method=method, seed=seed, time_limit=time_limit), None
    except Exception as exc:  # a run that raises is reported, not fatal
        return None, f"{type(exc).__name__}: {exc}"


def bench(families, worlds, rrt_time, rrt=True, log=sys.stderr):
    """Rows of the table and the list of failures."""
    hp.plan(family_scenario("circles-contact", 0), method="hybrid", seed=0)  # warm the caches
    rows, failures = [], []
    for fam in families:
        hyb = {"ok": 0, "gaps": [], "times": []}
        rrts = {"ok": 0, "gaps": [], "n": 0}
        t0 = time.perf_counter()
        for k in range(worlds):
            sc = family_scenario(fam, k)
            res, err = _run(sc, "hybrid", k)
            if res is None:
                failures.append((fam, k, "hybrid", "error", err))
            else:
                hyb["times"].append(1e3 * res.timings["total"])
                if res.feasible:
                    hyb["ok"] += 1
                    if res.metrics.get("gap_pct") is not None:
                        hyb["gaps"].append(res.metrics["gap_pct"])
                else:
                    failures.append((fam, k, "hybrid", res.status.value, res.message))
            if rrt:
                rrts["n"] += 1
                res, err = _run(sc, "rrtstar", k, rrt_time)
                if res is None:
                    failures.append((fam, k, "rrtstar", "error", err))
                elif res.feasible:
                    rrts["ok"] += 1
                    if res.metrics.get("gap_pct") is not None:
                        rrts["gaps"].append(res.metrics["gap_pct"])
                else:
                    failures.append((fam, k, "rrtstar", res.status.value, res.message))
        print(f"{fam}: {worlds} worlds in {time.perf_counter() - t0:.1f} s", file=log, flush=True)
        rows.append({
            "family": fam, "worlds": worlds,
            "hyb_share": hyb["ok"] / worlds, "hyb_gap_med": _median(hyb["gaps"]),
            "hyb_gap_max": max(hyb["gaps"]) if hyb["gaps"] else None,
            "hyb_t_med": _median(hyb["times"]), "hyb_t_max": max(hyb["times"]) if hyb["times"] else None,
            "rrt_share": rrts["ok"] / rrts["n"] if rrts["n"] else None, "rrt_gap_med": _median(rrts["gaps"]),
        })
    return rows, failures


def table(rows, failures, rrt_time) -> str:
    head = ("| family | worlds | hybrid certified | hybrid gap median [%] | hybrid gap worst [%] "
            "| hybrid time median [ms] | hybrid time max [ms] "
            f"| RRT* {rrt_time:g} s certified | RRT* gap median [%] |")
    lines = [head, "|" + " --- |" * 9]
    for r in rows:
        share = "-" if r["rrt_share"] is None else f"{100 * r['rrt_share']:.0f} %"
        lines.append(
            f"| {r['family']} | {r['worlds']} | {100 * r['hyb_share']:.0f} % | {_fmt(r['hyb_gap_med'], 3)} "
            f"| {_fmt(r['hyb_gap_max'], 3)} | {_fmt(r['hyb_t_med'], 0)} | {_fmt(r['hyb_t_max'], 0)} "
            f"| {share} | {_fmt(r['rrt_gap_med'], 2)} |")
    lines += ["", f"Worlds not certified ({len(failures)}):", ""]
    if not failures:
        lines.append("- none")
    for fam, seed, method, status, msg in failures:
        msg = " ".join(str(msg).split())
        lines.append(f"- {fam} seed {seed} ({method}): {status}: {msg[:200]}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--families", default=",".join(FAMILIES),
                    help=f"comma-separated families (default all: {', '.join(FAMILIES)})")
    ap.add_argument("--worlds", type=int, default=20, help="seeded worlds per family (default 20)")
    ap.add_argument("--rrt-time", type=float, default=1.0, help="RRT* time limit, s (default 1)")
    ap.add_argument("--no-rrt", action="store_true", help="skip RRT*")
    ap.add_argument("--out", help="also write the table to this markdown file")
    args = ap.parse_args(argv)
    fams = [f.strip() for f in args.families.split(",") if f.strip()]
    unknown = [f for f in fams if f not in FAMILIES]
    if unknown or args.worlds < 1 or args.rrt_time <= 0:
        ap.error(f"unknown families {unknown}" if unknown else "--worlds >= 1 and --rrt-time > 0 expected")
    rows, failures = bench(fams, args.worlds, args.rrt_time, rrt=not args.no_rrt)
    text = table(rows, failures, args.rrt_time)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(f"# hybridplan on the hard world families\n\n`{' '.join(sys.argv)}`\n\n{text}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
