"""Benchmark rows in OMPL's benchmark log format, for ``ompl_benchmark_statistics`` and Planner Arena.

The format is the one OMPL's ``ompl::tools::Benchmark::saveResultsToStream`` writes and that
``ompl._benchmark_statistics.readBenchmarkLog`` (the parser behind the ``ompl_benchmark_statistics``
script shipped with OMPL's wheel) reads. That parser reads exactly **one experiment per file**, so
the suite writes one file per scenario, ``OUTDIR/ompl_benchmark/<scenario>.log``, and builds the
database from all of them::

    ompl_benchmark_statistics OUTDIR/ompl_benchmark/*.log -d benchmark.db

(the suite already writes ``OUTDIR/ompl_benchmark.db`` the same way; upload it to Planner Arena,
or merge it with OMPL's own logs by passing them in the same call).

Mapping
-------
* experiment: one scenario. Name: the scenario label (whitespace replaced by ``_``); experiment
  properties ``n_obstacles INTEGER``, ``clearance REAL`` and ``optimal_length REAL`` (where known);
  setup: the scenario JSON; the time limit is the suite's (else the longest run); memory limit 0.
* planner: one (method, options, time limit) of the scenario, named ``hybridplan_<method>`` (OMPL
  methods too: they run through hybridplan's wrapper with exact motion checks); its *common
  properties* are the method's full resolved options, flattened (``pso.n_particles = 10``).
* run properties (columns of the ``runs`` table):

  ========================== ========= =========================================================
  property                   type      value
  ========================== ========= =========================================================
  ``time``                   REAL      ``time_total``, s (what Planner Arena plots as time)
  ``solved``                 BOOLEAN   certified feasible (hybridplan's ``feasible``; OMPL's own
                                       ``solved`` also counts approximate solutions)
  ``approximate solution``   BOOLEAN   status ``approximate`` (a path that is not certified)
  ``status``                 ENUM      OMPL's ``PlannerStatus`` enum: solved -> Exact solution,
                                       approximate -> Approximate solution, timeout -> Timeout,
                                       invalid_query -> Invalid start, infeasible -> Infeasible,
                                       failed -> Abort, a run that raised -> Crash
  ``solution length``        REAL      m
  ``solution clearance``     REAL      ``min_clearance``, m
  ``optimal length``         REAL      oracle, m
  ``gap pct``                REAL      %
  ``max curvature``          REAL      1/m
  ``curvature integral``     REAL      rad
  ``max turning angle``      REAL      rad
  ``total turning angle``    REAL      rad
  ``iterations``             INTEGER   solver iterations
  ``time to first solution`` REAL      s (anytime planners)
  ``seed``                   INTEGER   the run's seed
  ``time <stage>``           REAL      ``time_<stage>`` columns of the method's rows, s
  ``error``                  VARCHAR   the error of a run that raised (``;`` replaced by ``,``)
  ========================== ========= =========================================================

* progress properties ``time REAL`` and ``best cost REAL`` (the ``progress`` table, Planner Arena's
  progress plots): the anytime history of OMPL's optimising planners (time from solve start, best
  path length); for any other method one sample ``(time_total, length)`` per run with a path.

Values are written ``;``-separated as OMPL does; a missing value is an empty field (``NULL``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import platform
import socket
import time
from pathlib import Path
from typing import Any, Sequence

__all__ = ["STATUS_ENUM", "write_ompl_logs", "build_database", "experiment_log"]

#: OMPL's ``PlannerStatus`` enum, in its order (the value is the index)
STATUS_ENUM: tuple[str, ...] = (
    "Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
    "Approximate solution", "Exact solution", "Crash", "Abort", "Infeasible",
)
_STATUS_VALUE = {
    "solved": 6, "approximate": 5, "timeout": 4, "invalid_query": 1, "infeasible": 9, "failed": 8, "error": 7,
}

#: (property name, type, row column) of every run
_RUN_PROPERTIES: tuple[tuple[str, str, str], ...] = (
    ("time", "REAL", "time_total"),
    ("solved", "BOOLEAN", "feasible"),
    ("approximate solution", "BOOLEAN", "__approximate"),
    ("status", "ENUM", "__status"),
    ("solution length", "REAL", "length"),
    ("solution clearance", "REAL", "min_clearance"),
    ("optimal length", "REAL", "optimal_length"),
    ("gap pct", "REAL", "gap_pct"),
    ("max curvature", "REAL", "max_curvature"),
    ("curvature integral", "REAL", "curvature_integral"),
    ("max turning angle", "REAL", "max_turning_angle"),
    ("total turning angle", "REAL", "total_turning_angle"),
    ("iterations", "INTEGER", "iterations"),
    ("time to first solution", "REAL", "time_to_first_solution"),
    ("seed", "INTEGER", "seed"),
)


def _token(text: str) -> str:
    return "_".join(str(text).split()) or "unnamed"


def _field(v: Any) -> str:
    if v is None or v == "":
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return " ".join(str(v).replace(";", ",").split())


def _flatten(prefix: str, value: Any, out: list[tuple[str, Any]]) -> None:
    if isinstance(value, dict):
        for k in sorted(value):
            _flatten(f"{prefix}.{k}" if prefix else str(k), value[k], out)
    else:
        out.append((prefix, value))


def _resolved_options(method: str, options: str) -> dict:
    """The method's full options (defaults filled in) for a row's ``options`` JSON."""
    given = json.loads(options) if options else {}
    try:
        from ..methods.registry import get_method
        from ..options import coerce

        opts = coerce(get_method(method).options_type, given or None)
        return dataclasses.asdict(opts)
    except Exception:  # invalid options (their runs are error rows): report what was given
        return given


def _settings_lines(method: str, options: str, time_limit: Any) -> list[str]:
    flat: list[tuple[str, Any]] = []
    _flatten("", _resolved_options(method, options), flat)
    lines = [f"{_token(k)} = {_field(v) if not isinstance(v, (list, tuple)) else _field(json.dumps(v))}"
             for k, v in flat]
    lines.append(f"plan_time_limit = {_field(time_limit)}")
    return lines


def _progress(row: dict) -> list[tuple[float, float]]:
    h = row.get("history") or {}
    t, c = h.get("time") or [], h.get("best_cost") or []
    samples: dict[float, float] = {}
    if t and c:
        for ti, ci in zip(t, c):
            if ti is not None and ci is not None and math.isfinite(ti) and math.isfinite(ci):
                samples[float(ti)] = float(ci)
    elif row.get("length") is not None and row.get("time_total") is not None:
        samples[float(row["time_total"])] = float(row["length"])
    return sorted(samples.items())


def experiment_log(
    name: str,
    rows: Sequence[dict],
    *,
    scenario: dict | None = None,
    time_limit: float | None = None,
    hostname: str | None = None,
) -> str:
    """The OMPL benchmark log text of one experiment (one scenario).

    Parameters
    ----------
    name : str
        Experiment name (the scenario label).
    rows : sequence of dict
        The rows of this scenario (any methods).
    scenario : dict, optional
        Scenario JSON for the setup block.
    time_limit : float, optional
        Time limit per run for the header (default: the longest ``time_total``).
    hostname : str, optional
        Default: the ``host`` part of the rows' ``worker``, else this machine.

    Returns
    -------
    str
    """
    from .. import __version__

    rows = list(rows)
    hosts = sorted({str(r.get("worker") or "").split(":")[0] for r in rows} - {""})
    host = hostname or (hosts[0] if len(hosts) == 1 else (",".join(hosts) if hosts else socket.gethostname()))
    times = [r["time_total"] for r in rows if r.get("time_total") is not None]
    limits = [r["time_limit"] for r in rows if r.get("time_limit") not in (None, "")]
    tl = time_limit if time_limit is not None else (max(limits) if limits else (max(times) if times else 0.0))
    n_obs = next((r.get("n_obstacles") for r in rows if r.get("n_obstacles") is not None), None)
    opt = next((r.get("optimal_length") for r in rows if r.get("optimal_length") is not None), None)

    props = []
    if n_obs is not None:
        props.append(f"n_obstacles INTEGER = {int(n_obs)}")
    if scenario and scenario.get("clearance") is not None:
        props.append(f"clearance REAL = {float(scenario['clearance'])!r}")
    if opt is not None:
        props.append(f"optimal_length REAL = {float(opt)!r}")

    planners: dict[tuple, list[dict]] = {}
    for r in rows:
        planners.setdefault((r["method"], r["options"], r.get("time_limit")), []).append(r)
    runs_per = {len(v) for v in planners.values()}

    setup = json.dumps(scenario, separators=(",", ":")) if scenario else f"scenario {name}"
    cpu = f"{platform.processor() or platform.machine()} ({platform.system()} {platform.release()})"
    out = [
        f"hybridplan version {__version__}",
        f"Experiment {_token(name)}",
        f"{len(props)} experiment properties",
        *props,
        f"Running on {_token(host)}",
        f"Starting at {time.strftime('%Y-%m-%d %H:%M:%S')}",
        "<<<|", setup, "|>>>",
        "<<<|", cpu, "|>>>",
        "0 is the random seed",
        f"{float(tl)!r} seconds per run",
        "0 MB per run",
        f"{runs_per.pop() if len(runs_per) == 1 else -1} runs per planner",
        f"{sum(times)!r} seconds spent to collect the data",
        "1 enum types",
        "status|" + "|".join(STATUS_ENUM),
        f"{len(planners)} planners",
    ]
    for (method, options, limit), prs in sorted(planners.items(), key=lambda kv: (kv[0][0], kv[0][1], str(kv[0][2]))):
        prs = sorted(prs, key=lambda r: int(r["seed"]))
        out.append(f"hybridplan_{_token(method)}")
        settings = _settings_lines(method, options, limit)
        out.append(f"{len(settings)} common properties")
        out.extend(settings)
        stages = sorted({k for r in prs for k in r
                         if k.startswith("time_") and k not in ("time_total", "time_limit", "time_to_first_solution")})
        props_run = list(_RUN_PROPERTIES) + [(f"time {k[5:]}", "REAL", k) for k in stages]
        props_run.append(("error", "VARCHAR(512)", "error"))
        out.append(f"{len(props_run)} properties for each run")
        out.extend(f"{_token_words(p)} {t}" for p, t, _ in props_run)
        out.append(f"{len(prs)} runs")
        for r in prs:
            vals = []
            for _, _, col in props_run:
                if col == "__status":
                    v = _STATUS_VALUE.get(r.get("status"), 0)
                elif col == "__approximate":
                    v = r.get("status") == "approximate"
                else:
                    v = r.get(col)
                vals.append(_field(v))
            out.append("".join(f"{v}; " for v in vals))
        out.append("2 progress properties for each run")
        out.append("time REAL")
        out.append("best cost REAL")
        out.append(f"{len(prs)} runs")
        for r in prs:
            out.append("".join(f"{t!r},{c!r},;" for t, c in _progress(r)))
        out.append(".")
    return "\n".join(out) + "\n"


def _token_words(name: str) -> str:
    # property names may contain spaces (they become ``_`` in SQLite) but no other whitespace
    return " ".join(str(name).replace("_", " ").split())


def write_ompl_logs(log_dir: str | Path, rows: Sequence[dict], scenario_order: Sequence[str] = (),
                    scenarios: dict[str, dict] | None = None) -> list[Path]:
    """Write one OMPL benchmark log per scenario into ``log_dir``; returns the file paths.

    Parameters
    ----------
    log_dir : str or Path
        Folder (created; old ``*.log`` files in it are removed so it mirrors ``rows``).
    rows : sequence of dict
    scenario_order : sequence of str
        Scenario labels in suite order.
    scenarios : dict of str to dict, optional
        Scenario JSON per label, for the setup blocks.
    """
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    for old in log_dir.glob("*.log"):
        old.unlink()
    by_scen: dict[str, list[dict]] = {}
    for r in rows:
        by_scen.setdefault(r["scenario"], []).append(r)
    rank = {s: i for i, s in enumerate(scenario_order)}
    paths = []
    for i, s in enumerate(sorted(by_scen, key=lambda s: (rank.get(s, len(rank)), s))):
        safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in s)
        p = log_dir / f"{i:03d}_{safe}.log"
        p.write_text(experiment_log(s, by_scen[s], scenario=(scenarios or {}).get(s)))
        paths.append(p)
    return paths


def build_database(db_path: str | Path, logs: Sequence[str | Path]) -> Path | None:
    """Read ``logs`` with OMPL's ``readBenchmarkLog`` (and ``computeViews``) into a fresh SQLite file.

    Returns the database path, or ``None`` when OMPL's parser is not importable. OMPL's parser
    prints progress; it is silenced.
    """
    try:
        from ompl import _benchmark_statistics as bs
    except ImportError:  # pragma: no cover - ompl is a dependency
        return None
    db_path = Path(db_path)
    if db_path.exists():
        db_path.unlink()
    with contextlib.redirect_stdout(io.StringIO()):
        bs.readBenchmarkLog(str(db_path), [str(p) for p in logs], False)
        bs.computeViews(str(db_path), False)
    return db_path
