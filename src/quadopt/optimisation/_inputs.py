"""Validation of the optimisers' inputs, in one place: each raises :class:`InvalidInput` naming the
field, the value and what was expected."""

from __future__ import annotations

import enum
from typing import Any, Callable

import numpy as np

from quadopt._validate import finite_float
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive


class Limit(enum.StrEnum):
    """Which limits an amplitude search respects (a ``str``: ``Limit.MOTORS == "motors"``)."""

    MOTORS = "motors"  #: the single-rotor limits, eq. (12) (they include the thrust)
    THRUST = "thrust"  #: the collective-thrust test, eq. (18), alone
    THRUST_MAX = "thrust_max"  #: its upper bound alone: the cone program's question (not public)


_LIMITS = (Limit.MOTORS, Limit.THRUST)
#: What :func:`quadopt.repair` can keep fixed.
FIXABLE = ("omega", "a0", "shape")


# -- the amplitude searches --------------------------------------------------------------------------
def _shape_at(shape: Any, omega: Any) -> FourierPrimitive:
    if not isinstance(shape, FourierPrimitive):
        raise InvalidInput("shape", shape, "a quadopt.FourierPrimitive (the unit-amplitude shape)")
    if omega is None:
        return shape
    return shape.with_omega(finite_float("omega", omega, positive=True))


def _sweep_inputs(shape: Any, vehicle: Any, omegas: Any, progress: Any, margin: Any = None):
    """The validated omega grid, vehicle (narrowed by ``margin``) and progress callback of a sweep
    over omega."""
    if not isinstance(shape, FourierPrimitive):
        raise InvalidInput("shape", shape, "a quadopt.FourierPrimitive (the unit-amplitude shape)")
    return _grid("omegas", omegas, positive=True), _vehicle(vehicle, margin), _progress(progress)


def _vehicle(vehicle: Any, margin: Any = None) -> Vehicle:
    """A vehicle or a preset name, narrowed by ``margin`` (m/s^2 per rotor) when one is given."""
    if isinstance(vehicle, str):
        vehicle = Vehicle.preset(vehicle)
    if not isinstance(vehicle, Vehicle):
        raise InvalidInput("vehicle", vehicle, "a quadopt.Vehicle or a preset name such as 'fma2011'")
    if margin is not None:
        vehicle = vehicle.with_margin(margin)
    return vehicle


def _envelope(envelope: Any, limit: Any = Limit.MOTORS) -> Any:
    """A safety envelope (None or an empty one: none), posed with the rotor limits only."""
    from quadopt.physics.envelope import Envelope

    if envelope is None:
        return None
    if not isinstance(envelope, Envelope):
        raise InvalidInput("envelope", envelope, "a quadopt.Envelope or None")
    if envelope.empty:
        return None
    if limit != Limit.MOTORS:
        raise InvalidInput("limit", limit, "'motors' with an envelope (the envelope is certified with "
                           "every rotor limit; 'thrust' asks about eq. 18 alone)")
    return envelope


def _limit(limit: Any) -> Limit:
    if not isinstance(limit, str) or limit not in _LIMITS:
        raise InvalidInput("limit", limit, "'motors' (eq. 12, includes the thrust) or 'thrust' (eq. 18)")
    return Limit(limit)


def _grid(field: str, values: Any, *, positive: bool) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidInput(field, values, "a 1-D array of finite numbers") from e
    what = "> 0" if positive else ">= 0"
    if arr.ndim != 1 or arr.size == 0:
        raise InvalidInput(field, values, f"a non-empty 1-D array of finite numbers {what}")
    bad = ~np.isfinite(arr) | ((arr <= 0) if positive else (arr < 0))
    if np.any(bad):
        raise InvalidInput(field, values, f"finite numbers {what} (entry {int(np.argmax(bad))} is not)")
    return arr


def _progress(progress: Any) -> Callable[[int, int], None] | None:
    if progress is not None and not callable(progress):
        raise InvalidInput("progress", progress, "a callable progress(done, total) or None")
    return progress



# -- the repair --------------------------------------------------------------------------------------
def _fixed(fixed: Any) -> tuple[str, ...]:
    if isinstance(fixed, str):
        fixed = (fixed,)
    try:
        items = tuple(fixed)
    except TypeError as e:
        raise InvalidInput("fixed", fixed, "a tuple of names from " + ", ".join(FIXABLE)) from e
    for f in items:
        if f not in FIXABLE:
            raise InvalidInput("fixed", fixed, "names from " + ", ".join(repr(x) for x in FIXABLE))
    return tuple(dict.fromkeys(items))


def _weights(weights: Any, n: int) -> np.ndarray:
    """Per-coefficient weights, (2N, 3), on [a_1..a_N; b_1..b_N].

    ``weights`` maps "a", "b" (a number, or an array broadcastable to (N, 3)) and "x", "y", "z"
    (a number per axis) onto multipliers of the Parseval terms; "a0" is accepted for
    completeness (the centre never enters the limits, so the repair never moves it).
    """
    w = np.ones((2 * n, 3))
    if weights is None:
        return w
    if not isinstance(weights, dict):
        raise InvalidInput("weights", weights, 'a dict with keys from "a", "b", "a0", "x", "y", "z"')
    for key, value in weights.items():
        field = f"weights[{key!r}]"
        if key in ("a", "b"):
            try:
                arr = np.broadcast_to(np.asarray(value, dtype=float), (n, 3))
            except (TypeError, ValueError) as e:
                raise InvalidInput(field, value, f"a number or an array broadcastable to ({n}, 3)") from e
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise InvalidInput(field, value, "finite weights > 0")
            rows = slice(0, n) if key == "a" else slice(n, 2 * n)
            w[rows] *= arr
        elif key in ("x", "y", "z"):
            w[:, "xyz".index(key)] *= finite_float(field, value, positive=True)
        elif key == "a0":
            finite_float(field, value, positive=True)
        else:
            raise InvalidInput("weights", key, 'keys from "a", "b", "a0", "x", "y", "z"')
    return w


def _certification_vehicle(vehicle: Vehicle, margin: float) -> Vehicle:
    margin = finite_float("margin", margin, nonnegative=True)
    if margin == 0.0:
        return vehicle
    if not (4 * (vehicle.f_min + margin) < G < 4 * (vehicle.f_max - margin)):
        hi = min(G / 4 - vehicle.f_min, vehicle.f_max - G / 4)
        raise InvalidInput("margin", margin,
                           f"a margin < {hi:.4g} m/s^2 so that the vehicle can still hover within the "
                           f"shrunk limits 4 (f_min + margin) < g < 4 (f_max - margin)")
    return vehicle.shrunk(margin)
