"""The method registry: every planning method is looked up here by name.

A method module registers its entry point with :func:`register_method`; :func:`hybridplan.plan`
finds it with :func:`get_method`, so new methods need no change to callers.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from .errors import OptionsError, UnknownMethodError

__all__ = ["Method", "register_method", "get_method", "method_names", "coerce_options"]


@dataclass(frozen=True)
class Method:
    """A registered planning method.

    Attributes
    ----------
    name : str
    run : callable
        ``run(scenario, options, *, seed, time_limit, callback) -> PlanResult``. ``seed`` is an int for
        randomised methods (``plan`` draws one when the caller gives none) and ``None`` otherwise;
        ``time_limit`` is seconds or ``None``; ``callback`` is ``None`` or a callable given progress.
    options_type : type
        The typed options dataclass (its defaults are the documented defaults).
    randomised : bool
    description : str
    """

    name: str
    run: Callable[..., Any]
    options_type: type
    randomised: bool
    description: str


_REGISTRY: dict[str, Method] = {}


def register_method(name: str, options_type: type, *, randomised: bool, description: str):
    """Decorator registering ``run`` under ``name``."""

    def decorate(run):
        _REGISTRY[name] = Method(name, run, options_type, randomised, description)
        return run

    return decorate


def _ensure_loaded() -> None:
    # importing the method modules registers them; heavy dependencies load lazily inside them
    from . import methods  # noqa: F401


def method_names() -> list[str]:
    """Names of every registered method, sorted."""
    _ensure_loaded()
    return sorted(_REGISTRY)


def get_method(name: str) -> Method:
    """The registered method called ``name``; raises :class:`UnknownMethodError` otherwise."""
    _ensure_loaded()
    if not isinstance(name, str) or name not in _REGISTRY:
        raise UnknownMethodError("method", f"one of {sorted(_REGISTRY)}", name)
    return _REGISTRY[name]


def coerce_options(options_type: type, options: Any, field_prefix: str = "options"):
    """An ``options_type`` instance from ``None``, an instance, or a mapping of its fields.

    Unknown keys raise :class:`OptionsError` naming the key and listing the known ones.
    """
    if options is None:
        return options_type()
    if isinstance(options, options_type):
        return options
    if isinstance(options, Mapping):
        known = {f.name for f in dataclasses.fields(options_type)}
        for key in options:
            if key not in known:
                raise OptionsError(f"{field_prefix}.{key}", f"one of {sorted(known)}", key, detail="unknown option")
        return options_type(**options)
    raise OptionsError(field_prefix, f"None, a {options_type.__name__} or a dict of its fields", options)
