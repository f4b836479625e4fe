"""Search algorithms on plain data (a :class:`~hybridplan.scenario.Scenario` in, arrays and outcomes out).

=====================  =========================================================================
module                 job
=====================  =========================================================================
``cost``               the seed paper's cost ``L * (1 + beta * violation)``, batch-first
``pso``                particle swarm optimisation over a box (global-best and DMS-PSO)
``lattice``            shortest paths on a lattice of an occupancy grid (grid warm starts)
``homotopy``           winding signatures: which PSO curves are different routes
``oracle/``            the exact tangent-graph shortest path (lazy A* or the full graph)
``routes``             candidate routes for the corridor: oracle, PSO class, lattice
``corridor``           control points from a route and their per-span half-planes
``corridor_qp``        the convex subproblem (PIQP or a CasADi conic solver)
``corridor_refine``    the corridor iterations (``CorridorOptions``): every iterate collision-free
``refine/``            the CasADi/IPOPT NLP refinement by stage (options, geometry, warm start,
                       NLP build, solver cache, driver)
=====================  =========================================================================

None of them builds a :class:`~hybridplan.result.PlanResult`: that is :mod:`hybridplan.methods`' job.
"""
