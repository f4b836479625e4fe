"""Options and outcome of the NLP refinement (:func:`~hybridplan.search.refine.refine`).

Plain data: :class:`RefineOptions` checks every field on construction (an :class:`OptionsError` naming
the field), :class:`RefineOutcome` is what a call returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ...certify import Certificate
from ...curves import BSplineCurve
from ...errors import OptionsError
from ...validation import is_int, is_real

#: control-point counts the automatic rule rounds up to, so that NLP shapes recur across plans
N_CTRL_BUCKETS = (12, 16, 24, 32, 48, 64, 96, 128)


@dataclass(frozen=True)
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

    n_ctrl: int | None = None
    degree: int = 3
    samples_per_ctrl: int = 4
    n_samples: int | None = None
    k_nearest: int = 3
    k_polygon: int = 2
    margin: float | None = None
    bending_weight: float = 0.0
    curvature_safety: float = 0.98
    start_heading: float | None = None
    goal_heading: float | None = None
    polygon_sharpness: float = 2000.0
    max_speed_ratio: float = 3.0
    max_rounds: int = 6
    trust_floor: float = 1.0
    repair_passes: int = 4
    max_iter: int = 200
    tol: float = 1e-8
    print_level: int = 0

    def __post_init__(self):
        f = "refine."
        if self.n_ctrl is not None and (not is_int(self.n_ctrl) or self.n_ctrl < 4):
            raise OptionsError(f + "n_ctrl", "None or an integer >= 4", self.n_ctrl)
        if not is_int(self.degree) or not (2 <= self.degree <= 5):
            raise OptionsError(f + "degree", "an integer in [2, 5]", self.degree)
        if self.n_ctrl is not None and self.n_ctrl < self.degree + 1:
            raise OptionsError(f + "n_ctrl", f"at least degree + 1 = {self.degree + 1}", self.n_ctrl)
        if not is_int(self.samples_per_ctrl) or self.samples_per_ctrl < 2:
            raise OptionsError(f + "samples_per_ctrl", "an integer >= 2", self.samples_per_ctrl)
        if self.n_samples is not None and (not is_int(self.n_samples) or self.n_samples < 8):
            raise OptionsError(f + "n_samples", "None or an integer >= 8", self.n_samples)
        if not is_int(self.k_nearest) or not (1 <= self.k_nearest <= 32):
            raise OptionsError(f + "k_nearest", "an integer in [1, 32]", self.k_nearest)
        if not is_int(self.k_polygon) or not (1 <= self.k_polygon <= 32):
            raise OptionsError(f + "k_polygon", "an integer in [1, 32]", self.k_polygon)
        if self.margin is not None and (not is_real(self.margin) or self.margin < 0):
            raise OptionsError(f + "margin", "None or a number >= 0", self.margin)
        if not is_real(self.bending_weight) or self.bending_weight < 0:
            raise OptionsError(f + "bending_weight", "a number >= 0", self.bending_weight)
        if not is_real(self.curvature_safety) or not (0 < self.curvature_safety <= 1):
            raise OptionsError(f + "curvature_safety", "a number in (0, 1]", self.curvature_safety)
        for name in ("start_heading", "goal_heading"):
            v = getattr(self, name)
            if v is not None and not is_real(v):
                raise OptionsError(f + name, "None or a finite angle in radians", v)
        if not is_real(self.polygon_sharpness) or self.polygon_sharpness <= 0:
            raise OptionsError(f + "polygon_sharpness", "a number > 0", self.polygon_sharpness)
        if not is_real(self.max_speed_ratio) or self.max_speed_ratio <= 1:
            raise OptionsError(f + "max_speed_ratio", "a number > 1", self.max_speed_ratio)
        if not is_real(self.trust_floor) or self.trust_floor <= 0:
            raise OptionsError(f + "trust_floor", "a number > 0", self.trust_floor)
        if not is_int(self.repair_passes) or self.repair_passes < 0:
            raise OptionsError(f + "repair_passes", "an integer >= 0", self.repair_passes)
        if not is_int(self.max_rounds) or self.max_rounds < 1:
            raise OptionsError(f + "max_rounds", "an integer >= 1", self.max_rounds)
        if not is_int(self.max_iter) or self.max_iter < 1:
            raise OptionsError(f + "max_iter", "an integer >= 1", self.max_iter)
        if not is_real(self.tol) or self.tol <= 0:
            raise OptionsError(f + "tol", "a number > 0", self.tol)
        if not is_int(self.print_level) or not (0 <= self.print_level <= 12):
            raise OptionsError(f + "print_level", "an integer in [0, 12]", self.print_level)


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
