"""Robot poses along a path: the tangent direction at every point, and at the two ends.

A result's ``poses`` (``[[x, y, yaw], ...]`` in ``formats.md``) and the end-tangent checks of the
headings (:mod:`hybridplan.certify`, :mod:`hybridplan.bench.rows`) are computed here, once.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["path_poses", "end_tangents", "curve_end_tangent", "heading_error"]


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
