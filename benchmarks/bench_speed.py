"""Speed at every size ("milliseconds at every size"): the default method beside OMPL RRT*.

Prints Markdown tables, every measured figure beside its target; medians only, no assertions:

1. the default method (``hp.plan(sc, seed=k)``): plan time (``timings["total"]``, the method alone,
   without the optimality-gap oracle) and gap (``metrics["gap_pct"]``) per world family:
   <= 20 obstacles (the built-ins and the small :func:`hybridplan.datasets.family_scenario`
   families), <= 60 (``hp.random_scenario(60, seed=k)``), 300 and 1000 circles with clearance
   (``dense-clearance``, ``dense-1000``) and the grid maps (``hybridplan/maps/*.json``: the first
   plan on a map in a fresh process, the first plan on a newly loaded map in the warm benchmark
   process, later plans of the same scenario on the loaded map, and new random start-goal queries
   on it, with their gaps to the exact optimum); the default method runs
   its PSO only where it can change the plan (the "PSO ran" column counts the plans where it did),
   so the small worlds are also planned with ``global_search="always"`` (the seed method's order);
2. OMPL RRT* (``method="rrtstar"``) at time limits 0.25, 0.5, 1, 2 and 5 s: its gap at 1 s and 5 s
   and the smallest of those limits at which it reaches the default method's gap on the same
   world and seed (or "not within 5 s"), on the built-ins, random and dense worlds and the grid maps;
3. the exact oracle alone (:func:`hybridplan.search.oracle.shortest_path`) at 1000 and 10 000 circles
   (:data:`ORACLE_WORLDS`: at 10 000 both the default radii, whose goal is walled off, and radii
   giving the 1000-circle world's coverage, with a path): the full graph, the lazy search with its
   compiled loops (the default) and with the NumPy passes in the same run, and the first call in a
   fresh process (which loads Numba);
4. the PSO stage alone (``timings["pso"]``): the default method's where it ran, and the seed
   method's (``pso``, the seed paper's settings), compiled (the default) and with the NumPy kernels
   (``compiled=False``) in the same run, warm and in a fresh process (which loads Numba);
5. plan time against obstacle count (10, 30, 100, 300, 1000 random circles), also as CSV with
   ``--csv``;
6. the cold command line, ``hybridplan plan seed-env1 --seed 0 --out ...`` from process start to
   exit.

"Warm" means in a process that has planned once already (imports loaded, curve-basis caches built);
every timed plan is on a freshly generated world with the oracle's caches cleared
(``oracle.clear_caches()``), so no per-world cache of an earlier plan is reused (except where a row
says so: the grid maps' later plans and new queries). Each item is repeated ``--repeats`` times, fewer when its runs
exceed ``--budget`` seconds (the tables say how many runs a median is over).

Usage::

    python benchmarks/bench_speed.py            # the full set (tens of minutes)
    python benchmarks/bench_speed.py --quick    # a reduced set, about 2 minutes
    python benchmarks/bench_speed.py --quick --csv scaling.csv
"""

from __future__ import annotations

import argparse
import csv
import glob
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import hybridplan as hp
import hybridplan.search.oracle as oracle
from hybridplan.datasets import family_scenario

SMALL_FAMILIES = ("bounds-endpoints", "circles-contact", "rect-passages", "maze", "slit", "nonconvex", "mixed-random")
RRT_LIMITS = (0.25, 0.5, 1.0, 2.0, 5.0)
SCALING = (10, 30, 100, 300, 1000)
MAPS = sorted(glob.glob(str(Path(hp.__file__).parent / "maps" / "*.json")))

TARGET = {
    "<= 20": 20e-3, "<= 60": 50e-3, "300": 0.3, "1000": 1.0, "cli": 1.0,
    "oracle 1000": 50e-3, "oracle 10000": 1.0, "grid first": 0.5, "grid later": 0.1, "pso": 5e-3,
}


# --------------------------------------------------------------------------------------------
# helpers


