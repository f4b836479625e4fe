"""The seed paper's path cost, batch-first: ``cost = L * (1 + beta * violation)``.

``L`` is the length of the sampled polyline. ``violation`` is the mean, over samples and obstacles,
of the normalised penetration

    max(0, (clearance - sd) / (depth + clearance))

with ``sd`` the signed distance to the obstacle and ``depth`` its largest inner distance (a circle's
radius, a polygon's inradius). For a circle this is exactly the seed's ``max(0, 1 - d / r)`` with
``d`` the distance to the centre and ``r`` the radius grown by the clearance; for a polygon it is the
analogous penetration depth of the polygon grown by the clearance, normalised to 1 at its deepest
point. An occupancy grid counts as one obstacle whose ``depth`` is its largest inner distance; its
``sd`` in the cost is the grid's bilinear smooth field (``OccupancyGrid.smooth_distance(...,
method="linear")``, within 0.914 cells of the exact distance, and about a hundred times faster than
the exact one). Samples outside the bounds add ``mean(max(0, -bounds_margin) / (0.01 * diagonal))``, which is
zero for every B-spline of control points inside the bounds (convex hull) and so leaves the seed's
figures unchanged.

Speed (the swarm evaluates this 101 times on 50 x 100 samples): most sample-obstacle pairs are far
apart, so the samples of each path are cut into *chunks* of consecutive samples, each chunk is
enclosed in a ball, and only the samples of chunks whose ball meets an obstacle (grown by the
clearance) are measured exactly. The exact part computes every term as the plain formula does and
adds the terms in the same order (obstacle by obstacle, samples in order), so the screening changes
no bit of the result. The kernels live in :class:`SeedCost`, prepared once per world and clearance.

The swarm's evaluations (:class:`SwarmCost`) run the same arithmetic as one compiled loop
(:mod:`.cost_kernel`, Numba) on every world without an occupancy grid: bit for bit these NumPy
kernels' costs, 3-10 times faster (a swarm of the seed's on its worlds: about 40 us an evaluation
against 150 us), because the NumPy kernels' time is mostly array passes and their temporaries.
The NumPy kernels remain the reference (:func:`seed_cost`) and the grids' kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world import World

__all__ = ["CostTerms", "SeedCost", "SwarmCost", "seed_cost", "seed_cost_xy", "DEFAULT_BETA"]

#: the seed paper's penalty weight
DEFAULT_BETA = 100.0

#: above this many circles the chunk-circle pairs are found with a KD-tree, not a full matrix
KD_CIRCLES = 64


@dataclass(frozen=True)
class CostTerms:
    """Cost and its parts for a batch of paths, each of shape ``(batch,)``."""

    cost: np.ndarray
    length: np.ndarray
    violation: np.ndarray


def seed_cost(samples: np.ndarray, world: World, clearance: float = 0.0, beta: float = DEFAULT_BETA) -> CostTerms:
    """Seed cost of sampled paths.

    Parameters
    ----------
    samples : ndarray, shape (..., n_samples, 2)
        Points along each path (batch axes first).
    world : World
    clearance : float
        Required clearance, metres; obstacles are grown by it.
    beta : float
        Penalty weight (the seed's 100).

    Returns
    -------
    CostTerms
        ``cost``, ``length`` and ``violation``, each of shape ``samples.shape[:-2]``.
    """
    samples = np.asarray(samples, dtype=float)
    batch = samples.shape[:-2]
    m = samples.shape[-2]
    xs = samples[..., 0].reshape(-1, m)
    ys = samples[..., 1].reshape(-1, m)
    t = seed_cost_xy(xs, ys, world, clearance, beta)
    return CostTerms(t.cost.reshape(batch), t.length.reshape(batch), t.violation.reshape(batch))


def seed_cost_xy(xs: np.ndarray, ys: np.ndarray, world: World, clearance: float = 0.0,
                 beta: float = DEFAULT_BETA) -> CostTerms:
    """:func:`seed_cost` with the coordinates apart: ``xs`` and ``ys`` of shape ``(batch, n_samples)``."""
    xy = np.stack([np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)])
    return SeedCost(world, xy.shape[2], clearance, beta).terms(xy)


def chunk_size(n_samples: int) -> int:
    """Samples per chunk: the divisor of ``n_samples`` nearest to its square root (10 for 100)."""
    root = np.sqrt(n_samples)
    return min((c for c in range(1, n_samples + 1) if n_samples % c == 0),
               key=lambda c: (abs(np.log(c / root)), c))


class SeedCost:
    """The seed cost of one world and clearance, for paths of ``n_samples`` samples.

    Parameters
    ----------
    world : World
    n_samples : int
    clearance : float
    beta : float

    Notes
    -----
    Up to :attr:`FULL_CIRCLES` circles every sample-circle pair is screened at once (one matrix
    product); with more circles the samples are screened by chunk balls: :meth:`terms` takes each
    chunk's bounding box's circumscribed ball, :class:`SwarmCost` a ball from the curve's control
    points. Polygons screen the chunks by their own bounding boxes.
    """

    #: up to this many circles all sample-circle pairs are screened by one matrix product
    FULL_CIRCLES = 8

    def __init__(self, world: World, n_samples: int, clearance: float = 0.0, beta: float = DEFAULT_BETA):
        self.world, self.m, self.clearance, self.beta = world, int(n_samples), float(clearance), float(beta)
        self.chunk = chunk_size(self.m)
        self.n_obstacles = len(world.obstacles)
        x0, y0, x1, y1 = world.bounds
        self.bounds = (x0, y0, x1, y1)
        self.size = world.size
        # squared-distance slack of the screens (as the plain kernel's): rounding never drops a pair
        self.slack = 1e-9 * self.size**2
        # circles about the world's centre, as the plain kernel measures them
        self.centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)]).reshape(2, 1, 1)
        c = world.circles
        self.n_circles = len(c)
        self.cc = np.ascontiguousarray((c[:, :2] - self.centre.reshape(2)).T)      # (2, n_circles)
        self.grown = c[:, 2] + self.clearance
        self.circle_table = np.vstack([self.cc, self.grown])                     # (3, n_circles)
        # |p - c|^2 < R^2  <=>  |p|^2 - 2 c.p < R^2 - |c|^2 (with a slack for rounding)
        self.screen_matrix = np.hstack([-2.0 * self.cc.T, np.ones((self.n_circles, 1))])  # (n_circles, 3)
        self.screen_limit = (self.grown * self.grown + self.slack - (self.cc[0] ** 2 + self.cc[1] ** 2))[:, None]
        self.full_circles = self.n_circles <= self.FULL_CIRCLES
        self.grids = world.grids
        self._prepare_polygons()
        # (only the chunked circle kernel uses the chunks' balls; polygons screen by the chunks' boxes)
        self.balls_needed = bool(self.n_circles and not self.full_circles)

    def terms(self, xy: np.ndarray) -> CostTerms:
        """Cost terms of paths ``xy`` of shape ``(2, batch, n_samples)`` (x, then y)."""
        balls = self._sample_balls(xy) if self.balls_needed else None
        return self._terms(xy, balls)

    # ---------------------------------------------------------------------------------------------

    def _terms(self, xy: np.ndarray, balls) -> CostTerms:
        n_batch, m = xy.shape[1:]
        # the steps of all paths as one run along the flat samples (a run per path is several times
        # slower); the steps from a path's last sample to the next path's first are left out of the
        # sums, which add each path's steps as a contiguous (batch, n_samples - 1) array's would
        flat = xy.reshape(2, -1)
        d = np.empty(flat.shape)
        np.subtract(flat[:, 1:], flat[:, :-1], out=d[:, :-1])
        d[:, -1:] = 0.0
        # sqrt(dx^2 + dy^2) in place: np.hypot is several times slower on these sizes
        d *= d
        d2 = d[0] + d[1]
        length = np.sqrt(d2, out=d2).reshape(n_batch, m)[:, :-1].sum(axis=1)
        if self.n_obstacles:
            total = self._circles(xy, balls)
            if self.n_polygons:
                total = total + self._polygons(xy)
            if self.grids:
                # the points as a view (batch, n_samples, 2) whose coordinate rows are contiguous
                pts = xy.transpose(1, 2, 0)
                for grid in self.grids:
                    sd = grid.smooth_distance(pts, self.bounds, method="linear")
                    # max(0, (clearance - sd) / (depth + clearance)) in place
                    pen = np.subtract(self.clearance, sd, out=sd)
                    pen /= grid.depth + self.clearance
                    np.maximum(pen, 0.0, out=pen)
                    total = total + pen.sum(axis=-1)
            violation = total / (m * self.n_obstacles)
        else:
            violation = np.zeros(n_batch)
        x0, y0, x1, y1 = self.bounds
        (lx, ly), (hx, hy) = xy.min(axis=(1, 2)).tolist(), xy.max(axis=(1, 2)).tolist()
        if lx < x0 or hx > x1 or ly < y0 or hy > y1:
            out = np.maximum(0.0, -self.world.bounds_margin(np.stack([xy[0], xy[1]], axis=-1)))
            violation = violation + (out / (0.01 * self.size)).mean(axis=-1)
        return CostTerms(length * (1.0 + self.beta * violation), length, violation)

    def _sample_balls(self, xy: np.ndarray):
        """``(centre (2, n_chunks), radius (n_chunks,))`` of a ball around each chunk: its box's."""
        chunks = xy.reshape(2, -1, self.chunk)
        lo, hi = chunks.min(axis=2), chunks.max(axis=2)
        mid = lo + hi
        mid *= 0.5
        hi -= lo
        hi *= hi
        rho = np.sqrt(hi[0] + hi[1])
        rho *= 0.5 * (1.0 + 1e-12)
        rho += 1e-12 * self.size
        return mid, rho

    def _circles(self, xy: np.ndarray, balls) -> np.ndarray:
        """Sum over samples and circles of ``max(0, 1 - d / (r + clearance))``, shape ``(batch,)``.

        Distances are measured about the world's centre. Terms are added circle by circle, samples
        in order, as the plain formula would.
        """
        n_batch, m = xy.shape[1:]
        if not self.n_circles:
            return np.zeros(n_batch)
        if self.full_circles:
            # rows px, py and |p|^2 of the samples about the centre: the screen is one product
            pq = np.empty((3, n_batch * m))
            flat = pq[:2]
            np.subtract(xy.reshape(2, -1), self.centre[:, 0], out=flat)
            q = flat * flat
            np.add(q[0], q[1], out=pq[2])
            g = self.screen_matrix @ pq                         # (n_circles, n_points)
            # flatnonzero + divmod: np.nonzero on a 2-D mask is several times slower
            rows, cols = np.divmod(np.flatnonzero(g < self.screen_limit), g.shape[1])
            # take, not fancy indexing: several times faster on these sizes
            e = flat.take(cols, axis=1)
            circle = self.circle_table.take(rows, axis=1)
            e -= circle[:2]
            e *= e
            d = np.sqrt(e[0] + e[1])
            parts = cols // m
            grown = circle[2]
        else:
            mid, rho = balls
            c = self.chunk
            if self.n_circles > KD_CIRCLES:
                rows, chunks = self._circle_pairs_kd(mid, rho)
            else:
                # (circle, chunk) pairs whose ball meets the grown circle: |m - c| < R + rho
                g = (mid - self.centre[:, 0])[:, None, :] - self.cc[:, :, None]
                g *= g
                g2 = g[0] + g[1]
                reach = rho + self.grown[:, None]
                reach *= reach
                reach += self.slack
                rows, chunks = np.divmod(np.flatnonzero(g2 < reach), len(rho))
            # the chunks' samples as rows (one gather of contiguous rows)
            e = np.take((xy - self.centre).reshape(2, -1, c), chunks, axis=1)
            circle = self.circle_table.take(rows, axis=1)[:, :, None]
            e -= circle[:2]
            e *= e
            d = np.sqrt(e[0] + e[1])
            parts = np.repeat(chunks // (m // c), c)
            grown = circle[2]
        d /= grown
        pen = np.subtract(1.0, d, out=d)
        np.maximum(pen, 0.0, out=pen)
        # terms enter each path's sum one by one: circle by circle, samples in order
        return np.bincount(parts, weights=pen.reshape(-1), minlength=n_batch)

    def _circle_pairs_kd(self, mid: np.ndarray, rho: np.ndarray):
        """(circle, chunk) pairs with ``|m - c| < R + rho``, circle-major, for many circles."""
        from scipy.spatial import cKDTree

        tree = self.world.circle_tree
        reach = float(rho.max() + self.grown.max()) * (1.0 + 1e-9) + 1e-9 * self.size
        pairs = tree.sparse_distance_matrix(cKDTree(mid.T), reach, output_type="ndarray")
        i, j, v = pairs["i"], pairs["j"], pairs["v"]
        keep = v < (rho[j] + self.grown[i]) * (1.0 + 1e-9) + 1e-9 * self.size
        # the tree's order is arbitrary: circle-major, chunks in order, as the small-world kernel
        key = np.sort(i[keep].astype(np.int64) * len(rho) + j[keep])
        return np.divmod(key, len(rho))

    # ---------------------------------------------------------------------------------------------
    # polygons

    def _prepare_polygons(self):
        """Edge tables of all polygons, padded to the largest edge count (see :meth:`_polygons`)."""
        polys = self.world.polygons
        self.n_polygons = len(polys)
        if not polys:
            return
        cl = self.clearance
        tab = self.world.polygon_table
        # fields: ax, ay, abx, aby, safe |ab|^2, by and safe dy for the crossing test; padded edges
        # (repeats of edge 0, unchanged minimum) are made horizontal for the crossing test (by = ay),
        # so they never straddle a sample's row
        table = np.stack([tab.ax, tab.ay, tab.abx, tab.aby, tab.den, np.where(tab.real, tab.by, tab.ay),
                          np.where(tab.real, tab.dy, 1.0)])                  # (7, n_polygons, n_edges)
        self.poly_table = np.ascontiguousarray(table.transpose(0, 2, 1))    # (7, n_edges, n_polygons)
        self.poly_lo = tab.lo.T - cl                                         # (2, n_polygons)
        self.poly_hi = tab.hi.T + cl
        self.poly_box = np.vstack([self.poly_lo, self.poly_hi])              # (4, n_polygons)
        self.poly_depth = np.array([p.depth for p in polys]) + cl
        self.poly_edges = tab.real.sum(axis=1).astype(float)                  # real edges per polygon

    def _polygons(self, xy: np.ndarray) -> np.ndarray:
        """Sum over samples and polygons of ``max(0, (clearance - sd) / (depth + clearance))``.

        Only samples inside a polygon's bounding box grown by the clearance can be closer than the
        clearance, so only those are measured, all polygons at once; each polygon's terms are
        summed in sample order and the polygons' sums added in turn, as the plain formula would.

        The (polygon, chunk) pairs are screened with each chunk's own bounding box, not with the
        chunks' balls: the box is exact (a chunk meets a grown box only if its box does), costs less
        than the ball test, and keeps several times fewer pairs than a swarm's balls, which bound
        the chunk from the control points.
        """
        n_batch, m = xy.shape[1:]
        c = self.chunk
        # the samples as (coordinate, sample in chunk, chunk): the reductions over each chunk and
        # the in-box test below run along contiguous rows of chunks
        xt = np.ascontiguousarray(xy.reshape(2, -1, c).transpose(0, 2, 1))
        n = xt.shape[2]
        lo, hi = np.minimum.reduce(xt, axis=1), np.maximum.reduce(xt, axis=1)
        # (polygon, chunk) pairs whose box meets the grown box
        hit = lo[:, None, :] <= self.poly_hi[:, :, None]
        hit &= hi[:, None, :] >= self.poly_lo[:, :, None]
        rows, chunks = np.divmod(np.flatnonzero(hit[0] & hit[1]), n)
        if not len(rows):
            return np.zeros(n_batch)
        # the plain kernel's own screen: the samples inside the grown box
        pts = xt.take(chunks, axis=2)                                # (2, chunk, pairs)
        box = self.poly_box.take(rows, axis=1)[:, None, :]
        inbox = pts >= box[:2]
        inbox &= pts <= box[2:]
        # pair by pair, samples in order
        pair, j = np.divmod(np.flatnonzero((inbox[0] & inbox[1]).T), c)
        if not len(pair):
            return np.zeros(n_batch)
        sample = chunks.take(pair)
        parts = sample // (m // c)
        rows = rows.take(pair)
        sample *= c
        sample += j
        p = xy.reshape(2, -1).take(sample, axis=1)
        px, py = p[0], p[1]
        # edges first, samples last: the reductions over the edges run along contiguous rows
        # the pairs run polygon by polygon: each polygon's edges repeated, not gathered pair by pair
        t = np.repeat(self.poly_table, np.bincount(rows, minlength=self.n_polygons), axis=2)
        ax, ay, abx, aby = t[0], t[1], t[2], t[3]
        # point-segment distance exactly as world.point_segment_distance computes it (in place)
        apx = px - ax
        apy = py - ay
        s = apx * abx
        q = apy * aby
        s += q
        s /= t[4]
        np.maximum(s, 0.0, out=s)
        np.minimum(s, 1.0, out=s)
        ex = np.multiply(s, abx, out=apx)
        ex += ax
        np.subtract(px, ex, out=ex)
        ey = np.multiply(s, aby, out=s)
        ey += ay
        np.subtract(py, ey, out=ey)
        ex *= ex
        ey *= ey
        ex += ey
        d = np.sqrt(ex.min(axis=0))
        # even-odd crossing test exactly as Polygon.contains computes it
        cross = ay > py
        cross ^= t[5] > py
        x_cross = np.multiply(apy, abx, out=q)
        x_cross /= t[6]
        x_cross += ax
        cross &= px < x_cross
        inside = np.logical_xor.reduce(cross, axis=0)
        # sd = -d inside, d outside, then max(0, (clearance - sd) / (depth + clearance)), in place
        pen = np.negative(d, out=d, where=inside)
        np.subtract(self.clearance, pen, out=pen)
        pen /= self.poly_depth.take(rows)
        np.maximum(0.0, pen, out=pen)
        sums = np.bincount(rows * n_batch + parts, weights=pen, minlength=self.n_polygons * n_batch)
        # a sum over axis 0 adds the rows in turn: polygon by polygon
        return sums.reshape(self.n_polygons, n_batch).sum(axis=0)


class SwarmCost(SeedCost):
    """The seed cost of a swarm of curves ``samples = S @ [start, free..., goal]``.

    Parameters
    ----------
    world : World
    sample_matrix : ndarray (n_samples, n_points)
        ``S``; its rows sum to 1 (a partition of unity, as every curve family's do).
    start, goal : array-like (2,)
    clearance, beta : float
    compiled : bool, default True
        Run the compiled kernel (loads Numba) where the world has no occupancy grid.

    Notes
    -----
    A chunk's samples lie within ``|E_i| R`` of the chord between its first and last sample, where
    ``E_i`` is sample row ``i`` minus its linear interpolation between the chunk's end rows (its
    entries sum to 0) and ``R`` bounds the distance of every control point from a fixed centre:
    ``|E_i P| = |E_i (P - c)| <= sum |E_ik| R``. The chord's midpoint and half-length plus that
    bound give each chunk's ball from two samples and no reduction over the samples.

    Without occupancy grids a call runs the compiled kernel (:mod:`.cost_kernel`; the attribute
    ``compiled`` is then true, and setting it false runs the NumPy kernels, which give the same bits).
    """

    def __init__(self, world: World, sample_matrix: np.ndarray, start, goal, clearance: float = 0.0,
                 beta: float = DEFAULT_BETA, *, compiled: bool = True):
        s = np.asarray(sample_matrix, dtype=float)
        super().__init__(world, s.shape[0], clearance, beta)
        start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        self.n_free = s.shape[1] - 2
        # samples = S @ [start, free..., goal]: the fixed ends are a constant offset
        self.free_t = np.ascontiguousarray(s[:, 1:-1].T)                    # (n_free, n_samples)
        self.base = np.ascontiguousarray((np.outer(s[:, 0], start) + np.outer(s[:, -1], goal)).T)
        self._bases: dict[int, np.ndarray] = {}
        c = self.chunk
        rows = s.reshape(-1, c, s.shape[1])                 # (n_chunks, chunk, n_points)
        frac = np.linspace(0.0, 1.0, c)[None, :, None] if c > 1 else np.zeros((1, 1, 1))
        e = rows - (rows[:, :1] + frac * (rows[:, -1:] - rows[:, :1]))
        self.spread = np.abs(e).sum(axis=2).max(axis=1) * (1.0 + 1e-9)    # (n_chunks,)
        self.balls_from_samples = not np.allclose(s.sum(axis=1), 1.0, rtol=0.0, atol=1e-12)
        # R: control points about the centre of the world's box; start and goal are fixed
        self.box_centre = self.centre.reshape(2)
        self.ends_reach = np.abs(np.stack([start, goal]) - self.box_centre).max(axis=0)
        # the compiled kernel (bit for bit the NumPy kernels) on worlds of circles and polygons,
        # 3-10 times faster at every size; occupancy grids keep the NumPy kernels
        self.compiled = bool(compiled) and not self.grids
        if self.compiled:
            from .cost_kernel import swarm_cost

            self._kernel = swarm_cost
            circles = np.vstack([self.cc, self.grown, self.grown * self.grown + self.slack])
            polygons = ((self.poly_table, np.vstack([self.poly_box, self.poly_depth, self.poly_edges]))
                        if self.n_polygons else (np.zeros((7, 1, 0)), np.zeros((6, 0))))
            params = np.array([*self.bounds, *self.centre.reshape(2), self.clearance,
                               self.m * self.n_obstacles, self.beta, self.size])
            self._kernel_tables = (self.free_t, self.base, self.chunk, circles, *polygons, params)

    def loop_tables(self, n: int):
        """The cost operands of :func:`.pso_step.gbest_loop` for a swarm of ``n`` (the kernel's
        tables and its output array), or None when the kernel is not compiled."""
        return (*self._kernel_tables, np.empty((3, n))) if self.compiled else None

    def samples(self, x: np.ndarray) -> np.ndarray:
        """Samples ``(2, n_particles, n_samples)`` (x, then y) of particles ``x`` ``(n, 2 * n_free)``.

        On worlds without occupancy grids each sample is summed in a fixed order, the free points'
        terms in turn and then the ends' share, with no fused multiply-add: the same bits on every
        machine and in the compiled kernel (a matrix product's order and fusing depend on the BLAS
        build and the CPU). Grids, which have no compiled kernel, take one matrix product (faster).
        """
        p = np.asarray(x, dtype=float).reshape(len(x), self.n_free, 2).transpose(2, 0, 1)   # (2, n, n_free)
        # the offset at the swarm's full size (one per batch size): adding a broadcast row per
        # particle costs several times more
        base = self._bases.get(len(x))
        if base is None:
            base = self._bases[len(x)] = np.repeat(self.base[:, None, :], len(x), axis=1)
        if not self.n_free:
            return base.copy()
        if self.grids:
            xy = p @ self.free_t
        else:
            xy = p[:, :, 0, None] * self.free_t[0]
            for k in range(1, self.n_free):
                xy += p[:, :, k, None] * self.free_t[k]
        xy += base
        return xy

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Cost of particles ``x`` ``(n_particles, 2 * n_free)``, shape ``(n_particles,)``."""
        if self.compiled:
            out = np.empty((3, len(x)))
            self._kernel(np.ascontiguousarray(x, dtype=float), *self._kernel_tables, out)
            return out[0]
        xy = self.samples(x)
        if not self.balls_needed:
            return self._terms(xy, None).cost
        if self.balls_from_samples:
            return self._terms(xy, self._sample_balls(xy)).cost
        c = self.chunk
        a, b = xy[:, :, 0::c], xy[:, :, c - 1::c]
        mid = a + b
        mid *= 0.5
        d = b - a
        d *= d
        rho = np.sqrt(d[0] + d[1])
        rho *= 0.5 * (1.0 + 1e-9)
        # largest per-axis distance of a control point from the box's centre (on contiguous
        # coordinate rows: a reduction down the short columns is several times slower)
        reach = np.abs(np.ascontiguousarray(x.reshape(-1, 2).T) - self.box_centre[:, None]).max(axis=1)
        r = float(np.hypot(*np.maximum(reach, self.ends_reach)))
        rho += self.spread * r + 1e-9 * self.size
        return self._terms(xy, (mid.reshape(2, -1), rho.reshape(-1))).cost
