"""The physics on intervals: :func:`~quadopt.physics.dynamics.rigid_body`'s rows enclosed over
cells of time, what the checker's proof (:mod:`quadopt.checking._enclosure`) and the compiled
interval kernel (:mod:`quadopt.physics._kernel`) both evaluate. No physics of its own: the rows are
:func:`~quadopt.physics.dynamics.limit_slacks` and :func:`~quadopt.physics.dynamics.monitor_slacks`
of the same jets, on :class:`~quadopt.physics.interval.Interval` coefficients.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.physics.dynamics import (
    SINGULAR_EPS,
    command_jets,
    first_path_order,
    limit_slacks,
    monitor_slacks,
    path_jets,
    rigid_body,
)
from quadopt.physics.jet import Jet, Vec
from quadopt.physics.vehicle import Vehicle

#: The order r of the slack derivative that :func:`enclose_slacks` bounds over a cell: the checker
#: knows each slack with two exact derivatives at points and encloses the third (Taylor's theorem
#: with the Lagrange remainder, see :mod:`quadopt.checking._enclosure`).
REMAINDER_ORDER = 3
#: Jet order of the enclosures: the rotor rows are two orders below the acceleration (snap); a
#: vehicle with motor lag needs one more (:func:`enclosure_order`).
ENCLOSURE_ORDER = REMAINDER_ORDER + 2


def enclosure_order(vehicle: Any) -> int:
    """Jet order of the acceleration the enclosures need: ``ENCLOSURE_ORDER``, one more with motor
    lag (a command row holds ``f_i'``, so its third derivative holds the fourth of ``f_i``)."""
    return ENCLOSURE_ORDER + (1 if getattr(vehicle, "has_lag", False) else 0)


def slack_enclosure_outputs(acc: Vec, yaw: "Jet | float", vehicle: Any, vel: Vec | None = None) -> list[Any]:
    """What an enclosure of the physics over a cell returns, for any interval backend.

    ``acc`` are Jets of order :func:`enclosure_order` with
    :class:`~quadopt.physics.interval.Interval` coefficients holding the acceleration's Taylor
    coefficients at every time of the cell. Returns, as Intervals: the guarded quantities --
    thrust (with rotor drag the norm it is guarded through), cos(roll) and, with motor lag, the
    rotor forces f1..f4 -- then the
    ``REMAINDER_ORDER``-th derivative of every row of :func:`limit_slacks` (with the command rows
    under motor lag) and of the two :func:`monitor_slacks`. The guard keeps the squared norms (and
    the forces under a square root) >= SINGULAR_EPS^2 as intervals, so that no division by an
    interval holding 0 occurs; the results are enclosures only where the guarded quantities stay
    above it (the caller checks: every row needs the thrust and cos(roll), the command rows of
    rotor i also f_i). ``vel``: the velocity's jets, for a vehicle with rotor drag.
    """
    guard = lambda x: x.at_least(SINGULAR_EPS**2)  # noqa: E731  (an interval, never a point value)
    rb = rigid_body(acc, yaw, vehicle, guard=guard, vel=vel)
    lag = getattr(vehicle, "has_lag", False)
    commands = command_jets(rb.motors, vehicle.tau, guard=guard) if lag else None
    r = REMAINDER_ORDER
    # the guarded norm: the thrust itself, or with rotor drag |alpha| (the thrust adds z_b . D v)
    norm = rb.thrust.c[0] if vel is None else rb.thrust_square.c[0].at_least(SINGULAR_EPS**2).sqrt()
    guarded = [norm, rb.cos_roll.c[0]] + ([m.c[0] for m in rb.motors] if lag else [])
    rows = limit_slacks(rb, vehicle, commands) + monitor_slacks(rb)
    return guarded + [row.c[r] * math.factorial(r) for row in rows]


def enclose_slacks(acc_mid: np.ndarray, acc_rad: np.ndarray, yaw_mid: np.ndarray | None,
                   yaw_rad: np.ndarray | None, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Enclosures over cells in numpy interval arithmetic (the compiled kernel computes the same).

    Parameters
    ----------
    acc_mid, acc_rad : (T, 3 (K + 1)) or (T, 3 (K + 2)) arrays
        Centres and radii of intervals holding the position derivatives 2..K+2 over each of T
        cells (K = :func:`enclosure_order`), column ``3 k + i`` for derivative k + 2 of coordinate i;
        m/s^(k+2). For a vehicle with rotor drag, derivatives 1..K+2 (:func:`first_path_order`).
    yaw_mid, yaw_rad : (T, K + 1) arrays or None
        The same for the yaw's derivatives 0..K, rad/s^k; None for a yaw of 0.
    vehicle : Vehicle

    Returns
    -------
    lo, hi : (guarded + rows, T) arrays
        As :func:`slack_enclosure_outputs`: thrust, cos(roll)[, f1..f4], then slack derivatives.
    """
    from quadopt.physics.interval import Interval

    first = first_path_order(vehicle)
    k_max = acc_mid.shape[1] // 3 - 1 - (2 - first)  # enclosure_order(vehicle)
    vel, acc = path_jets(lambda c: Interval(acc_mid[:, c], acc_rad[:, c]), k_max, first)
    yaw: Jet | float = 0.0
    if yaw_mid is not None and yaw_rad is not None:
        yaw = Jet.from_derivatives([Interval(yaw_mid[:, k], yaw_rad[:, k]) for k in range(k_max + 1)])
    n = acc_mid.shape[0]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        out = slack_enclosure_outputs(acc, yaw, vehicle, vel)  # type: ignore[arg-type]
        lo = np.vstack([np.broadcast_to(o.lo, (n,)) for o in out])
        hi = np.vstack([np.broadcast_to(o.hi, (n,)) for o in out])
    return lo, hi
