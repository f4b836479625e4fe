"""State and motion checks handed to OMPL: exact, with cheap proofs first.

* :class:`WorldChecker`: points and straight segments against the world. On occupancy grids a
  Euclidean distance transform of the cells (built once, before ``solve`` starts) decides most
  queries with a proof either way -- a lower bound ``edt - h sqrt(2) - |p - centre|`` on every
  sample's distance, minus half the sample spacing, that keeps the clearance accepts; a sample in
  an occupied cell, or one provably nearer than the clearance (``edt + |p - centre|``), rejects --
  and only the undecided rest goes to the exact :meth:`OccupancyGrid.segment_distance`. Every
  answer is the exact one.
* ``ExactMotionValidator`` (R^2) and ``CurvedMotionValidator`` (Dubins / Reeds--Shepp):
  :class:`ompl.base.MotionValidator` subclasses, built lazily so that ``import ompl`` stays lazy.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ...geometry.occupancy import OccupancyGrid
from ...world import World
from ...geometry.arcs import arc_in_bounds, arc_world_clearance
from ...geometry.steering import shortest_pieces

__all__ = ["WorldChecker", "exact_motion_validator_class", "curved_motion_validator_class", "curved_motion_ok"]

_SQRT2 = math.sqrt(2.0)


class WorldChecker:
    """Exact ``clearance``-keeping tests of points and segments in ``world`` (see the module notes)."""

    def __init__(self, world: World, clearance: float):
        self.world = world
        self.clearance = float(clearance)
        others = tuple(o for o in world.obstacles if not isinstance(o, OccupancyGrid))
        self._rest = World(world.bounds, others) if others else None
        self._grids = []
        for g in world.grids:
            if g.n_occupied == 0:
                continue
            from scipy.ndimage import distance_transform_edt

            edt = distance_transform_edt(~g.occupied) * g.resolution
            # warm the grid's exact-distance structures now, not inside the planner's clock
            x0, y0, x1, y1 = g.extent
            g.segment_distance(np.array([[x0, y0]]), np.array([[x1, y1]]))
            self._grids.append((g, edt))
        self.fast = 0
        self.exact = 0

    def _grid_point_bounds(self, g, edt, p):
        """Lower and upper bounds of the distance of points ``p`` ``(n, 2)`` to ``g`` (NaN off the grid)."""
        rows, cols = g.cell_index(p)
        ny, nx = g.shape
        on = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
        lo = np.full(len(p), np.nan)
        hi = np.full(len(p), np.nan)
        occ = np.zeros(len(p), dtype=bool)
        if on.any():
            r, c = rows[on], cols[on]
            centres = g.cell_centers(r, c)
            off = np.hypot(*(p[on] - centres).T)
            e = edt[r, c]
            lo[on] = e - 0.5 * g.resolution * _SQRT2 - off
            hi[on] = e + off
            occ[on] = g.occupied[r, c]
        return lo, hi, occ, on

    def point_ok(self, p) -> bool:
        p = np.asarray(p, dtype=float).reshape(1, 2)
        w, c = self.world, self.clearance
        if float(w.bounds_margin(p[0])) < 0:
            return False
        if self._rest is not None and float(self._rest.clearance(p[0])) < c:
            return False
        for g, edt in self._grids:
            lo, hi, occ, on = self._grid_point_bounds(g, edt, p)
            if on[0]:
                if (occ[0] and c > 0) or hi[0] < c:
                    self.fast += 1
                    return False
                if lo[0] >= c:
                    self.fast += 1
                    continue
            self.exact += 1
            if float(g.signed_distance(p)[0]) < c:
                return False
        return True

    def segment_ok(self, a, b) -> bool:
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        w, c = self.world, self.clearance
        if float(w.bounds_margin(a)) < 0 or float(w.bounds_margin(b)) < 0:
            return False  # the bounds are a box: a segment is inside when both ends are
        if self._rest is not None and float(self._rest.segment_clearance(a, b)) < c:
            return False
        for g, edt in self._grids:
            length = float(np.hypot(*(b - a)))
            n = max(1, int(math.ceil(length / g.resolution)))
            t = np.linspace(0.0, 1.0, n + 1)[:, None]
            p = a + t * (b - a)
            lo, hi, occ, on = self._grid_point_bounds(g, edt, p)
            if on.all():
                if (c > 0 and occ.any()) or np.min(hi) < c:
                    self.fast += 1
                    return False  # a point of the segment is provably nearer than the clearance
                if np.min(lo) - 0.5 * length / n >= c:
                    self.fast += 1
                    continue  # every point is within half a step of a sample
            self.exact += 1
            if float(g.segment_distance(a[None], b[None])[0]) < c:
                return False
        return True


@lru_cache(maxsize=1)
def exact_motion_validator_class():
    """The R^2 ``MotionValidator`` subclass: a motion is a segment, checked by :class:`WorldChecker`."""
    import ompl.base as ob

    class ExactMotionValidator(ob.MotionValidator):
        def __init__(self, si, checker: WorldChecker):
            super().__init__(si)
            self._checker = checker
            self.calls = 0

        def checkMotion(self, s1, s2):  # noqa: N802 (OMPL's name)
            self.calls += 1
            return self._checker.segment_ok((s1[0], s1[1]), (s2[0], s2[1]))

    return ExactMotionValidator


def curved_motion_ok(pieces, checker: WorldChecker, grid_tol: float | None = None) -> bool:
    """Every piece of a steering path keeps the clearance and stays in bounds (see :mod:`..arcs`)."""
    world, c = checker.world, checker.clearance
    for p in pieces:
        if p.kind == "S":
            e = p.end()
            if not checker.segment_ok(p.start[:2], e[:2]):
                return False
        else:
            a0, sw, ctr = p.start_angle, p.sweep, p.center
            if not arc_in_bounds(world, ctr, p.rho, a0, sw):
                return False
            if arc_world_clearance(world, ctr, p.rho, a0, sw, grid_tol=grid_tol, stop_below=c) < c:
                return False
    return True


@lru_cache(maxsize=1)
def curved_motion_validator_class():
    """The Dubins / Reeds--Shepp ``MotionValidator`` subclass.

    ``checkMotion(s1, s2)`` recomputes the shortest path's pieces (:mod:`..steering`), rejects the
    motion unless they agree with OMPL's own path (its length to 1e-9 relative and its interpolated
    midpoint to 1e-7 of the radius: otherwise the pieces would not be the motion OMPL drives), and
    checks every straight and arc exactly (grids: chord plus sagitta, sound).
    """
    import ompl.base as ob

    class CurvedMotionValidator(ob.MotionValidator):
        def __init__(self, si, space, checker: WorldChecker, rho: float, reverse: bool):
            super().__init__(si)
            self._space = space
            self._checker = checker
            self._rho = float(rho)
            self._reverse = bool(reverse)
            self._mid = space.allocState()
            self.calls = 0
            self.mismatches = 0

        def pieces(self, s1, s2):
            q1 = (s1.getX(), s1.getY(), s1.getYaw())
            q2 = (s2.getX(), s2.getY(), s2.getYaw())
            pieces = shortest_pieces(q1, q2, self._rho, self._reverse)
            total = sum(abs(p.length) for p in pieces)
            ompl_len = float(self._space.distance(s1, s2))
            if abs(total - ompl_len) > 1e-9 * (1.0 + ompl_len):
                return None
            if total > 0:
                self._space.interpolate(s1, s2, 0.5, self._mid)
                half, acc = 0.5 * total, 0.0
                for p in pieces:
                    if acc + abs(p.length) >= half:
                        q = p.at(np.array([math.copysign(half - acc, p.length)]))[0]
                        break
                    acc += abs(p.length)
                if math.hypot(q[0] - self._mid.getX(), q[1] - self._mid.getY()) > 1e-7 * self._rho:
                    return None
            return pieces

        def checkMotion(self, s1, s2):  # noqa: N802 (OMPL's name)
            self.calls += 1
            pieces = self.pieces(s1, s2)
            if pieces is None:
                self.mismatches += 1
                return False
            return curved_motion_ok(pieces, self._checker)

    return CurvedMotionValidator
