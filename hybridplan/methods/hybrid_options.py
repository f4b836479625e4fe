"""Options of the composite methods ``hybrid``, ``refine`` and ``graph+refine``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..errors import OptionsError
from .swarm import SeedPlannerOptions
from .registry import coerce_options
from ..search.corridor_refine import CorridorOptions
from ..search.refine import RefineOptions
from ..validation import check_float

__all__ = ["HybridOptions", "RefineMethodOptions", "GraphRefineOptions", "PSO_TIME_SHARE"]

#: share of a time limit the PSO may use in ``hybrid`` (the rest is left for the refinement)
PSO_TIME_SHARE = 0.6


def _coerce(value: Any, typ: type, name: str):
    if value is None or isinstance(value, Mapping):
        return coerce_options(typ, value, name)
    if not isinstance(value, typ):
        raise OptionsError(name, f"a {typ.__name__} or a dict of its fields", value)
    return value


@dataclass(frozen=True)
class HybridOptions:
    """Options of method ``hybrid`` (:mod:`hybridplan.methods.hybrid`).

    Attributes
    ----------
    pso : SeedPlannerOptions
        The global search (defaults: the seed paper's PSO over 3 free B-spline control points).
    corridor : CorridorOptions
        The corridor refinement of every route (see
        :class:`hybridplan.search.corridor_refine.CorridorOptions`).
    refine : RefineOptions
        The IPOPT refinement (see :class:`hybridplan.refine.RefineOptions`): the curvature polish,
        the refinement of Dubins-joined routes, and the fallback on occupancy grids.

    The remaining options steer only that IPOPT fallback (:func:`run_nlp_hybrid`, used when no
    corridor curve is certified on a world with occupancy grids):

    multistart : int, default 1
        PSO solutions of distinct homotopy classes to refine (the best of each class, by PSO cost);
        the shortest certified refinement wins.
    fallback : {"graph", "none"}, default "graph"
        What seeds the refinement when the PSO finds no certified path (dense worlds, narrow
        passages, doors and aisles: three free control points cannot thread them): ``"graph"``
        refines the exact tangent-graph path instead on circle and polygon worlds (the oracle also
        proves a walled-off goal unreachable at once), and on worlds with occupancy grids (which
        the oracle does not support) the shortcut lattice path of
        :func:`hybridplan.search.lattice.grid_search`; that search proves a goal unreachable only when
        start and goal are separated even in its over-approximation of the free space, and
        otherwise reports "no path found on the search grid" (the result is then ``APPROXIMATE`` or
        ``FAILED``, never ``INFEASIBLE``). ``"none"`` refines the colliding PSO path and hopes.
    route_tolerance : float or None, default 0.005
        Where the exact oracle applies, a certified refinement more than this fraction longer than
        the exact optimum means the PSO chose a longer route around the obstacles, which a local
        refinement cannot change: the tangent-graph route is then refined too and the shorter
        certified path kept. ``None`` turns the check off (the seed method's route stands).
    """

    pso: SeedPlannerOptions = field(default_factory=SeedPlannerOptions)
    refine: RefineOptions = field(default_factory=RefineOptions)
    multistart: int = 1
    fallback: str = "graph"
    route_tolerance: float | None = 0.005
    corridor: CorridorOptions = field(default_factory=CorridorOptions)

    def __post_init__(self):
        object.__setattr__(self, "pso", _coerce(self.pso, SeedPlannerOptions, "pso"))
        object.__setattr__(self, "corridor", _coerce(self.corridor, CorridorOptions, "corridor"))
        object.__setattr__(self, "refine", _coerce(self.refine, RefineOptions, "refine"))
        m = self.multistart
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or not (1 <= m <= 64):
            raise OptionsError("multistart", "an integer in [1, 64]", m)
        if self.fallback not in ("graph", "none"):
            raise OptionsError("fallback", "'graph' or 'none'", self.fallback)
        if self.route_tolerance is not None:
            check_float(self.route_tolerance, "route_tolerance", 0.0)


@dataclass(frozen=True)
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
    """

    initial_control_points: Any = None
    degree: int = 3
    refine: RefineOptions = field(default_factory=RefineOptions)

    def __post_init__(self):
        object.__setattr__(self, "refine", _coerce(self.refine, RefineOptions, "refine"))
        d = self.degree
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 1:
            raise OptionsError("degree", "an integer >= 1", d)
        cp = self.initial_control_points
        if cp is not None:
            try:
                arr = np.asarray(cp, dtype=float)
            except (TypeError, ValueError):
                raise OptionsError("initial_control_points", "a sequence of (x, y) points", cp) from None
            if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2:
                raise OptionsError("initial_control_points", "an array of shape (n, 2), n >= 2", arr.shape)
            if not np.all(np.isfinite(arr)):
                raise OptionsError("initial_control_points", "finite coordinates", cp)
            if len(arr) < d + 1 and len(arr) != 2:
                raise OptionsError("initial_control_points", f"at least degree + 1 = {d + 1} points", len(arr))
            # stored as nested tuples: hashable, and JSON-friendly in the result's options
            object.__setattr__(self, "initial_control_points", tuple((float(x), float(y)) for x, y in arr))


@dataclass(frozen=True)
class GraphRefineOptions:
    """Options of method ``graph+refine``.

    Attributes
    ----------
    refine : RefineOptions
    """

    refine: RefineOptions = field(default_factory=RefineOptions)

    def __post_init__(self):
        object.__setattr__(self, "refine", _coerce(self.refine, RefineOptions, "refine"))
