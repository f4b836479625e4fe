"""One scenario prepared for the oracle: grown disks, polygons, free arcs and collision tests."""

from __future__ import annotations

import math
import threading
from functools import lru_cache

import numpy as np

from ...world import point_segment_distance, segments_intersect
from . import reach
from .blocked_arcs import ArcRuns
from .geometry import _KEY, _DiskBuckets, _cross, box_pairs
from .polygon_pass import PolygonPass

#: with at most this many circles, and at most ``DENSE_PAIRS`` (query, circle) pairs, the point and
#: segment tests take the circles listed in the cells of each query from one (queries, circles)
#: mask (:meth:`.geometry._DiskBuckets.listed`) instead of gathering the cells' lists: the same
#: pairs, the same arithmetic, far fewer numpy calls (larger batches are cheaper gathered)
DENSE = 32
DENSE_PAIRS = 8192
#: :meth:`_Problem.ends_valid_on` looks keys up among a batch's own runs from this many keys and
#: this many runs built (below, the few more array operations cost more than the shorter searches save)
SUBSET_KEYS = 2048
SUBSET_RUNS = 1024

# ------------------------------------------------------------------------------------------------
# the problem, prepared
# ------------------------------------------------------------------------------------------------
class _Problem:
    """Grown obstacles, disks and the acceleration structures of one world at one clearance."""

    def __init__(self, world, clearance, tol):
        self.bounds = tuple(float(v) for v in world.bounds)
        x0, y0, x1, y1 = self.bounds
        self.scale = max(math.hypot(x1 - x0, y1 - y0), max(abs(v) for v in self.bounds))
        self.eps = tol * self.scale
        c = float(clearance)
        self.c = c
        # a clearance below the tolerance is treated as zero: polygon corners become points
        self.cp = c if c > self.eps else 0.0
        circ = world.circles
        centers = [circ[:, :2]]
        radii = [circ[:, 2] + c]
        owner = [np.full(len(circ), -1)]
        self.polys = []  # (vertices ccw (k,2), bbox grown (4,), Polygon; None for a grid's rectangle)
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
        # the world's polygons are tested by the polygon pass; the grids' rectangles after them in
        # ``polys`` (for the blocked arcs) by their own box tests
        self.poly_pass = PolygonPass(self.bounds, world.polygon_table, tuple(self.polys), self.cp, self.eps)
        self._world_polygons = world.polygon_table
        self.grid_cover = None
        if world.grids:
            # the grids as rectangles (counter-clockwise), nodes at the corners a path may touch
            # (:mod:`.grid_cover`), all at once
            from .grid_cover import GridCover

            cover = self.grid_cover = GridCover(world.grids, self.bounds, self.cp, self.eps)
            gv = cover.vertices
            base = len(self.polys)
            boxes = np.concatenate([cover.box_lo, cover.box_hi], axis=1)
            self.polys.extend((v, box, None) for v, box in zip(gv, boxes))
            centers.append(gv[cover.keep])
            radii.append(np.full(int(cover.keep.sum()), self.cp))
            owner.append(base + np.nonzero(cover.keep)[0])
        self.C = np.concatenate(centers).reshape(-1, 2)
        self.R = np.concatenate(radii)
        self.owner = np.concatenate(owner).astype(np.int64)
        self.m = len(self.R)
        self.is_point = self.R <= self.eps
        self.R = np.where(self.is_point, 0.0, self.R)
        self.has_points = bool(self.is_point.any())
        self.ncirc = len(circ)
        # grid over the circle disks only: polygons are tested exactly, separately
        Rc = self.R[: self.ncirc]
        w, hgt = x1 - x0, y1 - y0
        if self.ncirc:
            # about two disks per cell, and no cell much smaller than a disk: a sub-segment then
            # meets few cells, each listing few disks (measured best on random worlds)
            rs = np.sort(Rc).tolist()  # their median, as np.median computes it (at a sort's cost)
            k = self.ncirc // 2
            med = rs[k] if self.ncirc % 2 else (rs[k - 1] + rs[k]) / 2
            h = max(0.7 * math.sqrt(w * hgt / self.ncirc), med, 1e-9 * self.scale)
        else:
            h = max(w, hgt)
        self.buckets = _DiskBuckets(self.bounds, self.C[: self.ncirc], Rc, h)

    # -- point tests ------------------------------------------------------------------------
    def points_blocked(self, pts):
        """Whether each point is inside a grown obstacle (by more than eps) or outside the bounds."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        x0, y0, x1, y1 = self.bounds
        e = self.eps
        bad = (pts[:, 0] < x0 - e) | (pts[:, 0] > x1 + e) | (pts[:, 1] < y0 - e) | (pts[:, 1] > y1 + e)
        if self.ncirc and len(pts) and reach.use_compiled(self):
            from .compiled import points_in_circles

            points_in_circles(pts, self._grid_row(), *self.buckets.lists, self.C, self.R, e, bad)
        elif self.ncirc and len(pts):
            ix, iy = self.buckets.cell_xy(pts)
            if self.ncirc <= DENSE and len(pts) * self.ncirc <= DENSE_PAIRS:
                d = np.linalg.norm(pts[:, None, :] - self.C[None, : self.ncirc], axis=2)
                hit = self.buckets.listed(ix, iy, ix, iy) & (d < self.R[: self.ncirc] - e)
                bad |= hit.any(axis=1)
            else:
                own, disk = self.buckets.gather(ix * self.buckets.ny + iy, np.arange(len(pts)))
                d = np.linalg.norm(pts[own] - self.C[disk], axis=1)
                hit = d < self.R[disk] - e
                bad[own[hit]] = True
        if self.poly_pass.n and len(pts):
            # every (point, polygon) pair in a grown box at once; the world's polygon table gives
            # each pair Polygon.signed_distance's value, bit for bit
            box = self.poly_pass.box
            live = np.flatnonzero(~bad)
            q = pts[live]
            i, k = box_pairs(q, q, box[:2].T, box[2:].T)
            i = live[i]
            if len(i):
                sd = self._world_polygons.point_signed(pts[i], k)
                bad[i[sd < self.cp - e]] = True
        if self.grid_cover is not None and len(pts):
            live = np.flatnonzero(~bad)
            bad[live[self.grid_cover.points_blocked(pts[live])]] = True
        return bad

    # -- free arcs (see :mod:`.arcs`) --------------------------------------------------------
    def ensure_arcs(self, disks):
        """Build the blocked runs of ``disks`` (those not built yet)."""
        self.arcs.ensure(disks)

    def usable_of(self, disks):
        """Whether each disk of ``disks`` has a free tangent point at all (builds their runs)."""
        disks = np.asarray(disks, dtype=np.int64)
        self.arcs.ensure(disks)
        return np.where(self.is_point[disks], self.point_ok[disks], ~self.arcs.covered[disks])

    @property
    def usable(self):
        """:meth:`usable_of` for every disk (builds every disk's runs)."""
        return self.usable_of(np.arange(self.m))

    def arc_base(self, disk):
        """Key base of the blocked runs of ``disk`` (built): ``slot * 16``."""
        return self.arcs.slot[disk] * _KEY

    def angle_valid(self, disk, theta):
        """Whether points at angle ``theta`` (in [0, 2 pi)) on positive-radius disks are free."""
        self.arcs.ensure(disk)
        if reach.use_compiled(self):
            from .compiled_rows import angles_free

            out = np.empty(len(disk), dtype=bool)
            angles_free(self.run_start, self.run_end, self.arcs.first, self.arcs.slot, disk, theta, out)
            return out
        key = self.arcs.slot[disk] * _KEY + theta
        ns = np.searchsorted(self.run_start, key, side="left")
        ne = np.searchsorted(self.run_end, key, side="right")
        return ns <= ne

    def ends_valid(self, disk, theta):
        """Whether tangent points (disk, angle) are free: point-disks by position, others by angle."""
        if not self.has_points:
            return self.angle_valid(disk, theta)
        ok = np.empty(len(disk), dtype=bool)
        pt = self.is_point[disk]
        ok[pt] = self.point_ok[disk[pt]]
        ok[~pt] = self.angle_valid(disk[~pt], theta[~pt])
        return ok

    def ends_valid_on(self, disks, a, theta):
        """:meth:`ends_valid` of the angles ``theta`` on the disks ``disks[a]`` (``disks`` distinct, a
        table batch's): each key is looked up among the runs of ``disks`` alone, a few per disk
        instead of every built disk's. The answer is the same: the keys of a disk lie above every
        run of the disks built before it and below those of the disks built after it, so both
        counts of :meth:`angle_valid` drop by the same number of runs."""
        disks = np.asarray(disks, dtype=np.int64)
        self.arcs.ensure(disks)
        if len(a) < SUBSET_KEYS or len(self.run_start) < SUBSET_RUNS:
            return self.ends_valid(disks[a], theta)
        base = self.arcs.slot[disks] * _KEY  # (point-disks: slot -1, no runs in their range)
        starts, ends = self.runs_of(base)
        key = base[a] + theta
        ok = np.searchsorted(starts, key, side="left") <= np.searchsorted(ends, key, side="right")
        if self.has_points:
            pt = self.is_point[disks][a]
            ok[pt] = self.point_ok[disks[a[pt]]]
        return ok

    def runs_of(self, base):
        """The blocked runs ``(starts, ends)`` of the built disks with key bases ``base`` (sorted by
        key; all runs when those are a large share of them). A key of one of these disks falls on
        the same run of its disk among them as among all runs, and a lookup that finds no run of
        its disk at or before it finds none or another disk's, which ends below its disk's keys."""
        if reach.use_compiled(self):
            from .compiled_rows import runs_subset

            starts, ends, every = runs_subset(self.run_start, self.run_end, np.asarray(base, dtype=float))
            return (self.run_start, self.run_end) if every else (starts, ends)
        lo = np.searchsorted(self.run_start, base - 1.5, side="left")
        n = np.searchsorted(self.run_start, base + 7.5, side="left") - lo
        if 4 * int(n.sum()) >= len(self.run_start):
            return self.run_start, self.run_end
        order = np.argsort(lo, kind="stable")
        lo, n = lo[order], n[order]
        idx = np.arange(int(n.sum())) + np.repeat(lo - (np.cumsum(n) - n), n)
        return self.run_start[idx], self.run_end[idx]

    def arcs_free(self, disk, ta, tb, wrap):
        """Whether the ccw arc from ``ta`` to ``tb`` is free (``wrap``: from ``ta`` through 2 pi to ``tb``)."""
        self.arcs.ensure(disk)
        base = self.arcs.slot[disk] * _KEY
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
            g = self.buckets
            D = B - A
            L = np.sqrt(np.einsum("ij,ij->i", D, D))
            # one row per segment and per disk, so that each pair test gathers two contiguous rows
            seg_rows = np.column_stack([A, D / np.maximum(L, 1e-300)[:, None], L])
            thr = self.R[: self.ncirc] - e
            disk_rows = np.column_stack([self.C[: self.ncirc], np.where(thr > 0, thr, 0.0) ** 2])
            ns = np.floor(L / g.h).astype(np.int64) + 1  # sub-segments shorter than a cell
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
                self._subsegments_hit(A, D, ns, seg_rows, disk_rows, cur[owner], kk, alive)
                cur = cur[alive[cur]]
                k += 1
        self._polygon_pass(A, B, alive)
        return alive

    def _polygon_pass(self, A, B, alive):
        """Mark dead the live segments ``[A, B]`` that enter a grown polygon (box-screened)."""
        self.poly_pass.mark(A, B, alive)
        if self.grid_cover is not None:
            self.grid_cover.mark(A, B, alive)

    def segments_free_batch(self, A, B, ends_done=False, ends_only=False):
        """:meth:`segments_free` for small batches: the same disks, pair tests and polygon tests.

        Instead of marching one sub-segment per step (one round of array operations per step), the
        two end sub-segments of every segment are tested first and then all the other sub-segments
        of the survivors at once. The disks tested are those of the cells of the same sub-segments, so
        the answer is the same as :meth:`segments_free`'s. ``ends_only``: only the end sub-segments
        (a quick filter: a segment found blocked is blocked, one found free may not be; it never
        runs the polygon pass, which the full test that follows runs anyway);
        ``ends_done``: they were tested already (by an ``ends_only`` call) and found free.
        """
        n = len(A)
        alive = np.ones(n, dtype=bool)
        if n == 0 or (ends_only and not self.ncirc):
            return alive
        if self.ncirc and reach.use_compiled(self):
            from .compiled import segments_hit

            segments_hit(A, B, self._grid_row(), *self.buckets.lists, self._disk_rows(),
                         1 if ends_only else 2 if ends_done else 0, alive)
            if ends_only:
                return alive
        elif self.ncirc:
            g = self.buckets
            D = B - A
            L = np.sqrt(np.einsum("ij,ij->i", D, D))
            seg_rows = np.column_stack([A, D / np.maximum(L, 1e-300)[:, None], L])
            disk_rows = self._disk_rows()
            ns = np.floor(L / g.h).astype(np.int64) + 1
            # phase 1: the sub-segments at both ends
            if not ends_done:
                last = ns - 1
                two = last > 0
                owner = np.concatenate([np.arange(n), np.nonzero(two)[0]])
                kk = np.concatenate([np.zeros(n, dtype=np.int64), last[two]])
                self._subsegments_hit(A, D, ns, seg_rows, disk_rows, owner, kk, alive)
                if ends_only:
                    return alive
            # phase 2: every inner sub-segment of the survivors
            inner = np.nonzero(alive & (ns > 2))[0]
            if len(inner):
                cnt = ns[inner] - 2
                owner = np.repeat(inner, cnt)
                kk = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt) + 1
                self._subsegments_hit(A, D, ns, seg_rows, disk_rows, owner, kk, alive)
        self._polygon_pass(A, B, alive)
        return alive

    def _grid_row(self):
        """The circles' bucket grid for the compiled loops: ``(x0, y0, h, nx, ny)`` (built once)."""
        row = getattr(self, "_grid_row_cache", None)
        if row is None:
            g = self.buckets
            row = self._grid_row_cache = np.array([g.x0, g.y0, g.h, g.nx, g.ny], dtype=float)
        return row

    def _disk_rows(self):
        rows = getattr(self, "_disk_rows_cache", None)
        if rows is None:
            thr = self.R[: self.ncirc] - self.eps
            rows = self._disk_rows_cache = np.column_stack([self.C[: self.ncirc], np.where(thr > 0, thr, 0.0) ** 2])
        return rows

    def _subsegments_hit(self, A, D, ns, seg_rows, disk_rows, owner, kk, alive):
        """Mark dead the segments ``owner`` whose sub-segment ``kk`` (of ``ns``) meets a grown circle."""
        g = self.buckets
        nn = ns[owner]
        a, d = A[owner], D[owner]
        p0 = a + (kk / nn)[:, None] * d
        p1 = a + ((kk + 1) / nn)[:, None] * d
        ix0, iy0 = g.cell_xy(np.minimum(p0, p1))
        ix1, iy1 = g.cell_xy(np.maximum(p0, p1))
        if self.ncirc <= DENSE and len(owner) * self.ncirc <= DENSE_PAIRS:
            # the disks of the (up to 2 x 2) cells below, every pair tested at once
            sel = g.listed(ix0, iy0, np.minimum(ix1, ix0 + 1), np.minimum(iy1, iy0 + 1))
            sr = seg_rows[owner]
            wx = disk_rows[:, 0] - sr[:, 0:1]
            wy = disk_rows[:, 1] - sr[:, 1:2]
            t = np.clip(wx * sr[:, 2:3] + wy * sr[:, 3:4], 0.0, sr[:, 4:5])
            qx = wx - t * sr[:, 2:3]
            qy = wy - t * sr[:, 3:4]
            alive[owner[(sel & (qx * qx + qy * qy < disk_rows[:, 2])).any(axis=1)]] = False
            return
        corner = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
        cx = ix0[:, None] + corner[:, 0]
        cy = iy0[:, None] + corner[:, 1]
        ok = (cx <= ix1[:, None]) & (cy <= iy1[:, None])
        rows, cols = np.nonzero(ok)
        own, disk = g.gather(cx[rows, cols] * g.ny + cy[rows, cols], owner[rows])
        if len(own):
            sr = seg_rows[own]
            dr = disk_rows[disk]
            wx = dr[:, 0] - sr[:, 0]
            wy = dr[:, 1] - sr[:, 1]
            t = np.clip(wx * sr[:, 2] + wy * sr[:, 3], 0.0, sr[:, 4])
            qx = wx - t * sr[:, 2]
            qy = wy - t * sr[:, 3]
            alive[own[qx * qx + qy * qy < dr[:, 2]]] = False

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
# preparation shared by both solvers
# ------------------------------------------------------------------------------------------------
@lru_cache(maxsize=4)
def _shared(world, clearance, tol):
    """The problem of a world and clearance, kept for the next query on them (:func:`shared_problem`),
    with the lock its queries hold."""
    prob = _Problem(world, clearance, tol)
    prob.lock = threading.Lock()
    return prob


