"""Where a suite's runs execute: a local spawn pool, any ``concurrent.futures`` executor, or Dask."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Sequence

from ..errors import OptionsError
from .rows import OMPL_METHODS as _OMPL_METHODS, RunSpec, describe_exception, error_row, execute

__all__ = []


def _needs_fresh_process(spec: RunSpec) -> bool:
    if spec.method not in _OMPL_METHODS:
        return False
    try:
        return json.loads(spec.options).get("isolation", "process") == "none"
    except (ValueError, AttributeError):
        return False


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
