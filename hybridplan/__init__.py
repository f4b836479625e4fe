"""hybridplan: smooth, certified 2D path planning.

PSO global search over B-spline control points, CasADi/IPOPT refinement, continuous-curve
certificates, an exact shortest-path oracle, and OMPL's planners as baselines behind one API::

    import hybridplan as hp
    result = hp.plan("seed-env1", method="hybrid", seed=0)
    print(result.summary())

Importing the package is cheap: the public names below are resolved on first use (PEP 562), so
``import hybridplan`` loads neither numpy nor scipy, and OMPL, matplotlib, Dask and casadi are
only ever imported by the code that uses them (an OMPL method, a plot, a Dask executor, an IPOPT
refinement). Submodules (``hp.planner``, ``hp.search``, ...) are imported on attribute access too.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

#: public name -> the submodule defining it (imported on first access), by theme
_LAZY = {
    # planning and its answer
    "plan": "planner", "DEFAULT_METHOD": "planner", "optimal_length": "planner",
    "PlanResult": "result", "Status": "result",
    # the question: worlds and scenarios
    "Scenario": "scenario", "World": "world", "Circle": "world", "Polygon": "world",
    "OccupancyGrid": "geometry.occupancy", "BSplineCurve": "curves",
    # certificates
    "Certificate": "certify", "certify_curve": "certify", "certify_polyline": "certify",
    # reading and writing
    "load_scenario": "io.json_files", "save_scenario": "io.json_files", "scenario_from_dict": "io.json_files",
    "load_result": "io.json_files", "save_result": "io.json_files",
    "load_map": "io.maps", "save_ros_map": "io.maps",
    # shipped worlds
    "builtin_names": "datasets.builtin", "load_builtin": "datasets.builtin", "random_scenario": "datasets.builtin",
    "family_names": "datasets.families", "family_scenario": "datasets.families",
    # methods and the options type of each
    "method_names": "methods.registry", "options_type": "methods.registry", "show_options": "methods.registry",
    "HybridOptions": "methods.hybrid_options", "RefineMethodOptions": "methods.hybrid_options",
    "GraphRefineOptions": "methods.hybrid_options",
    "SeedPlannerOptions": "methods.swarm", "BezierPSOOptions": "methods.swarm", "SplinePSOOptions": "methods.swarm",
    "DMSPSOOptions": "methods.swarm", "GraphOptions": "methods.graph", "OMPLOptions": "methods.ompl.options",
    "PSOOptions": "search.pso", "RefineOptions": "search.refine.options", "CorridorOptions": "search.corridor_refine",
    # errors
    "HybridPlanError": "errors", "ScenarioError": "errors", "OptionsError": "errors",
    "UnknownMethodError": "errors",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    if not name.startswith("__"):
        try:  # a submodule, as `hp.planner` worked when the package imported everything eagerly
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # static analysers and IDEs see the eager imports
    from .certify import Certificate, certify_curve, certify_polyline
    from .curves import BSplineCurve
    from .datasets.builtin import builtin_names, load_builtin, random_scenario
    from .datasets.families import family_names, family_scenario
    from .errors import HybridPlanError, OptionsError, ScenarioError, UnknownMethodError
    from .geometry.occupancy import OccupancyGrid
    from .io.json_files import load_result, load_scenario, save_result, save_scenario, scenario_from_dict
    from .io.maps import load_map, save_ros_map
    from .methods.graph import GraphOptions
    from .methods.hybrid_options import GraphRefineOptions, HybridOptions, RefineMethodOptions
    from .methods.ompl.options import OMPLOptions
    from .methods.registry import method_names, options_type, show_options
    from .methods.swarm import BezierPSOOptions, DMSPSOOptions, SeedPlannerOptions, SplinePSOOptions
    from .planner import DEFAULT_METHOD, optimal_length, plan
    from .result import PlanResult, Status
    from .scenario import Scenario
    from .search.corridor_refine import CorridorOptions
    from .search.pso import PSOOptions
    from .search.refine.options import RefineOptions
    from .world import Circle, Polygon, World
