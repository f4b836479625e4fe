"""`PlanResult`: the one result type every planning method returns, and its `Status`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

__all__ = ["Status", "PlanResult", "json_safe", "path_poses", "end_tangents", "curve_end_tangent",
           "heading_error"]


class Status(str, Enum):
    """What happened, in the manner of OMPL's ``PlannerStatus``."""

    SOLVED = "solved"                 #: a certified feasible path
    APPROXIMATE = "approximate"       #: a path was found but it is not certified feasible
    INFEASIBLE = "infeasible"         #: the problem has no feasible path (e.g. goal walled off)
    TIMEOUT = "timeout"               #: the time limit ran out before any path was found
    INVALID_QUERY = "invalid_query"   #: the query cannot be planned (e.g. start inside an obstacle)
    FAILED = "failed"                 #: the solver failed without a usable path


@dataclass
class PlanResult:
    """The answer of :func:`hybridplan.plan`, whatever the method.

    Attributes
    ----------
    scenario, method : str
        What was planned and how.
    status : Status
        Outcome; ``feasible`` is true only with ``Status.SOLVED``.
    message : str
        One human-readable line on what happened.
    path : ndarray, shape (n, 2)
        Dense polyline of the final path from start to goal (exact vertices for polyline planners);
        empty ``(0, 2)`` when there is none.
    feasible : bool
        True only if the continuous path and the ``path`` polyline are certified to keep the
        clearance, stay inside the bounds and (where set) respect the curvature bound.
    length : float
        Arc length of the final path (``inf`` when there is none).
    curve : BSplineCurve or None
        The final B-spline for curve methods.
    timings : dict of str to float
        Wall-clock seconds: ``total`` and one entry per stage.
    metrics : dict of str to float
        Clearance, curvature, smoothness, optimality gap, solver figures.
    history : dict of str to list
        Per-iteration records (e.g. ``best_cost`` of every PSO iteration).
    seed : int or None
        The random seed used, where the method is randomised.
    stages : dict of str to PlanResult
        The results of the stages of a composite method (e.g. ``pso`` and ``refine`` of ``hybrid``).
    certificate : Certificate or None
        The feasibility certificate the ``feasible`` flag rests on.
    options : dict
        The options the method ran with.
    """

    scenario: str
    method: str
    status: Status
    message: str
    path: np.ndarray
    feasible: bool
    length: float
    curve: Any = None
    timings: dict[str, float] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    history: dict[str, list] = field(default_factory=dict)
    seed: int | None = None
    stages: dict[str, "PlanResult"] = field(default_factory=dict)
    certificate: Any = None
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def poses(self) -> np.ndarray:
        """``(n, 3)`` array of ``[x, y, yaw]``: every ``path`` point with the path's tangent direction
        there (radians, counter-clockwise from +x); see :func:`path_poses`."""
        return path_poses(self.path, self.curve)

    @property
    def success(self) -> bool:
        """Alias of ``feasible`` in the manner of ``scipy.optimize.OptimizeResult``."""
        return self.feasible

    def summary(self) -> str:
        """One line: method, status, length, time and, where known, the gap to the optimum."""
        parts = [f"{self.scenario} [{self.method}] {self.status.value}", f"feasible={self.feasible}"]
        if np.isfinite(self.length):
            parts.append(f"length={self.length:.4f}")
        if "gap_pct" in self.metrics and self.metrics["gap_pct"] is not None:
            parts.append(f"gap={self.metrics['gap_pct']:.2f}%")
        elif self.metrics.get("lower_bound_gap_pct") is not None:
            parts.append(f"gap<={self.metrics['lower_bound_gap_pct']:.2f}% (to a lower bound)")
        if "min_clearance" in self.metrics and self.metrics["min_clearance"] is not None:
            parts.append(f"min_clearance={self.metrics['min_clearance']:.4f}")
        parts.append(f"time={self.timings.get('total', float('nan')) * 1e3:.1f}ms")
        return " ".join(parts)

    def to_dict(self) -> dict:
        """The result JSON object of ``formats.md`` (plus the extra keys ``status`` and ``message``)."""
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "method": self.method,
            "feasible": bool(self.feasible),
            "length": _json_number(self.length),
            "path": np.asarray(self.path, dtype=float).reshape(-1, 2).tolist(),
        }
        if self.curve is not None:
            out["control_points"] = np.asarray(self.curve.control_points, dtype=float).tolist()
            out["degree"] = int(self.curve.degree)
            out["knots"] = np.asarray(self.curve.knots, dtype=float).tolist()
        out["poses"] = self.poses.tolist()
        out["timings"] = {k: float(v) for k, v in self.timings.items()}
        out["metrics"] = {k: json_safe(v) for k, v in self.metrics.items()}
        if self.seed is not None:
            out["seed"] = int(self.seed)
        out["status"] = self.status.value
        out["message"] = self.message
        return out


