"""OMPL sampling-based planners as baselines: RRT*, Informed RRT*, BIT*, PRM* and RRT-Connect.

Registered methods
------------------
``rrtstar``, ``informed_rrtstar``, ``bitstar``, ``prmstar``, ``rrtconnect`` (all randomised), all
with the options :class:`OMPLOptions`.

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
* Whatever OMPL says, the path is certified by :func:`hybridplan.assemble.finish` (exact segment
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

import dataclasses
import gc
import math
import threading
import time
from dataclasses import dataclass
from functools import lru_cache
from numbers import Integral, Real
from typing import Any, Callable

import numpy as np

from ..assemble import finish
from ..errors import OptionsError
from ..registry import register_method
from ..result import PlanResult, Status
from ..scenario import Scenario

__all__ = ["OMPLOptions", "PLANNERS", "solve_ompl"]

#: method name -> (OMPL class name in ``ompl.geometric``, whether it is an anytime optimiser)
PLANNERS: dict[str, tuple[str, bool]] = {
    "rrtstar": ("RRTstar", True),
    "informed_rrtstar": ("InformedRRTstar", True),
    "bitstar": ("BITstar", True),
    "prmstar": ("PRMstar", True),
    "rrtconnect": ("RRTConnect", False),
}

_DESCRIPTIONS = {
    "rrtstar": "OMPL RRT* (asymptotically optimal tree), exact segment collision checks",
    "informed_rrtstar": "OMPL Informed RRT* (RRT* sampling the informed ellipse), exact segment checks",
    "bitstar": "OMPL BIT* (batch informed trees), exact segment collision checks",
    "prmstar": "OMPL PRM* (asymptotically optimal roadmap), exact segment collision checks",
    "rrtconnect": "OMPL RRT-Connect (bidirectional, first solution only), exact segment checks",
}

_OBJECTIVES = ("length",)
_ISOLATIONS = ("process", "none")
_MOTION_CHECKS = ("exact", "ompl")

# OMPL's seed is an unsigned 32-bit value and 0 means "no seed"
_OMPL_SEED_MODULUS = 2**32 - 1


def _is_number(x: Any) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def _is_int(x: Any) -> bool:
    return isinstance(x, Integral) and not isinstance(x, bool)


@dataclass(frozen=True)
class OMPLOptions:
    """Options of the OMPL baselines (``rrtstar``, ``informed_rrtstar``, ``bitstar``, ``prmstar``, ``rrtconnect``).

    Parameters
    ----------
    time_limit : float, default 1.0
        Planning budget of OMPL's ``solve`` in seconds, > 0. ``plan(..., time_limit=...)`` overrides
        it. The anytime planners use all of it (BIT* may stop early when it proves its path
        optimal); RRT-Connect stops at its first solution. Process start-up and simplification are
        not counted (they are reported in ``timings["worker_startup"]`` and ``timings["simplify"]``).
    range : float or None, default None
        Longest motion added to a tree in one step, metres, > 0 (``setRange``; RRT*, Informed RRT*
        and RRT-Connect). ``None`` keeps OMPL's default (20 % of the space's maximum extent).
        Ignored by BIT* and PRM* (recorded in ``metrics["ignored_options"]``).
    goal_bias : float or None, default None
        Probability in ``[0, 1]`` of sampling the goal (``setGoalBias``; RRT* and Informed RRT*).
        ``None`` keeps OMPL's default (0.05). Ignored by the other planners.
    objective : {"length"}, default "length"
        Optimisation objective: ``"length"`` is OMPL's ``PathLengthOptimizationObjective``.
        RRT-Connect is not an optimiser and ignores it.
    simplify : bool, default False
        Post-process the path with OMPL's ``PathSimplifier``: ``simplifyMax`` (shortcutting and
        vertex reduction until no improvement) followed by ``smoothBSpline``. Each stage is
        re-checked segment by segment with the exact checker; a stage whose output fails is dropped
        (``metrics["simplified"]`` says which stage was kept). Its time is ``timings["simplify"]``.
    isolation : {"process", "none"}, default "process"
        ``"process"`` runs every plan in a fresh child interpreter, so the OMPL seed takes
        effect (seeded runs are reproducible) and a crash or hang of OMPL cannot take the caller
        down: a worker that does not answer within ``time_limit + worker_slack`` seconds is killed
        and the result is ``FAILED``. In a daemonic process (a default Dask worker) the plan runs
        in-process instead (see the module notes; ``metrics["isolation"]`` tells which way it ran).
        ``"none"`` runs in the calling process: faster to start, but OMPL's seed only takes effect
        for the first OMPL run of the process (``metrics["seed_effective"]`` tells).
    motion_check : {"exact", "ompl"}, default "exact"
        ``"exact"``: motions are checked by exact segment-to-obstacle distance. ``"ompl"``: OMPL's
        discrete ``DiscreteMotionValidator`` (states every ``check_resolution`` of the space's
        extent), which can clip obstacles -- for comparisons only; the certifier still judges the path.
    check_resolution : float or None, default None
        Resolution of OMPL's discrete motion check as a fraction of the space's maximum extent, in
        ``(0, 1]`` (``setStateValidityCheckingResolution``; OMPL's default 0.01 when ``None``). Only
        used with ``motion_check="ompl"``.
    interpolate : int or None, default None
        When set (>= 2), the final path is resampled by ``PathGeometric.interpolate(n)`` to at least
        ``n`` evenly spread vertices along the same polyline (the geometry does not change).
    max_iterations : int or None, default None
        Stop after this many planner iterations (termination-condition evaluations), >= 1, or at the
        time limit, whichever comes first. With a fresh process this makes the anytime planners'
        result independent of machine speed. Not supported by ``prmstar`` (its termination condition
        must be a C++ timer, see the module notes).
    worker_slack : float, default 30.0
        Seconds beyond ``time_limit`` that a child process is given (start-up, set-up,
        simplification) before it is considered hung and killed, > 0; in-process runs are reported
        ``FAILED`` after the same time.
    """

    time_limit: float = 1.0
    range: float | None = None
    goal_bias: float | None = None
    objective: str = "length"
    simplify: bool = False
    isolation: str = "process"
    motion_check: str = "exact"
    check_resolution: float | None = None
    interpolate: int | None = None
    max_iterations: int | None = None
    worker_slack: float = 30.0

    def __post_init__(self):
        def positive(name, value, *, optional):
            if value is None and optional:
                return
            if not _is_number(value) or not math.isfinite(float(value)) or float(value) <= 0:
                raise OptionsError(f"options.{name}", ("None or " if optional else "") + "a finite number > 0", value)

        positive("time_limit", self.time_limit, optional=False)
        positive("range", self.range, optional=True)
        positive("worker_slack", self.worker_slack, optional=False)
        if self.goal_bias is not None and (
            not _is_number(self.goal_bias) or not (0.0 <= float(self.goal_bias) <= 1.0)
        ):
            raise OptionsError("options.goal_bias", "None or a number in [0, 1]", self.goal_bias)
        if self.objective not in _OBJECTIVES:
            raise OptionsError("options.objective", f"one of {list(_OBJECTIVES)}", self.objective)
        if not isinstance(self.simplify, (bool, np.bool_)):
            raise OptionsError("options.simplify", "a bool", self.simplify)
        if self.isolation not in _ISOLATIONS:
            raise OptionsError("options.isolation", f"one of {list(_ISOLATIONS)}", self.isolation)
        if self.motion_check not in _MOTION_CHECKS:
            raise OptionsError("options.motion_check", f"one of {list(_MOTION_CHECKS)}", self.motion_check)
        if self.check_resolution is not None and (
            not _is_number(self.check_resolution) or not (0.0 < float(self.check_resolution) <= 1.0)
        ):
            raise OptionsError("options.check_resolution", "None or a number in (0, 1]", self.check_resolution)
        if self.interpolate is not None and (not _is_int(self.interpolate) or self.interpolate < 2):
            raise OptionsError("options.interpolate", "None or an integer >= 2", self.interpolate)
        if self.max_iterations is not None and (not _is_int(self.max_iterations) or self.max_iterations < 1):
            raise OptionsError("options.max_iterations", "None or an integer >= 1", self.max_iterations)


# ---------------------------------------------------------------------------------------------
# the OMPL side (runs in the worker process, or in-process with isolation="none")
# ---------------------------------------------------------------------------------------------

#: whether this process has already seeded OMPL's RNG (a later seed has no effect)
_SEEDED_IN_PROCESS = False
_SEED_LOCK = threading.Lock()


def _ompl_seed(seed: int) -> int:
    return int(seed) % _OMPL_SEED_MODULUS + 1


@lru_cache(maxsize=1)
def _exact_motion_validator_class():
    """The Python ``MotionValidator`` subclass (defined lazily so ``import ompl`` stays lazy)."""
    import ompl.base as ob

    class ExactMotionValidator(ob.MotionValidator):
        """``checkMotion`` by exact segment distance: ``segment_clearance >= clearance`` and in bounds."""

        def __init__(self, si, world, clearance):
            super().__init__(si)
            self._world = world
            self._clearance = float(clearance)
            self.calls = 0

        def checkMotion(self, s1, s2):  # noqa: N802 (OMPL's name)
            self.calls += 1
            a = np.array((s1[0], s1[1]))
            b = np.array((s2[0], s2[1]))
            # the bounds are a box, so a segment is inside when both ends are
            if self._world.bounds_margin(a) < 0 or self._world.bounds_margin(b) < 0:
                return False
            return bool(self._world.segment_clearance(a, b) >= self._clearance)

    return ExactMotionValidator


def _path_states(path) -> np.ndarray:
    n = path.getStateCount()
    out = np.empty((n, 2))
    for i in range(n):
        s = path.getState(i)
        out[i, 0], out[i, 1] = s[0], s[1]
    return out


def _polyline_valid(points: np.ndarray, scenario: Scenario) -> bool:
    """Exact check of a polyline (same test as the motion validator, all segments at once)."""
    w = scenario.world
    if len(points) < 2 or not np.all(np.isfinite(points)) or np.any(w.bounds_margin(points) < 0):
        return False
    return bool(np.min(w.segment_clearance(points[:-1], points[1:])) >= scenario.clearance)


def _fix_endpoints(points: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Make the first and last vertices *equal* start and goal.

    OMPL copies the start state, and a ``GoalState`` is satisfied within a tolerance of machine
    epsilon, so the ends normally coincide already; a tiny difference is snapped, a larger one (not
    expected) gets the exact point appended so the certifier judges the extra segment.
    """
    pts = [p for p in points]
    tol = 1e-9 * max(1.0, float(np.max(np.abs(np.concatenate([start, goal])))))
    if np.linalg.norm(pts[0] - start) <= tol:
        pts[0] = start.copy()
    else:
        pts.insert(0, start.copy())
    if np.linalg.norm(pts[-1] - goal) <= tol:
        pts[-1] = goal.copy()
    else:
        pts.append(goal.copy())
    return np.asarray(pts, dtype=float)


def solve_ompl(
    planner: str,
    scenario: Scenario,
    options: OMPLOptions,
    seed: int | None,
    budget: float,
    on_progress: Callable[[float, float], Any] | None = None,
) -> dict:
    """Run one OMPL planner in the current process and return plain data.

    This is the worker of every method of this module (called directly with ``isolation="none"``,
    in a fresh process otherwise). It never raises for planner failures.

    Parameters
    ----------
    planner : str
        A key of :data:`PLANNERS`.
    scenario : Scenario
    options : OMPLOptions
    seed : int or None
        Seeds OMPL's process-wide RNG if this process has not drawn random numbers yet.
    budget : float
        Seconds for ``solve``.
    on_progress : callable, optional
        ``on_progress(elapsed, best_cost)`` at each improvement of the best cost, as it happens.

    Returns
    -------
    dict
        ``path`` (``(n, 2)`` ndarray or ``None``), ``ompl_status`` (str), ``solved`` (bool),
        ``timings``, ``history`` (``time``, ``best_cost``), ``metrics``, ``message``, ``work_time``.
    """
    global _SEEDED_IN_PROCESS
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    t_work = time.perf_counter()
    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    class_name, anytime = PLANNERS[planner]
    metrics: dict[str, Any] = {"motion_check": options.motion_check, "ompl_planner": class_name}
    seed_effective = False
    with _SEED_LOCK:
        if seed is not None:
            metrics["ompl_seed"] = _ompl_seed(seed)
            if not _SEEDED_IN_PROCESS:
                ou.RNG.setSeed(_ompl_seed(seed))
                seed_effective = True
        # after any OMPL run the RNG has started, so a later seed in this process is ignored
        _SEEDED_IN_PROCESS = True
    metrics["seed_effective"] = seed_effective

    timings: dict[str, float] = {}
    history: dict[str, list] = {"time": [], "best_cost": []}
    world = scenario.world
    clearance = float(scenario.clearance)
    start = np.asarray(scenario.start, dtype=float)
    goal = np.asarray(scenario.goal, dtype=float)

    # -- set-up ----------------------------------------------------------------------------------
    t0 = time.perf_counter()
    x0, y0, x1, y1 = world.bounds
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setHigh(0, x1)
    bounds.setLow(1, y0)
    bounds.setHigh(1, y1)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    n_state_checks = [0]

    def state_valid(s) -> bool:
        n_state_checks[0] += 1
        p = np.array((s[0], s[1]))
        return bool(world.bounds_margin(p) >= 0 and world.clearance(p) >= clearance)

    ss.setStateValidityChecker(state_valid)
    si = ss.getSpaceInformation()
    validator = None
    if options.motion_check == "exact":
        # The validator is built on a throw-away SpaceInformation: the bindings make a Python
        # MotionValidator keep its constructor's `si` alive while `si` holds the validator, a
        # reference cycle through C++ that gc cannot break (nanobind then reports leaks at exit).
        # The base class uses its `si` only for motion counters, and checkMotion is ours.
        validator = _exact_motion_validator_class()(ob.SpaceInformation(space), world, clearance)
        si.setMotionValidator(validator)
    elif options.check_resolution is not None:
        si.setStateValidityCheckingResolution(float(options.check_resolution))
    # states allocated from the SimpleSetup's own space (and never freed by us: OMPL owns them)
    st_space = ss.getStateSpace()
    s_start = st_space.allocState()
    s_goal = st_space.allocState()
    s_start[0], s_start[1] = float(start[0]), float(start[1])
    s_goal[0], s_goal[1] = float(goal[0]), float(goal[1])
    ss.setStartAndGoalStates(s_start, s_goal)
    objective = ob.PathLengthOptimizationObjective(si)
    ss.setOptimizationObjective(objective)
    pl = getattr(og, class_name)(si)
    ignored = []
    if options.range is not None:
        if hasattr(pl, "setRange"):
            pl.setRange(float(options.range))
        else:
            ignored.append("range")
    if options.goal_bias is not None:
        if hasattr(pl, "setGoalBias"):
            pl.setGoalBias(float(options.goal_bias))
        else:
            ignored.append("goal_bias")
    if not anytime:
        ignored.append("objective")
    metrics["ignored_options"] = ignored
    ss.setPlanner(pl)
    ss.setup()
    timings["ompl_setup"] = time.perf_counter() - t0

    # -- solve -------------------------------------------------------------------------------------
    has_best_cost = hasattr(pl, "bestCost")
    best = [math.inf]
    first = [None]
    iterations = [0]

    def record(elapsed: float, cost: float) -> None:
        if cost < best[0]:
            best[0] = cost
            if first[0] is None:
                first[0] = elapsed
            history["time"].append(elapsed)
            history["best_cost"].append(cost)
            if on_progress is not None:
                on_progress(elapsed, cost)

    t_solve = time.perf_counter()
    deadline = t_solve + budget
    status = None
    if planner == "prmstar":
        # a Python termination condition would deadlock PRM*'s solution thread (module notes), so
        # solve in C++-timed increments; the roadmap persists between calls
        increment = max(0.005, budget / 50.0)
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                break
            status = ss.solve(ob.timedPlannerTerminationCondition(min(increment, remaining)))
            iterations[0] += 1
            if ss.haveExactSolutionPath():
                # copy before the next solve (holding OMPL's own path across solves aborts)
                p = og.PathGeometric(ss.getSolutionPath())
                record(time.perf_counter() - t_solve, float(p.length()))
                del p
    else:
        max_it = options.max_iterations

        def terminate() -> bool:
            iterations[0] += 1
            now = time.perf_counter()
            if has_best_cost:
                c = pl.bestCost().value()
                if c < best[0]:
                    record(now - t_solve, float(c))
            return now >= deadline or (max_it is not None and iterations[0] >= max_it)

        # OMPL's own timer as well as ours: the budget holds even if the Python condition is
        # evaluated late (the watched in-process runs rely on it)
        py_ptc = ob.PlannerTerminationCondition(terminate)
        timed = ob.timedPlannerTerminationCondition(budget)
        ptc = ob.plannerOrTerminationCondition(py_ptc, timed)
        status = ss.solve(ptc)
        del ptc, py_ptc, timed  # (kept alive, they would be reported as leaks at exit)
    timings["solve"] = time.perf_counter() - t_solve
    solved = bool(status is not None and ss.haveExactSolutionPath())
    if status is None:
        ompl_status = "not run"
    elif solved and planner == "prmstar":
        # the last PRM* increment may report less than the roadmap's best (an earlier exact solution)
        ompl_status = "Exact solution"
    else:
        ompl_status = status.asString()

    # -- extract (and simplify) ---------------------------------------------------------------------
    path_pts = None
    message = f"OMPL {class_name}: {ompl_status}"
    t_simp = time.perf_counter()
    if solved:
        path = og.PathGeometric(ss.getSolutionPath())
        raw = _path_states(path)
        metrics["ompl_path_length"] = float(path.length())
        if first[0] is None:  # RRT-Connect (no bestCost): its only solution ends the solve
            record(timings["solve"], float(path.length()))
        path_pts = raw
        if options.simplify:
            simplifier = og.PathSimplifier(si, ss.getGoal(), objective)
            simplifier.simplifyMax(path)
            shortcut = _path_states(path)
            simplifier.smoothBSpline(path)
            smooth = _path_states(path)
            del simplifier
            # OMPL checks its own edits with the installed validator; re-check exactly anyway
            if _polyline_valid(smooth, scenario):
                path_pts, metrics["simplified"] = smooth, "smoothed"
            elif _polyline_valid(shortcut, scenario):
                path_pts, metrics["simplified"] = shortcut, "shortcut"
            else:
                metrics["simplified"] = "raw"
        if options.interpolate is not None:
            dense = og.PathGeometric(si)
            for q in path_pts:
                s = st_space.allocState()
                s[0], s[1] = float(q[0]), float(q[1])
                dense.append(s)
            dense.interpolate(int(options.interpolate))
            path_pts = _path_states(dense)
            del dense
        del path
        path_pts = _fix_endpoints(path_pts, start, goal)
    timings["simplify"] = time.perf_counter() - t_simp if options.simplify else 0.0

    metrics["time_to_first_solution"] = first[0]
    metrics["ompl_status"] = ompl_status
    metrics["iterations"] = int(iterations[0])
    metrics["state_checks"] = int(n_state_checks[0])
    if validator is not None:
        metrics["motion_checks"] = int(validator.calls)
    else:
        metrics["motion_checks"] = int(si.getCheckedMotionCount())
    if planner == "bitstar":
        # BIT*'s getPlannerData leaves its graph (and so the SpaceInformation holding our Python
        # checkers) alive for good, which nanobind reports as leaks at exit: use its counters
        metrics["bitstar_batches"] = int(pl.numBatches())
    else:
        pdata = ob.PlannerData(si)
        pl.getPlannerData(pdata)
        metrics["graph_vertices"] = int(pdata.numVertices())
        metrics["graph_edges"] = int(pdata.numEdges())
        del pdata

    # release every OMPL object now: nanobind reports instances still alive at exit as leaks
    pl.clear()
    ss.clear()
    del pl, objective, validator, ss, si, st_space, s_start, s_goal, space, bounds, status
    gc.collect()
    return {
        "path": path_pts,
        "solved": solved,
        "ompl_status": ompl_status,
        "timings": timings,
        "history": history,
        "metrics": metrics,
        "message": message,
        "work_time": time.perf_counter() - t_work,
    }


#: what the child interpreter runs (``python -c``): the caller's sys.path, then the job
_CHILD_BOOT = (
    "import pickle, sys\n"
    "sys.path[:] = pickle.load(sys.stdin.buffer)\n"
    "from hybridplan.baselines.ompl import _child_main\n"
    "_child_main()\n"
)


def _child_main() -> None:
    """Entry point of the child interpreter: read the job from stdin, solve, pickle the answer to stdout."""
    import os
    import pickle
    import sys

    # the answer goes to the original stdout; anything printed meanwhile goes to stderr
    sys.stdout.flush()
    answer = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    parent = os.getppid()

    def orphan_watch() -> None:  # never outlive the caller (a killed Dask worker, say)
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=orphan_watch, daemon=True).start()
    try:
        planner, scenario_dict, options_dict, seed, budget = pickle.load(sys.stdin.buffer)
        scenario = Scenario.from_dict(scenario_dict)
        out = solve_ompl(planner, scenario, OMPLOptions(**options_dict), seed, budget)
    except BaseException as exc:  # report, never leave the parent guessing
        import traceback

        out = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}
    pickle.dump(out, answer)
    answer.close()


