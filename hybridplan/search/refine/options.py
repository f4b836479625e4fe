"""Options and outcome of the NLP refinement (:func:`~hybridplan.search.refine.refine`).

Plain data: :class:`RefineOptions` checks every field on construction (an :class:`OptionsError` naming
the field), :class:`RefineOutcome` is what a call returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ...certify import Certificate
from ...curves import BSplineCurve
from ...options import Int, Real, fail, option, options_dataclass

#: control-point counts the automatic rule rounds up to, so that NLP shapes recur across plans
N_CTRL_BUCKETS = (12, 16, 24, 32, 48, 64, 96, 128)


#: a tangent direction in radians, or ``None`` (free)
_HEADING = Real(optional=True, expected="None or a finite angle in radians")


@options_dataclass
class RefineOptions:
    """Options of :func:`refine` (and of the ``refine`` stage of ``hybrid``).

    Parameters
    ----------
    n_ctrl : int or None, default None
        Control points of the refined B-spline (start and goal included). ``None``: the rule of
        :func:`auto_n_ctrl` (from the number of obstacles near the initial curve).
    degree : int, default 3
        Degree of the refined B-spline (>= 2; 3 gives continuous curvature).
    samples_per_ctrl : int, default 4
        Constraint samples per control point: ``n_samples = samples_per_ctrl * n_ctrl`` unless
        ``n_samples`` is given.
    n_samples : int or None, default None
        Constraint samples (evenly spaced in the parameter, ends included).
    k_nearest : int, default 3
        Circles constraining each sample (its nearest by surface distance).
    k_polygon : int, default 2
        Convex polygon pieces constraining each sample.
    margin : float or None, default None
        Extra clearance demanded at the samples, metres. ``None``: ``1.5 h^2 / (8 R_min) + 1e-5 D``
        (the sagitta rule of :mod:`hybridplan.search.refine`).
    bending_weight : float, default 0
        Weight ``w`` of the bending term (normalised units: the curve scaled to a unit world).
    curvature_safety : float, default 0.98
        The NLP bounds the curvature by ``curvature_safety * max_curvature`` so that the
        certificate (a strict bound between samples) passes.
    start_heading, goal_heading : float or None, default None
        Required tangent direction at start / goal, radians (``None``: free).
    polygon_sharpness : float, default 2000
        ``alpha`` of the log-sum-exp polygon constraint, per unit of the world's diagonal.
    max_speed_ratio : float, default 3
        No sample segment may be longer than ``max_speed_ratio`` times the average segment of a
        curve as long as the warm start (or 1.5 x the straight line, if longer). This stops the
        optimiser "tunnelling" through an obstacle between two far-apart samples.
    trust_floor : float, default 1
        Smallest trust-region half-width, in sample spacings (trust-region rounds follow a solve
        whose samples crossed obstacles outside their active sets).
    repair_passes : int, default 4
        Extra repair-and-refit passes of an infeasible warm start (see :func:`repair_polyline`).
    max_rounds : int, default 6
        Most NLP solves per call (trust-region rounds after active-set changes, and
        certificate-driven retries with denser samples).
    max_iter : int, default 200
        IPOPT iteration limit per solve.
    tol : float, default 1e-8
        IPOPT tolerance (normalised units).
    print_level : int, default 0
        IPOPT verbosity (0 silent).
    """

    n_ctrl: int | None = option(None, Int(4, optional=True))
    degree: int = option(3, Int(2, 5))
    samples_per_ctrl: int = option(4, Int(2))
    n_samples: int | None = option(None, Int(8, optional=True))
    k_nearest: int = option(3, Int(1, 32))
    k_polygon: int = option(2, Int(1, 32))
    margin: float | None = option(None, Real(0.0, optional=True))
    bending_weight: float = option(0.0, Real(0.0))
    curvature_safety: float = option(0.98, Real(0.0, 1.0, open_low=True))
    start_heading: float | None = option(None, _HEADING)
    goal_heading: float | None = option(None, _HEADING)
    polygon_sharpness: float = option(2000.0, Real(0.0, open_low=True))
    max_speed_ratio: float = option(3.0, Real(1.0, open_low=True))
    max_rounds: int = option(6, Int(1))
    trust_floor: float = option(1.0, Real(0.0, open_low=True))
    repair_passes: int = option(4, Int(0))
    max_iter: int = option(200, Int(1))
    tol: float = option(1e-8, Real(0.0, open_low=True))
    print_level: int = option(0, Int(0, 12))

    def _check(self):
        if self.n_ctrl is not None and self.n_ctrl < self.degree + 1:
            fail("n_ctrl", f"at least degree + 1 = {self.degree + 1}", self.n_ctrl)


@dataclass(frozen=True)
class RefineOutcome:
    """What :func:`refine` found.

    Attributes
    ----------
    curve : BSplineCurve or None
        The refined curve: the shortest certified one of all rounds, else the last solve's
        (``None`` only if no solve ran, e.g. the time limit was already spent).
    certified : bool
        ``curve`` passed :func:`~hybridplan.certify.certify_curve`.
    certificate : Certificate or None
        The certificate of ``curve``.
    ipopt_status : str
        IPOPT's return status of the solve that produced ``curve`` (``"not_run"`` if none).
    ipopt_iterations : int
        IPOPT iterations summed over all rounds.
    rounds : int
        NLP solves made.
    n_control_points, n_samples : int
        Size of the NLP that produced ``curve``.
    margin : float
        Sample margin of that NLP, metres.
    warm_start : BSplineCurve
        The least-squares fit of the initial curve on the refined spline (the first warm start).
    timings : dict of str to float
        Seconds: ``setup`` (fit, active sets), ``nlp_build`` (0 when every solver was cached),
        ``solve`` (IPOPT) and ``certify``.
    n_builds : int
        NLPs built during this call, counting each occupancy grid's smooth field built for it
        (0: all solvers and fields came from the cache).
    message : str
        One line on what happened.
    history : list of dict
        Per round: ``status``, ``iterations``, ``length``, ``certified``, ``n_samples``, ``margin``.
    """

    curve: BSplineCurve | None
    certified: bool
    certificate: Certificate | None
    ipopt_status: str
    ipopt_iterations: int
    rounds: int
    n_control_points: int
    n_samples: int
    margin: float
    warm_start: BSplineCurve | None
    timings: dict[str, float] = field(default_factory=dict)
    n_builds: int = 0
    message: str = ""
    history: list = field(default_factory=list)

    @property
    def length(self) -> float:
        """Arc length of ``curve`` (``inf`` without one)."""
        return float(self.curve.length) if self.curve is not None else float("inf")
