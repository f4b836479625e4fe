"""Options of the composite methods ``hybrid``, ``refine`` and ``graph+refine``."""

from __future__ import annotations

from typing import Any

from ..options import Int, OneOf, Points, Real, fail, nested, option, options_dataclass
from .swarm import SeedPlannerOptions
from ..search.corridor_refine import CorridorOptions
from ..search.refine import RefineOptions

__all__ = ["HybridOptions", "RefineMethodOptions", "GraphRefineOptions", "PSO_TIME_SHARE"]

#: share of a time limit the PSO may use in ``hybrid`` (the rest is left for the refinement)
PSO_TIME_SHARE = 0.6


@options_dataclass
class HybridOptions:
    """Options of method ``hybrid`` (:mod:`hybridplan.methods.hybrid`).

    Attributes
    ----------
    pso : SeedPlannerOptions
        The global search (defaults: the seed paper's PSO over 3 free B-spline control points).
    global_search : {"when_needed", "always"}, default "when_needed"
        When the PSO runs. ``"when_needed"``: only where its result can change the plan -- when the
        exact tangent-graph route's refinement does not settle it (a curvature bound, occupancy
        grids, a route that could not be certified, a refinement more than ``route_tolerance``
        longer than the exact optimum). Where the exact route's refinement is certified without a
        curvature bound, the exact route is the shortest homotopy class, so no PSO class can win,
        and the PSO's own curve could only win by being shorter than that refinement, which is
        within ``route_tolerance`` of the optimum: the PSO is skipped. ``stages`` then has no
        ``"pso"`` entry, ``timings`` no ``"pso"``, the metric ``pso_length`` is ``None`` and the
        plan does not depend on ``seed``. A goal the oracle proves unreachable needs no PSO either
        (the result then has no path).
        ``"always"``: run it first, as the seed method does.
    corridor : CorridorOptions
        The corridor refinement of every route (see
        :class:`hybridplan.search.corridor_refine.CorridorOptions`).
    refine : RefineOptions
        The IPOPT refinement (see :class:`hybridplan.search.refine.RefineOptions`): the curvature polish,
        the refinement of Dubins-joined routes, and the fallback on occupancy grids.

    The remaining options steer only that IPOPT fallback (:func:`run_nlp_hybrid`, used when no
    corridor curve is certified on a world with occupancy grids):

    multistart : int, default 1
        PSO solutions of distinct homotopy classes to refine (the best of each class, by PSO cost);
        the shortest certified refinement wins.
    fallback : {"graph", "none"}, default "graph"
        What seeds the refinement when the PSO finds no certified path (dense worlds, narrow
        passages, doors and aisles: three free control points cannot thread them): ``"graph"``
        refines the exact tangent-graph path instead (the oracle also proves a walled-off goal
        unreachable at once), and on worlds the oracle does not solve (an occupancy grid past its
        work limit, :func:`hybridplan.search.oracle.supports`) the shortcut lattice path of
        :func:`hybridplan.search.lattice.grid_search`; that search proves a goal unreachable only when
        start and goal are separated even in its over-approximation of the free space, and
        otherwise reports "no path found on the search grid" (the result is then ``APPROXIMATE`` or
        ``FAILED``, never ``INFEASIBLE``). ``"none"`` refines the colliding PSO path and hopes.
    route_tolerance : float or None, default 0.005
        Where the exact oracle applies, a certified refinement more than this fraction longer than
        the exact optimum means the PSO chose a longer route around the obstacles, which a local
        refinement cannot change: the tangent-graph route is then refined too and the shorter
        certified path kept. ``None`` turns the check off (the seed method's route stands). In the
        default method a corridor refinement that far above the optimum makes the PSO's curve
        wanted (``global_search``).
    """

    pso: SeedPlannerOptions = nested(SeedPlannerOptions)
    global_search: str = option("when_needed", OneOf(("when_needed", "always")))
    refine: RefineOptions = nested(RefineOptions)
    multistart: int = option(1, Int(1, 64))
    fallback: str = option("graph", OneOf(("graph", "none")))
    route_tolerance: float | None = option(0.005, Real(0.0, optional=True))
    corridor: CorridorOptions = nested(CorridorOptions)


@options_dataclass
class RefineMethodOptions:
    """Options of method ``refine``.

    Attributes
    ----------
    initial_control_points : sequence of (x, y) or None, default None
        Control points of the initial clamped uniform B-spline (``None``: the straight line from
        start to goal). Its ends are replaced by the scenario's start and goal.
    degree : int, default 3
        Degree of the initial B-spline.
    refine : RefineOptions
        The IPOPT refinement (see :class:`hybridplan.search.refine.RefineOptions`).
    """

    initial_control_points: Any = option(None, Points(2, optional=True))
    degree: int = option(3, Int(1))
    refine: RefineOptions = nested(RefineOptions)

    def _check(self):
        cp, d = self.initial_control_points, self.degree
        if cp is not None and len(cp) < d + 1 and len(cp) != 2:
            fail("initial_control_points", f"at least degree + 1 = {d + 1} points", len(cp))


@options_dataclass
class GraphRefineOptions:
    """Options of method ``graph+refine``.

    Attributes
    ----------
    refine : RefineOptions
        The IPOPT refinement of the exact tangent-graph path (see
        :class:`hybridplan.search.refine.RefineOptions`).
    """

    refine: RefineOptions = nested(RefineOptions)
