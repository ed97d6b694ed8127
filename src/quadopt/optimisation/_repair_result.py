"""What a repair found: :class:`RepairResult` (certified by the checker) and the convex stage's
:class:`ThrustProjection`."""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any

from quadopt.checking._feasibility import FeasibilityReport
from quadopt.errors import InvalidInput
from quadopt.optimisation._solvers import Status
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["STATUSES", "RepairResult", "RepairStatus", "ThrustProjection"]



class RepairStatus(enum.StrEnum):
    """The repair's own outcomes (a ``str``: ``RepairStatus.REPAIRED == "repaired"``)."""

    ALREADY_FEASIBLE = "already_feasible"  #: unchanged, distance 0
    REPAIRED = "repaired"  #: the optimiser converged and the checker certifies it
    REPAIRED_SUBOPTIMAL = "repaired_suboptimal"  #: certified; optimality not confirmed
    IMPOSSIBLE = "impossible"  #: nothing within what is fixed passes the checker
    NOT_CERTIFIED = "not_certified"  #: no certified answer was found

    @property
    def certified(self) -> bool:
        """The result is flyable: the checker accepts it."""
        return self in (RepairStatus.ALREADY_FEASIBLE, RepairStatus.REPAIRED,
                        RepairStatus.REPAIRED_SUBOPTIMAL)


#: The statuses' values, in order (as strings, as before the enum).
STATUSES = tuple(s.value for s in RepairStatus)
#: Coefficient changes smaller than this (m) are not listed as "changed" in the summary.
SHOW_TOL = 5e-5


