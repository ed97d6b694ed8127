"""The checker's rows: the slack of every bound (eqs. 12, 18, the motor commands) and the two
singularity monitors, their derivatives at given times, and what the smallest of each means."""

from __future__ import annotations

import contextvars
import dataclasses
import math
from typing import Any

import numpy as np

from quadopt.checking._envelope import Envelope, envelope_rows
from quadopt.checking._report import BoundMargin
from quadopt.physics._kernel import Layout
from quadopt.physics.signals import limit_rows, signals
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.protocols import Trajectory

#: A point is singular (attitude undefined) where thrust (m/s^2) or cos(roll) falls below this:
#: roll within 0.006 degrees of 90, or a thrust of 1e-4 m/s^2, is free fall or gimbal lock.
SINGULAR_LIMIT = 1e-4

_QUANTITIES = ("thrust", "rotor 1", "rotor 2", "rotor 3", "rotor 4")
#: The proof needs a singularity monitor's minimum only where it comes near its limit: a cell whose
#: proven bound of the squared monitor reaches this is closed (twice the limit, squared).
MONITOR_FLOOR = (2 * SINGULAR_LIMIT) ** 2
#: The jet order at which ``_adaptive_grid`` evaluates its grid (what ``check_many`` batches).
GRID_ORDER = 4
#: Margin rows already evaluated by :func:`quadopt.checking.check_many` for the check in progress,
#: keyed by (id(piece), id(yaw), order, number of times) -> [(times, rows), ...]; None otherwise.
_PRECOMPUTED: contextvars.ContextVar[dict | None] = contextvars.ContextVar("_PRECOMPUTED", default=None)


@dataclasses.dataclass(frozen=True)
class MarginRows:
    """The rows of :func:`margin_signals` for a vehicle: the bounds first, in the report's order
    (thrust max, min; rotor 1..4 max, min; with motor lag rotor 1..4 command max, min), then the
    two singularity monitors (squared thrust, squared attitude monitor)."""

    lag: bool

    @property
    def n_bounds(self) -> int:
        return 18 if self.lag else 10

    @property
    def thrust_monitor(self) -> int:
        return self.n_bounds

    @property
    def attitude_monitor(self) -> int:
        return self.n_bounds + 1

    @property
    def size(self) -> int:
        return self.n_bounds + 2

    def bound(self, row: int) -> tuple[str, str, str]:
        """(quantity, "max"/"min", kind) of a bound row; kind is "thrust", "force" or "command"."""
        side = "max" if row % 2 == 0 else "min"
        if row < 2:
            return "thrust", side, "thrust"
        if row < 10:
            return f"rotor {(row - 2) // 2 + 1}", side, "force"
        return f"rotor {(row - 10) // 2 + 1} command", side, "command"


def margin_rows(vehicle: Vehicle) -> MarginRows:
    return MarginRows(vehicle.has_lag)


def proof_floors(layout: MarginRows, n_rows: int) -> np.ndarray:
    """Per row, the value a proven cell bound may stop at (see
    :func:`quadopt.checking._enclosure.certify`): +inf for the bounds and the envelope (their
    minima are reported, to CERT_TOL), ``MONITOR_FLOOR`` for the two singularity monitors."""
    floors = np.full(n_rows, np.inf)
    floors[[layout.thrust_monitor, layout.attitude_monitor]] = MONITOR_FLOOR
    return floors


def margin_signals(trajectory: Trajectory, vehicle: Vehicle, t: np.ndarray, yaw: Any, order: int):
    """The checker's margins at times ``t`` and their time derivatives: what every verdict is made of.

    Parameters
    ----------
    trajectory, vehicle, yaw
        As for :func:`check` (``yaw`` already through :func:`quadopt.primitive.as_yaw`).
    t : (T,) array, s
    order : int, 2..4
        Jet order K: the result holds the margins and their derivatives up to order K - 2.

    Returns
    -------
    list of (R, T) arrays, m/s^2 (and per s^k)
        The rows of :class:`MarginRows`: the slack of each bound (thrust max, min, rotor 1 max,
        min, ..., and with motor lag the command limits ``sqrt(f_max) r_i - u_i`` and
        ``u_i - sqrt(f_min) r_i``, see :func:`quadopt.physics.command_jets`), then the squared
        thrust and the squared attitude monitor. Computed by :func:`quadopt.physics.signals`
        (the compiled evaluator of the same physics when available, the numpy jets otherwise).
    """
    n = t.size
    pre = _PRECOMPUTED.get()
    if pre:
        hits = pre.get((id(trajectory), id(yaw), order, n))
        for i, (times, rows) in enumerate(hits or ()):
            if np.array_equal(times, t):
                del hits[i]  # each batched evaluation serves one request
                return rows
    compiled = limit_rows(trajectory, vehicle, t, yaw, order)  # the kernel writes the rows itself
    if compiled is not None:
        return list(compiled)
    return _slack_rows(signals(trajectory, vehicle, t, yaw, order), vehicle, order)


