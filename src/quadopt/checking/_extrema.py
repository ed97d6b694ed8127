"""The smallest value of every row over one smooth piece: the proof on the grid
(:mod:`._enclosure`), the period of a periodic path, and Newton where a row turns."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from quadopt.checking import _compiled_proof
from quadopt.checking._enclosure import MAX_REFINE_POINTS, Effort, certify, plan, remainder_bounds
from quadopt.checking._grid import _adaptive_grid
from quadopt.checking._newton import polish_rows
from quadopt.checking._rows import margin_rows, margin_signals, proof_floors
from quadopt.limits import get_limits
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, FourierYaw
from quadopt.trajectories.protocols import Trajectory


def _piece_extrema(trajectory: Trajectory, vehicle: Vehicle, t0: float, t1: float, yaw: Any,
                   cells: int, signals: Any = None, envelope: Any = None, n_proven: int | None = None):
    """Smallest value and its time of every row (:class:`~._rows.MarginRows`, then the envelope's)
    over [t0, t1], certified lower bounds of all of them, whether the piece is resolved, and the
    effort. ``n_proven``: only rows 0..n_proven-1 are refined and proven (the rest closed at once,
    sampled only). Raises NoDerivativeBound for a path or yaw that cannot be enclosed."""
    signals = signals or margin_signals
    how = plan(trajectory, yaw, vehicle, t0, t1, envelope)
    # the compiled grid, proof and polish where they serve the piece (the same algorithms)
    compiled = (_compiled_proof.prepare(trajectory, yaw, vehicle, how, margin_rows(vehicle).size)
                if signals is margin_signals else None)
    if compiled is not None:
        t, sig, resolved = compiled.grid(t0, t1, cells)
    else:
        t, sig, resolved = _adaptive_grid(trajectory, vehicle, t0, t1, yaw, cells, signals)
    rows = sig[0].shape[0]
    floors = proof_floors(margin_rows(vehicle), rows)
    if n_proven is not None:
        floors[n_proven:] = -np.inf  # every cell of these rows is closed as it comes
    if vehicle.has_lag:
        _exempt_undefined_commands(floors, sig[0])
    if not resolved:
        # not certifiable whatever the proof finds (too fast, or the attitude undefined at a
        # sample): report the samples, prove nothing
        idx = np.argmin(sig[0], axis=1)
        return (sig[0][np.arange(idx.size), idx], t[idx], np.full(rows, -np.inf), resolved,
                Effort(samples=t.size, cells=t.size - 1))

    def evaluate(times: np.ndarray) -> list:
        return signals(trajectory, vehicle, times, yaw, order=4)

    def enclose(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return remainder_bounds(trajectory, yaw, vehicle, t0, t1, lo, hi, how)

    budget = max(MAX_REFINE_POINTS, get_limits().check_samples)

    def prove(times: np.ndarray, values: list):
        # the compiled loop where it serves the piece (the same algorithm), else numpy's
        if compiled is not None:
            return compiled.certify(times, values, budget, floors)
        return certify(evaluate, enclose, times, values, rows, budget, floors)

    period = _joint_period(trajectory, yaw)
    if period is not None and t1 - t0 > period:
        # the slacks repeat with the period: a proof over one covers the whole interval (the grid
        # over all of it has already given its true values)
        end = np.array([t0 + period])
        sel = t < end[0]
        tail = evaluate(end)
        one = [np.concatenate([x[:, sel], y], axis=1) for x, y in zip(sig, tail)]
        best_v, best_t, lower, proven, effort = prove(np.r_[t[sel], end], one)
        idx = np.argmin(sig[0], axis=1)
        grid_v = sig[0][np.arange(idx.size), idx]
        better = grid_v < best_v
        best_v[better], best_t[better] = grid_v[better], t[idx][better]
        effort.samples += int(np.count_nonzero(~sel))
    else:
        best_v, best_t, lower, proven, effort = prove(t, sig)
    # Newton where each row turns: the located minima to rounding
    polished = range(rows if n_proven is None else n_proven)
    if compiled is not None:
        compiled.polish(t, sig, polished, best_v, best_t, effort, t0, t1)
    else:
        polish_rows(evaluate, t, sig, polished, best_v, best_t, effort, t0, t1)
    if not proven:
        raise _NotProven(best_v, best_t, lower, effort)
    return best_v, best_t, lower, resolved, effort


def _exempt_undefined_commands(floors: np.ndarray, values: np.ndarray) -> None:
    """No tightening of the command rows of a rotor whose force the grid finds below f_min.

    The command rows hold ``r_i = sqrt(f_i)`` (:func:`quadopt.physics.command_jets`), whose
    derivatives have no bound as f_i falls to 0 (and which the guard holds constant below): their
    enclosures there never close, and the proof would refine to its budget and leave an infeasible
    path "not certified". A sample below f_min already proves the path infeasible (eq. 12), so those
    rows' proven lower bounds are left as loose as their first enclosure gives (still rigorous);
    every other row is proven as before. Rows 10..17 are the lag's (MarginRows)."""
    for rotor in range(4):
        if np.min(values[3 + 2 * rotor]) < 0:
            floors[10 + 2 * rotor:12 + 2 * rotor] = -np.inf


def _joint_period(trajectory: Any, yaw: Any) -> float | None:
    """The period after which a Fourier primitive and its yaw both repeat, s, or None."""
    if not isinstance(trajectory, FourierPrimitive):
        return None
    if yaw.constant is not None:
        return trajectory.period
    if isinstance(yaw, FourierYaw):
        ratio = Fraction(yaw.omega) / Fraction(trajectory.omega)  # exact, as the doubles stand
        if ratio.denominator == 1:  # the yaw repeats a whole number of times per period
            return trajectory.period
    return None


class _NotProven(Exception):
    """The grid resolved the piece but the proof did not close (budget or floating point)."""
