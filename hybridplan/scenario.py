"""`Scenario`: one planning problem, and its validation against the rules of ``formats.md``.

A scenario is checked when it is made, whichever way it is made (from a file, a dict or the
constructor): a rule that is broken raises :class:`~hybridplan.errors.ScenarioError` naming the key,
what was expected and what was found. Nothing is planned for an invalid scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .errors import ScenarioError
from .world import Circle, OccupancyGrid, Polygon, World

__all__ = ["Scenario", "check_header"]


def _number(value: Any, key: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ScenarioError(key, "a number", value)
    x = float(value)
    if not math.isfinite(x):
        raise ScenarioError(key, "a finite number", value)
    if positive and x <= 0:
        raise ScenarioError(key, "a number > 0", value)
    if nonnegative and x < 0:
        raise ScenarioError(key, "a number >= 0", value)
    return x


def _heading(value: Any, key: str) -> float | None:
    """A heading (radians, counter-clockwise from +x): ``None`` (free) or a finite number,
    normalised to ``(-pi, pi]``."""
    if value is None:
        return None
    h = math.remainder(_number(value, key), 2.0 * math.pi)
    return math.pi if h <= -math.pi else float(h)


def _point(value: Any, key: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 2:
        raise ScenarioError(key, "a point [x, y]", value)
    return (_number(value[0], f"{key}[0]"), _number(value[1], f"{key}[1]"))


def _bounds(value: Any) -> tuple[float, float, float, float]:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 4:
        raise ScenarioError("bounds", "[xmin, ymin, xmax, ymax]", value)
    b = tuple(_number(v, f"bounds[{i}]") for i, v in enumerate(value))
    if not (b[0] < b[2]):
        raise ScenarioError("bounds", "xmin < xmax", value)
    if not (b[1] < b[3]):
        raise ScenarioError("bounds", "ymin < ymax", value)
    return b  # type: ignore[return-value]


def _obstacle(spec: Any, key: str):
    if isinstance(spec, OccupancyGrid):
        return spec
    if isinstance(spec, (Circle, Polygon)):
        spec = spec.to_dict()
    if not isinstance(spec, Mapping):
        raise ScenarioError(key, "an object with a 'type'", spec)
    kind = spec.get("type")
    if kind == "circle":
        for k in ("center", "radius"):
            if k not in spec:
                raise ScenarioError(f"{key}.{k}", "a value (required for a circle)", None, detail="missing key")
        return Circle(_point(spec["center"], f"{key}.center"), _number(spec["radius"], f"{key}.radius", positive=True))
    if kind == "polygon":
        if "vertices" not in spec:
            raise ScenarioError(f"{key}.vertices", "a list of [x, y] (required for a polygon)", None, detail="missing key")
        raw = spec["vertices"]
        if not isinstance(raw, (list, tuple, np.ndarray)) or len(raw) < 3:
            raise ScenarioError(f"{key}.vertices", "3 or more [x, y] points", raw)
        verts = tuple(_point(v, f"{key}.vertices[{i}]") for i, v in enumerate(raw))
        if verts[0] == verts[-1]:
            raise ScenarioError(f"{key}.vertices", "an open ring (the last vertex must not repeat the first)", raw)
        if len(set(verts)) != len(verts):
            raise ScenarioError(f"{key}.vertices", "distinct vertices", raw, detail="a vertex is repeated")
        poly = Polygon(verts)
        span = float(np.ptp(np.asarray(verts), axis=0).max())
        if poly.area <= 1e-12 * span * span:
            raise ScenarioError(f"{key}.vertices", "a polygon with non-zero area", raw, detail="degenerate polygon")
        if not poly.is_simple():
            raise ScenarioError(f"{key}.vertices", "a simple polygon", raw, detail="edges intersect")
        return poly
    if kind == "occupancy_grid":
        raise ScenarioError(key, "an OccupancyGrid object (Scenario.from_dict reads no files)", dict(spec),
                            detail="read scenarios that name map files with hybridplan.load_scenario or "
                                   "hybridplan.io.scenario_from_dict")
    raise ScenarioError(f"{key}.type", "'circle', 'polygon' or 'occupancy_grid'", kind)


def check_header(data: Any) -> tuple[tuple[float, float, float, float], float | None, float | None]:
    """Check what a scenario JSON object says besides its obstacles' geometry, before any work.

    The required keys, the headings, the bounds and that ``obstacles`` is a list; raises
    :class:`ScenarioError` naming the key. Readers of map files call it first, so a malformed
    scenario is reported before any map is read.

    Returns
    -------
    bounds, start_heading, goal_heading
        The bounds as floats and the headings normalised to ``(-pi, pi]`` (``None`` when free).
    """
    if not isinstance(data, Mapping):
        raise ScenarioError("scenario", "a JSON object", data)
    for key in ("name", "bounds", "start", "goal", "obstacles"):
        if key not in data:
            raise ScenarioError(key, "a value (required key)", None, detail="missing key")
    start_heading = _heading(data.get("start_heading"), "start_heading")
    goal_heading = _heading(data.get("goal_heading"), "goal_heading")
    if not isinstance(data["obstacles"], (list, tuple)):
        raise ScenarioError("obstacles", "a list", data["obstacles"])
    return _bounds(data["bounds"]), start_heading, goal_heading


@dataclass(frozen=True)
class Scenario:
    """A planning problem: the world, the query and the path's requirements.

    Parameters
    ----------
    name : str
        Identifier used in results and reports.
    world : World
        Bounds and obstacles.
    start, goal : tuple of float
        ``(x, y)`` of the path's ends, inside the bounds and at least ``clearance`` from every obstacle.
    clearance : float, default 0
        Distance every point of the path must keep from every obstacle surface, metres.
    max_curvature : float or None, default None
        Upper bound on the path's curvature, 1/m; ``None`` means unbounded.
    reference_length : float or None, default None
        A published length to compare plans against (> 0, finite), e.g. the optimal length of a
        MovingAI ``.scen`` query. It is *not* assumed to be the optimum of this continuous problem
        (a MovingAI length is that of the best 8-connected grid path, which a continuous path can
        beat), so :func:`~hybridplan.plan` reports it as ``reference_*`` metrics, never as
        ``optimal_length``. Written to and read from the scenario dict as the extra keys
        ``reference_length`` / ``reference_kind``; not compared by ``==``.
    reference_kind : str or None, default None
        What ``reference_length`` is (e.g. ``"movingai 8-connected grid length"``).
    start_heading, goal_heading : float or None, default None
        The direction (radians, counter-clockwise from +x) the path must leave the start / reach the
        goal in: its unit tangent there is ``(cos h, sin h)``. ``None`` means free. Stored
        normalised to ``(-pi, pi]`` (so ``3 * pi`` becomes ``pi``); compared by ``==``.
    """

    name: str
    world: World
    start: tuple[float, float]
    goal: tuple[float, float]
    clearance: float = 0.0
    max_curvature: float | None = None
    source: Path | None = field(default=None, compare=False, repr=False)
    reference_length: float | None = field(default=None, compare=False)
    reference_kind: str | None = field(default=None, compare=False)
    start_heading: float | None = field(default=None, compare=True)
    goal_heading: float | None = field(default=None, compare=True)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError("name", "a non-empty string", self.name)
        object.__setattr__(self, "start_heading", _heading(self.start_heading, "start_heading"))
        object.__setattr__(self, "goal_heading", _heading(self.goal_heading, "goal_heading"))
        if not isinstance(self.world, World):
            raise ScenarioError("world", "a World", self.world)
        object.__setattr__(self, "start", _point(self.start, "start"))
        object.__setattr__(self, "goal", _point(self.goal, "goal"))
        object.__setattr__(self, "clearance", _number(self.clearance, "clearance", nonnegative=True))
        if self.max_curvature is not None:
            object.__setattr__(self, "max_curvature", _number(self.max_curvature, "max_curvature", positive=True))
        if self.reference_length is not None:
            object.__setattr__(self, "reference_length",
                               _number(self.reference_length, "reference_length", positive=True))
        if self.reference_kind is not None and (not isinstance(self.reference_kind, str) or not self.reference_kind):
            raise ScenarioError("reference_kind", "None or a non-empty string", self.reference_kind)
        for key, p in (("start", self.start), ("goal", self.goal)):
            if float(self.world.bounds_margin(np.asarray(p))) < 0:
                raise ScenarioError(key, f"a point inside bounds {list(self.world.bounds)}", list(p))
            if self.world.obstacles:
                d = self.world.signed_distances(np.asarray(p))
                k = int(np.argmin(d))
                if d[k] < self.clearance:
                    raise ScenarioError(
                        key,
                        f"a point at least clearance={self.clearance:g} from every obstacle",
                        list(p),
                        detail=f"it is {d[k]:.6g} from obstacles[{k}]",
                    )
        if self.start == self.goal:
            raise ScenarioError("goal", "a point different from start", list(self.goal))

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Scenario":
        """Build and validate a scenario from the JSON object of ``formats.md``.

        Pure data, no I/O: an ``occupancy_grid`` obstacle must already be an
        :class:`~hybridplan.geometry.occupancy.OccupancyGrid`. The ``map`` files a scenario JSON
        names are read by :func:`hybridplan.io.scenario_from_dict` (and :func:`hybridplan.load_scenario`),
        which then call this.

        Parameters
        ----------
        data : mapping
            The parsed scenario JSON, with its grid obstacles already read.
        """
        bounds, start_heading, goal_heading = check_header(data)
        obstacles_raw = data["obstacles"]
        obstacles = tuple(_obstacle(o, f"obstacles[{i}]") for i, o in enumerate(obstacles_raw))
        clearance = data.get("clearance", 0.0)
        if clearance is None:
            clearance = 0.0
        return cls(
            name=data["name"],
            world=World(bounds, obstacles),
            start=data["start"],
            goal=data["goal"],
            clearance=clearance,
            max_curvature=data.get("max_curvature"),
            reference_length=data.get("reference_length"),
            reference_kind=data.get("reference_kind"),
            start_heading=start_heading,
            goal_heading=goal_heading,
        )

    def to_dict(self) -> dict:
        """The scenario as the JSON object of ``formats.md`` (with the extra keys
        ``reference_length`` / ``reference_kind`` when set). ``start_heading`` / ``goal_heading``
        are written like ``max_curvature``: ``null`` when free."""
        out = {
            "name": self.name,
            "bounds": [float(v) for v in self.world.bounds],
            "start": [float(v) for v in self.start],
            "goal": [float(v) for v in self.goal],
            "obstacles": self.world.to_dicts(),
            "clearance": float(self.clearance),
            "max_curvature": None if self.max_curvature is None else float(self.max_curvature),
            "start_heading": None if self.start_heading is None else float(self.start_heading),
            "goal_heading": None if self.goal_heading is None else float(self.goal_heading),
        }
        if self.reference_length is not None:
            out["reference_length"] = float(self.reference_length)
        if self.reference_kind is not None:
            out["reference_kind"] = self.reference_kind
        return out

    def replace(self, **changes) -> "Scenario":
        """A copy with some fields changed (validated again)."""
        from dataclasses import replace

        return replace(self, **changes)
