"""The ``[envelope]`` table of a problem file: the safety envelope (:class:`quadopt.Envelope`).

Kept beside :mod:`quadopt.problem` (which calls :func:`parse_envelope`). The schema is in
``docs/problem-files.md`` ("The safety envelope"), the one copy; every task takes the table.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from quadopt.checking._envelope import Envelope
from quadopt.errors import InvalidInput, ProblemFileError

_KEYS = ("defaults", "horizontal_speed", "climb_speed", "descent_speed", "acceleration", "tilt",
         "body_rate", "yaw_rate", "floor", "ceiling", "arena")
_DEFAULTS = ("vehicle", "show")


def parse_envelope(table: Any, source: str, vehicle_name: str, key: str = "envelope") -> Envelope:
    """An :class:`~quadopt.Envelope` from an ``[envelope]`` table; errors name file and key path."""
    if not isinstance(table, dict):
        raise ProblemFileError(source, key, f"expected a table, got {type(table).__name__}")
    bad = [k for k in table if k not in _KEYS]
    if bad:
        raise ProblemFileError(source, f"{key}.{bad[0]}", f"unknown key; expected one of {', '.join(_KEYS)}")
    base = Envelope()
    defaults = table.get("defaults", [])
    if not isinstance(defaults, list) or any(d not in _DEFAULTS for d in defaults):
        names = ", ".join(repr(d) for d in _DEFAULTS)
        raise ProblemFileError(source, f"{key}.defaults", f"expected a list of {names}, got {defaults!r}")
    if "vehicle" in defaults:
        base = base.merged(Envelope.preset(vehicle_name))
    if "show" in defaults:
        base = base.merged(Envelope.show_defaults())
    given = {}
    for k in _KEYS[1:]:
        if k not in table:
            continue
        v = table[k]
        if k == "arena":
            numbers = isinstance(v, list) and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
            if not numbers or len(v) != 4:
                raise ProblemFileError(source, f"{key}.arena",
                                       f"expected [x_min, x_max, y_min, y_max] in m, got {v!r}")
            v = tuple(float(x) for x in v)
        elif isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ProblemFileError(source, f"{key}.{k}", f"expected a number, got {v!r}")
        given[k] = v
    try:
        return dataclasses.replace(base, **given)
    except InvalidInput as e:
        field = e.field.split(".", 1)[-1].split("[", 1)[0]
        raise ProblemFileError(source, f"{key}.{field}", str(e)) from e
