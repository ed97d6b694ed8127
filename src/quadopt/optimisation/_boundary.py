"""Feasibility boundaries and maps: how big may a motion be at a given tempo (the paper's Figs. 4-6).

A choreographer fixes a primitive's shape and tempo omega and asks for the largest amplitude A such
that "A times shape" (every oscillating coefficient a_k, b_k times A, the centre a0 kept) can be
flown. Three tools answer:

- :func:`max_amplitude`: the first boundary above zero, posed as the paper's limits (12)-(13)
  sampled on the Fourier coefficients and solved by CasADi/IPOPT, then certified by
  :func:`quadopt.check` over the whole interval, re-solving with the checker's worst times added
  until the checker agrees to :data:`RTOL_CERTIFY`;
- :func:`thrust_limit_convex`: the collective-thrust limit (eq. 18, upper bound) as a second-order
  cone program (cvxpy/Clarabel), exact for the paper's eq. (22)/(32);
- :func:`trace_boundary`: the curves of Figs. 4-6, by continuation in omega (a predictor, and
  Newton's method on the checker's margins as the corrector, the NLP where that fails);
- :func:`feasibility_map`: the gray regions, each cell screened by sampled margins (a violated
  sample is a true violation; a pass needs every margin to clear a sampling-error bound estimated
  from second differences) and the rest checked.

Every number these functions return is a verdict of the checker; the sampled constraints are only
a means of finding it quickly.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

import numpy as np

from quadopt._validate import finite_float
from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.checking._feasibility import margin_signals as _margin_signals
from quadopt.errors import InvalidInput, SolverFailed
from quadopt.physics import _kernel
from quadopt.physics.dynamics import SINGULAR_EPS, rigid_body
from quadopt.physics.jet import Jet
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw

__all__ = ["Boundary", "feasibility_map", "max_amplitude", "thrust_limit_convex", "trace_boundary"]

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
#: Samples per shortest time scale of the screening grid used by the maps and the first-boundary
#: scan: a sample value is a true value, so a negative sampled margin is a certain violation.
SCREEN_SAMPLES_PER_FEATURE = 64
#: A sampled minimum can overestimate the true one by at most max|m''| h^2 / 8 (h the spacing);
#: m'' is estimated from second differences of the samples, and this factor covers the estimate's
#: own error (the fourth-order Taylor term) with room to spare. Cells closer than this to a limit
#: are decided by the checker.
SCREEN_SAFETY = 4.0
#: The map screens the cells its first screen left unsure again on a grid this many times denser
#: (the sampling-error bound shrinks with its square) before the checker decides the rest.
SCREEN_REFINE = 8
#: Below this thrust (m/s^2) or cos(roll) on a screening sample, the cell goes to the checker: the
#: attitude is nearly undefined and second differences mean nothing there.
SCREEN_SINGULAR = 1e-2
#: Amplitudes screened below a candidate answer to make sure it is the first boundary above zero
#: (the feasible amplitudes of a general shape need not form one interval).
SCAN_AMPLITUDES = 16
#: IPOPT options on top of :data:`quadopt.solvers.IPOPT_DEFAULTS`: the adaptive barrier update and
#: a small initial barrier parameter (the start is the neighbour's answer) take the solves from
#: ~13 to ~6 iterations on Figs. 4-6.
IPOPT_OPTIONS: dict[str, Any] = {"ipopt.mu_strategy": "adaptive", "ipopt.mu_init": 1e-4,
                                 "ipopt.warm_start_init_point": "yes"}
#: Clarabel tolerances: tighter than its 1e-8 defaults so the checker has little left to do (1e-10
#: ends "optimal_inaccurate" on these problems).
CLARABEL_OPTIONS: dict[str, Any] = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}
#: Continuation seeds: the neighbour's worst times and these offsets (fractions of the interval)
#: around them, so that the shifted minimum at the next omega is already among the samples.
SEED_OFFSETS = (-2e-3, 2e-3)
#: Relative step of the upward search when a solver stopped short of the boundary.
GROW = 2.0

#: Corrector of the continuation in omega: Newton steps at most, on the amplitude and on the
#: tracked times of the bounds' minima together (2-4 from the predictor on Figs. 4-6).
TRACK_ITERATIONS = 12
#: The corrector has converged when its amplitude step is below this fraction of A: far below
#: RTOL_CERTIFY, so that A (1 -/+ 0.45 RTOL_CERTIFY) brackets the root of the tracked margins.
TRACK_RTOL = 1e-11
#: Relative step in A of the finite-difference slope of the tracked margins: the margins' second
#: derivative in A is of order |m| / A^2, so the slope is off by ~1e-7 relative (roundoff ~1e-9),
#: which only slows Newton's last step, never its answer.
SLOPE_STEP = 1e-7
#: Rounds of "correct, certify, add the checker's worst times" before the NLP takes over.
TRACK_ROUNDS = 3
#: Times tracked at most: the ten bounds' minima and the newest of those the checker added.
TRACK_MAX_TIMES = 32
#: Largest step of a tracked time per Newton step, in shortest time scales of the primitive: the
#: spacing of the NLP's samples, within which the quadratic model of a margin in t is trusted.
TRACK_MAX_STEP = 1.0 / NLP_SAMPLES_PER_FEATURE
#: Two tracked times of one bound closer than this (fraction of the interval) are one minimum.
TRACK_SAME = 1e-6
#: Omegas whose certified answers the predictor extrapolates (quadratically in omega, on A W^2).
PREDICTOR_POINTS = 3

_LIMITS = ("motors", "thrust")


# -- validation --------------------------------------------------------------------------------------
def _shape_at(shape: Any, omega: Any) -> FourierPrimitive:
    if not isinstance(shape, FourierPrimitive):
        raise InvalidInput("shape", shape, "a quadopt.FourierPrimitive (the unit-amplitude shape)")
    if omega is None:
        return shape
    return shape.with_omega(finite_float("omega", omega, positive=True))


def _sweep_inputs(shape: Any, vehicle: Any, omegas: Any, progress: Any):
    """The validated omega grid, vehicle and progress callback of a sweep over omega."""
    if not isinstance(shape, FourierPrimitive):
        raise InvalidInput("shape", shape, "a quadopt.FourierPrimitive (the unit-amplitude shape)")
    return _grid("omegas", omegas, positive=True), _vehicle(vehicle), _progress(progress)


def _vehicle(vehicle: Any) -> Vehicle:
    if isinstance(vehicle, str):
        return Vehicle.preset(vehicle)
    if not isinstance(vehicle, Vehicle):
        raise InvalidInput("vehicle", vehicle, "a quadopt.Vehicle or a preset name such as 'fma2011'")
    return vehicle


def _limit(limit: Any) -> str:
    if limit not in _LIMITS:
        raise InvalidInput("limit", limit, "'motors' (eq. 12, includes the thrust) or 'thrust' (eq. 18)")
    return limit


def _grid(field: str, values: Any, *, positive: bool) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidInput(field, values, "a 1-D array of finite numbers") from e
    what = "> 0" if positive else ">= 0"
    if arr.ndim != 1 or arr.size == 0:
        raise InvalidInput(field, values, f"a non-empty 1-D array of finite numbers {what}")
    bad = ~np.isfinite(arr) | ((arr <= 0) if positive else (arr < 0))
    if np.any(bad):
        raise InvalidInput(field, values, f"finite numbers {what} (entry {int(np.argmax(bad))} is not)")
    return arr


def _progress(progress: Any) -> Callable[[int, int], None] | None:
    if progress is not None and not callable(progress):
        raise InvalidInput("progress", progress, "a callable progress(done, total) or None")
    return progress


# -- the per-problem context: vehicle, yaw, limit, one built NLP --------------------------------------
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

    # the screen: sampled margins of many amplitudes at once, through the one copy of the physics
    def screen(self, prim: FourierPrimitive, amplitudes: np.ndarray, t: np.ndarray | None = None):
        """Classify each amplitude by sampled margins: +1 surely inside, -1 surely violated, 0 unsure.

        Returns ``(thrust_class, motor_class)``, each (len(amplitudes),) int arrays.
        """
        if t is None:
            t = _sample_times(prim, SCREEN_SAMPLES_PER_FEATURE, 2 * SCREEN_SAMPLES_PER_FEATURE, True)
        amps = np.asarray(amplitudes, dtype=float)
        vals = self._values(prim, amps, t)  # (n, S, 6): thrust, f1..f4, cos(roll)
        v = self.vehicle
        low = vals.min(axis=1)  # (n, 6)
        high = vals[:, :, :5].max(axis=1)
        unsure = (low[:, 0] < SCREEN_SINGULAR) | (low[:, 5] < SCREEN_SINGULAR)
        upper = np.array([v.thrust_max] + [v.f_max] * 4)
        lower = np.array([v.thrust_min] + [v.f_min] * 4)
        lowest = np.minimum(upper - high, low[:, :5] - lower)  # (n, 5): smallest slack of each
        classes = []
        for cols in (slice(0, 1), slice(1, 5)):
            # a surely violated amplitude needs no error bound: second differences (the slack of
            # "max" and "min" of one quantity have the same) only for the others
            need = np.flatnonzero(np.all(lowest[:, cols] >= 0, axis=1))
            curvature = np.full((amps.size, cols.stop - cols.start), np.inf)
            if t.size > 2 and need.size:
                q = vals[need, :, cols]
                curvature[need] = np.abs(q[:, 2:] - 2.0 * q[:, 1:-1] + q[:, :-2]).max(axis=1)
            classes.append(self._classify(lowest[:, cols], curvature, unsure))
        return classes[0], classes[1]

    def _values(self, prim: FourierPrimitive, amps: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Thrust, rotor forces f1..f4 (m/s^2) and cos(roll) of "A times ``prim``" for each of the
        n amplitudes at the S times, as an (n, S, 6) array: the compiled rigid body when it is
        available (the checker's fast path, ~5x the numpy jets on a map column), else the jets."""
        n, s = amps.size, t.size
        kern = _kernel.kernel(2)
        if kern is not None:
            unit = _kernel.acceleration_derivatives(prim, t, 2)  # (S, 9), at A = 1
            d = (amps[:, None, None] * unit[None]).reshape(n * s, 9)
            y = np.tile(self.yaw.derivatives(t, 2).T, (n, 1))
            return kern(d, y, _kernel.vehicle_params(self.vehicle)).reshape(n, s, 6)
        d = prim.derivatives(t, 4)
        acc = tuple(Jet.from_derivatives([(amps[:, None] * d[2 + r][None, :, i]).ravel()
                                          for r in range(3)]) for i in range(3))
        if self.const_yaw is not None:
            yaw_jet: Any = self.const_yaw
        else:
            yd = self.yaw.derivatives(t, 2)
            yaw_jet = Jet.from_derivatives([np.broadcast_to(yd[r], (n, s)).ravel() for r in range(3)])
        rb = rigid_body(acc, yaw_jet, self.vehicle, guard=lambda x: np.maximum(x, SINGULAR_EPS))
        return np.stack([np.broadcast_to(x.c[0], (n * s,)).reshape(n, s)
                         for x in (rb.thrust, *rb.motors, rb.cos_roll)], axis=2)

    @staticmethod
    def _classify(lowest: np.ndarray, curvature: np.ndarray, unsure: np.ndarray) -> np.ndarray:
        """``lowest``: (n, Q) smallest sampled slack of each quantity; ``curvature``: (n, Q) largest
        second difference of it; +1 surely inside, -1 surely violated, 0 unsure."""
        lower = lowest - SCREEN_SAFETY * curvature / 8.0
        out = np.zeros(lowest.shape[0], dtype=int)
        out[np.all(lower > 0, axis=1)] = 1
        out[np.any(lowest < 0, axis=1)] = -1  # a sample value is a true value: certain
        out[unsure & (out == 1)] = 0
        return out