# -- poses: the tangent direction at every path point ------------------------------------------


def _angles(d: np.ndarray) -> np.ndarray:
    return np.arctan2(d[:, 1], d[:, 0])


def _fill_from_neighbours(yaw: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """``yaw`` with every entry where ``ok`` is false replaced by the nearest valid one after it
    (or, past the last valid one, before it); zeros when none is valid."""
    yaw = np.array(yaw, dtype=float)
    if ok.all():
        return yaw
    if not ok.any():
        return np.zeros_like(yaw)
    idx = np.arange(len(yaw))
    valid = idx[ok]
    nxt = np.searchsorted(valid, idx)  # first valid index >= i
    pick = np.where(nxt < len(valid), valid[np.minimum(nxt, len(valid) - 1)], valid[-1])
    return yaw[pick]


def curve_end_tangent(curve, end: str) -> np.ndarray | None:
    """The unit tangent of a B-spline at its start (``end="start"``) or its end (``"goal"``).

    Where the speed vanishes there (a repeated end control point), the tangent is the limit of the
    unit tangent: the direction of the first non-zero derivative ``C^(k)``, times ``(-1)^(k-1)`` at
    the end of the domain. ``None`` if every derivative vanishes (a degenerate curve).
    """
    lo, hi = curve.domain
    u = np.array([lo if end == "start" else hi])
    scale = max(1.0, float(np.max(np.abs(curve.control_points))))
    for k in range(1, int(curve.degree) + 1):
        d = np.asarray(curve(u, k), dtype=float)[0]
        n = float(np.hypot(d[0], d[1]))
        if n > 1e-12 * scale / max(hi - lo, 1e-300) ** k:
            sign = 1.0 if end == "start" or k % 2 == 1 else -1.0
            return sign * d / n
    return None


def _curve_parameters(curve, path: np.ndarray) -> np.ndarray:
    """The curve parameters of the points of ``path``, a sample of ``curve`` from its start to its end.

    First the sampling of :func:`hybridplan.certified_result.dense_path` is reproduced (every knot span cut
    into the same number of equal parameter steps); when that does not give the path, each point is
    projected on the curve (nearest point of a fine sample, then Newton steps on
    ``(C(u) - p) . C'(u) = 0``), keeping the parameters in path order.
    """
    lo, hi = curve.domain
    n = len(path)
    knots = np.unique(curve.knots[(curve.knots >= lo) & (curve.knots <= hi)])
    spans = max(len(knots) - 1, 1)
    scale = max(1.0, float(np.max(np.abs(path))), float(np.max(np.abs(curve.control_points))))
    if n >= 2 and len(knots) >= 2 and (n - 1) % spans == 0:
        per = (n - 1) // spans
        u = np.concatenate([np.linspace(a, b, per + 1)[:-1] for a, b in zip(knots[:-1], knots[1:])] + [[hi]])
        if len(u) == n and np.max(np.abs(curve(u)[1:-1] - path[1:-1]), initial=0.0) <= 1e-9 * scale:
            return u
    # projection: nearest sample of a fine grid, then a few Newton steps
    from scipy.spatial import cKDTree

    m = int(min(max(8 * n, 4000), 1 << 18))
    grid = np.concatenate([np.linspace(a, b, max(2, m // spans) + 1)[:-1] for a, b in zip(knots[:-1], knots[1:])]
                          + [[hi]]) if len(knots) >= 2 else np.linspace(lo, hi, m)
    _, j = cKDTree(curve(grid)).query(path)
    u = grid[j]
    for _ in range(8):
        c, d1, d2 = curve(u), curve(u, 1), curve(u, 2)
        r = c - path
        f = np.sum(r * d1, axis=1)
        df = np.sum(d1 * d1, axis=1) + np.sum(r * d2, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(df > 0, f / df, 0.0)
        u = np.clip(u - np.nan_to_num(step), lo, hi)
    u[0], u[-1] = lo, hi
    return u


def path_poses(path, curve=None) -> np.ndarray:
    """``[x, y, yaw]`` for every point of ``path``, ``(n, 3)``.

    With a ``curve`` (a :class:`~hybridplan.curves.BSplineCurve` the path samples from its start to
    its end), yaw is the direction of the curve's derivative at each point's parameter, and at the two
    ends the limit of the unit tangent (see :func:`curve_end_tangent`). For a polyline it is the
    direction of the outgoing segment (the last point: the incoming one). Where the speed is zero
    (a repeated point, a cusp of the curve) the neighbouring direction is used.
    """
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    n = len(p)
    if n == 0:
        return np.zeros((0, 3))
    if n == 1:
        return np.array([[p[0, 0], p[0, 1], 0.0]])
    scale = max(1.0, float(np.max(np.abs(p))))
    if curve is not None:
        u = _curve_parameters(curve, p)
        d = np.asarray(curve(u, 1), dtype=float)
        lo, hi = curve.domain
        speed = np.hypot(d[:, 0], d[:, 1])
        ok = speed > 1e-12 * scale / max(hi - lo, 1e-300)
        yaw = _angles(d)
        for i, end in ((0, "start"), (n - 1, "goal")):
            t = curve_end_tangent(curve, end)
            if t is not None:
                yaw[i], ok[i] = math.atan2(t[1], t[0]), True
        yaw = _fill_from_neighbours(yaw, ok)
    else:
        seg = np.diff(p, axis=0)
        ok = np.hypot(seg[:, 0], seg[:, 1]) > 0
        yaw = _fill_from_neighbours(_angles(seg), ok)
        yaw = np.append(yaw, yaw[-1])  # the last point: the incoming direction
    return np.column_stack([p, yaw])


def end_tangents(path, curve=None) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The unit tangents of a path at its start and at its goal (``None`` where there is none):
    the curve's (see :func:`curve_end_tangent`) when given, else the first / last non-zero segment's."""
    if curve is not None:
        return curve_end_tangent(curve, "start"), curve_end_tangent(curve, "goal")
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    seg = np.diff(p, axis=0)
    norm = np.hypot(seg[:, 0], seg[:, 1]) if len(seg) else np.zeros(0)
    nz = np.flatnonzero(norm > 0)
    if not len(nz):
        return None, None
    return seg[nz[0]] / norm[nz[0]], seg[nz[-1]] / norm[nz[-1]]


def heading_error(tangent, heading: float | None) -> float | None:
    """The angle in ``[0, pi]`` between a unit tangent and a heading (``None`` if either is)."""
    if heading is None or tangent is None:
        return None
    return float(abs(math.remainder(math.atan2(tangent[1], tangent[0]) - heading, 2.0 * math.pi)))


def _json_number(x):
    x = float(x)
    return x if np.isfinite(x) else None


def json_safe(v):
    """A JSON-safe copy of ``v``: numpy scalars and arrays to Python, non-finite floats to ``None``."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return _json_number(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return [json_safe(x) for x in v]
    if isinstance(v, dict):
        return {str(k): json_safe(x) for k, x in v.items()}
    return v if v is None or isinstance(v, str) else str(v)
