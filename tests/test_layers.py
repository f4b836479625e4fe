"""The house's shape: layers that import only downwards, and modules of a few hundred lines.

Every ``import`` of the package (at module level or inside a function, absolute or relative) is
read with ``ast``; a module may import its own layer and the layers below it, never one above.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hybridplan"

#: layer -> the top-level modules and packages of ``hybridplan`` in it (lowest first)
LAYERS = {
    0: ["errors", "options"],
    1: ["geometry"],
    2: ["world", "curves", "poses", "certify_hull", "certify", "metrics", "result", "scenario", "certified_result"],
    3: ["io", "datasets"],
    4: ["search"],
    5: ["methods"],
    6: ["planner", "cli", "plotting", "bench", "__init__", "__main__"],
}
_LAYER_OF = {name: layer for layer, names in LAYERS.items() for name in names}

#: largest module, lines
MAX_LINES = 500

def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        yield path, ".".join(parts), is_pkg


def _top(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "hybridplan":
        return None
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path, module: str, is_pkg: bool):
    tree = ast.parse(path.read_text())
    package = module.split(".") if is_pkg else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if node.module is None:
                # ``from . import x``: the imported names are modules of that package
                for a in node.names:
                    yield f"{target}.{a.name}", node.lineno
            else:
                yield target, node.lineno


def test_every_module_has_a_layer():
    missing = sorted({_top(m) for _, m, _ in _modules()} - set(_LAYER_OF))
    assert not missing, f"modules with no layer in LAYERS: {missing}"


def test_layers_import_only_downwards():
    bad = []
    for path, module, is_pkg in _modules():
        mine = _LAYER_OF[_top(module)]
        for target, line in _imports(path, module, is_pkg):
            top = _top(target)
            if top is None or top not in _LAYER_OF:
                continue
            if _LAYER_OF[top] > mine:
                bad.append(f"{module}:{line} imports {target} (layer {_LAYER_OF[top]} > {mine})")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_is_too_long(path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(PACKAGE)} has {n} lines (at most {MAX_LINES})"
