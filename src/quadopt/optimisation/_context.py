"""The per-question context of the amplitude searches: vehicle, yaw and limit, the checker (the last
word) and the one NLP "max A s.t. the sampled limits (12)-(13)", built once per size and reused.

Shared by :func:`max_amplitude`, :func:`thrust_limit_convex`, :func:`trace_boundary` and
:func:`feasibility_map`; every number they return is a verdict of the checker.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.optimisation._inputs import Limit
from quadopt.optimisation._settings import DEFAULT_BOUNDARY, BoundarySettings
from quadopt.optimisation._solvers import SOLVERS, make_ipopt, solve_ipopt, vehicle_key
from quadopt.physics.dynamics import SINGULAR_EPS
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw


def _ok(report: FeasibilityReport, limit: Limit) -> bool:
    if limit == Limit.THRUST_MAX:  # the convex part of eq. (18) alone: the SOC program's question
        return report.bound("thrust", "max").ok
    return bool(report.feasible if limit == Limit.MOTORS else report.thrust_feasible)


def _margin(report: FeasibilityReport, limit: Limit) -> float:
    if limit == Limit.THRUST_MAX:
        return float(report.bound("thrust", "max").margin)
    m = report.margin if limit == Limit.MOTORS else report.thrust_margin
    if limit == Limit.MOTORS and report.singular and m >= 0:
        return -SINGULAR_EPS  # infeasible although every bound holds: keep the sign honest
    return float(m)


def _in_limit(bound: Any, limit: Limit) -> bool:
    """Whether one of the checker's bounds (a ``BoundMargin``) belongs to ``limit``, by its name."""
    if limit == Limit.MOTORS:
        return True  # the rotor limits and the thrust (eq. 12 implies eq. 13)
    return bound.quantity == "thrust" and (limit == Limit.THRUST or bound.bound == "max")


def _sample_times(prim: FourierPrimitive, per_feature: int, minimum: int, endpoint: bool) -> np.ndarray:
    n = max(minimum, int(math.ceil(prim.duration / prim.time_scale * per_feature)))
    return prim.t0 + prim.duration * np.linspace(0.0, 1.0, n + 1 if endpoint else n, endpoint=endpoint)


class _Problem:
    """Vehicle, yaw and limit of one family of questions, with its NLP built once and reused, and
    the effort spent on them: checker calls, NLP solves and their iterations."""

    def __init__(self, vehicle: Vehicle, yaw: Any, limit: Limit | str,
                 settings: BoundarySettings = DEFAULT_BOUNDARY):
        self.vehicle = vehicle
        self.yaw = as_yaw(yaw)
        self.limit = Limit(limit)
        self.settings = settings
        self.const_yaw = self.yaw.constant
        self.checks = 0
        self.solves = 0
        self.iterations = 0

    # the checker, the last word
    def check(self, prim: FourierPrimitive, amplitude: float) -> FeasibilityReport:
        self.checks += 1
        return check(prim.scaled(amplitude), self.vehicle, self.yaw)

    def evaluator(self, prim: FourierPrimitive):
        """``evaluate(A) -> (accepted, margin, report)`` of "A times ``prim``", for the bracket search."""
        def evaluate(amplitude: float) -> tuple[bool, float, FeasibilityReport]:
            rep = self.check(prim, amplitude)
            return _ok(rep, self.limit), _margin(rep, self.limit), rep
        return evaluate

    # the NLP: max A s.t. lbg <= g(A d2, A d3, A d4[, yaw]) <= ubg at S parametric samples
    def nlp(self, n: int):
        key = ("amplitude", vehicle_key(self.vehicle), self.const_yaw is None, self.const_yaw,
               str(self.limit), n, self.settings.ipopt_options)
        return SOLVERS.get(key, lambda: self._build(n))

    def _build(self, n: int):
        import casadi as ca

        from quadopt.optimisation._constraints import limits_at

        m = len(self._orders())  # path derivatives 2..4 (..5 with motor lag)
        amp = ca.SX.sym("A")
        p = ca.SX.sym("p", (3 * m + (0 if self.const_yaw is not None else m)) * n)
        d = [ca.reshape(p[3 * n * i: 3 * n * (i + 1)], 3, n) * amp for i in range(m)]
        yaw = self.const_yaw if self.const_yaw is not None else ca.reshape(p[3 * m * n:], m, n)
        lim = limits_at(self.vehicle, d[0], d[1], d[2], yaw, crackle=d[3] if m > 3 else None)
        g, lbg, ubg = lim.rows(self.vehicle, self.limit)
        return make_ipopt(amp, -amp, g, params=p, options=dict(self.settings.ipopt_options)), lbg, ubg

    def _orders(self) -> tuple[int, ...]:
        return (2, 3, 4, 5) if self.vehicle.has_lag else (2, 3, 4)

    def params(self, prim: FourierPrimitive, t: np.ndarray) -> np.ndarray:
        orders = self._orders()
        d = prim.derivatives(t, orders[-1])  # (K + 1, S, 3), unit amplitude, exact (eq. 2)
        parts = [d[r].T.ravel(order="F") for r in orders]
        if self.const_yaw is None:
            parts.append(self.yaw.derivatives(t, len(orders) - 1).ravel(order="F"))
        return np.concatenate(parts)

    def solve(self, prim: FourierPrimitive, t: np.ndarray, guess: float, cap: float):
        solver, lbg, ubg = self.nlp(t.size)
        self.solves += 1
        res = solve_ipopt(solver, x0=[min(max(guess, 0.0), cap)], lbx=[0.0], ubx=[cap], lbg=lbg,
                          ubg=ubg, p=self.params(prim, t))
        self.iterations += res.iterations
        return res


def _scales_with_omega(prim: FourierPrimitive) -> bool:
    """Thrust depends on A W^2 alone when the phase interval does not move with W."""
    periods = prim.duration / prim.period
    return prim.t0 == 0.0 or abs(periods - round(periods)) < 1e-12


def _whole_periods(prim: FourierPrimitive) -> bool:
    periods = prim.duration / prim.period
    return periods >= 1 and abs(periods - round(periods)) < 1e-12
