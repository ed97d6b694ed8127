"""The feasibility check: collective thrust (eq. 18) and single rotors (eq. 12) over the whole interval.

A sampled test can pass a path whose rotor forces cross a limit between two samples. The checker
therefore finds the true extremum of every margin: a grid (``BASE_SAMPLES_PER_FEATURE`` per
shortest time scale of the path) with exact first derivatives from the jets, every cell tested at
its midpoint against its cubic Hermite interpolant and split until the interpolant predicts it
(so narrow spikes are resolved), a Hermite estimate of the minimum in every cell, and Newton's
method on the exact first and second derivatives in the worst cells of each margin. The reported
margins are values of the true functions at the located minima, accurate to well below 1e-9 m/s^2.
"""

from __future__ import annotations

import contextvars
import dataclasses
import functools
import math
from typing import Any, Iterable

import numpy as np

from quadopt.checking._envelope import Envelope, EnvelopeMargin, envelope_margins, envelope_rows
from quadopt.errors import InvalidInput
from quadopt.limits import Limits, get_limits, within_limit
from quadopt.physics.signals import signals
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import as_yaw
from quadopt.trajectories.protocols import Trajectory, is_trajectory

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
#: Cells per margin refined by Newton's method (the worst by their Hermite estimate).
CANDIDATES_PER_MARGIN = 4
#: Newton iterations at most on each candidate (it stops early when the steps vanish): the
#: convergence is quadratic at a simple minimum; at a degenerate touch (a squared monitor that is
#: quartic in time) it is linear, hence the allowance.
NEWTON_ITERATIONS = 8
#: Newton stops when every step is below this fraction of the interval: the margin error is then
#: about m'' (NEWTON_TOL T)^2 / 2, far below 1e-9 m/s^2.
NEWTON_TOL = 1e-10
#: A point is singular (attitude undefined) where thrust (m/s^2) or cos(roll) falls below this:
#: roll within 0.006 degrees of 90, or a thrust of 1e-4 m/s^2, is free fall or gimbal lock.
SINGULAR_LIMIT = 1e-4

_QUANTITIES = ("thrust", "rotor 1", "rotor 2", "rotor 3", "rotor 4")
#: The jet order at which ``_adaptive_grid`` evaluates its grid (what ``check_many`` batches).
GRID_ORDER = 3
#: Margin rows already evaluated by :func:`quadopt.checking.check_many` for the check in progress,
#: keyed by (id(piece), id(yaw), order, number of times) -> [(times, rows), ...]; None otherwise.
_PRECOMPUTED: contextvars.ContextVar[dict | None] = contextvars.ContextVar("_PRECOMPUTED", default=None)


