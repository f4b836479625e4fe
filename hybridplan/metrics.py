"""Path figures: length, clearance, curvature, smoothness, optimality gap.

Every figure works for polylines (polyline planners, or the dense sample of a curve); the
curvature integrals use the curve itself where there is one.
"""

from __future__ import annotations

import numpy as np

from .curves import BSplineCurve
from .world import World

__all__ = ["polyline_length", "turning_angles", "curve_smoothness", "path_metrics", "gap_pct"]


def polyline_length(path: np.ndarray) -> float:
    """Sum of segment lengths of a polyline ``(n, 2)``."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def turning_angles(path: np.ndarray) -> np.ndarray:
    """Absolute heading change at each interior vertex of a polyline, radians, shape ``(n - 2,)``.

    Zero-length segments are dropped first.
    """
    path = np.asarray(path, dtype=float)
    d = np.diff(path, axis=0)
    d = d[np.linalg.norm(d, axis=1) > 0]
    if len(d) < 2:
        return np.zeros(0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    return np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi)


def curve_smoothness(curve: BSplineCurve, n: int = 2000) -> dict[str, float]:
    """Maximum ``|kappa|``, ``integral kappa^2 ds`` and ``integral |C''|^2 du`` of a curve, on ``n`` samples."""
    u = curve.parameters(n)
    d1, d2 = curve(u, 1), curve(u, 2)
    speed = np.linalg.norm(d1, axis=1)
    num = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(speed > 0, num / speed**3, np.nan)
    finite = np.isfinite(kappa)
    # integral kappa^2 ds = integral kappa^2 |C'| du (trapezoid in u)
    k2ds = np.trapezoid(np.where(finite, kappa**2 * speed, 0.0), u)
    bend = np.trapezoid(np.einsum("ij,ij->i", d2, d2), u)
    return {
        "max_curvature": float(np.nanmax(kappa)) if finite.any() else float("nan"),
        "curvature_integral": float(k2ds),
        "bending_energy": float(bend),
    }


def path_metrics(path: np.ndarray, world: World, clearance: float, curve: BSplineCurve | None = None,
                 min_clearance: float | None = None) -> dict:
    """The figures reported with every plan.

    Returns
    -------
    dict
        ``min_clearance`` (exact distance from the polyline to the nearest obstacle surface, metres),
        ``clearance_margin`` (``min_clearance - clearance``), ``bounds_margin``, ``max_turning_angle``
        and ``total_turning_angle`` (radians), and for curves ``max_curvature`` (1/m),
        ``curvature_integral`` (``integral kappa^2 ds``, 1/m) and ``bending_energy``; for polylines the
        curvature figures are ``None`` (curvature is impulsive at corners).

    ``min_clearance``, when given, is the polyline's exact clearance already computed by its
    certificate (:func:`hybridplan.certify.certify_polyline`), so it is not computed twice.
    """
    path = np.asarray(path, dtype=float)
    out: dict = {}
    if len(path) < 2:
        return out
    if min_clearance is not None:
        mc = min_clearance
    else:
        mc = world.polyline_clearance(path) if world.obstacles else float("inf")
    out["min_clearance"] = float(mc)
    out["clearance_margin"] = float(mc - clearance)
    out["bounds_margin"] = float(world.bounds_margin(path).min())
    turn = turning_angles(path)
    out["max_turning_angle"] = float(turn.max(initial=0.0))
    out["total_turning_angle"] = float(turn.sum())
    if curve is not None:
        out.update(curve_smoothness(curve))
    else:
        out.update({"max_curvature": None, "curvature_integral": None, "bending_energy": None})
    return out


def gap_pct(length: float, optimal_length: float) -> float:
    """``100 * (length / optimal_length - 1)``, the optimality gap in percent."""
    return float(100.0 * (length / optimal_length - 1.0))
