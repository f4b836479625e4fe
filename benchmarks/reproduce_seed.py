"""The seed paper's Table 2 on our reconstructed maps: path length and time of the seed's PSO
settings (``pso``), the hybrid method (``hybrid``) and RRT* (``rrtstar``, 1 s), beside the seed's numbers.

The three maps ``seed-env1..3`` are *reconstructions* of the seed paper's figures (see
``hybridplan/scenarios/seed-env*.json``): obstacle positions and radii are read off the plots, so
lengths are comparable only roughly, and the seed's times are MATLAB wall times on other hardware.
Every run goes through ``hybridplan.bench.run_suite`` (so through ``plan()``); methods that are not
registered yet are skipped with a note.

    PYTHONPATH=. python benchmarks/reproduce_seed.py [--seeds 5] [--out benchmarks/out/reproduce_seed]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import hybridplan as hp
from hybridplan.bench import run_suite

#: the seed paper's Table 2: best path length (m) and MATLAB time (s) per environment
SEED_TABLE = {"seed-env1": (14.3491, 42.4), "seed-env2": (15.3106, 67.3), "seed-env3": (14.2606, 44.2)}
METHODS = {"pso": None, "hybrid": None, "rrtstar": {"time_limit": 1.0}}


def _cell(values, fmt):
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return "–"
    return f"{format(np.median(v), fmt)} ({format(v.min(), fmt)}–{format(v.max(), fmt)})"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="5", help="seed count or list (default 5)")
    parser.add_argument("--out", default="benchmarks/out/reproduce_seed", help="suite output folder")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--no-progress", dest="progress", action="store_false")
    args = parser.parse_args(argv)

    registered = set(hp.method_names())
    methods = [m for m in METHODS if m in registered]
    skipped = [m for m in METHODS if m not in registered]
    options = {m: METHODS[m] for m in methods if METHODS[m] is not None}
    rows = run_suite(list(SEED_TABLE), methods, args.seeds, args.out, method_options=options,
                     workers=args.workers, progress=args.progress)

    print("## Seed paper Table 2 on the reconstructed maps\n")
    print("Median (min–max) over seeds; length of certified-feasible paths only, m; time = the whole "
          "`plan()` call, s. Seed paper: MATLAB, its own maps and hardware.\n")
    head = ["map", "shortest feasible [m]", "seed length [m]", "seed time [s]"]
    for m in methods:
        head += [f"`{m}` length [m]", f"`{m}` time [s]", f"`{m}` certified"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for env, (seed_len, seed_time) in SEED_TABLE.items():
        rs = [r for r in rows if r["scenario"] == env]
        opt = next((r["optimal_length"] for r in rs if r.get("optimal_length") is not None), None)
        cells = [env, f"{opt:.4f}" if opt is not None else "–", f"{seed_len:.4f}", f"{seed_time:.1f}"]
        for m in methods:
            mr = [r for r in rs if r["method"] == m]
            ok = [r for r in mr if r["feasible"]]
            cells += [_cell([r["length"] for r in ok], ".4f"),
                      _cell([r["time_total"] for r in mr if not r["error"]], ".3g"),
                      f"{len(ok)}/{len(mr)}"]
        print("| " + " | ".join(cells) + " |")
    print()
    if "rrtstar" in methods:
        print("Note: `rrtstar` solves for 1 s; its time also counts the start-up of the fresh worker process "
              "that makes seeded OMPL runs reproducible (`time_worker_startup` in the results).")
    print("Note: the maps are reconstructions of the seed's figures (hybridplan/scenarios/seed-env*.json); "
          "the seed's lengths were measured on the original maps.")
    for m in skipped:
        print(f"Note: method `{m}` is not registered in this build of hybridplan; skipped.")
    errors = [r for r in rows if r["error"]]
    if errors:
        print(f"Note: {len(errors)} runs raised; see {args.out}/summary.md.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
