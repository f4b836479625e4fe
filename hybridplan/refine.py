"""Gradient refinement of a path: an NLP over B-spline control points, solved by CasADi + IPOPT.

:func:`refine` takes any initial curve (typically the PSO result), fits it by least squares onto a
finer clamped uniform B-spline, and solves

.. math::

    \\min_{C_1..C_{n-2}} \\; (m-1) \\sum_{j=1}^{m-1} |P_j - P_{j-1}|^2
        + w \\, \\frac{1}{m} \\sum_{j} |C''(u_j)|^2,
    \\qquad P_j = C(u_j), \\; u_j = j / (m - 1),

subject to clearance at the ``m`` samples, control points inside the bounds (which, by the convex
hull property, keeps the whole curve inside), fixed start and goal, and optionally the curvature
bound and start / goal headings.

Why this objective
    The discrete energy ``(m-1) sum |dP|^2`` is at least ``(sum |dP|)^2`` (Cauchy-Schwarz) with
    equality at constant speed, so it is minimised by the shortest path traversed at constant
    speed. Unlike the sum of segment lengths it is a convex quadratic with a constant Hessian; IPOPT
    converges in tens of iterations where the length objective takes hundreds (it is not smooth at
    zero-length segments and leaves the parametrisation free). The bending term
    ``integral |C''|^2 du`` (weight ``w``, default 0) trades length for smoothness.

Units
    The NLP is posed in normalised coordinates ``(p - centre) / D`` (``D`` the world's diagonal)
    so that IPOPT's tolerances mean the same in every world; everything the caller sees is in
    world units.

Constraints (see :class:`RefineOptions`)
    * circles: ``((x - cx)^2 + (y - cy)^2 - R^2) / (2 R) >= 0`` with ``R = r + clearance + margin``,
      which is ``~ dist - R`` near the surface (well scaled);
    * polygons: split into convex pieces (the polygon itself if convex, else an ear-clipping
      triangulation); outside a piece with edge functions ``z_e = n_e . p - b_e`` (outward unit
      normals) iff ``max_e z_e > 0``, and ``max_e z_e`` is a lower bound of the distance to the
      piece. The smooth lower bound ``LSE_alpha(z) - log(E) / alpha <= max_e z_e`` is required to be
      at least ``clearance + margin``, which implies the true clearance. (With ``clearance > 0`` the
      offset piece has mitred rather than round corners: conservative near vertices.)
    * occupancy grids: ``sdf(p) >= clearance + margin + 1.0 r`` at every inner sample, ``sdf`` the
      interpolating bicubic spline of the grid's distance field (:meth:`OccupancyGrid.field`, the
      spline of ``smooth_distance``; fitted by FITPACK and handed to ``casadi.Function.bspline``,
      since CasADi's own ``interpolant`` fit takes minutes on 1000 x 1000 samples). ``1.0 r``
      (``r`` the resolution) is the field's error bound :data:`~hybridplan.grid.SMOOTH_CUBIC_ERROR`,
      so the exact clearance the certificate checks holds at the samples. The field covers the
      world's bounds when that is at most :data:`FULL_FIELD_SAMPLES` samples, else a crop around
      the warm start (:func:`_grid_crop`); the control points are boxed into it;
    * each sample is constrained only by its ``k_nearest`` nearest circles and ``k_polygon``
      nearest polygon pieces (a cKDTree over circle centres), padded with inactive dummies, so the
      NLP grows linearly with the number of samples, not with the number of obstacles. After a
      solve the sets are recomputed; if a sample violates an obstacle that was not in its set, the
      NLP is solved again with the new sets in *trust-region* rounds: from a sample-feasible start
      each control point may move only so far that no sample can reach an obstacle outside its
      set (the distance to the first obstacle outside the set, see :func:`_trust_boxes`);
    * speed: no sample segment longer than ``max_speed_ratio`` times the average, so the curve
      cannot "tunnel" through an obstacle between two far-apart feasible samples;
    * curvature: ``0.98 kappa |C'|^3 -/+ (x'y'' - y'x'') >= 0`` at the samples.

Infeasible warm starts (the PSO's paths often clip obstacles between its samples)
    The initial curve is first *repaired* (:func:`repair_polyline`: each crossing of a cluster of
    overlapping circles is shifted to one side as a whole), then fitted. If the fit still enters
    circles, those circles start shrunk to where the warm start passes and grow back over three
    *continuation* solves, so the path is pushed out gradually rather than split across an
    obstacle. A warm start whose homotopy class is blocked (it threads between overlapping
    obstacles) cannot be fixed by a local method: the outcome is then not certified.

Margin
    The NLP sees only samples, and the certifier (:func:`hybridplan.certify.certify_curve`) is
    strict. Between two samples ``h`` apart (arc length) that lie on an offset circle of radius
    ``R``, a curve straighter than the circle dips inside it by at most the sagitta
    ``h^2 / (8 R)``; the default margin is ``1.5 h^2 / (8 R_min) + 1e-5 D``. If the certificate
    still fails, the samples are doubled and the margin doubled (``max_rounds`` in all).

Solver cache
    Each NLP is built once per *shape* -- ``(n_ctrl, degree, n_samples, k_nearest, k_polygon,
    piece edges, curvature on/off, start heading on/off, goal heading on/off)`` -- with start, goal,
    obstacle data, margins and weights as parameters, and kept in a module-level cache reused by
    every later plan (:func:`solver_cache_info`). A grid's field is baked into the NLP, so a shape
    with grids also carries each grid's identity (occupancy digest, resolution, origin) and crop:
    one build per map, crop and shape, reused by every query on that map (world centre and
    diagonal, clearance and margins are parameters).

casadi is imported lazily inside the functions that need it, so ``import hybridplan`` stays cheap.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from .certify import Certificate, certify_curve
from .grid import SMOOTH_CUBIC_ERROR
from .curves import BSplineCurve, basis_matrix, clamped_uniform_knots
from .errors import OptionsError
from .scenario import Scenario
from .validation import is_int, is_real
from .geometry.decompose import convex_pieces
from .world import Polygon, World

__all__ = [
    "RefineOptions",
    "RefineOutcome",
    "refine",
    "fit_curve",
    "auto_n_ctrl",
    "solver_cache_info",
    "clear_solver_cache",
    "convex_pieces",
    "N_CTRL_BUCKETS",
]

#: control-point counts the automatic rule rounds up to, so that NLP shapes recur across plans
N_CTRL_BUCKETS = (12, 16, 24, 32, 48, 64, 96, 128)

#: IPOPT return statuses whose point is a (local) solution
_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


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
        (the sagitta rule of the module docstring).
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


# ---------------------------------------------------------------------------------------------
# geometry: normalisation, convex polygon pieces, spatial index
# ---------------------------------------------------------------------------------------------


def _piece_halfplanes(piece: np.ndarray, n_edges: int) -> np.ndarray:
    """``(n_edges, 3)`` rows ``(nx, ny, b)``: outward unit normals and offsets, padded.

    Padding rows are ``(0, 0, 1e3)``: ``z = -1e3`` never wins the maximum and adds ``~0`` to the
    log-sum-exp.
    """
    a = piece
    b = np.roll(piece, -1, axis=0)
    d = b - a
    nrm = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
    out = np.tile(np.array([0.0, 0.0, 1e3]), (n_edges, 1))
    out[: len(piece), :2] = nrm
    out[: len(piece), 2] = np.einsum("ij,ij->i", nrm, a)
    return out


def _edge_bucket(n: int) -> int:
    for b in (3, 4, 6, 8, 12, 16, 24, 32):
        if n <= b:
            return b
    return int(n)


@dataclass(frozen=True, eq=False)
class _Geometry:
    """A world in normalised coordinates, with its spatial indexes."""

    centre: np.ndarray          # (2,)
    scale: float                # the world's diagonal D
    bounds: np.ndarray          # (4,) normalised
    circles: np.ndarray         # (nc, 3) normalised x, y, r
    tree: Any                   # cKDTree over circle centres or None
    pieces: np.ndarray          # (npc, E, 3) normalised half-planes of convex polygon pieces
    n_edges: int                # E (0 without polygons)
    r_max: float                # largest normalised radius

    def to_norm(self, p: np.ndarray) -> np.ndarray:
        return (np.asarray(p, dtype=float) - self.centre) / self.scale

    def to_world(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=float) * self.scale + self.centre


@lru_cache(maxsize=32)
def _geometry(world: World) -> _Geometry:
    from scipy.spatial import cKDTree

    x0, y0, x1, y1 = world.bounds
    centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    scale = world.size
    bounds = np.array([(x0 - centre[0]) / scale, (y0 - centre[1]) / scale,
                       (x1 - centre[0]) / scale, (y1 - centre[1]) / scale])
    circles = world.circles.copy()
    circles[:, :2] = (circles[:, :2] - centre) / scale
    circles[:, 2] /= scale
    tree = cKDTree(circles[:, :2]) if len(circles) else None
    raw = []
    for poly in world.polygons:
        for piece in convex_pieces(poly):
            raw.append((piece - centre) / scale)
    n_edges = _edge_bucket(max(len(p) for p in raw)) if raw else 0
    pieces = np.array([_piece_halfplanes(p, n_edges) for p in raw]).reshape(-1, max(n_edges, 1), 3)
    return _Geometry(centre, float(scale), bounds, circles, tree, pieces, n_edges,
                     float(circles[:, 2].max()) if len(circles) else 0.0)


def _piece_values(geo: _Geometry, pts: np.ndarray) -> np.ndarray:
    """``max_e z_e`` of every sample against every polygon piece, shape ``(m, n_pieces)``."""
    if not len(geo.pieces):
        return np.zeros((len(pts), 0))
    hp = geo.pieces
    z = pts[:, None, None, 0] * hp[None, :, :, 0] + pts[:, None, None, 1] * hp[None, :, :, 1] - hp[None, :, :, 2]
    return z.max(axis=-1)


# ---------------------------------------------------------------------------------------------
# the NLP and its cache
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Shape:
    n_ctrl: int
    degree: int
    n_samples: int
    k_circle: int      # 0 without circles
    k_piece: int       # 0 without polygons
    n_edges: int       # edges per polygon piece (0 without polygons)
    curvature: bool
    start_heading: bool
    goal_heading: bool
    grids: tuple = ()  # one _GridField key per occupancy grid: (grid identity, crop)


class _Deadline:
    """Holds the wall-clock deadline the IPOPT iteration callback checks (set before each solve)."""

    def __init__(self):
        self.at = math.inf


@dataclass(eq=False)
class _Solver:
    shape: _Shape
    solver: Any
    n_x: int
    n_p: int
    lbg: np.ndarray
    ubg: np.ndarray
    deadline: _Deadline
    callback: Any
    build_time: float
    B0: np.ndarray
    lock: Any = field(default_factory=threading.Lock)


#: IPOPT settings of every refinement NLP (besides print_level, tol and max_iter)
_IPOPT_OPTIONS: dict[str, Any] = {
    "acceptable_tol": 1e-6,
    "constr_viol_tol": 1e-9,
    "mu_strategy": "monotone",
    "mu_init": 1e-4,
    "linear_solver": "mumps",
}

_CACHE: dict[tuple, _Solver] = {}
_CACHE_LOCK = threading.Lock()
_STATS = {"builds": 0, "hits": 0}

#: NLPs holding an occupancy grid's field are kept at most this many (they hold the map's spline)
MAX_GRID_SOLVERS = 16
#: a grid whose field over the world's bounds has at most this many samples gets one field for the
#: whole world (one NLP per map and shape, reused by every query); larger maps are cropped
FULL_FIELD_SAMPLES = 600_000
#: cropped fields are snapped outward to tiles of this many cells, so that nearby queries share one
CROP_TILE = 128


@dataclass(eq=False)
class _GridField:
    """A grid's smooth signed distance over a crop, as a CasADi function callable on SX.

    ``fn`` maps a world point ``(2,)`` to the interpolating bicubic spline of
    :meth:`OccupancyGrid.field` -- the spline :meth:`OccupancyGrid.smooth_distance` evaluates, so
    its error bound :data:`~hybridplan.grid.SMOOTH_CUBIC_ERROR` applies. ``lo``/``hi`` are the
    corners of the crop (world units): the NLP keeps every control point inside, hence (convex
    hull) the whole curve.
    """

    key: tuple
    fn: Any
    lo: np.ndarray
    hi: np.ndarray
    xs_range: tuple[float, float]
    ys_range: tuple[float, float]
    resolution: float
    build_time: float


_GRID_FIELDS: dict[tuple, _GridField] = {}
_GRID_LOCK = threading.Lock()


def _grid_identity(grid) -> tuple:
    return (float(grid.resolution), tuple(grid.origin), tuple(grid.shape), grid._digest)


def _grid_crop(grid, world: World, pts: np.ndarray) -> tuple[float, float, float, float]:
    """The region of ``world`` whose field the NLP of a curve near ``pts`` uses (world units).

    The world's bounds if the field over them is small (:data:`FULL_FIELD_SAMPLES`), so one NLP
    serves every query on the map; else the bounding box of the initial curve grown by a fifth of
    its size plus 5 % of the world's diagonal and 10 cells (the refined curve is shorter and stays
    near its warm start), snapped outward to tiles of :data:`CROP_TILE` cells, within the bounds.
    """
    x0, y0, x1, y1 = world.bounds
    r = grid.resolution
    if ((x1 - x0) / r + 8) * ((y1 - y0) / r + 8) <= FULL_FIELD_SAMPLES:
        return (float(x0), float(y0), float(x1), float(y1))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    grow = 0.2 * float(np.max(hi - lo)) + 0.05 * world.size + 10.0 * r
    lo, hi = lo - grow, hi + grow
    ox, oy = grid.origin
    t = CROP_TILE * r
    bx0 = ox + math.floor((lo[0] - ox) / t) * t
    by0 = oy + math.floor((lo[1] - oy) / t) * t
    bx1 = ox + math.ceil((hi[0] - ox) / t) * t
    by1 = oy + math.ceil((hi[1] - oy) / t) * t
    return (float(max(x0, bx0)), float(max(y0, by0)), float(min(x1, bx1)), float(min(y1, by1)))


def _grid_field(grid, crop: tuple[float, float, float, float]) -> tuple[_GridField, bool]:
    """The cached :class:`_GridField` of ``grid`` over ``crop`` (built on first use)."""
    key = (_grid_identity(grid), tuple(round(v, 9) for v in crop))
    with _GRID_LOCK:
        hit = _GRID_FIELDS.get(key)
        if hit is not None:
            return hit, False
    import casadi as ca
    from scipy.interpolate import RectBivariateSpline

    t0 = time.perf_counter()
    xs, ys, values = grid.field(crop)
    # CasADi's own interpolant("bspline") fits the same not-a-knot interpolating spline, but its
    # linear solve scales badly (0.5 s at 200 x 200 samples, minutes at 1000 x 1000); FITPACK's
    # tensor-product fit takes 0.1 s at 1000 x 1000, and Function.bspline takes its coefficients.
    spl = RectBivariateSpline(xs, ys, values, kx=3, ky=3, s=0)
    tx, ty = spl.get_knots()
    coeffs = np.asarray(spl.get_coeffs()).reshape(len(tx) - 4, len(ty) - 4)
    bs = ca.Function.bspline("sdf_bspline", [list(map(float, tx)), list(map(float, ty))],
                             coeffs.ravel(order="F").tolist(), [3, 3], 1)
    X = ca.MX.sym("p", 2)
    # an MX BSpline node cannot be expanded into the SX graph of the NLP; "never_inline" makes
    # it a call node there (its derivatives are B-splines too, built once per field)
    fn = ca.Function(f"sdf_{len(_GRID_FIELDS)}", [X], [bs(X)], {"never_inline": True})
    gf = _GridField(key, fn, np.array(crop[:2], dtype=float), np.array(crop[2:], dtype=float),
                    (float(xs[0]), float(xs[-1])), (float(ys[0]), float(ys[-1])), float(grid.resolution),
                    time.perf_counter() - t0)
    with _GRID_LOCK:
        gf = _GRID_FIELDS.setdefault(key, gf)
        while len(_GRID_FIELDS) > MAX_GRID_SOLVERS:
            _GRID_FIELDS.pop(next(iter(_GRID_FIELDS)))
    return gf, True


def solver_cache_info() -> dict[str, Any]:
    """The NLP cache: ``size`` (solvers held), ``builds`` (NLPs built since import or the last
    :func:`clear_solver_cache`), ``hits`` (solves served from the cache) and ``shapes``
    (the problem shape of each cached solver; one shape may appear once per IPOPT setting)."""
    with _CACHE_LOCK:
        return {"size": len(_CACHE), "builds": _STATS["builds"], "hits": _STATS["hits"],
                "shapes": [k[0] for k in _CACHE]}


def clear_solver_cache() -> None:
    """Drop every cached NLP solver and reset the counters."""
    with _CACHE_LOCK:
        _CACHE.clear()
        _STATS["builds"] = 0
        _STATS["hits"] = 0
    with _GRID_LOCK:
        _GRID_FIELDS.clear()


def _make_callback(deadline: _Deadline, n_x: int, n_g: int, n_p: int):
    import casadi as ca

    class _StopAtDeadline(ca.Callback):
        # IPOPT calls this every iteration; a non-zero return stops it ("User_Requested_Stop").
        # The deadline is mutable, so one cached solver honours every plan's time limit.
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("refine_deadline", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(n_x)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(n_g)
            if name == "lam_p":
                return ca.Sparsity.dense(n_p)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            return [1 if time.perf_counter() > deadline.at else 0]

    return _StopAtDeadline()


def _sparse_dm(a: np.ndarray):
    import casadi as ca
    from scipy.sparse import csc_matrix

    a = np.where(np.abs(a) < 1e-14, 0.0, a)
    return ca.DM(csc_matrix(a))


def _build(shape: _Shape, tol: float, max_iter: int, print_level: int, grid_fields=None) -> _Solver:
    """Build the NLP of one shape (never called for a cached shape).

    ``grid_fields`` maps each key of ``shape.grids`` to its :class:`_GridField`.
    """
    import casadi as ca

    t0 = time.perf_counter()
    n, p, m = shape.n_ctrl, shape.degree, shape.n_samples
    knots = clamped_uniform_knots(n, p)
    u = np.linspace(0.0, 1.0, m)
    B0 = basis_matrix(knots, p, u, 0)
    B1 = basis_matrix(knots, p, u, 1)
    B2 = basis_matrix(knots, p, u, 2)

    x = ca.SX.sym("x", 2 * (n - 2))               # interior control points, (x, y) interleaved
    ps, pg = ca.SX.sym("start", 2), ca.SX.sym("goal", 2)
    w_bend = ca.SX.sym("w_bend")
    params = [ps, pg, w_bend]
    C = ca.vertcat(ps.T, ca.reshape(x, 2, n - 2).T, pg.T)  # (n, 2)
    S = ca.mtimes(_sparse_dm(B0), C)                       # samples (m, 2)
    dS = S[1:, :] - S[:-1, :]
    energy = (m - 1) * ca.sumsqr(dS)
    D2 = ca.mtimes(_sparse_dm(B2), C)
    f = energy + w_bend * ca.sumsqr(D2) / m

    # speed bound: no sample segment longer than seg_max (normalised, times m - 1). The energy
    # optimum has about constant speed, so this binds only where the curve would "tunnel": leave
    # an obstacle between two far-apart samples that are both outside it.
    seg_max = ca.SX.sym("seg_max")
    params.append(seg_max)
    seg2 = (m - 1) ** 2 * (dS[:, 0] ** 2 + dS[:, 1] ** 2)
    g, lbg, ubg = [(seg_max**2 - seg2) / ca.fmax(seg_max**2, 1e-12)], [np.zeros(m - 1)], [np.full(m - 1, np.inf)]
    inner = slice(1, m - 1)  # the end samples are the fixed start and goal
    mi = m - 2
    Sx, Sy = S[inner, 0], S[inner, 1]
    if shape.k_circle:
        k = shape.k_circle
        cx, cy = ca.SX.sym("cx", mi, k), ca.SX.sym("cy", mi, k)
        rr, ww = ca.SX.sym("R", mi, k), ca.SX.sym("w", mi, k)   # R = r + clearance + margin, w = 1/(2R)
        params += [ca.vec(cx), ca.vec(cy), ca.vec(rr), ca.vec(ww)]
        X = ca.repmat(Sx, 1, k)
        Y = ca.repmat(Sy, 1, k)
        gc = ((X - cx) ** 2 + (Y - cy) ** 2 - rr**2) * ww
        g.append(ca.vec(gc))
        lbg.append(np.zeros(mi * k))
        ubg.append(np.full(mi * k, np.inf))
    if shape.k_piece:
        kp, e = shape.k_piece, shape.n_edges
        alpha, rhs = ca.SX.sym("alpha"), ca.SX.sym("rhs")   # sharpness, clearance + margin
        params += [alpha, rhs]
        rows = []
        for s in range(kp):
            nx, ny, bb = ca.SX.sym(f"nx{s}", mi, e), ca.SX.sym(f"ny{s}", mi, e), ca.SX.sym(f"b{s}", mi, e)
            params += [ca.vec(nx), ca.vec(ny), ca.vec(bb)]
            z = ca.repmat(Sx, 1, e) * nx + ca.repmat(Sy, 1, e) * ny - bb     # (mi, e)
            zmax = z[:, 0]
            for j in range(1, e):
                zmax = ca.fmax(zmax, z[:, j])
            # stable log-sum-exp: the same smooth function, without overflow
            lse = zmax + ca.log(ca.sum2(ca.exp(alpha * (z - ca.repmat(zmax, 1, e))))) / alpha
            rows.append(lse - math.log(e) / alpha - rhs)
        g.append(ca.vec(ca.horzcat(*rows)))
        lbg.append(np.zeros(mi * kp))
        ubg.append(np.full(mi * kp, np.inf))
    if shape.curvature:
        kap = ca.SX.sym("kappa")  # normalised bound, safety factor applied
        params.append(kap)
        D1 = ca.mtimes(_sparse_dm(B1), C)
        num = D1[:, 0] * D2[:, 1] - D1[:, 1] * D2[:, 0]
        sp2 = D1[:, 0] ** 2 + D1[:, 1] ** 2
        s3 = sp2 * ca.sqrt(sp2)
        g += [kap * s3 - num, kap * s3 + num]
        lbg += [np.zeros(m), np.zeros(m)]
        ubg += [np.full(m, np.inf), np.full(m, np.inf)]
    for flag, name, first in ((shape.start_heading, "hs", True), (shape.goal_heading, "hg", False)):
        if flag:
            h = ca.SX.sym(name, 2)
            params.append(h)
            d = (C[1, :] - C[0, :]).T if first else (C[n - 1, :] - C[n - 2, :]).T
            g += [d[0] * h[1] - d[1] * h[0], d[0] * h[0] + d[1] * h[1]]
            lbg += [np.zeros(1), np.full(1, 1e-6)]
            ubg += [np.zeros(1), np.full(1, np.inf)]
    if shape.grids:
        # occupancy grids: (sdf(D p + c) - rhs) / D >= 0 at the inner samples. The field is in
        # world metres, the NLP in normalised units, so the samples are mapped back to the world
        # (centre c and diagonal D are parameters: one NLP serves every world on the map) and the
        # residual is divided by D (normalised units again, like the circle rows).
        gcen, gscale = ca.SX.sym("gcentre", 2), ca.SX.sym("gscale")
        params += [gcen, gscale]
        Xw = gscale * Sx + gcen[0]
        Yw = gscale * Sy + gcen[1]
        for k, key in enumerate(shape.grids):
            gf = grid_fields[key]
            rhs_g = ca.SX.sym(f"grhs{k}")  # clearance + margin + field error, metres
            params.append(rhs_g)
            # clamped to the sampled field: the projection onto a box holding the cells is no
            # farther from them, so the clamped value is a lower bound there (and no extrapolation)
            xq = ca.fmin(ca.fmax(Xw, gf.xs_range[0]), gf.xs_range[1])
            yq = ca.fmin(ca.fmax(Yw, gf.ys_range[0]), gf.ys_range[1])
            val = gf.fn.map(mi)(ca.horzcat(xq, yq).T)
            g.append((val.T - rhs_g) / gscale)
            lbg.append(np.zeros(mi))
            ubg.append(np.full(mi, np.inf))
    gg = ca.vertcat(*g) if g else ca.SX(0, 1)
    pp = ca.vertcat(*params)
    n_g, n_p = int(gg.shape[0]), int(pp.shape[0])
    deadline = _Deadline()
    cb = _make_callback(deadline, len(x.nz), n_g, n_p)
    opts = {
        "ipopt": {
            "print_level": int(print_level),
            "sb": "yes",
            "tol": float(tol),
            "max_iter": int(max_iter),
            **_IPOPT_OPTIONS,
        },
        "print_time": False,
        "error_on_fail": False,
        "iteration_callback": cb,
    }
    solver = ca.nlpsol(f"refine_{n}_{m}", "ipopt", {"x": x, "f": f, "g": gg, "p": pp}, opts)
    lb = np.concatenate(lbg) if lbg else np.zeros(0)
    ub = np.concatenate(ubg) if ubg else np.zeros(0)
    return _Solver(shape, solver, len(x.nz), n_p, lb, ub, deadline, cb, time.perf_counter() - t0, B0)


def _get_solver(shape: _Shape, options: RefineOptions, grid_fields=None) -> tuple[_Solver, bool]:
    """The cached solver of ``shape`` (built on first use); returns ``(solver, built_now)``.

    The IPOPT settings fixed at build time (tolerance, iteration limit, verbosity) are part of the
    cache key next to the shape; the time limit is not (it is checked by the iteration callback).
    A shape with occupancy grids carries each grid's identity and crop (the field is baked into
    the NLP), so its solver is reused by every plan on the same map and crop; at most
    :data:`MAX_GRID_SOLVERS` such solvers are kept (oldest dropped first).
    """
    key = (shape, float(options.tol), int(options.max_iter), int(options.print_level))
    with _CACHE_LOCK:
        s = _CACHE.get(key)
        if s is not None:
            _STATS["hits"] += 1
            return s, False
    built = _build(shape, options.tol, options.max_iter, options.print_level, grid_fields)
    with _CACHE_LOCK:
        s = _CACHE.setdefault(key, built)
        if s is built:
            _STATS["builds"] += 1
            if shape.grids:
                gkeys = [k for k in _CACHE if k[0].grids]
                for k in gkeys[: max(0, len(gkeys) - MAX_GRID_SOLVERS)]:
                    _CACHE.pop(k)
        return s, s is built


# ---------------------------------------------------------------------------------------------
# warm start
# ---------------------------------------------------------------------------------------------


def fit_curve(
    initial: BSplineCurve | np.ndarray,
    n_ctrl: int,
    degree: int,
    start: np.ndarray,
    goal: np.ndarray,
    n_fit: int | None = None,
) -> np.ndarray:
    """Least-squares fit of a curve (or polyline) onto a clamped uniform B-spline, ends fixed.

    The target points are taken at evenly spaced *arc length* along ``initial`` and matched to
    evenly spaced parameters, so the fit is close to constant speed -- where the energy objective
    wants it -- whatever the initial parametrisation.

    Parameters
    ----------
    initial : BSplineCurve or ndarray (k, 2)
        The curve, or a polyline (e.g. a graph path).
    n_ctrl, degree : int
        The target spline.
    start, goal : ndarray (2,)
        The fixed first and last control points.
    n_fit : int, optional
        Target points (default ``max(200, 8 n_ctrl)``).

    Returns
    -------
    ndarray, shape (n_ctrl, 2)
        Control points, world units.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    if isinstance(initial, BSplineCurve):
        dense = initial.sample(max(2000, 20 * n_ctrl))
    else:
        dense = np.asarray(initial, dtype=float).reshape(-1, 2)
    dense = np.vstack([start, dense[1:-1], goal]) if len(dense) >= 2 else np.vstack([start, goal])
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n_fit = n_fit or max(200, 8 * n_ctrl)
    t = np.linspace(0.0, 1.0, n_fit)
    if s[-1] <= 0:
        pts = start + t[:, None] * (goal - start)
    else:
        target = t * s[-1]
        pts = np.stack([np.interp(target, s, dense[:, 0]), np.interp(target, s, dense[:, 1])], axis=1)
    A = basis_matrix(clamped_uniform_knots(n_ctrl, degree), degree, t, 0)
    rhs = pts - np.outer(A[:, 0], start) - np.outer(A[:, -1], goal)
    inner, *_ = np.linalg.lstsq(A[:, 1:-1], rhs, rcond=None)
    return np.vstack([start, inner, goal])


