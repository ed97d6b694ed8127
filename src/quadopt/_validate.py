"""Input validation shared by the public types: every failure raises :class:`InvalidInput`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.errors import InvalidInput


def finite_float(field: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
                 allow_inf: bool = False) -> float:
    """Return ``value`` as a float, or raise naming ``field`` and what was expected."""
    what = "a finite number"
    if allow_inf:
        what = "a number (inf allowed)"
    if positive:
        what += " > 0"
    elif nonnegative:
        what += " >= 0"
    if isinstance(value, bool):
        raise InvalidInput(field, value, what)
    try:
        x = float(value)
    except (TypeError, ValueError) as e:
        raise InvalidInput(field, value, what) from e
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise InvalidInput(field, value, what)
    if positive and not x > 0:
        raise InvalidInput(field, value, what)
    if nonnegative and not x >= 0:
        raise InvalidInput(field, value, what)
    return x


def finite_array(field: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return ``value`` as a read-only float array of ``shape`` (None: any length)."""
    expected = "an array of shape (" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    if len(shape) == 2 and shape[0] is None:
        # (N, 3) coefficient arrays: an empty list means N = 0.
        if isinstance(value, (list, tuple)) and len(value) == 0:
            value = np.zeros((0, shape[1]))
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidInput(field, value, expected + " of finite numbers") from e
    if arr.ndim != len(shape) or any(s is not None and n != s for n, s in zip(arr.shape, shape)):
        raise InvalidInput(field, value, expected + f", got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(field, value, expected + " of finite numbers (no NaN or inf)")
    arr.setflags(write=False)
    return arr
