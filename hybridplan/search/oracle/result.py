"""The oracle's result type and its helpers: :class:`OracleResult`, :func:`handles_obstacles`,
:func:`pieces_length` and :func:`sample` (the dense polyline of an exact path)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...world import Circle, Polygon

# ------------------------------------------------------------------------------------------------
# result
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OracleResult:
    """The exact shortest path of a scenario, or why there is none.

    Attributes
    ----------
    status : str
        ``"solved"``, ``"unreachable"`` (start and goal lie in different components of the free
        space), ``"start_blocked"`` or ``"goal_blocked"`` (the point is within the clearance of an
        obstacle or outside the bounds), or ``"work_limit"`` (the search stopped at its work limit:
        nothing is proved).
    message : str
        One human-readable line on what happened.
    length : float
        Exact length of the shortest path; ``inf`` unless solved.
    pieces : tuple
        The exact path as ``("line", p, q)`` and ``("arc", center, radius, theta_start, theta_end)``
        tuples in path order (see the module docstring); empty unless solved.
    path : ndarray, shape (n, 2)
        Dense polyline from start to goal. Arcs are sampled with *circumscribed* polygons (vertices
        pushed out to ``radius / cos(step / 2)``), so the polyline stays outside the grown obstacles
        and its length is slightly above ``length``. Empty ``(0, 2)`` unless solved.
    n_nodes, n_edges : int
        Size of the tangent graph searched (nodes with an edge, plus start and goal; undirected
        edges).
    """

    status: str
    message: str
    length: float = math.inf
    pieces: tuple = ()
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    n_nodes: int = 0
    n_edges: int = 0

    @property
    def solved(self) -> bool:
        """Whether a path was found."""
        return self.status == "solved"


def handles_obstacles(scenario) -> bool:
    """Whether the oracle takes ``scenario``'s obstacles: every one is a :class:`Circle`, a
    :class:`Polygon` or an :class:`~hybridplan.geometry.occupancy.OccupancyGrid`.

    Parameters
    ----------
    scenario : Scenario
        The problem.

    Returns
    -------
    bool
    """
    from ...geometry.occupancy import OccupancyGrid

    return all(isinstance(o, (Circle, Polygon, OccupancyGrid)) for o in scenario.world.obstacles)


def pieces_length(pieces) -> float:
    """Exact length of a sequence of ``line`` and ``arc`` pieces.

    Parameters
    ----------
    pieces : sequence of tuple
        As in :attr:`OracleResult.pieces`.

    Returns
    -------
    float
    """
    total = 0.0
    for pc in pieces:
        if pc[0] == "line":
            total += math.hypot(pc[2][0] - pc[1][0], pc[2][1] - pc[1][1])
        else:
            total += pc[2] * abs(pc[4] - pc[3])
    return total


def _arc_polyline(center, radius, t0, t1, max_angle_step):
    """Circumscribed polyline of an arc, without its first point (the arc's start)."""
    sweep = t1 - t0
    n = max(1, int(math.ceil(abs(sweep) / max_angle_step)))
    dt = sweep / n
    ang = t0 + (np.arange(n) + 0.5) * dt
    # tangent lines at t0 + k dt and t0 + (k+1) dt meet at angle t0 + (k+1/2) dt, radius r / cos(dt/2)
    rr = radius / math.cos(0.5 * dt)
    pts = np.empty((n + 1, 2))
    pts[:n, 0] = center[0] + rr * np.cos(ang)
    pts[:n, 1] = center[1] + rr * np.sin(ang)
    pts[n] = (center[0] + radius * math.cos(t1), center[1] + radius * math.sin(t1))
    return pts


def sample(result: OracleResult, max_angle_step: float = 0.02, scenario=None) -> np.ndarray:
    """Dense polyline of an oracle path, arcs sampled with circumscribed polygons.

    Parameters
    ----------
    result : OracleResult
        A result of :func:`shortest_path`.
    max_angle_step : float, default 0.02
        Largest angle (radians) one polyline chord may span on an arc. The polyline's length exceeds
        the exact length by about ``step**2 / 12`` of the arcs' length; its vertices lie up to
        ``radius * step**2 / 8`` outside the arcs.
    scenario : Scenario, optional
        When given, arcs whose circumscribed chords would come closer than the clearance to an
        obstacle, or leave the bounds (possible only where an obstacle or a side of the bounds passes
        within that outward offset of the arc), are resampled with smaller steps (up to 5 times).

    Returns
    -------
    ndarray, shape (n, 2)
        From start to goal; ``(0, 2)`` when ``result`` is not solved.
    """
    if not result.solved or not result.pieces:
        return np.zeros((0, 2))
    if not (max_angle_step > 0):
        raise ValueError(f"max_angle_step: expected a number > 0, got {max_angle_step!r}")
    max_angle_step = min(float(max_angle_step), 0.5)

    steps = [max_angle_step] * len(result.pieces)
    for _ in range(6):
        chunks = [np.asarray(result.pieces[0][1] if result.pieces[0][0] == "line" else
                             _arc_start(result.pieces[0]), dtype=float)[None, :]]
        owners = []
        for k, pc in enumerate(result.pieces):
            if pc[0] == "line":
                pts = np.asarray(pc[2], dtype=float)[None, :]
            else:
                pts = _arc_polyline(pc[1], pc[2], pc[3], pc[4], steps[k])
            chunks.append(pts)
            owners.append(np.full(len(pts), k))
        path = np.concatenate(chunks)
        if scenario is None:
            return path
        owner = np.concatenate(owners)  # piece that each chord (path[i] -> path[i+1]) belongs to
        is_arc = np.array([pc[0] == "arc" for pc in result.pieces])[owner]
        world = scenario.world
        scale = max(world.size, max(abs(v) for v in world.bounds), 1e-300)
        slack = 1e-12 * scale
        bad = np.zeros(len(owner), dtype=bool)
        if np.any(is_arc):
            a, b = path[:-1][is_arc], path[1:][is_arc]
            clr = world.segment_clearance(a, b) if world.obstacles else np.full(len(a), np.inf)
            out = np.minimum(world.bounds_margin(a), world.bounds_margin(b))
            bad[is_arc] = (clr < scenario.clearance - slack) | (out < -slack)
        if not np.any(bad):
            return path
        for k in np.unique(owner[bad]):
            steps[k] *= 0.25
    return path


def _arc_start(pc):
    return (pc[1][0] + pc[2] * math.cos(pc[3]), pc[1][1] + pc[2] * math.sin(pc[3]))



def finish(scenario, S, G, pieces, n_nodes, n_edges, max_angle_step, graph_name) -> OracleResult:
    """The solved :class:`OracleResult` of an exact path given as pieces (dense path included)."""
    pieces = tuple(pieces)
    length = pieces_length(pieces)
    res = OracleResult("solved", f"shortest path of length {length:.9g} in {len(pieces)} pieces, found on a "
                       f"{graph_name} of {n_nodes} nodes and {n_edges} edges", length, pieces,
                       np.zeros((0, 2)), n_nodes, n_edges)
    path = sample(res, max_angle_step, scenario)
    if not pieces:
        path = np.stack([S, G])
    object.__setattr__(res, "path", path)
    return res
