"""`PlanResult`: the one result type every planning method returns, and its `Status`."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from .errors import HybridPlanError
from .poses import path_poses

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
    recorded_poses : ndarray (n, 3) or None
        The ``poses`` a result file carried (:meth:`from_dict`); ``None`` for a computed result,
        whose :attr:`poses` are derived from ``path`` and ``curve``.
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
    recorded_poses: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def poses(self) -> np.ndarray:
        """``(n, 3)`` array of ``[x, y, yaw]``: every ``path`` point with the path's tangent direction
        there (radians, counter-clockwise from +x); see :func:`~hybridplan.poses.path_poses`. A result
        read from a file gives back the poses the file holds."""
        if self.recorded_poses is not None:
            return self.recorded_poses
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

    @classmethod
    def from_dict(cls, data: Any) -> "PlanResult":
        """A result from the result JSON object of ``formats.md`` (the inverse of :meth:`to_dict`).

        ``feasible`` is what the object says, not a new proof: ``certificate`` is ``None`` (check a
        result against its scenario with :func:`hybridplan.certify_curve` / ``certify_polyline``).
        Without a ``status`` key, it is ``solved`` for a feasible result, ``approximate`` for a path
        that is not feasible and ``failed`` with no path. Malformed keys raise
        :class:`~hybridplan.errors.HybridPlanError` naming the key.
        """
        from .curves import BSplineCurve

        if not isinstance(data, dict):
            raise HybridPlanError("result", "a JSON object", data)
        for key in ("scenario", "method", "feasible", "length", "path"):
            if key not in data:
                raise HybridPlanError(key, "a value (required key)", None, detail="missing key")
        if not isinstance(data["feasible"], bool):
            raise HybridPlanError("feasible", "true or false", data["feasible"])
        path = _array(data["path"], "path", 2)
        length = data["length"]
        if length is not None and (isinstance(length, bool) or not isinstance(length, (int, float))):
            raise HybridPlanError("length", "a number or null", length)
        curve = None
        if data.get("control_points") is not None:
            try:
                curve = BSplineCurve(_array(data["control_points"], "control_points", 2),
                                     int(data["degree"]), np.asarray(data["knots"], dtype=float))
            except (KeyError, TypeError, ValueError) as exc:
                if isinstance(exc, HybridPlanError):
                    raise
                raise HybridPlanError("control_points", "a B-spline: control_points, degree and knots",
                                      {k: data.get(k) for k in ("control_points", "degree", "knots")},
                                      detail=str(exc)) from None
        poses = data.get("poses")
        if data.get("status") is not None:
            try:
                status = Status(data["status"])
            except ValueError:
                raise HybridPlanError("status", f"one of {[s.value for s in Status]}", data["status"]) from None
        else:
            status = Status.SOLVED if data["feasible"] else (Status.APPROXIMATE if len(path) else Status.FAILED)
        return cls(
            scenario=str(data["scenario"]), method=str(data["method"]), status=status,
            message=str(data.get("message", "")), path=path, feasible=data["feasible"],
            length=float("inf") if length is None else float(length), curve=curve,
            timings={str(k): float(v) for k, v in (data.get("timings") or {}).items()},
            metrics=dict(data.get("metrics") or {}), seed=data.get("seed"),
            recorded_poses=None if poses is None else _array(poses, "poses", 3),
        )


def _array(raw: Any, key: str, width: int) -> np.ndarray:
    """``raw`` as an ``(n, width)`` float array of finite numbers, or a :class:`HybridPlanError`
    naming ``key[i]`` (the first bad row)."""
    what = "[" + ", ".join(["x", "y", "yaw"][:width]) + "]"
    if not isinstance(raw, (list, tuple)):
        raise HybridPlanError(key, f"a list of {what}", raw)
    for i, row in enumerate(raw):
        if (not isinstance(row, (list, tuple)) or len(row) != width
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) for v in row)):
            raise HybridPlanError(f"{key}[{i}]", f"{what} ({width} finite numbers)", row)
    return np.asarray(raw, dtype=float).reshape(-1, width)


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
