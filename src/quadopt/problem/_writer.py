"""Writing problem files: a primitive, its vehicle and yaw as TOML that :func:`load_problem` reads back."""

from __future__ import annotations

import math
import re
from typing import Any, Mapping

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import PRESETS, Vehicle
from quadopt.problem._parts import _VEHICLE_FIELDS
from quadopt.problem._problem import TASKS
from quadopt.trajectories.fourier import FourierPrimitive, FourierYaw
from quadopt.trajectories.protocols import Yaw

__all__ = ["dump_toml", "primitive_to_table", "problem_to_toml", "vehicle_to_table", "yaw_to_table"]


def primitive_to_table(primitive: FourierPrimitive) -> dict[str, Any]:
    """The explicit form of a primitive (omega and every coefficient), exact to the last bit."""
    table: dict[str, Any] = {
        "omega": float(primitive.omega),
        "a0": [float(x) for x in primitive.a0],
        "a": [[float(x) for x in row] for row in primitive.a],
        "b": [[float(x) for x in row] for row in primitive.b],
    }
    if primitive.t0 != 0.0:
        table["t0"] = float(primitive.t0)
    if not math.isclose(primitive.duration, primitive.period, rel_tol=1e-15, abs_tol=0.0):
        table["duration"] = float(primitive.duration)
    return table


def vehicle_to_table(vehicle: Vehicle) -> dict[str, Any]:
    """Every field of a vehicle (a preset is written by name when it is unchanged)."""
    if vehicle.name in PRESETS:
        base = Vehicle.preset(vehicle.name)
        if all(np.array_equal(np.asarray(getattr(base, f)), np.asarray(getattr(vehicle, f)))
               for f in _VEHICLE_FIELDS):
            return {"preset": vehicle.name}
    table = {"mass": vehicle.mass, "arm_length": vehicle.arm_length,
             "inertia": [float(x) for x in vehicle.inertia], "k": vehicle.k, "f_min": vehicle.f_min,
             "f_max": vehicle.f_max, "configuration": vehicle.configuration, "name": vehicle.name}
    if vehicle.tau:
        table["tau"] = vehicle.tau
    if vehicle.yaw_convention != "euler_zyx":
        table["yaw_convention"] = vehicle.yaw_convention
    if vehicle.k_eta is not None:
        table["k_eta"] = vehicle.k_eta
    for f in ("k_d", "k_z"):
        if getattr(vehicle, f) is not None:
            table[f] = getattr(vehicle, f)
    if vehicle.rotor_drag:
        table["rotor_drag"] = True
    return table


def yaw_to_table(yaw: Any) -> Any:
    if isinstance(yaw, FourierYaw):
        return {"omega": yaw.omega, "a0": yaw.a0, "a": [float(x) for x in yaw.a],
                "b": [float(x) for x in yaw.b]}
    if isinstance(yaw, Yaw) and yaw.constant is not None:
        return float(yaw.constant)
    return float(yaw)


def problem_to_toml(primitive: FourierPrimitive, vehicle: Vehicle, yaw: Any = 0.0, *,
                    task: str = "check", title: str = "", description: str = "",
                    options: Mapping[str, Any] | None = None, comment: str = "") -> str:
    """A problem file (TOML text) for ``primitive`` on ``vehicle``; :func:`load_problem` reads it back.

    ``quadopt repair -o`` writes the repaired primitive this way with ``task = "check"``, so the
    output can be checked again with ``quadopt check``.
    """
    if task not in TASKS or task == "show":
        raise InvalidInput("task", task, "one of 'check', 'boundary', 'map', 'repair'")
    doc: dict[str, Any] = {"task": task}
    if title:
        doc["title"] = title
    if description:
        doc["description"] = description
    doc["yaw"] = yaw_to_table(yaw)
    doc["vehicle"] = vehicle_to_table(vehicle)
    doc["primitive"] = primitive_to_table(primitive)
    if options:
        doc[task] = dict(options)
    header = _comment(comment) if comment else ""
    return header + dump_toml(doc)


def dump_toml(doc: Mapping[str, Any]) -> str:
    """A small TOML writer for problem files: scalars, lists, nested tables (no dates)."""
    lines: list[str] = []
    scalars = {k: v for k, v in doc.items() if not isinstance(v, Mapping)}
    tables = {k: v for k, v in doc.items() if isinstance(v, Mapping)}
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in tables.items():
        _dump_table(lines, k, v)
    return "\n".join(lines) + "\n"


def _dump_table(lines: list[str], name: str, table: Mapping[str, Any]) -> None:
    lines.append("")
    lines.append(f"[{name}]")
    subs = {}
    for k, v in table.items():
        if isinstance(v, Mapping):
            subs[k] = v
        else:
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in subs.items():
        _dump_table(lines, f"{name}.{_key(k)}", v)


#: TOML bare keys: ASCII letters, digits, "_" and "-" only (str.isalnum would also pass "é").
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
#: Characters a TOML basic string must escape: the quote, the backslash and every control
#: character (U+0000-U+001F, U+007F); a title with a carriage return made unreadable files.
_MUST_ESCAPE = re.compile(r'["\\\x00-\x1f\x7f]')
_SHORT_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
                  "\r": "\\r"}


def _key(k: str) -> str:
    return k if _BARE_KEY.fullmatch(k) else '"' + _escape(k) + '"'


def _escape(s: str) -> str:
    return _MUST_ESCAPE.sub(lambda m: _SHORT_ESCAPES.get(m.group(), f"\\u{ord(m.group()):04x}"), s)


def _comment(text: str) -> str:
    """``text`` as TOML comment lines: a comment may hold no control character but the tab."""
    return "".join("# " + re.sub(r"[\x00-\x08\x0a-\x1f\x7f]", lambda m: f"\\x{ord(m.group()):02x}", line)
                   + "\n" for line in text.splitlines())


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        if math.isnan(x):
            raise InvalidInput("value", v, "a number that is not NaN")
        return repr(x)  # repr round-trips a float exactly
    if isinstance(v, str):
        return '"' + _escape(v) + '"'
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise InvalidInput("value", v, "a number, string, boolean, list or table")