# -- the certified first boundary ---------------------------------------------------------------------
@dataclasses.dataclass
class _Bracket:
    """A checked feasible amplitude ``lo`` and a checked infeasible ``hi`` above it, m."""

    lo: float
    hi: float
    m_lo: float
    m_hi: float
    times: list[float]  # the checker's worst times, as fractions of the interval
    report: FeasibilityReport | None = None  # the checker's report at ``lo``


def _refine(pb: _Problem, prim: FourierPrimitive, br: _Bracket) -> _Bracket:
    """Shrink ``[lo, hi]`` with the checker (Illinois regula falsi) until hi <= lo (1 + RTOL)."""
    last = 0  # which end moved last: +1 lo, -1 hi (Illinois: halve the stale end's margin)
    while br.hi > br.lo * (1.0 + RTOL_CERTIFY) and br.hi - br.lo > 1e-15:
        if br.m_lo > 0 > br.m_hi:
            x = br.lo + (br.hi - br.lo) * (br.m_lo / (br.m_lo - br.m_hi))
        else:
            x = 0.5 * (br.lo + br.hi)
        # stay strictly inside, a tenth of the tolerance away from both ends
        pad = 0.1 * RTOL_CERTIFY * br.lo
        x = min(max(x, br.lo + pad), br.hi - pad) if br.hi - br.lo > 2 * pad else 0.5 * (br.lo + br.hi)
        rep = pb.check(prim, x)
        m = _margin(rep, pb.limit)
        if _ok(rep, pb.limit):
            br.lo, br.m_lo, br.report = x, max(m, 1e-300), rep
            if last == 1:
                br.m_hi *= 0.5
            last = 1
        else:
            br.hi, br.m_hi = x, min(m, -1e-300)
            br.times = (br.times + _worst_times(rep, prim, pb.limit))[-NLP_EXTRA_SAMPLES:]
            if last == -1:
                br.m_lo *= 0.5
            last = -1
    return br


