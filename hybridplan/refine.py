"""Compatibility module: the NLP refinement now lives in :mod:`hybridplan.search.refine`.

``from hybridplan.refine import refine, RefineOptions, ...`` keeps working, and so does every
private name the module used to hold (``R._build``, ``R._CACHE``, ``R.BSplineCurve``, ...): they are
looked up on access in the package's modules (:mod:`~hybridplan.search.refine.options`,
:mod:`~hybridplan.search.refine.geometry`, :mod:`~hybridplan.search.refine.warm_start`,
:mod:`~hybridplan.search.refine.nlp`, :mod:`~hybridplan.search.refine.cache`,
:mod:`~hybridplan.search.refine.driver`), so reading one always sees the live object. To
*replace* one (``monkeypatch.setattr``), patch the module that uses it, e.g.
``hybridplan.search.refine.cache._build``: setting it here would not reach the code.

Importing this module does not import casadi.
"""

from __future__ import annotations

import importlib

from .search.refine import (
    N_CTRL_BUCKETS,
    RefineOptions,
    RefineOutcome,
    auto_n_ctrl,
    clear_solver_cache,
    convex_pieces,
    fit_curve,
    refine,
    solver_cache_info,
)

__all__ = [
    "RefineOptions",
    "RefineOutcome",
    "refine",
    "fit_curve",
    "auto_n_ctrl",
    "solver_cache_info",
    "clear_solver_cache",
    "convex_pieces",
    "N_CTRL_BUCKETS",
]

#: where the names of the old module went, searched in this order
_MODULES = ("driver", "cache", "nlp", "warm_start", "geometry", "options")


def __getattr__(name: str):
    if not name.startswith("__"):
        for mod in _MODULES:
            module = importlib.import_module(f".search.refine.{mod}", __package__)
            if name in vars(module):
                return vars(module)[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    names = set(globals())
    for mod in _MODULES:
        names |= {n for n in vars(importlib.import_module(f".search.refine.{mod}", __package__))
                  if not n.startswith("__")}
    return sorted(names)
