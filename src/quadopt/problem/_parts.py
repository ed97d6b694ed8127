"""The pieces of a problem file: vehicle, primitive, yaw and sweep grids, each with its key path."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import numpy as np

from quadopt.errors import InvalidInput, ProblemFileError
from quadopt.physics.vehicle import PRESETS, YAW_CONVENTIONS, Vehicle
from quadopt.problem._reader import _from_invalid, _matrix, _number, _Table, _vector
from quadopt.trajectories.builders import BUILDERS, UNITS, Builder
from quadopt.trajectories.fourier import FourierPrimitive, FourierYaw

__all__ = ["BUILDERS", "MAX_GRID", "REPAIR_FIXABLE", "REPAIR_WEIGHTS", "parse_grid", "parse_primitive",
           "parse_vehicle", "parse_yaw"]

_VEHICLE_FIELDS = ("mass", "arm_length", "inertia", "k", "f_min", "f_max", "configuration", "name",
                   "tau", "yaw_convention", "k_eta", "k_d", "k_z", "rotor_drag")
#: Largest grid a problem file may ask for (cells); larger sweeps are almost surely a typo.
MAX_GRID = 100_000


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
        # every field of the preset
        fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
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
    if t.has("tau"):
        fields["tau"] = t.number("tau", nonnegative=True, unit="s")
    if t.has("yaw_convention"):
        fields["yaw_convention"] = t.string("yaw_convention", choices=YAW_CONVENTIONS)
    if t.has("k_eta"):
        fields["k_eta"] = t.number("k_eta", positive=True, unit="N s^2/rad^2")
    for f in ("k_d", "k_z"):
        if t.has(f):
            fields[f] = t.number(f, nonnegative=True, unit="kg/rad")
    if t.has("rotor_drag"):
        value = t.raw("rotor_drag")
        if not isinstance(value, bool):
            raise t.error("rotor_drag", f"expected true or false, got {value!r}")
        fields["rotor_drag"] = value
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
        ``{builder = "side_to_side", amplitude = 0.5, omega = 4.0}`` (any name of the one registry,
        :data:`quadopt.trajectories.builders.BUILDERS`, with its named parameters; ``library =``
        is the same key); or ``{omega | period, a0 = [x, y, z], a = [[...], ...], b = [...]}``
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
        if t.has("builder") or t.has("library"):
            prim, allowed = _named_primitive(t, shape)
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


def _named_primitive(t: _Table, shape: bool) -> tuple[FourierPrimitive, tuple[str, ...]]:
    """``builder = NAME`` (or ``library = NAME``, the same registry) with its named parameters.

    Returns the primitive and the keys this table may hold. Numbers and lists of numbers are
    checked here (key paths); the builder checks the geometry.
    """
    if t.has("builder") and t.has("library"):
        raise t.error("library", "give builder or library (the same registry), not both")
    key = "builder" if t.has("builder") else "library"
    entry: Builder = BUILDERS[t.string(key, choices=tuple(BUILDERS))]
    sweep_set = (entry.size, "omega", "period")
    if shape:
        # the sweep sets the size and the tempo: a value here would silently become a scale
        # factor on the printed amplitudes (a unit trap), or be ignored
        for k in sweep_set:
            if k is not None and t.has(k):
                raise t.error(k, "leave it out: a boundary or map sweeps the amplitude (of the 1 m "
                                 "shape) and omega itself")
    params: dict[str, Any] = {}
    for k in entry.parameters:
        if k == "omega":
            omega = _omega(t, required=not shape and "omega" not in entry.defaults)
            if omega is None and shape and "omega" not in entry.defaults:
                omega = 1.0
            if omega is not None:
                params["omega"] = omega
        elif k == entry.size and shape:
            params[k] = 1.0
        elif k in entry.defaults and not t.has(k):
            continue
        else:
            value = t.raw(k)
            params[k] = (_vector(value, t.source, t.path(k), None) if isinstance(value, list)
                         else _number(value, t.source, t.path(k), unit=UNITS.get(k, "")))
    allowed = (key,) + entry.parameters + (("period",) if "omega" in entry.parameters else ())
    allowed = tuple(dict.fromkeys(allowed + ("t0", "duration")))
    return entry.build(**params), allowed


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
