"""`PlanResult`: the one result type every planning method returns, and its `Status`."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

__all__ = ["Status", "PlanResult", "json_safe"]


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
        out["timings"] = {k: float(v) for k, v in self.timings.items()}
        out["metrics"] = {k: json_safe(v) for k, v in self.metrics.items()}
        if self.seed is not None:
            out["seed"] = int(self.seed)
        out["status"] = self.status.value
        out["message"] = self.message
        return out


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
