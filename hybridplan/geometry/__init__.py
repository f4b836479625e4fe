"""Geometry kernels below the problem layer (they import nothing else of hybridplan but errors).

``occupancy`` (the occupancy grid and its exact distances), ``squares`` (point/segment to
closed cells), ``polygon_table`` (exact point and segment distances to many polygons at
once, for :class:`~hybridplan.world.World`), ``distance_field`` (the grid's smooth field for optimisers), ``decompose`` (convex
pieces of a polygon), ``separation`` (separating half-planes), ``arcs`` (distances from circular
arcs), ``dubins`` and ``steering`` (Dubins and Reeds-Shepp paths).
"""
