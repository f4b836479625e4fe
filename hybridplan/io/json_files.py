"""Reading and writing the scenario and result JSON formats of ``formats.md``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

from ..errors import HybridPlanError, ScenarioError
from ..result import PlanResult
from ..scenario import Scenario, check_header

__all__ = ["load_scenario", "scenario_from_dict", "save_scenario", "save_result", "load_result", "as_scenario"]


def scenario_from_dict(data: Mapping[str, Any], base_dir: str | Path | None = None) -> Scenario:
    """A :class:`Scenario` from the JSON object of ``formats.md``, reading the map files it names.

    Each ``occupancy_grid`` obstacle's ``map`` (a ROS map_server YAML or a MovingAI ``.map``) is read
    relative to ``base_dir`` (the scenario file's folder); the path is kept as written, so
    :meth:`Scenario.to_dict` writes it back unchanged. Without a ``base_dir``, a relative ``map`` is
    an error unless the entry carries ``resolved_map``, the absolute path
    :meth:`~hybridplan.geometry.occupancy.OccupancyGrid.to_dict` adds (so
    ``scenario_from_dict(s.to_dict())`` round-trips). Everything else is
    :meth:`Scenario.from_dict`'s, which reads no files.
    """
    check_header(data)  # a malformed scenario is reported before any map is read
    base = Path(base_dir) if base_dir is not None else None
    obstacles = [_read_grid(o, f"obstacles[{i}]", base)
                 if isinstance(o, Mapping) and o.get("type") == "occupancy_grid" else o
                 for i, o in enumerate(data["obstacles"])]
    scenario = Scenario.from_dict({**data, "obstacles": obstacles})
    return scenario.replace(source=base / "scenario.json") if base is not None else scenario


def _read_grid(spec: Mapping, key: str, base_dir: Path | None):
    from .maps import load_map

    if "map" not in spec:
        raise ScenarioError(f"{key}.map", "a map file path (required for an occupancy_grid)", None, detail="missing key")
    raw = spec["map"]
    if not isinstance(raw, (str, Path)) or not str(raw):
        raise ScenarioError(f"{key}.map", "a map file path (string)", raw)
    path = Path(raw)
    if not path.is_absolute():
        resolved = spec.get("resolved_map")
        if base_dir is None and isinstance(resolved, str) and Path(resolved).is_absolute() and Path(resolved).is_file():
            return load_map(Path(resolved), f"{key}.map", source=str(raw))
        if base_dir is None:
            raise ScenarioError(f"{key}.map", "an absolute path (the scenario has no folder to resolve a relative one)",
                                str(raw), detail="load the scenario from a file or pass base_dir")
        path = base_dir / path
    return load_map(path, f"{key}.map", source=str(raw))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario JSON file; relative map paths resolve against its folder."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError("scenario", "a readable scenario file", str(path), detail=exc.strerror) from None
    try:
        # NaN and Infinity parse to floats here so that validation rejects them naming their key
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError("scenario", "valid JSON", str(path), detail=f"line {exc.lineno}: {exc.msg}") from None
    scen = scenario_from_dict(data, base_dir=path.parent)
    return scen.replace(source=path)


def save_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write a scenario as JSON."""
    Path(path).write_text(json.dumps(scenario.to_dict(), indent=2) + "\n")


def save_result(result: PlanResult, path: str | Path) -> None:
    """Write a :class:`~hybridplan.PlanResult` as the result JSON of ``formats.md``."""
    Path(path).write_text(json.dumps(result.to_dict(), allow_nan=False) + "\n")


def load_result(path: str | Path) -> PlanResult:
    """Read a result JSON file (the format :func:`save_result` writes) as a :class:`PlanResult`.

    ``poses`` (``[[x, y, yaw], ...]``, optional in ``formats.md``) is read back when present; a
    malformed key raises :class:`~hybridplan.errors.HybridPlanError` naming it (see
    :meth:`PlanResult.from_dict`).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise HybridPlanError("result", "a readable result file", str(path), detail=exc.strerror) from None
    except json.JSONDecodeError as exc:
        raise HybridPlanError("result", "valid JSON", str(path), detail=f"line {exc.lineno}: {exc.msg}") from None
    return PlanResult.from_dict(data)


def as_scenario(obj: Any) -> Scenario:
    """A :class:`Scenario` from a Scenario, a dict, a JSON file path, or a built-in scenario name."""
    if isinstance(obj, Scenario):
        return obj
    if isinstance(obj, Mapping):
        return scenario_from_dict(obj)
    if isinstance(obj, (str, Path)):
        from ..datasets.builtin import builtin_names, load_builtin

        p = Path(obj)
        if isinstance(obj, str) and obj in builtin_names():
            return load_builtin(obj)
        if p.suffix == ".json" or p.exists():
            return load_scenario(p)
        raise ScenarioError(
            "scenario", f"a scenario file or a built-in name ({', '.join(builtin_names())})", str(obj)
        )
    raise ScenarioError("scenario", "a Scenario, a dict, a file path or a built-in name", obj)