class _ChildStartError(RuntimeError):
    """The child interpreter could not be started (then the plan runs in-process)."""


def _solve_isolated(planner: str, scenario: Scenario, options: OMPLOptions, seed, budget: float) -> dict:
    """Run :func:`solve_ompl` in a fresh child interpreter with a hard timeout."""
    import multiprocessing.spawn
    import pickle
    import subprocess
    import sys

    job = (planner, scenario.to_dict(), dataclasses.asdict(options), seed, budget)
    data = pickle.dumps(list(sys.path)) + pickle.dumps(job)
    flags = getattr(subprocess, "_args_from_interpreter_flags", lambda: [])()
    cmd = [multiprocessing.spawn.get_executable(), *flags, "-c", _CHILD_BOOT]
    hard = budget + float(options.worker_slack)
    t0 = time.perf_counter()
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    except OSError as exc:
        raise _ChildStartError(f"{type(exc).__name__}: {exc}") from exc
    failure = ""
    answer = b""
    try:
        answer, _ = proc.communicate(data, timeout=hard)
    except subprocess.TimeoutExpired:
        failure = f"the OMPL worker process did not answer within {hard:g} s and was killed"
    finally:
        if proc.poll() is None:  # timed out, or the caller was interrupted
            proc.kill()
            proc.communicate()
    wall = time.perf_counter() - t0
    out = None
    if not failure:
        try:
            out = pickle.loads(answer)
        except Exception:
            failure = "the OMPL worker process died without answering"
    if out is None:
        code = proc.returncode
        return {"error": failure + (f" (exit code {code})" if code not in (None, 0) else ""), "wall": wall}
    out["wall"] = wall
    return out


