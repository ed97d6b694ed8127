"""The feasibility check: collective thrust (eq. 18) and single rotors (eq. 12) over the whole interval.

A sampled test can pass a path whose rotor forces cross a limit between two samples. The checker
therefore proves a lower bound of every margin over the whole interval: a grid
(``BASE_SAMPLES_PER_FEATURE`` per shortest time scale of the path), split where a cubic Hermite
interpolant misses the midpoint (so narrow spikes are resolved), gives every margin with two exact
derivatives from the jets at its times; :mod:`._enclosure` turns each cell into a rigorous lower
bound (Taylor's theorem with a remainder enclosed by interval arithmetic on the same physics) and
refines every cell that does not yet prove its bound, with no cap on their number. The reported
margins are values of the true functions at the located minima; ``BoundMargin.lower`` is the
proven bound, within ``CERT_TOL`` (1e-9 m/s^2) of it -- for the thrust, the rotor forces, the
motor-lag command rows and (``EnvelopeMargin.lower``) every envelope limit; the singularity
monitors are proven too (docs/proof.md).

The parts: :mod:`._report` (the report types), :mod:`._rows` (the slack rows, the monitors and
what their minima mean), :mod:`._grid` (pieces and the adaptive grid), :mod:`._extrema` (the
proof and Newton on one piece), :mod:`._enclosure` (the proof itself).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from quadopt.checking._enclosure import MAX_LEVELS, MAX_REFINE_POINTS, Effort, NoDerivativeBound
from quadopt.checking._envelope import Envelope, envelope_margins
from quadopt.checking._extrema import _NotProven, _piece_extrema
from quadopt.checking._grid import (
    BASE_SAMPLES_PER_FEATURE,
    MIN_CELLS,
    _grid_only,
    _pieces,
    _resolvable,
    _unresolved,
)
from quadopt.checking._report import BoundMargin, CheckEffort, FeasibilityReport
from quadopt.checking._rows import (
    MarginRows,
    _bounds,
    _singular,
    _with_envelope,
    margin_rows,
    margin_signals,
)
from quadopt.errors import InvalidInput
from quadopt.limits import get_limits, within_limit
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import as_yaw
from quadopt.trajectories.protocols import Trajectory, is_trajectory

__all__ = ["BASE_SAMPLES_PER_FEATURE", "BoundMargin", "CheckEffort", "FeasibilityReport", "MarginRows",
           "check", "check_thrust", "margin_rows", "margin_signals"]

#: The collective thrust's rows (max, min: eq. 18) come first in every row layout.
THRUST_ROWS = 2


def check(trajectory: Trajectory, vehicle: Vehicle, yaw: Any = 0.0, *,
          samples_per_feature: int = BASE_SAMPLES_PER_FEATURE,
          envelope: Envelope | None = None, margin: float | None = None) -> FeasibilityReport:
    """Can ``vehicle`` fly ``trajectory``? Proven over the whole interval.

    Parameters
    ----------
    trajectory : Trajectory
        A :class:`~quadopt.FourierPrimitive` or any path with exact derivatives and a
        ``derivative_bound`` (without one nothing is proven: the verdict is "not certified").
    vehicle : Vehicle or str
        A vehicle or a preset name (``"fma2011"``).
    yaw : float or FourierYaw
        Yaw, rad; constant (the paper's alpha = 0) or a Fourier series (its convention is the
        vehicle's ``yaw_convention``).
    samples_per_feature : int
        Base grid density per shortest time scale of the path (and of the yaw), before the
        midpoint test and adaptive splitting.
    envelope : Envelope, optional
        Speed, acceleration, tilt, body-rate, yaw-rate, altitude and arena limits
        (:class:`~quadopt.checking.Envelope`), certified as extra margin rows on the same grid
        and refinement as the rotor limits.
    margin : float, optional
        A reserve for feedback, m/s^2 per rotor: the limits are those of
        ``vehicle.with_margin(margin)``.

    Returns
    -------
    FeasibilityReport

    Raises
    ------
    InvalidInput
        For an interval (of the path or of one of its pieces) that floating point cannot resolve
        (``t0 + duration == t0``, or fewer than ``RESOLUTION_ULPS`` doubles across it), or an
        infinite or zero time scale.

    Notes
    -----
    Bounds: collective thrust, eq. (18), ``4 f_min <= ||s_ddot + g e3|| <= 4 f_max``; rotors,
    eq. (12), ``f_min <= f_i <= f_max`` with the f_i from the nominal inputs (eqs. 7-11); for a
    vehicle with motor lag (``tau > 0``) the motor commands,
    ``sqrt(f_i f_min) <= f_i + (tau/2) f_i' <= sqrt(f_i f_max)``
    (:func:`quadopt.physics.command_jets`).
    Every margin's minimum over the interval is proven to within ``CERT_TOL`` (see
    :mod:`quadopt.checking._enclosure`): ``BoundMargin.lower`` and ``EnvelopeMargin.lower`` are
    rigorous lower bounds, and the free-fall and attitude monitors behind ``singular`` are proven.
    """
    return _check(trajectory, vehicle, yaw, samples_per_feature, envelope, margin)


def check_thrust(trajectory: Trajectory, vehicle: Vehicle, yaw: Any = 0.0) -> FeasibilityReport:
    """Eq. (18) alone, proven as :func:`check` proves it; the rotor rows are not examined.

    For the optimisers' thrust boundaries (``Limit.THRUST``): the two thrust rows are refined and
    proven as in :func:`check`, to the same tolerance (their cells are split where theirs are
    open, not where the rotors' are, so the points and the last digits of ``margin`` and
    ``lower`` may differ), so ``thrust_feasible`` is :func:`check`'s. Every other row is only
    sampled on the grid: its ``lower`` is -inf, and ``feasible`` and ``motors_feasible`` are
    False (not examined), so that no verdict on the rotors can be read from this report. A vehicle
    with motor lag is checked without it (eq. 18 does not hold tau), so its report has no command
    rows and the lag's longer jets are not computed.
    """
    vehicle = as_vehicle(vehicle)
    if vehicle.has_lag:  # the thrust rows do not hold tau: the lag-free kernels give them exactly
        vehicle = vehicle.replace(tau=0.0)
    return _check(trajectory, vehicle, yaw, BASE_SAMPLES_PER_FEATURE, None, None, thrust_only=True)


def _check(trajectory: Any, vehicle: Any, yaw: Any, samples_per_feature: Any, envelope: Any,
           margin: Any, thrust_only: bool = False) -> FeasibilityReport:
    vehicle = as_vehicle(vehicle)
    if margin is not None:
        vehicle = vehicle.with_margin(margin)
    yaw = as_yaw(yaw)
    signals, n_env = _validated(trajectory, samples_per_feature, envelope)
    rows = margin_rows(vehicle)
    best_v, best_t, lower, effort, unresolved = _search(trajectory, vehicle, yaw, rows.size + n_env,
                                                        samples_per_feature, signals, envelope,
                                                        thrust_only)
    if thrust_only:  # sampled only: nothing is proven of them
        lower[THRUST_ROWS:] = -np.inf
    bounds = _bounds(trajectory, vehicle, yaw, rows, best_v, best_t, lower)
    singular = _singular(vehicle, rows, best_v, best_t)
    if singular is None and unresolved is not None:
        singular = unresolved
    thrust_ok = bounds[0].ok and bounds[1].ok
    # where the attitude is undefined, so are the body rates and the rotor forces
    motors_ok = all(b.ok for b in bounds[2:]) and singular is None and not thrust_only
    env = (envelope_margins(envelope, best_v[rows.size:], best_t[rows.size:], lower[rows.size:])
           if n_env else ())
    return FeasibilityReport(
        feasible=bool(thrust_ok and motors_ok and singular is None and all(m.ok for m in env)),
        thrust_feasible=bool(thrust_ok), motors_feasible=bool(motors_ok), bounds=tuple(bounds),
        singular=singular, t0=float(trajectory.t0),
        t_end=float(trajectory.t0 + trajectory.duration), vehicle=vehicle.name, envelope=env,
        effort=effort)


def _search(trajectory: Trajectory, vehicle: Vehicle, yaw: Any, n_rows: int, samples_per_feature: int,
            signals: Any, envelope: Any = None, thrust_only: bool = False):
    """Over every smooth piece: the smallest value of each row and its time, the proven lower
    bound of every row, the effort, and why the path is not certified (None when it is)."""
    best_v = np.full(n_rows, np.inf)
    best_t = np.full(n_rows, float(trajectory.t0))
    lower = np.full(n_rows, np.inf)
    effort = CheckEffort()
    unresolved: str | None = None
    for piece, a, b, scale in _resolved_pieces(trajectory, yaw):
        v, t, low, eff, why = _piece_result(piece, vehicle, a, b, yaw, scale, samples_per_feature,
                                            signals, envelope, thrust_only)
        effort = effort.plus(eff)
        unresolved = unresolved or why
        v = np.where(np.isnan(v), -np.inf, v)  # never report a NaN as a margin
        better = v < best_v
        best_v[better], best_t[better] = v[better], t[better]
        lower = np.minimum(lower, np.where(np.isnan(low), -np.inf, low))
    return best_v, best_t, lower, effort, unresolved


def _validated(trajectory: Any, samples_per_feature: Any, envelope: Any) -> tuple[Any, int]:
    """Refuse bad arguments of :func:`check`; the row function (with the envelope's rows below the
    bounds' when one is given) and the number of envelope rows."""
    if not isinstance(samples_per_feature, (int, np.integer)) or samples_per_feature < 2:
        raise InvalidInput("samples_per_feature", samples_per_feature, "an integer >= 2")
    if not is_trajectory(trajectory):
        raise InvalidInput("trajectory", trajectory, "a path with t0, duration, time_scale, "
                           "breakpoints and derivatives(t, max_order), e.g. a quadopt.FourierPrimitive")
    n_harmonics = getattr(trajectory, "n_harmonics", None)
    if isinstance(n_harmonics, int):  # memory grows as N^2 (quadopt.limits)
        within_limit("trajectory.a", n_harmonics, "check_harmonics")
    if envelope is not None and not isinstance(envelope, Envelope):
        raise InvalidInput("envelope", envelope, "a quadopt.checking.Envelope or None")
    if envelope is not None and not envelope.empty:
        return functools.partial(_with_envelope, envelope), len(envelope.limits())
    return margin_signals, 0


def _resolved_pieces(trajectory: Trajectory, yaw: Any) -> list[tuple[Trajectory, float, float, float]]:
    """The smooth pieces (piece, a, b, shortest time scale of path and yaw there), every interval
    refused unless floating point resolves it."""
    _resolvable("trajectory", trajectory.t0, trajectory.t0 + trajectory.duration, 1.0)
    pieces = []
    for i, (piece, a, b) in enumerate(_pieces(trajectory)):
        # a piecewise yaw (a show) may say how fast it changes on this piece alone
        yaw_scale = yaw.time_scale_between(a, b)
        scale = min(piece.time_scale, yaw_scale)
        _resolvable(f"trajectory.pieces[{i}]" if piece is not trajectory else "trajectory", a, b,
                    float(piece.time_scale))
        pieces.append((piece, a, b, scale))
    return pieces


def _piece_result(piece: Trajectory, vehicle: Vehicle, a: float, b: float, yaw: Any, scale: float,
                  samples_per_feature: int, signals: Any, envelope: Any = None, thrust_only: bool = False):
    """One piece's smallest values, their times, the proven lower bounds, the effort, and why the
    piece is not certified (None when it is)."""
    cap = get_limits().check_samples
    cells = max(MIN_CELLS, int(min(math.ceil((b - a) / scale * samples_per_feature), cap)))
    why = None
    try:
        v, t, low, resolved, eff = _piece_extrema(piece, vehicle, a, b, yaw, cells, signals, envelope,
                                                  THRUST_ROWS if thrust_only else None)
    except _NotProven as e:
        v, t, low, eff = e.args
        resolved = True
        why = (f"not certified on t = [{a:.3f}, {b:.3f}] s: the proof did not close within "
               f"{max(MAX_REFINE_POINTS, get_limits().check_samples)} samples or {MAX_LEVELS} levels "
               f"of refinement (or floating point cannot split its cells further); raise the samples "
               f"with quadopt.set_limits(check_samples=...) or QUADOPT_CHECK_SAMPLES")
    except NoDerivativeBound as e:
        v, t, resolved = _grid_only(piece, vehicle, a, b, yaw, cells, signals)
        low, eff = np.full(v.size, -np.inf), Effort()
        why = (f"not certified: the {e} on t = [{a:.3f}, {b:.3f}] s gives no "
               f"derivative_bound, so no proof covers the times between samples")
    if not resolved and why is None:
        why = _unresolved(a, b, scale, cells)
    return v, t, low, eff, why
