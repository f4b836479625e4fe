"""Options of the OMPL baselines (:class:`OMPLOptions`) and the planner tables."""

from __future__ import annotations

from ...options import Bool, Int, OneOf, Real, option, options_dataclass

__all__ = ["OMPLOptions", "PLANNERS", "CURVED_PLANNERS"]

#: method name -> (OMPL class name in ``ompl.geometric``, whether it is an anytime optimiser)
PLANNERS: dict[str, tuple[str, bool]] = {
    "rrtstar": ("RRTstar", True),
    "informed_rrtstar": ("InformedRRTstar", True),
    "bitstar": ("BITstar", True),
    "prmstar": ("PRMstar", True),
    "rrtconnect": ("RRTConnect", False),
}

#: curvature-bounded methods -> (OMPL class, anytime, steering: "dubins" forward only or
#: "reedsshepp" with reversing), all in OMPL's SE(2) Dubins / Reeds--Shepp state spaces
CURVED_PLANNERS: dict[str, tuple[str, bool, str]] = {
    "rrtstar-dubins": ("RRTstar", True, "dubins"),
    "informed_rrtstar-dubins": ("InformedRRTstar", True, "dubins"),
    "bitstar-dubins": ("BITstar", True, "dubins"),
    "rrtconnect-dubins": ("RRTConnect", False, "dubins"),
    "rrtstar-reedsshepp": ("RRTstar", True, "reedsshepp"),
    "rrtconnect-reedsshepp": ("RRTConnect", False, "reedsshepp"),
}

_DESCRIPTIONS = {
    "rrtstar-dubins": "OMPL RRT* over Dubins paths (turning radius 1/max_curvature), exact arc/segment checks",
    "informed_rrtstar-dubins": "OMPL Informed RRT* over Dubins paths, exact arc/segment checks",
    "bitstar-dubins": "OMPL BIT* over Dubins paths, exact arc/segment checks",
    "rrtconnect-dubins": "OMPL RRT-Connect over Dubins paths (first solution), exact arc/segment checks",
    "rrtstar-reedsshepp": "OMPL RRT* over Reeds-Shepp paths (reversing allowed), exact arc/segment checks",
    "rrtconnect-reedsshepp": "OMPL RRT-Connect over Reeds-Shepp paths (first solution), exact arc/segment checks",
    "rrtstar": "OMPL RRT* (asymptotically optimal tree), exact segment collision checks",
    "informed_rrtstar": "OMPL Informed RRT* (RRT* sampling the informed ellipse), exact segment checks",
    "bitstar": "OMPL BIT* (batch informed trees), exact segment collision checks",
    "prmstar": "OMPL PRM* (asymptotically optimal roadmap), exact segment collision checks",
    "rrtconnect": "OMPL RRT-Connect (bidirectional, first solution only), exact segment checks",
}

_OBJECTIVES = ("length",)
_ISOLATIONS = ("process", "none")
_MOTION_CHECKS = ("exact", "ompl")

# OMPL's seed is an unsigned 32-bit value and 0 means "no seed"
_OMPL_SEED_MODULUS = 2**32 - 1


#: a finite number > 0 (a time, a length)
_POSITIVE = Real(0.0, open_low=True)


