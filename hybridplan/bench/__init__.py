"""Benchmark suites: every (scenario, method, seed) through :func:`hybridplan.plan`, with reports.

::

    from hybridplan.bench import run_suite
    rows = run_suite("builtins", ["pso", "rrtstar"], seeds=5, out_dir="bench-out")

or on the command line (``hybridplan bench``, also ``python -m hybridplan.bench``)::

    hybridplan bench --scenarios builtins random:10,30@3 --methods pso,rrtstar --seeds 5 --out bench-out

Modules
-------
:mod:`~hybridplan.bench.sources`
    The scenario-source syntax (built-in names, ``builtins``, ``random:N1,N2[@K]``,
    ``scaling[@K]``, files and folders).
:mod:`~hybridplan.bench.rows`
    :class:`RunSpec` and the row schema.
:mod:`~hybridplan.bench.runner`
    :func:`run_suite`: executors (local process pool, any ``Executor``, Dask), checkpoint, resume,
    progress bar.
:mod:`~hybridplan.bench.report`
    ``results.csv``, ``results.json``, ``summary.md``, plots.
:mod:`~hybridplan.bench.ompl_log`
    OMPL's benchmark log format and its SQLite database (Planner Arena).
:mod:`~hybridplan.bench.cli`
    The ``bench`` subcommand.

The names below are imported on first use, so ``hybridplan.bench.cli`` (the ``bench`` subcommand's
arguments, which the ``hybridplan`` CLI adds to its parser) loads no runner, report or Dask code.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: public name -> the submodule defining it
_LAZY = {
    "add_bench_arguments": "cli", "bench_main": "cli",
    "write_reports": "report",
    "RunSpec": "rows", "execute": "rows",
    "build_specs": "runner", "load_checkpoint": "runner", "parse_seeds": "runner", "run_suite": "runner",
    "resolve_scenarios": "sources",
}

__all__ = [
    "run_suite", "build_specs", "RunSpec", "execute", "resolve_scenarios", "parse_seeds",
    "load_checkpoint", "write_reports", "add_bench_arguments", "bench_main",
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from .cli import add_bench_arguments, bench_main
    from .report import write_reports
    from .rows import RunSpec, execute
    from .runner import build_specs, load_checkpoint, parse_seeds, run_suite
    from .sources import resolve_scenarios
