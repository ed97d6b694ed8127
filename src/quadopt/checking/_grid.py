"""The checker's grid: the smooth pieces of a path, the intervals floating point can resolve, and
sample times refined where a cubic Hermite interpolant misses the midpoint."""

from __future__ import annotations

import math
from typing import Any, Iterable

import numpy as np

from quadopt.checking._rows import GRID_ORDER, margin_signals
from quadopt.errors import InvalidInput
from quadopt.limits import Limits, get_limits
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.protocols import RESOLUTION_ULPS, Trajectory, resolvable

#: Minimum number of grid cells per smooth piece of a path (before adaptive splitting).
MIN_CELLS = 32
#: Base grid density per shortest time scale of the path; every cell is then tested at its
#: midpoint (so the effective density is twice this) and split where it must be.
BASE_SAMPLES_PER_FEATURE = 32
#: A cell whose cubic Hermite interpolant misses a signal at the midpoint by more than
#: HERMITE_ATOL + HERMITE_RTOL |value| (m/s^2) is split; repeated at most MAX_SPLITS times.
HERMITE_ATOL = 1e-4
HERMITE_RTOL = 1e-4
MAX_SPLITS = 48
#: At most this many samples per smooth piece (the default; the limit in force is
#: ``quadopt.get_limits().check_samples``, which a user can raise): a path that needs more is
#: reported as not certified (and so not feasible), never a crash or an exhausted memory.
MAX_SAMPLES = Limits().check_samples


