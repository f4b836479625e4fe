"""MovingAI ``.scen`` benchmark queries as scenarios (their maps are read by :mod:`hybridplan.io.maps`).

Kept apart from the map readers so that reading a map never needs :class:`~hybridplan.scenario.Scenario`
(which itself reads the maps its dict names).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..geometry.occupancy import OccupancyGrid
from .maps import MOVINGAI_REFERENCE_KIND, _text_lines, load_movingai_map
from ..scenario import Scenario
from ..world import World

__all__ = ["MovingAIQuery", "load_movingai_scen"]


@dataclass(frozen=True)
class MovingAIQuery:
    """One line of a MovingAI ``.scen`` file as a planning problem.

    Attributes
    ----------
    scenario : Scenario
        Bounds = the map's extent ``[0, 0, W, H]``, start and goal at the cell centres.
    bucket : int
        The benchmark's bucket (by optimal length).
    optimal_length : float
        MovingAI's optimal length: the shortest **8-connected** grid path (diagonal steps of
        ``sqrt(2)``, no corner cutting) between the cell centres. A continuous (any-angle) path can
        be shorter.
    map_name : str
        The map as named in the ``.scen`` file.
    index : int
        0-based position among the file's queries.
    """

    scenario: Any
    bucket: int
    optimal_length: float
    map_name: str
    index: int


def load_movingai_scen(path: str | Path, map_path: str | Path | None = None, *, clearance: float = 0.0,
                       key: str = "scen") -> list[MovingAIQuery]:
    """Read a MovingAI ``.scen`` file (version 1) into planning problems.

    Parameters
    ----------
    path : path
        The ``.scen`` file: a ``version 1`` line, then lines of ``bucket map width height start_x
        start_y goal_x goal_y optimal_length`` (tab- or space-separated).
    map_path : path, optional
        The ``.map`` file; by default the ``map`` column resolved against the ``.scen`` folder (or
        just its file name there).
    clearance : float
        Clearance of every scenario made.

    Returns
    -------
    list of MovingAIQuery
        Start and goal at cell centres (see :func:`load_movingai_map` for the coordinates). Each
        scenario's ``reference_length`` is the file's optimal length (``reference_kind``
        :data:`MOVINGAI_REFERENCE_KIND`: an 8-connected grid length, which a continuous path may
        beat, so it is not an ``optimal_length``).
    """
    path = Path(path)
    lines = _text_lines(path, key, "a readable MovingAI .scen file")
    body = [(n, ln) for n, ln in enumerate(lines, start=1) if ln.strip()]
    if body and body[0][1].strip().lower().startswith("version"):
        ver = body[0][1].split()
        if len(ver) != 2 or ver[1] not in ("1", "1.0"):
            raise ScenarioError(f"{key}.version", "version 1", body[0][1].strip())
        body = body[1:]
    grids: dict[str, OccupancyGrid] = {}
    out: list[MovingAIQuery] = []
    for idx, (n, line) in enumerate(body):
        cols = line.split("\t") if "\t" in line else line.split()
        cols = [c.strip() for c in cols]
        if len(cols) != 9:
            raise ScenarioError(key, "9 columns (bucket map width height sx sy gx gy length)", line.strip(), detail=f"line {n}")
        try:
            bucket, w, hgt, sx, sy, gx, gy = (int(cols[k]) for k in (0, 2, 3, 4, 5, 6, 7))
            opt = float(cols[8])
        except ValueError:
            raise ScenarioError(key, "integer columns and a numeric optimal length", line.strip(), detail=f"line {n}") from None
        name = cols[1]
        if name not in grids:
            if map_path is not None:
                mp = Path(map_path)
            else:
                mp = path.parent / name
                if not mp.exists():
                    mp = path.parent / Path(name).name
            grids[name] = load_movingai_map(mp, f"{key}.map")
        grid = grids[name]
        ny, nx = grid.shape
        if (w, hgt) != (nx, ny):
            raise ScenarioError(f"{key}.width", f"the map's size {nx}x{ny}", f"{w}x{hgt}", detail=f"line {n}")
        for label, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
            if not (0 <= x < nx and 0 <= y < ny):
                raise ScenarioError(f"{key}.{label}", f"a cell inside the {nx}x{ny} map", (x, y), detail=f"line {n}")
        start = (sx + 0.5, ny - sy - 0.5)
        goal = (gx + 0.5, ny - gy - 0.5)
        world = World((0.0, 0.0, float(nx), float(ny)), (grid,))
        # the published length is that of the best 8-connected grid path (octile moves between cell
        # centres, no corner cutting): a reference, not the optimum of the continuous problem
        scen = Scenario(name=f"{Path(name).stem}-{idx}", world=world, start=start, goal=goal, clearance=clearance,
                        reference_length=opt if math.isfinite(opt) and opt > 0 else None,
                        reference_kind=MOVINGAI_REFERENCE_KIND)
        out.append(MovingAIQuery(scen, bucket, opt, name, idx))
    return out


# ------------------------------------------------------------------------------------------------
# dispatch
