"""The ``hybridplan bench`` subcommand.

::

    hybridplan bench --scenarios SOURCE [SOURCE ...] --methods M1,M2 [--seeds 5] --out OUTDIR
                     [--time-limit S] [--workers N] [--scheduler tcp://host:8786]
                     [--options JSON|@file.json] [--no-resume] [--retry-errors] [--no-gap]
                     [--no-progress]

``--options`` is a JSON object keyed by method name, e.g.
``'{"pso": {"pso": {"n_particles": 20}}, "rrtstar": {"range": 5}}'``, or ``@path`` of a file holding
one. Exit codes: 0 every run finished without raising, 1 some runs are error rows, 2 bad input,
130 interrupted (the rows done are kept; run the same command again to resume).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from ..errors import HybridPlanError, OptionsError

__all__ = ["add_bench_arguments", "bench_main", "standalone_main"]

_EPILOG = """scenario sources: a built-in name, 'builtins' (all of them), 'random:10,20,40' (one seeded
random world per obstacle count), 'random:50@5' (5 worlds of 50 circles), 'scaling' (10, 30, 100,
300, 1000 circles in 100x100 m), a scenario JSON file, or a folder of them.
seeds: '5' (0..4), '0,3,7' or '10:15' (10..14)."""


def add_bench_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``bench`` arguments to ``parser`` (e.g. a subparser of the ``hybridplan`` CLI).

    Parameters
    ----------
    parser : argparse.ArgumentParser

    Returns
    -------
    argparse.ArgumentParser
        ``parser``, for chaining.
    """
    parser.description = "Run a benchmark suite: every scenario x method x seed through plan()."
    parser.epilog = _EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("--scenarios", nargs="+", required=True, metavar="SOURCE",
                        help="scenario sources, space- or comma-separated (see below)")
    parser.add_argument("--methods", required=True, help="comma-separated method names (see `hybridplan methods`)")
    parser.add_argument("--seeds", default="5", help="seed count or list (default 5: seeds 0..4)")
    parser.add_argument("--out", required=True, help="output folder (results.csv, summary.md, plots, ...)")
    parser.add_argument("--time-limit", type=float, default=None, help="plan() time limit of every run, seconds")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: CPU count)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on a Dask cluster, e.g. tcp://host:8786 (pip install hybridplan[distributed])")
    parser.add_argument("--options", default=None,
                        help="method options: a JSON object keyed by method name, or @file.json")
    parser.add_argument("--no-resume", dest="resume", action="store_false",
                        help="start afresh instead of skipping the runs already in OUTDIR")
    parser.add_argument("--retry-errors", action="store_true", help="when resuming, run error rows again")
    parser.add_argument("--no-gap", dest="gap", action="store_false",
                        help="skip the exact optimality-gap oracle")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    return parser


def _options(text: str | None) -> dict | None:
    if text is None:
        return None
    if text.startswith("@"):
        try:
            text = Path(text[1:]).read_text()
        except OSError as exc:
            raise OptionsError("--options", "a readable JSON file after @", text, detail=exc.strerror) from None
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise OptionsError("--options", "a JSON object keyed by method name", text, detail=exc.msg) from None
    if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
        raise OptionsError("--options", "a JSON object mapping method names to option objects", value)
    return value


def bench_main(args: argparse.Namespace) -> int:
    """Run the suite described by parsed ``bench`` arguments; returns the exit code.

    Raises
    ------
    HybridPlanError
        For bad input (the ``hybridplan`` CLI turns it into exit code 2).
    """
    from .runner import run_suite

    if args.workers is not None and args.workers < 1:
        raise OptionsError("--workers", "an integer >= 1", args.workers)
    try:
        rows = run_suite(
            args.scenarios, args.methods, args.seeds, args.out,
            method_options=_options(args.options), time_limit=args.time_limit,
            executor=args.scheduler, workers=args.workers, progress=args.progress,
            resume=args.resume, retry_errors=args.retry_errors, optimality_gap=args.gap,
        )
    except KeyboardInterrupt:
        print(f"hybridplan bench: interrupted; the finished runs are in {args.out} "
              "(run the same command again to resume)", file=sys.stderr)
        return 130
    errors = sum(1 for r in rows if r.get("error"))
    feasible = sum(1 for r in rows if r.get("feasible"))
    print(f"{len(rows)} runs ({feasible} certified feasible, {errors} errors); "
          f"results in {Path(args.out) / 'results.csv'}, summary in {Path(args.out) / 'summary.md'}")
    return 1 if errors else 0


def standalone_main(argv: Sequence[str] | None = None) -> int:
    """``python -m hybridplan.bench``: parse ``argv`` and run; returns the exit code."""
    parser = add_bench_arguments(argparse.ArgumentParser(prog="hybridplan bench"))
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    args = parser.parse_args(argv)
    try:
        return bench_main(args)
    except HybridPlanError as exc:
        if args.debug:
            raise
        print(f"hybridplan bench: error: {exc}", file=sys.stderr)
        return 2