def shared_problem(scenario, tol):
    """The problem of ``scenario``'s world and clearance that later queries share (the last 4 are
    kept): its grid rectangles, bucket grids, every disk's blocked runs and the bitangents' answers
    and rows found so far (:mod:`.lazy`, :mod:`.tables`) are built once per world (they only ever
    grow, and no query changes them). A query passes it to :func:`prepare` and holds its ``lock``
    while it prepares and searches, so queries on one world in several threads take turns.
    :func:`hybridplan.search.oracle.clear_caches` forgets them."""
    check_obstacles(scenario)
    return _shared(scenario.world, float(scenario.clearance), tol)


def check_obstacles(scenario):
    """Raise :class:`~hybridplan.errors.ScenarioError` naming the first obstacle the oracle does not take."""
    from ...errors import ScenarioError
    from ...geometry.occupancy import OccupancyGrid
    from ...world import Circle, Polygon

    kinds = (Circle, Polygon, OccupancyGrid)
    if all(type(o) in kinds for o in scenario.world.obstacles):  # (the common case, without subclasses)
        return
    for k, o in enumerate(scenario.world.obstacles):
        if not isinstance(o, kinds):
            raise ScenarioError(f"obstacles[{k}]", "a circle, polygon or occupancy grid (the oracle supports no "
                                "other obstacle)", type(o).__name__)


