"""The example grid scenarios shipped in ``hybridplan/maps`` (``office``, ``warehouse``, ``field``).

Each is a scenario JSON next to its ROS map_server map (YAML + PNG), made by ``scripts/make_maps.py``.

Unlike the world-family generators beside it (which import nothing but numpy, math and the
problem layer), this loader reads files (``importlib.resources``, :func:`hybridplan.io.load_scenario`).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ScenarioError

__all__ = ["example_map_names", "load_example"]


def _maps_dir():
    from importlib import resources

    return resources.files("hybridplan") / "maps"


def example_map_names() -> tuple[str, ...]:
    """Names of the example grid scenarios shipped in ``hybridplan/maps`` (``office``, ...)."""
    d = _maps_dir()
    if not d.is_dir():
        return ()
    return tuple(sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".json")))


def load_example(name: str):
    """The example grid scenario ``name`` (see :func:`example_map_names`) as a :class:`Scenario`."""
    from importlib import resources

    from ..io.json_files import load_scenario

    if name not in example_map_names():
        raise ScenarioError("scenario", f"one of the example maps {list(example_map_names())}", name)
    with resources.as_file(_maps_dir()) as folder:
        return load_scenario(Path(folder) / f"{name}.json")