@dataclasses.dataclass(frozen=True, eq=False)
class RepairResult:
    """What :func:`repair` found.

    Attributes
    ----------
    intent : FourierPrimitive
        The primitive asked for.
    primitive : FourierPrimitive
        The repair (the intent itself when it is already feasible; the best attempt, not
        flyable, when ``status`` is "impossible" or "not_certified").
    report : FeasibilityReport
        The checker's report on ``primitive`` against ``vehicle`` (the limits shrunk by ``margin``).
    distance : float, m
        RMS position difference from the intent over one period (Parseval on the coefficients,
        unweighted; on the time-normalised paths when omega moved).
    status : RepairStatus
        A ``str`` enum (compares equal to its value): "already_feasible" (unchanged, distance 0);
        "repaired" (the optimiser converged and the checker certifies it); "repaired_suboptimal"
        (certified, but the optimiser did not confirm optimality: e.g. IPOPT stopped at an
        "acceptable" level, or the best pure scaling was returned instead); "impossible" (nothing
        within what is fixed passes the checker: see ``reason``); "not_certified" (no certified
        answer was found).
    reason : str
        Why, in words.
    iterations : int
        Optimiser iterations over all solves, Clarabel and IPOPT (scipy's ``nit``).
    refinements : int
        Re-solves of IPOPT with sample times added from the checker.
    solve_time : float, s
        Wall time of the whole repair, certification included.
    vehicle : Vehicle
        The vehicle the result is certified against (``Vehicle.shrunk(margin)``).
    fixed : tuple of str
        What was kept.
    margin : float, m/s^2
    scale : float or None
        The common scale of the oscillation, when the repair is a pure scaling (``fixed`` has
        "shape", or the scaling was the best answer).
    checks : int
        Checker calls over the whole repair (scipy's ``nfev``: the checker is what is evaluated).
    solves : int
        Optimiser solves (Clarabel and IPOPT).
    intent_report : FeasibilityReport or None
        The checker's report on ``intent`` against ``vehicle`` (the shrunk limits), the repair's
        first question: a caller that shows it needs no check of its own.
    """

    intent: FourierPrimitive
    primitive: FourierPrimitive
    report: FeasibilityReport
    distance: float
    status: RepairStatus
    reason: str
    iterations: int
    refinements: int
    solve_time: float
    vehicle: Vehicle
    fixed: tuple[str, ...]
    margin: float
    scale: float | None = None
    checks: int = 0
    solves: int = 0
    intent_report: FeasibilityReport | None = dataclasses.field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.status, str) or self.status not in STATUSES:
            raise InvalidInput("RepairResult.status", self.status, "one of " + ", ".join(STATUSES))
        object.__setattr__(self, "status", RepairStatus(self.status))
        if self.status.certified and not self.report.feasible:
            raise InvalidInput("RepairResult.status", self.status,
                               "a status that is not feasible: the checker rejects the primitive")

    @property
    def feasible(self) -> bool:
        """The checker accepts ``primitive`` over the whole interval (against the shrunk limits)."""
        return bool(self.report.feasible)

    def changes(self, tol: float = SHOW_TOL) -> list[tuple[str, float, float]]:
        """``(name, before, after)`` of every parameter that changed by more than ``tol``."""
        out: list[tuple[str, float, float]] = []
        p, q = self.intent, self.primitive
        if not math.isclose(p.omega, q.omega, rel_tol=1e-12):
            out.append(("omega", p.omega, q.omega))
        for name, x, y in (("a0", p.a0[None], q.a0[None]), ("a", p.a, q.a), ("b", p.b, q.b)):
            for k in range(x.shape[0]):
                for i, axis in enumerate("xyz"):
                    if abs(x[k, i] - y[k, i]) > tol:
                        label = "a0" if name == "a0" else f"{name}{k + 1}"
                        out.append((f"{label}.{axis}", float(x[k, i]), float(y[k, i])))
        return out

    def as_dict(self) -> dict[str, Any]:
        def prim(p: FourierPrimitive) -> dict[str, Any]:
            return {"omega": p.omega, "a0": p.a0.tolist(), "a": p.a.tolist(), "b": p.b.tolist(),
                    "t0": p.t0, "duration": p.duration}
        return {
            "status": self.status.value, "reason": self.reason, "feasible": self.feasible,
            "distance": self.distance, "iterations": self.iterations, "checks": self.checks,
            "solves": self.solves,
            "refinements": self.refinements, "solve_time": self.solve_time,
            "fixed": list(self.fixed), "margin": self.margin, "scale": self.scale,
            "vehicle": self.vehicle.name, "intent": prim(self.intent),
            "primitive": prim(self.primitive),
            "changes": [{"parameter": n, "before": a, "after": b} for n, a, b in self.changes()],
            "report": self.report.as_dict(),
        }

    def __str__(self) -> str:
        head = {"already_feasible": "ALREADY FEASIBLE", "repaired": "REPAIRED",
                "repaired_suboptimal": "REPAIRED (optimality not confirmed)",
                "impossible": "IMPOSSIBLE", "not_certified": "NOT CERTIFIED"}[self.status]
        kept = ", ".join(self.fixed) if self.fixed else "nothing"
        lines = [f"{head}: distance {self.distance:.4g} m RMS over one period "
                 f"(kept: {kept}; margin {self.margin:g} m/s^2; {self.solve_time * 1e3:.0f} ms)",
                 f"  {self.reason}"]
        if self.scale is not None:
            lines.append(f"  oscillation scaled by {self.scale:.6g}")
        ch = self.changes()
        if ch:
            lines.append("  changed:")
            lines += [f"    {n:8s} {a:+.4f} -> {b:+.4f}" for n, a, b in ch]
        lines += ["  " + line for line in str(self.report).splitlines()]
        return "\n".join(lines)


@dataclasses.dataclass(frozen=True, eq=False)
class ThrustProjection:
    """The convex thrust-only projection (stage 1) on its sample phases.

    Attributes
    ----------
    primitive : FourierPrimitive
        The nearest primitive (weighted Parseval distance) whose sampled collective thrust obeys
        ``||s_ddot + g e3|| <= 4 f_max`` and ``z_ddot + g >= 4 f_min``. Sampled: not certified.
    status : Status
    objective : float, m^2
        Weighted mean square distance from the intent over one period.
    iterations : int
    solve_time : float, s
    backend : str
        "clarabel", "cvxpy" or "ipopt".
    """

    primitive: FourierPrimitive
    status: Status
    objective: float
    iterations: int
    solve_time: float
    backend: str

