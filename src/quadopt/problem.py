"""Problem files: a vehicle, a primitive, a yaw and a task, in TOML (the schema: docs/problem-files.md).

A problem file is read with the standard library's :mod:`tomllib` and validated strictly: an unknown
key, a wrong type or a missing field raises :class:`~quadopt.errors.ProblemFileError` naming the
file, the key path (``primitive.a[2]``) and what was expected. :func:`problem_to_toml` writes a file
that :func:`load_problem` reads back (``quadopt repair -o`` uses it).

The parsers of the pieces (:func:`parse_vehicle`, :func:`parse_primitive`, :func:`parse_yaw`,
:func:`parse_grid`) are public so that other readers (the choreography's ``[show]`` table) report
errors the same way.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import stat
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from quadopt.checking._feasibility import BASE_SAMPLES_PER_FEATURE
from quadopt.errors import InvalidInput, ProblemFileError
from quadopt.physics.vehicle import PRESETS, G, Vehicle
from quadopt.trajectories.fourier import (
    COEFFICIENT_MAX,
    OMEGA_RANGE,
    ConstantYaw,
    FourierPrimitive,
    FourierYaw,
    circle,
    figure1,
    hover,
    side_to_side,
)

__all__ = [
    "BoundaryOptions", "CheckOptions", "MapOptions", "Problem", "RepairOptions", "TASKS",
    "dump_toml", "load_problem", "parse_grid", "parse_primitive", "parse_problem", "parse_vehicle",
    "parse_yaw", "problem_to_toml", "primitive_to_table", "vehicle_to_table", "yaw_to_table",
]

#: The tasks a problem file can ask for.
TASKS = ("check", "boundary", "map", "repair", "show")
#: Builders of the paper's primitives and the parameters each takes (required, optional).
BUILDERS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "side_to_side": (("amplitude", "omega|period"), ("t0", "duration")),
    "circle": (("radius", "omega|period"), ("t0", "duration")),
    "figure1": ((), ("omega|period", "t0", "duration")),
    "hover": (("duration",), ("position", "t0")),
}
_VEHICLE_FIELDS = ("mass", "arm_length", "inertia", "k", "f_min", "f_max", "configuration", "name")
#: Largest grid a problem file may ask for (cells); larger sweeps are almost surely a typo.
MAX_GRID = 100_000


# -- the reader: typed access with key paths, and no silently ignored keys -------------------------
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
    return ProblemFileError(source, path, f"{e.value!r}: expected {e.expected}")


# -- the pieces ------------------------------------------------------------------------------------
def parse_vehicle(value: Any, source: str, key: str = "vehicle") -> Vehicle:
    """A vehicle: a preset name (``"fma2011"``), or a table with ``preset`` and overrides, or every field.

    Parameters
    ----------
    value : str or dict
        ``"fma2011"``; ``{preset = "fma2011", f_max = 5.5}``; or ``{mass, arm_length, inertia, k,
        f_min, f_max[, configuration, name]}`` (kg, m, kg m^2, m, m/s^2, m/s^2; ``k = inf`` is the
        paper's Fig. 6).
    source : str
        The file being read, for error messages.
    key : str
        Key path of ``value`` in the file.
    """
    if isinstance(value, str):
        value = {"preset": value}
    t = _Table(value, source, key, "a preset name or a table")
    fields: dict[str, Any] = {}
    if t.has("preset"):
        name = t.string("preset", choices=tuple(PRESETS))
        base = Vehicle.preset(name)
        fields = {f: getattr(base, f) for f in _VEHICLE_FIELDS}
    required = not t.has("preset")
    for f in ("mass", "arm_length", "f_max"):
        if required or t.has(f):
            fields[f] = t.number(f, positive=True, unit={"mass": "kg"}.get(f, "m" if f == "arm_length"
                                                                         else "m/s^2"))
    if required or t.has("f_min"):
        fields["f_min"] = t.number("f_min", nonnegative=True, unit="m/s^2")
    if required or t.has("k"):
        fields["k"] = t.number("k", positive=True, allow_inf=True, unit="m")
    if required or t.has("inertia"):
        fields["inertia"] = t.vector("inertia", 3, unit="kg m^2")
    if t.has("configuration"):
        fields["configuration"] = t.string("configuration", choices=("plus", "x"))
    if t.has("name"):
        fields["name"] = t.string("name")
    elif t.has("preset") and any(t.has(f) for f in _VEHICLE_FIELDS if f != "name"):
        fields["name"] = f"{fields['name']} (modified)"  # reports must not claim the preset's values
    t.done(("preset",) + _VEHICLE_FIELDS)
    try:
        return Vehicle(**fields)
    except InvalidInput as e:
        raise _from_invalid(e, source, key) from e


def _omega(t: _Table, required: bool = True) -> float | None:
    """``omega`` (rad/s) or ``period`` (s): exactly one of them."""
    if t.has("omega") and t.has("period"):
        raise t.error("period", "give either omega (rad/s) or period (s), not both")
    if t.has("period"):
        return 2.0 * math.pi / t.number("period", positive=True, unit="s")
    if t.has("omega") or required:
        if not t.has("omega"):
            raise t.error("omega", "missing (required): give omega (rad/s) or period (s)")
        return t.number("omega", positive=True, unit="rad/s")
    return None


#: What a repair may keep fixed, and the weights it takes (quadopt.repair's own names).
REPAIR_FIXABLE = ("omega", "a0", "shape")
REPAIR_WEIGHTS = ("a", "b", "a0", "x", "y", "z")


def parse_primitive(table: Any, source: str, key: str = "primitive", *,
                    shape: bool = False) -> FourierPrimitive:
    """A Fourier primitive, eq. (2): a builder with its parameters, or omega and the coefficients.

    Parameters
    ----------
    table : dict
        ``{builder = "side_to_side", amplitude = 0.5, omega = 4.0}`` (builders: side_to_side,
        circle, figure1, hover); or ``{omega | period, a0 = [x, y, z], a = [[...], ...], b = [...]}``
        with row k-1 of ``a``/``b`` the harmonic k (m). Optional ``t0`` and ``duration`` (s) set
        the interval (one period by default).
    source, key : str
        File and key path, for error messages.
    shape : bool
        Read a *shape* for the boundary and map tasks: the amplitude (radius) defaults to 1 m and
        omega to 1 rad/s, since the sweep sets both.
    """
    t = _Table(table, source, key)
    try:
        if t.has("builder"):
            name = t.string("builder", choices=tuple(BUILDERS))
            if shape:
                # the sweep sets the size and the tempo: a value here would silently become a
                # scale factor on the printed amplitudes (a unit trap), or be ignored
                for size in ("amplitude", "radius", "omega", "period"):
                    if t.has(size):
                        raise t.error(size, "leave it out: a boundary or map sweeps the amplitude "
                                            "(of the 1 m shape) and omega itself")
            if name == "side_to_side":
                amp = t.number("amplitude", 1.0 if shape else ..., nonnegative=True, unit="m")
                omega = _omega(t, required=not shape) or 1.0
                prim = side_to_side(amp, omega)
            elif name == "circle":
                radius = t.number("radius", 1.0 if shape else ..., nonnegative=True, unit="m")
                omega = _omega(t, required=not shape) or 1.0
                prim = circle(radius, omega)
            elif name == "figure1":
                prim = figure1()
                omega = _omega(t, required=False)
                if omega is not None:
                    prim = prim.with_omega(omega)
            else:
                position = t.vector("position", 3, default=np.zeros(3), unit="m")
                prim = hover(position, t.number("duration", positive=True, unit="s"))
            allowed = ("builder",) + tuple(p for group in BUILDERS[name] for p in group)
            allowed = tuple(q for p in allowed for q in p.split("|"))
        else:
            omega = _omega(t)
            a0 = t.vector("a0", 3, default=np.zeros(3), unit="m")
            a = _matrix(t.raw("a"), source, t.path("a"))
            b = _matrix(t.raw("b", []), source, t.path("b")) if t.has("b") else np.zeros_like(a)
            if b.shape != a.shape:
                raise t.error("b", f"expected as many rows as a ({a.shape[0]} harmonics), "
                                   f"got {b.shape[0]}")
            prim = FourierPrimitive(omega, a0, a, b)
            allowed = ("builder", "omega", "period", "a0", "a", "b", "t0", "duration")
        t0 = t.number("t0", 0.0, unit="s")
        duration = prim.duration
        if t.has("duration") and "duration" not in t.used:  # hover has taken its own already
            duration = t.number("duration", positive=True, unit="s")
        if t0 != 0.0 or duration != prim.duration:
            prim = prim.with_interval(t0, duration)
    except InvalidInput as e:
        raise _from_invalid(e, source, key) from e
    t.done(allowed)
    return prim


def parse_yaw(value: Any, source: str, key: str = "yaw") -> float | FourierYaw:
    """The Euler yaw alpha: a number (rad, constant) or ``{omega | period, a0, a = [...], b = [...]}``."""
    if isinstance(value, Mapping):
        t = _Table(value, source, key)
        omega = _omega(t)
        a0 = t.number("a0", 0.0, unit="rad")
        a = t.vector("a", None, default=np.zeros(0), unit="rad")
        b = t.vector("b", None, default=np.zeros(a.size), unit="rad")
        if a.size != b.size:
            raise t.error("b", f"expected {a.size} numbers (as many as a), got {b.size}")
        t.done(("omega", "period", "a0", "a", "b"))
        return FourierYaw(omega, a0, a, b)
    return _number(value, source, key, unit="rad")


def parse_grid(value: Any, source: str, key: str, *, positive: bool = False,
               within: tuple[float, float] | None = None, unit: str = "") -> np.ndarray:
    """A sweep: ``{start, stop, num}`` (evenly spaced, both ends included) or a list of numbers.

    Values must be increasing and >= 0 (> 0 with ``positive``), and in ``within`` when given.
    """
    if isinstance(value, list):
        grid = _vector(value, source, key, None)
        if grid.size == 0:
            raise ProblemFileError(source, key, "expected at least one value")
    else:
        t = _Table(value, source, key, "a table {start, stop, num} or a list of numbers")
        start = t.number("start", positive=positive, nonnegative=not positive)
        stop = t.number("stop", positive=positive, nonnegative=not positive)
        num = t.integer("num", minimum=2)
        t.done(("start", "stop", "num"))
        if not stop > start:
            raise t.error("stop", f"expected stop > start = {start:g}, got {stop:g}")
        if num > MAX_GRID:
            raise t.error("num", f"expected at most {MAX_GRID} points, got {num}")
        grid = np.linspace(start, stop, num)
    lo_ok = grid > 0 if positive else grid >= 0
    if not np.all(lo_ok):
        raise ProblemFileError(source, key, f"expected values {'> 0' if positive else '>= 0'}, "
                               f"got {grid.min():g}")
    if within is not None and not (within[0] <= grid.min() and grid.max() <= within[1]):
        bad = grid.max() if grid.max() > within[1] else grid.min()
        raise ProblemFileError(source, key, f"expected values in [{within[0]:g}, {within[1]:g}] {unit}, "
                               f"got {bad:g}")
    if np.any(np.diff(grid) <= 0):
        raise ProblemFileError(source, key, "expected strictly increasing values")
    return grid


# -- the task options ------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class CheckOptions:
    """``[check]``: options of the feasibility check.

    Attributes
    ----------
    samples_per_feature : int
        Base grid samples per shortest time scale of the path (default: the checker's own,
        :data:`quadopt.feasibility.BASE_SAMPLES_PER_FEATURE`).
    """

    samples_per_feature: int = BASE_SAMPLES_PER_FEATURE


@dataclasses.dataclass(frozen=True, eq=False)
class BoundaryOptions:
    """``[boundary]``: the largest feasible amplitude of the shape at each frequency.

    Attributes
    ----------
    omegas : (W,) array, rad/s
        Frequencies of the sweep.
    """

    omegas: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class MapOptions:
    """``[map]``: feasibility over a grid of amplitudes and frequencies (the paper's Figs. 4-6).

    Attributes
    ----------
    amplitudes : (A,) array, m
    omegas : (W,) array, rad/s
    boundary : bool
        Also trace the thrust and rotor boundaries over the ``omegas`` (drawn over the map).
    """

    amplitudes: np.ndarray
    omegas: np.ndarray
    boundary: bool = True


@dataclasses.dataclass(frozen=True)
class RepairOptions:
    """``[repair]``: find the nearest feasible primitive to the intent.

    Attributes
    ----------
    fixed : tuple of str
        Parameters the repair must not change (default ``("omega",)``: keep the tempo).
    margin : float, m/s^2
        Slack kept from every rotor limit.
    weights : dict or None
        Passed to :func:`quadopt.repairing.repair` unchanged.
    """

    fixed: tuple[str, ...] = ("omega",)
    margin: float = 0.0
    weights: dict[str, float] | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class Problem:
    """A problem file, read and validated.

    Attributes
    ----------
    path : str
        The file it came from (``"<string>"`` for text).
    task : str
        One of :data:`TASKS`.
    title, description : str
        Free text for reports and figure titles.
    vehicle : Vehicle
    primitive : FourierPrimitive or None
        The motion (check, repair), or the unit-amplitude shape (boundary, map); None for a show.
    yaw : float or FourierYaw
        Euler yaw alpha, rad.
    options : CheckOptions, BoundaryOptions, MapOptions, RepairOptions or None
        The task's table.
    show : object or None
        The choreography of a ``task = "show"`` file (:func:`quadopt.choreography.load_show`).
    fleet : Fleet or None
        Several drones (``[[drones]]``, ``[fleet]``; :mod:`quadopt._problem_fleet`), else None.
    vehicle_table : dict
        The vehicle as it was written (a preset stays a preset when the file is rewritten).
    """

    path: str
    task: str
    title: str
    description: str
    vehicle: Vehicle
    primitive: FourierPrimitive | None
    yaw: float | FourierYaw
    options: Any
    show: Any = None
    vehicle_table: Any = None
    fleet: Any = None

    @property
    def name(self) -> str:
        return self.title or Path(self.path).stem


_TOP_KEYS = ("task", "title", "description", "vehicle", "primitive", "yaw") + TASKS + ("drones", "fleet")


def parse_problem(data: Mapping[str, Any], source: str = "<string>") -> Problem:
    """Validate a parsed TOML document (a dict) as a problem; see :func:`load_problem`."""
    top = _Table(data, source, "")
    task = top.string("task", choices=TASKS)
    title = top.string("title", "")
    description = top.string("description", "")
    for other in TASKS:
        if other != task and top.has(other):
            raise top.error(other, f"table [{other}] given but task = {task!r} "
                                   f"(expected [{task}] or no options table)")
    vehicle_table = top.raw("vehicle")
    vehicle = parse_vehicle(vehicle_table, source, "vehicle")
    yaw = parse_yaw(top.raw("yaw"), source, "yaw") if top.has("yaw") else 0.0
    top.used.add("yaw")
    primitive = None
    show = fleet = None
    if task == "show":
        if top.has("primitive"):
            raise top.error("primitive", "a show takes its primitives from [show] segments, "
                                         "not from [primitive]")
        several = top.has("drones") or top.has("fleet")
        show_table = top.raw("show", None if several else ...)
        try:
            from quadopt.shows._choreography import load_show
        except ImportError as e:
            raise ProblemFileError(source, "task", "task 'show' needs quadopt.choreography, "
                                                   "which is not available in this install") from e
        show = None if show_table is None else load_show(show_table, source, "show")
        if several:
            from quadopt._problem_fleet import parse_fleet

            fleet = parse_fleet(top.raw("fleet", None), top.raw("drones", None), show, source, yaw)
    else:
        primitive = parse_primitive(top.raw("primitive"), source, "primitive",
                                    shape=task in ("boundary", "map"))
    options: Any = None
    opt = _Table(top.raw(task, {}), source, task) if task != "show" else None
    if task == "check" and opt is not None:
        options = CheckOptions(opt.integer("samples_per_feature", BASE_SAMPLES_PER_FEATURE, minimum=4))
    elif task == "boundary" and opt is not None:
        options = BoundaryOptions(parse_grid(opt.raw("omegas"), source, "boundary.omegas", positive=True,
                                             within=OMEGA_RANGE, unit="rad/s"))
    elif task == "map" and opt is not None:
        amplitudes = parse_grid(opt.raw("amplitudes"), source, "map.amplitudes",
                                within=(0.0, COEFFICIENT_MAX), unit="m")
        omegas = parse_grid(opt.raw("omegas"), source, "map.omegas", positive=True, within=OMEGA_RANGE,
                            unit="rad/s")
        boundary = opt.raw("boundary", True)
        if not isinstance(boundary, bool):
            raise opt.error("boundary", f"expected true or false, got {_describe(boundary)}")
        if amplitudes.size * omegas.size > MAX_GRID:
            raise opt.error("amplitudes", f"expected at most {MAX_GRID} grid cells, got "
                                          f"{amplitudes.size} x {omegas.size}")
        options = MapOptions(amplitudes, omegas, boundary)
    elif task == "repair" and opt is not None:
        fixed_raw = opt.raw("fixed", ["omega"])
        if not isinstance(fixed_raw, list) or not all(isinstance(f, str) for f in fixed_raw):
            raise opt.error("fixed", f"expected a list of parameter names such as [\"omega\"], "
                                     f"got {_describe(fixed_raw)}")
        for i, f in enumerate(fixed_raw):
            if f not in REPAIR_FIXABLE:
                raise opt.error(f"fixed[{i}]", f"{f!r}: expected one of "
                                               + ", ".join(repr(x) for x in REPAIR_FIXABLE))
        margin = opt.number("margin", 0.0, nonnegative=True, unit="m/s^2")
        try:  # the shrunk vehicle must still hover (Vehicle checks 4 f_min < g < 4 f_max)
            vehicle.shrunk(margin)
        except InvalidInput as e:
            hi = min(G / 4 - vehicle.f_min, vehicle.f_max - G / 4)
            raise opt.error("margin", f"expected a margin < {hi:.4g} m/s^2 so that {vehicle.name} can "
                                      f"still hover within the shrunk rotor limits, got {margin:g}") from e
        weights = None
        if opt.has("weights"):
            w = opt.sub("weights")
            weights = {}
            for name in list(w.table):
                if name not in REPAIR_WEIGHTS:
                    raise w.error(name, "unknown weight; expected one of "
                                        + ", ".join(REPAIR_WEIGHTS))
                weights[name] = w.number(name, positive=True)
        options = RepairOptions(tuple(fixed_raw), margin, weights)
    if opt is not None:
        opt.done()
    for other in ("drones", "fleet"):
        if task != "show" and top.has(other):
            raise top.error(other, f"[{other}] belongs to a show (task = \"show\"), not {task!r}")
    top.done(_TOP_KEYS)
    return Problem(source, task, title, description, vehicle, primitive, yaw, options, show,
                   vehicle_table, fleet)


#: Largest problem file read, bytes: a problem is a few kB; more is almost surely the wrong file.
MAX_FILE_BYTES = 16 * 2**20


def _decode(raw: bytes, source: str) -> str:
    """The text of a problem file: UTF-8, with or without a byte-order mark (editors on Windows
    write one); UTF-16 and undecodable bytes are errors that say so."""
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ProblemFileError(source, "", "the file is UTF-16 text; save it as UTF-8")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise ProblemFileError(source, "", f"not UTF-8 text (byte 0x{raw[e.start]:02x} on line {line} "
                                           f"cannot be decoded); save it as UTF-8") from e


def _parse_text(text: str, source: str) -> Problem:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ProblemFileError(source, "", f"not valid TOML: {e}") from e
    except RecursionError as e:  # tomllib recurses once per level of nesting
        raise ProblemFileError(source, "", "not valid TOML here: arrays or tables nested too deeply "
                                           "(a problem file needs at most three levels)") from e
    try:
        return parse_problem(data, source)
    except RecursionError as e:
        raise ProblemFileError(source, "", "arrays or tables nested too deeply (a problem file "
                                           "needs at most three levels)") from e


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file (UTF-8 TOML, at most :data:`MAX_FILE_BYTES`).

    Raises
    ------
    ProblemFileError
        The file is missing, is not a regular file (a FIFO or a device is refused rather than
        read forever), is not UTF-8 TOML, or breaks the schema; the message names the file,
        the key path and what was expected.
    InvalidInput
        ``path`` is not a path.
    """
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise InvalidInput("load_problem.path", path, "a file path (str or pathlib.Path)")
    path = Path(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            kind = ("a directory" if stat.S_ISDIR(info.st_mode) else "a FIFO" if stat.S_ISFIFO(info.st_mode)
                    else "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode)
                    else "not a regular file")
            raise ProblemFileError(path, "", f"cannot read the file: it is {kind}, not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise ProblemFileError(path, "", f"cannot read the file: {info.st_size} bytes, more than "
                                             f"the {MAX_FILE_BYTES} a problem file may have")
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise ProblemFileError(path, "", f"cannot read the file ({e.strerror or e})") from e
    return _parse_text(_decode(raw, str(path)), str(path))


def loads_problem(text: str, source: str = "<string>") -> Problem:
    """Read a problem from TOML text (tests, notebooks)."""
    if not isinstance(text, str):
        raise InvalidInput("loads_problem.text", text, "TOML text (a str; decode bytes first, or use "
                                                      "load_problem for a file)")
    return _parse_text(text, str(source))


# -- writing ---------------------------------------------------------------------------------------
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
    return {"mass": vehicle.mass, "arm_length": vehicle.arm_length,
            "inertia": [float(x) for x in vehicle.inertia], "k": vehicle.k, "f_min": vehicle.f_min,
            "f_max": vehicle.f_max, "configuration": vehicle.configuration, "name": vehicle.name}


def yaw_to_table(yaw: Any) -> Any:
    if isinstance(yaw, FourierYaw):
        return {"omega": yaw.omega, "a0": yaw.a0, "a": [float(x) for x in yaw.a],
                "b": [float(x) for x in yaw.b]}
    if isinstance(yaw, ConstantYaw):
        return float(yaw.value)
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
