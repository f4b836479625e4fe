"""Exceptions raised for malformed input.

Every error raised for bad input is a :class:`ValueError` subclass whose message names the field,
what was expected and what was found, in the style of scikit-learn's parameter validation.
Solver failures are never raised: they are reported in :class:`hybridplan.PlanResult.status`.
"""

from __future__ import annotations

__all__ = ["HybridPlanError", "ScenarioError", "OptionsError", "UnknownMethodError"]


class HybridPlanError(ValueError):
    """Base class of every input error raised by hybridplan.

    Parameters
    ----------
    field : str
        The key, argument or option that is wrong (e.g. ``"obstacles[2].radius"``).
    expected : str
        What a valid value looks like.
    got : object
        What was given; shown with ``repr`` (truncated).
    """

    def __init__(self, field: str, expected: str, got: object = None, *, detail: str | None = None):
        self.field = field
        self.expected = expected
        self.got = got
        self.detail = detail
        shown = repr(got)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        message = f"{field}: expected {expected}, got {shown}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)

    def within(self, prefix: str) -> "HybridPlanError":
        """The same error with ``field`` put under ``prefix`` (``"n_particles"`` -> ``"pso.n_particles"``).

        Used where a nested value is checked on its own and its parent knows the path to it.
        """
        field = f"{prefix}{self.field}" if self.field.startswith("[") else f"{prefix}.{self.field}"
        return type(self)(field, self.expected, self.got, detail=self.detail)


class ScenarioError(HybridPlanError):
    """A scenario (file or object) breaks a rule of the scenario format."""


class OptionsError(HybridPlanError):
    """An option or keyword argument is unknown or has an invalid value."""


class UnknownMethodError(HybridPlanError):
    """A planning method name is not in the registry."""
