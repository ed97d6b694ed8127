"""The vehicle as the compiled kernels' parameters: what :mod:`quadopt.physics._kernel` passes to
its point and interval kernels, and the symbolic vehicles its generators trace them with.

A variant (``_kernel.Variant``: yaw convention, motor lag, rotor drag) decides which parameters a
kernel takes; it is passed in, not imported, so that this module sits below ``_kernel``.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class _SymbolicVehicle:
    """The vehicle as kernel parameters: inertia / mass, mixer, tau, rotor drag (mass 1: J = I / m
    is given)."""

    mass = 1.0

    def __init__(self, p, variant: Any):
        self.inertia = [p[0], p[1], p[2]]
        self.mixer = [[p[3 + 4 * i + j] for j in range(4)] for i in range(4)]
        self.yaw_convention = variant.yaw_convention
        self.tau = p[19] if variant.lag else 0.0
        self.has_drag = variant.drag
        if variant.drag:
            i = 19 + variant.extra
            self.drag_force = (p[i], p[i + 1])
            self.drag_moment = [p[i + 2], p[i + 3], p[i + 4]]


def vehicle_params(vehicle) -> np.ndarray:
    """The kernel's parameter vector of a vehicle: inertia / mass, the mixer row by row[, tau]
    (kept for the last few vehicles: a vehicle is frozen, and every kernel call asks)
    [, the rotor drag's d_xy, d_z (1/s) and moment coefficients (m^2/s)]."""
    hit = _PARAMS.get(id(vehicle))
    if hit is not None and hit[0] is vehicle:
        return hit[1]
    parts = [np.asarray(vehicle.inertia, dtype=float) / vehicle.mass,
             np.asarray(vehicle.mixer, dtype=float).ravel()]
    if vehicle.has_lag:
        parts.append([vehicle.tau])
    if vehicle.has_drag:
        parts += [list(vehicle.drag_force), np.asarray(vehicle.drag_moment, dtype=float)]
    params = np.concatenate(parts)
    if len(_PARAMS) >= 16:
        _PARAMS.clear()
    _PARAMS[id(vehicle)] = (vehicle, params)  # the vehicle kept alive with it: ids stay unique
    return params


_PARAMS: dict[int, tuple] = {}


def interval_params(vehicle, variant: Any) -> np.ndarray:
    """The interval kernel's parameters: inertia / mass (3), the mixer row by row (16), f_min,
    f_max, with motor lag tau, sqrt(f_min), sqrt(f_max) (the doubles the checker's rows use,
    :func:`quadopt.physics.dynamics.root_limits`), with rotor drag d_xy, d_z (1/s) and the drag
    moment's three coefficients."""
    parts = [np.asarray(vehicle.inertia, dtype=float) / vehicle.mass,
             np.asarray(vehicle.mixer, dtype=float).ravel(), [vehicle.f_min, vehicle.f_max]]
    if variant.lag:
        from quadopt.physics.dynamics import root_limits

        parts.append([vehicle.tau, *root_limits(vehicle)])
    if variant.drag:
        parts += [list(vehicle.drag_force), np.asarray(vehicle.drag_moment, dtype=float)]
    return np.ascontiguousarray(np.concatenate(parts), dtype=float)


#: The interval kernel's parameters without lag; with lag three more, with drag five more
#: (:func:`interval_params`).
_IV_PARAMS = 21


def _iv_n_params(variant: Any) -> int:
    return _IV_PARAMS + 3 * variant.extra + (5 if variant.drag else 0)


class _IntervalVehicle:
    """The vehicle as the interval kernel's parameters (see :func:`interval_params`)."""

    mass = 1.0

    def __init__(self, p, variant: Any):
        self.inertia = [p[0], p[1], p[2]]
        self.mixer = [[p[3 + 4 * i + j] for j in range(4)] for i in range(4)]
        self.f_min, self.f_max = p[19], p[20]
        self.thrust_min, self.thrust_max = 4.0 * self.f_min, 4.0 * self.f_max
        self.yaw_convention = variant.yaw_convention
        self.has_lag = variant.lag
        self.tau = p[21] if variant.lag else 0.0
        self.root_limits = (p[22], p[23]) if variant.lag else None
        self.has_drag = variant.drag
        if variant.drag:
            i = _IV_PARAMS + 3 * variant.extra
            self.drag_force = (p[i], p[i + 1])
            self.drag_moment = [p[i + 2], p[i + 3], p[i + 4]]
