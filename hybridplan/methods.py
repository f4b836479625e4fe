"""Imports every module that registers a planning method (see :mod:`hybridplan.registry`).

:func:`hybridplan.get_method` imports only the module its :data:`~hybridplan.registry.METHODS` row
names; this module is the complete list, imported by :func:`~hybridplan.method_names` and for
names without a row, so a new method module needs one import line here (and, to load alone, a
row in ``METHODS``). Each module keeps its heavy dependency (casadi, ompl) behind a lazy import,
so loading them all stays cheap.
"""

from . import global_search  # noqa: F401  pso, pso-bezier, pso-spline, dms-pso
from . import reference  # noqa: F401  graph
from . import hybrid  # noqa: F401  refine, graph+refine
from . import hybrid_method  # noqa: F401  hybrid
from .baselines import ompl  # noqa: F401  rrtstar, informed_rrtstar, bitstar, prmstar, rrtconnect
