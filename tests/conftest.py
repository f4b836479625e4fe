"""Shared test settings: a non-interactive matplotlib backend for the CLI's plots, and ``slow`` marks.

Tests of this suite's own files are marked ``slow`` where they are defined. The tests below, in
files owned elsewhere, each take more than about 2 s on a 2-core machine; they are marked here so
that the quick loop ``pytest -m "not slow"`` stays under a minute (CI runs everything).
"""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

#: node ids (a bare test name also covers all its parametrizations) marked ``slow``
SLOW_TESTS = (
    "tests/test_refine.py::test_curvature_bound_certified_and_dense",
    "tests/test_robustness.py::test_nothing_claimed_that_isnt_true",
    "tests/test_robustness.py::test_nothing_claimed_that_isnt_true_hybrid",
    "tests/test_grid_planning.py::test_hybrid_certifies_example_maps_and_brute_force_agrees[warehouse]",
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        nodeid = item.nodeid
        if any(nodeid == t or nodeid.startswith(t + "[") for t in SLOW_TESTS):
            item.add_marker(pytest.mark.slow)
