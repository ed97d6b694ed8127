"""The repair's pure scalings: the largest scale of the oscillation (or tempo) the checker accepts,
by the one bracketing search on the checker's margin (:mod:`quadopt.optimisation._bracket`)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport
from quadopt.optimisation._bracket import Bracket, Checker, shrink
from quadopt.optimisation._coefficients import parseval_distance
from quadopt.optimisation._settings import RepairSettings
from quadopt.trajectories.fourier import FourierPrimitive

Found = tuple[float | None, FeasibilityReport | None]


def _largest_feasible(make: Callable[[float], FourierPrimitive], lo: float, hi: float, checker: Checker,
                      scan: int, xtol: float) -> Found:
    """The largest x in [lo, hi] with ``make(x)`` accepted by the checker, and the checker's report
    on it; (None, None) when no value tried passes.

    ``scan`` + 1 evenly spaced values are tried first and the largest accepted one brackets the
    boundary with its neighbour (with ``scan = 1`` the bracket is [lo, hi]); the bracket is then
    shrunk to a width of ``xtol`` max(1, |x|), its lower end accepted at every step.
    """
    grid = np.linspace(lo, hi, scan + 1)
    verdicts = [checker.verdict(make(float(x))) for x in grid]
    accepted = [i for i, v in enumerate(verdicts) if v[0]]
    if not accepted:
        return None, None
    i = accepted[-1]
    if i == grid.size - 1:
        return hi, verdicts[i][2]
    a, b = float(grid[i]), float(grid[i + 1])
    if verdicts[i][1] == 0.0:
        return a, verdicts[i][2]
    br = shrink(lambda x: checker.verdict(make(x)), Bracket(a, b, verdicts[i][1], verdicts[i + 1][1]),
                xtol=xtol * max(1.0, abs(b)))
    return br.lo, (verdicts[i][2] if br.info is None else br.info)


def _best_scale(intent: FourierPrimitive, checker: Checker, scan: bool, settings: RepairSettings) -> Found:
    """The largest scale c in [0, 1] of the oscillation that the checker accepts (scanning
    ``settings.scale_scan`` scales first when ``scan``), and the checker's report on it."""
    return _largest_feasible(intent.scaled, 0.0, 1.0, checker, settings.scale_scan if scan else 1,
                             settings.scale_xtol)


def _scaling_guard(intent: FourierPrimitive, checker: Checker, distance: float,
                   settings: RepairSettings) -> Found:
    """A certified scale of the oscillation nearer to the intent than ``distance`` (m), if one is
    found, and the checker's report on it.

    A scale c is at distance (1 - c) rms from the intent (Parseval, the centre kept), so only
    scales above c_eq = 1 - distance / rms can beat an answer at ``distance``. If c_eq passes the
    checker, the bracketing search on [c_eq, 1] finds a certified boundary scale there (the intent,
    scale 1, fails); if it fails, no scale in the first feasible interval [0, c1] of scales beats
    the answer (c_eq > c1), and None is returned: one checker call in the common case instead of a
    search over [0, 1].
    """
    rms = parseval_distance(intent, intent.scaled(0.0))
    c_eq = max(0.0, 1.0 - distance / rms if rms > 0 else 0.0)
    if _certainly_violated(intent.scaled(c_eq), checker, settings):
        return None, None  # the checker would reject c_eq (and the intent): one check saved
    return _largest_feasible(intent.scaled, c_eq, 1.0, checker, 1, settings.scale_xtol)


#: A sampled rotor slack below this, m/s^2, is a violation beyond rounding: the checker's margin,
#: the minimum over the whole interval, is at most the sampled one (the same physics, numpy jets).
SCREEN_TOL = 1e-9


def _certainly_violated(prim: FourierPrimitive, checker: Checker, settings: RepairSettings) -> bool:
    """Whether the rotor slacks on the refinement's grid (:func:`_grid_minima`, a few hundred
    samples, ~1 ms) already show a violation, so that the checker (~10 ms) would reject."""
    from quadopt.optimisation._refinement import _grid_minima

    lowest = _grid_minima(prim, checker.vehicle, checker.yaw, settings)[1]
    return bool(lowest < -SCREEN_TOL)  # NaN (an undefined attitude on the grid): the checker decides
