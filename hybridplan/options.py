"""One way to declare, check, coerce and describe option dataclasses.

Every options type of the package is declared with :func:`options_dataclass` and fields made by
:func:`option` (or :func:`nested` for options of options), each carrying a *check* from a small
vocabulary: :class:`Int`, :class:`Real`, :class:`OneOf`, :class:`Bool`, :class:`Points` and
:class:`Nested`, any of them ``optional=True`` to allow ``None``. Construction runs
:func:`validate`: every field's check, then the class's own ``_check`` method for rules across
fields (e.g. ``n_ctrl >= degree + 1``), which raises through :func:`fail` like the checks do.

Field paths: an error names the field relative to the options object that raised it
(``PSOOptions(n_particles=-1)`` names ``n_particles``); :func:`coerce` re-raises the errors of
nested options with the parent field's prefix, so ``plan(method="hybrid", options={"pso": ...})``
reports ``hybrid.pso.<field>``. Unknown keys name their dotted path and suggest the closest known
name (:mod:`difflib`), nested names included.

:func:`describe` lists every field of an options type (dotted name, type, default, one-line
description from the class docstring's ``Attributes`` / ``Parameters`` section or the field's
``doc``), for :func:`hybridplan.methods.registry.show_options`.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import re
from numbers import Integral, Real as _RealNumber
from typing import Any, Callable, Iterator, Mapping, NamedTuple

import numpy as np

from .errors import OptionsError

__all__ = ["Check", "Int", "Real", "OneOf", "Bool", "Points", "Nested", "option", "nested",
           "options_dataclass", "validate", "coerce", "fail", "describe", "OptionRow", "is_int", "is_real"]

#: key of a field's check in ``dataclasses.field(metadata=...)``
CHECK = "hybridplan.check"
#: key of a field's one-line description (overrides the docstring)
DOC = "hybridplan.doc"


def is_int(value) -> bool:
    """An integer (Python or numpy), not a bool."""
    return isinstance(value, Integral) and not isinstance(value, (bool, np.bool_))


def is_real(value) -> bool:
    """A finite real number (Python or numpy), not a bool."""
    return isinstance(value, _RealNumber) and not isinstance(value, (bool, np.bool_)) and math.isfinite(value)


def fail(field: str, expected: str, got: Any, *, detail: str | None = None):
    """Raise :class:`OptionsError` for ``field`` (the one way every option check reports)."""
    raise OptionsError(field, expected, got, detail=detail)


# -- the checks ------------------------------------------------------------------------------------
class Check:
    """A check of one value: ``check(value, field)`` returns the value to store or raises.

    Parameters
    ----------
    optional : bool
        ``None`` is valid too.
    expected : str, optional
        What the error message says a valid value is (default: built from the check).
    """

    def __init__(self, *, optional: bool = False, expected: str | None = None):
        self.optional = optional
        self._expected = expected

    def __call__(self, value: Any, field: str) -> Any:
        if value is None and self.optional:
            return None
        return self.check(value, field)

    def check(self, value: Any, field: str) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self) -> str:
        """What a valid value is, without the ``None or`` of an optional check."""
        raise NotImplementedError  # pragma: no cover

    @property
    def expected(self) -> str:
        text = self._expected or self.describe()
        return ("None or " + text) if self.optional and not self._expected else text

    def fail(self, field: str, value: Any):
        fail(field, self.expected, value)


def _bounds_text(kind: str, low, high, open_low: bool, open_high: bool) -> str:
    if low is not None and high is not None:
        return f"{kind} in {'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
    if low is not None:
        return f"{kind} {'>' if open_low else '>='} {low:g}"
    if high is not None:
        return f"{kind} {'<' if open_high else '<='} {high:g}"
    return "an integer" if kind == "an integer" else "a finite number"


class Int(Check):
    """An integer (Python or numpy, not a bool) in ``[low, high]`` (either bound may be ``None``)."""

    def __init__(self, low: int | None = None, high: int | None = None, **kw):
        super().__init__(**kw)
        self.low, self.high = low, high

    def check(self, value, field):
        if not is_int(value) or (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
            self.fail(field, value)
        return value

    def describe(self):
        return _bounds_text("an integer", self.low, self.high, False, False)


class Real(Check):
    """A finite real number (not a bool) between ``low`` and ``high``, each bound closed unless ``open_*``."""

    def __init__(self, low: float | None = None, high: float | None = None, *, open_low: bool = False,
                 open_high: bool = False, **kw):
        super().__init__(**kw)
        self.low, self.high, self.open_low, self.open_high = low, high, open_low, open_high

    def check(self, value, field):
        if not is_real(value):
            self.fail(field, value)
        lo, hi = self.low, self.high
        if (lo is not None and (value < lo or (self.open_low and value == lo))) or (
                hi is not None and (value > hi or (self.open_high and value == hi))):
            self.fail(field, value)
        return value

    def describe(self):
        return _bounds_text("a number", self.low, self.high, self.open_low, self.open_high)


class OneOf(Check):
    """One of a fixed set of values (compared with ``==``)."""

    def __init__(self, choices, **kw):
        super().__init__(**kw)
        self.choices = tuple(choices)

    def check(self, value, field):
        try:
            known = value in self.choices
        except (TypeError, ValueError):  # e.g. an array, whose == gives no single truth value
            known = False
        if not known or isinstance(value, (bool, np.bool_)) != any(isinstance(c, bool) for c in self.choices):
            self.fail(field, value)
        return value

    def describe(self):
        return f"one of {list(self.choices)}"


class Bool(Check):
    """``True`` or ``False`` (a numpy bool too); integers are not accepted."""

    def check(self, value, field):
        if not isinstance(value, (bool, np.bool_)):
            self.fail(field, value)
        return value

    def describe(self):
        return "a bool"


class Points(Check):
    """A sequence of at least ``min_points`` finite ``(x, y)`` points, stored as nested tuples."""

    def __init__(self, min_points: int = 2, **kw):
        super().__init__(**kw)
        self.min_points = min_points

    def check(self, value, field):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            fail(field, "a sequence of (x, y) points", value)
        if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < self.min_points:
            fail(field, f"an array of shape (n, 2), n >= {self.min_points}", arr.shape)
        if not np.all(np.isfinite(arr)):
            fail(field, "finite coordinates", value)
        # nested tuples: hashable, and JSON-friendly in a result's options
        return tuple((float(x), float(y)) for x, y in arr)

    def describe(self):
        return "a sequence of (x, y) points"


class Nested(Check):
    """Options of options: an instance of ``options_type`` or a mapping of its fields (see :func:`coerce`)."""

    def __init__(self, options_type: type, factory: Callable[[], Any] | None = None, **kw):
        super().__init__(**kw)
        self.options_type = options_type
        self.factory = factory

    def check(self, value, field):
        # a mapping overrides the field's own default (e.g. DMS-PSO's variant), not the type's
        base = self.factory() if self.factory is not None and isinstance(value, Mapping) else None
        return coerce(self.options_type, value, field, base=base)

    def describe(self):
        return f"a {self.options_type.__name__} or a dict of its fields"


# -- declaring -------------------------------------------------------------------------------------
def option(default: Any = dataclasses.MISSING, check: Check | None = None, *,
           factory: Callable[[], Any] | Any = dataclasses.MISSING, doc: str | None = None):
    """A dataclass field with its check (and optionally its one-line description)."""
    if check is None:
        raise TypeError("an option needs a check")
    meta = {CHECK: check} if doc is None else {CHECK: check, DOC: doc}
    return dataclasses.field(default=default, default_factory=factory, metadata=meta)


def nested(options_type: type, factory: Callable[[], Any] | None = None, *, doc: str | None = None):
    """A field holding options of ``options_type`` (default: its defaults, or ``factory()``)."""
    return option(check=Nested(options_type, factory), factory=factory or options_type, doc=doc)


def validate(self) -> None:
    """Run every field's check (storing what it returns), then ``self._check()`` if the class has one."""
    for f in dataclasses.fields(self):
        value = getattr(self, f.name)
        new = f.metadata[CHECK](value, f.name)
        if new is not value:
            object.__setattr__(self, f.name, new)
    extra = getattr(self, "_check", None)
    if extra is not None:
        extra()


