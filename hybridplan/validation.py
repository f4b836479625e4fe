"""Small checks for option values; each raises :class:`~hybridplan.errors.OptionsError` naming the field."""

from __future__ import annotations

import math

import numpy as np

from .errors import OptionsError

__all__ = ["is_int", "is_real", "check_int", "check_float"]


def is_int(value) -> bool:
    """An integer (Python or numpy), not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def is_real(value) -> bool:
    """A finite real number (Python or numpy), not a bool."""
    return (isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
            and math.isfinite(value))


def check_int(value, name: str, low: int | None = None) -> None:
    """``value`` is an integer (not a bool), at least ``low`` when given."""
    if not is_int(value) or (low is not None and value < low):
        raise OptionsError(name, "an integer" + (f" >= {low}" if low is not None else ""), value)


def check_float(value, name: str, low: float | None = None, high: float | None = None, *, open_low: bool = False) -> None:
    """``value`` is a finite real number in ``[low, high]`` (``(low, high]`` with ``open_low``)."""
    if not is_real(value):
        raise OptionsError(name, "a finite number", value)
    if low is not None and (value < low or (open_low and value == low)):
        raise OptionsError(name, f"a number {'>' if open_low else '>='} {low}", value)
    if high is not None and value > high:
        raise OptionsError(name, f"a number <= {high}", value)
