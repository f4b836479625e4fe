"""Exact shortest collision-free path among grown circles, polygons and occupancy grids: the
optimality oracle.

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
* the shortest path is found by A* on a *lazily built* graph (default, ``method="lazy"``, module
  :mod:`.lazy`) or by Dijkstra (``scipy.sparse.csgraph``) on the whole graph (``method="full"``,
  module :mod:`.full`). Both search the same graph with the same arithmetic and return the same length.

Occupancy grids enter as polygons: their occupied cells cut into rectangles, with nodes only at the
corners a shortest path may touch, and the tests at clearance zero that keep a path off the seams
between occupied cells (:mod:`.grid_cover`). A grid with many scattered corners (speckle noise)
makes a large graph: :func:`cached_shortest_path` then stops at :data:`GRID_WORK_LIMIT` and
:func:`supports` says no, so the planners use the lattice search of
:mod:`hybridplan.search.lattice` there; where the lattice finds no route or its curve is not
certified, :func:`patient_shortest_path` searches again up to :data:`GRID_RETRY_LIMIT`, and
:func:`known_shortest_path` gives ``plan()`` its result for the optimality gap.

The graph holds every shortest path because a locally shortest path in this free space bends only
along the (convex) boundaries of grown obstacles; corners where two grown obstacles, or an obstacle and
the bounds, meet are convex corners of the free space and are never visited. The bounds never need
edges of their own: a segment between two points in the box stays in the box, and an arc that
leaves the box is split there and its outside part dropped.

Speed
-----
The full graph has O(n^2) candidate bitangents. They are built in vectorised chunks; candidates whose
tangent point lies on a covered part of its disk are dropped at once (each disk's free arcs are
computed first), and the rest are tested against the grown circles by marching from both ends
through a uniform bucket grid of the circles, one cell-sized sub-segment per step, so that a blocked
segment is usually rejected after testing a few nearby circles. Polygons are then tested exactly,
only against the segments that reach their bounding box; the points and disks that may meet a
polygon are found the same way, through its grown box (by a k-d tree when there are many of both).

The lazy solver builds a disk's candidate segments only when A* (heuristic: the straight distance
to the goal) first expands a node on that disk, and collision-tests them in order of their A* key,
a batch at a time, so only the disks and segments near the optimal path are ever looked at (see
:mod:`.lazy`). A disk's table holds only the segments that are not provably blocked by a nearby
circle: per direction bin and side, the *reach* of its tangent rays is bounded from its nearest
circles (each circle evaluated only on the bins of the direction interval it can cover), rows
longer than their reach are dropped and far disks whose direction cone has no bin of reach above
their distance are never enumerated (:mod:`.reach`), so in crowded worlds a table costs about O(k)
instead of O(n). The rows whose possible blockers are all among the circles nearest to their disk
are collision-tested when the table is built (k-d tree); the others are left to the search. Tables
are built several at a time, for the disks the search is about to expand (:mod:`.tables`).
A disk's blocked arcs (O(k) for k overlapping neighbours) are built only when a query first
touches the disk (:mod:`.blocked_arcs`), so the preparation is a bucket grid and the lazy search
pays only for the disks near its expanded nodes; the full graph builds them all. Nodes dominated
along a free arc by an expanded node of the same disk are not expanded.

In worlds with reach bounds (:func:`.reach.use_compiled`: at least ``reach.MIN_DISKS`` disks, some
of them circles) the search's hot loops run compiled (:mod:`.compiled`, Numba): the reach bounds,
the candidate disks, the near test, the circles' segment test and the expansions' arc sweeps. They
give the NumPy passes' tables and path bit for bit and make the search at 300 to 1000 circles 1.7 to
2.4 times faster warm (the first call in a process pays Numba's load, about 0.5 s); smaller worlds
never load Numba (``reach.COMPILED = False`` runs the NumPy passes everywhere). See ``benchmarks/bench_oracle.py`` and ``benchmarks/bench_speed.py`` for times.

Modules: :mod:`.result` (result type, sampling), :mod:`.geometry` (bucket grid, tangents),
:mod:`.problem` (the prepared scenario and its collision tests), :mod:`.grid_cover` (occupancy
grids as rectangles, their corner nodes and seams), :mod:`.polygon_pass` (the
segment tests against every grown polygon at once), :mod:`.blocked_arcs` (blocked
arcs, built lazily), :mod:`.reach` (reach bounds), :mod:`.tables` (the lazy search's disk tables),
:mod:`.full`, :mod:`.lazy`, :mod:`.compiled` (the hot loops of crowded worlds, compiled).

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

import threading
from collections import OrderedDict
from functools import lru_cache

from .result import OracleResult, handles_obstacles, pieces_length, sample

__all__ = ["OracleResult", "shortest_path", "cached_shortest_path", "patient_shortest_path", "known_shortest_path",
           "clear_caches", "supports", "sample", "pieces_length", "GRID_WORK_LIMIT", "GRID_RETRY_LIMIT"]

METHODS = ("lazy", "full")

#: the most tangent-table rows :func:`cached_shortest_path` builds on a world with occupancy grids
#: before it stops (status ``"work_limit"``). Measured: the example maps build 3 300 to 14 800 rows
#: (field, 3 013 corners: 0.5 s); 1000 x 1000 maps with 0.05 % and 0.1 % speckle noise build 167 000
#: rows in 1.9 s and 500 000 in 6.5 s (about 12 us a row), while the lattice search takes 0.3 s on
#: either; stopping at this limit costs about 0.4 s
GRID_WORK_LIMIT = 1 << 15
#: the work limit of the second search (:func:`patient_shortest_path`), for the worlds where the
#: first one stopped and the lattice route is missing or not certified: 8 times as many rows
#: (seconds, where the planner would otherwise fail; the mixed worlds of
#: ``benchmarks/bench_grid_worlds.py`` take up to 6 s)
GRID_RETRY_LIMIT = 1 << 18


def supports(scenario) -> bool:
    """Whether the oracle solves ``scenario`` for the planners: every obstacle is a circle, a polygon
    or an occupancy grid, and on a world with grids :func:`cached_shortest_path` finished within
    :data:`GRID_WORK_LIMIT` (it is run, and cached, to find out).

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    bool
    """
    if not handles_obstacles(scenario):
        return False
    return not scenario.world.grids or cached_shortest_path(scenario).status != "work_limit"


def shortest_path(scenario, *, tol: float = 1e-10, max_angle_step: float = 0.02,
                  method: str = "lazy", work_limit: int | None = None) -> OracleResult:
    """Exact shortest collision-free path of a scenario with circle, polygon and occupancy-grid obstacles.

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
    method : {"lazy", "full"}
        ``"lazy"``: A* on the tangent graph, generating a node's edges only when it is expanded;
        ``"full"``: Dijkstra on the whole tangent graph (every bitangent of every pair of disks). Both
        search the same graph and return the same length.
    work_limit : int, optional
        Stop with status ``"work_limit"`` once the lazy search's tables hold more rows (candidate
        segments) than this, or, with ``"full"``, when the whole graph would have more bitangents;
        ``None``: no limit.

    Returns
    -------
    OracleResult

    Raises
    ------
    ScenarioError
        If an obstacle is not a circle, a polygon or an occupancy grid.
    ValueError
        If ``method`` is not one of :data:`METHODS`.
    """
    from .problem import shared_problem

    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    shared = shared_problem(scenario, tol)
    with shared.lock:     # the world's prepared problem grows as the search goes
        return _solve(scenario, shared, tol, max_angle_step, method, work_limit)


def _solve(scenario, shared, tol, max_angle_step, method, work_limit):
    from .problem import prepare

    prep = prepare(scenario, tol, shared)
    if isinstance(prep, OracleResult):
        return prep
    prob, S, G = prep
    if method == "full":
        from .full import solve_full

        if work_limit is not None and 2 * prob.m * (prob.m - 1) > work_limit:
            return OracleResult("work_limit", f"the full tangent graph of {prob.m} disks would have more than "
                                f"{work_limit} bitangents (the work limit)")
        return solve_full(scenario, prob, S, G, max_angle_step)
    from .lazy import solve_lazy

    return solve_lazy(scenario, prob, S, G, max_angle_step, work_limit)


@lru_cache(maxsize=32)
def cached_shortest_path(scenario) -> OracleResult:
    """:func:`shortest_path` with default settings, cached per scenario (scenarios are immutable);
    on worlds with occupancy grids with the work limit :data:`GRID_WORK_LIMIT`.

    ``plan()`` (for the optimality gap) and the hybrid method's fallback share it, so a plan never
    solves the same oracle twice.
    """
    return shortest_path(scenario, work_limit=GRID_WORK_LIMIT if scenario.world.grids else None)


#: the longer searches' results, the last :data:`_PATIENT_KEPT` scenarios (:func:`patient_shortest_path`;
#: threads share it under the lock)
_patient: OrderedDict = OrderedDict()
_patient_lock = threading.Lock()
_PATIENT_KEPT = 8


def patient_shortest_path(scenario) -> OracleResult:
    """:func:`cached_shortest_path`, and where it stopped at its work limit, the search again with
    :data:`GRID_RETRY_LIMIT` (it starts over, on the world's shared prepared problem: the blocked
    arcs and the collision answers of the first search are not computed again); cached per
    scenario. For the planners' last resort, where the lattice route is missing or its curve is not
    certified (:func:`supports` still says no; :func:`known_shortest_path` gives its result).
    """
    first = cached_shortest_path(scenario)
    if first.status != "work_limit":
        return first
    with _patient_lock:
        res = _patient.get(scenario)
        if res is not None:
            _patient.move_to_end(scenario)
            return res
    res = shortest_path(scenario, work_limit=GRID_RETRY_LIMIT)  # (outside the lock: it takes seconds)
    with _patient_lock:
        _patient[scenario] = res
        while len(_patient) > _PATIENT_KEPT:
            _patient.popitem(last=False)
    return res


def known_shortest_path(scenario) -> OracleResult:
    """The oracle's answer with no work past the planners' limit: :func:`cached_shortest_path`'s, or
    where it stopped, the longer search's if one ran for this scenario (for ``plan()``'s gap)."""
    first = cached_shortest_path(scenario)
    if first.status != "work_limit":
        return first
    with _patient_lock:
        return _patient.get(scenario, first)


def clear_caches() -> None:
    """Forget the cached results (:func:`cached_shortest_path`, :func:`patient_shortest_path`) and
    the prepared worlds that later queries share (:func:`.problem.shared_problem`): a benchmark
    timing a fresh world calls it first."""
    from .problem import _shared

    cached_shortest_path.cache_clear()
    with _patient_lock:
        _patient.clear()
    _shared.cache_clear()