def _worst_times(rep: FeasibilityReport, prim: FourierPrimitive, limit: str) -> list[float]:
    return [(b.time - prim.t0) / prim.duration for b in rep.bounds
            if b.margin < 0 and (limit == "motors" or b.quantity == "thrust")
            and (limit != "thrust_max" or b.bound == "max")]


def _cap(prim: FourierPrimitive, vehicle: Vehicle) -> float:
    """An amplitude above which the thrust surely exceeds 4 f_max: ||A a + g e3|| >= A |a| - g."""
    t = _sample_times(prim, NLP_SAMPLES_PER_FEATURE, NLP_SAMPLES_PER_FEATURE, False)
    peak = float(np.max(np.linalg.norm(prim.derivatives(t, 2)[2], axis=1)))
    return math.inf if peak == 0.0 else 2.0 * (vehicle.thrust_max + G) / peak


def _first_boundary(pb: _Problem, prim: FourierPrimitive, guess: float | None = None,
                    seeds: Sequence[float] = (), cap: float | None = None) -> _Bracket:
    """Certified bracket of the first boundary above zero of "A times ``prim``"."""
    cap = _cap(prim, pb.vehicle) if cap is None else cap
    if not math.isfinite(cap):
        raise _Unbounded
    uniform = _sample_times(prim, NLP_SAMPLES_PER_FEATURE, NLP_SAMPLES_PER_FEATURE, False)
    extra = [float(s) for s in seeds][-NLP_EXTRA_SAMPLES:]
    lo, m_lo, hi, m_hi = 0.0, math.nan, math.inf, math.nan
    br: _Bracket | None = None
    guess = 0.0 if guess is None else guess
    for _ in range(MAX_ROUNDS):
        slots = np.full(NLP_EXTRA_SAMPLES, uniform[0])
        if extra:
            slots[: len(extra)] = prim.t0 + prim.duration * np.asarray(extra[-NLP_EXTRA_SAMPLES:])
        res = pb.solve(prim, np.concatenate([uniform, slots]), guess, cap)
        if not res.status.ok:
            break
        a_s = float(res.x[0])
        below, above = a_s * (1 - 0.45 * RTOL_CERTIFY), a_s * (1 + 0.45 * RTOL_CERTIFY)
        rep = pb.check(prim, below)
        if _ok(rep, pb.limit):
            lo, m_lo = max(lo, below), _margin(rep, pb.limit)
            rep_hi = pb.check(prim, above)
            if not _ok(rep_hi, pb.limit):
                br = _Bracket(below, above, m_lo, _margin(rep_hi, pb.limit), extra, rep)
                break
            # the solver stopped short (a local answer): search upwards with the checker
            lo, m_lo = above, _margin(rep_hi, pb.limit)
            break
        if below < hi:
            hi, m_hi = below, _margin(rep, pb.limit)
        new = _worst_times(rep, prim, pb.limit)
        extra = (extra + new)[-NLP_EXTRA_SAMPLES:]
        guess = a_s
    if br is None:
        br = _bracket_by_search(pb, prim, lo, m_lo, hi, m_hi, cap, extra)
    br = _refine(pb, prim, br)
    return _first_below(pb, prim, br)