def _median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def _ms(seconds) -> str:
    if seconds is None:
        return "n/a"
    return f"{1e3 * seconds:.0f} ms" if seconds >= 0.1 else f"{1e3 * seconds:.1f} ms"


def _vs(seconds, target) -> str:
    """``measured (target <= T, met/missed)``."""
    if seconds is None:
        return f"n/a (target <= {_ms(target)})"
    return f"{_ms(seconds)} (target <= {_ms(target)}, {'met' if seconds <= target else 'missed'})"


def _gap(g) -> str:
    return "n/a" if g is None else f"{g:.3f} %"


def _table(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def _plan_fresh(make, seed, method=hp.DEFAULT_METHOD, **kw):
    """Plan a freshly generated world (``make()``) with the oracle cache cleared."""
    sc = make()
    oracle.clear_caches()
    return hp.plan(sc, method, seed=seed, **kw)


def _repeat(fn, repeats, budget):
    """``fn()`` up to ``repeats`` times, stopping once the runs took more than ``budget`` seconds."""
    out, spent = [], 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        out.append(fn())
        spent += time.perf_counter() - t0
        if spent > budget:
            break
    return out


class Family:
    """One row of the default-method table: plans over worlds x seeds x repeats."""

    def __init__(self, label, target, options=None):
        self.label, self.target, self.options = label, target, options
        self.times, self.gaps, self.pso, self.feasible, self.runs, self.worlds = [], [], [], 0, 0, set()
        self.pso_ran = 0  # plans whose PSO stage ran (by default only where it can change the plan)
        self.results = {}  # (world, seed) -> median gap of the default method

    def run(self, world, make, seeds, repeats, budget):
        for k in seeds:
            results = _repeat(lambda: _plan_fresh(make, k, options=self.options), repeats, budget)
            self.times.append(_median([r.timings["total"] for r in results]))
            self.pso.append(_median([r.timings.get("pso") for r in results]))
            self.pso_ran += sum("pso" in r.timings for r in results)
            gap = results[0].metrics.get("gap_pct")  # seeded: every repeat gives the same path
            self.gaps.append(gap)
            self.results[(world, k)] = gap
            self.feasible += int(results[0].feasible)
            self.runs += len(results)
            self.worlds.add(world)

    def row(self):
        n = len(self.times)
        return [self.label, len(self.worlds), n, self.runs, _vs(_median(self.times), self.target),
                _gap(_median(self.gaps)), f"{self.feasible}/{n}", f"{self.pso_ran}/{self.runs}",
                _ms(_median(self.pso))]


# --------------------------------------------------------------------------------------------
# sections


def default_method(args):
    seeds = range(args.seeds)
    fams = {}
    # <= 20 obstacles: the built-ins and the small families' worlds with at most 20 obstacles
    small, mid = Family("<= 20 obstacles (built-ins, small families)", TARGET["<= 20"]), \
        Family("<= 60 obstacles (random_scenario(60, seed=k))", TARGET["<= 60"])
    for name in hp.builtin_names():
        small.run(name, lambda name=name: hp.load_builtin(name), seeds, args.repeats, args.budget)
    mixed = Family("21-60 obstacles (small families' larger worlds)", TARGET["<= 60"])
    for fam in SMALL_FAMILIES:
        for w in range(args.worlds):
            make = lambda fam=fam, w=w: family_scenario(fam, w)  # noqa: E731
            n = len(make().world.obstacles)
            target = small if n <= 20 else mixed if n <= 60 else None
            if target is not None:
                target.run(f"{fam}-{w}", make, seeds, args.repeats, args.budget)
    for w in range(max(2, args.worlds)):
        mid.run(f"random-60-{w}", lambda w=w: hp.random_scenario(60, seed=w), seeds, args.repeats, args.budget)
    fams["small"], fams["mid"] = small, mid
    dense = Family("300 circles with clearance (dense-clearance)", TARGET["300"])
    d1000 = Family("1000 circles with clearance (dense-1000)", TARGET["1000"])
    big_seeds = range(min(args.seeds, args.big_seeds))
    for w in range(args.big_worlds):
        dense.run(f"dense-clearance-{w}", lambda w=w: family_scenario("dense-clearance", w), big_seeds, args.repeats,
                  args.budget)
        d1000.run(f"dense-1000-{w}", lambda w=w: family_scenario("dense-1000", w), big_seeds, args.repeats, args.budget)
    fams["dense"], fams["d1000"] = dense, d1000
    rows = [f.row() for f in (small, mixed, mid, dense, d1000) if f.times]
    print("## Default method (`hp.plan(sc, seed=k)`), warm\n")
    print(_table(["family", "worlds", "world x seed", "plans run", "median plan time", "median gap", "certified",
                  "PSO ran", "median PSO stage (where it ran)"], rows))
    print()
    # the same small worlds with the PSO run first on every plan, as the seed method does
    always = Family("<= 20 obstacles, `global_search=\"always\"`", TARGET["<= 20"], {"global_search": "always"})
    for name in hp.builtin_names():
        always.run(name, lambda name=name: hp.load_builtin(name), seeds, args.repeats, args.budget)
    for fam in SMALL_FAMILIES:
        for w in range(args.worlds):
            make = lambda fam=fam, w=w: family_scenario(fam, w)  # noqa: E731
            if len(make().world.obstacles) <= 20:
                always.run(f"{fam}-{w}", make, seeds, args.repeats, args.budget)
    print("### The same, with the PSO stage run on every plan\n")
    print(_table(["family", "worlds", "world x seed", "plans run", "median plan time", "median gap", "certified",
                  "PSO ran", "median PSO stage"], [always.row()]))
    print()
    fams["always"] = always
    return fams


def grid_maps(args):
    rows = []
    for path in MAPS:
        name = Path(path).stem
        code = ("import json, time\nt0 = time.perf_counter()\nimport hybridplan as hp\n"
                f"sc = hp.load_scenario({path!r})\nt1 = time.perf_counter()\n"
                "r = hp.plan(sc, seed=0)\nt2 = time.perf_counter()\n"
                "print(json.dumps({'load': t1 - t0, 'plan': t2 - t1, 'method': r.timings['total'], "
                "'feasible': bool(r.feasible)}))")
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            rows.append([name, "error: " + (proc.stderr.strip().splitlines() or ["?"])[-1], "", "", "", ""])
            continue
        cold = json.loads(proc.stdout.strip().splitlines()[-1])
        t1 = time.perf_counter()
        sc = hp.load_scenario(path)
        hp.plan(sc, seed=0)  # the first plan on this map in this (warm) process: every per-map table built
        new_map = time.perf_counter() - t1
        seeds = iter(range(1, 1000))
        later = _repeat(lambda: hp.plan(sc, seed=next(seeds)), args.repeats, args.budget)
        later_t = _median([r.timings["total"] for r in later])
        gaps = [r.metrics.get("gap_pct") for r in later if r.feasible and r.metrics.get("gap_pct") is not None]
        # new queries on the loaded map: random free start and goal (seeded), each a new scenario
        queries = [hp.plan(q, seed=0) for q in _map_queries(sc, QUERIES)]
        q_gaps = [r.metrics.get("gap_pct") for r in queries if r.feasible and r.metrics.get("gap_pct") is not None]
        rows.append([name, _vs(cold["load"] + cold["plan"], TARGET["grid first"]),
                     f"{_ms(cold['load'])} + {_ms(cold['plan'])}, process {_ms(wall)}",
                     _vs(new_map, TARGET["grid first"]),
                     f"{_vs(later_t, TARGET['grid later'])} ({len(later)} runs)",
                     f"{sum(r.feasible for r in later)}/{len(later)}",
                     _gap(_median(gaps)) if gaps else "n/a",
                     f"{_vs(_median([r.timings['total'] for r in queries]), TARGET['grid later'])}, "
                     f"max {_ms(max(r.timings['total'] for r in queries))}",
                     f"{sum(r.feasible for r in queries)}/{len(queries)}",
                     f"{_gap(_median(q_gaps))} / {_gap(max(q_gaps))}" if q_gaps else "n/a"])
    print("## Grid maps (`hybridplan/maps/*.json`), default method\n")
    print("First plan: a fresh process, `import hybridplan`, `load_scenario` and the first `plan` (lazy imports "
          "included). New map: `load_scenario` and the first `plan` of the map in this warm process (imports done, "
          "every per-map table built again). Later: plans of the same scenario on the loaded map (seeds 1, 2, ...; "
          "the oracle's path of the scenario is cached). New queries: %d random free starts and goals on the loaded "
          "map (seeded), each a new scenario (the oracle runs for each; its per-map tables are shared).\n" % QUERIES)
    print(_table(["map", "first plan (load + plan)", "load + plan, process wall", "new map, warm process",
                  "later plans (median)", "certified (later)", "gap (later, median)", "new queries (median)",
                  "certified (queries)", "gap (queries, median / max)"], rows))
    print()


#: new start-goal queries per grid map (:func:`grid_maps`)
QUERIES = 8


def _map_queries(sc, n, seed=0):
    """``n`` scenarios on ``sc``'s map with random starts and goals 0.05 m clear of the clearance."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = sc.world.bounds
    out = []
    while len(out) < 2 * n:
        p = rng.uniform((x0, y0), (x1, y1))
        if float(sc.world.clearance(p[None])[0]) > sc.clearance + 0.05:
            out.append((float(p[0]), float(p[1])))
    return [sc.replace(start=out[2 * k], goal=out[2 * k + 1]) for k in range(n)]


def rrt_star(args, fams):
    """RRT* at increasing time limits beside the default method's gap on the same world and seed."""
    worlds = [("seed-env1", lambda: hp.load_builtin("seed-env1"), "small"),
              ("random-60-0", lambda: hp.random_scenario(60, seed=0), "mid")]
    if not args.quick:
        worlds = ([(n, lambda n=n: hp.load_builtin(n), "small") for n in hp.builtin_names()]
                  + [("random-60-0", lambda: hp.random_scenario(60, seed=0), "mid"),
                     ("random-60-1", lambda: hp.random_scenario(60, seed=1), "mid"),
                     ("dense-clearance-0", lambda: family_scenario("dense-clearance", 0), "dense")]
                  + [(Path(m).stem, lambda m=m: hp.load_scenario(m), "grid") for m in MAPS])
    rows = []
    for world, make, fam in worlds:
        for k in range(args.rrt_seeds):
            known = fams[fam].results if fam in fams else {}
            hyb = known[(world, k)] if (world, k) in known else _plan_fresh(make, k).metrics.get("gap_pct")
            gaps = {}
            for limit in RRT_LIMITS:
                r = _plan_fresh(make, k, "rrtstar", time_limit=limit)
                gaps[limit] = r.metrics.get("gap_pct") if r.feasible else None
            reach = next((f"{t:g} s" for t in RRT_LIMITS if gaps[t] is not None and hyb is not None and gaps[t] <= hyb),
                         "not within 5 s")
            rows.append([world, k, _gap(hyb), _gap(gaps[1.0]), _gap(gaps[5.0]), reach,
                         ", ".join(f"{t:g} s: {_gap(gaps[t])}" for t in RRT_LIMITS)])
    print("## OMPL RRT* (`method=\"rrtstar\"`) against the default method's gap\n")
    print("RRT* runs once per time limit (each in its own child process, OMPL's default isolation); "
          "'reaches' is the smallest limit whose path is certified and at most the default method's gap.\n")
    print(_table(["world", "seed", "default method gap", "RRT* gap at 1 s", "RRT* gap at 5 s", "RRT* reaches it at",
                  "RRT* gap by time limit"], rows))
    print()


def _fresh_oracle_seconds(n: int, compiled: bool) -> float:
    """The lazy oracle on ``hp.random_scenario(n, seed=0)`` in a fresh interpreter (its first call:
    with the compiled loops it loads Numba there)."""
    code = ("import time, hybridplan as hp\n"
            "from hybridplan.search import oracle\n"
            "from hybridplan.search.oracle import reach\n"
            f"reach.COMPILED = {compiled}\n"
            f"sc = hp.random_scenario({n}, seed=0)\n"
            "t = time.perf_counter(); oracle.shortest_path(sc); print(time.perf_counter() - t)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    return float(proc.stdout.strip().splitlines()[-1])


#: the oracle's worlds: ``hp.random_scenario(n, seed=0, **kwargs)`` (label, n, kwargs, target). The
#: default radii (0.5 to 2 in a 100 x 100 box) cover the box more than once at 10 000 circles: that
#: world's goal is walled off (its search only proves it); the radii shrunk by sqrt(10) give it the
#: coverage of the 1000-circle world, and a path
ORACLE_WORLDS = (
    ("1000", 1000, {}, "oracle 1000"),
    ("10 000 (walled off)", 10_000, {}, "oracle 10000"),
    ("10 000, radii / sqrt(10) (the 1000 world's coverage)", 10_000,
     {"radius_range": (0.5 / 10 ** 0.5, 2.0 / 10 ** 0.5)}, "oracle 10000"),
)


def oracle_alone(args):
    from hybridplan.search.oracle import reach

    rows = []
    for label, n, kwargs, key in ORACLE_WORLDS:
        target = TARGET[key]
        t0 = time.perf_counter()
        hp.random_scenario(n, seed=0, **kwargs)
        gen = time.perf_counter() - t0
        if gen > 30:
            rows.append([label, "default", f"skipped: the world took {gen:.0f} s to generate", "", ""])
            continue
        # the lazy search with its compiled loops (the default) and with the NumPy passes, in turn
        runs = (("full", True, "`full`"), ("lazy", True, "`lazy` (default)"),
                ("lazy", False, "`lazy`, NumPy passes (`reach.COMPILED = False`)"))
        if kwargs:  # (the full graph of a solvable 10 000-circle world: 2 * 10^8 candidate bitangents)
            rows.append([label, "`full`", "not run (2 * 10^8 candidate bitangents)", "", ""])
            runs = runs[1:]
        for method, compiled, method_label in runs:
            times, res = [], []

            def once():
                sc = hp.random_scenario(n, seed=0, **kwargs)
                reach.COMPILED = compiled
                oracle.clear_caches()
                try:
                    t = time.perf_counter()
                    res.append(oracle.shortest_path(sc, method=method))
                    times.append(time.perf_counter() - t)
                finally:
                    reach.COMPILED = True

            _repeat(once, args.repeats, args.budget)
            r = res[0]
            rows.append([label, method_label, _vs(_median(times), target),
                         f"{'solved' if r.solved else 'no path'}" + (f", length {r.length:.3f}" if r.solved else ""),
                         len(times)])
    for compiled in (True, False):
        fresh = [_fresh_oracle_seconds(1000, compiled) for _ in range(args.cli_runs)]
        rows.append(["1000", "`lazy`, the first call in a fresh process" + (" (loads Numba)" if compiled else
                                                                          ", NumPy passes"),
                     _ms(_median(fresh)), "", len(fresh)])
    print("## The exact oracle alone (`hybridplan.search.oracle.shortest_path(hp.random_scenario(n, seed=0, ...))`)\n")
    print("At 10 000 circles the default radii (0.5 to 2 in the 100 x 100 box) cover the box more than once: the "
          "goal is walled off and the search only proves it. The world with the radii shrunk by sqrt(10) has the "
          "1000-circle world's coverage and a path.\n")
    print("In worlds with reach bounds (150 disks and more) the lazy search runs its hot loops compiled "
          "(Numba, `hybridplan.search.oracle.compiled`); the NumPy passes give the same path bit for bit.\n")
    print(_table(["world (circles)", "method", "median time", "result", "runs"], rows))
    print()


def _fresh_pso_seconds(compiled: bool) -> float:
    """The seed method's PSO stage on seed-env1 in a fresh interpreter (Numba loaded there or not)."""
    code = ("import hybridplan as hp\n"
            f"r = hp.plan('seed-env1', 'pso', seed=0, optimality_gap=False, options={{'compiled': {compiled}}})\n"
            "print(r.timings['pso'])")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    return float(proc.stdout.strip().splitlines()[-1])


def pso_stage(args, fams):
    rows = []
    for name in hp.builtin_names():
        t, t_numpy = [], []
        for k in range(args.seeds):
            # the compiled loops (the default) and the NumPy kernels, alternately in the same run
            for compiled, into in ((True, t), (False, t_numpy)):
                opts = {"compiled": compiled}
                rs = _repeat(lambda: hp.plan(name, "pso", seed=k, optimality_gap=False, options=opts),
                             args.repeats, args.budget)
                into.append(_median([r.timings["pso"] for r in rs]))
        rows.append([f"`pso` (seed settings: 50 particles, 100 iterations) on {name}", _vs(_median(t), TARGET["pso"]),
                     _ms(_median(t_numpy))])
    fresh = [_fresh_pso_seconds(True) for _ in range(args.cli_runs)]
    fresh_numpy = [_fresh_pso_seconds(False) for _ in range(args.cli_runs)]
    rows.append([f"`pso` on seed-env1, the first plan in a fresh process ({len(fresh)} processes: loads Numba)",
                 _ms(_median(fresh)), _ms(_median(fresh_numpy))])
    for key in ("always", "small", "mid", "dense", "d1000"):
        f = fams[key]
        rows.append([f"default method's PSO stage, {f.label} (ran in {f.pso_ran} of {f.runs} plans)",
                     _vs(_median(f.pso), TARGET["pso"]), ""])
    print("## The PSO stage alone (`result.timings[\"pso\"]`)\n")
    print("The swarm runs as compiled loops (Numba) by default: a global-best swarm with no callback or time "
          "limit runs all its iterations in one compiled call (`hybridplan.search.pso_step.gbest_loop`). The last "
          "column runs the NumPy kernels and the Python loop (`options={\"compiled\": False}`), which give the "
          "same swarm bit for bit.\n")
    print(_table(["what", "median PSO time (compiled, default)", "NumPy kernels"], rows))
    print()


def scaling(args):
    rows, csv_rows = [], []
    seeds = range(min(args.seeds, args.big_seeds))
    for n in SCALING:
        for w in range(args.scaling_worlds):
            for k in seeds:
                rs = _repeat(lambda: _plan_fresh(lambda: hp.random_scenario(n, seed=w), k), args.repeats, args.budget)
                t = _median([r.timings["total"] for r in rs])
                gap = rs[0].metrics.get("gap_pct")
                csv_rows.append({"n_obstacles": n, "world_seed": w, "seed": k, "runs": len(rs),
                                 "median_plan_s": t, "gap_pct": gap, "feasible": bool(rs[0].feasible)})
        these = [r for r in csv_rows if r["n_obstacles"] == n]
        target = TARGET["<= 20"] if n <= 20 else TARGET["<= 60"] if n <= 60 else TARGET["300"] if n <= 300 else TARGET["1000"]
        rows.append([n, len(these), _vs(_median([r["median_plan_s"] for r in these]), target),
                     _gap(_median([r["gap_pct"] for r in these])), f"{sum(r['feasible'] for r in these)}/{len(these)}"])
    print("## Plan time against obstacle count (`hp.random_scenario(n, seed=w)`, 100 x 100 m, no clearance)\n")
    print(_table(["circles", "worlds x seeds", "median plan time", "median gap", "certified"], rows))
    print()
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(csv_rows[0]))
            wr.writeheader()
            wr.writerows(csv_rows)
        print(f"(scaling rows written to {args.csv})\n")


def cold_cli(args, tmp="/tmp"):
    exe = shutil.which("hybridplan", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "hybridplan.cli"]
    out = os.path.join(tmp, f"bench_speed_{os.getpid()}.json")
    cmd += ["plan", "seed-env1", "--seed", "0", "--out", out]
    times = []
    for _ in range(args.cli_runs):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        times.append(time.perf_counter() - t0)
        if proc.returncode not in (0, 1):
            print(f"CLI failed: {proc.stderr.strip()}")
            break
    if os.path.exists(out):
        os.remove(out)
    print("## Cold command line (`hybridplan plan seed-env1 --seed 0 --out r.json`, process start to exit)\n")
    print(_table(["runs", "median", "min", "max"],
                 [[len(times), _vs(_median(times), TARGET["cli"]), _ms(min(times)), _ms(max(times))]]))
    print(f"\n(`PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')}`: when set, hybridplan's own "
          "sources are compiled at every start)\n")


# --------------------------------------------------------------------------------------------


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a reduced set (about 2 minutes)")
    parser.add_argument("--csv", default=None, help="write the obstacle-count scaling rows here")
    parser.add_argument("--seeds", type=int, default=None, help="planner seeds per world (default 5, quick 1)")
    parser.add_argument("--repeats", type=int, default=None, help="repeats per plan (default 5, quick 3)")
    parser.add_argument("--budget", type=float, default=None,
                        help="stop repeating an item once its runs took this many seconds (default 20, quick 2)")
    parser.add_argument("--only", default=None,
                        help="comma-separated sections: default,grid,rrt,oracle,pso,scaling,cli (default: all)")
    args = parser.parse_args(argv)
    q = args.quick
    args.seeds = args.seeds or (1 if q else 5)
    args.repeats = args.repeats or (3 if q else 5)
    args.budget = args.budget if args.budget is not None else (2.0 if q else 20.0)
    args.worlds = 1 if q else 5            # worlds per small family
    args.big_worlds = 1 if q else 3        # dense-clearance / dense-1000 worlds
    args.big_seeds = 1 if q else 3         # seeds on the big worlds and in the scaling sweep
    args.scaling_worlds = 1 if q else 3
    args.rrt_seeds = 1 if q else 3
    args.cli_runs = 3 if q else 10
    only = set(args.only.split(",")) if args.only else {"default", "grid", "rrt", "oracle", "pso", "scaling", "cli"}

    import scipy

    t_start = time.perf_counter()
    load = os.getloadavg()
    print(f"# bench_speed{' --quick' if q else ''}\n")
    print(f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"{os.cpu_count()} CPUs, load average at start {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} "
          "(1 / 5 / 15 min; a load above the CPU count means other jobs share the machine and every "
          "time below is inflated). Seeds per world: {0}, repeats: {1}, repeat budget {2:g} s.\n"
          .format(args.seeds, args.repeats, args.budget))

    if "cli" in only:  # first, before this process warms the disk cache any further
        cold_cli(args)
    hp.plan("seed-env1", seed=0)  # warm-up: imports, curve-basis caches
    fams = default_method(args) if ({"default", "rrt", "pso"} & only) else {}
    if "grid" in only:
        grid_maps(args)
    if "rrt" in only:
        rrt_star(args, fams)
    if "oracle" in only:
        oracle_alone(args)
    if "pso" in only:
        pso_stage(args, fams)
    if "scaling" in only:
        scaling(args)
    load = os.getloadavg()
    print(f"Finished in {time.perf_counter() - t_start:.0f} s; load average at the end {load[0]:.2f} / {load[1]:.2f} / "
          f"{load[2]:.2f}.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
