"""The swarm's update as compiled loops (Numba), bit for bit :func:`~.pso.pso`'s NumPy update.

A swarm of 50 particles in 6 dimensions is 300 numbers: each of the NumPy update's fifteen array
operations costs more in dispatch than in arithmetic. These loops do the same operations per
number, in the same order and with the same NaN and tie rules (``np.maximum`` / ``np.minimum``
keep the first operand on ties and propagate NaN; ``np.argmin`` takes the first smallest), so the
swarm's trajectory is unchanged.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["move", "keep_best"]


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
