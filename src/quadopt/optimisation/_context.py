"""The per-question context of the amplitude searches: vehicle, yaw and limit, the checker (the last
word) and the one NLP "max A s.t. the sampled limits (12)-(13)", built once per size and reused.

Shared by :func:`max_amplitude`, :func:`thrust_limit_convex`, :func:`trace_boundary` and
:func:`feasibility_map`; every number they return is a verdict of the checker.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.checking._envelope import binding_limit, envelope_rows
from quadopt.checking._feasibility import FeasibilityReport, check, check_thrust, margin_rows, margin_signals
from quadopt.optimisation._constraints import envelope_limits_at
from quadopt.optimisation._inputs import Limit
from quadopt.optimisation._settings import DEFAULT_BOUNDARY, BoundarySettings
from quadopt.optimisation._solvers import SOLVERS, make_ipopt, solve_ipopt, vehicle_key
from quadopt.physics.dynamics import SINGULAR_EPS
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw


def _ok(report: FeasibilityReport, limit: Limit) -> bool:
    """Whether the checker accepts for ``limit`` (with ``MOTORS``, the envelope in the report too)."""
    if limit == Limit.THRUST_MAX:  # the convex part of eq. (18) alone: the SOC program's question
        return report.bound("thrust", "max").ok
    return bool(report.feasible if limit == Limit.MOTORS else report.thrust_feasible)


def _margin(report: FeasibilityReport, limit: Limit) -> float:
    if limit == Limit.THRUST_MAX:
        return float(report.bound("thrust", "max").margin)
    m = report.margin if limit == Limit.MOTORS else report.thrust_margin
    if limit == Limit.MOTORS and report.envelope:
        # the envelope's margins in their own units (m/s, m/s^2, rad, m): only the sign and a
        # roughly linear change near the boundary matter to the bracket search
        m = min(m, min(e.margin for e in report.envelope))
    if limit == Limit.MOTORS and report.singular and m >= 0:
        return -SINGULAR_EPS  # infeasible although every bound holds: keep the sign honest
    return float(m)


def _envelope_times(report: FeasibilityReport, limit: Limit) -> list[float]:
    """When each violated envelope limit is at its worst, s (none unless ``limit`` is MOTORS)."""
    return [e.time for e in report.envelope if e.margin < 0] if limit == Limit.MOTORS else []


def _binding(report: FeasibilityReport, vehicle: Vehicle) -> str:
    """The binding limit of a report, in words (:func:`quadopt.checking.binding_limit`)."""
    return binding_limit(report)


def _in_limit(bound: Any, limit: Limit) -> bool:
    """Whether one of the checker's bounds (a ``BoundMargin``) belongs to ``limit``, by its name."""
    if limit == Limit.MOTORS:
        return True  # the rotor limits and the thrust (eq. 12 implies eq. 13)
    return bound.quantity == "thrust" and (limit == Limit.THRUST or bound.bound == "max")


def _sample_times(prim: FourierPrimitive, per_feature: int, minimum: int, endpoint: bool) -> np.ndarray:
    n = max(minimum, int(math.ceil(prim.duration / prim.time_scale * per_feature)))
    return prim.t0 + prim.duration * np.linspace(0.0, 1.0, n + 1 if endpoint else n, endpoint=endpoint)


