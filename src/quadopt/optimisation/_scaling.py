"""The repair's pure scaling: the largest scale of the oscillation (or tempo) the checker accepts."""

from __future__ import annotations

from typing import Any

import numpy as np

from quadopt.checking._feasibility import check
from quadopt.optimisation._coefficients import parseval_distance
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

#: Scales scanned (evenly in [0, 1)) before the boundary of the pure scaling is refined: a
#: feasible pocket narrower than 1/SCALE_SCAN between two infeasible grid scales is not found.
SCALE_SCAN = 16
#: Bisection (Brent) tolerance on the scale of the oscillation, relative.
SCALE_XTOL = 1e-10


def _margin_of(p: FourierPrimitive, veh: Vehicle, yaw: Any) -> float:
    """The checker's certified margin, m/s^2; -1 where the attitude is undefined (singular)."""
    rep = check(p, veh, yaw)
    return rep.margin if rep.singular is None else -1.0


def _largest_feasible(make, lo: float, hi: float, veh: Vehicle, yaw: Any,
                      scan: int) -> tuple[float | None, int]:
    """The largest x in [lo, hi] with ``make(x)`` accepted by the checker, and the number of checker
    calls. ``scan`` + 1 evenly spaced values are tried first and the largest feasible one brackets
    the boundary (with ``scan = 1`` the bracket is [lo, hi]); then Brent's method on the certified
    margin, stepping back until the checker accepts. None when no value tried passes."""
    from scipy.optimize import brentq

    calls = 0

    def f(x: float) -> float:
        nonlocal calls
        calls += 1
        return _margin_of(make(x), veh, yaw)

    grid = np.linspace(lo, hi, scan + 1)
    margins = np.array([f(float(x)) for x in grid])
    ok = np.flatnonzero(margins >= 0)
    if ok.size == 0:
        return None, calls
    i = int(ok[-1])
    if i == grid.size - 1:
        return hi, calls
    a, b = float(grid[i]), float(grid[i + 1])
    if margins[i] == 0.0:
        return a, calls
    x = brentq(f, a, b, xtol=SCALE_XTOL * max(1.0, abs(b)), rtol=4 * np.finfo(float).eps)
    step = SCALE_XTOL * max(1.0, abs(b))
    for _ in range(60):  # Brent's answer may sit a hair on the infeasible side
        if f(x) >= 0:
            return x, calls
        x = max(a, x - step)
    return a, calls


def _best_scale(intent: FourierPrimitive, veh: Vehicle, yaw: Any, scan: bool) -> tuple[float | None, int]:
    """The largest scale c in [0, 1] of the oscillation that the checker accepts (scanning
    :data:`SCALE_SCAN` scales first when ``scan``), and the number of checker calls."""
    return _largest_feasible(intent.scaled, 0.0, 1.0, veh, yaw, SCALE_SCAN if scan else 1)


def _scaling_guard(intent: FourierPrimitive, veh: Vehicle, yaw: Any,
                   distance: float) -> tuple[float | None, int]:
    """A certified scale of the oscillation nearer to the intent than ``distance`` (m), if one is
    found, and the number of checker calls.

    A scale c is at distance (1 - c) rms from the intent (Parseval, the centre kept), so only
    scales above c_eq = 1 - distance / rms can beat an answer at ``distance``. If c_eq passes the
    checker, Brent's method on [c_eq, 1] finds a certified boundary scale there (the intent, scale
    1, fails); if it fails, no scale in the first feasible interval [0, c1] of scales beats the
    answer (c_eq > c1), and None is returned: one checker call in the common case instead of a
    search over [0, 1].
    """
    rms = parseval_distance(intent, intent.scaled(0.0))
    c_eq = 1.0 - distance / rms if rms > 0 else 0.0
    return _largest_feasible(intent.scaled, max(0.0, c_eq), 1.0, veh, yaw, 1)