def _bracket_by_search(pb: _Problem, prim: FourierPrimitive, lo: float, m_lo: float, hi: float,
                       m_hi: float, cap: float, times: list[float]) -> _Bracket:
    """Fallback when the NLP did not close the loop: grow from ``lo`` with the checker."""
    if math.isnan(m_lo):
        m_lo = _margin(pb.check(prim, lo), pb.limit)
    if not math.isfinite(hi):
        step = max(lo, cap * 1e-3)
        x = lo + step
        while True:
            rep = pb.check(prim, min(x, cap))
            if not _ok(rep, pb.limit):
                hi, m_hi = min(x, cap), _margin(rep, pb.limit)
                break
            if x >= cap:
                raise SolverFailed(f"no infeasible amplitude found below the thrust cap {cap:g} m")
            lo, m_lo = x, _margin(rep, pb.limit)
            step *= GROW
            x = lo + step
    return _Bracket(lo, hi, m_lo, m_hi, times)


def _first_below(pb: _Problem, prim: FourierPrimitive, br: _Bracket) -> _Bracket:
    """Make sure no amplitude in (0, lo) is infeasible: screen a grid, check the unsure points."""
    grid = br.lo * np.arange(1, SCAN_AMPLITUDES) / SCAN_AMPLITUDES
    tc, mc = pb.screen(prim, grid)
    cls = tc if pb.limit == "thrust" else np.minimum(tc, mc)
    for i in range(grid.size):
        if cls[i] == 1:
            continue
        rep = None
        if cls[i] == 0:
            rep = pb.check(prim, grid[i])
            if _ok(rep, pb.limit):
                continue
        # grid[i] is infeasible: the first boundary lies below it
        rep = rep or pb.check(prim, grid[i])
        below = grid[i - 1] if i > 0 else 0.0
        rep_lo = pb.check(prim, below)
        if not _ok(rep_lo, pb.limit):  # unsure cell screened wrongly: start from zero
            below, rep_lo = 0.0, pb.check(prim, 0.0)
        inner = _Bracket(below, float(grid[i]), max(_margin(rep_lo, pb.limit), 0.0),
                         _margin(rep, pb.limit), _worst_times(rep, prim, pb.limit), rep_lo)
        return _first_below(pb, prim, _refine(pb, prim, inner))
    return br


class _Unbounded(Exception):
    """The shape has no acceleration: every amplitude is flown like hover."""


def _hover_ok(pb: _Problem, prim: FourierPrimitive) -> None:
    rep = pb.check(prim, 0.0)
    if not _ok(rep, pb.limit):
        raise InvalidInput("yaw", pb.yaw, "a yaw the vehicle can follow while hovering (amplitude 0 "
                           f"is infeasible: {rep.binding.describe()})")


def max_amplitude(shape: FourierPrimitive, vehicle: Vehicle | str, omega: float | None = None,
                  limit: str = "motors", yaw: Any = 0.0) -> float:
    """The largest amplitude A such that "A times ``shape``" is feasible for every A' in [0, A].

    Parameters
    ----------
    shape : FourierPrimitive
        The unit shape: A multiplies every a_k, b_k (k >= 1) and keeps a0 (eq. 2).
    vehicle : Vehicle or str
        A vehicle or a preset name.
    omega : float, optional
        rad/s; replaces the shape's omega (the number of periods of its interval is kept).
    limit : {"motors", "thrust"}
        "motors": the single-rotor limits, eq. (12) (they include the thrust); "thrust": the
        collective-thrust test, eq. (18), alone.
    yaw : float or FourierYaw
        Euler yaw alpha, rad (the paper's alpha = 0); a FourierYaw is a function of time and is not
        retimed with omega.

    Returns
    -------
    float
        A in the units of the shape's coefficients times m (for a unit shape, m). Certified: the
        checker accepts A and rejects A (1 + RTOL_CERTIFY). ``inf`` if the shape has no acceleration.

    Notes
    -----
    The feasible amplitudes of a general shape need not form one interval; this returns the first
    boundary above zero (later feasible islands are ignored; :func:`feasibility_map` shows them).
    That no violation lies below A is screened on ``SCAN_AMPLITUDES`` amplitudes in (0, A) (the
    unsure ones checked): a feasible gap narrower than about A / SCAN_AMPLITUDES could be missed.
    IPOPT maximises A subject to (12)-(13) sampled at ``NLP_SAMPLES_PER_FEATURE`` times per feature;
    sampling alone overestimates (~1.6 % for side-to-side at 8 rad/s with 64 samples, tested),
    so the checker's worst times are added and the NLP re-solved until the checker agrees.
    """
    prim = _shape_at(shape, omega)
    pb = _Problem(_vehicle(vehicle), yaw, _limit(limit))
    _hover_ok(pb, prim)
    try:
        return _first_boundary(pb, prim).lo
    except _Unbounded:
        return math.inf


