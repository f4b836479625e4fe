"""Planning methods: each module turns an algorithm of :mod:`hybridplan.search` into a :class:`~hybridplan.result.PlanResult`.

The declarative table :data:`hybridplan.methods.registry.METHODS` names every method's entry point
and options type; :func:`~hybridplan.methods.registry.get_method` imports only the module of the
method asked for. Importing this package imports none of them.

=====================  =========================================================================
module                 methods
=====================  =========================================================================
``hybrid``             ``hybrid`` (the default: PSO, routes, corridor refinement, certificate)
``hybrid_options``     ``HybridOptions`` and the ``refine`` methods' options
``hybrid_nlp``         the IPOPT hybrid (the default's last fallback on occupancy grids)
``refine``             ``refine``, ``graph+refine`` (IPOPT refinement of a given or exact route)
``swarm``              ``pso``, ``pso-bezier``, ``pso-spline``, ``dms-pso`` (the seed method)
``graph``              ``graph`` (the exact shortest path, made G1 with arcs)
``ompl/``              ``rrtstar``, ``bitstar``, ... and their Dubins / Reeds-Shepp variants
``registry``           the table, look-up by name, option coercion
=====================  =========================================================================
"""