@dataclasses.dataclass(frozen=True)
class BoundMargin:
    """The smallest slack of one bound over the whole interval.

    Attributes
    ----------
    quantity : str
        ``"thrust"`` (collective, eq. 13), ``"rotor i"`` (eq. 12, paper numbering) or, for a
        vehicle with motor lag, ``"rotor i command"`` (the motor command limit).
    bound : str
        ``"max"`` or ``"min"``.
    limit : float
        The bound, m/s^2 (mass-normalised). For a command bound: ``sqrt(f_i f_max)`` (or
        ``sqrt(f_i f_min)``) at ``time``.
    margin : float
        Smallest slack, m/s^2: ``limit - value`` for "max", ``value - limit`` for "min";
        negative when the bound is violated.
    time : float
        When the smallest slack occurs, s.
    value : float
        The thrust or rotor force at that time, m/s^2; for a command bound
        ``f_i + (tau/2) f_i'``.
    kind : str
        Which limit: ``"thrust"`` (eq. 13), ``"force"`` (the nominal rotor force, eq. 12) or
        ``"command"`` (the motor command under lag).
    speed, speed_limit : float or None
        For a command bound of a vehicle with ``k_eta``: the commanded rotor speed and its limit
        at ``time``, rad/s.
    """

    quantity: str
    bound: str
    limit: float
    margin: float
    time: float
    value: float
    kind: str = "force"
    speed: float | None = None
    speed_limit: float | None = None

    @property
    def ok(self) -> bool:
        return self.margin >= 0.0

    def describe(self) -> str:
        if self.kind == "command":
            return self._describe_command()
        name = "collective thrust" if self.quantity == "thrust" else self.quantity
        lim = "f_max" if self.bound == "max" else "f_min"
        if self.quantity == "thrust":
            lim = "4 " + lim
        if self.margin < 0:
            verb = "exceeds" if self.bound == "max" else "falls below"
            return (f"{name} {verb} {lim} by {-self.margin:.3g} m/s^2 at t = {self.time:.3f} s "
                    f"({self.value:.3f} vs limit {self.limit:.3f} m/s^2)")
        return (f"{name} stays {self.margin:.3g} m/s^2 inside {lim} (closest at t = {self.time:.3f} s, "
                f"{self.value:.3f} vs limit {self.limit:.3f} m/s^2)")

    def _describe_command(self) -> str:
        lim = "sqrt(f_i f_max)" if self.bound == "max" else "sqrt(f_i f_min)"
        speed = ""
        if self.speed is not None and self.speed_limit is not None:
            speed = f"; command {self.speed:.0f} vs limit {self.speed_limit:.0f} rad/s"
        what = f"{self.value:.3f} vs {lim} = {self.limit:.3f} m/s^2{speed}"
        if self.margin < 0:
            verb = "exceeds" if self.bound == "max" else "falls below"
            return (f"{self.quantity} (motor lag: f_i + (tau/2) f_i') {verb} its limit by "
                    f"{-self.margin:.3g} m/s^2 at t = {self.time:.3f} s ({what})")
        return (f"{self.quantity} (motor lag) stays {self.margin:.3g} m/s^2 inside its limit "
                f"(closest at t = {self.time:.3f} s, {what})")


