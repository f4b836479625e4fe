"""Running a suite: :func:`run_suite` ties the specs (:mod:`~hybridplan.bench.specs`), the executors
(:mod:`~hybridplan.bench.executors`), the checkpoint (:mod:`~hybridplan.bench.checkpoint`), the
progress bar (:mod:`~hybridplan.bench.progress`) and the reports together.

Execution
---------
* Default: a local :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn`` context and
  ``workers`` processes (default: the number of CPUs).
* ``executor=``: any object with the ``concurrent.futures.Executor`` ``submit`` method whose futures
  have ``result()`` and work with :func:`concurrent.futures.wait` (a thread pool, a process pool, a
  ``dask.distributed`` ``ClientExecutor``...). It is not shut down by the suite.
* ``executor=`` a ``dask.distributed.Client``, or ``executor="tcp://host:8786"`` (a scheduler
  address; the suite opens and closes its own client): runs go to Dask workers through
  ``client.get_executor()``. Dask is an optional dependency (``pip install hybridplan[distributed]``)
  imported only then. Workers need ``hybridplan`` importable.

Fresh processes for seeded OMPL runs
------------------------------------
OMPL's seed is process-wide and only acts once per process. The OMPL methods already run every plan
in a fresh child process by default (``OMPLOptions.isolation="process"``), so they are reproducible
in any worker that may start child processes. Runs of OMPL methods with ``isolation="none"`` would
not be: on the default local pool they are sent to a second pool with ``max_tasks_per_child=1``
(one fresh worker per run); with a user executor this cannot be enforced. Dask workers started by a
nanny are *daemonic* by default and do not start child processes: there the OMPL methods run in the
worker process itself, under OMPL's own time limit and a watchdog (``metrics["isolation"]`` is
``"in-process"``), and only the first OMPL run of each worker process gets its seed (the row's
message says when a seed was not applied). For reproducible seeded OMPL rows on Dask, start the
workers with ``DASK_DISTRIBUTED__WORKER__DAEMON=False`` (config ``distributed.worker.daemon: False``).

Output folder
-------------
``runs.jsonl`` (checkpoint), ``scenarios.json`` (label -> the scenario JSON that was planned, or its
load error; merged over suites), and the reports of :mod:`hybridplan.bench.report`.

Checkpoint and resume
---------------------
Each finished row is appended at once to ``OUTDIR/runs.jsonl`` (one JSON object a line, flushed), so
an interrupted suite keeps what it has done. With ``resume=True`` the rows already in that file are
kept and their keys ``(scenario, method, options, seed, time_limit)`` are not run again (error rows
too, unless ``retry_errors=True``, in which case the new row replaces the old one).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

from .checkpoint import CHECKPOINT, SCENARIOS, _Checkpoint, _save_scenarios, load_checkpoint
from .executors import _Pool, _run_specs
from .progress import Progress
from .rows import row_key
from .specs import _build, build_specs, parse_seeds

__all__ = ["build_specs", "run_suite", "load_checkpoint", "parse_seeds", "Progress", "CHECKPOINT", "SCENARIOS"]


def run_suite(
    scenarios: Any,
    methods: Any,
    seeds: Any,
    out_dir: str | Path,
    *,
    method_options: Mapping[str, Any] | None = None,
    time_limit: float | None = None,
    executor: Any = None,
    workers: int | None = None,
    progress: bool = True,
    resume: bool = True,
    retry_errors: bool = False,
    optimality_gap: bool = True,
    reports: bool = True,
) -> list[dict]:
    """Run every (scenario, method, seed) of a suite through :func:`hybridplan.plan` and write the reports.

    Parameters
    ----------
    scenarios : str, Scenario, dict, path, or a list of them
        Scenario sources (see :mod:`hybridplan.bench.sources`): built-in names, ``"builtins"``,
        ``"random:10,20,40"``, ``"random:50@5"``, ``"scaling"``, scenario files or folders.
    methods : str or list of str
        Registered method names (a comma-separated string is accepted).
    seeds : int, str or iterable of int
        ``5`` means seeds ``0 .. 4`` (see :func:`parse_seeds`). Every method is run once per seed;
        deterministic methods ignore the seed.
    out_dir : str or Path
        Output folder (created): ``runs.jsonl`` checkpoint, ``results.csv``, ``results.json``,
        ``summary.md``, ``plots/*.png``, ``ompl_benchmark/*.log`` and ``ompl_benchmark.db``
        (see :mod:`hybridplan.bench.report`).
    method_options : dict of str to dict, optional
        Options per method name, e.g. ``{"pso": {"pso": {"n_particles": 10}}}``. Invalid values make
        error rows, not an exception.
    time_limit : float, optional
        ``plan(..., time_limit=...)`` of every run, seconds.
    executor : Executor, dask Client or str, optional
        Where runs execute (see the module docstring); default a local ``spawn`` process pool.
    workers : int, optional
        Processes of the local pool (default: CPU count). Ignored with ``executor``.
    progress : bool
        Draw a progress bar on stderr.
    resume : bool
        Keep the rows already in ``OUTDIR/runs.jsonl`` and skip their keys. ``False`` starts afresh
        (the old checkpoint is renamed ``runs.jsonl.bak``).
    retry_errors : bool
        With ``resume``, run again the keys whose stored row is an error row.
    optimality_gap : bool
        Passed to ``plan()`` (the exact-oracle gap).
    reports : bool
        Write ``results.*``, ``summary.md``, plots and the OMPL logs after the runs.

    Returns
    -------
    list of dict
        The rows of this suite (one per run, in suite order: scenario, method, seed), including
        rows resumed from the checkpoint. The reports cover every row in the checkpoint (earlier
        suites into the same folder included).

    Raises
    ------
    OptionsError, UnknownMethodError
        For bad arguments, before any run.
    KeyboardInterrupt
        After cancelling pending runs; the rows done are in the checkpoint and the reports.

    Notes
    -----
    The local pool uses the ``spawn`` start method, so a script calling ``run_suite`` must guard
    its entry point with ``if __name__ == "__main__":`` (workers import the main module).
    """
    entries, specs = _build(scenarios, methods, seeds, method_options=method_options, time_limit=time_limit,
                            optimality_gap=optimality_gap)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _save_scenarios(out, entries)
    if not resume and (out / CHECKPOINT).exists():
        (out / CHECKPOINT).replace(out / (CHECKPOINT + ".bak"))
    stored = {row_key(r): r for r in load_checkpoint(out)}
    todo = [s for s in specs if s.key not in stored or (retry_errors and stored[s.key].get("error"))]
    todo = list({s.key: s for s in todo}.values())
    bar = Progress(len(todo), skipped=len(specs) - len(todo)) if progress and todo else None
    checkpoint = _Checkpoint(out)

    def on_row(row: dict) -> None:
        checkpoint.append(row)
        stored[row_key(row)] = row
        if bar is not None:
            bar.update(row)

    pool = _Pool(executor, workers) if todo else None
    try:
        if todo:
            in_flight = max(2 * (workers or os.cpu_count() or 1), 4)
            if pool.client is not None or not pool.owned:
                in_flight = max(in_flight, 64)
            _run_specs(todo, pool, on_row, in_flight)
    except BaseException:
        if pool is not None:
            pool.shutdown(cancel=True)
            pool = None
        raise
    finally:
        if pool is not None:
            pool.shutdown()
        checkpoint.close()
        if bar is not None:
            bar.close()
        if reports:
            from .report import write_reports

            write_reports(out, load_checkpoint(out), scenario_order=[e.label for e in entries])
    return [stored[s.key] for s in specs if s.key in stored]
