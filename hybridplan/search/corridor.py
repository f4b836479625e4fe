"""Safe corridors for B-spline control points: warm starts from routes, and per-point half-planes.

A clamped B-spline span of degree ``p`` lies in the convex hull of its ``p + 1`` control points. If
every span's control points lie in one half-plane that excludes each nearby grown obstacle
(:func:`hybridplan.geometry.separation.separating_planes`), and every control point in the bounds,
the whole continuous curve keeps the clearance and stays in the bounds, with contact allowed.

Routes to control points (:func:`route_control_points`)
    A free polyline (every segment keeps the clearance: an exact tangent-graph route, a shortcut
    lattice path, a certified sample of a curve) becomes control points whose every window of
    ``p + 1`` consecutive points lies on a single route segment: each corner is repeated ``p``
    times, long segments get evenly spaced points of their own. The cubic spline of those points
    is the route itself, so it is feasible by construction; the convex iteration then smooths and
    shortens it.

Span constraints (:func:`span_constraints`)
    A span lies in the convex hull of its Bezier points (linear in the B-spline control points,
    and a far tighter hull than the B-spline points' own). Each span gets one plane per obstacle
    within ``reach``, which all its Bezier points must satisfy. To keep the problem size fixed a
    span keeps only its ``k`` tightest planes, and every control point may move at most ``rho`` (a
    trust region), with ``rho`` below both ``reach`` and the slack of the tightest plane dropped by
    any of its spans, so that no dropped plane and no unconsidered obstacle can be reached: every
    iterate is feasible by construction.
"""

from __future__ import annotations

import numpy as np

__all__ = ["route_control_points", "span_sets", "span_constraints", "PAD"]

#: offset of the padding planes ``x >= -PAD`` (normalised coordinates)
PAD = 1e3


def route_control_points(route: np.ndarray, spacing: float, degree: int = 3,
                         whole_ends: tuple[bool, bool] = (False, False)) -> np.ndarray:
    """Control points whose clamped B-spline of ``degree`` traces the polyline ``route``.

    Parameters
    ----------
    route : ndarray (m, 2)
        Vertices from start to goal (consecutive duplicates are dropped).
    spacing : float
        Largest distance between consecutive distinct control points along a segment.
    degree : int
    whole_ends : (bool, bool)
        Leave the first (last) segment undivided, so that the second (last but one) control point
        is the route's second (last but one) vertex: a first leg along the start heading then
        fixes the spline's end tangent.

    Returns
    -------
    ndarray (n, 2), ``n >= degree + 1``
    """
    r = np.asarray(route, dtype=float)
    keep = np.ones(len(r), dtype=bool)
    keep[1:] = np.any(r[1:] != r[:-1], axis=1)
    r = r[keep]
    if len(r) == 1:
        r = np.vstack([r, r])
    pts = [r[0]]
    for k in range(len(r) - 1):
        a, b = r[k], r[k + 1]
        whole = (k == 0 and whole_ends[0]) or (k == len(r) - 2 and whole_ends[1])
        n_sub = 1 if whole else max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        t = np.arange(1, n_sub + 1) / n_sub
        sub = a + t[:, None] * (b - a)
        pts.extend(sub[:-1])
        # a corner repeated `degree` times: no window of degree + 1 points spans two segments
        pts.extend([b] * (degree if k < len(r) - 2 else 1))
    cp = np.asarray(pts)
    if len(cp) < degree + 1:
        t = np.linspace(0.0, 1.0, degree + 1)
        cp = cp[0] + t[:, None] * (cp[-1] - cp[0]) if len(r) == 2 else cp
    return cp


def span_sets(ctrl: np.ndarray, bezier: np.ndarray) -> np.ndarray:
    """The Bezier control points of each span, ``(n_spans, degree + 1, 2)``.

    ``bezier`` is :func:`hybridplan.curves.bezier_matrices` of the curve's knots.
    """
    p = bezier.shape[1] - 1
    idx = np.arange(len(bezier))[:, None] + np.arange(p + 1)[None, :]
    return np.einsum("sij,sjk->sik", bezier, ctrl[idx])


def span_constraints(ctrl: np.ndarray, bezier: np.ndarray, set_index: np.ndarray, normals: np.ndarray,
                     offsets: np.ndarray, k: int, reach: float, sets: np.ndarray | None = None):
    """The ``k`` tightest planes of every span and the trust radius of every control point.

    Parameters
    ----------
    ctrl : ndarray (n, 2)
    bezier : ndarray (n_spans, p + 1, p + 1)
        :func:`hybridplan.curves.bezier_matrices` of the knots.
    set_index, normals, offsets
        Planes of the spans (:func:`~hybridplan.geometry.separation.separating_planes` of
        :func:`span_sets`): span ``s`` needs ``normals . b >= offsets`` for each of its Bezier
        points ``b``.
    k : int
        Most planes kept per span (fewer when no span has that many).
    reach : float
        Obstacles beyond ``reach`` of a span got no plane, so no point may move that far.
    sets : ndarray (n_spans, p + 1, 2), optional
        :func:`span_sets` of ``ctrl`` and ``bezier``, when the caller has it already.

    Returns
    -------
    normals : ndarray (n_spans, k, 2)
        Padding rows are ``x >= -PAD`` (never active: normalised worlds lie within a unit
        distance of the origin; a zero row would break solvers that scale rows by their norm).
    offsets : ndarray (n_spans, k)
    rho : ndarray (n,)
        Largest distance each control point may move: a span's Bezier points are convex
        combinations of its control points, so they move no farther than those do, and a dropped
        plane whose slack exceeds that distance stays satisfied.
    """
    n_spans, p1 = bezier.shape[:2]
    if len(set_index):
        # a plane with more slack than the trust radius (at most `reach`) cannot become active
        pts = span_sets(ctrl, bezier) if sets is None else sets
        gap = np.einsum("qi,qri->qr", normals, pts[set_index]).min(axis=1) - offsets
        near = gap < reach
        set_index, normals, offsets, gap = set_index[near], normals[near], offsets[near], gap[near]
    if len(set_index):
        # as few rows as the busiest span needs (bucketed, so that few QP shapes are built)
        busiest = int(np.bincount(set_index, minlength=n_spans).max())
        k = min(k, next(b for b in (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 1 << 30) if b >= busiest))
    else:
        k = 1
    out_n = np.zeros((n_spans, k, 2))
    out_n[..., 0] = 1.0
    out_b = np.full((n_spans, k), -PAD)
    rho = np.full(len(ctrl), float(reach))
    if not len(set_index):
        return out_n, out_b, rho
    order = np.lexsort((gap, set_index))
    si, nn, bb, gap = set_index[order], normals[order], offsets[order], gap[order]
    first = np.searchsorted(si, np.arange(n_spans), side="left")
    rank = np.arange(len(si)) - first[si]
    take = rank < k
    out_n[si[take], rank[take]] = nn[take]
    out_b[si[take], rank[take]] = bb[take]
    dropped = rank == k
    span_rho = np.full(n_spans, float(reach))
    span_rho[si[dropped]] = np.minimum(reach, np.maximum(gap[dropped], 0.0))
    # point i belongs to spans i - p .. i: the least span radius over that window
    for i in range(p1):
        np.minimum(rho[i: i + n_spans], span_rho, out=rho[i: i + n_spans])
    return out_n, out_b, rho
