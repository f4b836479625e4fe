"""Gradient refinement of a path: an NLP over B-spline control points, solved by CasADi + IPOPT.

:func:`refine` takes any initial curve (typically the PSO result), fits it by least squares onto a
finer clamped uniform B-spline, and solves

.. math::

    \\min_{C_1..C_{n-2}} \\; (m-1) \\sum_{j=1}^{m-1} |P_j - P_{j-1}|^2
        + w \\, \\frac{1}{m} \\sum_{j} |C''(u_j)|^2,
    \\qquad P_j = C(u_j), \\; u_j = j / (m - 1),

subject to clearance at the ``m`` samples, control points inside the bounds (which, by the convex
hull property, keeps the whole curve inside), fixed start and goal, and optionally the curvature
bound and start / goal headings.

Why this objective
    The discrete energy ``(m-1) sum |dP|^2`` is at least ``(sum |dP|)^2`` (Cauchy-Schwarz) with
    equality at constant speed, so it is minimised by the shortest path traversed at constant
    speed. Unlike the sum of segment lengths it is a convex quadratic with a constant Hessian; IPOPT
    converges in tens of iterations where the length objective takes hundreds (it is not smooth at
    zero-length segments and leaves the parametrisation free). The bending term
    ``integral |C''|^2 du`` (weight ``w``, default 0) trades length for smoothness.

Units
    The NLP is posed in normalised coordinates ``(p - centre) / D`` (``D`` the world's diagonal)
    so that IPOPT's tolerances mean the same in every world; everything the caller sees is in
    world units.

Constraints (see :class:`RefineOptions`)
    * circles: ``((x - cx)^2 + (y - cy)^2 - R^2) / (2 R) >= 0`` with ``R = r + clearance + margin``,
      which is ``~ dist - R`` near the surface (well scaled);
    * polygons: split into convex pieces (the polygon itself if convex, else an ear-clipping
      triangulation); outside a piece with edge functions ``z_e = n_e . p - b_e`` (outward unit
      normals) iff ``max_e z_e > 0``, and ``max_e z_e`` is a lower bound of the distance to the
      piece. The smooth lower bound ``LSE_alpha(z) - log(E) / alpha <= max_e z_e`` is required to be
      at least ``clearance + margin``, which implies the true clearance. (With ``clearance > 0`` the
      offset piece has mitred rather than round corners: conservative near vertices.)
    * occupancy grids: ``sdf(p) >= clearance + margin + 1.0 r`` at every inner sample, ``sdf`` the
      interpolating bicubic spline of the grid's distance field (:meth:`OccupancyGrid.field`, the
      spline of ``smooth_distance``; fitted by FITPACK and handed to ``casadi.Function.bspline``,
      since CasADi's own ``interpolant`` fit takes minutes on 1000 x 1000 samples). ``1.0 r``
      (``r`` the resolution) is the field's error bound :data:`~hybridplan.grid.SMOOTH_CUBIC_ERROR`,
      so the exact clearance the certificate checks holds at the samples. The field covers the
      world's bounds when that is at most :data:`FULL_FIELD_SAMPLES` samples, else a crop around
      the warm start (:func:`.cache._grid_crop`); the control points are boxed into it;
    * each sample is constrained only by its ``k_nearest`` nearest circles and ``k_polygon``
      nearest polygon pieces (a cKDTree over circle centres), padded with inactive dummies, so the
      NLP grows linearly with the number of samples, not with the number of obstacles. After a
      solve the sets are recomputed; if a sample violates an obstacle that was not in its set, the
      NLP is solved again with the new sets in *trust-region* rounds: from a sample-feasible start
      each control point may move only so far that no sample can reach an obstacle outside its
      set (the distance to the first obstacle outside the set, see :func:`.geometry._trust_boxes`);
    * speed: no sample segment longer than ``max_speed_ratio`` times the average, so the curve
      cannot "tunnel" through an obstacle between two far-apart feasible samples;
    * curvature: ``0.98 kappa |C'|^3 -/+ (x'y'' - y'x'') >= 0`` at the samples.

Infeasible warm starts (the PSO's paths often clip obstacles between its samples)
    The initial curve is first *repaired* (:func:`.warm_start.repair_polyline`: each crossing of a
    cluster of overlapping circles is shifted to one side as a whole), then fitted. If the fit still enters
    circles, those circles start shrunk to where the warm start passes and grow back over three
    *continuation* solves, so the path is pushed out gradually rather than split across an
    obstacle. A warm start whose homotopy class is blocked (it threads between overlapping
    obstacles) cannot be fixed by a local method: the outcome is then not certified.

Margin
    The NLP sees only samples, and the certifier (:func:`hybridplan.certify.certify_curve`) is
    strict. Between two samples ``h`` apart (arc length) that lie on an offset circle of radius
    ``R``, a curve straighter than the circle dips inside it by at most the sagitta
    ``h^2 / (8 R)``; the default margin is ``1.5 h^2 / (8 R_min) + 1e-5 D``. If the certificate
    still fails, the samples are doubled and the margin doubled (``max_rounds`` in all).

Solver cache
    Each NLP is built once per *shape* -- ``(n_ctrl, degree, n_samples, k_nearest, k_polygon,
    piece edges, curvature on/off, start heading on/off, goal heading on/off)`` -- with start, goal,
    obstacle data, margins and weights as parameters, and kept in a module-level cache reused by
    every later plan (:func:`.cache.solver_cache_info`). A grid's field is baked into the NLP, so a
    shape with grids also carries each grid's identity (occupancy digest, resolution, origin) and crop:
    one build per map, crop and shape, reused by every query on that map (world centre and
    diagonal, clearance and margins are parameters).

casadi is imported lazily inside the functions of :mod:`.nlp` that need it, so ``import hybridplan``
(and importing this package) stays cheap.

Modules (each imports only the ones above it)
    * :mod:`.options` -- :class:`RefineOptions` (checked on construction) and :class:`RefineOutcome`;
    * :mod:`.geometry` -- the world in normalised units, polygon half-planes, the per-sample
      obstacle sets, trust boxes and sample violations;
    * :mod:`.warm_start` -- least-squares fit, repair of infeasible paths, the automatic ``n_ctrl``;
    * :mod:`.nlp` -- the CasADi NLP of one shape, its parameter vector, grid fields as CasADi
      B-splines (the only module importing casadi);
    * :mod:`.cache` -- the process-wide caches of built solvers and grid fields;
    * :mod:`.driver` -- :func:`refine` and its rounds.

``hybridplan.refine`` re-exports these names for older code.
"""

from ...geometry.decompose import convex_pieces
from .cache import clear_solver_cache, solver_cache_info
from .driver import refine
from .options import N_CTRL_BUCKETS, RefineOptions, RefineOutcome
from .warm_start import auto_n_ctrl, fit_curve, repair_polyline

__all__ = [
    "RefineOptions",
    "RefineOutcome",
    "refine",
    "fit_curve",
    "auto_n_ctrl",
    "repair_polyline",
    "solver_cache_info",
    "clear_solver_cache",
    "convex_pieces",
    "N_CTRL_BUCKETS",
]