def _slack_rows(sig: Any, vehicle: Vehicle, order: int) -> list[np.ndarray]:
    """The rows of :func:`margin_signals` from the signals (:class:`quadopt.physics.Signals`):
    elementwise, so a batch of many paths gives each path the values it gets alone."""
    data = sig.data[:order - 1]  # (K - 1, width, n)
    layout = margin_rows(vehicle)
    nb, k = layout.n_bounds, order - 1
    out = np.empty((k, layout.size, data.shape[2]))
    # thrust and rotor rows: limit - x for "max", x - limit for "min" (x + (-limit): the same
    # double), the derivatives -x' and x'; one gather for every level
    columns, signs, offsets = _force_rows(vehicle)
    np.multiply(data[:, columns], signs[None, :, None], out=out[:, :10])
    out[0, :10] += offsets[:, None]
    if layout.lag:
        u, r = data[:, Layout.commands], data[:, Layout.roots]
        out[:, 10:18:2] = math.sqrt(vehicle.f_max) * r - u
        out[:, 11:18:2] = u - math.sqrt(vehicle.f_min) * r
    # The monitors are squared: |s_ddot + g e3| and cos(roll) are norms with a kink where the
    # vector passes through zero, their squares are smooth, so Newton converges onto a zero.
    x = data[:, _MONITOR_COLUMNS]  # (K - 1, 2, n): thrust, cos(roll)
    out[0, nb:nb + 2] = x[0] * x[0]
    if order > 2:
        out[1, nb:nb + 2] = 2 * x[0] * x[1]
    if order > 3:
        out[2, nb:nb + 2] = 2 * (x[1] * x[1] + x[0] * x[2])
    return list(out)


#: The signal column of each thrust and rotor row (thrust max, min; rotor 1 max, min; ...).
_FORCE_COLUMNS = np.array([Layout.thrust] * 2 + [c for c in range(Layout.motors.start, Layout.motors.stop)
                                                 for _ in range(2)])
_FORCE_SIGNS = np.array([-1.0, 1.0] * 5)
_MONITOR_COLUMNS = np.array([Layout.thrust, Layout.cos_roll])


def _force_rows(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Columns, signs and level-0 offsets of the ten thrust and rotor rows."""
    offsets = np.array([vehicle.thrust_max, -vehicle.thrust_min] + [vehicle.f_max, -vehicle.f_min] * 4)
    return _FORCE_COLUMNS, _FORCE_SIGNS, offsets


def _with_envelope(envelope: Envelope, trajectory: Trajectory, vehicle: Vehicle, t: np.ndarray,
                   yaw: Any, order: int) -> list[np.ndarray]:
    """The checker's rows and the envelope's below them, derivative by derivative."""
    return [np.vstack([a, b]) for a, b in zip(margin_signals(trajectory, vehicle, t, yaw, order),
                                              envelope_rows(trajectory, vehicle, t, yaw, order,
                                                            envelope))]


def _bounds(trajectory: Trajectory, vehicle: Vehicle, yaw: Any, rows: MarginRows,
            best_v: np.ndarray, best_t: np.ndarray, lower: np.ndarray | None = None) -> list[BoundMargin]:
    """The report's bounds from the smallest slack of each row and its time; ``lower`` the proven
    bounds of every row (the lag's command rows too: their margin is the row), each capped by its
    margin."""
    limits = [vehicle.thrust_max, vehicle.thrust_min] + [vehicle.f_max, vehicle.f_min] * 4
    out = []
    for i in range(10):
        quantity, side, kind = rows.bound(i)
        value = limits[i] - best_v[i] if side == "max" else best_v[i] + limits[i]
        margin = float(best_v[i])
        low = -math.inf if lower is None else float(min(lower[i], margin))
        out.append(BoundMargin(quantity, side, limits[i], margin, float(best_t[i]),
                               float(value), kind="thrust" if i < 2 else "force", lower=low))
    if not rows.lag:
        return out
    # a command limit sqrt(f_i f_lim) moves with f_i: evaluate it at the located times
    idx = np.arange(10, rows.n_bounds)
    sig = signals(trajectory, vehicle, best_t[idx], yaw, 2)
    for j, i in enumerate(idx):
        quantity, side, kind = rows.bound(int(i))
        rotor = (int(i) - 10) // 2
        root = float(sig.roots[0][rotor, j])
        limit = root * math.sqrt(vehicle.f_max if side == "max" else vehicle.f_min)
        value = limit - best_v[i] if side == "max" else best_v[i] + limit
        speed = speed_limit = None
        if vehicle.k_eta is not None and root > 0:
            scale = math.sqrt(vehicle.mass / vehicle.k_eta)
            speed = scale * value / root  # omega_cmd = sqrt(m / k_eta) u / sqrt(f)
            speed_limit = vehicle.rotor_speed_max if side == "max" else vehicle.rotor_speed_min
        low = -math.inf if lower is None else float(min(lower[i], best_v[i]))
        out.append(BoundMargin(quantity, side, float(limit), float(best_v[i]), float(best_t[i]),
                               float(value), kind="command", speed=speed, speed_limit=speed_limit,
                               lower=low))
    return out


def _singular(vehicle: Vehicle, rows: MarginRows, best_v: np.ndarray, best_t: np.ndarray) -> str | None:
    """Why the nominal inputs are undefined somewhere, or None."""
    tm, am = rows.thrust_monitor, rows.attitude_monitor
    # the smallest thrust seen by either the squared monitor or the lower-bound margin
    thrust_low = min(math.sqrt(max(best_v[tm], 0.0)), best_v[1] + vehicle.thrust_min)
    if best_t[1] != best_t[tm] and thrust_low < math.sqrt(max(best_v[tm], 0.0)):
        best_t[tm] = best_t[1]
    if thrust_low < SINGULAR_LIMIT:
        return (f"free fall at t = {best_t[tm]:.3f} s: the path asks for zero thrust, so the "
                f"attitude is undefined there")
    if best_v[am] < SINGULAR_LIMIT**2:
        if vehicle.yaw_convention == "heading":
            return (f"the thrust points along the heading at t = {best_t[am]:.3f} s: b2 = b3 x c1 "
                    f"vanishes and the heading attitude is undefined there")
        return (f"roll reaches 90 degrees at t = {best_t[am]:.3f} s: the thrust points along "
                f"the heading's lateral axis and the Euler attitude (eq. 3) is undefined there")
    return None