def options_dataclass(cls: type) -> type:
    """Make ``cls`` a frozen dataclass whose construction runs :func:`validate`.

    Every field must be declared with :func:`option` or :func:`nested` (a ``TypeError`` at class
    definition otherwise), so that no option goes unchecked.
    """
    if "__post_init__" in cls.__dict__:
        raise TypeError(f"{cls.__name__}: put rules across fields in a _check method, not __post_init__")
    cls.__post_init__ = validate
    cls = dataclasses.dataclass(frozen=True)(cls)
    unchecked = [f.name for f in dataclasses.fields(cls) if CHECK not in f.metadata]
    if unchecked:
        raise TypeError(f"{cls.__name__}: fields without a check: {unchecked}")
    return cls


# -- coercing --------------------------------------------------------------------------------------
def _join(prefix: str | None, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _nested_type(f: dataclasses.Field) -> type | None:
    check = f.metadata.get(CHECK)
    return check.options_type if isinstance(check, Nested) else None


def _names(options_type: type, prefix: str = "") -> Iterator[str]:
    """Every field's dotted name, nested ones included."""
    for f in dataclasses.fields(options_type):
        yield prefix + f.name
        sub = _nested_type(f)
        if sub is not None:
            yield from _names(sub, prefix + f.name + ".")


def _suggestion(options_type: type, key: str) -> str | None:
    """The known dotted name closest to ``key`` (compared by its last part; the first in field order on a tie)."""
    best, score = None, 0.0
    for name in _names(options_type):
        s = difflib.SequenceMatcher(None, key, name.rpartition(".")[2]).ratio()
        if s > score:
            best, score = name, s
    return best if score >= 0.6 else None


def coerce(options_type: type, value: Any, field: str | None = None, *, label: str | None = None,
           base: Any = None):
    """An ``options_type`` instance from ``None`` (the defaults), an instance, or a mapping of its fields.

    Parameters
    ----------
    options_type : type
        An options dataclass.
    value : None, options_type or mapping
    field : str, optional
        The dotted path of ``value`` (e.g. ``"hybrid.pso"``): errors of its fields are re-raised
        with this prefix. ``None``: errors name the fields bare.
    label : str, optional
        The name of ``value`` itself when it has the wrong type (default: ``field``, or
        ``"options"`` without one); :func:`hybridplan.plan` names its ``options`` argument so.
    base : options_type, optional
        What a mapping's missing fields are taken from (default: ``options_type()``), e.g. a
        nested field's own default.

    Raises
    ------
    OptionsError
        For a value of the wrong type, an unknown key (naming its dotted path and suggesting the
        closest known name), or an invalid field.
    """
    if value is None:
        return options_type()
    if isinstance(value, options_type):
        return value
    if not isinstance(value, Mapping):
        fail(label or field or "options", f"None, a {options_type.__name__} or a dict of its fields", value)
    known = [f.name for f in dataclasses.fields(options_type) if f.init]
    for key in value:
        if key not in known:
            near = _suggestion(options_type, str(key))
            fail(_join(field, str(key)), f"one of {sorted(known)}", key,
                 detail="unknown option" + (f"; did you mean {near!r}?" if near else ""))
    try:
        return options_type(**value) if base is None else dataclasses.replace(base, **value)
    except OptionsError as err:
        if not field:
            raise
        raise err.within(field) from None


# -- describing ------------------------------------------------------------------------------------
class OptionRow(NamedTuple):
    """One line of :func:`describe`: a field's dotted name, type, default and description."""

    name: str
    type: str
    default: Any
    description: str
    depth: int


_ENTRY = re.compile(r"^([A-Za-z_]\w*(?:\s*,\s*[A-Za-z_]\w*)*)\s*:\s*(.*)$")
_SECTIONS = ("Attributes", "Parameters")


def _docstring_entries(cls: type) -> dict[str, tuple[str, str]]:
    """``name -> (type spec, description)`` from the Attributes / Parameters section of ``cls``'s docstring."""
    lines = inspect.cleandoc(cls.__doc__ or "").splitlines()
    out: dict[str, tuple[str, str]] = {}
    in_section, names, spec, text = False, None, "", []

    def flush():
        if names:
            for n in names:
                out.setdefault(n, (spec, " ".join(text)))

    for i, line in enumerate(lines):
        if line.strip() in _SECTIONS and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            flush()
            in_section, names = True, None
            continue
        if not in_section or set(line.strip()) == {"-"}:
            continue
        if line[:1].strip():  # a line at the section's indentation: an entry, or prose ending one
            flush()
            m = _ENTRY.match(line)
            names, spec, text = ([n.strip() for n in m.group(1).split(",")], m.group(2), []) if m else (None, "", [])
        elif names is not None and line.strip():
            text.append(line.strip())
    flush()
    return out


def _one_line(text: str, width: int = 100) -> str:
    """The first sentence of ``text``, cut at ``width`` characters on a word boundary."""
    first = re.split(r"(?<=[.!?])\s+(?=[A-Z(`\"])", text.strip(), maxsplit=1)[0] if text else ""
    if len(first) > width:
        first = first[: width - 4].rsplit(" ", 1)[0] + " ..."
    return first


def _field_docs(options_type: type) -> dict[str, tuple[str, str]]:
    docs: dict[str, tuple[str, str]] = {}
    for klass in options_type.__mro__:  # a subclass without its own entries takes its bases'
        for name, entry in _docstring_entries(klass).items():
            docs.setdefault(name, entry)
    return docs


def describe(options_type: type, default: Any = None, prefix: str = "", depth: int = 0) -> list[OptionRow]:
    """Every field of ``options_type`` (nested options expanded, with their actual defaults)."""
    default = options_type() if default is None else default
    docs = _field_docs(options_type)
    rows = []
    for f in dataclasses.fields(options_type):
        spec, text = docs.get(f.name, ("", ""))
        description = f.metadata.get(DOC) or _one_line(text) or spec
        value = getattr(default, f.name)
        # the docstring's type spec says more than the annotation (e.g. the choices of a string)
        typ = re.split(r",\s*default\b", spec)[0].strip() or (
            f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type)))
        rows.append(OptionRow(prefix + f.name, typ, value, description, depth))
        sub = _nested_type(f)
        if sub is not None:
            rows.extend(describe(sub, value, prefix + f.name + ".", depth + 1))
    return rows