@dataclasses.dataclass(frozen=True)
class FeasibilityReport:
    """The checker's verdict on a trajectory for a vehicle.

    Attributes
    ----------
    feasible : bool
        Every bound holds over the whole interval and the attitude is defined throughout.
    thrust_feasible : bool
        Collective thrust within [4 f_min, 4 f_max], eq. (18).
    motors_feasible : bool
        Every rotor force within [f_min, f_max], eq. (12), and, for a vehicle with motor lag,
        every motor command within its limits.
    bounds : tuple of BoundMargin
        Thrust max, thrust min, then rotor 1..4 max and min (ten entries); for a vehicle with
        motor lag eight more: rotor 1..4 command max and min.
    envelope : tuple of EnvelopeMargin
        One per limit of the ``envelope`` given to :func:`check` (empty if none); they count
        towards ``feasible``.
    singular : str or None
        Why the verdict cannot be "feasible" whatever the margins: the nominal inputs are undefined
        somewhere (free fall, an undefined attitude), or change faster than the checker resolves.
    t0, t_end : float
        The interval checked, s.
    vehicle : str
        The vehicle's name.
    """

    feasible: bool
    thrust_feasible: bool
    motors_feasible: bool
    bounds: tuple[BoundMargin, ...]
    singular: str | None
    t0: float
    t_end: float
    vehicle: str = ""
    envelope: tuple[EnvelopeMargin, ...] = ()

    @property
    def envelope_feasible(self) -> bool:
        """Every envelope limit holds (True when none was asked for)."""
        return all(m.ok for m in self.envelope)

    @property
    def envelope_binding(self) -> EnvelopeMargin | None:
        """The envelope limit closest to (or furthest past) its bound, relative to its size."""
        return min(self.envelope, key=lambda m: m.relative) if self.envelope else None

    @property
    def margin(self) -> float:
        """Smallest slack of all bounds, m/s^2 (negative when infeasible)."""
        return min(b.margin for b in self.bounds)

    @property
    def binding(self) -> BoundMargin:
        """The bound with the smallest slack: which limit (thrust, rotor force or motor command),
        which rotor, which side, when."""
        return min(self.bounds, key=lambda b: b.margin)

    @property
    def thrust_margin(self) -> float:
        return min(b.margin for b in self.bounds if b.quantity == "thrust")

    @property
    def motor_margin(self) -> float:
        """Smallest slack of the single-rotor bounds, m/s^2 (forces and, with lag, commands)."""
        return min(b.margin for b in self.bounds if b.quantity != "thrust")

    @property
    def force_margin(self) -> float:
        """Smallest slack of the nominal rotor-force bounds (eq. 12) alone, m/s^2."""
        return min(b.margin for b in self.bounds if b.kind == "force")

    @property
    def command_margin(self) -> float | None:
        """Smallest slack of the motor-command bounds, m/s^2 (None without motor lag)."""
        ms = [b.margin for b in self.bounds if b.kind == "command"]
        return min(ms) if ms else None

    @property
    def violations(self) -> tuple[BoundMargin, ...]:
        return tuple(b for b in self.bounds if b.margin < 0)

    def bound(self, quantity: str, bound: str) -> BoundMargin:
        for b in self.bounds:
            if b.quantity == quantity and b.bound == bound:
                return b
        raise KeyError((quantity, bound))

    def as_dict(self) -> dict[str, Any]:
        return {
            "feasible": self.feasible, "thrust_feasible": self.thrust_feasible,
            "motors_feasible": self.motors_feasible, "singular": self.singular,
            "margin": self.margin, "t0": self.t0, "t_end": self.t_end, "vehicle": self.vehicle,
            "binding": dataclasses.asdict(self.binding),
            "bounds": [dataclasses.asdict(b) for b in self.bounds],
            "envelope": [dataclasses.asdict(m) for m in self.envelope],
            "envelope_binding": (None if self.envelope_binding is None
                                 else dataclasses.asdict(self.envelope_binding)),
        }

    def __str__(self) -> str:
        head = "FEASIBLE" if self.feasible else "INFEASIBLE"
        lines = [f"{head}: {self.vehicle} over t = [{self.t0:.3f}, {self.t_end:.3f}] s"]
        if self.singular:
            lines.append(f"  {self.singular}")
        if self.violations:
            for b in sorted(self.violations, key=lambda b: b.margin):
                lines.append("  " + b.describe())
        else:
            lines.append("  tightest: " + self.binding.describe())
        lines.append(f"  collective thrust (eq. 18): {'ok' if self.thrust_feasible else 'VIOLATED'}, "
                     f"margin {self.thrust_margin:+.4g} m/s^2")
        forces_ok = (self.motors_feasible if self.command_margin is None
                     else self.force_margin >= 0 and self.singular is None)
        lines.append(f"  single rotors (eq. 12):     {'ok' if forces_ok else 'VIOLATED'}, "
                     f"margin {self.force_margin:+.4g} m/s^2")
        if self.command_margin is not None:
            ok = self.command_margin >= 0
            lines.append(f"  motor commands (lag):       {'ok' if ok else 'VIOLATED'}, "
                         f"margin {self.command_margin:+.4g} m/s^2")
        if self.envelope:
            bad = [m for m in self.envelope if not m.ok]
            lines.append(f"  safety envelope:            {'ok' if not bad else 'VIOLATED'}, "
                         + ("binding: " + self.envelope_binding.describe() if not bad else
                            "; ".join(m.describe() for m in sorted(bad, key=lambda m: m.relative))))
        return "\n".join(lines)


# -- the search for the extrema ----------------------------------------------------------------------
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
    return _slack_rows(signals(trajectory, vehicle, t, yaw, order), vehicle, order)


