"""Options of the OMPL baselines (:class:`OMPLOptions`) and the planner tables."""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np

from ...errors import OptionsError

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


def _is_number(x: Any) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def _is_int(x: Any) -> bool:
    return isinstance(x, Integral) and not isinstance(x, bool)


@dataclass(frozen=True)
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

    time_limit: float = 1.0
    range: float | None = None
    goal_bias: float | None = None
    objective: str = "length"
    simplify: bool = False
    isolation: str = "process"
    motion_check: str = "exact"
    check_resolution: float | None = None
    interpolate: int | None = None
    max_iterations: int | None = None
    goal_headings: int = 16
    default_turning_radius: float = 0.05
    worker_slack: float = 30.0

    def __post_init__(self):
        def positive(name, value, *, optional):
            if value is None and optional:
                return
            if not _is_number(value) or not math.isfinite(float(value)) or float(value) <= 0:
                raise OptionsError(f"options.{name}", ("None or " if optional else "") + "a finite number > 0", value)

        positive("time_limit", self.time_limit, optional=False)
        positive("range", self.range, optional=True)
        positive("worker_slack", self.worker_slack, optional=False)
        positive("default_turning_radius", self.default_turning_radius, optional=False)
        if not _is_int(self.goal_headings) or self.goal_headings < 1:
            raise OptionsError("options.goal_headings", "an integer >= 1", self.goal_headings)
        if self.goal_bias is not None and (
            not _is_number(self.goal_bias) or not (0.0 <= float(self.goal_bias) <= 1.0)
        ):
            raise OptionsError("options.goal_bias", "None or a number in [0, 1]", self.goal_bias)
        if self.objective not in _OBJECTIVES:
            raise OptionsError("options.objective", f"one of {list(_OBJECTIVES)}", self.objective)
        if not isinstance(self.simplify, (bool, np.bool_)):
            raise OptionsError("options.simplify", "a bool", self.simplify)
        if self.isolation not in _ISOLATIONS:
            raise OptionsError("options.isolation", f"one of {list(_ISOLATIONS)}", self.isolation)
        if self.motion_check not in _MOTION_CHECKS:
            raise OptionsError("options.motion_check", f"one of {list(_MOTION_CHECKS)}", self.motion_check)
        if self.check_resolution is not None and (
            not _is_number(self.check_resolution) or not (0.0 < float(self.check_resolution) <= 1.0)
        ):
            raise OptionsError("options.check_resolution", "None or a number in (0, 1]", self.check_resolution)
        if self.interpolate is not None and (not _is_int(self.interpolate) or self.interpolate < 2):
            raise OptionsError("options.interpolate", "None or an integer >= 2", self.interpolate)
        if self.max_iterations is not None and (not _is_int(self.max_iterations) or self.max_iterations < 1):
            raise OptionsError("options.max_iterations", "None or an integer >= 1", self.max_iterations)