@options_dataclass
class OMPLOptions:
    """Options of the OMPL baselines (``rrtstar``, ``informed_rrtstar``, ``bitstar``, ``prmstar``, ``rrtconnect``).

    Parameters
    ----------
    time_limit : float, default 1.0
        Planning budget of OMPL's ``solve`` in seconds, > 0. ``plan(..., time_limit=...)`` overrides
        it. The anytime planners use all of it (BIT* may stop early when it proves its path
        optimal); RRT-Connect stops at its first solution. Process start-up and simplification are
        not counted (they are reported in ``timings["worker_startup"]`` and ``timings["simplify"]``).
    range : float or None, default None
        Longest motion added to a tree in one step, metres, > 0 (``setRange``; RRT*, Informed RRT*
        and RRT-Connect). ``None`` keeps OMPL's default (20 % of the space's maximum extent).
        Ignored by BIT* and PRM* (recorded in ``metrics["ignored_options"]``).
    goal_bias : float or None, default None
        Probability in ``[0, 1]`` of sampling the goal (``setGoalBias``; RRT* and Informed RRT*).
        ``None`` keeps OMPL's default (0.05). Ignored by the other planners.
    objective : {"length"}, default "length"
        Optimisation objective: ``"length"`` is OMPL's ``PathLengthOptimizationObjective``.
        RRT-Connect is not an optimiser and ignores it.
    simplify : bool, default False
        Post-process the path with OMPL's ``PathSimplifier``: ``simplifyMax`` (shortcutting and
        vertex reduction until no improvement) followed by ``smoothBSpline``. Each stage is
        re-checked segment by segment with the exact checker; a stage whose output fails is dropped
        (``metrics["simplified"]`` says which stage was kept). Its time is ``timings["simplify"]``.
    isolation : {"process", "none"}, default "process"
        ``"process"`` runs every plan in a fresh child interpreter, so the OMPL seed takes
        effect (seeded runs are reproducible) and a crash or hang of OMPL cannot take the caller
        down: a worker that does not answer within ``time_limit + worker_slack`` seconds is killed
        and the result is ``FAILED``. In a daemonic process (a default Dask worker) the plan runs
        in-process instead (see the module notes; ``metrics["isolation"]`` tells which way it ran).
        ``"none"`` runs in the calling process: faster to start, but OMPL's seed only takes effect
        for the first OMPL run of the process (``metrics["seed_effective"]`` tells).
    motion_check : {"exact", "ompl"}, default "exact"
        ``"exact"``: motions are checked by exact segment-to-obstacle distance. ``"ompl"``: OMPL's
        discrete ``DiscreteMotionValidator`` (states every ``check_resolution`` of the space's
        extent), which can clip obstacles -- for comparisons only; the certifier still judges the path.
    check_resolution : float or None, default None
        Resolution of OMPL's discrete motion check as a fraction of the space's maximum extent, in
        ``(0, 1]`` (``setStateValidityCheckingResolution``; OMPL's default 0.01 when ``None``). Only
        used with ``motion_check="ompl"``.
    interpolate : int or None, default None
        When set (>= 2), the final path is resampled by ``PathGeometric.interpolate(n)`` to at least
        ``n`` evenly spread vertices along the same polyline (the geometry does not change).
    max_iterations : int or None, default None
        Stop after this many planner iterations (termination-condition evaluations), >= 1, or at the
        time limit, whichever comes first. With a fresh process this makes the anytime planners'
        result independent of machine speed. Not supported by ``prmstar`` (its termination condition
        must be a C++ timer, see the module notes).
    goal_headings : int, default 16
        Curvature-bounded methods with a free goal heading: Informed RRT* and BIT* need a countable
        goal, so the goal is this many poses at evenly spaced headings (``GoalStates``); RRT* and
        RRT-Connect use a ``GoalSpace`` over every heading instead and ignore it. >= 1.
    default_turning_radius : float, default 0.05
        Curvature-bounded methods on a scenario without ``max_curvature``: the turning radius as a
        fraction of the world's diagonal, > 0 (with a bound the radius is ``1 / max_curvature``).
    worker_slack : float, default 30.0
        Seconds beyond ``time_limit`` that a child process is given (start-up, set-up,
        simplification) before it is considered hung and killed, > 0; in-process runs are reported
        ``FAILED`` after the same time.
    """

    time_limit: float = option(1.0, _POSITIVE)
    range: float | None = option(None, Real(0.0, open_low=True, optional=True))
    goal_bias: float | None = option(None, Real(0.0, 1.0, optional=True))
    objective: str = option("length", OneOf(_OBJECTIVES))
    simplify: bool = option(False, Bool())
    isolation: str = option("process", OneOf(_ISOLATIONS))
    motion_check: str = option("exact", OneOf(_MOTION_CHECKS))
    check_resolution: float | None = option(None, Real(0.0, 1.0, open_low=True, optional=True))
    interpolate: int | None = option(None, Int(2, optional=True))
    max_iterations: int | None = option(None, Int(1, optional=True))
    goal_headings: int = option(16, Int(1))
    default_turning_radius: float = option(0.05, _POSITIVE)
    worker_slack: float = option(30.0, _POSITIVE)
