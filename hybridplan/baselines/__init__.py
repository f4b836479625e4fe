"""Baseline planners for comparison: the OMPL sampling-based planners (:mod:`hybridplan.baselines.ompl`)."""
