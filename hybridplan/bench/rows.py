"""One benchmark run: its specification (:class:`RunSpec`), its execution and its row.

Row schema
----------
Every run of a suite gives exactly one row (a flat dict; ``results.json`` holds the list of rows,
``results.csv`` the same rows without ``history``). Empty CSV cells / JSON ``null`` mean "not
applicable or not reported by this method". Lengths are metres, times seconds, angles radians,
curvatures 1/m.

============================  ========  ==============================================================
column                        type      meaning
============================  ========  ==============================================================
``scenario``                  str       scenario label (its ``name``, made unique in the suite)
``n_obstacles``               int       number of obstacles (empty if the scenario did not load)
``method``                    str       registered method name
``options``                   str       the method options given, canonical JSON (``{}``: defaults)
``seed``                      int       the seed passed to ``plan()`` (deterministic methods ignore it
                                        but are still run once per seed, for timing statistics)
``time_limit``                float     the ``time_limit`` passed to ``plan()`` (empty: none)
``status``                    str       :class:`~hybridplan.Status` value, or ``error`` if the run raised
``feasible``                  bool      the path is certified feasible (``PlanResult.feasible``)
``length``                    float     path length, m (empty when there is no path)
``optimal_length``            float     exact shortest feasible length (oracle), m, where it applies
``gap_pct``                   float     ``100 * (length / optimal_length - 1)``
``time_total``                float     ``PlanResult.timings["total"]``: the whole method, s
``time_<stage>``              float     ``PlanResult.timings[<stage>]`` (e.g. ``time_pso``,
                                        ``time_refine``, ``time_solve``, ``time_certify``,
                                        ``time_worker_startup``). ``time_oracle`` (the optimality-gap
                                        oracle) is *not* part of ``time_total``.
``min_clearance``             float     smallest distance of the path to an obstacle, m
``max_curvature``             float     1/m (empty for polylines)
``curvature_integral``        float     ``integral kappa^2 ds`` along the curve, 1/m (empty for polylines)
``max_turning_angle``         float     rad
``total_turning_angle``       float     rad
``start_heading``             float     the scenario's start heading, rad (empty: free)
``goal_heading``              float     the scenario's goal heading, rad (empty: free)
``end_tangent_error``         float     the largest angle between the path's unit tangent at an end and
                                        that end's heading, rad (from ``PlanResult.curve`` where there
                                        is one, else the polyline's first / last segment; empty when
                                        neither heading is set or there is no path)
``iterations``                int       solver iterations: ``metrics["ipopt_iterations"]`` where
                                        IPOPT ran, else ``metrics["qp_iterations"]`` (corridor QPs),
                                        else ``metrics["iterations"]`` (PSO iterations,
                                        OMPL planner iterations)
``time_to_first_solution``    float     anytime planners: s from solve start to the first path
``message``                   str       ``PlanResult.message``
``error``                     str       ``ExceptionType: message`` if the run raised, else empty
``worker``                    str       ``host:pid`` of the process that ran it
``history``                   object    ``PlanResult.history`` (lists, e.g. ``best_cost`` per PSO
                                        iteration; ``time`` and ``best_cost`` of OMPL's anytime
                                        planners, time from solve start). JSON only.
============================  ========  ==============================================================

A row is identified by its *key* ``(scenario, method, options, seed, time_limit)``: a resumed suite
skips keys already in the output folder.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
from dataclasses import dataclass
from typing import Any

from ..poses import end_tangents, heading_error
from ..result import json_safe

__all__ = ["RunSpec", "BASE_COLUMNS", "METRIC_COLUMNS", "execute", "row_key", "canonical_options"]

#: columns every row has, in CSV order (``time_<stage>`` columns follow ``time_total``)
BASE_COLUMNS: tuple[str, ...] = (
    "scenario", "n_obstacles", "method", "options", "seed", "time_limit", "status", "feasible",
    "length", "optimal_length", "gap_pct", "time_total",
)
#: columns after the stage times
METRIC_COLUMNS: tuple[str, ...] = (
    "min_clearance", "max_curvature", "curvature_integral", "max_turning_angle", "total_turning_angle",
    "start_heading", "goal_heading", "end_tangent_error",
    "iterations", "time_to_first_solution", "message", "error", "worker",
)


def canonical_options(options: Any) -> str:
    """The canonical JSON text of method options: a mapping, an options dataclass, JSON text or
    ``None`` (``"{}"``)."""
    if options is None:
        return "{}"
    if isinstance(options, str):
        options = json.loads(options)
    if dataclasses.is_dataclass(options) and not isinstance(options, type):
        options = dataclasses.asdict(options)
    return json.dumps(options, sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class RunSpec:
    """One run of a suite: ``plan(scenario_ref, method, options=..., seed=seed, time_limit=...)``.

    Attributes
    ----------
    scenario : str
        Scenario label (the ``scenario`` column).
    scenario_ref : str or dict
        Built-in name, scenario file path or scenario dict, as handed to :func:`hybridplan.plan`.
    n_obstacles : int or None
    method : str
    options : str
        Canonical JSON of the options (see :func:`canonical_options`).
    seed : int
    time_limit : float or None
    optimality_gap : bool
        Passed to ``plan()``.
    """

    scenario: str
    scenario_ref: Any
    n_obstacles: int | None
    method: str
    options: str
    seed: int
    time_limit: float | None = None
    optimality_gap: bool = True

    @property
    def key(self) -> tuple:
        """``(scenario, method, options, seed, time_limit)``: what identifies the row."""
        return (self.scenario, self.method, self.options, self.seed, self.time_limit)


def row_key(row: dict) -> tuple:
    """The key of a row (see :attr:`RunSpec.key`)."""
    tl = row.get("time_limit")
    return (row["scenario"], row["method"], row["options"], int(row["seed"]),
            None if tl is None or tl == "" else float(tl))


def _num(v: Any) -> float | None:
    if v is None or isinstance(v, bool):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _int(v: Any) -> int | None:
    if v is None or isinstance(v, bool):
        return None
    try:
        return int(v)
    except (TypeError, ValueError):
        return None


def _base(spec: RunSpec) -> dict:
    return {
        "scenario": spec.scenario,
        "n_obstacles": spec.n_obstacles,
        "method": spec.method,
        "options": spec.options,
        "seed": spec.seed,
        "time_limit": spec.time_limit,
    }


def heading_columns(scenario, result=None) -> dict:
    """``start_heading``, ``goal_heading`` and ``end_tangent_error`` of a run (``None``: empty)."""
    sh = getattr(scenario, "start_heading", None) if scenario is not None else None
    gh = getattr(scenario, "goal_heading", None) if scenario is not None else None
    err = None
    if result is not None and (sh is not None or gh is not None) and len(result.path) >= 2:
        t0, t1 = end_tangents(result.path, result.curve)
        errs = [e for e in (heading_error(t0, sh), heading_error(t1, gh)) if e is not None]
        err = max(errs) if errs else None
    return {"start_heading": _num(sh), "goal_heading": _num(gh), "end_tangent_error": _num(err)}


def row_from_result(spec: RunSpec, result, scenario=None) -> dict:
    """The row of a :class:`~hybridplan.PlanResult` (see the module docstring); ``scenario`` (the
    :class:`~hybridplan.Scenario` planned) gives the heading columns, empty without it."""
    m = result.metrics
    row = _base(spec)
    row.update(
        status=result.status.value,
        feasible=bool(result.feasible),
        length=_num(result.length),
        optimal_length=_num(m.get("optimal_length")),
        gap_pct=_num(m.get("gap_pct")),
        time_total=_num(result.timings.get("total")),
    )
    for stage, t in result.timings.items():
        if stage != "total":
            row[f"time_{stage}"] = _num(t)
    iters = m.get("ipopt_iterations") or m.get("qp_iterations")
    if iters is None:
        iters = m.get("iterations")
    row.update(
        min_clearance=_num(m.get("min_clearance")),
        max_curvature=_num(m.get("max_curvature")),
        curvature_integral=_num(m.get("curvature_integral")),
        max_turning_angle=_num(m.get("max_turning_angle")),
        total_turning_angle=_num(m.get("total_turning_angle")),
        **heading_columns(scenario, result),
        iterations=_int(iters),
        time_to_first_solution=_num(m.get("time_to_first_solution")),
        message=str(result.message or ""),
        error="",
    )
    row["history"] = json_safe(dict(result.history))
    return row


def error_row(spec: RunSpec, error: str) -> dict:
    """The row of a run that raised (or whose worker died): status ``error``."""
    row = _base(spec)
    row.update(status="error", feasible=False, length=None, optimal_length=None, gap_pct=None, time_total=None)
    row.update({c: None for c in METRIC_COLUMNS})
    row.update(message="", error=error, history={})
    return row


def describe_exception(exc: BaseException) -> str:
    """``ExceptionType: message`` on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


#: methods that run OMPL in a child process unless ``isolation="none"`` (or in a daemonic worker)
OMPL_METHODS = ("rrtstar", "informed_rrtstar", "bitstar", "prmstar", "rrtconnect")


def execute(spec: RunSpec) -> dict:
    """Run one spec through :func:`hybridplan.plan` and return its row; never raises (except on
    ``KeyboardInterrupt``/``SystemExit``).

    This is the function shipped to worker processes (local pool or Dask workers).
    """
    from ..io.json_files import as_scenario
    from ..planner import plan

    scenario = None
    try:
        options = json.loads(spec.options) or None
        scenario = as_scenario(spec.scenario_ref)  # loaded once: plan() and the heading columns share it
        result = plan(scenario, spec.method, options=options, seed=spec.seed,
                      time_limit=spec.time_limit, optimality_gap=spec.optimality_gap)
        row = row_from_result(spec, result, scenario)
    except Exception as exc:  # a failing run becomes a row, never the end of the suite
        row = error_row(spec, describe_exception(exc))
        row.update(heading_columns(scenario))
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row
