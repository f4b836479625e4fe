"""Imports every module that registers a planning method (see :mod:`hybridplan.registry`).

Each module keeps its heavy dependency (casadi, ompl) behind a lazy import, so loading the
registry stays cheap.
"""

from . import global_search  # noqa: F401  pso, pso-bezier, pso-spline, dms-pso
from . import reference  # noqa: F401  graph
from . import hybrid  # noqa: F401  refine, graph+refine
from . import hybrid_method  # noqa: F401  hybrid
from .baselines import ompl  # noqa: F401  rrtstar, informed_rrtstar, bitstar, prmstar, rrtconnect
