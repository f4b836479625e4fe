"""The seed method: PSO over the free points of a curve family, scored by the seed cost.

A particle is the ``n_free`` free points of a path ``[start, free..., goal]`` (flattened to
``2 * n_free`` coordinates, each inside the world's bounds). The whole swarm's paths are sampled
with the family's cached basis matrix and scored by the seed cost
(:class:`hybridplan.search.cost.SwarmCost`, compiled where the world has no occupancy grid).

Methods registered here: ``pso`` (clamped B-spline, global-best PSO: the seed's settings),
``pso-bezier`` (composite C1 cubic Bezier through the points), ``pso-spline`` (interpolating cubic
spline, the Yarpiz model) and ``dms-pso`` (B-spline with DMS-PSO).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..certified_result import certified_result, uncertified_result
from ..search.cost import DEFAULT_BETA, SwarmCost, seed_cost
from ..curves import CURVE_KINDS, CurveFamily, curve_family
from ..options import Bool, Int, OneOf, Real, nested, option, options_dataclass
from ..search.pso import PSOOptions, pso
from .registry import register_method
from ..result import PlanResult, Status
from ..scenario import Scenario

__all__ = ["SeedPlannerOptions", "BezierPSOOptions", "SplinePSOOptions", "DMSPSOOptions", "SearchOutcome",
           "search", "outcome_result", "outcome_uncertified", "run_pso", "run_pso_bezier", "run_pso_spline", "run_dms_pso"]


#: the curve family's check, shared by the options types that only change its default
_CURVE = OneOf(CURVE_KINDS)


@options_dataclass
class SeedPlannerOptions:
    """Options of the seed method (defaults: the seed paper's).

    Attributes
    ----------
    curve : {"bspline", "bezier", "spline"}, default "bspline"
        The curve family (see :func:`hybridplan.curves.curve_family`).
    n_free : int, default 3
        Free points between start and goal.
    degree : int, default 3
        B-spline degree (``curve="bspline"``).
    n_samples : int, default 100
        Samples per path for the cost.
    beta : float, default 100
        Penalty weight of the seed cost.
    margin : float or None, default None
        Extra distance, metres, by which obstacles are grown in the cost beyond the scenario's
        clearance. The seed cost only sees samples and trades a little penetration for length, so
        its optimum grazes obstacles; a small margin turns that into a certified gap. ``None`` means
        0.1 % of the world's diagonal; 0 is the seed's exact cost.
    pso : PSOOptions
        The swarm's settings (a dict of its fields is accepted).
    compiled : bool, default True
        Evaluate the swarm's cost and update it in compiled loops (Numba) on worlds without
        occupancy grids: the same numbers as the NumPy kernels, about 3 times faster on the seed's
        worlds. Loading Numba costs about 0.7 s once per process (the first compilation, once per
        installation, about 8 s); ``False`` avoids that in a process that plans only once.
    """

    curve: str = option("bspline", _CURVE)
    n_free: int = option(3, Int(0))
    degree: int = option(3, Int(1))
    n_samples: int = option(100, Int(2))
    beta: float = option(DEFAULT_BETA, Real(0.0))
    margin: float | None = option(None, Real(0.0, optional=True))
    pso: PSOOptions = nested(PSOOptions)
    compiled: bool = option(True, Bool())


@options_dataclass
class BezierPSOOptions(SeedPlannerOptions):
    """:class:`SeedPlannerOptions` with ``curve="bezier"``."""

    curve: str = option("bezier", _CURVE)


@options_dataclass
class SplinePSOOptions(SeedPlannerOptions):
    """:class:`SeedPlannerOptions` with ``curve="spline"``."""

    curve: str = option("spline", _CURVE)


@options_dataclass
class DMSPSOOptions(SeedPlannerOptions):
    """:class:`SeedPlannerOptions` with ``pso.variant="dms"``."""

    pso: PSOOptions = nested(PSOOptions, lambda: PSOOptions(variant="dms"))


@dataclass
class SearchOutcome:
    """What the global search found.

    Attributes
    ----------
    family : CurveFamily
        ``family.curve(points)`` is the curve of a point set.
    best_points : ndarray (n_points, 2)
        Start, the best free points, goal.
    best_cost, best_length, best_violation : float
    personal_best_points : ndarray (n_particles, n_points, 2)
    personal_best_costs : ndarray (n_particles,)
    history : dict of str to list
        ``best_cost`` after every iteration.
    nit, nfev : int
    stop_reason : str
    seconds : float
    """

    family: CurveFamily
    best_points: np.ndarray
    best_cost: float
    best_length: float
    best_violation: float
    personal_best_points: np.ndarray
    personal_best_costs: np.ndarray
    history: dict[str, list]
    nit: int
    nfev: int
    stop_reason: str
    seconds: float


def _points(scenario: Scenario, free: np.ndarray) -> np.ndarray:
    """``(batch, 2 * n_free)`` -> ``(batch, n_free + 2, 2)`` with start and goal attached."""
    b = free.shape[0]
    ends = np.broadcast_to(np.asarray([scenario.start, scenario.goal]), (b, 2, 2))
    return np.concatenate([ends[:, :1], free.reshape(b, -1, 2), ends[:, 1:]], axis=1)


def search(
    scenario: Scenario,
    options: SeedPlannerOptions = SeedPlannerOptions(),
    *,
    seed: int,
    time_limit: float | None = None,
    callback=None,
) -> SearchOutcome:
    """Run the seed method's PSO on a scenario (plain data in, plain data out)."""
    t0 = time.perf_counter()
    family = curve_family(options.curve, options.n_free + 2, options.degree)
    world, beta = scenario.world, options.beta
    clearance = scenario.clearance + (1e-3 * world.size if options.margin is None else options.margin)
    # the whole swarm's samples and costs at once, from the family's basis matrix (see SwarmCost)
    objective = SwarmCost(world, family.sample_matrix(options.n_samples), scenario.start, scenario.goal,
                          clearance, beta, compiled=options.compiled)

    x0, y0, x1, y1 = world.bounds
    lower = np.tile([x0, y0], options.n_free)
    upper = np.tile([x1, y1], options.n_free)
    deadline = None if time_limit is None else t0 + time_limit
    out = pso(objective, lower, upper, options.pso, rng=np.random.default_rng(seed), deadline=deadline,
              callback=callback, compiled=objective.compiled)
    best = _points(scenario, out.x[None])[0]
    # reported figures are the seed cost at the scenario's own clearance (without the margin)
    terms = seed_cost(family.samples(best, options.n_samples), world, scenario.clearance, beta)
    return SearchOutcome(
        family=family,
        best_points=best,
        best_cost=float(terms.cost),
        best_length=float(terms.length),
        best_violation=float(terms.violation),
        personal_best_points=_points(scenario, out.personal_best_x),
        personal_best_costs=out.personal_best_f,
        history={"best_cost": list(out.best_cost_history)},
        nit=out.nit,
        nfev=out.nfev,
        stop_reason=out.stop_reason,
        seconds=time.perf_counter() - t0,
    )


def _outcome_fields(s: SearchOutcome) -> dict:
    """The message, timings, history and metrics of a search outcome's result."""
    return dict(
        message=f"PSO stopped after {s.nit} iterations ({s.stop_reason}); seed cost {s.best_cost:.6g}",
        timings={"pso": s.seconds},
        history=s.history,
        metrics={
            "cost": s.best_cost,
            "sampled_length": s.best_length,
            "violation": s.best_violation,
            "iterations": s.nit,
            "evaluations": s.nfev,
        },
    )


def outcome_result(scenario: Scenario, method: str, options: SeedPlannerOptions, seed: int, s: SearchOutcome) -> PlanResult:
    """The :class:`PlanResult` of a search outcome (certified by :func:`hybridplan.certified_result.certified_result`)."""
    t1 = time.perf_counter()
    curve = s.family.curve(s.best_points)
    status = Status.TIMEOUT if s.stop_reason == "time_limit" and s.best_violation > 0 else None
    result = certified_result(scenario, method, curve=curve, status=status, seed=seed, options=options,
                              **_outcome_fields(s))
    result.timings["certify"] = time.perf_counter() - t1
    return result


def outcome_uncertified(scenario: Scenario, method: str, options: SeedPlannerOptions, seed: int,
                        s: SearchOutcome) -> PlanResult:
    """The result of a search outcome whose certificate nothing needed: never feasible (see
    :func:`hybridplan.certified_result.uncertified_result`)."""
    return uncertified_result(scenario, method, curve=s.family.curve(s.best_points), seed=seed, options=options,
                              **_outcome_fields(s))


def _make_runner(method: str):
    def run(scenario: Scenario, options: SeedPlannerOptions, *, seed: int, time_limit=None, callback=None) -> PlanResult:
        s = search(scenario, options, seed=seed, time_limit=time_limit, callback=callback)
        return outcome_result(scenario, method, options, seed, s)

    run.__name__ = f"run_{method.replace('-', '_')}"
    run.__qualname__ = run.__name__
    run.__doc__ = f"Run method ``{method}``: the seed PSO (see :func:`search`), certified."
    return run


#: the methods of this module: name -> (options type, description)
_METHODS = {
    "pso": (SeedPlannerOptions, "the seed method: global-best PSO over 3 free B-spline control points"),
    "pso-bezier": (BezierPSOOptions, "PSO over the via points of a composite C1 cubic Bezier curve"),
    "pso-spline": (SplinePSOOptions, "PSO over the via points of an interpolating cubic spline (the Yarpiz model)"),
    "dms-pso": (DMSPSOOptions, "Liang & Suganthan's dynamic multi-swarm PSO over B-spline control points"),
}
for _name, (_type, _description) in _METHODS.items():
    # module attributes named as in the registry's table (``run_pso``, ``run_pso_bezier``, ...)
    _run = register_method(_name, _type, randomised=True, description=_description)(_make_runner(_name))
    globals()[_run.__name__] = _run
del _name, _type, _description, _run
