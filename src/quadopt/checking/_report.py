"""The checker's report: the smallest slack of every bound, the verdict, and the work behind it."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from quadopt.checking._enclosure import Effort
from quadopt.checking._envelope import EnvelopeMargin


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
