"""Particle swarm optimisation over a box, batch-first.

Global-best PSO with inertia damping (the seed's settings, as in the Yarpiz implementation), and
Liang & Suganthan's dynamic multi-swarm PSO (DMS-PSO, 2005) as the comparison variant. The
objective takes the whole swarm at once: ``fun(x)`` with ``x`` of shape ``(n_particles, dim)``
returns ``(n_particles,)``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..options import Int, OneOf, Real, option, options_dataclass

__all__ = ["PSOOptions", "PSOOutcome", "pso", "PSO_VARIANTS"]

PSO_VARIANTS = ("gbest", "dms")


@options_dataclass
class PSOOptions:
    """Settings of the swarm (defaults: the seed paper's).

    Attributes
    ----------
    n_particles : int, default 50
        Particles in the swarm.
    max_iter : int, default 100
        Most iterations.
    inertia : float, default 1.0
        Inertia weight ``w`` of the first iteration.
    inertia_damping : float, default 0.98
        ``w`` is multiplied by this after every iteration.
    c1, c2 : float, default 1.5
        Personal and social (global or sub-swarm) acceleration coefficients.
    velocity_clamp : float, default 0.1
        Largest velocity per coordinate, as a fraction of the box's width (Yarpiz: 0.1).
    target_cost : float or None, default None
        Stop once the best cost is at or below this.
    stall_iterations : int or None, default None
        Stop after this many iterations without improvement of the best cost (the seed's step 7).
    variant : {"gbest", "dms"}, default "gbest"
        ``"dms"``: dynamic multi-swarm PSO — sub-swarms of ``dms_swarm_size`` particles follow their
        own best, are regrouped at random every ``dms_regroup_period`` iterations, and the last
        ``dms_global_fraction`` of the iterations run as one global-best swarm.
    dms_swarm_size : int, default 3
        Particles per sub-swarm of DMS-PSO.
    dms_regroup_period : int, default 5
        Iterations between two random regroupings of DMS-PSO's sub-swarms.
    dms_global_fraction : float, default 0.1
        Share of the iterations, at the end, that DMS-PSO runs as one global-best swarm.
    """

    n_particles: int = option(50, Int(1))
    max_iter: int = option(100, Int(1))
    inertia: float = option(1.0, Real(0.0))
    inertia_damping: float = option(0.98, Real(0.0, 1.0, open_low=True))
    c1: float = option(1.5, Real(0.0))
    c2: float = option(1.5, Real(0.0))
    velocity_clamp: float = option(0.1, Real(0.0, open_low=True))
    target_cost: float | None = option(None, Real(optional=True))
    stall_iterations: int | None = option(None, Int(1, optional=True))
    variant: str = option("gbest", OneOf(PSO_VARIANTS))
    dms_swarm_size: int = option(3, Int(1))
    dms_regroup_period: int = option(5, Int(1))
    dms_global_fraction: float = option(0.1, Real(0.0, 1.0))


@dataclass
class PSOOutcome:
    """What a swarm found.

    Attributes
    ----------
    x : ndarray (dim,)
        Best position.
    fun : float
        Its cost.
    nit : int
        Iterations run.
    nfev : int
        Objective evaluations (particles x evaluations of the swarm).
    personal_best_x : ndarray (n_particles, dim)
    personal_best_f : ndarray (n_particles,)
    best_cost_history : list of float
        Best cost after every iteration.
    stop_reason : str
        ``"max_iter"``, ``"target_cost"``, ``"stall"``, ``"time_limit"`` or ``"callback"``.
    """

    x: np.ndarray
    fun: float
    nit: int
    nfev: int
    personal_best_x: np.ndarray
    personal_best_f: np.ndarray
    best_cost_history: list[float] = field(default_factory=list)
    stop_reason: str = "max_iter"


def pso(
    fun: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    options: PSOOptions = PSOOptions(),
    *,
    rng: np.random.Generator,
    deadline: float | None = None,
    callback: Callable[[int, float], object] | None = None,
    compiled: bool = False,
) -> PSOOutcome:
    """Minimise ``fun`` over the box ``[lower, upper]``.

    Parameters
    ----------
    fun : callable
        Batch objective: ``(n_particles, dim) -> (n_particles,)``; a NaN cost counts as ``inf``.
    lower, upper : ndarray (dim,)
        Box; positions are kept inside it (a particle leaving it is put back on the face and its
        velocity along that axis is reversed, Yarpiz's "velocity mirror effect").
    options : PSOOptions
    rng : numpy.random.Generator
        The only source of randomness.
    deadline : float, optional
        ``time.perf_counter()`` value after which the swarm stops.
    callback : callable, optional
        ``callback(iteration, best_cost)`` after every iteration; a true return value stops.
    compiled : bool, default False
        Run the update in compiled loops (:mod:`.pso_step`, Numba): the same numbers, several
        times faster on the seed's swarm. Worth it where the objective is cheap enough for the
        update to show (a compiled one); it loads Numba. With an objective that hands over its
        compiled kernel (``fun.loop_tables(n)``, as a compiled :class:`~.cost.SwarmCost` does), a
        global-best swarm without ``deadline`` or ``callback`` runs all its iterations in one
        compiled loop (:func:`.pso_step.gbest_loop`).
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    n, dim = options.n_particles, lower.size
    vmax = options.velocity_clamp * (upper - lower)

    x = rng.uniform(lower, upper, size=(n, dim))
    v = np.zeros((n, dim))
    f = _costs(fun, x)
    nfev = n
    # attractors[0] holds the personal bests, attractors[1] each particle's social attractor (the
    # global best, or its sub-swarm's best), so one subtraction gives both pulls' gaps
    attractors = np.empty((2, n, dim))
    pbest_x, pbest_f = attractors[0], f.copy()
    pbest_x[...] = x
    g = int(np.argmin(pbest_f))
    gbest_x, gbest_f = pbest_x[g].copy(), float(pbest_f[g])
    history: list[float] = []

    dms = options.variant == "dms"
    global_from = options.max_iter - int(round(options.dms_global_fraction * options.max_iter)) if dms else 0
    groups = _regroup(rng, n, options.dms_swarm_size) if dms else None

    tables = fun.loop_tables(n) if compiled and hasattr(fun, "loop_tables") else None
    if tables is not None and not dms and callback is None and deadline is None:
        # a compiled seed cost and nothing to call between the iterations: all of them in one
        # compiled loop (the same swarm, bit for bit)
        return _one_loop(x, v, attractors, pbest_f, gbest_x, gbest_f, options, (vmax, lower, upper), tables, rng)

    w = options.inertia
    stall = 0
    reason = "max_iter"
    it = 0
    # work arrays reused by every iteration; each update computes what the textbook formula
    # v = w v + c1 r1 (pbest - x) + c2 r2 (social - x) does, in the same order, so results are
    # bit-identical to it
    r = np.empty((2, n, dim))
    gap = np.empty((2, n, dim))
    clipped = np.empty((n, dim))
    outside = np.empty((n, dim), dtype=bool)
    # the constant operands at full size: a broadcast row costs more than the operation on it
    coef = np.empty((2, n, dim))
    coef[0], coef[1] = options.c1, options.c2
    if compiled:
        from .pso_step import keep_best, move

        box = (vmax, lower, upper)
    lower, upper, vmax = (np.tile(b, (n, 1)) for b in (lower, upper, vmax))
    neg_vmax = -vmax
    social_stale = True        # attractors[1] does not hold the global best
    for it in range(1, options.max_iter + 1):
        if dms and it <= global_from:
            if (it - 1) % options.dms_regroup_period == 0 and it > 1:
                groups = _regroup(rng, n, options.dms_swarm_size)
            attractors[1] = _group_best(pbest_x, pbest_f, groups)
        elif social_stale:
            attractors[1] = gbest_x
            social_stale = False
        # one draw of both random matrices: the same numbers as two draws of (n, dim)
        rng.random(out=r)
        if compiled:
            move(x, v, attractors, r, options.c1, options.c2, w, *box)
        else:
            v *= w
            r *= coef
            np.subtract(attractors, x, out=gap)
            r *= gap
            v += r[0]
            v += r[1]
            # np.clip's dispatch costs more than the clipping on these sizes: max then min is the same
            np.maximum(v, neg_vmax, out=v)
            np.minimum(v, vmax, out=v)
            x += v
            np.maximum(x, lower, out=clipped)
            np.minimum(clipped, upper, out=clipped)
            # a coordinate moved back onto the box is one that left it (x < lower or x > upper)
            np.not_equal(clipped, x, out=outside)
            np.negative(v, out=v, where=outside)
            x, clipped = clipped, x

        f = _costs(fun, x)
        nfev += n
        if compiled:
            g = keep_best(x, f, pbest_x, pbest_f)
        else:
            better = f < pbest_f
            np.copyto(pbest_x, x, where=better[:, None])
            np.copyto(pbest_f, f, where=better)
            g = int(pbest_f.argmin())
        if pbest_f[g] < gbest_f:
            stall = 0 if pbest_f[g] < gbest_f - 1e-12 * max(1.0, abs(gbest_f)) else stall + 1
            gbest_x, gbest_f = pbest_x[g].copy(), float(pbest_f[g])
            social_stale = True
        else:
            stall += 1
        history.append(gbest_f)
        w *= options.inertia_damping

        if callback is not None and callback(it, gbest_f):
            reason = "callback"
            break
        if options.target_cost is not None and gbest_f <= options.target_cost:
            reason = "target_cost"
            break
        if options.stall_iterations is not None and stall >= options.stall_iterations:
            reason = "stall"
            break
        if deadline is not None and time.perf_counter() >= deadline:
            reason = "time_limit"
            break
    return PSOOutcome(gbest_x, gbest_f, it, nfev, pbest_x, pbest_f, history, reason)


def _one_loop(x, v, attractors, pbest_f, gbest_x, gbest_f, options, box, tables, rng) -> PSOOutcome:
    """The iterations of :func:`pso` as :func:`.pso_step.gbest_loop`, from the first swarm's state.

    Every iteration's random numbers are drawn first (the numbers of one draw per iteration); when
    the swarm stops early the generator is set back and advanced by the draws it used, so it is left
    as the Python loop leaves it."""
    from .pso_step import gbest_loop

    n, dim = x.shape
    state = rng.bit_generator.state
    draws = rng.random((options.max_iter, 2, n, dim))
    history = np.empty(options.max_iter)
    gbest_x = gbest_x.copy()
    target = -np.inf if options.target_cost is None else float(options.target_cost)
    it, reason, gbest_f = gbest_loop(x, v, attractors, pbest_f, gbest_x, gbest_f, draws, options.c1, options.c2,
                                     options.inertia, options.inertia_damping, *box, target,
                                     options.stall_iterations or 0, *tables, history)
    if it < options.max_iter:
        rng.bit_generator.state = state
        rng.random((it, 2, n, dim))
    return PSOOutcome(gbest_x, float(gbest_f), it, n * (it + 1), attractors[0], pbest_f, history[:it].tolist(),
                      ("max_iter", "target_cost", "stall")[reason])


def _costs(fun, x: np.ndarray) -> np.ndarray:
    """``fun(x)`` as a contiguous float array, a NaN cost counted as ``inf`` (worse than any)."""
    f = np.ascontiguousarray(fun(x), dtype=float)
    if np.isnan(f).any():
        f = np.where(np.isnan(f), np.inf, f)
    return f


def _regroup(rng: np.random.Generator, n: int, size: int) -> np.ndarray:
    """Random partition of the particles into sub-swarms: group index per particle."""
    return rng.permutation(n) // size


def _group_best(pbest_x: np.ndarray, pbest_f: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Each particle's sub-swarm best position, shape ``(n, dim)``."""
    n_groups = int(groups.max()) + 1
    best = np.full(n_groups, np.inf)
    np.minimum.at(best, groups, pbest_f)
    is_best = pbest_f == best[groups]
    leader = np.empty(n_groups, dtype=int)
    idx = np.nonzero(is_best)[0]
    leader[groups[idx[::-1]]] = idx[::-1]  # first best particle of each group
    return pbest_x[leader[groups]]
