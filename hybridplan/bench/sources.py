"""Scenario sources of a benchmark suite: the ``--scenarios`` syntax.

A *source* is one of

``NAME``
    A built-in scenario (see :func:`hybridplan.builtin_names`), e.g. ``yarpiz`` or ``seed-env1``.
``builtins``
    Every built-in scenario.
``random:N1,N2,...[@K]``
    Seeded random worlds (:func:`hybridplan.random_scenario`, 100 x 100 m, radii 0.5-2 m): for each
    obstacle count ``N``, ``K`` worlds (default 1) with world seeds ``0 .. K-1``, named
    ``random-N-sS``. ``random:10,20,40`` is one world per count, ``random:50@5`` five worlds of 50.
``scaling``
    The scaling family: one random world (world seed 0) of each of 10, 30, 100, 300 and 1000 circles
    in 100 x 100 m, named ``scaling-N``. ``scaling@K`` gives ``K`` worlds per size
    (``scaling-N-sS``).
``family:NAME[@K]``
    ``K`` seeded worlds (default 20, world seeds ``0 .. K-1``) of the hard world family ``NAME``
    (:data:`hybridplan.datasets.FAMILIES`: ``bounds-endpoints``, ``circles-contact``,
    ``rect-passages``, ``maze``, ``slit``, ``dense-clearance``, ``dense-1000``, ``nonconvex``,
    ``mixed-random``), labelled ``NAME-sS`` (e.g. ``maze-s3``). ``family:maze,slit@5`` is five
    worlds of each of two families.
``families[@K]``
    ``K`` worlds (default 20) of every family.
``PATH``
    A scenario JSON file, or a folder: every ``*.json`` file in it (sorted, not recursive). A file
    that does not load still becomes a scenario of the suite (labelled by its file stem), so that
    each of its runs is reported as an error row instead of stopping the suite.

On the command line several sources are given space-separated and/or comma-separated, e.g.
``--scenarios yarpiz,seed-env1 random:10,20@3 ./worlds``; the numbers after ``random:`` are not
split off (``yarpiz,random:10,20,scaling`` is ``yarpiz``, ``random:10,20``, ``scaling``), nor are
family names after ``family:`` (``family:maze,slit@3,yarpiz`` is ``family:maze,slit@3``, ``yarpiz``).

Every scenario of a suite has a *label* (the ``scenario`` column of the rows): the scenario's own
``name``, made unique with a ``~2``, ``~3`` ... suffix when two sources give the same name.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import OptionsError, ScenarioError

__all__ = ["ScenarioEntry", "SCALING_SIZES", "FAMILY_WORLDS", "split_sources", "resolve_scenarios"]

#: obstacle counts of the ``scaling`` family
SCALING_SIZES: tuple[int, ...] = (10, 30, 100, 300, 1000)

_RANDOM_RE = re.compile(r"^random:(\d+(?:,\d+)*)(?:@(\d+))?$")
_SCALING_RE = re.compile(r"^scaling(?:@(\d+))?$")
_COUNT_RE = re.compile(r"^\d+(?:@\d+)?$")
_FAMILY_RE = re.compile(r"^family:([A-Za-z0-9_-]+(?:,[A-Za-z0-9_-]+)*)(?:@(\d+))?$")
_FAMILIES_RE = re.compile(r"^families(?:@(\d+))?$")
_NAME_AT_RE = re.compile(r"^([A-Za-z0-9_-]+)(?:@\d+)?$")

#: worlds per family of the ``family:NAME`` and ``families`` sources when no ``@K`` is given
FAMILY_WORLDS = 20


@dataclass(frozen=True)
class ScenarioEntry:
    """One scenario of a suite.

    Attributes
    ----------
    label : str
        Unique name in the suite (the ``scenario`` column).
    ref : str or dict
        What is handed to :func:`hybridplan.plan`: a built-in name, an absolute file path, or a
        scenario dict (random worlds).
    n_obstacles : int or None
        Number of obstacles; ``None`` when the scenario does not load.
    source : str
        The source it came from (for messages).
    scenario : Scenario or None
        The loaded scenario (``None`` when it does not load; it is then planned anyway so that the
        failure is reported per run).
    load_error : str
        Why it does not load, else ``""``.
    """

    label: str
    ref: Any
    n_obstacles: int | None
    source: str
    scenario: Any = None
    load_error: str = ""


def split_sources(tokens: str | Iterable[str]) -> list[str]:
    """Split command-line scenario tokens into sources (see the module docstring).

    Parameters
    ----------
    tokens : str or iterable of str
        Space- and/or comma-separated sources.

    Returns
    -------
    list of str
    """
    if isinstance(tokens, str):
        tokens = tokens.split()
    out: list[str] = []
    for token in tokens:
        for piece in (p.strip() for p in str(token).split(",")):
            if not piece:
                continue
            if out and _COUNT_RE.match(piece) and out[-1].startswith("random:") and "@" not in out[-1]:
                out[-1] = f"{out[-1]},{piece}"
            elif out and out[-1].startswith("family:") and "@" not in out[-1] and _is_family_piece(piece):
                out[-1] = f"{out[-1]},{piece}"
            else:
                out.append(piece)
    return out


def _is_family_piece(piece: str) -> bool:
    from ..datasets import FAMILIES

    m = _NAME_AT_RE.match(piece)
    return bool(m) and m.group(1) in FAMILIES


def _family_entries(names: list[str], k: int, source: str) -> list[ScenarioEntry]:
    from ..datasets import FAMILIES, family_scenario

    for name in names:
        if name not in FAMILIES:
            raise OptionsError("scenarios", f"family:NAME[@K] with NAME one of {', '.join(FAMILIES)}", source,
                               detail=f"unknown family {name!r}")
    if k < 1:
        raise OptionsError("scenarios", "family:NAME@K / families@K with K >= 1", source)
    out = []
    for name in names:
        for s in range(k):
            scen = family_scenario(name, s)
            out.append(ScenarioEntry(scen.name, scen.to_dict(), _n_obstacles(scen), source, scen))
    return out


def _n_obstacles(scenario) -> int:
    return len(scenario.world.obstacles)


def _from_file(path: Path, source: str) -> ScenarioEntry:
    from ..io.json_files import load_scenario

    try:
        scen = load_scenario(path)
    except (ScenarioError, ValueError, OSError) as exc:
        return ScenarioEntry(path.stem, str(path.resolve()), None, source, None, f"{type(exc).__name__}: {exc}")
    return ScenarioEntry(scen.name, str(path.resolve()), _n_obstacles(scen), source, scen)


def _repeats(text: str | None, form: str, source: str) -> int:
    """The ``@K`` of a source (1 when absent), at least 1."""
    k = int(text or 1)
    if k < 1:
        raise OptionsError("scenarios", f"{form} with K >= 1", source)
    return k


def _random_entries(counts, k: int, source: str, name_of) -> list[ScenarioEntry]:
    """``k`` seeded random circle worlds for every count, named by ``name_of(n, seed)``."""
    from ..datasets.builtin import random_scenario

    out = []
    for n in counts:
        for s in range(k):
            scen = random_scenario(n, seed=s, name=name_of(n, s))
            out.append(ScenarioEntry(scen.name, scen.to_dict(), n, source, scen))
    return out


def _expand(source: Any) -> list[ScenarioEntry]:
    from ..datasets.builtin import builtin_names, load_builtin
    from ..scenario import Scenario

    if isinstance(source, Scenario):
        return [ScenarioEntry(source.name, source.to_dict(), _n_obstacles(source), source.name, source)]
    if isinstance(source, Mapping):
        from ..io import scenario_from_dict

        scen = scenario_from_dict(source)
        return [ScenarioEntry(scen.name, scen.to_dict(), _n_obstacles(scen), scen.name, scen)]
    if isinstance(source, Path):
        source = str(source)
    if not isinstance(source, str) or not source:
        raise OptionsError("scenarios", "built-in names, 'builtins', 'random:...', 'scaling', 'family:...', "
                           "'families', paths or Scenarios", source)
    if source in builtin_names():
        scen = load_builtin(source)
        return [ScenarioEntry(source, source, _n_obstacles(scen), source, scen)]
    if source == "builtins":
        return [e for name in builtin_names() for e in _expand(name)]
    m = _RANDOM_RE.match(source)
    if m:
        k = _repeats(m.group(2), "random:N1,N2,...@K", source)
        return _random_entries([int(c) for c in m.group(1).split(",")], k, source,
                               lambda n, s: f"random-{n}-s{s}")
    m = _SCALING_RE.match(source)
    if m:
        k = _repeats(m.group(1), "scaling@K", source)
        return _random_entries(SCALING_SIZES, k, source,
                               lambda n, s: f"scaling-{n}" if k == 1 else f"scaling-{n}-s{s}")
    m = _FAMILY_RE.match(source)
    if m:
        return _family_entries(m.group(1).split(","), int(m.group(2) or FAMILY_WORLDS), source)
    m = _FAMILIES_RE.match(source)
    if m:
        from ..datasets import FAMILIES

        return _family_entries(list(FAMILIES), int(m.group(1) or FAMILY_WORLDS), source)
    p = Path(source)
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.suffix == ".json" and f.is_file())
        if not files:
            raise OptionsError("scenarios", "a folder holding scenario *.json files", source, detail="no .json file")
        return [_from_file(f, source) for f in files]
    if p.is_file() or p.suffix == ".json":
        if not p.exists():
            raise OptionsError("scenarios", "an existing scenario file", source, detail="no such file")
        return [_from_file(p, source)]
    raise OptionsError(
        "scenarios",
        f"a built-in ({', '.join(builtin_names())}), 'builtins', 'random:N1,N2[@K]', 'scaling[@K]', "
        "'family:NAME[@K]', 'families[@K]', a scenario JSON file or a folder of them",
        source,
    )


def resolve_scenarios(scenarios: Any) -> list[ScenarioEntry]:
    """The scenarios of a suite, in order, with unique labels.

    Parameters
    ----------
    scenarios : str, Scenario, dict, path, or a list of them
        Sources (see the module docstring). A string is split with :func:`split_sources`.

    Returns
    -------
    list of ScenarioEntry

    Raises
    ------
    OptionsError
        For a source that is none of the above (raised before any run).
    """
    from ..scenario import Scenario

    if isinstance(scenarios, (str, Path, Scenario, Mapping)):
        scenarios = split_sources(scenarios) if isinstance(scenarios, str) else [scenarios]
    else:
        scenarios = list(scenarios)
        flat: list[Any] = []
        for s in scenarios:
            flat.extend(split_sources(s) if isinstance(s, str) else [s])
        scenarios = flat
    if not scenarios:
        raise OptionsError("scenarios", "at least one scenario source", scenarios)
    entries: list[ScenarioEntry] = []
    seen: dict[str, int] = {}
    for source in scenarios:
        for e in _expand(source):
            label = e.label
            if any(x.label == label and x.ref == e.ref for x in entries):
                continue  # the same scenario twice (e.g. ``builtins`` and ``yarpiz``)
            if label in seen:
                seen[label] += 1
                label = f"{label}~{seen[e.label]}"
                while label in seen:  # pragma: no cover - pathological names
                    label += "~"
                e = ScenarioEntry(label, e.ref, e.n_obstacles, e.source, e.scenario, e.load_error)
            seen.setdefault(label, 1)
            entries.append(e)
    return entries
