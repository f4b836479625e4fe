"""Turning a method's raw answer (a curve or a polyline) into a certified :class:`PlanResult`.

Every method ends here, so no method can mark its own path feasible: ``feasible`` is set only
from the certificates of :mod:`hybridplan.certify`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .certify import HEADING_TOLERANCE, Certificate, certify_curve, certify_polyline, heading_errors
from .curves import BSplineCurve
from .metrics import path_metrics, polyline_length
from .result import PlanResult, Status
from .scenario import Scenario

__all__ = ["certified_result", "uncertified_result", "dense_path", "empty_result", "MIN_CURVE_SAMPLES"]

#: fewest points in the ``path`` of a curve method (formats.md asks for at least 200)
MIN_CURVE_SAMPLES = 200
_MAX_CURVE_SAMPLES = 1 << 15


def dense_path(curve: BSplineCurve, scenario: Scenario, densify: bool = True) -> tuple[np.ndarray, Certificate]:
    """A polyline sample of ``curve`` dense enough for its chords to keep the clearance.

    Every knot is a sample, so each chord joins two points of one span and lies in that span's
    convex hull: a curve proved by its hulls has a polyline proved by the same hulls. A chord of a
    curve of curvature kappa between samples ``h`` apart cuts inside it by about ``kappa h^2 / 8``;
    the sample count starts at one point per 0.2 % of the world's size (at least 200) and, with
    ``densify``, doubles until the polyline itself is certified (or a cap of 32768 points).
    Densifying is pointless for a curve already refuted, so callers pass ``False`` then. The
    curvature is the curve's (certified on the curve), so the polyline is checked for clearance
    and bounds only.
    """
    n = max(MIN_CURVE_SAMPLES, int(np.ceil(curve.length / (0.002 * scenario.world.size))) + 1)
    while True:
        path, u = _sample(curve, scenario, n)
        cert = certify_polyline(path, scenario.world, scenario.clearance, None)
        if cert.feasible or not densify or n >= _MAX_CURVE_SAMPLES:
            return path, cert
        n = min(2 * n, _MAX_CURVE_SAMPLES)
        if len(u) >= _MAX_CURVE_SAMPLES:
            return path, cert


def _sample(curve: BSplineCurve, scenario: Scenario, n: int) -> tuple[np.ndarray, np.ndarray]:
    """About ``n`` points of ``curve``, every knot among them, its ends set to the scenario's start
    and goal: ``(points, parameters)`` (see :func:`dense_path`)."""
    lo, hi = curve.domain
    knots = np.unique(curve.knots[(curve.knots >= lo) & (curve.knots <= hi)])
    per = max(1, int(np.ceil((n - 1) / max(len(knots) - 1, 1))))
    a, b = knots[:-1], knots[1:]
    # every span cut into `per` equal steps (np.linspace's arithmetic, all spans at once)
    u = np.append((np.arange(per)[None, :] * ((b - a) / per)[:, None] + a[:, None]).ravel(), hi)
    path = curve(u)
    path[0], path[-1] = scenario.start, scenario.goal
    return path, u


def _check_ends(cert: Certificate, ends: np.ndarray, scenario: Scenario) -> Certificate:
    """A path that does not run from start to goal is not a solution, however safe it is."""
    tol = 1e-9 * max(scenario.world.size, float(np.max(np.abs(scenario.world.bounds))))
    gap = float(np.max(np.linalg.norm(ends - np.asarray([scenario.start, scenario.goal]), axis=1)))
    if cert.feasible and not gap <= tol:
        return dataclasses.replace(cert, feasible=False, message=f"the path does not join start and goal (off by {gap:.3g})")
    return cert


def _check_headings(cert: Certificate, points: np.ndarray, scenario: Scenario) -> Certificate:
    """With headings set, the path must leave and arrive along them (exact end tangents)."""
    hs, hg = getattr(scenario, "start_heading", None), getattr(scenario, "goal_heading", None)
    if hs is None and hg is None:
        return cert
    err = max(heading_errors(points, hs, hg))
    ok = err <= HEADING_TOLERANCE
    if cert.feasible and not ok:
        return dataclasses.replace(cert, feasible=False, heading_ok=False,
                                   message=f"the path's end tangent misses the heading by {np.degrees(err):.3g} degrees")
    return dataclasses.replace(cert, heading_ok=ok)


def _combine(curve_cert: Certificate, poly_cert: Certificate) -> Certificate:
    if curve_cert.feasible and not poly_cert.feasible:
        return dataclasses.replace(
            curve_cert, feasible=False, message=f"curve certified, but its sampled path is not: {poly_cert.message}"
        )
    return curve_cert


def certified_result(
    scenario: Scenario,
    method: str,
    *,
    curve: BSplineCurve | None = None,
    path: np.ndarray | None = None,
    status: Status | None = None,
    message: str = "",
    timings: dict[str, float] | None = None,
    history: dict[str, list] | None = None,
    seed: int | None = None,
    stages: dict[str, PlanResult] | None = None,
    options: Any = None,
    metrics: dict[str, Any] | None = None,
) -> PlanResult:
    """Certify a method's answer and assemble its result.

    Parameters
    ----------
    curve : BSplineCurve, optional
        The final curve of a curve method; its dense ``path`` is sampled here.
    path : ndarray (n, 2), optional
        The final polyline of a polyline method (ignored when ``curve`` is given).
    status : Status, optional
        The method's own verdict when it found no usable path (``INFEASIBLE``, ``TIMEOUT``,
        ``FAILED``, ``INVALID_QUERY``). Otherwise the status follows the certificate:
        ``SOLVED`` when certified, ``APPROXIMATE`` when not.
    message : str
        What the method has to say; the certificate's verdict is appended.
    """
    timings = dict(timings or {})
    extra = dict(metrics or {})
    opts = dataclasses.asdict(options) if dataclasses.is_dataclass(options) else dict(options or {})
    cert: Certificate | None = None
    poly_clear: float | None = None
    if curve is not None:
        curve_cert = certify_curve(curve, scenario.world, scenario.clearance, scenario.max_curvature)
        poly, poly_cert = dense_path(curve, scenario, densify=curve_cert.feasible)
        poly_clear = poly_cert.min_clearance
        lo, hi = curve.domain
        cert = _check_ends(_combine(curve_cert, poly_cert), curve(np.array([lo, hi])), scenario)
        p, kn = curve.degree, curve.knots
        clamped = kn[0] == kn[p] and kn[-1] == kn[-p - 1]
        # a clamped spline's end tangents are exact from its control points; otherwise sample them
        ends = curve.control_points if clamped else np.array(
            [curve(np.array([lo]))[0], curve(np.array([lo]))[0] + curve(np.array([lo]), 1)[0],
             curve(np.array([hi]))[0] - curve(np.array([hi]), 1)[0], curve(np.array([hi]))[0]])
        cert = _check_headings(cert, ends, scenario)
        length = curve.length
    elif path is not None and len(path) >= 2:
        poly = np.asarray(path, dtype=float)
        cert = certify_polyline(poly, scenario.world, scenario.clearance, scenario.max_curvature)
        poly_clear = cert.min_clearance if len(poly) >= 2 and np.all(np.isfinite(poly)) else None
        cert = _check_ends(cert, poly[[0, -1]], scenario)
        cert = _check_headings(cert, poly, scenario)
        length = polyline_length(poly)
    else:
        poly = np.zeros((0, 2))
        length = float("inf")

    feasible = bool(cert is not None and cert.feasible)
    if feasible:
        final_status = Status.SOLVED
    elif status is not None and status != Status.SOLVED:
        final_status = status
    elif cert is not None:
        final_status = Status.APPROXIMATE
    else:
        final_status = Status.FAILED
    parts = [message] if message else []
    if cert is not None:
        parts.append(cert.message)
    out_metrics = (path_metrics(poly, scenario.world, scenario.clearance, curve, min_clearance=poly_clear)
                   if len(poly) >= 2 else {})
    if cert is not None:
        out_metrics["certified_min_clearance"] = cert.min_clearance
        if cert.max_curvature is not None:
            out_metrics["certified_max_curvature"] = cert.max_curvature
    out_metrics.update(extra)
    return PlanResult(
        scenario=scenario.name,
        method=method,
        status=final_status,
        message="; ".join(parts) if parts else final_status.value,
        path=poly,
        feasible=feasible,
        length=float(length),
        curve=curve,
        timings=timings,
        metrics=out_metrics,
        history=dict(history or {}),
        seed=seed,
        stages=dict(stages or {}),
        certificate=cert,
        options=opts,
    )


def uncertified_result(scenario: Scenario, method: str, *, curve: BSplineCurve, message: str,
                       timings: dict[str, float] | None = None, history: dict[str, list] | None = None,
                       seed: int | None = None, options: Any = None,
                       metrics: dict[str, Any] | None = None) -> PlanResult:
    """The result of a curve that was not checked (a stage whose certificate nothing needed).

    Never feasible, whatever the curve: the status is ``APPROXIMATE``, ``certificate`` is ``None``,
    the message says so, and ``path`` is the plain sample :func:`dense_path` starts from. The
    metrics are the caller's (no exact distances are computed).
    """
    path, _ = _sample(curve, scenario, max(MIN_CURVE_SAMPLES,
                                           int(np.ceil(curve.length / (0.002 * scenario.world.size))) + 1))
    opts = dataclasses.asdict(options) if dataclasses.is_dataclass(options) else dict(options or {})
    return PlanResult(scenario=scenario.name, method=method, status=Status.APPROXIMATE,
                      message=f"{message}; not certified (its certificate was not needed)", path=path,
                      feasible=False, length=float(curve.length), curve=curve, timings=dict(timings or {}),
                      metrics=dict(metrics or {}), history=dict(history or {}), seed=seed, stages={},
                      certificate=None, options=opts)


def empty_result(scenario: Scenario, method: str, status: Status, message: str, **kw) -> PlanResult:
    """A result with no path (every key of the result format present)."""
    return certified_result(scenario, method, status=status, message=message, **kw)
