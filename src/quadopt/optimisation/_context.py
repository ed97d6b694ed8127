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
from quadopt.physics.dynamics import SINGULAR_EPS
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw

#: Relative accuracy of every certified amplitude: the checker accepts the returned A and rejects
#: A (1 + RTOL_CERTIFY) (the issue asks for agreement with the checker to 1e-6 relative).
RTOL_CERTIFY = 1e-6
#: Uniform samples per shortest time scale of the primitive in the NLP. Few samples keep each IPOPT
#: solve cheap; the checker's worst times added after each round make the answer exact.
NLP_SAMPLES_PER_FEATURE = 16
#: Extra sample slots of the NLP for the checker's worst times (the NLP is built once per size).
NLP_EXTRA_SAMPLES = 24
#: Rounds of "solve, certify, add the violating times" before falling back to bracketing.
MAX_ROUNDS = 12
#: IPOPT options on top of :data:`quadopt.solvers.IPOPT_DEFAULTS`: the adaptive barrier update and
#: a small initial barrier parameter (the start is the neighbour's answer) take the solves from
#: ~13 to ~6 iterations on Figs. 4-6.
IPOPT_OPTIONS: dict[str, Any] = {"ipopt.mu_strategy": "adaptive", "ipopt.mu_init": 1e-4,
                                 "ipopt.warm_start_init_point": "yes"}


def _ok(report: FeasibilityReport, limit: str) -> bool:
    if limit == "thrust_max":  # the convex part of eq. (18) alone: the SOC program's question
        return report.bound("thrust", "max").ok
    return bool(report.feasible if limit == "motors" else report.thrust_feasible)


def _margin(report: FeasibilityReport, limit: str) -> float:
    if limit == "thrust_max":
        return float(report.bound("thrust", "max").margin)
    m = report.margin if limit == "motors" else report.thrust_margin
    if limit == "motors" and report.singular and m >= 0:
        return -SINGULAR_EPS  # infeasible although every bound holds: keep the sign honest
    return float(m)


def _sample_times(prim: FourierPrimitive, per_feature: int, minimum: int, endpoint: bool) -> np.ndarray:
    n = max(minimum, int(math.ceil(prim.duration / prim.time_scale * per_feature)))
    return prim.t0 + prim.duration * np.linspace(0.0, 1.0, n + 1 if endpoint else n, endpoint=endpoint)


#: Built NLPs by (vehicle parameters, yaw, limit, samples): building one costs ~0.1 s, a solve ~1 ms.
_NLP_CACHE: dict[tuple, Any] = {}


class _Problem:
    """Vehicle, yaw and limit of one family of questions, with its NLP built once and reused."""

    def __init__(self, vehicle: Vehicle, yaw: Any, limit: str):
        self.vehicle = vehicle
        self.yaw = as_yaw(yaw)
        self.limit = limit
        self.const_yaw = float(self.yaw.value) if hasattr(self.yaw, "value") else None
        self.checks = 0
        self.solves = 0

    # the checker, the last word
    def check(self, prim: FourierPrimitive, amplitude: float) -> FeasibilityReport:
        self.checks += 1
        return check(prim.scaled(amplitude), self.vehicle, self.yaw)

    # the NLP: max A s.t. lbg <= g(A d2, A d3, A d4[, yaw]) <= ubg at S parametric samples
    def nlp(self, n: int):
        v = self.vehicle
        key = (v.mass, v.arm_length, tuple(v.inertia), v.k, v.f_min, v.f_max, v.configuration,
               self.const_yaw is None, self.const_yaw, self.limit, n)
        if key not in _NLP_CACHE:
            import casadi as ca

            from quadopt.optimisation._constraints import limits_at
            from quadopt.optimisation._solvers import make_ipopt

            amp = ca.SX.sym("A")
            p = ca.SX.sym("p", (9 if self.const_yaw is not None else 12) * n)
            d2, d3, d4 = (ca.reshape(p[3 * n * i: 3 * n * (i + 1)], 3, n) for i in range(3))
            yaw = self.const_yaw if self.const_yaw is not None else ca.reshape(p[9 * n:], 3, n)
            lim = limits_at(self.vehicle, amp * d2, amp * d3, amp * d4, yaw)
            g, lbg, ubg = lim.rows(self.vehicle, self.limit)
            _NLP_CACHE[key] = (make_ipopt(amp, -amp, g, params=p, options=IPOPT_OPTIONS), lbg, ubg)
        return _NLP_CACHE[key]

    def params(self, prim: FourierPrimitive, t: np.ndarray) -> np.ndarray:
        d = prim.derivatives(t, 4)  # (5, S, 3), unit amplitude, exact (eq. 2)
        parts = [d[r].T.ravel(order="F") for r in (2, 3, 4)]
        if self.const_yaw is None:
            parts.append(self.yaw.derivatives(t, 2).ravel(order="F"))
        return np.concatenate(parts)

    def solve(self, prim: FourierPrimitive, t: np.ndarray, guess: float, cap: float):
        from quadopt.optimisation._solvers import solve_ipopt

        solver, lbg, ubg = self.nlp(t.size)
        self.solves += 1
        return solve_ipopt(solver, x0=[min(max(guess, 0.0), cap)], lbx=[0.0], ubx=[cap], lbg=lbg,
                           ubg=ubg, p=self.params(prim, t))


def _scales_with_omega(prim: FourierPrimitive) -> bool:
    """Thrust depends on A W^2 alone when the phase interval does not move with W."""
    periods = prim.duration / prim.period
    return prim.t0 == 0.0 or abs(periods - round(periods)) < 1e-12


def _whole_periods(prim: FourierPrimitive) -> bool:
    periods = prim.duration / prim.period
    return periods >= 1 and abs(periods - round(periods)) < 1e-12
