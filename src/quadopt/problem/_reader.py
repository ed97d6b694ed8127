"""The problem-file reader: typed access to a TOML table with key paths, and no silently ignored keys.

Every reader of a problem file (the pieces, the task options, the ``[show]`` table) goes through
:class:`_Table`, so that an error always names the file, the key path (``primitive.a[2]``), the
value and what was expected, and an unknown key is always an error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from quadopt.errors import InvalidInput, ProblemFileError


class _Table:
    """A TOML table being read: every key taken is remembered, the rest are errors at :meth:`done`."""

    def __init__(self, value: Any, source: str, key: str, what: str = "a table"):
        if not isinstance(value, Mapping):
            raise ProblemFileError(source, key or "(top level)",
                                   f"expected {what}, got {_describe(value)}")
        self.table = value
        self.source = source
        self.key = key
        self.used: set[str] = set()

    def path(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def error(self, name: str, message: str) -> ProblemFileError:
        return ProblemFileError(self.source, self.path(name), message)

    def has(self, name: str) -> bool:
        return name in self.table

    def raw(self, name: str, default: Any = ..., ) -> Any:
        self.used.add(name)
        if name not in self.table:
            if default is ...:
                raise self.error(name, "missing (required)")
            return default
        return self.table[name]

    def number(self, name: str, default: Any = ..., *, positive: bool = False,
               nonnegative: bool = False, allow_inf: bool = False, unit: str = "") -> Any:
        if default is not ... and name not in self.table:
            self.used.add(name)
            return default
        return _number(self.raw(name), self.source, self.path(name), positive=positive,
                       nonnegative=nonnegative, allow_inf=allow_inf, unit=unit)

    def integer(self, name: str, default: Any = ..., *, minimum: int = 0) -> Any:
        if default is not ... and name not in self.table:
            self.used.add(name)
            return default
        value = self.raw(name)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(name, f"expected an integer >= {minimum}, got {_describe(value)}")
        return value

    def string(self, name: str, default: Any = ..., *, choices: tuple[str, ...] | None = None) -> Any:
        if default is not ... and name not in self.table:
            self.used.add(name)
            return default
        value = self.raw(name)
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {_describe(value)}")
        if choices is not None and value not in choices:
            raise self.error(name, f"expected one of {', '.join(repr(c) for c in choices)}, "
                                   f"got {value!r}")
        return value

    def vector(self, name: str, length: int | None, default: Any = ..., unit: str = "") -> Any:
        if default is not ... and name not in self.table:
            self.used.add(name)
            return default
        return _vector(self.raw(name), self.source, self.path(name), length, unit)

    def sub(self, name: str, what: str = "a table") -> "_Table":
        return _Table(self.raw(name), self.source, self.path(name), what)

    def done(self, allowed_hint: tuple[str, ...] | None = None) -> None:
        unknown = [k for k in self.table if k not in self.used]
        if unknown:
            allowed = allowed_hint if allowed_hint is not None else tuple(sorted(self.used))
            raise self.error(unknown[0], "unknown key; expected one of "
                             + ", ".join(allowed) if allowed else "unknown key (this table takes none)")


def _describe(value: Any) -> str:
    kind = {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a table"}.get(type(value), type(value).__name__)
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{kind} {text}"


def _number(value: Any, source: str, key: str, *, positive: bool = False, nonnegative: bool = False,
            allow_inf: bool = False, unit: str = "") -> float:
    what = "a number"
    if positive:
        what += " > 0"
    elif nonnegative:
        what += " >= 0"
    if unit:
        what += f" ({unit})"
    if allow_inf:
        what += ' or inf'
    if allow_inf and value in ("inf", "infinity"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemFileError(source, key, f"expected {what}, got {_describe(value)}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ProblemFileError(source, key, f"expected {what}, got {value!r}")
    if (positive and not x > 0) or (nonnegative and not x >= 0):
        raise ProblemFileError(source, key, f"expected {what}, got {value!r}")
    return x


def _vector(value: Any, source: str, key: str, length: int | None, unit: str = "") -> np.ndarray:
    what = f"a list of {length} numbers" if length is not None else "a list of numbers"
    if length == 3:
        what += " [x, y, z]"
    if unit:
        what += f" ({unit})"
    if not isinstance(value, list):
        raise ProblemFileError(source, key, f"expected {what}, got {_describe(value)}")
    if length is not None and len(value) != length:
        raise ProblemFileError(source, key, f"expected {what}, got {len(value)} entries")
    return np.array([_number(v, source, f"{key}[{i}]", unit=unit) for i, v in enumerate(value)])


def _matrix(value: Any, source: str, key: str, unit: str = "m") -> np.ndarray:
    """(N, 3) coefficients: a list of N rows [x, y, z], row k-1 for harmonic k."""
    if not isinstance(value, list):
        raise ProblemFileError(source, key, "expected a list of rows [x, y, z] (one per harmonic, "
                               f"{unit}), got {_describe(value)}")
    rows = [_vector(row, source, f"{key}[{i}]", 3, unit) for i, row in enumerate(value)]
    return np.array(rows).reshape(len(rows), 3)


def _from_invalid(e: InvalidInput, source: str, key: str) -> ProblemFileError:
    """Name a library validation error by its key path (``Vehicle.f_min`` -> ``vehicle.f_min``)."""
    field = e.field.split(".", 1)[1] if "." in e.field else ""
    path = f"{key}.{field}" if field and key else (key or field)
    shown = " ".join(repr(e.value).split())  # one line: an array's repr spans several
    shown = shown if len(shown) <= 80 else shown[:77] + "..."
    return ProblemFileError(source, path, f"{shown}: expected {e.expected}")
