"""The refinement's view of a world: normalised coordinates, polygon half-planes, per-sample sets.

The NLP is posed in normalised coordinates ``(p - centre) / D`` (``D`` the world's diagonal).
:func:`_geometry` holds a world in those units (circles and a cKDTree over their centres, and the
convex pieces of its polygons as padded half-plane rows); :func:`_circle_sets` and
:func:`_piece_sets` pick the obstacles that constrain each sample, and report how far the nearest
obstacle *outside* the set is, from which :func:`_trust_boxes` sizes the trust region.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ...geometry.decompose import convex_pieces
from ...world import World

# ---------------------------------------------------------------------------------------------
# normalisation, convex polygon pieces, spatial index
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
# per-sample obstacle sets, trust boxes, violations
# ---------------------------------------------------------------------------------------------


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


def _sample_violation(world: World, pts: np.ndarray, required: float) -> np.ndarray:
    """How far each inner sample ``pts`` ``(m, 2)`` (world units) falls short of ``required``
    distance from every obstacle (exact signed distances), shape ``(m,)``; ends count 0."""
    if not world.obstacles:
        return np.zeros(len(pts))
    v = np.maximum(required - world.clearance(pts), 0.0)
    v[0] = v[-1] = 0.0
    return v
