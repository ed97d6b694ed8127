"""The feasibility check: collective thrust (eq. 18) and single rotors (eq. 12) over the whole interval.

A sampled test can pass a path whose rotor forces cross a limit between two samples. The checker
therefore proves a lower bound of every margin over the whole interval: a grid
(``BASE_SAMPLES_PER_FEATURE`` per shortest time scale of the path), split where a cubic Hermite
interpolant misses the midpoint (so narrow spikes are resolved), gives every margin with two exact
derivatives from the jets at its times; :mod:`._enclosure` turns each cell into a rigorous lower
bound (Taylor's theorem with a remainder enclosed by interval arithmetic on the same physics) and
refines every cell that does not yet prove its bound, with no cap on their number. The reported
margins are values of the true functions at the located minima; ``BoundMargin.lower`` is the
proven bound, within ``CERT_TOL`` (1e-9 m/s^2) of it.
"""

from __future__ import annotations

import contextvars
import dataclasses
import functools
import math
from fractions import Fraction
from typing import Any, Iterable

import numpy as np

from quadopt.checking._enclosure import (
    MAX_LEVELS,
    MAX_REFINE_POINTS,
    Effort,
    NoDerivativeBound,
    certify,
    derivative_bounds,
    remainder_bounds,
)
from quadopt.checking._envelope import Envelope, EnvelopeMargin, envelope_margins, envelope_rows
from quadopt.errors import InvalidInput
from quadopt.limits import Limits, get_limits, within_limit
from quadopt.physics.signals import signals
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import FourierPrimitive, FourierYaw, as_yaw
from quadopt.trajectories.protocols import RESOLUTION_ULPS, Trajectory, is_trajectory, resolvable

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
#: Newton iterations at most per envelope row and cell (quadratic convergence at a simple
#: minimum; the steps stop once below NEWTON_TOL of the interval).
NEWTON_ITERATIONS = 12
NEWTON_TOL = 1e-12
#: A point is singular (attitude undefined) where thrust (m/s^2) or cos(roll) falls below this:
#: roll within 0.006 degrees of 90, or a thrust of 1e-4 m/s^2, is free fall or gimbal lock.
SINGULAR_LIMIT = 1e-4

_QUANTITIES = ("thrust", "rotor 1", "rotor 2", "rotor 3", "rotor 4")
#: The jet order at which ``_adaptive_grid`` evaluates its grid (what ``check_many`` batches).
GRID_ORDER = 4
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
    lower : float
        A proven lower bound of the slack over the whole interval, m/s^2: ``margin - lower <=
        CERT_TOL`` once the piece is certified (-inf where nothing is proven).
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
    lower: float = -math.inf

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
class CheckEffort:
    """The work behind a verdict (as scipy's ``OptimizeResult`` reports ``nfev`` and ``nit``).

    Attributes
    ----------
    samples : int
        Times at which the nominal inputs and their derivatives were evaluated (grid, midpoints,
        Newton points).
    cells : int
        Cells of the final partition over which every slack is bounded.
    newton_iterations : int
        Newton points evaluated (minimisers of the cells' quadratic models).
    enclosure_splits : int
        Bisections of cells whose enclosure did not yet prove their bound.
    enclosures : int
        Interval evaluations of the physics over a cell or a block of cells.
    """

    samples: int = 0
    cells: int = 0
    newton_iterations: int = 0
    enclosure_splits: int = 0
    enclosures: int = 0

    def plus(self, e: Effort) -> "CheckEffort":
        return CheckEffort(self.samples + e.samples, self.cells + e.cells,
                           self.newton_iterations + e.newton, self.enclosure_splits + e.splits,
                           self.enclosures + e.enclosures)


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
    effort : CheckEffort
        Samples, cells, Newton points, splits and enclosures the verdict took.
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

    effort: CheckEffort = CheckEffort()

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
            "effort": dataclasses.asdict(self.effort),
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
    t = np.linspace(t0, t1, cells + 1)
    signals = signals or margin_signals
    p, d, c = signals(trajectory, vehicle, t, yaw, order=GRID_ORDER)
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
        pm, dm, cm = signals(trajectory, vehicle, mid, yaw, order=GRID_ORDER)
        ts.append(mid)
        ps.append(pm)
        ds.append(dm)
        cs.append(cm)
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
    sig = [np.concatenate(x, axis=1)[:, order] for x in (ps, ds, cs)]
    return t[order], sig, resolved


