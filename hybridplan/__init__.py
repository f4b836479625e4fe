"""hybridplan: smooth, certified 2D path planning.

PSO global search over B-spline control points, CasADi/IPOPT refinement, continuous-curve
certificates, an exact shortest-path oracle, and OMPL's planners as baselines behind one API::

    import hybridplan as hp
    result = hp.plan("seed-env1", method="hybrid", seed=0)
    print(result.summary())

Importing the package is cheap: the public names below are resolved on first use (PEP 562), so
``import hybridplan`` loads neither numpy nor scipy, and OMPL, matplotlib, Dask and casadi are
only ever imported by the code that uses them (an OMPL method, a plot, a Dask executor, an IPOPT
refinement). Submodules (``hp.planner``, ``hp.oracle``, ...) are imported on attribute access too.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

#: public name -> the submodule defining it (imported on first access)
_LAZY = {
    "builtin_names": "datasets.builtin", "load_builtin": "datasets.builtin", "random_scenario": "datasets.builtin",
    "Certificate": "certify", "certify_curve": "certify", "certify_polyline": "certify",
    "BSplineCurve": "curves", "curve_family": "curves",
    "OccupancyGrid": "geometry.occupancy", "load_map": "io.maps", "save_ros_map": "io.maps",
    "HybridPlanError": "errors", "OptionsError": "errors", "ScenarioError": "errors",
    "UnknownMethodError": "errors",
    "as_scenario": "io.json_files", "load_result": "io.json_files", "load_scenario": "io.json_files", "save_result": "io.json_files",
    "save_scenario": "io.json_files",
    "DEFAULT_METHOD": "planner", "optimal_length": "planner", "plan": "planner",
    "PSOOptions": "search.pso",
    "get_method": "methods.registry", "method_names": "methods.registry",
    "PlanResult": "result", "Status": "result",
    "Scenario": "scenario",
    "Circle": "world", "Polygon": "world", "World": "world",
}

__all__ = [
    "plan", "PlanResult", "Status", "Scenario", "World", "Circle", "Polygon", "BSplineCurve",
    "curve_family", "PSOOptions", "Certificate", "certify_curve", "certify_polyline",
    "load_scenario", "save_scenario", "save_result", "load_result", "as_scenario",
    "builtin_names", "load_builtin", "random_scenario", "method_names", "get_method",
    "optimal_length", "DEFAULT_METHOD", "HybridPlanError", "ScenarioError", "OptionsError",
    "UnknownMethodError", "OccupancyGrid", "load_map", "save_ros_map",
]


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
    from .datasets.builtin import builtin_names, load_builtin, random_scenario
    from .certify import Certificate, certify_curve, certify_polyline
    from .curves import BSplineCurve, curve_family
    from .errors import HybridPlanError, OptionsError, ScenarioError, UnknownMethodError
    from .geometry.occupancy import OccupancyGrid
    from .io.maps import load_map, save_ros_map
    from .io.json_files import as_scenario, load_result, load_scenario, save_result, save_scenario
    from .planner import DEFAULT_METHOD, optimal_length, plan
    from .search.pso import PSOOptions
    from .methods.registry import get_method, method_names
    from .result import PlanResult, Status
    from .scenario import Scenario
    from .world import Circle, Polygon, World
