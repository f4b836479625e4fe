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
"""

from .cli import add_bench_arguments, bench_main
from .report import write_reports
from .rows import RunSpec, execute
from .runner import build_specs, load_checkpoint, parse_seeds, run_suite
from .sources import resolve_scenarios

__all__ = [
    "run_suite", "build_specs", "RunSpec", "execute", "resolve_scenarios", "parse_seeds",
    "load_checkpoint", "write_reports", "add_bench_arguments", "bench_main",
]