def _nearest_on_polygon(poly: Polygon, pts: np.ndarray) -> np.ndarray:
    """Nearest boundary point of ``poly`` to each of ``pts`` ``(m, 2)``."""
    a = np.asarray(poly.vertices, dtype=float)
    b = np.roll(a, -1, axis=0)
    ab = b - a
    t = np.einsum("mei,ei->me", pts[:, None, :] - a, ab) / np.einsum("ei,ei->e", ab, ab)
    q = a + np.clip(t, 0.0, 1.0)[..., None] * ab            # (m, e, 2)
    d = np.linalg.norm(pts[:, None, :] - q, axis=-1)
    return q[np.arange(len(pts)), np.argmin(d, axis=1)]


@lru_cache(maxsize=32)
def _clusters(world: World, required: float) -> np.ndarray:
    """Connected-component label of every circle, grown by ``required``, among overlapping ones."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    c = world.circles
    n = len(c)
    if n == 0:
        return np.zeros(0, dtype=int)
    R = c[:, 2] + required
    pairs = np.array(sorted(cKDTree(c[:, :2]).query_pairs(2.0 * float(R.max()))), dtype=int).reshape(-1, 2)
    if len(pairs):
        d = np.linalg.norm(c[pairs[:, 0], :2] - c[pairs[:, 1], :2], axis=1)
        pairs = pairs[d < R[pairs[:, 0]] + R[pairs[:, 1]]]
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


def _push_out_of_circles(world: World, p: np.ndarray, required: float) -> bool:
    """One repair pass over the circles (in place); returns whether any point was inside.

    Consecutive points inside one *cluster* of overlapping circles form a crossing. The whole
    crossing is shifted to one side of its chord, perpendicular to it, until every point is
    outside the cluster: pushing each point away from its own circle's centre instead would send
    the points near two overlapping circles to different sides and leave the path split across
    the cluster. The side is the one the points' offsets from their circles' centres favour.
    """
    c = world.circles
    if not len(c):
        return False
    R = c[:, 2] + 1.01 * required
    inner = p[1:-1]
    diff = inner[:, None, :] - c[None, :, :2]
    dist = np.linalg.norm(diff, axis=2)
    inside = dist < R
    hit = inside.any(axis=1)
    if not np.any(hit):
        return False
    labels = _clusters(world, float(1.01 * required))
    # the cluster of each hit point: that of its deepest circle
    depth = np.where(inside, R - dist, -np.inf)
    k = np.argmax(depth, axis=1)
    lab = np.where(hit, labels[k], -1)
    idx = np.nonzero(hit)[0]
    # runs of consecutive hit points in the same cluster
    breaks = np.nonzero((np.diff(idx) > 1) | (np.diff(lab[idx]) != 0))[0]
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(idx) - 1]])
    for s0, s1 in zip(starts, ends):
        i0, i1 = idx[s0], idx[s1]            # indices into inner; p index is +1
        a, b = p[i0], p[i1 + 2]              # the outside points around the crossing
        u = b - a
        nu = np.linalg.norm(u)
        u = u / nu if nu > 0 else np.array([1.0, 0.0])
        nrm = np.array([-u[1], u[0]])
        members = np.nonzero(labels == lab[i0])[0]
        cc, rr = c[members, :2], R[members]
        run = inner[i0 : i1 + 1]
        off = run - c[k[i0 : i1 + 1], :2]
        side = 1.0 if float(np.sum(off @ nrm)) >= 0 else -1.0
        v = side * nrm
        for j in range(len(run)):
            q = run[j].copy()
            for _ in range(len(members) + 1):
                d = q - cc
                t_in = np.einsum("ij,ij->i", d, d) < rr**2
                if not np.any(t_in):
                    break
                # exit distance along v from every containing circle: the farthest one
                dv = d[t_in] @ v
                disc = rr[t_in] ** 2 - (np.einsum("ij,ij->i", d[t_in], d[t_in]) - dv**2)
                q = q + v * float(np.max(-dv + np.sqrt(np.maximum(disc, 0.0)))) * 1.0000001
            run[j] = q
        inner[i0 : i1 + 1] = run
    p[1:-1] = inner
    return True


def repair_polyline(world: World, pts: np.ndarray, required: float, n_iter: int = 6) -> np.ndarray:
    """Push the points of a polyline out of the obstacles they are in (or within ``required`` of).

    A local optimiser started from a path that crosses an obstacle tends to split it: samples on
    either side of the centre leave on either side, and the path is left stuck across. Here each
    crossing of a cluster of overlapping circles is shifted as a whole to one side (see
    :func:`_push_out_of_circles`), and points in a polygon move to its nearest boundary point, so
    the path keeps a consistent homotopy class. Passes repeat (``n_iter``) since a shift can land
    in another obstacle.

    Parameters
    ----------
    world : World
    pts : ndarray (m, 2)
        The polyline, start and goal first and last (they are never moved).
    required : float
        Distance to keep from the obstacles' surfaces, metres.

    Returns
    -------
    ndarray (m, 2)
    """
    p = np.array(pts, dtype=float)
    if not world.obstacles or len(p) < 3:
        return p
    for _ in range(n_iter):
        moved = _push_out_of_circles(world, p, required)
        for poly in world.polygons:
            q = p[1:-1]
            sd = poly.signed_distance(q)
            sel = sd < required
            if not np.any(sel):
                continue
            moved = True
            pp = q[sel]
            near = _nearest_on_polygon(poly, pp)
            inside = poly.contains(pp)
            d = np.where(inside[:, None], near - pp, pp - near)
            dirn = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
            q[sel] = near + dirn * (1.01 * required)
            p[1:-1] = q
        if not moved:
            break
    return p


def auto_n_ctrl(scenario: Scenario, initial_points: np.ndarray, degree: int = 3) -> int:
    """The control-point count of the refined spline, from the obstacles near the initial curve.

    The shortest path is made of straight pieces and arcs around the obstacles it touches; a uniform
    spline needs a few control points per arc to follow it closely. The rule counts the obstacles
    ``n_near`` whose surface lies within ``0.02 D`` (``D`` the world's diagonal) of the initial
    curve's samples, and takes ``24 + 2 n_near`` control points, rounded up to the next of
    :data:`N_CTRL_BUCKETS` (so that NLP shapes, hence cached solvers, recur), at most 128.

    Parameters
    ----------
    scenario : Scenario
    initial_points : ndarray (k, 2)
        Samples of the initial curve.
    degree : int
    """
    world = scenario.world
    pts = np.asarray(initial_points, dtype=float)
    n_near = 0
    if world.obstacles:
        d = world.signed_distances(pts)  # (k, n_obs)
        n_near = int(np.count_nonzero(d.min(axis=0) <= 0.02 * world.size))
    want = max(24 + 2 * n_near, degree + 1)
    for b in N_CTRL_BUCKETS:
        if want <= b:
            return b
    return N_CTRL_BUCKETS[-1]


# ---------------------------------------------------------------------------------------------
# active sets and parameters
# ---------------------------------------------------------------------------------------------


_FAR = 10.0  # dummy circles sit 10 world diagonals away (normalised units)


def _circle_sets(geo: _Geometry, pts: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest circles (by surface distance) of each point.

    Returns
    -------
    sets : ndarray (m, k) of int
        Circle indices, ``-1`` padding.
    beyond : ndarray (m,)
        Surface distance of the nearest circle *not* in the set (``inf`` if none): a sample that
        moves less than ``beyond - R_extra`` cannot violate an obstacle outside its set.
    """
    nc = len(geo.circles)
    m = len(pts)
    out = np.full((m, k), -1, dtype=int)
    if nc == 0:
        return out, np.full(m, np.inf)
    # nearest by centre is not nearest by surface when radii differ: ask for extra candidates
    q = min(nc, 3 * k + 2)
    _, idx = geo.tree.query(pts, k=q)
    idx = np.asarray(idx).reshape(m, q)
    c = geo.circles[idx]
    sd = np.hypot(pts[:, None, 0] - c[..., 0], pts[:, None, 1] - c[..., 1]) - c[..., 2]
    order = np.argsort(sd, axis=1)
    kk = min(k, q)
    out[:, :kk] = np.take_along_axis(idx, order[:, :kk], axis=1)
    if q > kk:
        beyond = np.take_along_axis(sd, order[:, kk : kk + 1], axis=1)[:, 0]
        if q < nc:
            # circles not among the candidates are at least as far by centre as the farthest
            # candidate centre: their surface is at least that distance minus the largest radius
            dc = np.hypot(pts[:, None, 0] - c[..., 0], pts[:, None, 1] - c[..., 1]).max(axis=1)
            beyond = np.minimum(beyond, dc - geo.r_max)
    else:
        beyond = np.full(m, np.inf)
    return out, beyond


def _piece_sets(geo: _Geometry, pts: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest convex polygon pieces of each point (by the half-plane bound, the
    quantity constrained), and the bound of the nearest piece outside the set (see
    :func:`_circle_sets`; the half-plane bound never exceeds the distance, so this is safe)."""
    npc = len(geo.pieces)
    out = np.full((len(pts), k), -1, dtype=int)
    if npc == 0:
        return out, np.full(len(pts), np.inf)
    val = _piece_values(geo, pts)
    kk = min(k, npc)
    order = np.argsort(val, axis=1)
    out[:, :kk] = order[:, :kk]
    if npc > kk:
        beyond = np.take_along_axis(val, order[:, kk : kk + 1], axis=1)[:, 0]
    else:
        beyond = np.full(len(pts), np.inf)
    return out, beyond


def _trust_boxes(B0: np.ndarray, slack: np.ndarray) -> np.ndarray:
    """Per control point, the half-width ``Delta_j`` of an axis box that keeps every sample within
    ``slack_i`` of where it is.

    A sample is a convex combination of the control points of its span, so if every control point
    moves at most ``Delta`` per axis the sample moves at most ``sqrt(2) Delta``; ``Delta_j`` is the
    smallest ``slack_i / sqrt(2)`` over the samples that control point ``j`` acts on.
    """
    s = np.where(B0 > 1e-12, (np.maximum(slack, 0.0) / math.sqrt(2.0))[:, None], np.inf)
    return s.min(axis=0)


def _param_vector(geo: _Geometry, shape: _Shape, start_n, goal_n, seg_max: float, csets, psets,
                  r_extra: float, rhs: float, alpha: float, w_bend: float, kappa_n: float | None,
                  hs: np.ndarray | None, hg: np.ndarray | None, radii: np.ndarray | None = None,
                  grid_rhs: Any = ()) -> np.ndarray:
    parts = [start_n, goal_n, [w_bend], [seg_max]]
    if shape.k_circle:
        cs = csets[1:-1]
        valid = cs >= 0
        c = geo.circles[np.where(valid, cs, 0)]
        cx = np.where(valid, c[..., 0], _FAR)
        cy = np.where(valid, c[..., 1], _FAR)
        full = c[..., 2] + r_extra if radii is None else radii[np.where(valid, cs, 0)]
        R = np.where(valid, full, 0.0)
        w = np.where(valid, 0.5 / np.maximum(R, 1e-9), 1.0)
        # casadi's vec() stacks columns (Fortran order)
        parts += [cx.ravel(order="F"), cy.ravel(order="F"), R.ravel(order="F"), w.ravel(order="F")]
    if shape.k_piece:
        parts += [[alpha], [rhs]]
        ps = psets[1:-1]
        for s in range(shape.k_piece):
            col = ps[:, s]
            valid = col >= 0
            hp = geo.pieces[np.where(valid, col, 0)]  # (mi, e, 3)
            # dummy piece: zero normals, b = -1 -> z = 1 for every edge: always satisfied
            nx = np.where(valid[:, None], hp[..., 0], 0.0)
            ny = np.where(valid[:, None], hp[..., 1], 0.0)
            bb = np.where(valid[:, None], hp[..., 2], -1.0)
            parts += [nx.ravel(order="F"), ny.ravel(order="F"), bb.ravel(order="F")]
    if shape.curvature:
        parts.append([kappa_n])
    if shape.start_heading:
        parts.append(hs)
    if shape.goal_heading:
        parts.append(hg)
    if shape.grids:
        parts += [geo.centre, [geo.scale], np.asarray(grid_rhs, dtype=float)]
    return np.concatenate([np.asarray(v, dtype=float).ravel() for v in parts])


def _sample_violation(world: World, pts: np.ndarray, required: float) -> np.ndarray:
    """How far each inner sample ``pts`` ``(m, 2)`` (world units) falls short of ``required``
    distance from every obstacle (exact signed distances), shape ``(m,)``; ends count 0."""
    if not world.obstacles:
        return np.zeros(len(pts))
    v = np.maximum(required - world.clearance(pts), 0.0)
    v[0] = v[-1] = 0.0
    return v


# ---------------------------------------------------------------------------------------------
# refine
# ---------------------------------------------------------------------------------------------


def _auto_margin(scenario: Scenario, length: float, n_samples: int) -> float:
    h = length / max(n_samples - 1, 1)
    world = scenario.world
    radii = list(world.circles[:, 2] + scenario.clearance) if len(world.circles) else []
    if world.polygons or world.grids:
        # a polygon's (mitred) offset and a grid's squares have corners; use a radius of the
        # sample spacing there
        radii.append(max(scenario.clearance, h))
    r_min = min(radii) if radii else math.inf
    sag = h * h / (8.0 * r_min) if math.isfinite(r_min) else 0.0
    return 1.5 * sag + 1e-5 * world.size


def _heading(angle: float | None) -> np.ndarray | None:
    return None if angle is None else np.array([math.cos(angle), math.sin(angle)])


def refine(
    scenario: Scenario,
    initial: BSplineCurve | np.ndarray,
    options: RefineOptions = RefineOptions(),
    *,
    deadline: float | None = None,
) -> RefineOutcome:
    """Refine an initial curve into a short, smooth, certified B-spline (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
    initial : BSplineCurve or ndarray (k, 2)
        The initial curve (e.g. the PSO result) or a polyline from start to goal.
    options : RefineOptions
    deadline : float, optional
        ``time.perf_counter()`` value by which to stop: passed to IPOPT (it stops at the next
        iteration) and checked between rounds.

    Returns
    -------
    RefineOutcome
        Plain data; the curve is certified only if ``certified`` is true.
    """
    if not isinstance(options, RefineOptions):
        raise OptionsError("refine", "a RefineOptions", options)
    t_setup = time.perf_counter()
    timings = {"setup": 0.0, "nlp_build": 0.0, "solve": 0.0, "certify": 0.0}
    world = scenario.world
    geo = _geometry(world)
    start = np.asarray(scenario.start, dtype=float)
    goal = np.asarray(scenario.goal, dtype=float)
    deg = options.degree
    if isinstance(initial, BSplineCurve):
        init_pts = initial.sample(400)
    else:
        # a polyline (e.g. just start and goal): resample it evenly by arc length
        poly = np.asarray(initial, dtype=float).reshape(-1, 2)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
        t = np.linspace(0.0, s[-1], 400)
        init_pts = np.stack([np.interp(t, s, poly[:, 0]), np.interp(t, s, poly[:, 1])], axis=1) if s[-1] > 0 else poly
    n_ctrl = options.n_ctrl if options.n_ctrl is not None else auto_n_ctrl(scenario, init_pts, deg)
    n_s = options.n_samples if options.n_samples is not None else options.samples_per_ctrl * n_ctrl
    n_s = max(n_s, n_ctrl + 2)
    dense = initial.sample(max(400, 2 * n_s)) if isinstance(initial, BSplineCurve) else init_pts
    dense = np.vstack([start, dense[1:-1], goal])
    required = scenario.clearance + 1e-3 * world.size
    repaired = repair_polyline(world, dense, required)
    cp = fit_curve(repaired, n_ctrl, deg, start, goal)
    # the least-squares fit smooths the repaired corners back into the obstacles a little:
    # alternate repair and fit a few times (cheap, numpy only)
    for _ in range(options.repair_passes):
        pts = BSplineCurve.clamped(cp, deg).sample(len(dense))
        if not np.any(_sample_violation(world, pts, scenario.clearance) > 0):
            break
        cp = fit_curve(repair_polyline(world, pts, required), n_ctrl, deg, start, goal)
    x0, y0, x1, y1 = world.bounds
    eps = 1e-9 * world.size
    cp[1:-1, 0] = np.clip(cp[1:-1, 0], x0 + eps, x1 - eps)
    cp[1:-1, 1] = np.clip(cp[1:-1, 1], y0 + eps, y1 - eps)
    warm = BSplineCurve.clamped(cp, deg)
    margin = options.margin if options.margin is not None else _auto_margin(scenario, max(warm.length, float(np.linalg.norm(goal - start))), n_s)
    kmax = scenario.max_curvature
    hs, hg = _heading(options.start_heading), _heading(options.goal_heading)
    # the speed bound: gamma times the longer of the warm start and 1.5 x the straight line
    seg_max_n = options.max_speed_ratio * max(warm.length, 1.5 * float(np.linalg.norm(goal - start))) / geo.scale
    box_lo, box_hi = geo.bounds[:2].copy(), geo.bounds[2:].copy()
    timings["setup"] += time.perf_counter() - t_setup
    # occupancy grids: each one's smooth field over a crop around the warm start (cached per map
    # and crop), and the box of the crops for the control points
    gfields: dict[tuple, _GridField] = {}
    gkeys: list[tuple] = []
    g_err: list[float] = []
    n_field_builds = 0
    if world.grids:
        tb = time.perf_counter()
        reach = np.vstack([init_pts, warm.sample(400), cp])
        for grid in world.grids:
            gf, built_f = _grid_field(grid, _grid_crop(grid, world, reach))
            n_field_builds += int(built_f)
            gfields[gf.key] = gf
            gkeys.append(gf.key)
            g_err.append(SMOOTH_CUBIC_ERROR * gf.resolution)
            box_lo = np.maximum(box_lo, geo.to_norm(gf.lo))
            box_hi = np.minimum(box_hi, geo.to_norm(gf.hi))
        timings["nlp_build"] += time.perf_counter() - tb
        cp[1:-1] = geo.to_world(np.clip(geo.to_norm(cp[1:-1]), box_lo + 1e-9, box_hi - 1e-9))
        warm = BSplineCurve.clamped(cp, deg)
    lbx = np.tile(box_lo + 1e-9, n_ctrl - 2)
    ubx = np.tile(box_hi - 1e-9, n_ctrl - 2)

    best: tuple[float, BSplineCurve, Certificate, str, int, int, float] | None = None
    last: tuple[BSplineCurve, Certificate | None, str, int, float] | None = None
    total_iter = 0
    rounds = 0
    n_builds = n_field_builds
    history: list[dict] = []
    message = ""
    max_samples = 4 * n_s
    trust = False  # trust-region rounds: see below
    k_cur = options.k_nearest
    stuck = 0
    clear_n = scenario.clearance / geo.scale
    # Continuation for an infeasible warm start: circles the warm start enters start shrunk to
    # where it passes and grow back to full size over `n_grow` solves, so the path is pushed out
    # gradually, the whole crossing to one side, instead of being split across the obstacle.
    r_full = geo.circles[:, 2] + clear_n + margin / geo.scale if len(geo.circles) else np.zeros(0)
    r_start = r_full.copy()
    n_grow = 0
    if len(geo.circles):
        dense_n = geo.to_norm(warm.sample(max(400, 2 * n_s)))[1:-1]
        dist = np.full(len(geo.circles), np.inf)
        _, idx = geo.tree.query(dense_n, k=min(len(geo.circles), 8))
        idx = np.asarray(idx).reshape(len(dense_n), -1)
        dc = np.hypot(dense_n[:, None, 0] - geo.circles[idx, 0], dense_n[:, None, 1] - geo.circles[idx, 1])
        np.minimum.at(dist, idx.ravel(), dc.ravel())
        inside = dist < r_full
        if np.any(inside):
            r_start[inside] = 0.9 * dist[inside]
            n_grow = 3
    grow_step = 0
    while rounds < options.max_rounds + n_grow:
        if deadline is not None and time.perf_counter() >= deadline:
            message = "time limit reached"
            break
        t1 = time.perf_counter()
        shape = _Shape(
            n_ctrl, deg, n_s,
            k_cur if len(geo.circles) else 0,
            options.k_polygon if len(geo.pieces) else 0,
            geo.n_edges if len(geo.pieces) else 0,
            kmax is not None, hs is not None, hg is not None, tuple(gkeys),
        )
        timings["setup"] += time.perf_counter() - t1
        tb = time.perf_counter()
        solver, built = _get_solver(shape, options, gfields)
        if built:
            n_builds += 1
            timings["nlp_build"] += time.perf_counter() - tb
        t1 = time.perf_counter()
        cpn = geo.to_norm(cp)
        pts_n = solver.B0 @ cpn
        csets, cbeyond = _circle_sets(geo, pts_n, shape.k_circle) if shape.k_circle else (None, np.full(n_s, np.inf))
        psets, pbeyond = _piece_sets(geo, pts_n, shape.k_piece) if shape.k_piece else (None, np.full(n_s, np.inf))
        margin_n = margin / geo.scale
        r_extra = clear_n + margin_n
        pvec = _param_vector(
            geo, shape, cpn[0], cpn[-1], seg_max_n, csets, psets, r_extra, r_extra,
            options.polygon_sharpness, options.bending_weight,
            None if kmax is None else options.curvature_safety * kmax * geo.scale, hs, hg,
            radii=None if grow_step >= n_grow else r_start + (r_full - r_start) * (grow_step + 1) / (n_grow + 1),
            # the certificate uses the exact distance: the field's error is added to the margin
            grid_rhs=[scenario.clearance + margin + e for e in g_err],
        )
        lb, ub = lbx, ubx
        if trust:
            # Trust region: each control point may move only so far that no sample can reach an
            # obstacle outside its active set, so the solution is feasible at every sample for
            # every obstacle (when the start is). A floor of a quarter sample spacing keeps the
            # rounds moving where the start itself is too close.
            h_n = max(warm.length, 1e-12) / geo.scale / (n_s - 1)
            slack = np.maximum(np.minimum(cbeyond, pbeyond) - r_extra, options.trust_floor * h_n)
            delta = np.repeat(_trust_boxes(solver.B0, slack)[1:-1], 2)
            lb = np.maximum(lbx, cpn[1:-1].ravel() - delta)
            ub = np.minimum(ubx, cpn[1:-1].ravel() + delta)
        timings["setup"] += time.perf_counter() - t1
        t1 = time.perf_counter()
        with solver.lock:
            solver.deadline.at = deadline if deadline is not None else math.inf
            sol = solver.solver(x0=np.clip(cpn[1:-1].ravel(), lb, ub), p=pvec, lbx=lb, ubx=ub,
                                lbg=solver.lbg, ubg=solver.ubg)
            stats = solver.solver.stats()
            solver.deadline.at = math.inf
        timings["solve"] += time.perf_counter() - t1
        rounds += 1
        status = str(stats.get("return_status", "unknown"))
        iters = int(stats.get("iter_count", 0))
        total_iter += iters
        xs = np.asarray(sol["x"]).ravel()
        if not np.all(np.isfinite(xs)):
            history.append({"status": status, "iterations": iters, "length": math.inf, "certified": False,
                            "n_samples": n_s, "margin": margin, "trust": trust})
            message = f"IPOPT returned a non-finite point ({status})"
            break
        box_active = bool(trust and np.any(((xs - lb < 1e-7) & (lb > lbx)) | ((ub - xs < 1e-7) & (ub < ubx))))
        new_cp = geo.to_world(np.vstack([cpn[0], xs.reshape(-1, 2), cpn[-1]]))
        new_cp[0], new_cp[-1] = start, goal
        curve = BSplineCurve.clamped(new_cp, deg)
        t1 = time.perf_counter()
        cert = certify_curve(curve, world, scenario.clearance, kmax)
        timings["certify"] += time.perf_counter() - t1
        length = curve.length
        history.append({"status": status, "iterations": iters, "length": length, "certified": cert.feasible,
                        "n_samples": n_s, "margin": margin, "trust": trust})
        last = (curve, cert, status, n_s, margin)
        if grow_step < n_grow and cert.feasible:
            # certified against the real obstacles already: a feasible warm start for the rest
            best = (length, curve, cert, status, n_ctrl, n_s, margin)
            grow_step = n_grow
            cp = new_cp
            message = "certified during continuation"
            continue
        if grow_step < n_grow:
            # a continuation step: move on with the grown obstacles whatever the outcome
            grow_step += 1
            cp = new_cp
            message = "continuation"
            if grow_step == n_grow:
                # full size next: from a start that still violates a little, a free solve can
                # wander off (IPOPT's restoration phase); trust-region rounds cannot
                v_now = _sample_violation(world, solver.B0 @ cp, scenario.clearance + 0.5 * margin)
                trust = bool(np.any(v_now > 0))
            continue
        if cert.feasible and (best is None or length < best[0]):
            best = (length, curve, cert, status, n_ctrl, n_s, margin)
        if status == "User_Requested_Stop":
            message = "time limit reached during the IPOPT solve"
            break
        if cert.feasible and not box_active:
            # every sample keeps every obstacle (the curve is certified) and no trust box binds,
            # so the solution of the reduced NLP is a solution of the full one
            message = f"certified after {rounds} round(s)"
            break
        if cert.feasible:
            cp = new_cp  # certified but held back by a trust box: move on from here
            message = "certified; trust region binding"
            continue
        required = scenario.clearance + 0.5 * margin
        v_new = float(_sample_violation(world, solver.B0 @ new_cp, required).sum())
        missed = v_new > 0
        failed = status not in _SUCCESS
        if missed or failed:
            # A sample crossed an obstacle outside its active set (or IPOPT failed).
            v_old = float(_sample_violation(world, solver.B0 @ cp, required).sum())
            message = "active sets changed" if missed else f"IPOPT: {status}"
            if trust:
                if v_new < v_old or (not missed and v_old > 0):
                    cp = new_cp
                else:
                    message += "; no progress in the trust region"
                    break
            elif v_old == 0:
                # the warm start is feasible at every sample: go back to it and continue with
                # trust-region rounds, which keep every sample feasible
                trust = True
            else:
                # an infeasible warm start: continue from the better point with twice the
                # obstacles per sample, so the constraints that held the last solution stay
                if v_new < v_old:
                    cp = new_cp
                else:
                    stuck += 1
                    if stuck >= 1:
                        # the warm start's homotopy class is blocked (e.g. it threads between
                        # overlapping obstacles): a local method cannot leave it
                        message += "; no progress from an infeasible warm start"
                        break
                k_cur = min(2 * k_cur, 2 * options.k_nearest)
        elif box_active:
            cp = new_cp
            message = "trust region binding"
        else:
            # the samples are feasible and the point is a local solution, so the violation lies
            # between samples: denser samples and a larger margin
            cp = new_cp
            message = f"not certified: {cert.message}"
            if 2 * n_s - 1 <= max_samples:
                n_s = 2 * n_s - 1
            margin *= 2.0

    if best is not None:
        _, curve, cert, status, nc, ns, mg = best
        return RefineOutcome(curve, True, cert, status, total_iter, rounds, nc, ns, mg, warm, timings,
                             n_builds, message or "certified", history)
    if last is not None:
        curve, cert, status, ns, mg = last
        why = cert.message if cert is not None else ""
        return RefineOutcome(curve, False, cert, status, total_iter, rounds, n_ctrl, ns, mg, warm, timings,
                             n_builds, f"{message}; not certified: {why}" if message else f"not certified: {why}",
                             history)
    return RefineOutcome(None, False, None, "not_run", 0, 0, n_ctrl, n_s, margin, warm, timings, n_builds,
                         message or "no solve ran", history)