# -- the thrust limit as a second-order cone program ---------------------------------------------------
def thrust_limit_convex(shape: FourierPrimitive, vehicle: Vehicle | str, omega: float | None = None) -> float:
    """The amplitude at which the collective thrust first reaches 4 f_max, by cvxpy/Clarabel.

    For fixed omega, ``|| A s_ddot(t_j) + g e3 || <= f_max`` is a second-order cone constraint in
    the coefficients (here in the single scale A), so the sampled problem is solved exactly; the
    checker's worst times are then added until the checker agrees to RTOL_CERTIFY.

    Returns
    -------
    float
        A, m (inf if the shape has no acceleration). Certified for the upper thrust bound of
        eq. (13)/(18) only (the lower bound 4 f_min is not convex; :func:`max_amplitude` with
        ``limit="thrust"`` includes it). Equals eq. (22)/(32), ``sqrt(f_max^2 - g^2) / W^2``, for
        side-to-side and circle.
    """
    import cvxpy as cp

    from quadopt.optimisation._solvers import cvxpy_status

    prim = _shape_at(shape, omega)
    v = _vehicle(vehicle)
    if not math.isfinite(_cap(prim, v)):
        return math.inf
    uniform = _sample_times(prim, NLP_SAMPLES_PER_FEATURE, NLP_SAMPLES_PER_FEATURE, False)
    n = uniform.size + NLP_EXTRA_SAMPLES
    acc = cp.Parameter((3, n))
    amp = cp.Variable(nonneg=True)
    gravity = np.tile([[0.0], [0.0], [G]], (1, n))
    problem = cp.Problem(cp.Maximize(amp), [cp.norm(amp * acc + gravity, 2, axis=0) <= v.thrust_max])
    extra: list[float] = []
    pb = _Problem(v, 0.0, "thrust_max")
    lo, m_lo, hi, m_hi = 0.0, math.nan, math.inf, math.nan
    for _ in range(MAX_ROUNDS):
        slots = np.full(NLP_EXTRA_SAMPLES, uniform[0])
        if extra:
            slots[: len(extra)] = prim.t0 + prim.duration * np.asarray(extra)
        acc.value = prim.derivatives(np.concatenate([uniform, slots]), 2)[2].T
        problem.solve(solver=cp.CLARABEL, **CLARABEL_OPTIONS)
        status = cvxpy_status(problem.status)
        if not status.ok:
            raise SolverFailed(f"Clarabel: thrust limit not solved ({problem.status}, mapped to "
                               f"{status.value})")
        a_s = float(amp.value)
        below, above = a_s * (1 - 0.45 * RTOL_CERTIFY), a_s * (1 + 0.45 * RTOL_CERTIFY)
        rep = pb.check(prim, below)
        if _ok(rep, pb.limit):
            lo, m_lo = below, _margin(rep, pb.limit)
            rep = pb.check(prim, above)
            if not _ok(rep, pb.limit):
                hi, m_hi = above, _margin(rep, pb.limit)
            else:  # the cone solver's own tolerance: finish with the checker
                lo, m_lo = above, _margin(rep, pb.limit)
            break
        hi, m_hi = below, _margin(rep, pb.limit)
        extra = (extra + _worst_times(rep, prim, pb.limit))[-NLP_EXTRA_SAMPLES:]
    br = _bracket_by_search(pb, prim, lo, m_lo, hi, m_hi, _cap(prim, v), extra)
    return _refine(pb, prim, br).lo


# -- boundaries over omega -----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Boundary:
    """Certified feasibility boundaries of "A times shape" over a range of tempi (Figs. 4-6).

    Attributes
    ----------
    omegas : (W,) array, rad/s
    thrust_limit : (W,) array, m
        First amplitude at which the collective-thrust test, eq. (18), fails (the dark gray edge).
    motor_limit : (W,) array, m
        First amplitude at which a single-rotor limit, eq. (12), fails (the light gray edge);
        never above ``thrust_limit``.
    """

    omegas: np.ndarray
    thrust_limit: np.ndarray
    motor_limit: np.ndarray

    def __post_init__(self) -> None:
        for name in ("omegas", "thrust_limit", "motor_limit"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim != 1 or arr.shape != np.shape(self.omegas):
                raise InvalidInput(f"Boundary.{name}", getattr(self, name),
                                   f"a 1-D array of the length of omegas ({np.size(self.omegas)})")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k).tolist() for k in ("omegas", "thrust_limit", "motor_limit")}


def _scales_with_omega(prim: FourierPrimitive) -> bool:
    """Thrust depends on A W^2 alone when the phase interval does not move with W."""
    periods = prim.duration / prim.period
    return prim.t0 == 0.0 or abs(periods - round(periods)) < 1e-12


