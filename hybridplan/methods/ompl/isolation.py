"""Where a plan runs: a fresh child interpreter (``"spawn"``) or this process in a watched thread."""

from __future__ import annotations

import dataclasses
import threading
import time

from ...io import scenario_from_dict
from ...scenario import Scenario
from .options import OMPLOptions

#: what the child interpreter runs (``python -c``): the caller's sys.path, then the job
_CHILD_BOOT = (
    "import pickle, sys\n"
    "sys.path[:] = pickle.load(sys.stdin.buffer)\n"
    "from hybridplan.methods.ompl import _child_main\n"
    "_child_main()\n"
)


def _child_main() -> None:
    """Entry point of the child interpreter: read the job from stdin, solve, pickle the answer to stdout."""
    import os
    import pickle
    import sys

    # the answer goes to the original stdout; anything printed meanwhile goes to stderr
    sys.stdout.flush()
    answer = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    parent = os.getppid()

    def orphan_watch() -> None:  # never outlive the caller (a killed Dask worker, say)
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=orphan_watch, daemon=True).start()
    try:
        planner, scenario_dict, options_dict, seed, budget = pickle.load(sys.stdin.buffer)
        from . import solve_ompl

        t_load = time.perf_counter()
        scenario = scenario_from_dict(scenario_dict)  # reads the map files again, before any planning
        load = time.perf_counter() - t_load
        out = solve_ompl(planner, scenario, OMPLOptions(**options_dict), seed, budget)
        out.setdefault("timings", {})["map_load"] = load
    except BaseException as exc:  # report, never leave the parent guessing
        import traceback

        out = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}
    pickle.dump(out, answer)
    answer.close()


class _ChildStartError(RuntimeError):
    """The child interpreter could not be started (then the plan runs in-process)."""


def _solve_isolated(planner: str, scenario: Scenario, options: OMPLOptions, seed, budget: float) -> dict:
    """Run :func:`solve_ompl` in a fresh child interpreter with a hard timeout."""
    import multiprocessing.spawn
    import pickle
    import subprocess
    import sys

    job = (planner, scenario.to_dict(), dataclasses.asdict(options), seed, budget)
    data = pickle.dumps(list(sys.path)) + pickle.dumps(job)
    flags = getattr(subprocess, "_args_from_interpreter_flags", lambda: [])()
    cmd = [multiprocessing.spawn.get_executable(), *flags, "-c", _CHILD_BOOT]
    hard = budget + float(options.worker_slack)
    t0 = time.perf_counter()
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    except OSError as exc:
        raise _ChildStartError(f"{type(exc).__name__}: {exc}") from exc
    failure = ""
    answer = b""
    try:
        answer, _ = proc.communicate(data, timeout=hard)
    except subprocess.TimeoutExpired:
        failure = f"the OMPL worker process did not answer within {hard:g} s and was killed"
    finally:
        if proc.poll() is None:  # timed out, or the caller was interrupted
            proc.kill()
            proc.communicate()
    wall = time.perf_counter() - t0
    out = None
    if not failure:
        try:
            out = pickle.loads(answer)
        except Exception:
            failure = "the OMPL worker process died without answering"
    if out is None:
        code = proc.returncode
        return {"error": failure + (f" (exit code {code})" if code not in (None, 0) else ""), "wall": wall}
    out["wall"] = wall
    return out


def _solve_in_process(planner: str, scenario: Scenario, options: OMPLOptions, seed, budget: float,
                      callback) -> dict:
    """Run :func:`solve_ompl` here, in a thread watched for ``budget + worker_slack`` seconds."""
    box: dict[str, dict] = {}

    def target() -> None:
        try:
            from . import solve_ompl

            box["out"] = solve_ompl(planner, scenario, options, seed, budget, on_progress=callback)
        except Exception as exc:  # an OMPL binding error is a solver failure, not an input error
            box["out"] = {"error": f"{type(exc).__name__}: {exc}"}

    hard = budget + float(options.worker_slack)
    t0 = time.perf_counter()
    worker = threading.Thread(target=target, daemon=True, name=f"hybridplan-ompl-{planner}")
    worker.start()
    worker.join(hard)
    wall = time.perf_counter() - t0
    if worker.is_alive():
        return {"error": f"the in-process OMPL planner did not finish within {hard:g} s "
                         "(watchdog; its thread is left running)", "wall": wall}
    out = box.get("out") or {"error": "the in-process OMPL planner thread ended without an answer"}
    out["wall"] = wall
    return out


def _where(options: OMPLOptions) -> tuple[str, str | None]:
    """``("spawn", None)`` or ``("in-process", reason)``."""
    import multiprocessing as mp

    if options.isolation == "none":
        return "in-process", "options.isolation='none'"
    if mp.current_process().daemon:
        return "in-process", ("this is a daemonic process (e.g. a default Dask worker), "
                              "which does not start child processes")
    return "spawn", None

