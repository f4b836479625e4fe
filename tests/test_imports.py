"""Imports: every module imports on its own, and ``import hybridplan`` stays light.

The heavy optional stacks (OMPL, matplotlib, Dask, casadi, Numba) load only in the code that uses them;
the method registry imports only the module of the method asked for.
"""

import importlib
import json
import os
import pkgutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

import hybridplan
from hybridplan.methods.registry import METHODS, get_method, method_names, options_type

HEAVY = ("ompl", "matplotlib", "dask", "distributed", "casadi", "numba")


def _python(code: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter (the test's own, same ``sys.path`` via the env)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, env=env)


def _loaded_after(code: str) -> set[str]:
    """Top-level names of the modules in ``sys.modules`` after running ``code`` in a fresh interpreter,
    plus the ``hybridplan.*`` modules by full name."""
    proc = _python(code + "\nimport sys, json\n"
                   "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} | "
                   "{m for m in sys.modules if m.startswith('hybridplan.')})))")
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def _all_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.walk_packages(hybridplan.__path__, "hybridplan."))


def test_walk_finds_the_package():
    mods = _all_modules()
    for name in ("hybridplan.cli", "hybridplan.planner", "hybridplan.methods.registry", "hybridplan.plotting",
                 "hybridplan.bench.runner"):
        assert name in mods


@pytest.mark.slow  # a child interpreter importing everything
def test_every_module_imports_in_one_interpreter():
    """Quick check: one fresh interpreter imports every module in turn."""
    mods = _all_modules()
    code = ("import importlib, sys\nbad = []\n"
            f"for m in {mods!r}:\n"
            "    try:\n        importlib.import_module(m)\n"
            "    except Exception as exc:\n        bad.append(f'{m}: {type(exc).__name__}: {exc}')\n"
            "print('\\n'.join(bad)); sys.exit(1 if bad else 0)")
    proc = _python(code)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.slow
def test_every_module_imports_on_its_own():
    """Each module in its own fresh interpreter (so no module relies on another having been imported first)."""
    mods = _all_modules()

    def one(mod):
        proc = _python(f"import {mod}")
        return mod, proc.returncode, proc.stderr.strip().splitlines()[-1:] if proc.returncode else []

    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        failures = [(m, err) for m, rc, err in pool.map(one, mods) if rc != 0]
    assert not failures, failures


def test_import_hybridplan_is_light():
    loaded = _loaded_after("import hybridplan")
    for heavy in HEAVY + ("numpy", "scipy"):
        assert heavy not in loaded, heavy


def test_public_names_resolve_without_heavy_stacks():
    loaded = _loaded_after("import hybridplan as hp\n"
                           "for name in hp.__all__: getattr(hp, name)\n"
                           "hp.method_names()")
    for heavy in HEAVY:
        assert heavy not in loaded, heavy


@pytest.mark.slow  # a child interpreter that plans
def test_default_plan_loads_only_what_it_uses():
    """A default (hybrid) plan imports no OMPL baselines, plotting, bench runner or heavy stack."""
    loaded = _loaded_after("import hybridplan as hp\nassert hp.plan('seed-env1', seed=0).feasible")
    for heavy in HEAVY:
        assert heavy not in loaded, heavy
    for mod in ("hybridplan.methods.ompl", "hybridplan.plotting", "hybridplan.bench.runner", "hybridplan.methods.refine"):
        assert mod not in loaded, mod


def test_lazy_attributes():
    import hybridplan as hp

    assert hp.plan is hp.planner.plan  # a public name, then a submodule by attribute
    assert hp.DEFAULT_METHOD in hp.method_names()
    assert set(hp.__all__) <= set(dir(hp))
    with pytest.raises(AttributeError):
        hp.no_such_name  # noqa: B018


def test_public_api_has_every_methods_options_type_and_nothing_private():
    import hybridplan as hp

    for name in METHODS:
        t = options_type(name)
        assert getattr(hp, t.__name__) is t, name  # the options type of every method is public
    for sub in ("PSOOptions", "RefineOptions", "CorridorOptions"):  # and the sub-options of hybrid
        assert sub in hp.__all__
    assert not [n for n in hp.__all__ if n.startswith("_")]
    for internal in ("curve_family", "as_scenario", "get_method", "register_method"):
        assert internal not in hp.__all__


def test_method_table_matches_the_registrations():
    names = method_names()
    assert set(METHODS) <= set(names)
    for name, (target, options) in METHODS.items():
        m = get_method(name)
        module, _, func = target.partition(":")
        assert m.run.__module__ == module and m.run.__name__ == func, (name, m.run)
        assert getattr(importlib.import_module(module), func) is m.run, name  # the table's name resolves
        assert m.options_type is options_type(name), name
        assert f"{m.options_type.__module__}:{m.options_type.__name__}" == options, name


def test_get_method_imports_only_its_module():
    loaded = _loaded_after("from hybridplan.methods.registry import get_method\nget_method('pso')")
    assert "hybridplan.methods.swarm" in loaded
    for mod in ("hybridplan.methods.ompl", "hybridplan.methods.hybrid", "hybridplan.methods.refine"):
        assert mod not in loaded, mod
    # an OMPL method loads its module, never OMPL itself
    loaded = _loaded_after("from hybridplan.methods.registry import get_method\nget_method('rrtstar')")
    assert "hybridplan.methods.ompl.methods" in loaded and "ompl" not in loaded
