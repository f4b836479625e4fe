"""The registered OMPL methods: options checks, isolation, and the result through :func:`certified_result`."""

from __future__ import annotations

import inspect

import numpy as np

from ...certified_result import certified_result
from ...options import fail
from ..registry import register_method
from ...result import PlanResult, Status
from ...scenario import Scenario
from .isolation import _ChildStartError, _solve_in_process, _solve_isolated, _where
from .options import _DESCRIPTIONS, CURVED_PLANNERS, PLANNERS, OMPLOptions

# ---------------------------------------------------------------------------------------------
# the hybridplan side
# ---------------------------------------------------------------------------------------------


def _run(planner: str, scenario: Scenario, options: OMPLOptions, *, seed, time_limit, callback) -> PlanResult:
    if not isinstance(options, OMPLOptions):
        fail(planner, "an OMPLOptions", options)
    if planner == "prmstar" and options.max_iterations is not None:
        # OMPLOptions is shared by every OMPL method: a rule of one method is checked here, named
        # with the method like the errors of plan()
        fail(f"{planner}.max_iterations", "None for prmstar (PRM* needs a C++ timer as termination condition)",
             options.max_iterations)
    budget = float(time_limit) if time_limit is not None else float(options.time_limit)
    where, reason = _where(options)
    out = None
    if where == "spawn":
        try:
            out = _solve_isolated(planner, scenario, options, seed, budget)
        except _ChildStartError as exc:
            where, reason = "in-process", f"the OMPL child process could not be started ({exc})"
    if out is None:
        out = _solve_in_process(planner, scenario, options, seed, budget, callback)
    spawned = where == "spawn"

    curved = planner in CURVED_PLANNERS
    base_metrics = {"motion_check": "exact-arcs" if curved else options.motion_check, "isolation": where, "isolation_reason": reason}
    if "error" in out:
        timings = {"worker_startup": out["wall"]} if spawned else {}
        return certified_result(
            scenario, planner, status=Status.FAILED, message=out["error"], timings=timings, seed=seed,
            options=options, metrics={**base_metrics, "time_to_first_solution": None},
            history={"time": [], "best_cost": []},
        )
    if seed is not None and not out["metrics"]["seed_effective"]:
        out["message"] += ("; OMPL seed not applied (its RNG is process-wide and was already used in this "
                           "process): this seeded run is not reproducible")
    timings = dict(out["timings"])
    if spawned:
        # spawn, interpreter and module imports, pickling: everything the worker did not spend planning
        timings["worker_startup"] = max(0.0, out["wall"] - out["work_time"])
        if callback is not None:  # progress cannot cross the process boundary live: replay it
            for t, c in zip(out["history"]["time"], out["history"]["best_cost"]):
                callback(t, c)
    metrics = {**base_metrics, **out["metrics"]}
    if out["solved"]:
        extra = {}
        message = out["message"]
        if curved:
            message += "; " + _curved_message(planner, scenario, metrics)
            poses = out.get("poses")
            if poses is not None:
                if _FINISH_TAKES_POSES:
                    extra["poses"] = poses
                else:  # the result type has no poses field (yet): carried in the metrics
                    metrics["poses"] = np.asarray(poses, dtype=float).tolist()
        return certified_result(
            scenario, planner, path=out["path"], message=message, timings=timings,
            history=out["history"], seed=seed, options=options, metrics=metrics, **extra,
        )
    status = Status.TIMEOUT if out["ompl_status"] in ("Timeout", "Approximate solution") else Status.FAILED
    return certified_result(
        scenario, planner, status=status, message=f"{out['message']}; no exact solution within {budget:g} s",
        timings=timings, history=out["history"], seed=seed, options=options, metrics=metrics,
    )


_FINISH_TAKES_POSES = "poses" in inspect.signature(certified_result).parameters


def _curved_message(planner: str, scenario: Scenario, m: dict) -> str:
    """What the exact Dubins / Reeds--Shepp check proved, and what it did not."""
    rho = m.get("turning_radius")
    if m.get("dubins_certified"):
        said = (f"proved: every motion is the shortest {'Reeds-Shepp' if planner.endswith('reedsshepp') else 'Dubins'} path "
                f"of radius {rho:.6g} and keeps the clearance and the bounds (exact arc and segment "
                "distances; on grids a chord+sagitta lower bound), curvature <= 1/radius, headings matched")
    else:
        reasons = []
        if not m.get("dubins_motions_exact", False):
            reasons.append("a motion failed its exact re-check or did not match OMPL's steering path")
        if not m.get("headings_matched", False):
            reasons.append("an end heading differs")
        said = "not proved (" + ", ".join(reasons or ["see metrics"]) + ")"
    note = ("; the sampled polyline's own certificate rejects its turning vertices (a polyline has "
            "unbounded curvature there), so 'feasible' stays false" if scenario.max_curvature is not None else "")
    return f"curvature-bounded path (metrics['dubins_certified']): {said}{note}"


def _register(name: str) -> None:
    def run(scenario: Scenario, options: OMPLOptions, *, seed, time_limit, callback) -> PlanResult:
        return _run(name, scenario, options, seed=seed, time_limit=time_limit, callback=callback)

    run.__name__ = f"run_{name}"
    run.__doc__ = f"{_DESCRIPTIONS[name]} (see :class:`OMPLOptions`)."
    register_method(name, OMPLOptions, randomised=True, description=_DESCRIPTIONS[name])(run)
    globals()[run.__name__] = run  # the entry point the registry's table names (module:run_<name>)


for _name in (*PLANNERS, *CURVED_PLANNERS):
    _register(_name)
del _name
