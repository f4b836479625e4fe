"""hybridplan: smooth, certified 2D path planning.

PSO global search over B-spline control points, CasADi/IPOPT refinement, continuous-curve
certificates, an exact shortest-path oracle, and OMPL's planners as baselines behind one API::

    import hybridplan as hp
    result = hp.plan("seed-env1", method="hybrid", seed=0)
    print(result.summary())
"""

from .builtins import builtin_names, load_builtin, random_scenario
from .certify import Certificate, certify_curve, certify_polyline
from .curves import BSplineCurve, curve_family
from .grid import OccupancyGrid, load_map, save_ros_map
from .errors import HybridPlanError, OptionsError, ScenarioError, UnknownMethodError
from .io import as_scenario, load_result, load_scenario, save_result, save_scenario
from .planner import DEFAULT_METHOD, optimal_length, plan
from .pso import PSOOptions
from .registry import get_method, method_names
from .result import PlanResult, Status
from .scenario import Scenario
from .world import Circle, Polygon, World

__version__ = "0.1.0"

__all__ = [
    "plan", "PlanResult", "Status", "Scenario", "World", "Circle", "Polygon", "BSplineCurve",
    "curve_family", "PSOOptions", "Certificate", "certify_curve", "certify_polyline",
    "load_scenario", "save_scenario", "save_result", "load_result", "as_scenario",
    "builtin_names", "load_builtin", "random_scenario", "method_names", "get_method",
    "optimal_length", "DEFAULT_METHOD", "HybridPlanError", "ScenarioError", "OptionsError",
    "UnknownMethodError", "OccupancyGrid", "load_map", "save_ros_map",
]
