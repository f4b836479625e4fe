"""The caches of built NLP solvers and grid fields, shared by every plan in the process.

Each NLP is built once per *shape* (:class:`~.nlp._Shape`) and IPOPT setting and kept here
(:func:`_get_solver`, :func:`solver_cache_info`, :func:`clear_solver_cache`); an occupancy grid's
smooth field is built once per map and crop (:func:`_grid_field`, :func:`_grid_crop`). Thread-safe:
two threads may build the same entry, the first stored wins. No casadi here (:mod:`.nlp` builds).
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from ...world import World
from .nlp import _build, _build_grid_field, _GridField, _Shape, _Solver
from .options import RefineOptions

_CACHE: dict[tuple, _Solver] = {}
_CACHE_LOCK = threading.Lock()
_STATS = {"builds": 0, "hits": 0}

#: NLPs holding an occupancy grid's field are kept at most this many (they hold the map's spline)
MAX_GRID_SOLVERS = 16
#: a grid whose field over the world's bounds has at most this many samples gets one field for the
#: whole world (one NLP per map and shape, reused by every query); larger maps are cropped
FULL_FIELD_SAMPLES = 600_000
#: cropped fields are snapped outward to tiles of this many cells, so that nearby queries share one
CROP_TILE = 128

_GRID_FIELDS: dict[tuple, _GridField] = {}
_GRID_LOCK = threading.Lock()


def _grid_identity(grid) -> tuple:
    return (float(grid.resolution), tuple(grid.origin), tuple(grid.shape), grid._digest)


def _grid_crop(grid, world: World, pts: np.ndarray) -> tuple[float, float, float, float]:
    """The region of ``world`` whose field the NLP of a curve near ``pts`` uses (world units).

    The world's bounds if the field over them is small (:data:`FULL_FIELD_SAMPLES`), so one NLP
    serves every query on the map; else the bounding box of the initial curve grown by a fifth of
    its size plus 5 % of the world's diagonal and 10 cells (the refined curve is shorter and stays
    near its warm start), snapped outward to tiles of :data:`CROP_TILE` cells, within the bounds.
    """
    x0, y0, x1, y1 = world.bounds
    r = grid.resolution
    if ((x1 - x0) / r + 8) * ((y1 - y0) / r + 8) <= FULL_FIELD_SAMPLES:
        return (float(x0), float(y0), float(x1), float(y1))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    grow = 0.2 * float(np.max(hi - lo)) + 0.05 * world.size + 10.0 * r
    lo, hi = lo - grow, hi + grow
    ox, oy = grid.origin
    t = CROP_TILE * r
    bx0 = ox + math.floor((lo[0] - ox) / t) * t
    by0 = oy + math.floor((lo[1] - oy) / t) * t
    bx1 = ox + math.ceil((hi[0] - ox) / t) * t
    by1 = oy + math.ceil((hi[1] - oy) / t) * t
    return (float(max(x0, bx0)), float(max(y0, by0)), float(min(x1, bx1)), float(min(y1, by1)))


def _grid_field(grid, crop: tuple[float, float, float, float]) -> tuple[_GridField, bool]:
    """The cached :class:`_GridField` of ``grid`` over ``crop`` (built on first use)."""
    key = (_grid_identity(grid), tuple(round(v, 9) for v in crop))
    with _GRID_LOCK:
        hit = _GRID_FIELDS.get(key)
        if hit is not None:
            return hit, False
    gf = _build_grid_field(grid, crop, key, f"sdf_{len(_GRID_FIELDS)}")
    with _GRID_LOCK:
        gf = _GRID_FIELDS.setdefault(key, gf)
        while len(_GRID_FIELDS) > MAX_GRID_SOLVERS:
            _GRID_FIELDS.pop(next(iter(_GRID_FIELDS)))
    return gf, True


def solver_cache_info() -> dict[str, Any]:
    """The NLP cache: ``size`` (solvers held), ``builds`` (NLPs built since import or the last
    :func:`clear_solver_cache`), ``hits`` (solves served from the cache) and ``shapes``
    (the problem shape of each cached solver; one shape may appear once per IPOPT setting)."""
    with _CACHE_LOCK:
        return {"size": len(_CACHE), "builds": _STATS["builds"], "hits": _STATS["hits"],
                "shapes": [k[0] for k in _CACHE]}


def clear_solver_cache() -> None:
    """Drop every cached NLP solver and reset the counters."""
    with _CACHE_LOCK:
        _CACHE.clear()
        _STATS["builds"] = 0
        _STATS["hits"] = 0
    with _GRID_LOCK:
        _GRID_FIELDS.clear()

def _get_solver(shape: _Shape, options: RefineOptions, grid_fields=None) -> tuple[_Solver, bool]:
    """The cached solver of ``shape`` (built on first use); returns ``(solver, built_now)``.

    The IPOPT settings fixed at build time (tolerance, iteration limit, verbosity) are part of the
    cache key next to the shape; the time limit is not (it is checked by the iteration callback).
    A shape with occupancy grids carries each grid's identity and crop (the field is baked into
    the NLP), so its solver is reused by every plan on the same map and crop; at most
    :data:`MAX_GRID_SOLVERS` such solvers are kept (oldest dropped first).
    """
    key = (shape, float(options.tol), int(options.max_iter), int(options.print_level))
    with _CACHE_LOCK:
        s = _CACHE.get(key)
        if s is not None:
            _STATS["hits"] += 1
            return s, False
    built = _build(shape, options.tol, options.max_iter, options.print_level, grid_fields)
    with _CACHE_LOCK:
        s = _CACHE.setdefault(key, built)
        if s is built:
            _STATS["builds"] += 1
            if shape.grids:
                gkeys = [k for k in _CACHE if k[0].grids]
                for k in gkeys[: max(0, len(gkeys) - MAX_GRID_SOLVERS)]:
                    _CACHE.pop(k)
        return s, s is built
