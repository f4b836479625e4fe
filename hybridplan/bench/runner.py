"""Running a suite: executors, the JSONL checkpoint, resuming, the progress bar.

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

import json
import multiprocessing as mp
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..errors import OptionsError
from .rows import OMPL_METHODS as _OMPL_METHODS, RunSpec, canonical_options, describe_exception, error_row, execute, row_key
from .sources import resolve_scenarios

__all__ = ["build_specs", "run_suite", "load_checkpoint", "parse_seeds", "Progress", "CHECKPOINT"]

#: name of the checkpoint file in the output folder
CHECKPOINT = "runs.jsonl"
#: name of the file of the suite's scenarios (label -> scenario JSON) in the output folder
SCENARIOS = "scenarios.json"



# ---------------------------------------------------------------------------------------------
# specs
# ---------------------------------------------------------------------------------------------


def parse_seeds(seeds: Any) -> list[int]:
    """Seeds of a suite.

    Parameters
    ----------
    seeds : int, str or iterable of int
        ``5`` (or ``"5"``) means seeds ``0 .. 4``; ``"0,3,7"`` a list; ``"10:15"`` the range
        ``10 .. 14``; an iterable is taken as is.

    Returns
    -------
    list of int
        Distinct seeds in the order given.
    """
    if isinstance(seeds, bool):
        raise OptionsError("seeds", "a count, a list of integers, 'a,b,c' or 'start:stop'", seeds)
    if isinstance(seeds, int):
        if seeds < 1:
            raise OptionsError("seeds", "a count >= 1", seeds)
        return list(range(seeds))
    if isinstance(seeds, str):
        text = seeds.strip()
        try:
            if ":" in text:
                a, b = (int(x) for x in text.split(":"))
                out = list(range(a, b))
            elif "," in text:
                out = [int(x) for x in text.split(",") if x.strip()]
            else:
                return parse_seeds(int(text))
        except ValueError:
            raise OptionsError("seeds", "a count, 'a,b,c' or 'start:stop' of integers", seeds) from None
    else:
        try:
            out = [int(s) for s in seeds]
        except (TypeError, ValueError):
            raise OptionsError("seeds", "a count or an iterable of integers", seeds) from None
    if not out or any(s < 0 for s in out):
        raise OptionsError("seeds", "one or more integers >= 0", seeds)
    return list(dict.fromkeys(out))


def _parse_methods(methods: Any) -> list[str]:
    from ..registry import get_method

    if isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",") if m.strip()]
    methods = list(dict.fromkeys(methods))
    if not methods:
        raise OptionsError("methods", "one or more registered method names", methods)
    for m in methods:
        get_method(m)  # raises UnknownMethodError before any work
    return methods


def build_specs(
    scenarios: Any,
    methods: Any,
    seeds: Any,
    *,
    method_options: Mapping[str, Any] | None = None,
    time_limit: float | None = None,
    optimality_gap: bool = True,
) -> list[RunSpec]:
    """Every run of a suite, scenario-major then method then seed.

    Parameters are those of :func:`run_suite`.

    Returns
    -------
    list of RunSpec

    Raises
    ------
    OptionsError, UnknownMethodError
        For unknown methods, bad seeds, bad scenario sources, options for methods not in the suite.
        Option *values* are not checked here: an invalid one makes error rows.
    """
    return _build(scenarios, methods, seeds, method_options=method_options, time_limit=time_limit,
                  optimality_gap=optimality_gap)[1]


def _build(scenarios, methods, seeds, *, method_options, time_limit, optimality_gap):
    entries = resolve_scenarios(scenarios)
    methods = _parse_methods(methods)
    seed_list = parse_seeds(seeds)
    method_options = dict(method_options or {})
    for name in method_options:
        if name not in methods:
            raise OptionsError("method_options", f"keys among the suite's methods {methods}", name)
    opts = {}
    for m in methods:
        try:
            opts[m] = canonical_options(method_options.get(m))
        except (TypeError, ValueError) as exc:
            raise OptionsError(f"method_options.{m}", "a JSON-serialisable mapping", method_options.get(m),
                               detail=str(exc)) from None
    if time_limit is not None:
        if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)) or not time_limit > 0:
            raise OptionsError("time_limit", "None or a number of seconds > 0", time_limit)
        time_limit = float(time_limit)
    return entries, [
        RunSpec(e.label, e.ref, e.n_obstacles, m, opts[m], s, time_limit, bool(optimality_gap))
        for e in entries for m in methods for s in seed_list
    ]


def _save_scenarios(out: Path, entries) -> None:
    """Merge the suite's scenarios (label -> scenario JSON, or the load error) into ``scenarios.json``."""
    path = out / SCENARIOS
    known: dict = {}
    if path.exists():
        try:
            known = json.loads(path.read_text())
        except ValueError:
            known = {}
    for e in entries:
        if e.scenario is not None:
            known[e.label] = e.scenario.to_dict()
        else:
            known[e.label] = {"source": str(e.ref), "load_error": e.load_error}
    path.write_text(json.dumps(known, allow_nan=False) + "\n")


