"""A problem file as a whole: the task, its options table, and reading the file."""

from __future__ import annotations

import dataclasses
import os
import stat
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from quadopt.checking._feasibility import BASE_SAMPLES_PER_FEATURE
from quadopt.errors import InvalidInput, ProblemFileError
from quadopt.physics.vehicle import PRESETS, G, Vehicle
from quadopt.problem._parts import (
    MAX_GRID,
    REPAIR_FIXABLE,
    REPAIR_WEIGHTS,
    parse_grid,
    parse_primitive,
    parse_vehicle,
    parse_yaw,
)
from quadopt.problem._reader import _describe, _Table
from quadopt.problem._show import load_show
from quadopt.shows import Choreography
from quadopt.trajectories.fourier import COEFFICIENT_MAX, OMEGA_RANGE, FourierPrimitive, FourierYaw

__all__ = ["TASKS", "BoundaryOptions", "CheckOptions", "MapOptions", "Problem", "RepairOptions",
           "load_problem", "loads_problem", "parse_problem"]

#: The tasks a problem file can ask for.
TASKS = ("check", "boundary", "map", "repair", "show")


# -- the task options ------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class CheckOptions:
    """``[check]``: options of the feasibility check.

    Attributes
    ----------
    samples_per_feature : int
        Base grid samples per shortest time scale of the path (default: the checker's own,
        :data:`quadopt.checking._feasibility.BASE_SAMPLES_PER_FEATURE`).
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
        Passed to :func:`quadopt.repair` unchanged.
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
        The choreography of a ``task = "show"`` file (:func:`quadopt.problem.load_show`).
    fleet : Fleet or None
        Several drones (``[[drones]]``, ``[fleet]``; :mod:`quadopt._problem_fleet`), else None.
    envelope : Envelope or None
        The ``[envelope]`` table (:mod:`quadopt._problem_envelope`), else None: every task takes
        it (check, boundary, map, repair, show).
    vehicle_table : dict
        The vehicle as it was written (a preset stays a preset when the file is rewritten).
    margin : float or None
        The file's top-level ``margin`` (m/s^2 per rotor): a reserve for feedback. ``vehicle`` is
        already narrowed by it (``Vehicle.with_margin``), so every task honours it.
    """

    path: str
    task: str
    title: str
    description: str
    vehicle: Vehicle
    primitive: FourierPrimitive | None
    yaw: float | FourierYaw
    options: Any
    show: Choreography | None = None
    vehicle_table: Any = None
    fleet: Any = None
    envelope: Any = None
    margin: float | None = None

    @property
    def name(self) -> str:
        return self.title or Path(self.path).stem


_TOP_KEYS = (("task", "title", "description", "vehicle", "margin", "primitive", "yaw") + TASKS
             + ("drones", "fleet", "envelope"))


def parse_problem(data: Mapping[str, Any], source: str = "<string>", vehicle: str | None = None) -> Problem:
    """Validate a parsed TOML document (a dict) as a problem; see :func:`load_problem`."""
    if vehicle is not None:
        data = _with_preset(data, vehicle, source)
    top = _Table(data, source, "")
    task = top.string("task", choices=TASKS)
    title = top.string("title", "")
    description = top.string("description", "")
    for other in TASKS:
        if other != task and top.has(other):
            raise top.error(other, f"table [{other}] given but task = {task!r} "
                                   f"(expected [{task}] or no options table)")
    vehicle_table = top.raw("vehicle")
    vehicle, reserve = _vehicle_and_reserve(top, vehicle_table, source)
    yaw = parse_yaw(top.raw("yaw"), source, "yaw") if top.has("yaw") else 0.0
    top.used.add("yaw")
    primitive, show, fleet = _motion(top, task, source, yaw)
    options: Any = None
    if task != "show":
        opt = _Table(top.raw(task, {}), source, task)
        options = _TASK_OPTIONS[task](opt, source, vehicle)
        opt.done()
    for other in ("drones", "fleet"):
        if task != "show" and top.has(other):
            raise top.error(other, f"[{other}] belongs to a show (task = \"show\"), not {task!r}")
    envelope = _envelope(top, task, source, vehicle)
    top.done(_TOP_KEYS)
    return Problem(source, task, title, description, vehicle, primitive, yaw, options, show,
                   vehicle_table, fleet, envelope, reserve)


def _vehicle_and_reserve(top: _Table, vehicle_table: Any, source: str) -> tuple[Vehicle, float | None]:
    """The vehicle narrowed by the file's top-level ``margin``, and that margin (None if not given)."""
    vehicle = parse_vehicle(vehicle_table, source, "vehicle")
    reserve = None  # the top-level margin; [repair] has a margin of its own
    if top.has("margin"):
        reserve = top.number("margin", nonnegative=True, unit="m/s^2")
        try:
            vehicle = vehicle.with_margin(reserve)
        except InvalidInput as e:
            raise top.error("margin", f"{reserve:g} m/s^2 leaves no band: {e.expected}") from e
    return vehicle, reserve