def _thrust_curve(pb: _Problem, shape: FourierPrimitive, omegas: np.ndarray) -> np.ndarray:
    """Eq. (18) boundary at each omega; s_ddot = A W^2 (unit shape at W = 1), so A W^2 is constant."""
    if _scales_with_omega(shape):
        w_ref = float(omegas[np.argmin(np.abs(omegas - shape.omega))])
        try:
            u = _first_boundary(pb, shape.with_omega(w_ref)).lo * w_ref**2
        except _Unbounded:
            return np.full(omegas.size, np.inf)
        # round down by one ulp-sized relative step so every point stays on the certified side
        return u / omegas**2 * (1 - 1e-12)
    out = np.empty(omegas.size)
    for i, w in enumerate(omegas):
        try:
            out[i] = _first_boundary(pb, shape.with_omega(float(w))).lo
        except _Unbounded:
            out[i] = np.inf
    return out


def _continuation_seeds(br: _Bracket, prim: FourierPrimitive, frac_prev: np.ndarray | None,
                        w_prev: float | None, w: float, omegas: np.ndarray, order: np.ndarray,
                        done: int) -> tuple[list[float], np.ndarray | None]:
    """Sample times for the next omega: where each of the ten bounds was tightest here, and where
    it will be, extrapolated linearly from the last two omegas (bounds matched by index)."""
    if br.report is None:
        return list(br.times[-NLP_EXTRA_SAMPLES:]), None
    frac = np.array([(b.time - prim.t0) / prim.duration for b in br.report.bounds])
    seeds = list(frac)
    if frac_prev is not None and w_prev is not None and done < omegas.size and w != w_prev:
        w_next = float(omegas[order[done]])
        step = (frac - frac_prev + 0.5) % 1.0 - 0.5  # shortest way round the period
        seeds += list((frac + step * (w_next - w) / (w - w_prev)) % 1.0)
    return seeds[:NLP_EXTRA_SAMPLES], frac


# -- continuation in omega: predictor, Newton corrector on the checker's margins, certification -------
_ROWS = {"motors": np.arange(10), "thrust": np.arange(2)}  # rows of the checker's bounds per limit


@dataclasses.dataclass
class _Tracked:
    """What the continuation carries from one omega to the next."""

    rows: np.ndarray  # (J,) int: which of the checker's ten bounds each tracked time belongs to
    frac: np.ndarray  # (J,) float: the tracked times, as fractions of the interval
    history: list[tuple[float, float]]  # (omega, certified A) of the last omegas

    def predict(self, w: float) -> float:
        """A at ``w`` from A W^2 extrapolated over the last PREDICTOR_POINTS omegas."""
        pts = self.history[-PREDICTOR_POINTS:]
        ws = np.array([p[0] for p in pts])
        us = np.array([p[1] * p[0] ** 2 for p in pts])
        u = float(np.polyval(np.polyfit(ws, us, len(pts) - 1), w)) if len(pts) > 1 else us[0]
        return u / w**2 if u > 0 else pts[-1][1] * (pts[-1][0] / w) ** 2

    def add(self, base: int, rows: Sequence[int], frac: Sequence[float]) -> None:
        """Track more times; the ``base`` first (one per bound) stay, the oldest others go."""
        keep = TRACK_MAX_TIMES - base
        self.rows = np.concatenate([self.rows[:base], np.concatenate(
            [self.rows[base:], np.asarray(rows, dtype=int)])[-keep:]])
        self.frac = np.concatenate([self.frac[:base], np.concatenate(
            [self.frac[base:], np.asarray(frac, dtype=float)])[-keep:]])


