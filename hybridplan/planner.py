"""`plan()`: the one entry point, in the manner of ``scipy.optimize.minimize``."""

from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np

from .errors import OptionsError
from .io.json_files import as_scenario
from .metrics import gap_pct
from .methods.registry import get_method
from .options import Int, Real, coerce
from .result import PlanResult
from .scenario import Scenario

__all__ = ["plan", "optimal_length", "lower_bound", "DEFAULT_METHOD"]

#: the method ``plan`` and the CLI use when none is named
DEFAULT_METHOD = "hybrid"


_SEED = Int(0, 2**63 - 1, optional=True, expected="None or an integer in [0, 2**63)")
_TIME_LIMIT = Real(0.0, open_low=True, optional=True, expected="None or a finite number of seconds > 0")


def _check_seed(seed: Any) -> int | None:
    seed = _SEED(seed, "seed")
    return None if seed is None else int(seed)


def _check_time_limit(time_limit: Any) -> float | None:
    time_limit = _TIME_LIMIT(time_limit, "time_limit")
    return None if time_limit is None else float(time_limit)


def _oracle_length(scenario: Scenario) -> float | None:
    from .search.oracle import handles_obstacles, known_shortest_path

    if not handles_obstacles(scenario):
        return None
    res = known_shortest_path(scenario)
    return float(res.length) if res.solved else None


def _constrained(scenario: Scenario) -> bool:
    return (scenario.max_curvature is not None or getattr(scenario, "start_heading", None) is not None
            or getattr(scenario, "goal_heading", None) is not None)


def lower_bound(scenario: Scenario, shortest: float | None = None) -> tuple[float | None, str | None]:
    """A proved lower bound of every feasible path's length, and what it is.

    The larger of the exact shortest path among the obstacles (curvature and headings ignored:
    every feasible path is one of the paths it minimises over) and, when both headings and a
    curvature bound are set, the obstacle-free Dubins distance between the two poses (every
    feasible path is a curvature-bounded path between them).
    """
    from .geometry.dubins import dubins_length

    shortest = optimal_length(scenario) if shortest is None else shortest
    bound, kind = shortest, ("exact shortest path, curvature and headings ignored" if shortest else None)
    hs, hg = getattr(scenario, "start_heading", None), getattr(scenario, "goal_heading", None)
    if scenario.max_curvature is not None and hs is not None and hg is not None:
        d = dubins_length((*scenario.start, hs), (*scenario.goal, hg), 1.0 / scenario.max_curvature)
        if bound is None or d > bound:
            bound, kind = d, "obstacle-free Dubins distance between the poses"
    return bound, kind


def optimal_length(scenario: Scenario) -> float | None:
    """The exact shortest feasible path length (ignoring any curvature bound), or ``None``.

    ``None`` when the oracle does not solve the world (an occupancy grid past its work limit, see
    :func:`hybridplan.search.oracle.supports`, unless a planner ran the longer search for it:
    :func:`hybridplan.search.oracle.known_shortest_path`) or no path exists.
    Cached per scenario.
    """
    return _oracle_length(scenario)


def plan(
    scenario: Scenario | str | dict,
    method: str = DEFAULT_METHOD,
    *,
    options: Any = None,
    seed: int | None = None,
    time_limit: float | None = None,
    callback: Callable[..., Any] | None = None,
    optimality_gap: bool = True,
) -> PlanResult:
    """Plan a path.

    Parameters
    ----------
    scenario : Scenario, str, path or dict
        A :class:`Scenario`, a scenario JSON file, a built-in scenario name, or a scenario dict.
    method : str
        A registered method (see :func:`hybridplan.method_names`); default ``"hybrid"``.
    options : dataclass or dict, optional
        The method's options (its ``options_type``), or a dict of its fields (nested options as
        dicts too). Unknown keys raise; an error names the field by its dotted path under the
        method's name (``"hybrid.pso.pso.n_particles"``). See :func:`hybridplan.methods.registry.show_options`.
    seed : int, optional
        Seed of randomised methods; drawn at random (and recorded in the result) when ``None``.
    time_limit : float, optional
        Wall-clock budget in seconds, honoured by every method.
    callback : callable, optional
        Progress callback; its arguments depend on the method (PSO: ``callback(iteration, best_cost)``).
    optimality_gap : bool
        Add ``optimal_length`` and ``gap_pct`` to the metrics: the exact oracle's optimum (circles,
        polygons and occupancy grids). With a curvature bound or headings the optimum is unknown:
        ``optimal_length`` and ``gap_pct`` are ``None`` and ``lower_bound_length``,
        ``lower_bound_kind`` and ``lower_bound_gap_pct`` give the gap to a proved lower bound
        (:func:`lower_bound`). When the scenario has a ``reference_length`` (e.g. a MovingAI query),
        add ``reference_length``, ``reference_kind`` and ``reference_gap_pct`` too: a MovingAI length
        is that of the best 8-connected grid path, not an optimum of the continuous problem (a
        continuous path can be shorter, so the reference gap may be negative).

    Returns
    -------
    PlanResult
        Never ``None``; solver failures are reported in ``status``.

    Raises
    ------
    ScenarioError, UnknownMethodError, OptionsError
        ``ValueError`` subclasses for malformed input, raised before any work.
    """
    scen = as_scenario(scenario)
    m = get_method(method)
    opts = coerce(m.options_type, options, m.name, label="options")
    seed = _check_seed(seed)
    time_limit = _check_time_limit(time_limit)
    if callback is not None and not callable(callback):
        raise OptionsError("callback", "None or a callable", callback)
    if m.randomised and seed is None:
        seed = int(np.random.SeedSequence().entropy % (2**32))
    t0 = time.perf_counter()
    result = m.run(scen, opts, seed=seed if m.randomised else None, time_limit=time_limit, callback=callback)
    result.timings["total"] = time.perf_counter() - t0
    if optimality_gap:
        t1 = time.perf_counter()
        opt = optimal_length(scen)
        result.timings["oracle"] = time.perf_counter() - t1
        finite = math.isfinite(result.length)
        if _constrained(scen):
            # the exact optimum of a curvature- or heading-constrained problem is unknown: report
            # the gap to a proved lower bound instead, named as one
            bound, kind = lower_bound(scen, opt)
            result.metrics["optimal_length"] = None
            result.metrics["gap_pct"] = None
            result.metrics["lower_bound_length"] = bound
            result.metrics["lower_bound_kind"] = kind
            result.metrics["lower_bound_gap_pct"] = gap_pct(result.length, bound) if bound and finite else None
        else:
            result.metrics["optimal_length"] = opt
            result.metrics["gap_pct"] = gap_pct(result.length, opt) if opt and finite else None
        ref = scen.reference_length
        if ref is not None:
            result.metrics["reference_length"] = float(ref)
            result.metrics["reference_kind"] = scen.reference_kind
            result.metrics["reference_gap_pct"] = gap_pct(result.length, ref) if finite else None
    return result
