"""The reports of a suite, written into its output folder.

Files
-----
``runs.jsonl``
    The checkpoint: one row a line, appended as runs finish (see :mod:`hybridplan.bench.runner`).
``scenarios.json``
    Scenario label -> the scenario JSON that was planned (or its load error).
``results.json``
    ``{"schema": 1, "hybridplan_version": ..., "rows": [row, ...]}``; rows as in
    :mod:`hybridplan.bench.rows` (with ``history``).
``results.csv``
    The same rows without ``history``; columns ``BASE_COLUMNS``, then the ``time_<stage>`` columns
    of any row (sorted), then ``METRIC_COLUMNS``. Empty cell: not applicable / not reported.
``summary.md``
    Per scenario and method: runs, share certified feasible, errors, and median [interquartile
    range] of length and gap (over the certified runs only) and of ``time_total`` (over all runs
    that did not raise); then the same per method over all scenarios (gap and time).
``plots/``
    ``gap_by_method.png`` and ``time_by_method.png`` (box plots), ``time_vs_obstacles.png`` (median
    time against the number of obstacles, log-log, bars spanning the interquartile range; when the
    suite has two or more obstacle counts), ``anytime_<scenario>.png`` (best path length against time
    of the anytime planners' runs, each method's median run time and length as one point; for
    scenarios with an anytime history).
``ompl_benchmark/<scenario>.log``
    OMPL's benchmark log format (one experiment per scenario, every method a planner); see
    :func:`hybridplan.bench.ompl_log.write_ompl_logs`.
``ompl_benchmark.db``
    Those logs read by OMPL's own ``ompl._benchmark_statistics.readBenchmarkLog`` into its SQLite
    database (for Planner Arena), rebuilt on every report.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .rows import BASE_COLUMNS, METRIC_COLUMNS

__all__ = ["write_reports", "ordered_rows", "csv_columns", "summary_markdown", "write_plots"]


def ordered_rows(rows: Iterable[dict], scenario_order: Sequence[str] = ()) -> list[dict]:
    """Rows sorted by scenario (in ``scenario_order``, then the others by name), method, options, seed."""
    rank = {s: i for i, s in enumerate(scenario_order)}
    return sorted(rows, key=lambda r: (rank.get(r["scenario"], len(rank)), r["scenario"], r["method"],
                                       r["options"], int(r["seed"]), str(r.get("time_limit"))))


def csv_columns(rows: Iterable[dict]) -> list[str]:
    """CSV header: base columns, stage-time columns (sorted), metric columns."""
    stages = sorted({k for r in rows for k in r if k.startswith("time_") and k not in BASE_COLUMNS
                     and k not in METRIC_COLUMNS and k != "time_limit"})
    return list(BASE_COLUMNS) + stages + list(METRIC_COLUMNS)


def _csv_cell(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return v


def _write_csv(path: Path, rows: list[dict]) -> None:
    cols = csv_columns(rows)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_csv_cell(r.get(c)) for c in cols])


def _values(rows: Iterable[dict], key: str) -> np.ndarray:
    v = [r.get(key) for r in rows]
    return np.array([float(x) for x in v if x is not None and x != "" and math.isfinite(float(x))], dtype=float)


def _med_iqr(v: np.ndarray, fmt: str) -> str:
    if v.size == 0:
        return "–"
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return f"{format(med, fmt)} [{format(q1, fmt)}, {format(q3, fmt)}]"


def summary_markdown(rows: list[dict], scenario_order: Sequence[str] = ()) -> str:
    """The ``summary.md`` text (see the module docstring)."""
    rows = ordered_rows(rows, scenario_order)
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    methods = list(dict.fromkeys(sorted(r["method"] for r in rows)))
    lines = ["# Benchmark summary", "",
             f"{len(rows)} runs, {len(scen)} scenarios, {len(methods)} methods. "
             "Cells: median [25th, 75th percentile]. Length and gap over the runs certified "
             "feasible; time (`time_total`, the whole method without the optimality oracle) over all "
             "runs that did not raise. Gap: % above the exact shortest feasible path.", ""]

    def table(groups, first_col):
        out = [f"| {first_col} | method | runs | certified | errors | length [m] | gap [%] | time [s] |",
               "|---|---|---:|---:|---:|---|---|---|"]
        for label, method, rs in groups:
            if not rs:
                continue
            ok = [r for r in rs if r.get("feasible")]
            ran = [r for r in rs if not r.get("error")]
            errors = len(rs) - len(ran)
            out.append(
                f"| {label} | {method} | {len(rs)} | {len(ok)}/{len(rs)} ({100 * len(ok) / len(rs):.0f} %) | "
                f"{errors} | {_med_iqr(_values(ok, 'length'), '.4f') if label != 'all' else '–'} | "
                f"{_med_iqr(_values(ok, 'gap_pct'), '.2f')} | {_med_iqr(_values(ran, 'time_total'), '.3g')} |")
        return out

    for s in scen:
        rs_s = [r for r in rows if r["scenario"] == s]
        n_obs = rs_s[0].get("n_obstacles")
        lines += [f"## {s}" + (f" ({n_obs} obstacles)" if n_obs is not None else ""), ""]
        lines += table([(s, m, [r for r in rs_s if r["method"] == m]) for m in methods], "scenario")
        lines.append("")
    if len(scen) > 1:
        lines += ["## All scenarios", ""]
        lines += table([("all", m, [r for r in rows if r["method"] == m]) for m in methods], "scenarios")
        lines.append("")
    errors = [r for r in rows if r.get("error")]
    if errors:
        lines += ["## Errors", ""]
        shown = {}
        for r in errors:
            shown.setdefault((r["method"], r["error"]), []).append(f"{r['scenario']}/s{r['seed']}")
        for (m, e), where in shown.items():
            lines.append(f"- `{m}` ({len(where)} runs, e.g. {where[0]}): {e}")
        lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------------------------


def _box(ax, data: dict[str, np.ndarray], ylabel: str, title: str, log: bool = False) -> None:
    names = [m for m, v in data.items() if v.size]
    if not names:
        ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
    else:
        ax.boxplot([data[m] for m in names], showfliers=True)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("method")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, axis="y", alpha=0.3)


def write_plots(out_dir: Path, rows: list[dict], scenario_order: Sequence[str] = ()) -> list[Path]:
    """Write the PNG figures (see the module docstring); returns their paths."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    plot_dir = Path(out_dir) / "plots"
    plot_dir.mkdir(parents=True, exist_ok=True)
    rows = ordered_rows(rows, scenario_order)
    methods = sorted({r["method"] for r in rows})
    cmap = plt.get_cmap("tab10")
    colour = {m: cmap(i % 10) for i, m in enumerate(methods)}
    written: list[Path] = []

    def save(fig, name):
        p = plot_dir / name
        fig.tight_layout()
        fig.savefig(p, dpi=120)
        plt.close(fig)
        written.append(p)

    fig, ax = plt.subplots(figsize=(max(5, 1 + 0.9 * len(methods)), 4))
    _box(ax, {m: _values([r for r in rows if r["method"] == m and r.get("feasible")], "gap_pct") for m in methods},
         "gap to the shortest feasible path [%]", "Optimality gap (certified runs, all scenarios)")
    save(fig, "gap_by_method.png")

    fig, ax = plt.subplots(figsize=(max(5, 1 + 0.9 * len(methods)), 4))
    _box(ax, {m: _values([r for r in rows if r["method"] == m and not r.get("error")], "time_total")
              for m in methods}, "planning time [s]", "Planning time (all scenarios)", log=True)
    save(fig, "time_by_method.png")

    counts = sorted({int(r["n_obstacles"]) for r in rows if r.get("n_obstacles")})
    if len(counts) >= 2:
        fig, ax = plt.subplots(figsize=(6, 4.5))
        for m in methods:
            xs, med, lo, hi = [], [], [], []
            for n in counts:
                v = _values([r for r in rows if r["method"] == m and r.get("n_obstacles") == n
                             and not r.get("error")], "time_total")
                if v.size:
                    q1, q2, q3 = np.percentile(v, [25, 50, 75])
                    xs.append(n), med.append(q2), lo.append(q2 - q1), hi.append(q3 - q2)
            if xs:
                ax.errorbar(xs, med, yerr=[lo, hi], marker="o", capsize=3, label=m, color=colour[m])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("number of obstacles")
        ax.set_ylabel("planning time, median [s]")
        ax.set_title("Planning time against world size (bars: interquartile range)")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        save(fig, "time_vs_obstacles.png")

    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    for s in scen:
        rs = [r for r in rows if r["scenario"] == s]
        anytime = [r for r in rs if (r.get("history") or {}).get("time") and (r.get("history") or {}).get("best_cost")]
        if not anytime:
            continue
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        labelled = set()
        for r in anytime:
            h = r["history"]
            t = np.asarray([x if x is not None else np.nan for x in h["time"]], dtype=float)
            c = np.asarray([x if x is not None else np.nan for x in h["best_cost"]], dtype=float)
            keep = np.isfinite(t) & np.isfinite(c) & (t > 0)
            if not keep.any():
                continue
            m = r["method"]
            t, c = t[keep], c[keep]
            end = r.get("time_solve")
            if end is not None and end > t[-1]:  # the best path held until the end of the solve
                t, c = np.append(t, end), np.append(c, c[-1])
            ax.step(t, c, where="post", color=colour[m], alpha=0.6, lw=1.2,
                    label=f"{m} (anytime, one line per seed)" if m not in labelled else None)
            labelled.add(m)
        for m in methods:
            if m in labelled:
                continue
            ok = [r for r in rs if r["method"] == m and r.get("feasible")]
            t, L = _values(ok, "time_total"), _values(ok, "length")
            if t.size and L.size:
                ax.scatter([np.median(t)], [np.median(L)], color=colour[m], marker="*", s=140, zorder=5,
                           edgecolor="k", label=f"{m} (median of {len(ok)} runs)")
        opt = _values(rs, "optimal_length")
        if opt.size:
            ax.axhline(opt[0], color="k", ls="--", lw=1, label="shortest feasible path")
        ax.set_xscale("log")
        ax.set_xlabel("time [s] (anytime: from the start of OMPL's solve; points: whole method)")
        ax.set_ylabel("best path length [m]")
        ax.set_title(f"Anytime behaviour on {s}")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in s)
        save(fig, f"anytime_{safe}.png")
    return written