def _motion(top: _Table, task: str, source: str, yaw: Any) -> tuple[Any, Any, Any]:
    """``(primitive, show, fleet)``: ``[primitive]`` for a task on one primitive, else the show and
    its fleet (``[[drones]]``, ``[fleet]``) if any."""
    if task != "show":
        primitive = parse_primitive(top.raw("primitive"), source, "primitive",
                                    shape=task in ("boundary", "map"))
        return primitive, None, None
    if top.has("primitive"):
        raise top.error("primitive", "a show takes its primitives from [show] segments, "
                                     "not from [primitive]")
    several = top.has("drones") or top.has("fleet")
    show_table = top.raw("show", None if several else ...)
    show = None if show_table is None else load_show(show_table, source, "show")
    fleet = None
    if several:
        from quadopt._problem_fleet import parse_fleet

        fleet = parse_fleet(top.raw("fleet", None), top.raw("drones", None), show, source, yaw)
    return None, show, fleet


def _check_options(opt: _Table, source: str, vehicle: Vehicle) -> CheckOptions:
    return CheckOptions(opt.integer("samples_per_feature", BASE_SAMPLES_PER_FEATURE, minimum=4))


def _boundary_options(opt: _Table, source: str, vehicle: Vehicle) -> BoundaryOptions:
    return BoundaryOptions(parse_grid(opt.raw("omegas"), source, "boundary.omegas", positive=True,
                                      within=OMEGA_RANGE, unit="rad/s"))


def _map_options(opt: _Table, source: str, vehicle: Vehicle) -> MapOptions:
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
    return MapOptions(amplitudes, omegas, boundary)


def _repair_options(opt: _Table, source: str, vehicle: Vehicle) -> RepairOptions:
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
                raise w.error(name, "unknown weight; expected one of " + ", ".join(REPAIR_WEIGHTS))
            weights[name] = w.number(name, positive=True)
    return RepairOptions(tuple(fixed_raw), margin, weights)


#: The reader of each task's options table (``[check]``, ...), in the file's key path ``task``.
_TASK_OPTIONS = {"check": _check_options, "boundary": _boundary_options, "map": _map_options,
                 "repair": _repair_options}


def _envelope(top: _Table, task: str, source: str, vehicle: Vehicle) -> Any:
    """The ``[envelope]`` table (every task: check, boundary, map, repair, show), or None."""
    if not top.has("envelope"):
        return None
    from quadopt._problem_envelope import parse_envelope

    return parse_envelope(top.raw("envelope"), source, vehicle.name)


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


def _with_preset(data: Mapping[str, Any], vehicle: str, source: str) -> dict[str, Any]:
    """The document with its ``[vehicle]`` table replaced by ``preset = vehicle`` (the file's
    ``margin`` and everything else kept): the command line's ``--vehicle``."""
    if not isinstance(vehicle, str) or vehicle not in PRESETS:
        raise InvalidInput("--vehicle", vehicle, "a preset name, one of " + ", ".join(map(repr, PRESETS)))
    if data.get("task") == "show" or "drones" in data:
        raise ProblemFileError(source, "vehicle", "--vehicle replaces the vehicle of a check, boundary, map "
                                                  "or repair file; a show's drones keep their own")
    return {**data, "vehicle": {"preset": vehicle}}


def _parse_text(text: str, source: str, vehicle: str | None = None) -> Problem:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ProblemFileError(source, "", f"not valid TOML: {e}") from e
    except RecursionError as e:  # tomllib recurses once per level of nesting
        raise ProblemFileError(source, "", "not valid TOML here: arrays or tables nested too deeply "
                                           "(a problem file needs at most three levels)") from e
    try:
        return parse_problem(data, source, vehicle)
    except RecursionError as e:
        raise ProblemFileError(source, "", "arrays or tables nested too deeply (a problem file "
                                           "needs at most three levels)") from e


def load_problem(path: str | Path, vehicle: str | None = None) -> Problem:
    """Read and validate a problem file (UTF-8 TOML, at most :data:`MAX_FILE_BYTES`).

    ``vehicle``: a preset name (:data:`quadopt.physics.vehicle.PRESETS`) replacing the file's
    ``[vehicle]`` table, as the command line's ``--vehicle`` does; the file's ``margin`` then
    narrows the preset's band.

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
    return _parse_text(_decode(raw, str(path)), str(path), vehicle)


def loads_problem(text: str, source: str = "<string>") -> Problem:
    """Read a problem from TOML text (tests, notebooks)."""
    if not isinstance(text, str):
        raise InvalidInput("loads_problem.text", text, "TOML text (a str; decode bytes first, or use "
                                                      "load_problem for a file)")
    return _parse_text(text, str(source))