def _piece_extrema(trajectory: Trajectory, vehicle: Vehicle, t0: float, t1: float, yaw: Any,
                   cells: int, signals: Any = None):
    """Smallest value and its time of each of the 12 signal rows over [t0, t1], certified lower
    bounds of the ten slacks, whether the piece is resolved, and the effort. Raises
    NoDerivativeBound for a path or yaw that cannot be enclosed."""
    signals = signals or margin_signals
    bounds = derivative_bounds(trajectory, yaw, t0, t1)
    t, sig, resolved = _adaptive_grid(trajectory, vehicle, t0, t1, yaw, cells, signals)
    rows = len(_QUANTITIES) * 2
    if not resolved:
        # not certifiable whatever the proof finds (too fast, or the attitude undefined at a
        # sample): report the samples, prove nothing
        idx = np.argmin(sig[0], axis=1)
        return (sig[0][np.arange(idx.size), idx], t[idx], np.full(rows, -np.inf), resolved,
                Effort(samples=t.size, cells=t.size - 1))

    def evaluate(times: np.ndarray) -> list:
        return signals(trajectory, vehicle, times, yaw, order=4)

    def enclose(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return remainder_bounds(trajectory, yaw, vehicle, t0, t1, lo, hi, bounds)

    budget = max(MAX_REFINE_POINTS, get_limits().check_samples)
    period = _joint_period(trajectory, yaw)
    if period is not None and t1 - t0 > period:
        # the slacks repeat with the period: a proof over one covers the whole interval (the grid
        # over all of it has already given its true values)
        end = np.array([t0 + period])
        sel = t < end[0]
        tail = evaluate(end)
        one = [np.concatenate([x[:, sel], y], axis=1) for x, y in zip(sig, tail)]
        best_v, best_t, lower, proven, effort = certify(evaluate, enclose, np.r_[t[sel], end], one,
                                                        rows, budget)
        idx = np.argmin(sig[0], axis=1)
        grid_v = sig[0][np.arange(idx.size), idx]
        better = grid_v < best_v
        best_v[better], best_t[better] = grid_v[better], t[idx][better]
        effort.samples += int(np.count_nonzero(~sel))
    else:
        best_v, best_t, lower, proven, effort = certify(evaluate, enclose, t, sig, rows, budget)
    # Newton where each row turns: minima to rounding, and the rows the proof does not cover
    _polish_rows(evaluate, t, sig, range(sig[0].shape[0]), best_v, best_t, effort, t0, t1)
    if not proven:
        raise _NotProven(best_v, best_t, lower, effort)
    return best_v, best_t, lower, resolved, effort


def _polish_rows(evaluate, t, sig, rows, best_v, best_t, effort, t0, t1) -> None:
    """Newton's method on exact first and second derivatives from every grid cell where a row's
    slope turns from - to + (all of them): the rows beyond the proof (the safety envelope)."""
    d = sig[1]
    for r in rows:
        cells = np.flatnonzero((d[r, :-1] < 0) & (d[r, 1:] > 0))
        if cells.size == 0:
            continue
        lo, hi = t[cells], t[cells + 1]
        tc = 0.5 * (lo + hi)
        for _ in range(NEWTON_ITERATIONS):
            s = evaluate(tc)
            effort.newton += tc.size
            v = s[0][r]
            j = int(np.argmin(v))
            if v[j] < best_v[r]:
                best_v[r], best_t[r] = v[j], tc[j]
            g1, g2 = s[1][r], s[2][r]
            step = np.divide(g1, g2, out=np.zeros_like(g1), where=g2 > 0)
            if np.max(np.abs(step)) <= NEWTON_TOL * (t1 - t0):
                break
            tc = np.clip(tc - step, lo, hi)
        v = evaluate(tc)[0][r]
        j = int(np.argmin(v))
        if v[j] < best_v[r]:
            best_v[r], best_t[r] = v[j], tc[j]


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
    :mod:`quadopt.checking._enclosure`): ``BoundMargin.lower`` is a rigorous lower bound.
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
    _resolvable("trajectory", trajectory.t0, trajectory.t0 + trajectory.duration, 1.0)
    pieces = []
    for i, (piece, a, b) in enumerate(_pieces(trajectory)):
        # a piecewise yaw (a show) may say how fast it changes on this piece alone
        yaw_scale = yaw.time_scale_between(a, b)
        scale = min(piece.time_scale, yaw_scale)
        _resolvable(f"trajectory.pieces[{i}]" if piece is not trajectory else "trajectory", a, b,
                    float(piece.time_scale))
        pieces.append((piece, a, b, scale))
    best_v = np.full(rows.size + n_env, np.inf)
    best_t = np.full(rows.size + n_env, float(trajectory.t0))
    lower = np.full(10, np.inf)
    effort = CheckEffort()
    unresolved: str | None = None
    for piece, a, b, scale in pieces:
        cap = get_limits().check_samples
        cells = max(MIN_CELLS, int(min(math.ceil((b - a) / scale * samples_per_feature), cap)))
        try:
            v, t, low, resolved, eff = _piece_extrema(piece, vehicle, a, b, yaw, cells, signals)
        except _NotProven as e:
            v, t, low, eff = e.args
            resolved = True
            unresolved = unresolved or (
                f"not certified on t = [{a:.3f}, {b:.3f}] s: the proof did not close within "
                f"{max(MAX_REFINE_POINTS, get_limits().check_samples)} samples or {MAX_LEVELS} levels "
                f"of refinement (or floating point cannot split its cells further); raise the samples "
                f"with quadopt.set_limits(check_samples=...) or QUADOPT_CHECK_SAMPLES")
        except NoDerivativeBound as e:
            v, t, resolved = _grid_only(piece, vehicle, a, b, yaw, cells, signals)
            low, eff = np.full(10, -np.inf), Effort()
            unresolved = unresolved or (f"not certified: the {e} on t = [{a:.3f}, {b:.3f}] s gives no "
                                        f"derivative_bound, so no proof covers the times between samples")
        effort = effort.plus(eff)
        if not resolved and unresolved is None:
            unresolved = _unresolved(a, b, scale, cells)
        v = np.where(np.isnan(v), -np.inf, v)  # never report a NaN as a margin
        better = v < best_v
        best_v[better], best_t[better] = v[better], t[better]
        lower = np.minimum(lower, np.where(np.isnan(low), -np.inf, low))
    bounds = _bounds(trajectory, vehicle, yaw, rows, best_v, best_t)
    # the proven bounds of the thrust and force rows (0..9; the lag's command rows are sampled)
    bounds = [dataclasses.replace(b, lower=float(min(lower[i], b.margin))) if i < 10 else b
              for i, b in enumerate(bounds)]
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
        t_end=float(trajectory.t0 + trajectory.duration), vehicle=vehicle.name, envelope=env,
        effort=effort)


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