def _slack_rows(sig: Any, vehicle: Vehicle, order: int) -> list[np.ndarray]:
    """The rows of :func:`margin_signals` from the signals (:class:`quadopt.physics.Signals`):
    elementwise, so a batch of many paths gives each path the values it gets alone."""
    n = sig.data.shape[2]
    layout = margin_rows(vehicle)
    out = []
    for k in range(order - 1):
        f, motors = sig.thrust[k], sig.motors[k]
        rows = np.empty((layout.size, n))
        if k == 0:
            rows[0] = vehicle.thrust_max - f
            rows[1] = f - vehicle.thrust_min
            rows[2:10:2] = vehicle.f_max - motors
            rows[3:10:2] = motors - vehicle.f_min
        else:
            rows[0], rows[1] = -f, f
            rows[2:10:2], rows[3:10:2] = -motors, motors
        if layout.lag:
            u, r = sig.commands[k], sig.roots[k]
            rows[10:18:2] = math.sqrt(vehicle.f_max) * r - u
            rows[11:18:2] = u - math.sqrt(vehicle.f_min) * r
        out.append(rows)
    # The monitors are squared: |s_ddot + g e3| and cos(roll) are norms with a kink where the
    # vector passes through zero, their squares are smooth, so Newton converges onto a zero.
    for row, x in ((layout.thrust_monitor, sig.thrust), (layout.attitude_monitor, sig.cos_roll)):
        out[0][row] = x[0] * x[0]
        if order > 2:
            out[1][row] = 2 * x[0] * x[1]
        if order > 3:
            out[2][row] = 2 * (x[1] * x[1] + x[0] * x[2])
    return out


def _hermite_min(p0, p1, m0, m1):
    """Cubic Hermite estimate of the interior minimum of cells on s in [0, 1].

    ``p0, p1`` are the end values, ``m0 < 0 < m1`` the end slopes times the cell width (so the
    interpolant H has exactly one interior minimum). Returns (value, s).
    """
    # H(s) = p0 h00 + m0 h10 + p1 h01 + m1 h11; H'(s) = A s^2 + B s + C, H'(0) < 0 < H'(1)
    a = 6 * p0 + 3 * m0 - 6 * p1 + 3 * m1
    b = -6 * p0 - 4 * m0 + 6 * p1 - 2 * m1
    c = m0
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))
        # H' changes sign once in (0, 1); of its two roots (the stable pair q/a and c/q, which is
        # -c/b when a = 0) take the one inside
        q = -0.5 * (b + np.copysign(sq, b))
        r1, r2 = q / a, c / q
        s = np.where((r1 >= 0) & (r1 <= 1), r1, r2)
    s = np.clip(np.nan_to_num(s, nan=0.5, posinf=1.0, neginf=0.0), 0.0, 1.0)
    s2, s3 = s * s, s * s * s
    v = p0 * (2 * s3 - 3 * s2 + 1) + m0 * (s3 - 2 * s2 + s) + p1 * (-2 * s3 + 3 * s2) + m1 * (s3 - s2)
    return v, s