def write_reports(out_dir: str | Path, rows: list[dict], scenario_order: Sequence[str] = (),
                  *, plots: bool = True, ompl: bool = True) -> None:
    """Write ``results.csv``, ``results.json``, ``summary.md``, the plots and the OMPL logs.

    Parameters
    ----------
    out_dir : str or Path
    rows : list of dict
        Every row to report (usually the whole checkpoint).
    scenario_order : sequence of str
        Scenario labels in suite order (others follow, by name).
    plots, ompl : bool
        Write the PNG figures; the OMPL benchmark logs and database.
    """
    from .. import __version__

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = ordered_rows(rows, scenario_order)
    (out / "results.json").write_text(
        json.dumps({"schema": 1, "hybridplan_version": __version__, "rows": rows}, allow_nan=False, indent=1) + "\n")
    _write_csv(out / "results.csv", rows)
    (out / "summary.md").write_text(summary_markdown(rows, scenario_order) + "\n")
    if not rows:
        return
    if plots:
        write_plots(out, rows, scenario_order)
    if ompl:
        from .ompl_log import build_database, write_ompl_logs

        scen_path = out / "scenarios.json"
        try:
            scenarios = json.loads(scen_path.read_text()) if scen_path.exists() else {}
        except ValueError:
            scenarios = {}
        scenarios = {k: v for k, v in scenarios.items() if isinstance(v, dict) and "load_error" not in v}
        logs = write_ompl_logs(out / "ompl_benchmark", rows, scenario_order, scenarios)
        build_database(out / "ompl_benchmark.db", logs)