def _needs_fresh_process(spec: RunSpec) -> bool:
    if spec.method not in _OMPL_METHODS:
        return False
    try:
        return json.loads(spec.options).get("isolation", "process") == "none"
    except (ValueError, AttributeError):
        return False


# ---------------------------------------------------------------------------------------------
# checkpoint
# ---------------------------------------------------------------------------------------------


def load_checkpoint(out_dir: str | Path) -> list[dict]:
    """Rows of ``OUTDIR/runs.jsonl`` (the last row of a key wins; a torn last line is ignored)."""
    path = Path(out_dir) / CHECKPOINT
    rows: dict[tuple, dict] = {}
    if not path.exists():
        return []
    with path.open() as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
                rows[row_key(row)] = row
            except (ValueError, KeyError, TypeError):
                continue  # a line cut by an interruption
    return list(rows.values())


class _Checkpoint:
    def __init__(self, out_dir: Path):
        self.path = out_dir / CHECKPOINT
        if self.path.exists():  # drop a line torn by an interruption, so that appends start clean
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                with self.path.open("r+b") as fh:
                    fh.truncate(data.rfind(b"\n") + 1)
        self.fh = self.path.open("a")

    def append(self, row: dict) -> None:
        self.fh.write(json.dumps(row, allow_nan=False) + "\n")
        self.fh.flush()
        try:
            os.fsync(self.fh.fileno())
        except OSError:  # pragma: no cover
            pass

    def close(self) -> None:
        self.fh.close()


# ---------------------------------------------------------------------------------------------
# progress bar
# ---------------------------------------------------------------------------------------------