def _adaptive_grid(trajectory: Trajectory, vehicle: Vehicle, t0: float, t1: float, yaw: Any,
                   cells: int, signals: Any = None):
    """Sample times with signal values and first derivatives, refined where a cubic Hermite
    interpolant of a cell does not predict the signals at its midpoint.

    Narrow features (a near-singular attitude makes rotor forces spike) are thereby resolved
    before the minima are located: a cell is split until its midpoint agrees with the
    interpolant to ``HERMITE_ATOL + HERMITE_RTOL |value|`` in every signal.
    """
    max_samples = get_limits().check_samples
    cells = min(cells, max_samples // 2)
    resolved = True
    t = np.linspace(t0, t1, cells + 1)
    signals = signals or margin_signals
    p, d = signals(trajectory, vehicle, t, yaw, order=3)
    ts, ps, ds = [t], [p], [d]
    total = t.size
    lo, hi = t[:-1], t[1:]
    p0, p1, d0, d1 = p[:, :-1], p[:, 1:], d[:, :-1], d[:, 1:]
    for split in range(MAX_SPLITS + 1):
        if split == MAX_SPLITS or total + lo.size > max_samples:
            resolved = False
            break
        total += lo.size
        mid = 0.5 * (lo + hi)
        pm, dm = signals(trajectory, vehicle, mid, yaw, order=3)
        ts.append(mid)
        ps.append(pm)
        ds.append(dm)
        h = hi - lo
        predicted = 0.5 * (p0 + p1) + (d0 - d1) * (h / 8.0)
        bad = np.any(np.abs(predicted - pm) > HERMITE_ATOL + HERMITE_RTOL * np.abs(pm), axis=0)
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
    return (t[order], np.concatenate(ps, axis=1)[:, order], np.concatenate(ds, axis=1)[:, order],
            resolved)


def _piece_extrema(trajectory: Trajectory, vehicle: Vehicle, t0: float, t1: float, yaw: Any,
                   cells: int, signals: Any = None):
    """Minimum value and its time for each signal row (:class:`MarginRows`, then any
    envelope rows) over [t0, t1], and whether the
    adaptive grid resolved the signals."""
    signals = signals or margin_signals
    t, p, d, resolved = _adaptive_grid(trajectory, vehicle, t0, t1, yaw, cells, signals)
    rows = p.shape[0]
    # grid values are true values: start from the best grid point of each row
    g = np.argmin(p, axis=1)
    best_v = p[np.arange(rows), g].copy()
    best_t = t[g].copy()
    # an interior minimum lies in a cell where the slope turns from - to +: estimate it there,
    # and refine the worst CANDIDATES_PER_MARGIN such cells of each row
    r_idx, c_idx = np.nonzero((d[:, :-1] < 0) & (d[:, 1:] > 0))
    if r_idx.size == 0:
        return best_v, best_t, resolved
    h = t[c_idx + 1] - t[c_idx]
    est, frac = _hermite_min(p[r_idx, c_idx], p[r_idx, c_idx + 1], d[r_idx, c_idx] * h,
                             d[r_idx, c_idx + 1] * h)
    order = np.lexsort((est, r_idx))  # by row, then by estimate
    r_sorted = r_idx[order]
    first = np.searchsorted(r_sorted, r_sorted, side="left")
    keep = order[(np.arange(order.size) - first) < CANDIDATES_PER_MARGIN]
    row_idx, cell = r_idx[keep], c_idx[keep]
    tc = t[cell] + frac[keep] * h[keep]
    lo, hi = t[cell], t[cell + 1]
    sel = np.arange(tc.size)
    for it in range(NEWTON_ITERATIONS + 1):
        last = it == NEWTON_ITERATIONS
        sig = signals(trajectory, vehicle, tc, yaw, order=2 if last else 4)
        val = sig[0][row_idx, sel]
        for i in np.flatnonzero(val < best_v[row_idx]):  # keep each row's smallest
            r = row_idx[i]
            if val[i] < best_v[r]:
                best_v[r], best_t[r] = val[i], tc[i]
        if last:
            break
        g1, g2 = sig[1][row_idx, sel], sig[2][row_idx, sel]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(g2 > 0, g1 / g2, 0.0)
        if np.max(np.abs(step)) <= NEWTON_TOL * (t1 - t0):
            break
        tc = np.clip(tc - step, lo, hi)
    return best_v, best_t, resolved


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


def check(trajectory: Trajectory, vehicle: Vehicle, yaw: Any = 0.0, *,
          samples_per_feature: int = BASE_SAMPLES_PER_FEATURE,
          envelope: Envelope | None = None, margin: float | None = None) -> FeasibilityReport:
    """Can ``vehicle`` fly ``trajectory``? Certified over the whole interval.

    Parameters
    ----------
    trajectory : Trajectory
        A :class:`~quadopt.FourierPrimitive` or any path with exact derivatives.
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

    Notes
    -----
    Bounds: collective thrust, eq. (18), ``4 f_min <= ||s_ddot + g e3|| <= 4 f_max``; rotors,
    eq. (12), ``f_min <= f_i <= f_max`` with the f_i from the nominal inputs (eqs. 7-11); for a
    vehicle with motor lag (``tau > 0``) the motor commands,
    ``sqrt(f_i f_min) <= f_i + (tau/2) f_i' <= sqrt(f_i f_max)``
    (:func:`quadopt.physics.command_jets`).
    """
    vehicle = as_vehicle(vehicle)
    if margin is not None:
        vehicle = vehicle.with_margin(margin)
    yaw = as_yaw(yaw)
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
    signals = margin_signals
    n_env = 0
    if envelope is not None and not envelope.empty:
        signals = functools.partial(_with_envelope, envelope)
        n_env = len(envelope.limits())
    rows = margin_rows(vehicle)
    best_v = np.full(rows.size + n_env, np.inf)
    best_t = np.full(rows.size + n_env, float(trajectory.t0))
    unresolved: str | None = None
    for piece, a, b in _pieces(trajectory):
        # a piecewise yaw (a show) may say how fast it changes on this piece alone
        yaw_scale = yaw.time_scale_between(a, b)
        scale = min(piece.time_scale, yaw_scale)
        cells = max(MIN_CELLS, int(math.ceil((b - a) / scale * samples_per_feature)))
        v, t, resolved = _piece_extrema(piece, vehicle, a, b, yaw, cells, signals)
        if not resolved and unresolved is None:
            unresolved = _unresolved(a, b, scale, cells)
        v = np.where(np.isnan(v), -np.inf, v)  # never report a NaN as a margin
        better = v < best_v
        best_v[better], best_t[better] = v[better], t[better]
    bounds = _bounds(trajectory, vehicle, yaw, rows, best_v, best_t)
    singular = _singular(vehicle, rows, best_v, best_t)
    if singular is None and unresolved is not None:
        singular = unresolved
    thrust_ok = bounds[0].ok and bounds[1].ok
    # where the attitude is undefined, so are the body rates and the rotor forces
    motors_ok = all(b.ok for b in bounds[2:]) and singular is None
    env = envelope_margins(envelope, best_v[rows.size:], best_t[rows.size:]) if n_env else ()
    return FeasibilityReport(
        feasible=bool(thrust_ok and motors_ok and singular is None and all(m.ok for m in env)),
        thrust_feasible=bool(thrust_ok), motors_feasible=bool(motors_ok), bounds=tuple(bounds),
        singular=singular, t0=float(trajectory.t0),
        t_end=float(trajectory.t0 + trajectory.duration), vehicle=vehicle.name, envelope=env)


def _with_envelope(envelope: Envelope, trajectory: Trajectory, vehicle: Vehicle, t: np.ndarray,
                   yaw: Any, order: int) -> list[np.ndarray]:
    """The checker's rows and the envelope's below them, derivative by derivative."""
    return [np.vstack([a, b]) for a, b in zip(margin_signals(trajectory, vehicle, t, yaw, order),
                                              envelope_rows(trajectory, vehicle, t, yaw, order,
                                                            envelope))]


def _bounds(trajectory: Trajectory, vehicle: Vehicle, yaw: Any, rows: MarginRows,
            best_v: np.ndarray, best_t: np.ndarray) -> list[BoundMargin]:
    """The report's bounds from the smallest slack of each row and its time."""
    limits = [vehicle.thrust_max, vehicle.thrust_min] + [vehicle.f_max, vehicle.f_min] * 4
    out = []
    for i in range(10):
        quantity, side, kind = rows.bound(i)
        value = limits[i] - best_v[i] if side == "max" else best_v[i] + limits[i]
        out.append(BoundMargin(quantity, side, limits[i], float(best_v[i]), float(best_t[i]),
                               float(value), kind="thrust" if i < 2 else "force"))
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
        out.append(BoundMargin(quantity, side, float(limit), float(best_v[i]), float(best_t[i]),
                               float(value), kind="command", speed=speed, speed_limit=speed_limit))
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
