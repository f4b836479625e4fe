"""The runs of a suite: seeds, methods and scenarios expanded into :class:`~hybridplan.bench.rows.RunSpec` rows."""

from __future__ import annotations

from typing import Any, Mapping

from ..errors import OptionsError
from .rows import RunSpec, canonical_options
from .sources import resolve_scenarios

__all__ = ["parse_seeds", "build_specs"]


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
    from ..methods.registry import get_method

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
