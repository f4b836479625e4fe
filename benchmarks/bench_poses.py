"""Benchmark of planning with headings and a turning radius: ``hybrid`` against ``rrtstar-dubins``.

Seeded random worlds (20 x 20 m, circles and rotated rectangles, start and goal with random headings,
a turning radius drawn uniformly from 0.2 to 2 m, clearance 0.2 m) are generated here from the world
index (``numpy.random.default_rng(index)``): obstacles are drawn again when they come within
``1.5 R + clearance + 0.2`` of the start or the goal (so a quarter turn either way is free at both ends),
start and goal keep ``R + clearance + 0.3`` from the bounds and at least 10 m from each other, and a
world whose goal the exact oracle shows walled off is drawn again.

On world ``k`` the default method ``hybrid`` runs with ``seed=k`` and OMPL's RRT* in the Dubins state
space (``rrtstar-dubins``) with ``seed=k`` at every budget. With a curvature bound a polyline is never
certified (it turns at its vertices), so for RRT* the table also gives the share of runs with
``metrics["dubins_certified"]``: every Dubins motion proved collision-free with the turning radius and
the headings. Per method and budget: certified share, Dubins-certified share, median length and median
gap to the proved lower bound (``metrics["lower_bound_gap_pct"]``; over the proved paths only: certified
for ``hybrid``, Dubins-certified for RRT*) and median time (``timings["total"]``, wall clock as a user
sees it, for OMPL including the child interpreter's start-up). Then, per budget: in how many worlds
where RRT* found a path the hybrid is certified; in how many worlds where both have a proved path the
hybrid is shorter; and the median over worlds of hybrid time / RRT* time. Medians only; no assertions.

Usage::

    .venv/bin/python benchmarks/bench_poses.py                    # 30 worlds, budgets 1 s and 5 s
    .venv/bin/python benchmarks/bench_poses.py --quick            # 6 worlds, 1 s only
    .venv/bin/python benchmarks/bench_poses.py --worlds 50 --out table.md

A full run takes about 30 x (hybrid ~2 s + 1.5 s + 5.5 s), some 5 minutes.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np

import hybridplan as hp

SIZE = 20.0
CLEARANCE = 0.2
RADIUS_RANGE = (0.2, 2.0)
MIN_SEPARATION = 10.0
DUBINS = "rrtstar-dubins"


# ----------------------------------------------------------------------------------------- worlds

def _rect(center, half, angle):
    c, s = math.cos(angle), math.sin(angle)
    corners = [(-half[0], -half[1]), (half[0], -half[1]), (half[0], half[1]), (-half[0], half[1])]
    return [[center[0] + c * x - s * y, center[1] + s * x + c * y] for x, y in corners]


def _rect_distance(p, center, half, angle):
    d = np.asarray(p, dtype=float) - center
    c, s = math.cos(angle), math.sin(angle)
    q = np.abs([c * d[0] + s * d[1], -s * d[0] + c * d[1]]) - half
    return float(np.linalg.norm(np.maximum(q, 0.0)) + min(max(q[0], q[1]), 0.0))


def make_world(index: int) -> hp.Scenario:
    """World ``index``: deterministic in the index alone."""
    rng = np.random.default_rng(index)
    for _attempt in range(200):
        radius = float(rng.uniform(*RADIUS_RANGE))
        margin = radius + CLEARANCE + 0.3
        while True:
            start, goal = rng.uniform(margin, SIZE - margin, size=(2, 2))
            if np.linalg.norm(goal - start) >= MIN_SEPARATION:
                break
        ends = np.array([start, goal])
        keep = 1.5 * radius + CLEARANCE + 0.2
        obstacles = []
        n_circles, n_rects = int(rng.integers(6, 13)), int(rng.integers(3, 7))
        tries = 0
        while n_circles and tries < 2000:
            tries += 1
            c, r = rng.uniform(0.0, SIZE, 2), float(rng.uniform(0.5, 1.5))
            if np.min(np.linalg.norm(ends - c, axis=1)) - r >= keep:
                obstacles.append({"type": "circle", "center": c.tolist(), "radius": r})
                n_circles -= 1
        while n_rects and tries < 4000:
            tries += 1
            c, half, ang = rng.uniform(0.0, SIZE, 2), rng.uniform(0.3, 1.5, 2), float(rng.uniform(0, math.pi))
            if min(_rect_distance(e, c, half, ang) for e in ends) >= keep:
                obstacles.append({"type": "polygon", "vertices": _rect(c, half, ang)})
                n_rects -= 1
        sc = hp.Scenario.from_dict({
            "name": f"poses-{index}", "bounds": [0.0, 0.0, SIZE, SIZE], "clearance": CLEARANCE,
            "start": start.tolist(), "goal": goal.tolist(),
            "start_heading": float(rng.uniform(-math.pi, math.pi)),
            "goal_heading": float(rng.uniform(-math.pi, math.pi)),
            "max_curvature": 1.0 / radius, "obstacles": obstacles,
        })
        if hp.optimal_length(sc) is not None:  # the goal is reachable (ignoring curvature)
            return sc
    raise RuntimeError(f"world {index}: no reachable world in 200 draws")


# ------------------------------------------------------------------------------------------ runs

def _run(sc, method, seed, budget, failures):
    kw = {} if budget is None else {"time_limit": budget}
    try:
        return hp.plan(sc, method=method, seed=seed, **kw)
    except Exception as exc:  # a broken run must not stop the benchmark
        failures.append(f"{sc.name} {method} {budget or ''}: raised {type(exc).__name__}: {exc}")
        print(f"  {failures[-1]}", file=sys.stderr)
        return None


def _has_path(r):
    return r is not None and len(r.path) > 0 and math.isfinite(r.length)


def _proved(r):
    if r is None:
        return False
    return bool(r.feasible) or r.metrics.get("dubins_certified") is True


def _median(values):
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(vals) if vals else None


def _fmt(x, spec=".3f"):
    return "–" if x is None else format(x, spec)


def _share(flags):
    flags = list(flags)
    return f"{sum(flags)}/{len(flags)}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=None, help="number of worlds (0 .. N-1); default 30 (6 with --quick)")
    ap.add_argument("--quick", action="store_true", help="6 worlds and the 1 s budget only")
    ap.add_argument("--budgets", default=None, help="comma-separated RRT* budgets, s (default 1,5; 1 with --quick)")
    ap.add_argument("--out", default=None, help="also write the Markdown table to this file")
    args = ap.parse_args(argv)

    n_worlds = args.worlds if args.worlds is not None else (6 if args.quick else 30)
    budgets = [float(b) for b in (args.budgets or ("1" if args.quick else "1,5")).split(",") if b]
    t_start = time.perf_counter()
    failures: list[str] = []
    worlds, hyb, rrt = [], [], {b: [] for b in budgets}
    for k in range(n_worlds):
        sc = make_world(k)
        worlds.append(sc)
        r = _run(sc, "hybrid", k, None, failures)
        hyb.append(r)
        if r is not None and not r.feasible:
            failures.append(f"{sc.name} hybrid: {r.status.value}: {r.message}")
        line = f"  {sc.name} R={1 / sc.max_curvature:.2f} m: hybrid {r.status.value if r else 'error'}"
        for b in budgets:
            rb = _run(sc, DUBINS, k, b, failures)
            rrt[b].append(rb)
            line += f", {DUBINS} {b:g}s {rb.status.value if rb else 'error'}"
        print(line, file=sys.stderr)

    def method_row(name, budget, results):
        proved = [r for r in results if _proved(r)]
        return (f"| {name} | {'–' if budget is None else f'{budget:g}'} | {_share(r is not None and r.feasible for r in results)} "
                f"| {'–' if budget is None else _share(r is not None and r.metrics.get('dubins_certified') is True for r in results)} "
                f"| {_share(_has_path(r) for r in results)} | {_fmt(_median([r.length for r in proved]))} "
                f"| {_fmt(_median([r.metrics.get('lower_bound_gap_pct') for r in proved]), '.2f')} "
                f"| {_fmt(_median([r.timings.get('total') for r in results if r is not None]))} |")

    radii = [1 / sc.max_curvature for sc in worlds]
    lines = [
        f"{n_worlds} seeded worlds (20 x 20 m, {min(len(s.world.obstacles) for s in worlds)} to "
        f"{max(len(s.world.obstacles) for s in worlds)} obstacles, turning radius {min(radii):.2f} to {max(radii):.2f} m, "
        f"clearance {CLEARANCE} m, random start and goal headings); `hybrid` seed k, `{DUBINS}` seed k at "
        f"{', '.join(f'{b:g}' for b in budgets)} s. Run time {time.perf_counter() - t_start:.0f} s.",
        "",
        "Length and gap: medians over proved paths (certified for hybrid, `dubins_certified` for RRT*); gap to the "
        "proved lower bound (exact obstacle shortest path or obstacle-free Dubins distance, whichever is larger). "
        "Time: median `timings[\"total\"]` over all runs (OMPL: including the child interpreter's start-up). "
        "A polyline is never certified with a curvature bound, so RRT*'s `certified` is 0 by construction; "
        "`dubins_certified` says every Dubins motion was proved with the turning radius and headings.",
        "",
        "| method | budget s | certified | dubins_certified | path found | median length m | median gap to lower bound % | median time s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
        method_row("hybrid", None, hyb),
    ]
    lines += [method_row(DUBINS, b, rrt[b]) for b in budgets]
    lines += ["", "| RRT* budget s | hybrid certified where RRT* found a path | hybrid shorter (both proved) "
                  "| median hybrid time / RRT* time |", "|---:|---:|---:|---:|"]
    for b in budgets:
        found = [(h, r) for h, r in zip(hyb, rrt[b]) if _has_path(r)]
        both = [(h, r) for h, r in zip(hyb, rrt[b]) if h is not None and h.feasible and _proved(r)]
        ratios = [h.timings["total"] / r.timings["total"] for h, r in zip(hyb, rrt[b])
                  if h is not None and r is not None and r.timings.get("total")]
        lines.append(f"| {b:g} | {sum(h is not None and h.feasible for h, _ in found)}/{len(found)} "
                     f"| {sum(h.length < r.length for h, r in both)}/{len(both)} | {_fmt(_median(ratios), '.2f')} |")
    if failures:
        lines += ["", "Runs without a certified hybrid path, or that raised:", ""]
        lines += [f"- {f}" for f in failures]
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
