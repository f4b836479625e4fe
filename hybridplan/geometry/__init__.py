"""Geometry kernels below the problem layer: convex decomposition and separating half-planes."""