def _tracked_from(rep: FeasibilityReport, prim: FourierPrimitive, limit: str,
                  extra: _Tracked | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The checker's minima of the limit's bounds first, then the extra tracked times (deduplicated
    against them), as (rows, fractions)."""
    rows = _ROWS[limit]
    frac = np.array([(rep.bounds[r].time - prim.t0) / prim.duration for r in rows])
    if extra is not None:  # the times the checker added, less those that joined a bound's minimum
        seen = list(zip(rows.tolist(), frac.tolist(), strict=True))
        for r, f in zip(extra.rows[rows.size:].tolist(), extra.frac[rows.size:].tolist(), strict=True):
            if all(r != r2 or abs(f - f2) > TRACK_SAME for r2, f2 in seen):
                seen.append((r, f))
        seen = seen[:TRACK_MAX_TIMES]
        rows = np.array([r for r, _ in seen], dtype=int)
        frac = np.array([f for _, f in seen])
    return rows, frac


def _whole_periods(prim: FourierPrimitive) -> bool:
    periods = prim.duration / prim.period
    return periods >= 1 and abs(periods - round(periods)) < 1e-12


class _Scaled:
    """"A times ``shape``" as the checker's signals read it, without building a new primitive per
    Newton step (a primitive validates its coefficients): every derivative is linear in A, only
    the position keeps a0 (eq. 2)."""

    def __init__(self, shape: FourierPrimitive, amplitude: float):
        self.shape, self.amplitude = shape, amplitude

    def derivatives_flat(self, t: np.ndarray, lo: int, hi: int) -> np.ndarray:
        out = self.shape.derivatives_flat(t, lo, hi) * self.amplitude
        if lo == 0:
            out[:, :3] += (1.0 - self.amplitude) * self.shape.a0
        return out

    def derivatives(self, t: np.ndarray, max_order: int) -> np.ndarray:
        flat = self.derivatives_flat(t, 0, max_order)
        return flat.reshape(flat.shape[0], max_order + 1, 3).transpose(1, 0, 2)


def _tracked_margins(pb: _Problem, prim: FourierPrimitive, amp: float, t: np.ndarray,
                     rows: np.ndarray) -> np.ndarray:
    """Margin j of "amp times ``prim``" at time t_j, m/s^2: true values at real times."""
    return _margin_signals(_Scaled(prim, amp), pb.vehicle, t, pb.yaw, 2)[0][rows, np.arange(rows.size)]


def _correct(pb: _Problem, prim: FourierPrimitive, amp: float, rows: np.ndarray,
             frac: np.ndarray) -> tuple[float, np.ndarray] | None:
    """Newton's method on the tracked margins m_j(A, t_j) of the checker's own signals.

    Each tracked time moves to the minimum of the quadratic model of its margin in t (exact first
    and second time derivatives); A moves to the first root over j of the linear models in A of
    those minima. Returns the converged (A, fractions), or None when it does not converge.

    Notes
    -----
    The values are true values of the margins at real times, so the root is never below the
    first boundary of the tracked bounds; the checker then decides (see :func:`_track`).
    """
    t0, dur = prim.t0, prim.duration
    wrap = _whole_periods(prim)
    max_dt = TRACK_MAX_STEP * prim.time_scale
    t = t0 + dur * frac
    cols = np.arange(rows.size)
    for _ in range(TRACK_ITERATIONS):
        m, m1, m2 = (s[rows, cols] for s in _margin_signals(_Scaled(prim, amp), pb.vehicle, t, pb.yaw, 4))
        m_up = _tracked_margins(pb, prim, amp * (1 + SLOPE_STEP), t, rows)
        slope = (m_up - m) / (amp * SLOPE_STEP)
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(m2 > 0, -m1 / m2, 0.0)
        # a flat margin (the circle's constant thrust) has no minimum to step to
        dt = np.clip(dt, -max_dt, max_dt)
        if not wrap:
            dt = np.clip(t + dt, t0, t0 + dur) - t
        m_min = m + m1 * dt + 0.5 * m2 * dt * dt
        down = slope < 0
        if not np.any(down) or not np.all(np.isfinite(m_min[down])):
            return None
        a_new = float(np.min(amp - m_min[down] / slope[down]))
        if not math.isfinite(a_new) or a_new <= 0:
            return None
        a_new = min(max(a_new, 0.5 * amp), 2.0 * amp)
        t = t + dt
        if wrap:
            t = t0 + np.mod(t - t0, dur)
        if abs(a_new - amp) <= TRACK_RTOL * amp:
            return a_new, (t - t0) / dur
        amp = a_new
    return None


def _track(pb: _Problem, prim: FourierPrimitive, tr: _Tracked, w: float) -> _Bracket | None:
    """The certified first boundary at ``w`` by predictor and corrector, or None (the NLP decides).

    The corrector's root A is certified by the checker: it must accept A (1 - 0.45 RTOL_CERTIFY)
    and reject A (1 + 0.45 RTOL_CERTIFY). When it accepts neither, its worst times join the tracked
    ones and the corrector runs again.
    """
    amp = tr.predict(w)
    for _ in range(TRACK_ROUNDS):
        res = _correct(pb, prim, amp, tr.rows, tr.frac)
        if res is None:
            return None
        amp, tr.frac = res
        lo, hi = amp * (1 - 0.45 * RTOL_CERTIFY), amp * (1 + 0.45 * RTOL_CERTIFY)
        rep = pb.check(prim, lo)
        if not _ok(rep, pb.limit):
            bad = [r for r in _ROWS[pb.limit] if rep.bounds[r].margin < 0]
            tr.add(_ROWS[pb.limit].size, bad, [(rep.bounds[r].time - prim.t0) / prim.duration for r in bad])
            amp = lo
            continue
        # a negative margin at a real time is a certain violation: hi needs no search
        m_hi = float(np.min(_tracked_margins(pb, prim, hi, prim.t0 + prim.duration * tr.frac, tr.rows)))
        if not m_hi < 0:
            rep_hi = pb.check(prim, hi)
            if _ok(rep_hi, pb.limit):
                return None  # the tracked margins missed the root
            m_hi = _margin(rep_hi, pb.limit)
        return _Bracket(lo, hi, _margin(rep, pb.limit), m_hi, [], rep)
    return None


def trace_boundary(shape: FourierPrimitive, vehicle: Vehicle | str, omegas: Any, yaw: Any = 0.0,
                   progress: Callable[[int, int], None] | None = None) -> Boundary:
    """Thrust and single-rotor boundaries of "A times ``shape``" at each omega, by continuation.

    Parameters
    ----------
    shape : FourierPrimitive
    vehicle : Vehicle or str
    omegas : (W,) array_like, rad/s, > 0
    yaw : float or FourierYaw
    progress : callable, optional
        ``progress(done, total)`` after each omega.

    Returns
    -------
    Boundary

    Notes
    -----
    Predictor and corrector in omega: the predictor extrapolates A W^2 over the last omegas; the
    corrector is Newton's method on the checker's own margin functions at the tracked times of
    each bound's minimum (the times move to the minima with the exact time derivatives, A to the
    first root). Each point is certified: the checker accepts A, and A (1 + RTOL_CERTIFY) has a
    negative margin at a real time (a certain violation; the checker is asked when the tracked
    times do not show one). When the checker finds a violation the tracked times missed, its
    time joins them; the NLP of :func:`max_amplitude` starts the curve and takes over wherever
    the corrector does not converge. The thrust curve is ``u / W^2`` with u certified once (eqs. 17-18
    depend on the path only through s_ddot = A W^2 x shape'' (W t)), when the interval starts at 0
    or spans whole periods.
    """
    omegas, v, progress = _sweep_inputs(shape, vehicle, omegas, progress)
    motors = _Problem(v, yaw, "motors")
    _hover_ok(motors, shape)
    thrust = _thrust_curve(_Problem(v, yaw, "thrust"), shape, omegas)
    order = np.argsort(omegas)
    motor = np.empty(omegas.size)
    guess: float | None = None
    seeds: list[float] = []
    w_prev = None
    frac_prev: np.ndarray | None = None
    tracked: _Tracked | None = None
    for done, i in enumerate(order, start=1):
        w = float(omegas[i])
        prim = shape.with_omega(w)
        try:
            br = None
            if tracked is not None:
                br = _track(motors, prim, tracked, w)
                if br is not None:
                    br = _first_below(motors, prim, br)
            if br is None:  # the first omega, or the corrector gave up: the NLP and the checker
                capped = math.isfinite(thrust[i]) and _scales_with_omega(shape)
                cap = thrust[i] * (1 + 1e-3) if capped else None
                g0 = None if guess is None else guess * (w_prev / w) ** 2
                br = _first_boundary(motors, prim, g0, seeds, cap)
            motor[i] = min(br.lo, thrust[i])
            seeds, frac_prev = _continuation_seeds(br, prim, frac_prev, w_prev, w, omegas, order, done)
            guess, w_prev = br.lo, w
            rep = br.report if br.report is not None else motors.check(prim, br.lo)
            rows, frac = _tracked_from(rep, prim, motors.limit, tracked)
            history = ([] if tracked is None else tracked.history)[-PREDICTOR_POINTS + 1:] + [(w, br.lo)]
            tracked = _Tracked(rows, frac, history)
        except _Unbounded:
            motor[i] = np.inf
        if progress is not None:
            progress(done, omegas.size)
    return Boundary(omegas=omegas, thrust_limit=thrust, motor_limit=motor)


# -- the map ---------------------------------------------------------------------------------------------
def feasibility_map(shape: FourierPrimitive, vehicle: Vehicle | str, amplitudes: Any, omegas: Any,
                    yaw: Any = 0.0, progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """Feasibility of "A times ``shape``" on a grid: what Figs. 4-6 shade.

    Parameters
    ----------
    shape : FourierPrimitive
    vehicle : Vehicle or str
    amplitudes : (M,) array_like, m, >= 0
    omegas : (W,) array_like, rad/s, > 0
    yaw : float or FourierYaw
    progress : callable, optional
        ``progress(done, total)`` after each omega column.

    Returns
    -------
    (M, W) int array
        0 feasible; 1 infeasible by single rotors only (eq. 12; light gray); 2 infeasible by
        collective thrust (eq. 18; dark gray). A cell is what :func:`quadopt.check` says of it:
        2 if not ``thrust_feasible``, else 1 if not ``feasible`` (a singular attitude counts as 1).

    Notes
    -----
    The feasible amplitudes need not form one interval, so no boundary is assumed: amplitudes
    beyond the certified thrust limit of the convex program are dark gray (the upper thrust bound
    is convex in A); every other cell is screened with sampled margins of all its amplitudes at once
    (a negative sample is a true violation; a margin larger than the sampling-error bound, which
    is estimated from second differences with a safety factor, counts as a pass) and the checker
    decides the cells in between.
    """
    amps = _grid("amplitudes", amplitudes, positive=False)
    omegas, v, progress = _sweep_inputs(shape, vehicle, omegas, progress)
    pb = _Problem(v, yaw, "motors")
    out = np.empty((amps.size, omegas.size), dtype=int)
    u_max = math.inf
    if _scales_with_omega(shape):
        # above this A W^2 the thrust exceeds 4 f_max for sure (convex in A, checker-rejected)
        u_max = thrust_limit_convex(shape, v) * shape.omega**2 * (1 + 2 * RTOL_CERTIFY)
    def dense(prim: FourierPrimitive) -> np.ndarray:
        per_feature = SCREEN_SAMPLES_PER_FEATURE * SCREEN_REFINE
        return _sample_times(prim, per_feature, 2 * per_feature, True)

    for j, w in enumerate(omegas):
        prim = shape.with_omega(float(w))
        col = np.full(amps.size, 2)
        live = np.flatnonzero(amps * w**2 <= u_max)
        if live.size:
            tc, mc = pb.screen(prim, amps[live])
            unsure = np.flatnonzero((tc == 0) | ((tc == 1) & (mc == 0)))
            if unsure.size:  # a denser screen of the few cells near a limit, before the checker
                tc[unsure], mc[unsure] = pb.screen(prim, amps[live[unsure]], t=dense(prim))
            cls = np.where(tc == -1, 2, np.where(mc == -1, 1, 0))
            for k in np.flatnonzero((tc == 0) | ((tc == 1) & (mc == 0))):
                rep = pb.check(prim, float(amps[live[k]]))
                cls[k] = 2 if not rep.thrust_feasible else (0 if rep.feasible else 1)
            col[live] = cls
        out[:, j] = col
        if progress is not None:
            progress(j + 1, omegas.size)
    return out