def _solve_in_process(planner: str, scenario: Scenario, options: OMPLOptions, seed, budget: float,
                      callback) -> dict:
    """Run :func:`solve_ompl` here, in a thread watched for ``budget + worker_slack`` seconds."""
    box: dict[str, dict] = {}

    def target() -> None:
        try:
            box["out"] = solve_ompl(planner, scenario, options, seed, budget, on_progress=callback)
        except Exception as exc:  # an OMPL binding error is a solver failure, not an input error
            box["out"] = {"error": f"{type(exc).__name__}: {exc}"}

    hard = budget + float(options.worker_slack)
    t0 = time.perf_counter()
    worker = threading.Thread(target=target, daemon=True, name=f"hybridplan-ompl-{planner}")
    worker.start()
    worker.join(hard)
    wall = time.perf_counter() - t0
    if worker.is_alive():
        return {"error": f"the in-process OMPL planner did not finish within {hard:g} s "
                         "(watchdog; its thread is left running)", "wall": wall}
    out = box.get("out") or {"error": "the in-process OMPL planner thread ended without an answer"}
    out["wall"] = wall
    return out


def _where(options: OMPLOptions) -> tuple[str, str | None]:
    """``("spawn", None)`` or ``("in-process", reason)``."""
    import multiprocessing as mp

    if options.isolation == "none":
        return "in-process", "options.isolation='none'"
    if mp.current_process().daemon:
        return "in-process", ("this is a daemonic process (e.g. a default Dask worker), "
                              "which does not start child processes")
    return "spawn", None


