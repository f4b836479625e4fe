"""The method registry: every planning method is looked up here by name.

A method module registers its entry point with :func:`register_method` when it is imported;
:func:`hybridplan.plan` finds it with :func:`get_method`, so new methods need no change to callers.

The registry is declarative: :data:`METHODS` names, for every method, its entry point as
``"module:function"`` and its options type as ``"module:Class"``. :func:`get_method` imports only
the module of the method asked for (``plan(method="pso")`` loads neither the OMPL baselines nor
the hybrid method's modules; the default method does not load the OMPL baselines), and the options
type is resolved only when needed (:func:`options_type`). :func:`method_names` and names missing from the
table load every method module named in the table. :func:`show_options` lists a method's options.
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass
from typing import Any, Callable

from ..errors import UnknownMethodError
from ..options import describe

__all__ = ["Method", "METHODS", "register_method", "get_method", "method_names", "options_type",
           "show_options"]

_OMPL = "hybridplan.methods.ompl"

#: method name -> (entry point "module:function", options type "module:Class"); importing the
#: entry point's module registers the method (its ``register_method`` call)
METHODS: dict[str, tuple[str, str]] = {
    "hybrid": ("hybridplan.methods.hybrid:run_hybrid", "hybridplan.methods.hybrid_options:HybridOptions"),
    "pso": ("hybridplan.methods.swarm:run_pso", "hybridplan.methods.swarm:SeedPlannerOptions"),
    "pso-bezier": ("hybridplan.methods.swarm:run_pso_bezier", "hybridplan.methods.swarm:BezierPSOOptions"),
    "pso-spline": ("hybridplan.methods.swarm:run_pso_spline", "hybridplan.methods.swarm:SplinePSOOptions"),
    "dms-pso": ("hybridplan.methods.swarm:run_dms_pso", "hybridplan.methods.swarm:DMSPSOOptions"),
    "graph": ("hybridplan.methods.graph:run_graph", "hybridplan.methods.graph:GraphOptions"),
    "refine": ("hybridplan.methods.refine:run_refine", "hybridplan.methods.hybrid_options:RefineMethodOptions"),
    "graph+refine": ("hybridplan.methods.refine:run_graph_refine", "hybridplan.methods.hybrid_options:GraphRefineOptions"),
    **{name: (f"{_OMPL}.methods:run_{name}", f"{_OMPL}.options:OMPLOptions") for name in (
        "rrtstar", "informed_rrtstar", "bitstar", "prmstar", "rrtconnect",
        "rrtstar-dubins", "informed_rrtstar-dubins", "bitstar-dubins", "rrtconnect-dubins",
        "rrtstar-reedsshepp", "rrtconnect-reedsshepp",
    )},
}


@dataclass(frozen=True)
class Method:
    """A registered planning method.

    Attributes
    ----------
    name : str
    run : callable
        ``run(scenario, options, *, seed, time_limit, callback) -> PlanResult``. ``seed`` is an int for
        randomised methods (``plan`` draws one when the caller gives none) and ``None`` otherwise;
        ``time_limit`` is seconds or ``None``; ``callback`` is ``None`` or a callable given progress.
    options_type : type
        The typed options dataclass (its defaults are the documented defaults).
    randomised : bool
    description : str
    """

    name: str
    run: Callable[..., Any]
    options_type: type
    randomised: bool
    description: str


_REGISTRY: dict[str, Method] = {}


def register_method(name: str, options_type: type, *, randomised: bool, description: str):
    """Decorator registering ``run`` under ``name``."""

    def decorate(run):
        _REGISTRY[name] = Method(name, run, options_type, randomised, description)
        return run

    return decorate


_all_loaded = False


def _ensure_loaded() -> None:
    """Import every method module (heavy dependencies still load lazily inside them)."""
    global _all_loaded
    if not _all_loaded:
        # by name, from the table (the method modules import this one to register; the registry
        # never imports them statically)
        for module in dict.fromkeys(target.partition(":")[0] for target, _ in METHODS.values()):
            importlib.import_module(module)
        _all_loaded = True


def _resolve(target: str):
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


def method_names() -> list[str]:
    """Names of every registered method, sorted."""
    _ensure_loaded()
    return sorted(_REGISTRY)


def get_method(name: str) -> Method:
    """The registered method called ``name``; raises :class:`UnknownMethodError` otherwise.

    Imports the method's own module only (see :data:`METHODS`).
    """
    if isinstance(name, str) and name not in _REGISTRY and name in METHODS:
        importlib.import_module(METHODS[name][0].partition(":")[0])
    if not isinstance(name, str) or name not in _REGISTRY:
        _ensure_loaded()
        if not isinstance(name, str) or name not in _REGISTRY:
            raise UnknownMethodError("method", f"one of {sorted(_REGISTRY)}", name)
    return _REGISTRY[name]


def options_type(name: str) -> type:
    """The options dataclass of method ``name``, importing only the module that defines it."""
    if isinstance(name, str) and name in METHODS:
        return _resolve(METHODS[name][1])
    return get_method(name).options_type




def _method_text(name: str) -> str:
    typ = options_type(name)
    lines = [f"{name}: {get_method(name).description}", f"  options: {typ.__module__}.{typ.__name__}"]
    for row in describe(typ):
        indent = "    " + "  " * row.depth
        # nested options list their own fields (with the defaults they take here) below them
        default = "fields below" if dataclasses.is_dataclass(row.default) else f"default {row.default!r}"
        lines.append(f"{indent}{row.name} : {row.type}, {default}")
        if row.description:
            lines.append(f"{indent}    {row.description}")
    return "\n".join(lines)


def show_options(method: str | None = None, disp: bool = False) -> str:
    """The options of a method, as text (in the manner of ``scipy.optimize.show_options``).

    Parameters
    ----------
    method : str, optional
        A registered method name; ``None`` lists every method.
    disp : bool, default False
        Also print the text.

    Returns
    -------
    str
        For each method: its name and description, its options type, and every field (nested
        options expanded, dotted as ``plan(options=...)`` takes them) with its type, its default and
        a one-line description.

    Raises
    ------
    UnknownMethodError
        ``method`` is not registered.
    """
    names = method_names() if method is None else [get_method(method).name]
    text = "\n\n".join(_method_text(n) for n in names)
    if disp:
        print(text)
    return text
