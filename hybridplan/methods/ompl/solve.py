"""Runs one OMPL planner in the current process and returns plain data (:func:`solve_ompl`)."""

from __future__ import annotations

import gc
import math
import threading
import time
from typing import Any, Callable

import numpy as np

from ...scenario import Scenario
from ...geometry.steering import sample_pieces
from .options import _OMPL_SEED_MODULUS, CURVED_PLANNERS, PLANNERS, OMPLOptions
from .validators import WorldChecker, curved_motion_validator_class, exact_motion_validator_class

__all__ = ["solve_ompl"]

#: whether this process has already seeded OMPL's RNG (a later seed has no effect)
_SEEDED_IN_PROCESS = False
_SEED_LOCK = threading.Lock()


def _ompl_seed(seed: int) -> int:
    return int(seed) % _OMPL_SEED_MODULUS + 1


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
    curved = planner in CURVED_PLANNERS
    if curved:
        class_name, anytime, steering = CURVED_PLANNERS[planner]
    else:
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

    # -- set-up (before the clock: the planner's budget covers planning only) --------------------
    t0 = time.perf_counter()
    checker = WorldChecker(world, clearance)  # distance transforms and exact-distance trees, built now
    timings["setup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    x0, y0, x1, y1 = world.bounds
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setHigh(0, x1)
    bounds.setLow(1, y0)
    bounds.setHigh(1, y1)
    if curved:
        rho = curved_radius(scenario, options)
        metrics["turning_radius"] = rho
        space = ob.DubinsStateSpace(rho, False) if steering == "dubins" else ob.ReedsSheppStateSpace(rho)
    else:
        space = ob.RealVectorStateSpace(2)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    n_state_checks = [0]

    def state_valid(s) -> bool:
        n_state_checks[0] += 1
        return checker.point_ok((s[0], s[1]) if not curved else (s.getX(), s.getY()))

    ss.setStateValidityChecker(state_valid)
    si = ss.getSpaceInformation()
    validator = None
    # The validator is built on a throw-away SpaceInformation: the bindings make a Python
    # MotionValidator keep its constructor's `si` alive while `si` holds the validator, a
    # reference cycle through C++ that gc cannot break (nanobind then reports leaks at exit).
    # The base class uses its `si` only for motion counters, and checkMotion is ours.
    if curved:
        validator = curved_motion_validator_class()(ob.SpaceInformation(space), space, checker, rho,
                                                    steering == "reedsshepp")
        si.setMotionValidator(validator)
    elif options.motion_check == "exact":
        validator = exact_motion_validator_class()(ob.SpaceInformation(space), checker)
        si.setMotionValidator(validator)
    elif options.check_resolution is not None:
        si.setStateValidityCheckingResolution(float(options.check_resolution))
    # states allocated from the SimpleSetup's own space (and never freed by us: OMPL owns them)
    st_space = ss.getStateSpace()
    s_start = st_space.allocState()
    s_goal = st_space.allocState()
    goal_obj = goal_space = None
    if curved:
        h0, h1 = end_headings(scenario)
        metrics["start_heading"], metrics["goal_heading"] = h0, h1
        s_start.setX(float(start[0])), s_start.setY(float(start[1])), s_start.setYaw(h0)
        s_goal.setX(float(goal[0])), s_goal.setY(float(goal[1])), s_goal.setYaw(0.0 if h1 is None else h1)
        if h1 is not None:
            ss.setStartAndGoalStates(s_start, s_goal)
            metrics["goal_kind"] = "state"
        elif class_name in ("RRTstar", "RRTConnect"):
            # every heading at the goal point: a GoalSpace over a space of the same type whose x, y
            # bounds are the goal point (another type aborts the informed samplers, see the notes)
            ss.setStartState(s_start)
            goal_space = ob.DubinsStateSpace(rho, False) if steering == "dubins" else ob.ReedsSheppStateSpace(rho)
            gb = ob.RealVectorBounds(2)
            gb.setLow(0, float(goal[0]))
            gb.setHigh(0, float(goal[0]))
            gb.setLow(1, float(goal[1]))
            gb.setHigh(1, float(goal[1]))
            goal_space.setBounds(gb)
            goal_obj = ob.GoalSpace(si)
            goal_obj.setSpace(goal_space)
            ss.setGoal(goal_obj)
            metrics["goal_kind"] = "space (every heading)"
        else:
            ss.setStartState(s_start)
            goal_obj = ob.GoalStates(si)
            k = int(options.goal_headings)
            for i in range(k):
                q = st_space.allocState()
                q.setX(float(goal[0])), q.setY(float(goal[1])), q.setYaw(-math.pi + 2.0 * math.pi * i / k)
                goal_obj.addState(q)
            ss.setGoal(goal_obj)
            metrics["goal_kind"] = f"states ({k} headings)"
    else:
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
    poses = None
    if solved and curved:
        path = og.PathGeometric(ss.getSolutionPath())
        metrics["ompl_path_length"] = float(path.length())
        if first[0] is None:
            record(timings["solve"], float(path.length()))
        path_pts, poses, ok = _curved_result(path, validator, checker, scenario, rho)
        metrics.update(ok)
        del path
    elif solved:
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
    metrics["fast_checks"], metrics["exact_checks"] = int(checker.fast), int(checker.exact)
    if curved:
        metrics["steering_mismatches"] = int(validator.mismatches)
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
    del pl, objective, validator, ss, si, st_space, s_start, s_goal, space, bounds, status, goal_obj, goal_space
    gc.collect()
    return {
        "path": path_pts,
        "poses": poses,
        "solved": solved,
        "ompl_status": ompl_status,
        "timings": timings,
        "history": history,
        "metrics": metrics,
        "message": message,
        "work_time": time.perf_counter() - t_work,
    }



def curved_radius(scenario: Scenario, options: OMPLOptions) -> float:
    """Turning radius of the curvature-bounded methods: ``1 / max_curvature``, else
    ``options.default_turning_radius`` times the world's diagonal."""
    if scenario.max_curvature is not None:
        return 1.0 / float(scenario.max_curvature)
    return float(options.default_turning_radius) * float(scenario.world.size)


def end_headings(scenario: Scenario) -> tuple[float, float | None]:
    """Start heading (the scenario's, else toward the goal) and goal heading (the scenario's or ``None``)."""
    h0 = getattr(scenario, "start_heading", None)
    h1 = getattr(scenario, "goal_heading", None)
    if h0 is None:
        d = np.asarray(scenario.goal, dtype=float) - np.asarray(scenario.start, dtype=float)
        h0 = math.atan2(d[1], d[0])
    return float(h0), (None if h1 is None else float(h1))


def _curved_result(path, validator, checker, scenario: Scenario, rho: float):
    """Dense polyline and poses along OMPL's Dubins / Reeds--Shepp solution, and its exact verdict.

    Every motion of the path is re-checked exactly (the validator's pieces); arcs are sampled
    analytically so densely that each chord stays within ``1e-3 rho`` of its arc, and where a chord
    still comes nearer an obstacle than the clearance (the arc itself keeps it) that motion is
    sampled ten times more finely, up to three times.
    """
    n = path.getStateCount()
    states = [path.getState(i) for i in range(n)]
    motions = []
    exact = True
    for s1, s2 in zip(states[:-1], states[1:]):
        pieces = validator.pieces(s1, s2)
        if pieces is None:
            exact = False
            break
        if not _motion_ok(pieces, checker):
            exact = False
        motions.append(pieces)
    w, c = scenario.world, scenario.clearance
    chunks = []
    for pieces in motions:
        tol = 1e-3
        for _ in range(4):
            q = sample_pieces(pieces, max_step=math.inf, max_angle=2.0 * math.acos(1.0 - tol))
            if len(q) < 2 or _polyline_valid(q[:, :2], scenario):
                break
            tol *= 0.01
        chunks.append(q if not chunks else q[1:])
    poses = np.concatenate(chunks) if chunks else np.zeros((0, 3))
    first = (states[0].getX(), states[0].getY(), states[0].getYaw())
    last = (states[-1].getX(), states[-1].getY(), states[-1].getYaw())
    h0, h1 = end_headings(scenario)
    headings_ok = abs(math.remainder(first[2] - h0, 2 * math.pi)) <= 1e-9 and (
        h1 is None or abs(math.remainder(last[2] - h1, 2 * math.pi)) <= 1e-9)
    kmax = scenario.max_curvature
    curvature_ok = kmax is None or rho >= 1.0 / float(kmax) * (1 - 1e-12)
    n_rev = sum(1 for m in motions for p in m if p.length < 0)
    ends_ok = bool(len(poses) >= 2 and np.allclose(poses[0, :2], scenario.start, atol=1e-9 * max(1.0, w.size))
                   and np.allclose(poses[-1, :2], scenario.goal, atol=1e-9 * max(1.0, w.size)))
    if len(poses) >= 2:
        poses[0, :2] = scenario.start
        poses[-1, :2] = scenario.goal
    verdict = {
        "dubins_certified": bool(exact and len(motions) == n - 1 and headings_ok and curvature_ok and ends_ok),
        "dubins_motions": len(motions),
        "dubins_motions_exact": bool(exact),
        "headings_matched": bool(headings_ok),
        "reverse_pieces": int(n_rev),
        "end_yaw": float(last[2]),
        "min_turning_radius": float(rho),
        "poly_chords_keep_clearance": bool(_polyline_valid(poses[:, :2], scenario)) if len(poses) >= 2 else False,
    }
    return (poses[:, :2].copy() if len(poses) else None), (poses if len(poses) else None), verdict


def _motion_ok(pieces, checker) -> bool:
    from .validators import curved_motion_ok

    return curved_motion_ok(pieces, checker)
