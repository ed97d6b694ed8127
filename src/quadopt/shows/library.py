"""A library of named primitives, each with its feasible region in (size, tempo) for a vehicle.

The paper's conclusion plans "a library of these adjustable motion elements, together with their
associated sets of feasible parameters". Each entry here is a named Fourier primitive (eq. 2) of
the one registry, :data:`quadopt.trajectories.builders.BUILDERS` (which problem files use too),
with named parameters: a size (m), the tempo (omega, rad/s), a direction and a centre. For a chosen
vehicle its feasible region, the largest size at each tempo, is traced with the boundary
machinery (:func:`quadopt.trace_boundary`, certified by the checker) and cached on disk,
so that "what may I do at 120 bpm?" costs one file read after the first time.

Cache: ``$QUADOPT_CACHE`` if set, else ``$XDG_CACHE_HOME/quadopt``, else ``~/.cache/quadopt``;
one JSON file per (primitive, shape parameters, vehicle values, tempo grid).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from quadopt._cache import cache_dir
from quadopt._validate import finite_float
from quadopt.errors import InvalidInput
from quadopt.physics.envelope import Envelope
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.shows._model import Segment
from quadopt.trajectories.builders import (  # noqa: F401  (re-exported: quadopt.library.circle, ...)
    BUILDERS,
    Builder,
    circle,
    figure1,
    figure_eight,
    helix,
    hover,
    side_to_side,
    vertical_bounce,
)
from quadopt.trajectories.builders import build as _build
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = [
    "BUILDERS", "LIBRARY", "LibraryEntry", "circle", "figure1", "figure_eight", "helix", "hover",
    "side_to_side", "vertical_bounce", "segment", "FeasibleRegion", "TempoAnswer", "build", "feasible_region",
    "what_at_tempo", "max_size_at_tempo", "cache_dir", "tempo_omega",
]

#: Bump when the cached numbers would change meaning (boundary method, file layout).
CACHE_VERSION = 1
#: Default tempo grid of a feasible region, rad/s: the paper's Figs. 4-6 span 0..25 rad/s; a
#: region is traced on this grid (log-spaced: fine where slow motions are large).
DEFAULT_OMEGAS = tuple(float(w) for w in np.geomspace(0.5, 25.0, 24))


def tempo_omega(bpm: float, beats_per_period: float) -> float:
    """Fundamental frequency of a primitive whose period lasts ``beats_per_period`` beats, rad/s:
    ``omega = 2 pi (bpm / 60) / beats_per_period``."""
    bpm = finite_float("bpm", bpm, positive=True)
    beats_per_period = finite_float("beats_per_period", beats_per_period, positive=True)
    return 2.0 * math.pi * (bpm / 60.0) / beats_per_period


# -- the named primitives: the one registry lives in quadopt.trajectories.builders -------------------
#: A registry entry (the library's name for :class:`quadopt.trajectories.builders.Builder`).
LibraryEntry = Builder

#: The library: every named primitive that has a size, so a feasible region (hover has none). A
#: view of :data:`quadopt.trajectories.builders.BUILDERS`, the one registry problem files use too.
LIBRARY: dict[str, Builder] = {name: b for name, b in BUILDERS.items() if b.size is not None}


def build(name: str, *, bpm: float | None = None, beats_per_period: float | None = None,
          **params: Any) -> FourierPrimitive:
    """A named primitive (hover included): ``build("circle", radius=0.5, omega=3.0)``, or at a tempo,
    ``build("circle", radius=0.5, bpm=120, beats_per_period=4)`` (omega = 2 pi (bpm/60) / beats).

    For a show segment no omega is needed at all: :func:`segment` builds the segment, whose tempo
    sets it.
    """
    if bpm is not None or beats_per_period is not None:
        if bpm is None or beats_per_period is None:
            raise InvalidInput("build.bpm", bpm, "bpm and beats_per_period together (or omega)")
        if "omega" in params:
            raise InvalidInput("build.omega", params["omega"],
                               "no omega when bpm and beats_per_period set it")
        entry = BUILDERS.get(name)
        if entry is not None and "omega" in entry.parameters:
            params["omega"] = tempo_omega(bpm, beats_per_period)
    return _build(name, **params)

#: The omega a segment's primitive is built with before the show's tempo replaces it (a segment
#: with ``beats_per_period`` ignores its primitive's omega); 2 pi rad/s, one period per second.
_PLACEHOLDER_OMEGA = 2.0 * math.pi


def segment(name: str, *, beats_per_period: float | None = 4.0, periods: float | None = None,
            beats: float | None = None, seconds: float | None = None, label: str = "", yaw: Any = None,
            **params: Any) -> Segment:
    """A show segment of a named primitive: ``segment("circle", radius=0.5, beats=8)``.

    The show's tempo sets the primitive's omega (``beats_per_period`` beats per period), so no
    omega is given; the other keywords are the primitive's parameters (:data:`BUILDERS`).
    ``label`` is the segment's name in reports (default: the primitive's name).
    """
    entry = BUILDERS.get(name)
    if entry is None:
        raise InvalidInput("library name", name, "one of " + ", ".join(BUILDERS))
    if "omega" in params:
        raise InvalidInput(f"{name}.omega", params["omega"],
                           "no omega: the show's tempo sets it (beats_per_period)")
    if "omega" in entry.parameters:
        params["omega"] = _PLACEHOLDER_OMEGA
    if beats_per_period is None and "omega" in entry.parameters:
        raise InvalidInput("segment.beats_per_period", None,
                           "beats per period, so that the tempo sets omega")
    return Segment(entry.build(**params), beats_per_period, periods=periods, beats=beats, seconds=seconds,
                   name=label or name, yaw=yaw)


def _get(name: str) -> Builder:
    try:
        return LIBRARY[name]
    except KeyError:
        raise InvalidInput("library name", name, "one of " + ", ".join(LIBRARY)) from None


# -- feasible regions, cached ---------------------------------------------------------------------------
#: The layers whose code decides a cached answer: a change to any file in them invalidates the
#: cache, so a cached "certified" number is never one the current checker would not give.
_CODE_PACKAGES = ("trajectories", "physics", "checking", "optimisation")


@functools.lru_cache(maxsize=1)
def _code_fingerprint() -> str:
    here = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for package in _CODE_PACKAGES:
        for path in sorted((here / package).glob("*.py")):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _shape_key(entry: LibraryEntry, shape: dict[str, Any]) -> dict[str, Any]:
    import inspect

    sig = inspect.signature(entry.builder)
    out = {}
    for k, p in sig.parameters.items():
        if k in (entry.size, "omega"):
            continue
        v = shape.get(k, p.default)
        out[k] = np.asarray(v, dtype=float).tolist()
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class FeasibleRegion:
    """The largest feasible size of a library primitive at each tempo, for one vehicle.

    Attributes
    ----------
    name : str
        Library name.
    shape : dict
        Shape parameters (everything but size and omega), with defaults filled in.
    vehicle : str
    omegas : (W,) array, rad/s
    thrust_limit : (W,) array, m
        Largest size allowed by the collective thrust (eq. 18) at each omega.
    motor_limit : (W,) array, m
        Largest size allowed by every bound, rotors included (eq. 12): the feasible region is
        ``0 <= size <= motor_limit(omega)``.
    cached : bool
        Read from the disk cache rather than computed.
    """

    name: str
    shape: dict
    vehicle: str
    omegas: np.ndarray
    thrust_limit: np.ndarray
    motor_limit: np.ndarray
    cached: bool = False

    def max_size(self, omega: float) -> float:
        """Largest size at ``omega``, m, interpolated in log-log between the traced tempos.

        This is a reading of the table, not a certificate: :func:`max_size_at_tempo` certifies.
        """
        omega = finite_float("omega", omega, positive=True)
        w = self.omegas
        if not (w[0] <= omega <= w[-1]):
            raise InvalidInput("omega", omega, f"a tempo within the traced grid [{w[0]:g}, {w[-1]:g}] rad/s")
        lim = np.maximum(self.motor_limit, 1e-300)
        return float(np.exp(np.interp(np.log(omega), np.log(w), np.log(lim))))

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "shape": self.shape, "vehicle": self.vehicle,
                "omegas": self.omegas.tolist(), "thrust_limit": self.thrust_limit.tolist(),
                "motor_limit": self.motor_limit.tolist()}


def feasible_region(name: str, vehicle: Vehicle, omegas: Sequence[float] = DEFAULT_OMEGAS, *,
                    use_cache: bool = True, **shape: Any) -> FeasibleRegion:
    """The feasible region of a library primitive for ``vehicle``, from the cache when present.

    Parameters
    ----------
    name : str
        Library name (see :data:`LIBRARY`).
    vehicle : Vehicle
    omegas : sequence of float, rad/s
        Tempo grid to trace.
    use_cache : bool
        Read and write the disk cache (:func:`cache_dir`).
    **shape
        Shape parameters (direction, normal, turns, ...): part of the cache key.

    Notes
    -----
    Computed with :func:`quadopt.trace_boundary`, whose every point is certified by
    the checker. The key hashes the name, the shape parameters, every vehicle value, the grid and
    :data:`CACHE_VERSION` and a fingerprint of the code that decides the answer (checker, physics,
    boundary); the centre does not change feasibility and is left out.
    """
    vehicle = as_vehicle(vehicle)
    entry = _get(name)
    shape = {k: v for k, v in shape.items() if k != "centre"}
    omegas_arr = np.array([finite_float("omegas", w, positive=True) for w in omegas])
    key = {"version": CACHE_VERSION, "code": _code_fingerprint(), "name": name,
           "shape": _shape_key(entry, shape),
           "vehicle": vehicle.as_dict(), "omegas": omegas_arr.tolist()}
    path = _cache_path("region", name, key)
    data = _cache_read(path, key) if use_cache else None
    if data is not None:
        return FeasibleRegion(name, key["shape"], vehicle.name, np.array(data["omegas"]),
                              np.array(data["thrust_limit"]), np.array(data["motor_limit"]),
                              cached=True)
    from quadopt.optimisation import trace_boundary

    unit = entry.shape(float(omegas_arr[0]), **shape)
    boundary = trace_boundary(unit, vehicle, omegas_arr)
    region = FeasibleRegion(name, key["shape"], vehicle.name, np.asarray(boundary.omegas, dtype=float),
                            np.asarray(boundary.thrust_limit, dtype=float),
                            np.asarray(boundary.motor_limit, dtype=float))
    if use_cache:
        _cache_write(path, key, region.to_json())
    return region


@dataclasses.dataclass(frozen=True)
class TempoAnswer:
    """How large a library primitive may be at a tempo.

    Attributes
    ----------
    name : str
    size_parameter : str
        Which parameter the size is (amplitude, radius, ...).
    bpm, beats_per_period : float
    omega : float, rad/s
    max_size : float, m
        Largest size, certified by the checker at that tempo.
    primitive : FourierPrimitive
        The primitive at ``max_size``.
    binding : str
        The limit that binds at ``max_size`` (:func:`quadopt.checking.binding_limit`): a rotor
        force, a motor command, the collective thrust, or which envelope limit.
    envelope : Envelope or None
        The safety envelope the size respects (its motion limits), None for the rotor limits alone.
    """

    name: str
    size_parameter: str
    bpm: float
    beats_per_period: float
    omega: float
    max_size: float
    primitive: FourierPrimitive
    binding: str = ""
    envelope: Envelope | None = None

    def __str__(self) -> str:
        return (f"{self.name:<16} {self.size_parameter} <= {self.max_size:.4g} m at {self.bpm:g} bpm "
                f"({self.beats_per_period:g} beats per period, omega = {self.omega:.4g} rad/s; "
                f"binding: {self.binding})")


def _cache_path(kind: str, name: str, key: dict[str, Any]) -> Path:
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]
    return cache_dir() / f"{kind}-{name}-{digest}.json"


def _cache_read(path: Path, key: dict[str, Any]) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None  # a torn or foreign file: recompute and overwrite it
    return data if isinstance(data, dict) and data.get("key") == key else None


def _cache_write(path: Path, key: dict[str, Any], payload: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps({"key": key, **payload}, indent=1))
    tmp.replace(path)  # atomic: a concurrent reader sees the old file or the new one


def max_size_at_tempo(name: str, vehicle: Vehicle, bpm: float, beats_per_period: float = 4.0,
                      yaw: float = 0.0, *, use_cache: bool = True, envelope: Envelope | None = None,
                      **shape: Any) -> TempoAnswer:
    """Largest size of a library primitive at a tempo, certified, cached on disk.

    Computed with :func:`quadopt.max_amplitude` (the checker accepts the size and
    rejects it enlarged by ``BoundarySettings.rtol_certify``); cached under :func:`cache_dir` by
    name, shape parameters, vehicle values, omega, yaw and envelope.

    ``envelope`` (a :class:`quadopt.Envelope`) limits the motion too: its speed, acceleration,
    tilt and rate limits (:meth:`~quadopt.Envelope.motion`). Its floor, ceiling and arena are left
    out: they depend on where a show places the primitive, and the library's primitives are
    centred at the origin (a show certifies the placement, :func:`quadopt.run_show`).
    """
    vehicle = as_vehicle(vehicle)
    entry = _get(name)
    omega = tempo_omega(bpm, beats_per_period)
    yaw = finite_float("yaw", yaw)
    if envelope is not None and not isinstance(envelope, Envelope):
        raise InvalidInput("envelope", envelope, "a quadopt.Envelope or None")
    motion = None if envelope is None or envelope.motion().empty else envelope.motion()
    shape_nc = {k: v for k, v in shape.items() if k != "centre"}
    key = {"version": CACHE_VERSION, "code": _code_fingerprint(), "name": name,
           "shape": _shape_key(entry, shape_nc),
           "vehicle": vehicle.as_dict(), "omega": omega, "yaw": yaw}
    if motion is not None:  # absent without one: the envelope-free keys stay as they were
        key["envelope"] = dataclasses.asdict(motion)
    path = _cache_path("tempo", name, key)
    data = _cache_read(path, key) if use_cache else None
    if data is not None and "binding" in data:
        size, binding = float(data["max_size"]), str(data["binding"])
    else:
        from quadopt.checking import binding_limit, check
        from quadopt.optimisation import max_amplitude

        unit = entry.shape(omega, **shape)
        size = float(max_amplitude(unit, vehicle, omega=omega, limit="motors", yaw=yaw, envelope=motion))
        binding = binding_limit(check(unit.with_omega(omega).scaled(size), vehicle, yaw, envelope=motion))
        if use_cache:
            _cache_write(path, key, {"max_size": size, "binding": binding})
    prim = entry.build(**{entry.size: size, "omega": omega}, **shape)
    return TempoAnswer(name, entry.size, float(bpm), float(beats_per_period), omega, size, prim,
                       binding, motion)


def what_at_tempo(vehicle: Vehicle, bpm: float, beats_per_period: float = 4.0,
                  names: Sequence[str] | None = None, *, use_cache: bool = True,
                  envelope: Envelope | None = None) -> tuple[TempoAnswer, ...]:
    """"What may I do at 120 bpm?": the largest size of each library primitive (default shapes),
    certified by the checker and cached (see :func:`max_size_at_tempo`), within the motion limits
    of ``envelope`` when one is given (e.g. ``Envelope.show_defaults()``: Skybrush's speeds and
    acceleration), each with the limit that binds it."""
    vehicle = as_vehicle(vehicle)
    return tuple(max_size_at_tempo(n, vehicle, bpm, beats_per_period, use_cache=use_cache,
                                   envelope=envelope)
                 for n in (names if names is not None else LIBRARY))
