"""A library of named primitives, each with its feasible region in (size, tempo) for a vehicle.

The paper's conclusion plans "a library of these adjustable motion elements, together with their
associated sets of feasible parameters". Each entry here is a Fourier primitive (eq. 2) with
named parameters: a size (m), the tempo (omega, rad/s), a direction and a centre. For a chosen
vehicle its feasible region, the largest size at each tempo, is traced with the boundary
machinery (:func:`quadopt.boundary.trace_boundary`, certified by the checker) and cached on disk,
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
from typing import Any, Callable, Sequence

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = [
    "LIBRARY", "LibraryEntry", "FeasibleRegion", "TempoAnswer", "build", "feasible_region",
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


# -- geometry helpers ---------------------------------------------------------------------------------
def _frame(field: str, direction: Any, normal: Any) -> np.ndarray:
    """Columns (u, v, n): u the direction projected into the plane normal to n, v = n x u."""
    n = finite_array(f"{field}.normal", normal, (3,))
    d = finite_array(f"{field}.direction", direction, (3,))
    if np.linalg.norm(n) == 0:
        raise InvalidInput(f"{field}.normal", normal, "a non-zero 3-vector")
    n = n / np.linalg.norm(n)
    u = d - (d @ n) * n
    if np.linalg.norm(u) < 1e-9 * max(1.0, float(np.linalg.norm(d))):
        raise InvalidInput(f"{field}.direction", direction,
                           f"a 3-vector not parallel to the normal {n.tolist()}")
    u = u / np.linalg.norm(u)
    return np.column_stack([u, np.cross(n, u), n])


def _unit(field: str, direction: Any) -> np.ndarray:
    d = finite_array(field, direction, (3,))
    norm = float(np.linalg.norm(d))
    if norm == 0:
        raise InvalidInput(field, direction, "a non-zero 3-vector")
    return d / norm


def _prim(omega: float, centre: Any, a: np.ndarray, b: np.ndarray, field: str) -> FourierPrimitive:
    return FourierPrimitive(finite_float(f"{field}.omega", omega, positive=True),
                            finite_array(f"{field}.centre", centre, (3,)), a, b)


# -- the builders: canonical frame (u, v, n), then rotated --------------------------------------------
def side_to_side(amplitude: float, omega: float, direction=(1.0, 0.0, 0.0),
                 centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """``s = centre + A d cos(W t)`` along the unit direction d (eq. 19 for d = x)."""
    a_ = finite_float("side_to_side.amplitude", amplitude, nonnegative=True)
    d = _unit("side_to_side.direction", direction)
    return _prim(omega, centre, (a_ * d)[None, :], np.zeros((1, 3)), "side_to_side")


def circle(radius: float, omega: float, direction=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
           centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """``s = centre + R (u cos W t + v sin W t)``: starts at ``centre + R u``, turns positively
    about the normal (Sec. V-B for u = x, n = z)."""
    r = finite_float("circle.radius", radius, nonnegative=True)
    f = _frame("circle", direction, normal)
    return _prim(omega, centre, (r * f[:, 0])[None, :], (r * f[:, 1])[None, :], "circle")


def figure_eight(size: float, omega: float, direction=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
                 centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """A lemniscate-like figure eight: ``s = centre + S (u sin W t + (v / 2) sin 2 W t)``; two
    lobes along u, each S wide, S / 2 high."""
    s = finite_float("figure_eight.size", size, nonnegative=True)
    f = _frame("figure_eight", direction, normal)
    b = np.vstack([s * f[:, 0], 0.5 * s * f[:, 1]])
    return _prim(omega, centre, np.zeros((2, 3)), b, "figure_eight")


def vertical_bounce(amplitude: float, omega: float, centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """``z = centre_z + A cos(W t)``. Closed form: thrust ``g - A W^2 cos(W t)`` within
    ``[4 f_min, 4 f_max]`` (eq. 13) iff ``A W^2 <= min(g - 4 f_min, 4 f_max - g)``."""
    a_ = finite_float("vertical_bounce.amplitude", amplitude, nonnegative=True)
    return _prim(omega, centre, np.array([[0.0, 0.0, a_]]), np.zeros((1, 3)), "vertical_bounce")


def helix(radius: float, omega: float, height_ratio: float = 0.5, turns: int = 2,
          direction=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
          centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """Up and down a helix: ``turns`` circles of radius R per period while the height along the
    normal goes ``-H/2 .. +H/2 .. -H/2`` once (H = height_ratio R).

    ``s = centre + R (u cos(n W t) + v sin(n W t)) - (H / 2) n_axis cos(W t)``: harmonic n of
    the fundamental W, so one period T = 2 pi / W holds n turns (n = ``turns``).
    """
    r = finite_float("helix.radius", radius, nonnegative=True)
    h = finite_float("helix.height_ratio", height_ratio, nonnegative=True) * r
    if isinstance(turns, bool) or int(turns) != turns or turns < 1:
        raise InvalidInput("helix.turns", turns, "an integer >= 1")
    n = int(turns)
    f = _frame("helix", direction, normal)
    a = np.zeros((n, 3))
    b = np.zeros((n, 3))
    a[0] += -0.5 * h * f[:, 2]
    a[n - 1] += r * f[:, 0]
    b[n - 1] += r * f[:, 1]
    return _prim(omega, centre, a, b, "helix")


def figure1(scale: float = 1.0, omega: float = 2 * math.pi / 10.0, direction=(1.0, 0.0, 0.0),
            centre=(0.0, 0.0, 3.0)) -> FourierPrimitive:
    """The motion of the paper's Fig. 1 (N = 3, T = 10 s at the defaults): a1 = (0, 0, 1),
    a2 = (1, 0, 0), b3 = (0, 1, 0), times ``scale``, turned so that x points along the
    horizontal ``direction``."""
    s = finite_float("figure1.scale", scale, nonnegative=True)
    f = _frame("figure1", direction, (0.0, 0.0, 1.0))
    a = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]) * s
    b = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) * s
    return _prim(omega, centre, a @ f.T, b @ f.T, "figure1")


@dataclasses.dataclass(frozen=True)
class LibraryEntry:
    """A named primitive.

    Attributes
    ----------
    name : str
    builder : callable
        ``builder(size, omega, **shape) -> FourierPrimitive``.
    size : str
        Name of the size parameter (m): the primitive is ``size * shape`` about its centre.
    parameters : tuple of str
        Every named parameter, size and omega included.
    description : str
    """

    name: str
    builder: Callable[..., FourierPrimitive]
    size: str
    parameters: tuple[str, ...]
    description: str

    def build(self, **params: Any) -> FourierPrimitive:
        """The primitive for these named parameters (defaults for the rest)."""
        for k in params:
            if k not in self.parameters:
                raise InvalidInput(f"{self.name}.{k}", params[k],
                                   f"one of the parameters {', '.join(self.parameters)}")
        import inspect

        for k, p in inspect.signature(self.builder).parameters.items():
            if p.default is inspect.Parameter.empty and k not in params:
                what = "the tempo, rad/s" if k == "omega" else f"the size of the {self.name}, m"
                raise InvalidInput(f"{self.name}.{k}", None, what)
        return self.builder(**params)

    def shape(self, omega: float, **shape: Any) -> FourierPrimitive:
        """Unit size: ``max_amplitude(shape)`` is then the largest size, m."""
        return self.build(omega=omega, **{self.size: 1.0}, **shape)


def _entry(name: str, fn: Callable[..., FourierPrimitive], size: str) -> LibraryEntry:
    import inspect

    params = tuple(inspect.signature(fn).parameters)
    return LibraryEntry(name, fn, size, params, (fn.__doc__ or "").strip().splitlines()[0])


#: The library, by name.
LIBRARY: dict[str, LibraryEntry] = {
    "side_to_side": _entry("side_to_side", side_to_side, "amplitude"),
    "circle": _entry("circle", circle, "radius"),
    "figure_eight": _entry("figure_eight", figure_eight, "size"),
    "vertical_bounce": _entry("vertical_bounce", vertical_bounce, "amplitude"),
    "helix": _entry("helix", helix, "radius"),
    "figure1": _entry("figure1", figure1, "scale"),
}


def build(name: str, **params: Any) -> FourierPrimitive:
    """``build("circle", radius=0.5, omega=3.0)``: a library primitive by name."""
    return _get(name).build(**params)


def _get(name: str) -> LibraryEntry:
    try:
        return LIBRARY[name]
    except KeyError:
        raise InvalidInput("library name", name, "one of " + ", ".join(LIBRARY)) from None


# -- feasible regions, cached ---------------------------------------------------------------------------
def cache_dir() -> Path:
    """``$QUADOPT_CACHE``, else ``$XDG_CACHE_HOME/quadopt``, else ``~/.cache/quadopt``."""
    env = os.environ.get("QUADOPT_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "quadopt"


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


def _vehicle_key(v: Vehicle) -> dict[str, Any]:
    return {"mass": v.mass, "arm_length": v.arm_length, "inertia": [float(i) for i in v.inertia],
            "k": "inf" if math.isinf(v.k) else v.k, "f_min": v.f_min, "f_max": v.f_max,
            "configuration": v.configuration}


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
    Computed with :func:`quadopt.boundary.trace_boundary`, whose every point is certified by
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
           "vehicle": _vehicle_key(vehicle), "omegas": omegas_arr.tolist()}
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
    """

    name: str
    size_parameter: str
    bpm: float
    beats_per_period: float
    omega: float
    max_size: float
    primitive: FourierPrimitive

    def __str__(self) -> str:
        return (f"{self.name:<16} {self.size_parameter} <= {self.max_size:.4g} m at {self.bpm:g} bpm "
                f"({self.beats_per_period:g} beats per period, omega = {self.omega:.4g} rad/s)")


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
                      yaw: float = 0.0, *, use_cache: bool = True, **shape: Any) -> TempoAnswer:
    """Largest size of a library primitive at a tempo, certified, cached on disk.

    Computed with :func:`quadopt.boundary.max_amplitude` (the checker accepts the size and
    rejects it enlarged by ``BoundarySettings.rtol_certify``); cached under :func:`cache_dir` by
    name, shape parameters, vehicle values, omega and yaw.
    """
    vehicle = as_vehicle(vehicle)
    entry = _get(name)
    omega = tempo_omega(bpm, beats_per_period)
    yaw = finite_float("yaw", yaw)
    shape_nc = {k: v for k, v in shape.items() if k != "centre"}
    key = {"version": CACHE_VERSION, "code": _code_fingerprint(), "name": name,
           "shape": _shape_key(entry, shape_nc),
           "vehicle": _vehicle_key(vehicle), "omega": omega, "yaw": yaw}
    path = _cache_path("tempo", name, key)
    data = _cache_read(path, key) if use_cache else None
    if data is not None:
        size = float(data["max_size"])
    else:
        from quadopt.optimisation import max_amplitude

        unit = entry.shape(omega, **shape)
        size = float(max_amplitude(unit, vehicle, omega=omega, limit="motors", yaw=yaw))
        if use_cache:
            _cache_write(path, key, {"max_size": size})
    prim = entry.build(**{entry.size: size, "omega": omega}, **shape)
    return TempoAnswer(name, entry.size, float(bpm), float(beats_per_period), omega, size, prim)


def what_at_tempo(vehicle: Vehicle, bpm: float, beats_per_period: float = 4.0,
                  names: Sequence[str] | None = None, *, use_cache: bool = True) -> tuple[TempoAnswer, ...]:
    """"What may I do at 120 bpm?": the largest size of each library primitive (default shapes),
    certified by the checker and cached (see :func:`max_size_at_tempo`)."""
    return tuple(max_size_at_tempo(n, vehicle, bpm, beats_per_period, use_cache=use_cache)
                 for n in (names if names is not None else LIBRARY))