def _adaptive_grid(trajectory: Trajectory, vehicle: Vehicle, t0: float, t1: float, yaw: Any,
                   cells: int, signals: Any = None):
    """Sample times with signal values and their first two derivatives, refined where a cubic
    Hermite interpolant of a cell does not predict the signals at its midpoint.

    Narrow features (a near-singular attitude makes rotor forces spike) are thereby resolved
    before the proof starts: a cell is split until its midpoint agrees with the interpolant to
    ``HERMITE_ATOL + HERMITE_RTOL |value|`` in every signal. This only places the grid well; what
    is certified rests on :mod:`._enclosure`.
    """
    max_samples = get_limits().check_samples
    cells = min(cells, max_samples // 2)
    resolved = True
    # every signals function of the checker starts with margin_signals' rows (MarginRows; an
    # envelope's rows come below them), so rows 10..17 are the lag's command rows
    lag_rows = vehicle.has_lag
    signals = signals or margin_signals
    t, times = grid_times(t0, t1, cells, max_samples)
    first = signals(trajectory, vehicle, times, yaw, order=GRID_ORDER)
    p, d, c = (x[:, :t.size] for x in first)
    pending = [x[:, t.size:] for x in first] if times.size > t.size else None
    ts, ps, ds, cs = [t], [p], [d], [c]
    total = t.size
    lo, hi = t[:-1], t[1:]
    p0, p1, d0, d1 = p[:, :-1], p[:, 1:], d[:, :-1], d[:, 1:]
    for split in range(MAX_SPLITS + 1):
        if split == MAX_SPLITS or total + lo.size > max_samples:
            resolved = False
            break
        total += lo.size
        mid = 0.5 * (lo + hi)
        if split == 0 and pending is not None:  # evaluated with the grid, in one call
            pm, dm, cm = pending
        else:
            pm, dm, cm = signals(trajectory, vehicle, mid, yaw, order=GRID_ORDER)
        ts.append(mid)
        ps.append(pm)
        ds.append(dm)
        cs.append(cm)
        h = hi - lo
        predicted = 0.5 * (p0 + p1) + (d0 - d1) * (h / 8.0)
        miss = np.abs(predicted - pm) > HERMITE_ATOL + HERMITE_RTOL * np.abs(pm)
        if lag_rows:
            _drop_undefined_commands(miss, p0, p1, pm)
        bad = np.any(miss, axis=0)
        if not np.any(bad):
            break
        lo = np.concatenate([lo[bad], mid[bad]])
        hi = np.concatenate([mid[bad], hi[bad]])
        p0 = np.concatenate([p0[:, bad], pm[:, bad]], axis=1)
        p1 = np.concatenate([pm[:, bad], p1[:, bad]], axis=1)
        d0 = np.concatenate([d0[:, bad], dm[:, bad]], axis=1)
        d1 = np.concatenate([dm[:, bad], d1[:, bad]], axis=1)
    t = np.concatenate(ts)
    order = np.argsort(t, kind="stable")
    sig = [np.concatenate(x, axis=1)[:, order] for x in (ps, ds, cs)]
    return t[order], sig, resolved


def _drop_undefined_commands(miss: np.ndarray, p0: np.ndarray, p1: np.ndarray, pm: np.ndarray) -> None:
    """No split for the command rows of a rotor in a cell where its force is below f_min.

    The command rows hold ``r_i = sqrt(f_i)`` (:func:`quadopt.physics.command_jets`), whose
    derivative grows without bound as f_i falls to 0 and which the guard holds constant below it:
    no interpolant agrees there, and the grid would split to its sample limit and leave the piece
    unresolved. A sample below f_min at an end or at the midpoint of the cell is already a
    violation of eq. (12), so the path is infeasible whatever the command rows do there: nothing
    certified rests on those cells (every sample is still evaluated and reported)."""
    for rotor in range(4):
        low = (p0[3 + 2 * rotor] < 0) | (p1[3 + 2 * rotor] < 0) | (pm[3 + 2 * rotor] < 0)
        if np.any(low):
            miss[10 + 2 * rotor:12 + 2 * rotor, low] = False


def grid_times(t0: float, t1: float, cells: int, max_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The base grid of ``cells`` cells over [t0, t1] and the times evaluated first: the grid and
    its midpoints side by side (one kernel call), or the grid alone when the midpoints would
    exceed ``max_samples`` (then the piece is not resolved). What ``check_many`` batches."""
    t = np.linspace(t0, t1, cells + 1)
    if 2 * cells + 1 > max_samples:
        return t, t
    return t, np.concatenate([t, 0.5 * (t[:-1] + t[1:])])


def _grid_only(trajectory: Trajectory, vehicle: Vehicle, t0: float, t1: float, yaw: Any, cells: int,
               signals: Any = None):
    """Smallest sampled value of each row (no proof: for a path without a derivative bound)."""
    t, sig, resolved = _adaptive_grid(trajectory, vehicle, t0, t1, yaw, cells, signals)
    idx = np.argmin(sig[0], axis=1)
    return sig[0][np.arange(idx.size), idx], t[idx], resolved


def _pieces(trajectory: Trajectory) -> Iterable[tuple[Trajectory, float, float]]:
    pieces = trajectory.pieces()
    if len(pieces) > 1 or pieces[0] is not trajectory:
        for piece in pieces:
            yield piece, piece.t0, piece.t0 + piece.duration
        return
    cuts = [trajectory.t0, *sorted(trajectory.breakpoints), trajectory.t0 + trajectory.duration]
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b > a:
            yield trajectory, a, b


def _unresolved(a: float, b: float, scale: float, cells: int) -> str:
    """Why [a, b] is not certified: which limit was hit, and how to raise it."""
    limit = get_limits().check_samples
    how = ("raise it with quadopt.set_limits(check_samples=...) or the environment variable "
           "QUADOPT_CHECK_SAMPLES")
    where = f"not certified on t = [{a:.3f}, {b:.3f}] s: "
    if 2 * cells > limit:  # the base grid alone (cells and their midpoints) fills the budget
        return (where + f"the interval is {(b - a) / scale:.4g} of the path's shortest time scale long "
                f"({cells} base cells and their midpoints), beyond the checker's limit of {limit} samples "
                f"per smooth piece (Limits.check_samples); check one period of a periodic path, or {how}")
    return (where + f"the rotor forces change faster than {limit} samples per smooth piece resolve "
            f"there (Limits.check_samples; {how}), or than {MAX_SPLITS} halvings of a cell do")


def _resolvable(field: str, a: float, b: float, scale: float) -> None:
    """Refuse an interval that floating point cannot sample: nothing checked is never "feasible"."""
    a, b = float(a), float(b)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise InvalidInput(field, (a, b), "a finite interval [t0, t0 + duration], s")
    spacing = float(np.spacing(max(abs(a), abs(b))))
    if not resolvable(a, b - a):
        raise InvalidInput(field, (a, b), f"an interval floating point resolves: t0 + duration - t0 = "
                           f"{b - a:.3g} s at t0 = {a:.6g} s, at least {RESOLUTION_ULPS} times the "
                           f"spacing of doubles there ({spacing:.3g} s)")
    if not (0 < scale < math.inf):  # an infinite period, or a path that never changes its character
        raise InvalidInput(field + ".time_scale", scale, "a finite time scale > 0, s")