def _hms(seconds: float) -> str:
    seconds = int(max(0, seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """A plain-text progress bar on a stream (stderr by default).

    On a terminal the bar is redrawn in place; otherwise a line is written every 5 % of the runs.

    Parameters
    ----------
    total : int
        Runs to do.
    skipped : int
        Runs already done (resumed), shown in the bar.
    stream : file, optional
    """

    def __init__(self, total: int, skipped: int = 0, stream=None, width: int = 28):
        self.total, self.skipped, self.width = total, skipped, width
        self.stream = stream if stream is not None else sys.stderr
        self.done = self.errors = 0
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_pct = -1
        self.draw(force=True)

    def update(self, row: dict) -> None:
        """Count one finished row."""
        self.done += 1
        if row.get("error"):
            self.errors += 1
        self.last = f"{row.get('scenario')}/{row.get('method')}/s{row.get('seed')}"
        self.draw()

    def draw(self, force: bool = False) -> None:
        """Write the bar."""
        n = max(self.total, 1)
        frac = self.done / n
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / self.done * (self.total - self.done) if self.done else float("nan")
        filled = int(round(self.width * frac))
        bar = "#" * filled + "-" * (self.width - filled)
        text = (f"bench [{bar}] {self.done}/{self.total} runs"
                + (f" ({self.skipped} resumed)" if self.skipped else "")
                + (f", {self.errors} errors" if self.errors else "")
                + f"  {_hms(elapsed)} elapsed"
                + (f", ~{_hms(eta)} left" if self.done and self.done < self.total else ""))
        if self.tty:
            self.stream.write("\r" + text.ljust(100)[:120])
        else:
            pct = int(100 * frac) // 5
            if not force and pct == self._last_pct and self.done != self.total:
                return
            self._last_pct = pct
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------------------------------------
# executors
# ---------------------------------------------------------------------------------------------


def _local_pool(workers: int | None, *, fresh: bool = False) -> ProcessPoolExecutor:
    ctx = mp.get_context("spawn")
    kwargs: dict[str, Any] = {"max_workers": workers or os.cpu_count() or 1, "mp_context": ctx}
    if fresh:
        kwargs["max_tasks_per_child"] = 1
    return ProcessPoolExecutor(**kwargs)


def _dask_executor(target: Any):
    """``(executor, client_to_close)`` for a Dask ``Client`` or scheduler address."""
    try:
        from dask.distributed import Client
    except ImportError:  # pragma: no cover - depends on the environment
        raise OptionsError(
            "executor", "dask.distributed installed for a Dask scheduler (pip install 'hybridplan[distributed]')",
            target, detail="dask.distributed is not importable",
        ) from None
    if isinstance(target, str):
        client = Client(target)
        return client.get_executor(), client
    return target.get_executor(), None


def _is_dask_client(obj: Any) -> bool:
    mod = type(obj).__module__ or ""
    return mod.startswith("distributed") and hasattr(obj, "get_executor")


class _Pool:
    """The executor(s) of a suite; restarts the local pool if a worker dies."""

    def __init__(self, executor: Any, workers: int | None):
        self.workers = workers
        self.client = None
        self.owned = executor is None
        if executor is None:
            self.main = _local_pool(workers)
        elif isinstance(executor, str) or _is_dask_client(executor):
            self.main, self.client = _dask_executor(executor)
        elif callable(getattr(executor, "submit", None)):
            self.main = executor
        else:
            raise OptionsError("executor", "None, a concurrent.futures Executor, a dask Client or 'tcp://host:port'",
                               executor)
        self.fresh = None

    def submit(self, spec: RunSpec):
        if self.owned and _needs_fresh_process(spec):
            if self.fresh is None:
                self.fresh = _local_pool(self.workers, fresh=True)
            return self.fresh.submit(execute, spec)
        return self.main.submit(execute, spec)

    def restart(self) -> None:
        """Replace a broken local pool."""
        if not self.owned:
            return
        for ex in (self.main, self.fresh):
            if ex is not None:
                ex.shutdown(wait=False, cancel_futures=True)
        self.main, self.fresh = _local_pool(self.workers), None

    def shutdown(self, *, cancel: bool = False) -> None:
        if self.owned:
            for ex in (self.main, self.fresh):
                if ex is not None:
                    ex.shutdown(wait=not cancel, cancel_futures=cancel)
        if self.client is not None:
            self.client.close()


# ---------------------------------------------------------------------------------------------
# the suite
# ---------------------------------------------------------------------------------------------


def _run_specs(specs: Sequence[RunSpec], pool: _Pool, on_row, max_in_flight: int) -> None:
    """Run every spec, calling ``on_row(row)`` as each finishes (in completion order)."""
    queue = list(reversed(specs))
    in_flight: dict[Any, RunSpec] = {}
    retried: set[tuple] = set()

    def fill():
        while queue and len(in_flight) < max_in_flight:
            spec = queue.pop()
            try:
                in_flight[pool.submit(spec)] = spec
            except BrokenProcessPool as exc:
                if pool.owned:
                    queue.append(spec)
                    pool.restart()
                else:  # the caller's executor is broken: nothing more can run on it
                    on_row(error_row(spec, "submit failed: " + describe_exception(exc)))
            except Exception as exc:  # e.g. the spec cannot be pickled
                on_row(error_row(spec, "submit failed: " + describe_exception(exc)))

    fill()
    while in_flight:
        done, _ = wait(list(in_flight), return_when=FIRST_COMPLETED)
        broken = False
        for fut in done:
            spec = in_flight.pop(fut)
            try:
                row = fut.result()
            except BrokenProcessPool as exc:
                broken = True
                if spec.key not in retried:  # perhaps an innocent bystander of a crash: once more
                    retried.add(spec.key)
                    queue.append(spec)
                    continue
                row = error_row(spec, "worker process died: " + describe_exception(exc))
            except Exception as exc:
                row = error_row(spec, "worker failed: " + describe_exception(exc))
            on_row(row)
        if broken:
            for fut, spec in list(in_flight.items()):  # every future of a broken pool fails too
                fut.cancel()
                if spec.key not in retried:
                    retried.add(spec.key)
                    queue.append(spec)
                else:
                    on_row(error_row(spec, "worker process died"))
                del in_flight[fut]
            pool.restart()
        fill()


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
