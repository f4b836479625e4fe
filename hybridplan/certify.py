"""Certificates that a path is feasible as a continuous curve, not just at samples.

Clearance, first proof: convex hulls (:mod:`hybridplan.certify_hull`)
    Each span lies in the convex hull of its Bezier points; exact hull-to-obstacle distances, with
    de Casteljau splits where needed, prove the clearance and the bounds with contact allowed.
    Curves the corridor refinement builds are proved at once. Curves it cannot prove go to the
    second, independent proof.

Clearance, second proof: a Lipschitz bound (`certify_curve`)
    ``g(p) = min(signed_distance(p) - clearance, bounds_margin(p))`` is 1-Lipschitz in ``p``. On a
    parameter interval ``[a, b]`` inside which the curve's speed is at most ``V``, the curve point
    ``C(u)`` is within ``V (u - a)`` of ``C(a)`` and within ``V (b - u)`` of ``C(b)``, so

        g(C(u)) >= max(g_a - V (u - a), g_b - V (b - u)) >= (g_a + g_b - V (b - a)) / 2.

    ``V`` is the largest norm of the hodograph's control points that act on ``[a, b]`` (a B-spline
    lies in the convex hull of its local control points). Intervals whose bound is negative are
    bisected until the bound proves the gap, a sample proves a violation, or the depth limit is hit
    (then the curve is *not* certified: unknown is never reported as feasible).

Curvature
    With ``N = x'y'' - y'x''`` and ``s = |C'|``: ``|N'| = |C' x C'''| <= S1 S3`` and ``s`` is
    ``S2``-Lipschitz (``Sk`` the local bound of the k-th hodograph), so on ``[a, b]`` with midpoint
    ``m`` and half-width ``h``: ``|kappa| <= (|N(m)| + S1 S3 h) / (s(m) - S2 h)^3``. Intervals never
    straddle a knot, so the bounds hold where ``C''`` jumps at knots.

Polylines (`certify_polyline`)
    Exact segment-to-obstacle distances and vertices inside the bounds. A polyline turns
    abruptly at every vertex where it is not straight, so it meets a curvature bound only when
    every vertex has an exact turn of zero; the dense sample of a certified curve is judged by the
    curve's curvature certificate instead (``max_curvature=None`` here).

Every distance comparison has the rounding slack :func:`~hybridplan.certify_hull.contact_tolerance`
(``1e-12`` of the world's scale): contact is legal, so a point exactly on the clearance boundary or
on the bounds must not fail by a rounding error.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .certify_hull import contact_tolerance, prove_hull
from .curves import BSplineCurve
from .world import World

__all__ = ["Certificate", "certify_curve", "certify_polyline", "menger_curvature", "end_directions", "heading_errors",
           "HEADING_TOLERANCE"]

#: largest angle (radians) between a path's end tangent and the required heading: rounding only
HEADING_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Certificate:
    """Outcome of a feasibility check.

    Attributes
    ----------
    feasible : bool
        Every checked property is *proved*.
    clearance_ok, bounds_ok : bool
        Clearance from obstacles and containment in the bounds proved.
    curvature_ok : bool or None
        Curvature bound proved (``None`` when the scenario sets none).
    min_clearance : float
        Certified lower bound on the distance to the nearest obstacle surface (exact for polylines).
    max_curvature : float or None
        Certified upper bound on ``|kappa|`` (``None`` when not checked).
    n_intervals : int
        Intervals, hulls (or segments) the proof used.
    message : str
        What failed, or ``"certified"``.
    proof : str
        Which proof settled the clearance: ``"convex hull"``, ``"lipschitz"``, ``"exact"``
        (polylines), or ``""`` when none did.
    heading_ok : bool or None
        The path leaves the start and reaches the goal along the scenario's headings (``None``
        when it sets none).
    """

    feasible: bool
    clearance_ok: bool
    bounds_ok: bool
    curvature_ok: bool | None
    min_clearance: float
    max_curvature: float | None
    n_intervals: int
    message: str
    proof: str = ""
    heading_ok: bool | None = None


def _local_bounds(curve: BSplineCurve, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Per knot span, the largest norm of the ``order``-th hodograph's control points acting there.

    Returns the span start knots and the bounds, shape ``(n_spans,)`` each.
    """
    p = curve.degree
    t = curve.knots
    n = len(curve.control_points)
    spans = np.arange(p, n)  # span k is [t_k, t_{k+1})
    if order > p:
        return t[spans], np.zeros(len(spans))
    d = curve
    for _ in range(order):
        d = d.derivative()
    norms = np.linalg.norm(d.control_points, axis=1)
    q = p - order
    # span k of the original has the hodograph's control points k-p .. k-p+q (indices shift by `order`)
    bound = np.array([norms[k - p : k - p + q + 1].max() if q >= 0 else 0.0 for k in spans])
    return t[spans], bound


