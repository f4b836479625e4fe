"""Shared test settings: a non-interactive matplotlib backend for the CLI's plots, and ``slow`` marks.

Tests are marked ``slow`` where they are defined, except in the files listed below, which other work
edits at the same time: their slow tests (each more than about half a second on a 2-core machine, or
a long list of parametrizations where a few represent the rest) are named here, so that the quick
loop ``pytest -m "not slow"`` stays well under a minute. CI runs everything.
"""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

#: node ids (a bare test name also covers all its parametrizations) marked ``slow``
SLOW_TESTS = (
    # the oracle against the full visibility graph: the quick loop keeps the smaller worlds
    "tests/test_oracle.py::test_lazy_equals_full_on_dense_1000",
    "tests/test_oracle.py::test_lazy_equals_full_on_random_circle_worlds[300-2-0.0]",
    "tests/test_oracle.py::test_lazy_equals_full_on_random_circle_worlds[600-4-0.0]",
    "tests/test_oracle.py::test_lazy_equals_full_on_families[0-dense-clearance]",
    "tests/test_oracle.py::test_lazy_equals_full_on_families[1-dense-clearance]",
    *(f"tests/test_oracle.py::test_lazy_equals_full_on_mixed_worlds[{s}]" for s in range(10, 40)),
    *(f"tests/test_oracle.py::test_random_worlds_against_polygonised_visibility[{s}]" for s in range(4, 12)),
    # PSO over ten seeds per world: the quick loop keeps yarpiz
    "tests/test_pso.py::test_pso_feasible_on_builtins_for_most_seeds[seed-env1]",
    "tests/test_pso.py::test_pso_feasible_on_builtins_for_most_seeds[seed-env2]",
    "tests/test_pso.py::test_pso_feasible_on_builtins_for_most_seeds[seed-env3]",
)


@pytest.hookimpl(tryfirst=True)  # before ``-m`` deselects by the marks
def pytest_collection_modifyitems(config, items):
    for item in items:
        nodeid = item.nodeid
        if any(nodeid == t or nodeid.startswith(t + "[") for t in SLOW_TESTS):
            item.add_marker(pytest.mark.slow)
