"""Exact shortest collision-free path among grown circles and polygons: the optimality oracle.

Every planner is compared with the length returned here. The oracle solves the problem with the
path's curvature left unbounded: the shortest path from start to goal that keeps ``clearance`` from
every obstacle and stays inside the bounds. With every obstacle grown by the clearance (a circle of
radius ``r`` becomes one of radius ``r + c``; a polygon becomes its Minkowski sum with a disk of
radius ``c``) that path is made of straight *tangent* segments and *arcs* along the grown boundaries,
and is found exactly on the tangent (visibility) graph:

* nodes are the start, the goal and the tangent points on the *disks*: the grown circles and, for
  every polygon, a disk of radius ``c`` around each convex vertex (reflex vertices are never touched
  by a shortest path). With ``c = 0`` a vertex disk has radius zero and is a single node;
* line edges are the free tangent segments: start/goal to every disk, the outer and inner bitangents
  of every pair of disks, and the direct segment from start to goal;
* arc edges join consecutive tangent points on the same disk when the arc between them is free
  (not covered by another obstacle, not outside the bounds);
* Dijkstra (``scipy.sparse.csgraph``) finds the shortest path.

The graph holds every shortest path because a locally shortest path in this free space bends only
along the (convex) boundaries of grown obstacles; corners where two grown obstacles, or an obstacle and
the bounds, meet are convex corners of the free space and are never visited. The bounds never need
edges of their own: a segment between two points in the box stays in the box, and an arc that
leaves the box is split there and its outside part dropped.

Speed
-----
The candidate bitangents are O(n^2). They are built in vectorised chunks; candidates whose tangent
point lies on a covered part of its disk are dropped at once (each disk's free arcs are computed
first), and the rest are tested against the grown circles by marching from both ends through a
uniform bucket grid of the circles, one cell-sized sub-segment per step, so that a blocked segment is
usually rejected after testing a few nearby circles. Polygons are then tested exactly, only against
the segments that reach their bounding box. About 0.3 s for 300 random circles in a 100 x 100 world,
a few seconds for 1000 (see ``benchmarks/bench_oracle.py``).

Numerical tolerance
-------------------
Tangent segments and arcs touch obstacles exactly, so every collision test has a tolerance
``eps = tol * scale``, where ``scale`` is the larger of the bounds' diagonal and the largest absolute
bound coordinate and ``tol`` defaults to ``1e-10``: a segment is blocked by a grown disk only if it
passes closer than ``R - eps`` to the centre, by a grown polygon only if it comes closer than
``c - eps`` to it (with ``c <= eps`` only if it enters the polygon by more than ``eps``), and a point
is outside the bounds only if it is more than ``eps`` outside. Arcs use the matching angular
tolerance ``eps / R``. So the oracle may report a path that dips into an obstacle by at most ``eps``,
and it may miss a gap narrower than ``eps``.

Pieces
------
``OracleResult.pieces`` lists the exact path in order, as plain tuples:

* ``("line", p, q)``: the segment from point ``p`` to point ``q`` (tuples of two floats);
* ``("arc", center, radius, theta_start, theta_end)``: the arc of the circle ``(center, radius)``
  from angle ``theta_start`` to ``theta_end`` (radians); ``theta_end - theta_start`` is the signed
  sweep, positive counter-clockwise. ``radius`` is the *grown* radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from .errors import ScenarioError
from .world import Circle, Polygon, point_segment_distance, segments_intersect

__all__ = ["OracleResult", "shortest_path", "cached_shortest_path", "supports", "sample", "pieces_length"]

_TWO_PI = 2.0 * math.pi
#: spacing of the per-disk angle keys ``disk * _KEY + angle``; angles used live in [-1, 2 pi + 1]
_KEY = 16.0
#: number of disk pairs whose bitangents are built and checked at once (bounds the memory)
_PAIR_CHUNK = 50_000


# ------------------------------------------------------------------------------------------------
# result
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OracleResult:
    """The exact shortest path of a scenario, or why there is none.

    Attributes
    ----------
    status : str
        ``"solved"``, ``"unreachable"`` (start and goal lie in different components of the free
        space), ``"start_blocked"`` or ``"goal_blocked"`` (the point is within the clearance of an
        obstacle or outside the bounds).
    message : str
        One human-readable line on what happened.
    length : float
        Exact length of the shortest path; ``inf`` unless solved.
    pieces : tuple
        The exact path as ``("line", p, q)`` and ``("arc", center, radius, theta_start, theta_end)``
        tuples in path order (see the module docstring); empty unless solved.
    path : ndarray, shape (n, 2)
        Dense polyline from start to goal. Arcs are sampled with *circumscribed* polygons (vertices
        pushed out to ``radius / cos(step / 2)``), so the polyline stays outside the grown obstacles
        and its length is slightly above ``length``. Empty ``(0, 2)`` unless solved.
    n_nodes, n_edges : int
        Size of the tangent graph searched (nodes with an edge, plus start and goal; undirected
        edges).
    """

    status: str
    message: str
    length: float = math.inf
    pieces: tuple = ()
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    n_nodes: int = 0
    n_edges: int = 0

    @property
    def solved(self) -> bool:
        """Whether a path was found."""
        return self.status == "solved"


def supports(scenario) -> bool:
    """Whether the oracle can solve ``scenario``: every obstacle is a :class:`Circle` or :class:`Polygon`.

    Parameters
    ----------
    scenario : Scenario
        The problem.

    Returns
    -------
    bool
    """
    return all(isinstance(o, (Circle, Polygon)) for o in scenario.world.obstacles)


def pieces_length(pieces) -> float:
    """Exact length of a sequence of ``line`` and ``arc`` pieces.

    Parameters
    ----------
    pieces : sequence of tuple
        As in :attr:`OracleResult.pieces`.

    Returns
    -------
    float
    """
    total = 0.0
    for pc in pieces:
        if pc[0] == "line":
            total += math.hypot(pc[2][0] - pc[1][0], pc[2][1] - pc[1][1])
        else:
            total += pc[2] * abs(pc[4] - pc[3])
    return total


def _arc_polyline(center, radius, t0, t1, max_angle_step):
    """Circumscribed polyline of an arc, without its first point (the arc's start)."""
    sweep = t1 - t0
    n = max(1, int(math.ceil(abs(sweep) / max_angle_step)))
    dt = sweep / n
    ang = t0 + (np.arange(n) + 0.5) * dt
    # tangent lines at t0 + k dt and t0 + (k+1) dt meet at angle t0 + (k+1/2) dt, radius r / cos(dt/2)
    rr = radius / math.cos(0.5 * dt)
    pts = np.empty((n + 1, 2))
    pts[:n, 0] = center[0] + rr * np.cos(ang)
    pts[:n, 1] = center[1] + rr * np.sin(ang)
    pts[n] = (center[0] + radius * math.cos(t1), center[1] + radius * math.sin(t1))
    return pts


def sample(result: OracleResult, max_angle_step: float = 0.02, scenario=None) -> np.ndarray:
    """Dense polyline of an oracle path, arcs sampled with circumscribed polygons.

    Parameters
    ----------
    result : OracleResult
        A result of :func:`shortest_path`.
    max_angle_step : float, default 0.02
        Largest angle (radians) one polyline chord may span on an arc. The polyline's length exceeds
        the exact length by about ``step**2 / 12`` of the arcs' length; its vertices lie up to
        ``radius * step**2 / 8`` outside the arcs.
    scenario : Scenario, optional
        When given, arcs whose circumscribed chords would come closer than the clearance to an
        obstacle, or leave the bounds (possible only where an obstacle or a side of the bounds passes
        within that outward offset of the arc), are resampled with smaller steps (up to 5 times).

    Returns
    -------
    ndarray, shape (n, 2)
        From start to goal; ``(0, 2)`` when ``result`` is not solved.
    """
    if not result.solved or not result.pieces:
        return np.zeros((0, 2))
    if not (max_angle_step > 0):
        raise ValueError(f"max_angle_step: expected a number > 0, got {max_angle_step!r}")
    max_angle_step = min(float(max_angle_step), 0.5)

    steps = [max_angle_step] * len(result.pieces)
    for _ in range(6):
        chunks = [np.asarray(result.pieces[0][1] if result.pieces[0][0] == "line" else
                             _arc_start(result.pieces[0]), dtype=float)[None, :]]
        owners = []
        for k, pc in enumerate(result.pieces):
            if pc[0] == "line":
                pts = np.asarray(pc[2], dtype=float)[None, :]
            else:
                pts = _arc_polyline(pc[1], pc[2], pc[3], pc[4], steps[k])
            chunks.append(pts)
            owners.append(np.full(len(pts), k))
        path = np.concatenate(chunks)
        if scenario is None:
            return path
        owner = np.concatenate(owners)  # piece that each chord (path[i] -> path[i+1]) belongs to
        is_arc = np.array([pc[0] == "arc" for pc in result.pieces])[owner]
        world = scenario.world
        scale = max(world.size, max(abs(v) for v in world.bounds), 1e-300)
        slack = 1e-12 * scale
        bad = np.zeros(len(owner), dtype=bool)
        if np.any(is_arc):
            a, b = path[:-1][is_arc], path[1:][is_arc]
            clr = world.segment_clearance(a, b) if world.obstacles else np.full(len(a), np.inf)
            out = np.minimum(world.bounds_margin(a), world.bounds_margin(b))
            bad[is_arc] = (clr < scenario.clearance - slack) | (out < -slack)
        if not np.any(bad):
            return path
        for k in np.unique(owner[bad]):
            steps[k] *= 0.25
    return path


def _arc_start(pc):
    return (pc[1][0] + pc[2] * math.cos(pc[3]), pc[1][1] + pc[2] * math.sin(pc[3]))


# ------------------------------------------------------------------------------------------------
# geometry helpers
# ------------------------------------------------------------------------------------------------
def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _unit(theta):
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


class _Grid:
    """Uniform bucket grid over the bounds; each disk is listed in every cell its bounding box meets.

    Used to find the disks that may contain a point or cross a short sub-segment without testing
    all of them: a disk that contains a point ``p`` (inside the bounds) is listed in ``p``'s cell.
    """

    def __init__(self, bounds, centers, radii, h):
        self.x0, self.y0 = bounds[0], bounds[1]
        self.h = h
        self.nx = max(1, int(math.ceil((bounds[2] - bounds[0]) / h)))
        self.ny = max(1, int(math.ceil((bounds[3] - bounds[1]) / h)))
        n = len(radii)
        if n == 0:
            self.start = np.zeros(self.nx * self.ny + 1, dtype=np.int64)
            self.items = np.zeros(0, dtype=np.int64)
            return
        ix0, iy0 = self.cell_xy(centers - radii[:, None])
        ix1, iy1 = self.cell_xy(centers + radii[:, None])
        wx, wy = ix1 - ix0 + 1, iy1 - iy0 + 1
        cnt = wx * wy
        disk = np.repeat(np.arange(n), cnt)
        local = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        cx = ix0[disk] + local % wx[disk]
        cy = iy0[disk] + local // wx[disk]
        cell = cx * self.ny + cy
        order = np.argsort(cell, kind="stable")
        self.items = disk[order]
        self.start = np.searchsorted(cell[order], np.arange(self.nx * self.ny + 1))

    def cell_xy(self, pts):
        ix = np.clip(np.floor((pts[..., 0] - self.x0) / self.h), 0, self.nx - 1).astype(np.int64)
        iy = np.clip(np.floor((pts[..., 1] - self.y0) / self.h), 0, self.ny - 1).astype(np.int64)
        return ix, iy

    def gather(self, cells, owner):
        """Expand ``(owner, cell)`` pairs into ``(owner, disk)`` pairs for the disks of each cell."""
        s = self.start[cells]
        cnt = self.start[cells + 1] - s
        tot = int(cnt.sum())
        if tot == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        own = np.repeat(owner, cnt)
        pos = np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(s, cnt)
        return own, self.items[pos]


def _circle_segment_angles(o, r, a, b):
    """Angles on circles ``(o, r)`` where they meet segments ``[a, b]`` (pairs broadcast), flat arrays."""
    d = b - a
    f = a - o
    A = np.einsum("...i,...i->...", d, d)
    B = 2.0 * np.einsum("...i,...i->...", f, d)
    C = np.einsum("...i,...i->...", f, f) - r * r
    disc = B * B - 4.0 * A * C
    ok = (disc >= 0) & (A > 0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    out_idx, out_ang = [], []
    for sgn in (-1.0, 1.0):
        t = (-B + sgn * sq) / np.where(A > 0, 2.0 * A, 1.0)
        m = ok & (t >= -1e-12) & (t <= 1 + 1e-12)
        p = a + t[..., None] * d - o
        out_idx.append(np.nonzero(m))
        out_ang.append(np.arctan2(p[..., 1], p[..., 0])[m])
    return out_idx, out_ang


# ------------------------------------------------------------------------------------------------
# the problem, prepared
# ------------------------------------------------------------------------------------------------
class _Problem:
    """Grown obstacles, disks and the acceleration structures of one scenario."""

    def __init__(self, scenario, tol):
        world = scenario.world
        self.bounds = tuple(float(v) for v in world.bounds)
        x0, y0, x1, y1 = self.bounds
        self.scale = max(math.hypot(x1 - x0, y1 - y0), max(abs(v) for v in self.bounds))
        self.eps = tol * self.scale
        c = float(scenario.clearance)
        self.c = c
        # a clearance below the tolerance is treated as zero: polygon corners become points
        self.cp = c if c > self.eps else 0.0
        circ = world.circles
        centers = [circ[:, :2]]
        radii = [circ[:, 2] + c]
        owner = [np.full(len(circ), -1)]
        self.polys = []  # (vertices ccw (k,2), bbox grown (4,))
        for pi, poly in enumerate(world.polygons):
            v = np.asarray(poly.vertices, dtype=float)
            if np.sum(_cross(v, np.roll(v, -1, axis=0))) < 0:
                v = v[::-1].copy()
            e_in = v - np.roll(v, 1, axis=0)
            e_out = np.roll(v, -1, axis=0) - v
            turn = _cross(e_in, e_out)
            convex = turn > 1e-14 * np.linalg.norm(e_in, axis=1) * np.linalg.norm(e_out, axis=1)
            lo, hi = v.min(axis=0) - self.cp - self.eps, v.max(axis=0) + self.cp + self.eps
            self.polys.append((v, np.concatenate([lo, hi]), poly))
            centers.append(v[convex])
            radii.append(np.full(int(convex.sum()), self.cp))
            owner.append(np.full(int(convex.sum()), pi))
        self.C = np.concatenate(centers).reshape(-1, 2)
        self.R = np.concatenate(radii)
        self.owner = np.concatenate(owner).astype(np.int64)
        self.m = len(self.R)
        self.is_point = self.R <= self.eps
        self.R = np.where(self.is_point, 0.0, self.R)
        self.ncirc = len(circ)
        # grid over the circle disks only: polygons are tested exactly, separately
        Rc = self.R[: self.ncirc]
        w, hgt = x1 - x0, y1 - y0
        if self.ncirc:
            # about two disks per cell, and no cell much smaller than a disk: a sub-segment then
            # meets few cells, each listing few disks (measured best on random worlds)
            h = max(0.7 * math.sqrt(w * hgt / self.ncirc), float(np.median(Rc)), 1e-9 * self.scale)
        else:
            h = max(w, hgt)
        self.grid = _Grid(self.bounds, self.C[: self.ncirc], Rc, h)

    # -- point tests ------------------------------------------------------------------------
    def points_blocked(self, pts):
        """Whether each point is inside a grown obstacle (by more than eps) or outside the bounds."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        x0, y0, x1, y1 = self.bounds
        e = self.eps
        bad = (pts[:, 0] < x0 - e) | (pts[:, 0] > x1 + e) | (pts[:, 1] < y0 - e) | (pts[:, 1] > y1 + e)
        if self.ncirc and len(pts):
            ix, iy = self.grid.cell_xy(pts)
            own, disk = self.grid.gather(ix * self.grid.ny + iy, np.arange(len(pts)))
            d = np.linalg.norm(pts[own] - self.C[disk], axis=1)
            hit = d < self.R[disk] - e
            bad[own[hit]] = True
        for v, box, poly in self.polys:
            near = ~bad & np.all(pts >= box[:2], axis=1) & np.all(pts <= box[2:], axis=1)
            if np.any(near):
                sd = poly.signed_distance(pts[near])
                idx = np.nonzero(near)[0]
                bad[idx[sd < self.cp - e]] = True
        return bad

    # -- free arcs --------------------------------------------------------------------------
    def build_arc_runs(self):
        """Blocked angular runs of every positive-radius disk, as sorted key arrays.

        Each disk's circle is split at every angle where it may cross an obstacle boundary (other
        disks, offset polygon edges, the sides of the bounds, and for a polygon's vertex disk the two
        edge normals that bound the exposed part); the midpoint of every piece is tested, and runs of
        blocked pieces are shrunk by the angular tolerance ``eps / R`` (kept whole at angle 0 and 2 pi
        only where a run continues across the cut: the disk's first and last pieces are both blocked). Keys are ``disk * 16 + angle``.
        """
        pos = np.nonzero(~self.is_point)[0]
        idx_list, ang_list = [], []
        e = self.eps
        if len(pos):
            C, R = self.C[pos], self.R[pos]
            # disk-disk crossings
            if len(pos) > 1:
                tree = cKDTree(C)
                rmax = float(R.max())
                nb = tree.query_ball_point(C, R + rmax + e, return_sorted=False)
                lens = np.fromiter((len(x) for x in nb), dtype=np.int64, count=len(nb))
                I = np.repeat(np.arange(len(pos)), lens)
                J = np.fromiter((j for x in nb for j in x), dtype=np.int64, count=int(lens.sum()))
                keep = I != J
                I, J = I[keep], J[keep]
                dv = C[J] - C[I]
                d = np.linalg.norm(dv, axis=1)
                m = (d < R[I] + R[J]) & (d > np.abs(R[I] - R[J])) & (d > 0)
                I, J, dv, d = I[m], J[m], dv[m], d[m]
                phi = np.arctan2(dv[:, 1], dv[:, 0])
                ca = np.clip((R[I] ** 2 + d ** 2 - R[J] ** 2) / (2 * R[I] * d), -1.0, 1.0)
                al = np.arccos(ca)
                idx_list += [I, I]
                ang_list += [phi - al, phi + al]
            # the sides of the bounds
            x0, y0, x1, y1 = self.bounds
            for k, val in ((0, x0), (0, x1), (1, y0), (1, y1)):
                q = (val - C[:, k]) / R
                m = np.abs(q) <= 1
                base = np.arccos(np.clip(q[m], -1, 1)) if k == 0 else np.arcsin(np.clip(q[m], -1, 1))
                ii = np.nonzero(m)[0]
                if k == 0:
                    idx_list += [ii, ii]
                    ang_list += [base, -base]
                else:
                    idx_list += [ii, ii]
                    ang_list += [base, math.pi - base]
            # polygons: crossings with the (offset) edges; own vertex disks: the edge normals
            for pi, (v, box, poly) in enumerate(self.polys):
                near = np.all(C + R[:, None] >= box[:2], axis=1) & np.all(C - R[:, None] <= box[2:], axis=1)
                ii = np.nonzero(near)[0]
                if len(ii) == 0:
                    continue
                a, b = v, np.roll(v, -1, axis=0)
                ed = b - a
                nrm = np.stack([ed[:, 1], -ed[:, 0]], axis=1) / np.linalg.norm(ed, axis=1)[:, None]  # outward (ccw)
                if self.cp > 0:
                    sa = np.concatenate([a + self.cp * nrm, a - self.cp * nrm])
                    sb = np.concatenate([b + self.cp * nrm, b - self.cp * nrm])
                else:
                    sa, sb = a, b
                (w1, w2), (g1, g2) = _circle_segment_angles(
                    C[ii][:, None, :], R[ii][:, None], sa[None], sb[None]
                )
                idx_list += [ii[w1[0]], ii[w2[0]]]
                ang_list += [g1, g2]
                own = np.nonzero(self.owner[pos] == pi)[0]
                if len(own):
                    # which vertex each own disk sits on, and the normals of its two edges
                    vid = np.argmin(np.linalg.norm(C[own][:, None, :] - v[None], axis=2), axis=1)
                    n_out = nrm[vid]
                    n_in = nrm[(vid - 1) % len(v)]
                    idx_list += [own, own]
                    ang_list += [np.arctan2(n_out[:, 1], n_out[:, 0]), np.arctan2(n_in[:, 1], n_in[:, 0])]
        npos = len(pos)
        # always cut at 0 and 2 pi so that no piece wraps
        idx_list += [np.arange(npos), np.arange(npos)]
        ang_list += [np.zeros(npos), np.full(npos, _TWO_PI)]
        idx = np.concatenate(idx_list).astype(np.int64)
        ang = np.concatenate(ang_list)
        isend = ang == _TWO_PI
        ang = np.where(isend, _TWO_PI, np.mod(ang, _TWO_PI))
        order = np.lexsort((ang, idx))
        idx, ang = idx[order], ang[order]
        # pieces between consecutive cuts of the same disk
        same = idx[1:] == idx[:-1]
        pa, pb, pd = ang[:-1][same], ang[1:][same], idx[:-1][same]
        mid = 0.5 * (pa + pb)
        disk = pos[pd]
        mpts = self.C[disk] + self.R[disk][:, None] * _unit(mid)
        blocked = self.points_blocked(mpts) & (pb > pa)
        # zero-length pieces inherit nothing: they neither start nor end runs
        nonzero = pb > pa
        pa, pb, pd, blocked, disk = pa[nonzero], pb[nonzero], pd[nonzero], blocked[nonzero], disk[nonzero]
        prev_b = np.concatenate([[False], blocked[:-1] & (pd[1:] == pd[:-1])])
        next_b = np.concatenate([blocked[1:] & (pd[1:] == pd[:-1]), [False]])
        run_s = blocked & ~prev_b
        run_e = blocked & ~next_b
        tol_ang = np.minimum(e / np.maximum(self.R[disk], 1e-300), 0.1)
        # a run is kept whole at angle 0 (2 pi) only where it really continues across the cut, i.e.
        # the disk's last (first) piece is blocked too. A run that merely *starts* at 0 or *ends*
        # at 2 pi is shrunk like any other: on an axis-aligned polygon the edge normal at angle 0
        # bounds the exposed arc of a vertex disk, and the tangent point there (a segment along a
        # vertical grown edge) must stay valid.
        first_b = np.zeros(npos, dtype=bool)
        last_b = np.zeros(npos, dtype=bool)
        at0 = pa <= 0.0
        at2pi = pb >= _TWO_PI
        first_b[pd[at0]] = blocked[at0]
        last_b[pd[at2pi]] = blocked[at2pi]
        s = np.where((pa[run_s] <= 0.0) & last_b[pd[run_s]], -1.0, pa[run_s] + tol_ang[run_s])
        en = np.where((pb[run_e] >= _TWO_PI) & first_b[pd[run_e]], _TWO_PI + 1.0, pb[run_e] - tol_ang[run_e])
        d_s = disk[run_s]
        keep = s < en
        self.run_start = np.sort(d_s[keep] * _KEY + s[keep])
        self.run_end = np.sort(d_s[keep] * _KEY + en[keep])

    def angle_valid(self, disk, theta):
        """Whether points at angle ``theta`` (in [0, 2 pi)) on positive-radius disks are free."""
        key = disk * _KEY + theta
        ns = np.searchsorted(self.run_start, key, side="left")
        ne = np.searchsorted(self.run_end, key, side="right")
        return ns <= ne

    def arcs_free(self, disk, ta, tb, wrap):
        """Whether the ccw arc from ``ta`` to ``tb`` is free (``wrap``: from ``ta`` through 2 pi to ``tb``)."""
        base = disk * _KEY
        lo = np.searchsorted(self.run_start, base + ta, side="right")
        hi = np.searchsorted(self.run_start, base + tb, side="left")
        inner = hi - lo
        # wrapped: starts in (ta, end of disk] plus starts in [start of disk, tb)
        w1 = np.searchsorted(self.run_start, base + 7.5, side="left") - lo
        w2 = hi - np.searchsorted(self.run_start, base - 1.5, side="left")
        count = np.where(wrap, w1 + w2, inner)
        return count == 0

    # -- segment tests ----------------------------------------------------------------------
    def segments_free(self, A, B):
        """Whether each segment ``[A, B]`` keeps out of every grown obstacle (ends assumed free)."""
        n = len(A)
        alive = np.ones(n, dtype=bool)
        if n == 0:
            return alive
        e = self.eps
        if self.ncirc:
            g = self.grid
            D = B - A
            L = np.sqrt(np.einsum("ij,ij->i", D, D))
            # one row per segment and per disk, so that each pair test gathers two contiguous rows
            seg_rows = np.column_stack([A, D / np.maximum(L, 1e-300)[:, None], L])
            thr = self.R[: self.ncirc] - e
            disk_rows = np.column_stack([self.C[: self.ncirc], np.where(thr > 0, thr, 0.0) ** 2])
            ns = np.floor(L / g.h).astype(np.int64) + 1  # sub-segments shorter than a cell
            corner = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
            cur = np.arange(n)
            k = 0
            # march from both ends at once: sub-segment k from A and sub-segment ns-1-k from B, so
            # that a blocked segment is usually found after a few short steps
            while True:
                cur = cur[2 * k < ns[cur]]
                if not len(cur):
                    break
                nsc = ns[cur]
                kb = nsc - 1 - k
                two = kb > k  # the B-end sub-segment differs from the A-end one
                owner = np.concatenate([np.arange(len(cur)), np.nonzero(two)[0]])
                kk = np.concatenate([np.full(len(cur), k), kb[two]])
                nn = nsc[owner]
                a, d = A[cur][owner], D[cur][owner]
                p0 = a + (kk / nn)[:, None] * d
                p1 = a + ((kk + 1) / nn)[:, None] * d
                ix0, iy0 = g.cell_xy(np.minimum(p0, p1))
                ix1, iy1 = g.cell_xy(np.maximum(p0, p1))
                cx = ix0[:, None] + corner[:, 0]
                cy = iy0[:, None] + corner[:, 1]
                ok = (cx <= ix1[:, None]) & (cy <= iy1[:, None])
                rows, cols = np.nonzero(ok)
                own, disk = g.gather(cx[rows, cols] * g.ny + cy[rows, cols], owner[rows])
                if len(own):
                    seg = cur[own]
                    sr = seg_rows[seg]
                    dr = disk_rows[disk]
                    wx = dr[:, 0] - sr[:, 0]
                    wy = dr[:, 1] - sr[:, 1]
                    t = np.clip(wx * sr[:, 2] + wy * sr[:, 3], 0.0, sr[:, 4])
                    qx = wx - t * sr[:, 2]
                    qy = wy - t * sr[:, 3]
                    alive[seg[qx * qx + qy * qy < dr[:, 2]]] = False
                cur = cur[alive[cur]]
                k += 1
        for v, box, poly in self.polys:
            lo = np.minimum(A, B)
            hi = np.maximum(A, B)
            cand = alive & np.all(hi >= box[:2], axis=1) & np.all(lo <= box[2:], axis=1)
            ii = np.nonzero(cand)[0]
            if len(ii):
                blocked = self._polygon_blocks(v, poly, A[ii], B[ii])
                alive[ii[blocked]] = False
        return alive

    def _polygon_blocks(self, v, poly, A, B):
        """Whether segments ``[A, B]`` enter polygon ``v`` grown by ``cp`` (by more than eps)."""
        e = self.eps
        va, vb = v[None], np.roll(v, -1, axis=0)[None]
        a, b = A[:, None, :], B[:, None, :]
        if self.cp > 0:
            dist = np.minimum(
                np.minimum(point_segment_distance(a, va, vb), point_segment_distance(b, va, vb)),
                np.minimum(point_segment_distance(va, a, b), point_segment_distance(vb, a, b)),
            )
            dist = np.where(segments_intersect(a, b, va, vb), 0.0, dist).min(axis=1)
            # no edge within reach: the segment is wholly inside or wholly outside the polygon
            return (dist < self.cp - e) | poly.contains(A)
        # clearance zero: proper crossings of an edge (beyond eps on both sides) ...
        ab = b - a
        Lab = np.maximum(np.linalg.norm(ab, axis=-1), 1e-300)
        vw = vb - va
        Lvw = np.linalg.norm(vw, axis=-1)
        d1 = _cross(ab, va - a) / Lab
        d2 = _cross(ab, vb - a) / Lab
        d3 = _cross(vw, a - va) / Lvw
        d4 = _cross(vw, b - va) / Lvw
        proper = (((d1 < -e) & (d2 > e)) | ((d1 > e) & (d2 < -e))) & (((d3 < -e) & (d4 > e)) | ((d3 > e) & (d4 < -e)))
        blocked = proper.any(axis=1)
        # ... or a piece between touching points lying inside the polygon
        t = np.einsum("sij,sij->si", va - a, ab) / np.maximum(Lab ** 2, 1e-300)
        touch = (point_segment_distance(va, a, b) <= e) & (t > 0) & (t < 1)
        rest = ~blocked
        simple = rest & ~touch.any(axis=1)
        if np.any(simple):
            mid = 0.5 * (A[simple] + B[simple])
            inside = poly.contains(mid) & (poly.boundary_distance(mid) > e)
            blocked[np.nonzero(simple)[0][inside]] = True
        multi = np.nonzero(rest & touch.any(axis=1))[0]
        if len(multi):
            tt = np.where(touch[multi], t[multi], np.nan)
            tt = np.concatenate([np.zeros((len(multi), 1)), tt, np.ones((len(multi), 1))], axis=1)
            tt = np.sort(tt, axis=1)  # nan last
            tm = 0.5 * (tt[:, 1:] + tt[:, :-1])
            ok = np.isfinite(tm) & (tt[:, 1:] - tt[:, :-1] > 0)
            rows, cols = np.nonzero(ok)
            pts = A[multi][rows] + tm[rows, cols][:, None] * (B[multi][rows] - A[multi][rows])
            inside = poly.contains(pts) & (poly.boundary_distance(pts) > e)
            blocked[multi[np.unique(rows[inside])]] = True
        return blocked


# ------------------------------------------------------------------------------------------------
# tangents
# ------------------------------------------------------------------------------------------------
def _point_tangents(P, C, R, disks):
    """Tangent segments from point ``P`` to disks (indices ``disks``): (Q, disk, theta)."""
    Cd, Rd = C[disks], R[disks]
    v = P - Cd
    d = np.linalg.norm(v, axis=1)
    phi = np.arctan2(v[:, 1], v[:, 0])
    ok = d > 0
    al = np.arccos(np.clip(Rd / np.where(ok, d, 1.0), 0.0, 1.0))
    pt = Rd == 0
    qs, ds, ts = [], [], []
    for sgn in (1.0, -1.0):
        m = ok if sgn > 0 else ok & ~pt  # a point-disk has one tangent, to itself
        th = np.mod(phi[m] + sgn * al[m], _TWO_PI)
        qs.append(Cd[m] + Rd[m][:, None] * _unit(th))
        ds.append(disks[m])
        ts.append(th)
    return np.concatenate(qs), np.concatenate(ds), np.concatenate(ts)


def _bitangents(C, R, I, J):
    """Outer and inner bitangents of disk pairs ``(I, J)``: (P, Q, dI, dJ, thI, thJ)."""
    dv = C[J] - C[I]
    d = np.linalg.norm(dv, axis=1)
    phi = np.arctan2(dv[:, 1], dv[:, 0])
    RI, RJ = R[I], R[J]
    both_pt = (RI == 0) & (RJ == 0)
    any_pt = (RI == 0) | (RJ == 0)
    out = []
    outer_ok = d > np.abs(RI - RJ)
    bo = np.arccos(np.clip((RI - RJ) / np.where(d > 0, d, 1.0), -1.0, 1.0))
    inner_ok = d > RI + RJ
    bi = np.arccos(np.clip((RI + RJ) / np.where(d > 0, d, 1.0), -1.0, 1.0))
    for sgn in (1.0, -1.0):
        # outer: the same normal at both ends; a pair of points needs only one segment
        m = outer_ok & ~(both_pt & (sgn < 0))
        th = phi[m] + sgn * bo[m]
        out.append((I[m], J[m], th, th))
    for sgn in (1.0, -1.0):
        # inner: opposite normals; with a point-disk they coincide with the outer ones
        m = inner_ok & ~any_pt
        th = phi[m] + sgn * bi[m]
        out.append((I[m], J[m], th, th + math.pi))
    dI = np.concatenate([o[0] for o in out])
    dJ = np.concatenate([o[1] for o in out])
    tI = np.mod(np.concatenate([o[2] for o in out]), _TWO_PI)
    tJ = np.mod(np.concatenate([o[3] for o in out]), _TWO_PI)
    P = C[dI] + R[dI][:, None] * _unit(tI)
    Q = C[dJ] + R[dJ][:, None] * _unit(tJ)
    return P, Q, dI, dJ, tI, tJ


# ------------------------------------------------------------------------------------------------
# the oracle
# ------------------------------------------------------------------------------------------------
def shortest_path(scenario, *, tol: float = 1e-10, max_angle_step: float = 0.02) -> OracleResult:
    """Exact shortest collision-free path of a scenario with circle and polygon obstacles.

    Parameters
    ----------
    scenario : Scenario
        The problem; ``clearance`` grows every obstacle, ``max_curvature`` is ignored (the oracle's
        path is the unconstrained lower bound).
    tol : float, default 1e-10
        Relative collision tolerance; the absolute one is ``tol`` times the bounds' scale (see the
        module docstring).
    max_angle_step : float, default 0.02
        Angular step of the dense ``path`` polyline on arcs (see :func:`sample`).

    Returns
    -------
    OracleResult

    Raises
    ------
    ScenarioError
        If an obstacle is neither a circle nor a polygon (see :func:`supports`).
    """
    for k, o in enumerate(scenario.world.obstacles):
        if not isinstance(o, (Circle, Polygon)):
            raise ScenarioError(f"obstacles[{k}]", "a circle or polygon (the oracle supports no other obstacle)",
                                type(o).__name__)
    prob = _Problem(scenario, tol)
    S = np.asarray(scenario.start, dtype=float)
    G = np.asarray(scenario.goal, dtype=float)
    sb, gb = prob.points_blocked(np.stack([S, G]))
    if sb:
        return OracleResult("start_blocked", f"start {tuple(S)} is within clearance {prob.c:g} of an obstacle "
                            "or outside the bounds")
    if gb:
        return OracleResult("goal_blocked", f"goal {tuple(G)} is within clearance {prob.c:g} of an obstacle "
                            "or outside the bounds")

    C, R, m = prob.C, prob.R, prob.m
    prob.build_arc_runs()
    # validity of every disk's tangent points: positive-radius disks by angle, point-disks by position
    point_ok = np.ones(m, dtype=bool)
    if np.any(prob.is_point):
        point_ok[prob.is_point] = ~prob.points_blocked(C[prob.is_point])

    def ends_valid(disk, theta):
        ok = np.empty(len(disk), dtype=bool)
        pt = prob.is_point[disk]
        ok[pt] = point_ok[disk[pt]]
        ok[~pt] = prob.angle_valid(disk[~pt], theta[~pt])
        return ok

    # candidate segments, as (P, Q, endpoint disk or -1 start / -2 goal, angles); checked in chunks
    seg_P, seg_Q, seg_dp, seg_dq, seg_tp, seg_tq = [], [], [], [], [], []

    def check(P, Q, dp, dq, tp, tq):
        ok = np.ones(len(P), dtype=bool)
        mp, mq = dp >= 0, dq >= 0
        ok[mp] &= ends_valid(dp[mp], tp[mp])
        ok[mq] &= ends_valid(dq[mq], tq[mq])
        ii = np.nonzero(ok)[0]
        free = prob.segments_free(P[ii], Q[ii])
        ii = ii[free]
        for lst, arr in zip((seg_P, seg_Q, seg_dp, seg_dq, seg_tp, seg_tq), (P, Q, dp, dq, tp, tq)):
            lst.append(arr[ii])

    all_disks = np.arange(m)
    # direct segment and tangents from start and goal
    check(S[None], G[None], np.array([-1]), np.array([-2]), np.zeros(1), np.zeros(1))
    for P0, lab in ((S, -1), (G, -2)):
        if m:
            Qt, dt, tt = _point_tangents(P0, C, R, all_disks)
            n = len(Qt)
            check(np.repeat(P0[None], n, axis=0), Qt, np.full(n, lab), dt, np.zeros(n), tt)
    # bitangents, pair chunk by pair chunk; disks with no free point at all are skipped
    # disks with no free point at all are skipped: a positive-radius disk is wholly covered when a
    # single blocked run goes from its first piece (start key -1) to its last (end key 2 pi + 1)
    usable = point_ok.copy()
    pk = np.nonzero(~prob.is_point)[0]
    if len(pk) and len(prob.run_start):
        j = np.minimum(np.searchsorted(prob.run_start, pk * _KEY - 1.0 - 1e-9), len(prob.run_start) - 1)
        covered = (np.abs(prob.run_start[j] - (pk * _KEY - 1.0)) < 1e-9) & (
            np.abs(prob.run_end[j] - (pk * _KEY + _TWO_PI + 1.0)) < 1e-9)
        usable[pk] = ~covered
    ids = np.nonzero(usable)[0]
    if len(ids) > 1:
        iu, ju = np.triu_indices(len(ids), k=1)
        for s0 in range(0, len(iu), _PAIR_CHUNK):
            I = ids[iu[s0:s0 + _PAIR_CHUNK]]
            J = ids[ju[s0:s0 + _PAIR_CHUNK]]
            P, Q, dI, dJ, tI, tJ = _bitangents(C, R, I, J)
            check(P, Q, dI, dJ, tI, tJ)

    P = np.concatenate(seg_P)
    Q = np.concatenate(seg_Q)
    dp = np.concatenate(seg_dp)
    dq = np.concatenate(seg_dq)
    tp = np.concatenate(seg_tp)
    tq = np.concatenate(seg_tq)
    ns = len(P)

    # nodes: 0 start, 1 goal, 2 + k the point-disk k, then one node per segment end on a real disk
    def node_ids(d, base):
        out = np.empty(len(d), dtype=np.int64)
        out[d == -1] = 0
        out[d == -2] = 1
        isd = d >= 0
        pt = np.zeros(len(d), dtype=bool)
        pt[isd] = prob.is_point[d[isd]]
        out[pt] = 2 + d[pt]
        real = isd & ~pt
        out[real] = base + np.arange(len(d))[real]
        return out, real

    base_p = 2 + m
    base_q = base_p + ns
    u_p, real_p = node_ids(dp, base_p)
    u_q, real_q = node_ids(dq, base_q)
    n_total = base_q + ns
    xy = np.zeros((n_total, 2))
    xy[0], xy[1] = S, G
    xy[2:2 + m] = C
    xy[u_p] = P
    xy[u_q] = Q
    node_disk = np.full(n_total, -1, dtype=np.int64)
    node_theta = np.zeros(n_total)
    node_disk[u_p[real_p]], node_theta[u_p[real_p]] = dp[real_p], tp[real_p]
    node_disk[u_q[real_q]], node_theta[u_q[real_q]] = dq[real_q], tq[real_q]

    eu = [u_p]
    ev = [u_q]
    ew = [np.linalg.norm(Q - P, axis=1)]
    earc = [np.full(ns, -1, dtype=np.int64)]  # disk of an arc edge, -1 for a line
    esweep = [np.zeros(ns)]

    # arcs between consecutive tangent points of each disk
    rn = np.concatenate([u_p[real_p], u_q[real_q]])
    if len(rn):
        rd, rt = node_disk[rn], node_theta[rn]
        order = np.lexsort((rt, rd))
        rn, rd, rt = rn[order], rd[order], rt[order]
        same = rd[1:] == rd[:-1]
        a, b = np.nonzero(same)[0], np.nonzero(same)[0] + 1
        first = np.concatenate([[True], ~same])
        last = np.concatenate([~same, [True]])
        fi, li = np.nonzero(first)[0], np.nonzero(last)[0]
        multi = li > fi
        fi, li = fi[multi], li[multi]
        A_ = np.concatenate([a, li])
        B_ = np.concatenate([b, fi])
        wrap = np.concatenate([np.zeros(len(a), bool), np.ones(len(li), bool)])
        dsk = rd[A_]
        ta, tb = rt[A_], rt[B_]
        free = prob.arcs_free(dsk, ta, tb, wrap)
        sweep = np.where(wrap, tb + _TWO_PI - ta, tb - ta)
        A_, B_, dsk, sweep = A_[free], B_[free], dsk[free], sweep[free]
        eu.append(rn[A_])
        ev.append(rn[B_])
        ew.append(R[dsk] * sweep)
        earc.append(dsk)
        esweep.append(sweep)

    eu = np.concatenate(eu)
    ev = np.concatenate(ev)
    ew = np.concatenate(ew)
    earc = np.concatenate(earc)
    esweep = np.concatenate(esweep)
    # both directions; a reversed arc sweeps backwards
    U = np.concatenate([eu, ev])
    V = np.concatenate([ev, eu])
    W = np.concatenate([ew, ew])
    EID = np.concatenate([np.arange(len(eu)), np.arange(len(eu))])
    DIR = np.concatenate([np.ones(len(eu)), -np.ones(len(eu))])
    keep = U != V
    U, V, W, EID, DIR = U[keep], V[keep], W[keep], EID[keep], DIR[keep]
    # duplicates would be summed by the sparse matrix: keep the shortest edge of each (u, v)
    order = np.lexsort((W, V, U))
    U, V, W, EID, DIR = U[order], V[order], W[order], EID[order], DIR[order]
    firsts = np.concatenate([[True], (U[1:] != U[:-1]) | (V[1:] != V[:-1])])
    U, V, W, EID, DIR = U[firsts], V[firsts], W[firsts], EID[firsts], DIR[firsts]
    used = np.zeros(n_total, dtype=bool)
    used[U] = True
    used[:2] = True
    n_nodes = int(used.sum())
    n_edges = int(len(U) // 2)
    graph = csr_matrix((np.maximum(W, 1e-300), (U, V)), shape=(n_total, n_total))
    dist, pred = dijkstra(graph, directed=True, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return OracleResult("unreachable", "the goal is not reachable from the start: the grown obstacles "
                            "and the bounds separate them", n_nodes=n_nodes, n_edges=n_edges)
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(pred[chain[-1]]))
    chain = chain[::-1]
    keys = U * n_total + V
    pieces = []
    for x, y in zip(chain[:-1], chain[1:]):
        k = int(np.searchsorted(keys, x * n_total + y))
        e_id, direction = EID[k], DIR[k]
        dsk = earc[e_id]
        if dsk < 0:
            p, q = xy[x], xy[y]
            if np.any(p != q):
                pieces.append(("line", (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))))
            continue
        t0 = node_theta[x]
        sw = float(esweep[e_id] * direction)
        cen = (float(C[dsk, 0]), float(C[dsk, 1]))
        if pieces and pieces[-1][0] == "arc" and pieces[-1][1] == cen and pieces[-1][2] == float(R[dsk]) \
                and (pieces[-1][4] - pieces[-1][3]) * sw > 0:
            # a node in the middle of a turn: merge the two arcs into one
            prev = pieces.pop()
            pieces.append(("arc", cen, float(R[dsk]), prev[3], prev[4] + sw))
        else:
            pieces.append(("arc", cen, float(R[dsk]), float(t0), float(t0) + sw))
    pieces = tuple(pieces)
    length = pieces_length(pieces)
    res = OracleResult("solved", f"shortest path of length {length:.9g} in {len(pieces)} pieces, found on a "
                       f"tangent graph of {n_nodes} nodes and {n_edges} edges", length, pieces,
                       np.zeros((0, 2)), n_nodes, n_edges)
    path = sample(res, max_angle_step, scenario)
    if not pieces:
        path = np.stack([S, G])
    object.__setattr__(res, "path", path)
    return res


@lru_cache(maxsize=32)
def cached_shortest_path(scenario) -> OracleResult:
    """:func:`shortest_path` with default settings, cached per scenario (scenarios are immutable).

    ``plan()`` (for the optimality gap) and the hybrid method's fallback share it, so a plan never
    solves the same oracle twice.
    """
    return shortest_path(scenario)