def _interval_bound(starts: np.ndarray, bounds: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Max of the per-span bounds over the spans that ``[a, b]`` touches."""
    ka = np.clip(np.searchsorted(starts, a, side="right") - 1, 0, len(starts) - 1)
    kb = np.clip(np.searchsorted(starts, b, side="left") - 1, 0, len(starts) - 1)
    kb = np.maximum(kb, ka)
    out = bounds[ka].copy()
    for off in range(1, int(np.max(kb - ka, initial=0)) + 1):
        k = np.minimum(ka + off, kb)
        out = np.maximum(out, bounds[k])
    return out


def _initial_grid(curve: BSplineCurve, n: int) -> np.ndarray:
    lo, hi = curve.domain
    knots = curve.knots[(curve.knots > lo) & (curve.knots < hi)]
    return np.unique(np.concatenate([np.linspace(lo, hi, n + 1), knots]))


def _margin(world: World, points: np.ndarray, clearance: float) -> tuple[np.ndarray, np.ndarray]:
    obst = world.clearance(points)
    return obst, np.minimum(obst - clearance, world.bounds_margin(points))


def certify_curve(
    curve: BSplineCurve,
    world: World,
    clearance: float = 0.0,
    max_curvature: float | None = None,
    *,
    n_initial: int = 512,
    max_depth: int = 14,
) -> Certificate:
    """Prove (or refute) that a B-spline keeps ``clearance``, stays in bounds and respects ``max_curvature``.

    Parameters
    ----------
    curve : BSplineCurve
    world : World
    clearance : float
        Required distance from every obstacle surface, metres.
    max_curvature : float or None
        Bound on ``|kappa|``, 1/m.
    n_initial : int
        Initial number of parameter intervals (knots are added so no interval straddles one).
    max_depth : int
        Bisection depth limit per interval.
    """
    first = _FirstSamples(curve, world, n_initial)
    hull = prove_hull(curve.bezier_points(), world, clearance, samples=first) if curve.degree >= 1 else None
    if hull is not None and hull.proved:
        clear_ok = bounds_ok = True
        min_clear, message, n_intervals, proof = hull.min_clearance, "certified", hull.n_hulls, "convex hull"
    else:
        clear_ok, bounds_ok, min_clear, message, n_intervals = _lipschitz_clearance(
            curve, world, clearance, first.grid, max_depth, first=first.values)
        proof = "lipschitz" if clear_ok and bounds_ok else ""

    # -- curvature -----------------------------------------------------------------------------
    curv_ok: bool | None = None
    kappa_bound: float | None = None
    if max_curvature is not None:
        curv_ok, kappa_bound, n_curv, why = _certify_curvature(curve, max_curvature, first.grid, max_depth)
        n_intervals += n_curv
        if not curv_ok and message == "certified":
            message = why
    feasible = clear_ok and bounds_ok and (curv_ok is None or curv_ok)
    return Certificate(feasible, clear_ok, bounds_ok, curv_ok, min_clear, kappa_bound, n_intervals, message, proof)


class _FirstSamples:
    """The Lipschitz proof's parameter grid and the curve's clearance and bounds margin on it, each
    computed on first use and once: the hull proof tries the samples before splitting a hull (a
    curve they refute is never proved by hulls, and the splits cost more), the Lipschitz proof
    starts from them, and the curvature proof uses the grid. Called, ``(clearance, margin)``."""

    def __init__(self, curve: BSplineCurve, world: World, n_initial: int):
        self._curve, self._world, self._n_initial = curve, world, n_initial

    @cached_property
    def grid(self) -> np.ndarray:
        return _initial_grid(self._curve, self._n_initial)

    @cached_property
    def values(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(points, clearance, bounds margin)`` of the curve at :attr:`grid`."""
        pts = self._curve(self.grid)
        return pts, self._world.clearance(pts), self._world.bounds_margin(pts)

    def __call__(self) -> tuple[np.ndarray, np.ndarray]:
        return self.values[1], self.values[2]


def _lipschitz_clearance(curve: BSplineCurve, world: World, clearance: float, grid: np.ndarray, max_depth: int,
                         first: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
    """The Lipschitz proof: ``(clear_ok, bounds_ok, min_clearance, message, n_intervals)``.

    ``first``, when given, is ``(points, clearance, bounds margin)`` of the curve at ``grid``,
    measured already."""
    starts1, v1 = _local_bounds(curve, 1)

    # -- clearance and bounds ------------------------------------------------------------------
    a, b = grid[:-1], grid[1:]
    if first is None:
        pts = curve(grid)
        first = (pts, world.clearance(pts), world.bounds_margin(pts))
    _, obst_g, margin_g = first
    seen_obst = float(obst_g.min())
    seen_bounds = float(margin_g.min())
    g = np.minimum(obst_g - clearance, margin_g)
    ga, gb, obst_a, obst_b = g[:-1], g[1:], obst_g[:-1], obst_g[1:]
    lower_obst = np.inf
    undecided = False
    n_intervals = 0
    depth = 0
    while len(a) and seen_obst >= clearance and seen_bounds >= 0:
        v = _interval_bound(starts1, v1, a, b)
        proved = 0.5 * (ga + gb - v * (b - a)) >= 0
        n_intervals += int(np.count_nonzero(proved))
        ob = 0.5 * (obst_a + obst_b - v * (b - a))
        lower_obst = min(lower_obst, float(ob[proved].min(initial=np.inf)))
        a, b, ga, gb, obst_a, obst_b = (x[~proved] for x in (a, b, ga, gb, obst_a, obst_b))
        if not len(a):
            break
        depth += 1
        if depth > max_depth:
            undecided = True
            break
        m = 0.5 * (a + b)
        pm = curve(m)
        obst_m = world.clearance(pm)
        bound_m = world.bounds_margin(pm)
        seen_obst = min(seen_obst, float(obst_m.min()))
        seen_bounds = min(seen_bounds, float(bound_m.min()))
        gm = np.minimum(obst_m - clearance, bound_m)
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
        ga, gb = np.concatenate([ga, gm]), np.concatenate([gm, gb])
        obst_a, obst_b = np.concatenate([obst_a, obst_m]), np.concatenate([obst_m, obst_b])

    clear_ok = seen_obst >= clearance and not undecided
    bounds_ok = seen_bounds >= 0 and not undecided
    if seen_obst < clearance:
        min_clear = seen_obst
        message = f"the curve comes within {seen_obst:.6g} of an obstacle (clearance {clearance:g})"
    elif seen_bounds < 0:
        min_clear = min(lower_obst, seen_obst)
        message = "the curve leaves the bounds"
    elif undecided:
        min_clear = min(lower_obst, seen_obst)
        message = f"clearance could not be proved within {max_depth} bisections (the curve grazes the clearance)"
    else:
        min_clear = lower_obst
        message = "certified"
    return clear_ok, bounds_ok, min_clear, message, n_intervals


def _certify_curvature(curve: BSplineCurve, kmax: float, grid: np.ndarray, max_depth: int):
    if curve.degree < 2:
        # degree-1 curves have curvature impulses at every corner of the control polygon
        d = np.diff(curve.control_points, axis=0)
        cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
        turn = np.abs(cross) > 1e-12 * np.linalg.norm(d[:-1], axis=1) * np.linalg.norm(d[1:], axis=1)
        return (not np.any(turn)), (0.0 if not np.any(turn) else np.inf), 0, "a degree-1 curve has corners"
    s1 = _local_bounds(curve, 1)
    s2 = _local_bounds(curve, 2)
    s3 = _local_bounds(curve, 3)
    a, b = grid[:-1], grid[1:]
    worst = 0.0
    n_proved = 0
    for _ in range(max_depth + 1):
        m = 0.5 * (a + b)
        h = 0.5 * (b - a)
        d1, d2 = curve(m, 1), curve(m, 2)
        num = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
        speed = np.linalg.norm(d1, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa_mid = np.where(speed > 0, num / speed**3, np.inf)
        if np.any(kappa_mid > kmax):
            return False, float(kappa_mid.max()), n_proved, f"the curvature reaches {kappa_mid.max():.6g} > {kmax:g}"
        S1 = _interval_bound(*s1, a, b)
        S2 = _interval_bound(*s2, a, b)
        S3 = _interval_bound(*s3, a, b)
        s_low = speed - S2 * h
        with np.errstate(divide="ignore", invalid="ignore"):
            k_up = np.where(s_low > 0, (num + S1 * S3 * h) / np.maximum(s_low, 1e-300) ** 3, np.inf)
        proved = k_up <= kmax
        n_proved += int(np.count_nonzero(proved))
        worst = max(worst, float(k_up[proved].max(initial=0.0)))
        a, b = a[~proved], b[~proved]
        if not len(a):
            return True, worst, n_proved, "certified"
        a, b = np.concatenate([a, m[~proved]]), np.concatenate([m[~proved], b])
    return False, np.inf, n_proved, f"the curvature bound {kmax:g} could not be proved within {max_depth} bisections"


def end_directions(points: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Unit tangent directions at the two ends of a clamped B-spline's control polygon or a polyline.

    A clamped B-spline leaves its first control point towards the first control point that differs
    from it (its first non-vanishing derivative there is a positive multiple of that difference),
    and likewise at the end; a polyline's end tangents are those of its first and last segments of
    non-zero length. So the direction is exact, not a sample. ``None`` where all points coincide.
    """
    pts = np.asarray(points, dtype=float)

    def first(diff):
        nz = np.flatnonzero(np.any(diff != 0.0, axis=1))
        if not len(nz):
            return None
        d = diff[nz[0]]
        return d / np.hypot(d[0], d[1])

    return first(pts[1:] - pts[0]), first(pts[-1] - pts[-2::-1])


def heading_errors(points: np.ndarray, start_heading: float | None, goal_heading: float | None) -> list[float]:
    """Angles (radians) between the end tangents of ``points`` (see :func:`end_directions`) and the headings."""
    d0, d1 = end_directions(points)
    out = []
    for d, h in ((d0, start_heading), (d1, goal_heading)):
        if h is None:
            continue
        if d is None:
            out.append(float(np.pi))
            continue
        u = np.array([np.cos(h), np.sin(h)])
        out.append(float(abs(np.arctan2(d[0] * u[1] - d[1] * u[0], d[0] * u[0] + d[1] * u[1]))))
    return out


def menger_curvature(path: np.ndarray) -> np.ndarray:
    """Curvature of the circle through each consecutive vertex triple of a polyline ``(n, 2)``, shape ``(n - 2,)``."""
    path = np.asarray(path, dtype=float)
    if len(path) < 3:
        return np.zeros(0)
    p, q, r = path[:-2], path[1:-1], path[2:]
    a = np.linalg.norm(q - p, axis=1)
    b = np.linalg.norm(r - q, axis=1)
    c = np.linalg.norm(r - p, axis=1)
    area2 = np.abs((q - p)[:, 0] * (r - p)[:, 1] - (q - p)[:, 1] * (r - p)[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(a * b * c > 0, 2.0 * area2 / (a * b * c), np.where(area2 > 0, np.inf, 0.0))
    return k


def certify_polyline(
    path: np.ndarray, world: World, clearance: float = 0.0, max_curvature: float | None = None
) -> Certificate:
    """Exact check of a polyline ``(n, 2)``: segment clearance, bounds and, with ``max_curvature``,
    that it never turns (a polyline's curvature is unbounded at every vertex where it turns).

    Pass ``max_curvature=None`` for the dense sample of a curve whose curvature is certified on
    the curve itself."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2:
        return Certificate(False, False, False, None, -np.inf, None, 0, "the path has fewer than 2 points")
    if not np.all(np.isfinite(path)):
        return Certificate(False, False, False, None, -np.inf, None, 0, "the path has non-finite points")
    tol = contact_tolerance(world)
    min_clear = _polyline_clearance(world, path)
    clear_ok = bool(min_clear >= clearance - tol)
    bounds_ok = bool(np.all(world.bounds_margin(path) >= -tol))
    curv_ok = None
    kappa = None
    turn = 0.0
    if max_curvature is not None:
        # a vertex where the polyline turns has unbounded curvature: only exact straightness passes
        turns = _vertex_turns(path)
        turn = float(turns.max(initial=0.0))
        curv_ok = bool(turn == 0.0)
        kappa = 0.0 if curv_ok else float("inf")
    feasible = clear_ok and bounds_ok and curv_ok is not False
    if feasible:
        message = "certified"
    elif not clear_ok:
        message = f"the polyline comes within {min_clear:.6g} of an obstacle (clearance {clearance:g})"
    elif not bounds_ok:
        message = "the polyline leaves the bounds"
    else:
        message = (f"the polyline turns by up to {np.degrees(turn):.3g} degrees at a vertex: its curvature "
                   f"there is unbounded, so the bound {max_curvature:g} does not hold")
    return Certificate(feasible, clear_ok, bounds_ok, curv_ok, float(min_clear), kappa, len(path) - 1, message,
                       "exact" if clear_ok and bounds_ok else "")


def _polyline_clearance(world: World, path: np.ndarray) -> float:
    """:meth:`World.polyline_clearance` of ``path`` (``inf`` without obstacles), the same number.

    In a world of one occupancy grid only the least segment distance is wanted, so all segments
    form one group of :meth:`~hybridplan.geometry.occupancy.OccupancyGrid.segment_distance`: the
    group's least value is exact, and the pieces that cannot reach it are not measured (the dense
    sample of a certified curve on the example maps: about 10 ms -> 3 ms).
    """
    if not world.obstacles:
        return np.inf
    if len(world.grids) == 1 == len(world.obstacles):
        grp = np.zeros(len(path) - 1, dtype=np.int64)
        return float(world.grids[0].segment_distance(path[:-1], path[1:], groups=grp).min())
    return world.polyline_clearance(path)


def _vertex_turns(path: np.ndarray) -> np.ndarray:
    """Turning angle (radians) at each interior vertex; zero-length segments are skipped."""
    d = np.diff(path, axis=0)
    d = d[np.any(d != 0, axis=1)]
    if len(d) < 2:
        return np.zeros(0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.einsum("ij,ij->i", d[:-1], d[1:])
    return np.abs(np.arctan2(cross, dot))