# ---------------------------------------------------------------------------------------------
# the hybridplan side
# ---------------------------------------------------------------------------------------------


def _run(planner: str, scenario: Scenario, options: OMPLOptions, *, seed, time_limit, callback) -> PlanResult:
    if not isinstance(options, OMPLOptions):
        raise OptionsError("options", "an OMPLOptions", options)
    if planner == "prmstar" and options.max_iterations is not None:
        raise OptionsError(
            "options.max_iterations", "None for prmstar (PRM* needs a C++ timer as termination condition)",
            options.max_iterations,
        )
    budget = float(time_limit) if time_limit is not None else float(options.time_limit)
    where, reason = _where(options)
    out = None
    if where == "spawn":
        try:
            out = _solve_isolated(planner, scenario, options, seed, budget)
        except _ChildStartError as exc:
            where, reason = "in-process", f"the OMPL child process could not be started ({exc})"
    if out is None:
        out = _solve_in_process(planner, scenario, options, seed, budget, callback)
    spawned = where == "spawn"

    base_metrics = {"motion_check": options.motion_check, "isolation": where, "isolation_reason": reason}
    if "error" in out:
        timings = {"worker_startup": out["wall"]} if spawned else {}
        return finish(
            scenario, planner, status=Status.FAILED, message=out["error"], timings=timings, seed=seed,
            options=options, metrics={**base_metrics, "time_to_first_solution": None},
            history={"time": [], "best_cost": []},
        )
    if seed is not None and not out["metrics"]["seed_effective"]:
        out["message"] += ("; OMPL seed not applied (its RNG is process-wide and was already used in this "
                           "process): this seeded run is not reproducible")
    timings = dict(out["timings"])
    if spawned:
        # spawn, interpreter and module imports, pickling: everything the worker did not spend planning
        timings["worker_startup"] = max(0.0, out["wall"] - out["work_time"])
        if callback is not None:  # progress cannot cross the process boundary live: replay it
            for t, c in zip(out["history"]["time"], out["history"]["best_cost"]):
                callback(t, c)
    metrics = {**base_metrics, **out["metrics"]}
    if out["solved"]:
        return finish(
            scenario, planner, path=out["path"], message=out["message"], timings=timings,
            history=out["history"], seed=seed, options=options, metrics=metrics,
        )
    status = Status.TIMEOUT if out["ompl_status"] in ("Timeout", "Approximate solution") else Status.FAILED
    return finish(
        scenario, planner, status=status, message=f"{out['message']}; no exact solution within {budget:g} s",
        timings=timings, history=out["history"], seed=seed, options=options, metrics=metrics,
    )


def _register(name: str) -> None:
    def run(scenario: Scenario, options: OMPLOptions, *, seed, time_limit, callback) -> PlanResult:
        return _run(name, scenario, options, seed=seed, time_limit=time_limit, callback=callback)

    run.__name__ = f"run_{name}"
    run.__doc__ = f"{_DESCRIPTIONS[name]} (see :class:`OMPLOptions`)."
    register_method(name, OMPLOptions, randomised=True, description=_DESCRIPTIONS[name])(run)


for _name in PLANNERS:
    _register(_name)
del _name
