"""OMPL sampling-based planners as baselines: RRT*, Informed RRT*, BIT*, PRM* and RRT-Connect.

Registered methods
------------------
``rrtstar``, ``informed_rrtstar``, ``bitstar``, ``prmstar``, ``rrtconnect`` (all randomised), all
with the options :class:`OMPLOptions`; and the curvature-bounded ``rrtstar-dubins``,
``informed_rrtstar-dubins``, ``bitstar-dubins``, ``rrtconnect-dubins`` (OMPL ``DubinsStateSpace``,
forward only) and ``rrtstar-reedsshepp``, ``rrtconnect-reedsshepp`` (``ReedsSheppStateSpace``,
reversing allowed).

Modules: :mod:`.options` (options, planner tables), :mod:`.validators` (state and motion checks),
:mod:`.solve` (one planner run, in this process), :mod:`.isolation` (child process or watched
thread), :mod:`.methods` (registration, results). The geometry that needs no OMPL lives beside this
package: :mod:`hybridplan.baselines.steering` (Dubins / Reeds--Shepp pieces) and
:mod:`hybridplan.baselines.arcs` (arc distances).

Curvature-bounded methods
-------------------------
* Turning radius ``1 / max_curvature``; a scenario without a bound gets
  ``options.default_turning_radius`` (5 %) of the world's diagonal (``metrics["turning_radius"]``).
* Headings: ``scenario.start_heading`` / ``goal_heading`` where set (read with ``getattr``, ``None``
  = free). A free start heading points at the goal. A free goal heading is every heading: a
  ``GoalSpace`` over a same-type space pinned to the goal point (RRT*, RRT-Connect); Informed RRT*
  and BIT* need countable goals (a ``GoalSpace`` aborts their informed sampler), so they get
  ``options.goal_headings`` poses at evenly spaced headings (``metrics["goal_kind"]``).
* Motions are checked exactly (:func:`.validators.curved_motion_validator_class`): OMPL 2.x's
  bindings expose only a steering path's length, so the pieces are recomputed in Python and a
  motion whose pieces disagree with OMPL's length or interpolated midpoint is rejected
  (``metrics["steering_mismatches"]``; about 0.6 % of random Reeds--Shepp pairs, where OMPL picks
  another word of the same length; none for Dubins in our tests). Straights: exact segment
  distance; arcs: exact against circles and polygons, a sound chord+sagitta bound on grids.
* The result's ``path`` samples the arcs analytically (chords within ``1e-3`` radius of the arc);
  the poses ``(x, y, yaw)`` (yaw = the vehicle's heading, opposite to the direction of travel on
  reversing pieces) go to ``result.poses`` where the result type has the field, else to
  ``metrics["poses"]``. ``metrics["dubins_certified"]`` says whether every motion was checked
  exactly, the radius respects the bound and the headings match. ``feasible`` is still set by
  :func:`hybridplan.certified_result.certified_result` alone, whose polyline certificate rejects the turning vertices
  of any polyline when ``max_curvature`` is set: these methods are honestly not feasible there.

Budget
------
The planner's clock covers ``solve`` only: map loading in the child (``timings["map_load"]``), the
checkers' distance transforms and trees (``timings["setup"]``) and OMPL's set-up
(``timings["ompl_setup"]``) come before it, process start-up is ``timings["worker_startup"]``.

How the planners are set up
---------------------------
* The state space is OMPL's 2D ``RealVectorStateSpace`` bounded by the world's bounds.
* State validity is a plain Python callable: inside the bounds and ``world.clearance(p) >= clearance``.
* Motion validity (``motion_check="exact"``, the default) is an :class:`ompl.base.MotionValidator`
  subclass written in Python whose ``checkMotion`` asks :meth:`World.segment_clearance` for the *exact*
  distance of the segment to every obstacle. OMPL's own ``DiscreteMotionValidator`` only checks
  states every ``resolution * max_extent`` along a motion, so its paths can clip thin obstacles or
  corners; ``motion_check="ompl"`` keeps it, for comparisons.
* The optimisation objective is path length (``PathLengthOptimizationObjective``, cost threshold 0,
  so the anytime planners use the whole budget unless they prove optimality, as BIT* may).
* Whatever OMPL says, the path is certified by :func:`hybridplan.certified_result.certified_result` (exact segment
  clearance, bounds, and curvature where the scenario bounds it), which alone sets ``feasible``.

Facts about the OMPL 2.x nanobind bindings this module relies on
-----------------------------------------------------------------
* ``ompl.base.MotionValidator`` can be subclassed in Python (override ``checkMotion(s1, s2)``) and
  installed with ``SpaceInformation.setMotionValidator``; only the two-argument ``checkMotion`` is
  bound, so a planner needing the ``lastValid`` overload would abort the process (none of the five
  used here does; isolation contains the damage if one did).
* ``Planner.getPlannerProgressProperties()`` and ``ProblemDefinition.setIntermediateSolutionCallback``
  cannot be used (their ``std::function`` types are not converted). RRT*, Informed RRT* and BIT*
  expose ``bestCost()``, so their best-cost history is polled from a Python
  ``PlannerTerminationCondition`` callable, which OMPL evaluates once per planner iteration.
* PRM* grows its roadmap in the calling thread while a second C++ thread evaluates the termination
  condition; the bindings do not release the GIL in ``solve``, so a Python termination condition
  deadlocks PRM*. PRM* is therefore run with C++ ``timedPlannerTerminationCondition`` increments
  (its roadmap persists between ``solve`` calls) and its history is read between increments.
* ``ompl.util.RNG.setSeed`` is process-wide and only acts before the first random number, and OMPL
  ignores seed 0: the OMPL seed is ``seed % (2**32 - 1) + 1``. Reproducible seeded runs therefore need
  a fresh process, which ``isolation="process"`` (the default) provides.

Where a plan runs (``metrics["isolation"]``)
--------------------------------------------
* ``"spawn"``: a fresh interpreter started with :mod:`subprocess` (``python -c``, the caller's
  ``sys.path``; job and result are pickled through its stdin and stdout). Unlike a
  ``multiprocessing`` ``spawn`` child it never re-imports the caller's ``__main__``, so a script
  without an ``if __name__ == "__main__":`` guard runs once and just works. A child that does not
  answer within ``time_limit + worker_slack`` is killed (``FAILED``); a child whose parent died exits.
* ``"in-process"``: the planner runs in the calling process, in a watched thread:
  ``isolation="none"``; a daemonic process (a default Dask worker, a ``multiprocessing.Pool``
  worker), which by convention does not start children; or a child that could not be started.
  ``solve`` then stops on OMPL's own ``timedPlannerTerminationCondition`` (and ``max_iterations``)
  and, should it hang anyway, the caller gets ``FAILED`` after ``time_limit + worker_slack`` (the
  thread cannot be killed and is left behind). ``metrics["isolation_reason"]`` says why. The seed
  only acts if this process has not used OMPL yet (``metrics["seed_effective"]``; the message says
  so when it did not).
* A path from ``getSolutionPath()`` must be copied (``og.PathGeometric(path)``) before the planner is
  solved again or cleared; OMPL objects are released before returning, so nanobind reports no leaks
  at exit.
"""
from __future__ import annotations

from . import methods
from .isolation import _CHILD_BOOT, _child_main  # noqa: F401  (the child interpreter's entry point)
from .options import CURVED_PLANNERS, PLANNERS, OMPLOptions
from .solve import solve_ompl

__all__ = ["OMPLOptions", "PLANNERS", "CURVED_PLANNERS", "solve_ompl"]