class _Problem:
    """Vehicle, yaw, limit and safety envelope of one family of questions, with its NLP built once
    and reused, and the effort spent on them: checker calls, NLP solves and their iterations.

    ``envelope`` (an :class:`~quadopt.physics.envelope.Envelope`, with ``Limit.MOTORS`` only) adds
    its rows to the NLP (:func:`quadopt.optimisation._constraints.envelope_limits_at`), to the
    checker's verdicts, the screen and the continuation's tracked margins."""

    def __init__(self, vehicle: Vehicle, yaw: Any, limit: Limit | str,
                 settings: BoundarySettings = DEFAULT_BOUNDARY, envelope: Any = None):
        self.envelope = None if envelope is None or envelope.empty else envelope
        if self.envelope is not None and Limit(limit) != Limit.MOTORS:
            raise ValueError("an envelope is posed with Limit.MOTORS (every limit) only")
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
        if self.limit in (Limit.THRUST, Limit.THRUST_MAX) and self.envelope is None:
            # eq. (18) alone: its rows proven as check proves them, the rotors' not examined
            return check_thrust(prim.scaled(amplitude), self.vehicle, self.yaw)
        if self.envelope is None:
            return check(prim.scaled(amplitude), self.vehicle, self.yaw)
        return check(prim.scaled(amplitude), self.vehicle, self.yaw, envelope=self.envelope)

    def signals(self, trajectory: Any, t: np.ndarray, order: int) -> list[np.ndarray]:
        """The checker's margin rows at ``t`` (:func:`quadopt.checking.margin_signals`), and the
        envelope's below them (offset :attr:`envelope_offset`), with their time derivatives."""
        rows = margin_signals(trajectory, self.vehicle, t, self.yaw, order)
        if self.envelope is None:
            return rows
        env = envelope_rows(trajectory, self.vehicle, t, self.yaw, order, self.envelope)
        return [np.vstack([a, b]) for a, b in zip(rows, env)]

    @property
    def envelope_offset(self) -> int:
        """The row of the first envelope limit in :meth:`signals`."""
        return margin_rows(self.vehicle).size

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
        if self.envelope is not None:
            key += (self.envelope,)
        return SOLVERS.get(key, lambda: self._build(n))

    def _build(self, n: int):
        import casadi as ca

        from quadopt.optimisation._constraints import limits_at

        orders = self._orders()  # path derivatives 2..4 (..5 with motor lag; from 1 with drag)
        m = len(orders)
        my = self._yaw_orders()
        amp = ca.SX.sym("A")
        p = ca.SX.sym("p", (3 * m + (0 if self.const_yaw is not None else my)) * n)
        d = {r: ca.reshape(p[3 * n * i: 3 * n * (i + 1)], 3, n) * amp for i, r in enumerate(orders)}
        yaw = self.const_yaw if self.const_yaw is not None else ca.reshape(p[3 * m * n:], my, n)
        lim = limits_at(self.vehicle, d[2], d[3], d[4], yaw, crackle=d.get(5), vel=d.get(1))
        g, lbg, ubg = lim.rows(self.vehicle, self.limit)
        if self.envelope is not None:
            # the position and velocity of "A times the shape" (the centre a0 kept, eq. 2), then
            # the envelope's rows through the same jets the checker certifies
            q = ca.SX.sym("q", 6 * n + 3)
            a0 = q[6 * n:]
            pos = ca.repmat(a0, 1, n) + amp * ca.reshape(q[:3 * n], 3, n)
            vel = amp * ca.reshape(q[3 * n: 6 * n], 3, n)
            g_e, lb_e, ub_e = envelope_limits_at(self.vehicle, self.envelope,
                                                 [pos, vel, d[2], d[3], d[4]], yaw)
            g, lbg, ubg = ca.vertcat(g, g_e), np.concatenate([lbg, lb_e]), np.concatenate([ubg, ub_e])
            p = ca.vertcat(p, q)
        return make_ipopt(amp, -amp, g, params=p, options=dict(self.settings.ipopt_options)), lbg, ubg

    def _orders(self) -> tuple[int, ...]:
        first = 1 if self.vehicle.has_drag else 2
        return tuple(range(first, 6 if self.vehicle.has_lag else 5))

    def _yaw_orders(self) -> int:
        """How many yaw derivatives (0..2, or 0..3 with motor lag) the physics reads."""
        return 4 if self.vehicle.has_lag else 3

    def params(self, prim: FourierPrimitive, t: np.ndarray) -> np.ndarray:
        orders = self._orders()
        d = prim.derivatives(t, orders[-1])  # (K + 1, S, 3), unit amplitude, exact (eq. 2)
        parts = [d[r].T.ravel(order="F") for r in orders]
        if self.const_yaw is None:
            parts.append(self.yaw.derivatives(t, self._yaw_orders() - 1).ravel(order="F"))
        if self.envelope is not None:  # the shape's position about its centre, and velocity
            a0 = np.asarray(prim.a0, dtype=float)
            parts += [(d[0] - a0).T.ravel(order="F"), d[1].T.ravel(order="F"), a0]
        return np.concatenate(parts)

    def solve(self, prim: FourierPrimitive, t: np.ndarray, guess: float, cap: float):
        solver, lbg, ubg = self.nlp(t.size)
        self.solves += 1
        res = solve_ipopt(solver, x0=[min(max(guess, 0.0), cap)], lbx=[0.0], ubx=[cap], lbg=lbg,
                          ubg=ubg, p=self.params(prim, t))
        self.iterations += res.iterations
        return res


def _scales_with_omega(prim: FourierPrimitive, vehicle: Vehicle) -> bool:
    """Thrust depends on A W^2 alone when the phase interval does not move with W, and the vehicle
    has no rotor drag (whose force ``d_xy s_dot`` grows with A W, not A W^2)."""
    periods = prim.duration / prim.period
    return not vehicle.has_drag and (prim.t0 == 0.0 or abs(periods - round(periods)) < 1e-12)


def _whole_periods(prim: FourierPrimitive) -> bool:
    periods = prim.duration / prim.period
    return periods >= 1 and abs(periods - round(periods)) < 1e-12