def prepare(scenario, tol, problem=None):
    """Validate and prepare ``scenario``: ``(problem, start, goal)``, or an :class:`OracleResult`
    when the start or the goal is blocked.

    The problem depends on the world, the clearance and ``tol`` only: ``problem`` is one prepared
    already for them (:func:`shared_problem`, its lock held), else a new one is built.

    Besides the grown obstacles the problem then holds ``point_ok`` (whether each point-disk is
    free) and ``arcs`` (:class:`.blocked_arcs.ArcRuns`: the disks' blocked runs, built on demand; query them
    with :meth:`_Problem.ends_valid`, :meth:`_Problem.arcs_free` and :meth:`_Problem.usable_of`).
    """
    from .result import OracleResult

    if problem is None:  # (a shared problem's world was checked when it was asked for)
        check_obstacles(scenario)
    prob = problem if problem is not None else _Problem(scenario.world, float(scenario.clearance), tol)
    S = np.asarray(scenario.start, dtype=float)
    G = np.asarray(scenario.goal, dtype=float)
    sb, gb = prob.points_blocked(np.stack([S, G]))
    if sb:
        return OracleResult("start_blocked", f"start {tuple(S)} is within clearance {prob.c:g} of an obstacle "
                            "or outside the bounds")
    if gb:
        return OracleResult("goal_blocked", f"goal {tuple(G)} is within clearance {prob.c:g} of an obstacle "
                            "or outside the bounds")
    if getattr(prob, "arcs", None) is None:
        # validity of the point-disks' tangent points (their positions); the positive-radius disks'
        # blocked runs are built when first asked for (:mod:`.arcs`)
        point_ok = np.ones(prob.m, dtype=bool)
        if np.any(prob.is_point):
            point_ok[prob.is_point] = ~prob.points_blocked(prob.C[prob.is_point])
        prob.point_ok = point_ok
        prob.arcs = ArcRuns(prob)
        prob.run_start, prob.run_end = prob.arcs.run_start, prob.arcs.run_end
    return prob, S, G
