"""The swarm's update as compiled loops (Numba), bit for bit :func:`~.pso.pso`'s NumPy update;
and the whole global-best swarm on a compiled seed cost as one loop (:func:`gbest_loop`).

A swarm of 50 particles in 6 dimensions is 300 numbers: each of the NumPy update's fifteen array
operations costs more in dispatch than in arithmetic. These loops do the same operations per
number, in the same order and with the same NaN and tie rules (``np.maximum`` / ``np.minimum``
keep the first operand on ties and propagate NaN; ``np.argmin`` takes the first smallest), so the
swarm's trajectory is unchanged.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .cost_kernel import swarm_cost_into, work_arrays

__all__ = ["move", "keep_best", "gbest_loop"]


@njit(cache=True, nogil=True)
def move(x, v, attractors, r, c1, c2, w, vmax, lower, upper):
    """One velocity and position update of the swarm, in place.

    ``v = clamp(w v + c1 r1 (pbest - x) + c2 r2 (social - x), -vmax, vmax)``, ``x += v``, and a
    coordinate that left the box ``[lower, upper]`` is put back on its face with its velocity
    reversed. ``attractors`` ``(2, n, dim)`` holds the personal bests and the social attractors,
    ``r`` ``(2, n, dim)`` the random numbers of both pulls.
    """
    n, dim = x.shape
    for i in range(n):
        for k in range(dim):
            xi = x[i, k]
            vi = v[i, k] * w
            vi = vi + (r[0, i, k] * c1) * (attractors[0, i, k] - xi)
            vi = vi + (r[1, i, k] * c2) * (attractors[1, i, k] - xi)
            if vi < -vmax[k]:
                vi = -vmax[k]
            if vi > vmax[k]:
                vi = vmax[k]
            xi = xi + vi
            c = xi
            if c < lower[k]:
                c = lower[k]
            if c > upper[k]:
                c = upper[k]
            if c != xi:
                vi = -vi
            x[i, k] = c
            v[i, k] = vi


@njit(cache=True, nogil=True)
def keep_best(x, f, best_x, best_f):
    """Personal bests: rows of ``x`` with ``f < best_f`` replace theirs; returns ``argmin(best_f)``.

    The costs hold no NaN (:func:`~.pso.pso` counts a NaN cost as ``inf``).
    """
    n, dim = x.shape
    for i in range(n):
        if f[i] < best_f[i]:
            best_f[i] = f[i]
            for k in range(dim):
                best_x[i, k] = x[i, k]
    g = 0
    for i in range(1, n):
        if best_f[i] < best_f[g]:
            g = i
    return g


@njit(cache=True, nogil=True)
def gbest_loop(x, v, attractors, pbest_f, gbest_x, gbest_f, draws, c1, c2, w, damping, vmax, lower, upper,
               target_cost, stall_iterations, free_t, base, chunk, circles, poly_table, poly_box, params, out,
               history):
    """The global-best iterations of :func:`~.pso.pso` on a compiled seed cost, in one call.

    The same update (:func:`move`), cost (:func:`~.cost_kernel.swarm_cost` with the tables of
    :meth:`~.cost.SwarmCost.loop_tables`, a NaN cost counted as ``inf``), personal and global bests,
    stall count and stopping tests as the Python loop, with every iteration's random numbers drawn
    beforehand (``draws`` ``(max_iter, 2, n, dim)``: the numbers of one draw per iteration).
    ``attractors[0]`` holds the personal bests (costs ``pbest_f``) and ``gbest_x`` the global best
    (both updated in place); ``history`` gets the best cost after each iteration. ``target_cost``
    is ``-inf`` and ``stall_iterations`` 0 when unset. Returns ``(iterations, reason, best cost)``;
    reason 0 is the iteration limit, 1 the target cost, 2 the stall.
    """
    n, dim = x.shape
    work = work_arrays(n, free_t.shape[1], chunk)
    stale = True
    stall = 0
    it = 0
    for it in range(1, draws.shape[0] + 1):
        if stale:
            for i in range(n):
                for k in range(dim):
                    attractors[1, i, k] = gbest_x[k]
            stale = False
        move(x, v, attractors, draws[it - 1], c1, c2, w, vmax, lower, upper)
        swarm_cost_into(x, free_t, base, chunk, circles, poly_table, poly_box, params, out, work)
        f = out[0]
        for i in range(n):
            if f[i] != f[i]:
                f[i] = np.inf
        g = keep_best(x, f, attractors[0], pbest_f)
        if pbest_f[g] < gbest_f:
            stall = 0 if pbest_f[g] < gbest_f - 1e-12 * max(1.0, abs(gbest_f)) else stall + 1
            for k in range(dim):
                gbest_x[k] = attractors[0, g, k]
            gbest_f = pbest_f[g]
            stale = True
        else:
            stall += 1
        history[it - 1] = gbest_f
        w *= damping
        if gbest_f <= target_cost:
            return it, 1, gbest_f
        if stall_iterations > 0 and stall >= stall_iterations:
            return it, 2, gbest_f
    return it, 0, gbest_f
