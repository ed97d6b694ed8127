"""Input validation shared by the public types: every failure raises :class:`InvalidInput`.

Numbers must be numbers: a numeric string (``"2.0"``), a boolean or bytes is refused even where
Python's ``float()`` would take it, so that a typo in a script or a quoted value in a file is an
error naming the field rather than a silent conversion.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from quadopt.errors import InvalidInput

#: Scalars that ``float()`` converts but that are not numbers to quadopt.
_NOT_NUMBERS = (str, bytes, bytearray, bool, np.bool_)
#: numpy dtype kinds accepted as numbers: signed and unsigned integers, floats.
_NUMERIC_KINDS = "iuf"


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, _NOT_NUMBERS)


def finite_float(field: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
                 allow_inf: bool = False) -> float:
    """Return ``value`` as a float, or raise naming ``field`` and what was expected.

    Python and numpy real numbers (and 0-d numeric arrays) are accepted; strings, bytes and
    booleans are not, even when ``float()`` would convert them.
    """
    what = "a finite number"
    if allow_inf:
        what = "a number (inf allowed)"
    if positive:
        what += " > 0"
    elif nonnegative:
        what += " >= 0"
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in _NUMERIC_KINDS:
        value = value[()]
    if not _is_number(value):
        raise InvalidInput(field, value, what + f" (got {type(value).__name__})")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError) as e:
        raise InvalidInput(field, value, what) from e
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise InvalidInput(field, value, what)
    if positive and not x > 0:
        raise InvalidInput(field, value, what)
    if nonnegative and not x >= 0:
        raise InvalidInput(field, value, what)
    return x


def finite_range(field: str, value: Any, lo: float, hi: float, unit: str) -> float:
    """A finite number in ``[lo, hi]``; the message states the range and the unit."""
    x = finite_float(field, value)
    if not lo <= x <= hi:
        raise InvalidInput(field, value, f"a number in [{lo:g}, {hi:g}] {unit}")
    return x


def _first_non_number(value: Any, depth: int = 0) -> Any:
    """The first scalar of a nested list/tuple that is not a number (or ``...`` if none)."""
    if isinstance(value, (list, tuple)):
        if depth > 32:  # no array quadopt takes is this deep: refuse before recursing further
            return value
        for v in value:
            bad = _first_non_number(v, depth + 1)
            if bad is not ...:
                return bad
        return ...
    if isinstance(value, np.ndarray):
        return ... if value.dtype.kind in _NUMERIC_KINDS else value
    return ... if _is_number(value) else value


def finite_array(field: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return ``value`` as a read-only float array of ``shape`` (None: any length).

    Every entry must be a real number: strings, bytes and booleans are refused (numpy would
    convert ``"1"`` and ``True`` silently).
    """
    expected = "an array of shape (" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    if len(shape) == 2 and shape[0] is None:
        # (N, 3) coefficient arrays: an empty list means N = 0.
        if isinstance(value, (list, tuple)) and len(value) == 0:
            value = np.zeros((0, shape[1]))
    bad = _first_non_number(value)
    if bad is not ...:
        what = f"{type(bad).__name__} {bad!r}" if not isinstance(bad, (list, tuple, np.ndarray)) \
            else (f"dtype {bad.dtype}" if isinstance(bad, np.ndarray) else "nesting too deep")
        raise InvalidInput(field, value, expected + f" of finite numbers (got {what[:60]})")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        raise InvalidInput(field, value, expected + " of finite numbers") from e
    if arr.ndim != len(shape) or any(s is not None and n != s for n, s in zip(arr.shape, shape)):
        raise InvalidInput(field, value, expected + f", got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(field, value, expected + " of finite numbers (no NaN or inf)")
    arr.setflags(write=False)
    return arr
