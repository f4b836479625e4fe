"""The ``hybridplan`` command line.

Exit codes: 0 a feasible (certified) path was found, 1 none was found, 2 bad input (a one-line
message on stderr naming the problem; the traceback only with ``--debug``).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

from .errors import HybridPlanError

__all__ = ["main"]

EXIT_FEASIBLE, EXIT_NOT_FOUND, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors are bad input too: exit 2 with one line
        self.exit(EXIT_BAD_INPUT, f"hybridplan: error: {message}\n")


def _build_parser() -> argparse.ArgumentParser:
    from .planner import DEFAULT_METHOD

    parser = _Parser(prog="hybridplan", description="Smooth, certified 2D path planning.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("plan", help="plan a path for a scenario file or built-in")
    p.add_argument("scenario", help="a scenario JSON file or a built-in name (see `hybridplan scenarios`)")
    p.add_argument("--method", default=DEFAULT_METHOD, help=f"planning method (default {DEFAULT_METHOD}; see `hybridplan methods`)")
    p.add_argument("--seed", type=int, default=None, help="random seed (randomised methods)")
    p.add_argument("--time-limit", type=float, default=None, help="planning budget in seconds")
    p.add_argument("--start-heading", metavar="RAD", default=None,
                   help="the direction to leave the start in, radians CCW from +x, overriding the scenario's "
                        "('free' for none)")
    p.add_argument("--goal-heading", metavar="RAD", default=None,
                   help="the direction to reach the goal in, radians CCW from +x, overriding the scenario's "
                        "('free' for none)")
    p.add_argument("--options", default=None, help="method options as JSON, e.g. '{\"pso\": {\"n_particles\": 80}}'")
    p.add_argument("--out", default=None, help="write the result JSON here")
    p.add_argument("--plot", default=None, help="write a PNG of the plan here")
    p.add_argument("--convergence", default=None, help="write a PNG of best cost against PSO iteration here")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")

    s = sub.add_parser("scenarios", help="list the built-in scenarios, or print one as JSON")
    s.add_argument("--show", metavar="NAME", default=None, help="print this built-in as scenario JSON")
    s.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")

    from .bench.cli import add_bench_arguments

    b = sub.add_parser("bench", help="run a benchmark suite: scenarios x methods x seeds through plan()")
    add_bench_arguments(b)
    b.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")

    m = sub.add_parser("methods", help="list the planning methods")
    m.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")
    return parser


_FREE = ("free", "none", "null")


def _heading_arg(text: str | None, flag: str):
    """The value of ``--start-heading`` / ``--goal-heading``: a float (validated as a heading by the
    scenario, so NaN and infinities are rejected naming the key), or ``None`` for ``free``."""
    if text.strip().lower() in _FREE:
        return None
    try:
        return float(text)
    except ValueError:
        raise HybridPlanError(flag, "a heading in radians (a finite number) or 'free'", text) from None


def _heading_changes(args) -> dict:
    """The headings given on the command line, checked before any work (NaN, infinities and
    non-numbers are bad input naming the key) and normalised like the scenario's."""
    from .scenario import _heading

    changes = {}
    for flag, attr in (("--start-heading", "start_heading"), ("--goal-heading", "goal_heading")):
        text = getattr(args, attr, None)
        if text is not None:
            changes[attr] = _heading(_heading_arg(text, flag), attr)
    return changes


def _cmd_plan(args) -> int:
    from .io.json_files import as_scenario, save_result
    from .planner import plan

    options = None
    if args.options is not None:
        try:
            options = json.loads(args.options)
        except json.JSONDecodeError as exc:
            raise HybridPlanError("--options", "a JSON object", args.options, detail=exc.msg) from None
    headings = _heading_changes(args)
    scenario = as_scenario(args.scenario)
    if headings:  # the command line overrides the scenario's headings
        scenario = scenario.replace(**headings)
    result = plan(scenario, args.method, options=options, seed=args.seed, time_limit=args.time_limit)
    print(result.summary())
    if args.out:
        save_result(result, args.out)
    if args.plot or args.convergence:
        from . import plotting

        if args.plot:
            ax = plotting.plot_result(result, scenario)
            ax.figure.savefig(args.plot, dpi=130, bbox_inches="tight")
        if args.convergence:
            ax = plotting.plot_convergence(result)
            ax.figure.savefig(args.convergence, dpi=130, bbox_inches="tight")
    return EXIT_FEASIBLE if result.feasible else EXIT_NOT_FOUND


def _cmd_scenarios(args) -> int:
    from .datasets.builtin import builtin_json, builtin_names, load_builtin

    if args.show:
        sys.stdout.write(builtin_json(args.show))
        return 0
    for name in builtin_names():
        s = load_builtin(name)
        line = (f"{name:12s} {len(s.world.obstacles):3d} obstacles  bounds {list(s.world.bounds)}  "
                f"start {list(s.start)}  goal {list(s.goal)}")
        for key in ("start_heading", "goal_heading"):
            if getattr(s, key) is not None:
                line += f"  {key} {getattr(s, key):.6g}"
        print(line)
    return 0


def _cmd_bench(args) -> int:
    from .bench.cli import bench_main

    return bench_main(args)


def _cmd_methods(args) -> int:
    from .methods.registry import get_method, method_names

    for name in method_names():
        m = get_method(name)
        print(f"{name:18s} {m.description}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    handlers = {"plan": _cmd_plan, "scenarios": _cmd_scenarios, "bench": _cmd_bench, "methods": _cmd_methods}
    try:
        return handlers[args.command](args)
    except HybridPlanError as exc:
        if args.debug:
            raise
        print(f"hybridplan: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
