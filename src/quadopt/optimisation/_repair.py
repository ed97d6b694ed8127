"""Repair: the nearest primitive the vehicle can fly to a choreographer's intent.

The choreographer writes a primitive (eq. 2) the vehicle cannot fly. :func:`repair` returns the
closest primitive it can fly, in the L2 sense over one period, keeping what was fixed: the tempo
``"omega"`` (set by the music; the default), the centre ``"a0"``, or the ``"shape"`` (then only one
common scale of the oscillation may change).

Two stages, as designed:

1. **Thrust-only projection, convex** (cvxpy/Clarabel). For a fixed omega the acceleration is
   linear in the coefficients (eq. 2), so the upper collective-thrust bound of eq. (13),
   ``||s_ddot + g e3|| <= 4 f_max``, is a second-order cone in them. The lower bound
   ``||s_ddot + g e3|| >= 4 f_min`` is not convex; it is replaced by the stronger, linear
   ``z_ddot + g >= 4 f_min`` (which implies it). The objective is the Parseval distance, so the
   projection is exact for the sampled problem.
2. **Single rotors, nonlinear** (CasADi/IPOPT) from that warm start: the rotor forces of eq. (12)
   through the one copy of the physics (:func:`quadopt.dynamics.casadi_rigid_body`) at sample
   phases. The checker certifies the result over the whole interval; where it disagrees, its worst
   times are added to the samples and IPOPT solves again, until the checker accepts.

The result is never called feasible unless :func:`quadopt.check` accepts it (against the limits
shrunk by ``margin``). A certified pure scaling of the intent is computed alongside, so a repair is
never farther from the intent than the best such scaling found.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Any, Iterable

import numpy as np

from quadopt._validate import finite_float
from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.errors import InvalidInput
from quadopt.optimisation._solvers import NlpResult, Status, cvxpy_status, make_ipopt, solve_ipopt
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw, fourier_basis

__all__ = ["RepairResult", "ThrustProjection", "repair", "thrust_projection", "STATUSES",
           "OMEGA_BOUNDS"]

#: What can be fixed.
FIXABLE = ("omega", "a0", "shape")
#: The repair's own outcomes (see :class:`RepairResult`).
STATUSES = ("already_feasible", "repaired", "repaired_suboptimal", "impossible", "not_certified")
#: When omega is free it moves within these factors of the intent's omega: at most twice as slow
#: or twice as fast (a tempo change a choreographer can still set to the music, half/double time).
OMEGA_BOUNDS = (0.5, 2.0)
#: Base samples per period of the highest harmonic (and at least MIN_SAMPLES per period).
#: With a constant yaw the limits depend on the phase only, so the optimiser may slide the whole
#: pattern to put its peaks between samples: refinement therefore does two things, adds the
#: checker's worst times and backs every sampled bound off by the violation the checker found.
SAMPLES_PER_HARMONIC = 12
MIN_SAMPLES = 24
#: Re-solves with refined samples before the repair gives up as "not_certified".
MAX_REFINEMENTS = 10
#: Sample times added per re-solve (the worst violated bounds first; at most the ten bounds).
ADD_PER_REFINEMENT = 10
#: Grid points per period and harmonic on which :func:`_refinement_times` looks for every local
#: minimum of a rotor's slack (rotor forces carry harmonics well above N: they are nonlinear).
GRID_PER_HARMONIC = 64
#: Local minima of a rotor's slack below this (m/s^2) on that grid are proposed as samples: the
#: violated ones. (0.01 m/s^2, which adds near-active peaks too, gave the same answers on
#: benchmarks/bench_repair.py's intents.)
NEAR_ACTIVE = 0.0
#: Re-solves that only add samples before the bounds are also backed off (a pattern that does
#: not slide is certified by added samples alone, at no cost in distance).
POINTS_ONLY_REFINEMENTS = 3
#: Samples the checker may add: ADD_PER_REFINEMENT * 2**(SLOT_TIERS - 1).
SLOT_TIERS = 4
#: An active set of samples: IPOPT carries a sample's rotor rows only where some rotor's slack, at
#: the warm start or at a later solution of the same repair, is below this fraction of
#: f_max - f_min (once in, a sample stays in; the checker's added times are always in). Far samples
#: cannot bind, and IPOPT's cost per iteration grows with its rows; a dropped sample that an
#: optimum brings near a limit joins in the next refinement, and the checker certifies the result
#: anyway. On benchmarks/bench_repair.py's intents: 0.1 gave the distances of the full sample set;
#: 0.05 and 0.02 were no faster in the median and made IPOPT wander on some intents (random #4:
#: 490-685 iterations, a distance up to 87 % larger); 0.25 was ~25 % slower.
ACTIVE_FRACTION = 0.1
#: Solver sizes (sample slots); the spare slots are unbounded.
SLOT_SIZES = (8, 12, 16, 24, 32, 48, 64, 96, 128)
#: A certified answer with more slack than this (m/s^2) after backing off is polished back towards
#: the intent along a line, as far as the checker allows.
POLISH_MIN = 1e-6
#: The optimiser works on limits shrunk by this much more than ``margin``, m/s^2, so that an
#: optimum on a sampled bound (IPOPT's constraint tolerance is 1e-10) still passes the checker.
BACKOFF = 1e-7
#: After a failed certification the backoff grows by this factor times the checker's violation
#: (> 1: the peak between samples moves when the bounds move).
BACKOFF_GROWTH = 1.5
#: The backoff may use at most this fraction of the hover's slack to the rotor limits.
MAX_BACKOFF = 0.5
#: A refinement phase this close (rad) to an existing sample counts as the same sample.
PHASE_TOL = 1e-9
#: Scales scanned (evenly in [0, 1)) before the boundary of the pure scaling is refined: a
#: feasible pocket narrower than 1/SCALE_SCAN between two infeasible grid scales is not found.
SCALE_SCAN = 16
#: Bisection (Brent) tolerance on the scale of the oscillation, relative.
SCALE_XTOL = 1e-10
#: With omega free, ties in distance (several tempos reach it) are broken towards the intent's
#: tempo by this weight (relative to the intent's own mean square oscillation) on
#: ((omega - omega_intent) / omega_intent)^2; small enough to move the distance by ~1e-6 of it.
#: (When the unchanged shape flies at some tempo in range, the fastest such tempo is found directly.).
OMEGA_TIE = 1e-6
#: Coefficient changes smaller than this (m) are not listed as "changed" in the summary.
SHOW_TOL = 5e-5


# -- the result ---------------------------------------------------------------------------------------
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
    status : str
        One of :data:`STATUSES`: "already_feasible" (unchanged, distance 0); "repaired" (the
        optimiser converged and the checker certifies it); "repaired_suboptimal" (certified, but the
        optimiser did not confirm optimality: e.g. IPOPT stopped at an "acceptable" level, or the
        best pure scaling was returned instead); "impossible" (nothing within what is fixed passes
        the checker: see ``reason``); "not_certified" (no certified answer was found).
    reason : str
        Why, in words.
    iterations : int
        Optimiser iterations over all solves (Clarabel and IPOPT), plus checker calls of the scale
        search.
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
    """

    intent: FourierPrimitive
    primitive: FourierPrimitive
    report: FeasibilityReport
    distance: float
    status: str
    reason: str
    iterations: int
    refinements: int
    solve_time: float
    vehicle: Vehicle
    fixed: tuple[str, ...]
    margin: float
    scale: float | None = None

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise InvalidInput("RepairResult.status", self.status, "one of " + ", ".join(STATUSES))
        if self.status in ("already_feasible", "repaired", "repaired_suboptimal") \
                and not self.report.feasible:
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
            "status": self.status, "reason": self.reason, "feasible": self.feasible,
            "distance": self.distance, "iterations": self.iterations,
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
        "clarabel" or "ipopt".
    """

    primitive: FourierPrimitive
    status: Status
    objective: float
    iterations: int
    solve_time: float
    backend: str


# -- inputs -------------------------------------------------------------------------------------------
def _fixed(fixed: Any) -> tuple[str, ...]:
    if isinstance(fixed, str):
        fixed = (fixed,)
    try:
        items = tuple(fixed)
    except TypeError as e:
        raise InvalidInput("fixed", fixed, "a tuple of names from " + ", ".join(FIXABLE)) from e
    for f in items:
        if f not in FIXABLE:
            raise InvalidInput("fixed", fixed, "names from " + ", ".join(repr(x) for x in FIXABLE))
    return tuple(dict.fromkeys(items))


def _weights(weights: Any, n: int) -> np.ndarray:
    """Per-coefficient weights, (2N, 3), on [a_1..a_N; b_1..b_N].

    ``weights`` maps "a", "b" (a number, or an array broadcastable to (N, 3)) and "x", "y", "z"
    (a number per axis) onto multipliers of the Parseval terms; "a0" is accepted for
    completeness (the centre never enters the limits, so the repair never moves it).
    """
    w = np.ones((2 * n, 3))
    if weights is None:
        return w
    if not isinstance(weights, dict):
        raise InvalidInput("weights", weights, 'a dict with keys from "a", "b", "a0", "x", "y", "z"')
    for key, value in weights.items():
        field = f"weights[{key!r}]"
        if key in ("a", "b"):
            try:
                arr = np.broadcast_to(np.asarray(value, dtype=float), (n, 3))
            except (TypeError, ValueError) as e:
                raise InvalidInput(field, value, f"a number or an array broadcastable to ({n}, 3)") from e
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise InvalidInput(field, value, "finite weights > 0")
            rows = slice(0, n) if key == "a" else slice(n, 2 * n)
            w[rows] *= arr
        elif key in ("x", "y", "z"):
            w[:, "xyz".index(key)] *= finite_float(field, value, positive=True)
        elif key == "a0":
            finite_float(field, value, positive=True)
        else:
            raise InvalidInput("weights", key, 'keys from "a", "b", "a0", "x", "y", "z"')
    return w


def _certification_vehicle(vehicle: Vehicle, margin: float) -> Vehicle:
    margin = finite_float("margin", margin, nonnegative=True)
    if margin == 0.0:
        return vehicle
    if not (4 * (vehicle.f_min + margin) < G < 4 * (vehicle.f_max - margin)):
        hi = min(G / 4 - vehicle.f_min, vehicle.f_max - G / 4)
        raise InvalidInput("margin", margin,
                           f"a margin < {hi:.4g} m/s^2 so that the vehicle can still hover within the "
                           f"shrunk limits 4 (f_min + margin) < g < 4 (f_max - margin)")
    return vehicle.shrunk(margin)


def parseval_distance(p: FourierPrimitive, q: FourierPrimitive) -> float:
    """RMS of ``s_p - s_q`` over one period, m, on the time-normalised paths (Parseval):
    ``sqrt(|a0 - a0'|^2 + 1/2 sum_k |a_k - a_k'|^2 + |b_k - b_k'|^2)``."""
    d0 = np.sum((p.a0 - q.a0) ** 2)
    dk = 0.5 * (np.sum((p.a - q.a) ** 2) + np.sum((p.b - q.b) ** 2))
    return float(math.sqrt(d0 + dk))


def _with_coefficients(intent: FourierPrimitive, coef: np.ndarray,
                       omega: float | None = None) -> FourierPrimitive:
    n = intent.n_harmonics
    p = dataclasses.replace(intent, a=coef[:n], b=coef[n:])
    return p if omega is None or omega == intent.omega else p.with_omega(omega)


def _base_phases(intent: FourierPrimitive, yaw: Any, omega_free: bool) -> np.ndarray:
    """Sample phases omega t: one period for a constant yaw (the limits depend on the phase
    only), the checked interval for a varying yaw (they depend on the time too)."""
    n = max(MIN_SAMPLES, SAMPLES_PER_HARMONIC * intent.n_harmonics)
    if hasattr(yaw, "value") or omega_free:
        return np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    periods = max(1, math.ceil(intent.duration / intent.period - 1e-9))
    t = intent.t0 + np.linspace(0.0, intent.duration, n * periods + 1)
    return intent.omega * t


# -- stage 1: the convex thrust-only projection (cvxpy / Clarabel) ---------------------------------------
@functools.lru_cache(maxsize=32)
def _thrust_socp(n: int, samples: int):
    """A parametrised cvxpy problem (DPP), built once per (N, S): cvxpy's canonicalisation is
    then reused for every intent."""
    import cvxpy as cp

    coef = cp.Variable((2 * n, 3))
    basis2 = cp.Parameter((samples, 2 * n))  # omega^2 * d^2/dphase^2 basis: coef -> acceleration
    sqrt_w = cp.Parameter((2 * n, 3), nonneg=True)
    w_target = cp.Parameter((2 * n, 3))  # sqrt_w * target as one (a product of parameters is not DPP)
    f_hi = cp.Parameter(nonneg=True)
    f_lo = cp.Parameter(nonneg=True)
    acc = basis2 @ coef
    lift = acc + np.tile([0.0, 0.0, G], (samples, 1))
    cons = [cp.norm(lift, 2, axis=1) <= f_hi,  # eq. (17) in conic form: ||s_ddot + g e3|| <= 4 f_max
            lift[:, 2] >= f_lo]  # implies ||s_ddot + g e3|| >= 4 f_min (conservative)
    # Parseval: mean square over a period = 1/2 sum of squared coefficient differences.
    objective = cp.Minimize(0.5 * cp.sum_squares(cp.multiply(sqrt_w, coef) - w_target))
    return cp.Problem(objective, cons), (coef, basis2, w_target, sqrt_w, f_hi, f_lo)


def _clarabel_projection(intent: FourierPrimitive, vehicle: Vehicle, phases: np.ndarray,
                         w: np.ndarray):
    import cvxpy as cp

    n = intent.n_harmonics
    prob, (coef, basis2, w_target, sqrt_w, f_hi, f_lo) = _thrust_socp(n, len(phases))
    basis2.value = intent.omega**2 * fourier_basis(phases, n, 2)
    sqrt_w.value = np.sqrt(w)
    w_target.value = sqrt_w.value * np.vstack([intent.a, intent.b])
    f_hi.value = vehicle.thrust_max
    f_lo.value = vehicle.thrust_min
    start = time.perf_counter()
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as e:
        return None, Status.FAILED, math.nan, 0, time.perf_counter() - start, str(e)
    elapsed = time.perf_counter() - start
    status = cvxpy_status(prob.status)
    iters = int(getattr(prob.solver_stats, "num_iters", 0) or 0)
    value = None if coef.value is None else np.array(coef.value)
    obj = float(prob.value) if status.ok else math.nan
    return value, status, obj, iters, elapsed, str(prob.status)


def _ipopt_thrust_projection(intent: FourierPrimitive, vehicle: Vehicle, phases: np.ndarray,
                             w: np.ndarray):
    """The same sampled convex problem through IPOPT and the one copy of the physics."""
    import casadi as ca

    from quadopt.optimisation._constraints import fourier_derivatives, sampled_limits

    n = intent.n_harmonics
    c0 = np.vstack([intent.a, intent.b])
    coef = ca.MX.sym("coef", 2 * n, 3)
    lim = sampled_limits(vehicle, coef, intent.omega, phases, n, 0.0)
    acc = fourier_derivatives(coef, intent.omega, phases, n, 2)
    g = ca.vertcat(ca.vec(lim.thrust), ca.vec(acc[2, :]) + G)
    s = len(phases)
    lbg = np.concatenate([np.full(s, -np.inf), np.full(s, vehicle.thrust_min)])
    ubg = np.concatenate([np.full(s, vehicle.thrust_max), np.full(s, np.inf)])
    f = 0.5 * ca.sum1(ca.vec(ca.DM(w) * (coef - ca.DM(c0)) ** 2))
    solver = make_ipopt(ca.vec(coef), f, g)
    res = solve_ipopt(solver, c0.T.ravel(), lbg=lbg, ubg=ubg)
    return res.x.reshape(3, 2 * n).T, res


def thrust_projection(intent: FourierPrimitive, vehicle: Vehicle, *, margin: float = 0.0,
                      weights: dict | None = None, backend: str = "clarabel",
                      phases: np.ndarray | None = None) -> ThrustProjection:
    """Stage 1 of :func:`repair`: the nearest primitive whose sampled collective thrust is within
    the limits (omega fixed).

    Parameters
    ----------
    intent : FourierPrimitive
    vehicle : Vehicle
    margin : float, m/s^2
        Shrinks each rotor's [f_min, f_max] by this much (the thrust limits by four times it).
    weights : dict, optional
        As for :func:`repair`.
    backend : {"clarabel", "ipopt"}
        Clarabel through cvxpy solves the SOCP; IPOPT solves the same sampled problem through
        :func:`quadopt.dynamics.casadi_rigid_body` (a cross-check of the conic form).
    phases : (S,) array, optional
        Sample phases omega t, rad; by default :data:`SAMPLES_PER_HARMONIC` N evenly over a period.

    Notes
    -----
    ``min 1/2 sum_k w |c_k - c_k'|^2`` s.t. ``||s_ddot(phi_j) + g e3|| <= 4 f_max`` (eq. 13, a
    second-order cone: s_ddot is linear in the coefficients, eq. 2) and ``z_ddot + g >= 4 f_min``
    (linear; implies the lower bound of eq. 13).
    """
    if not isinstance(intent, FourierPrimitive):
        raise InvalidInput("intent", intent, "a FourierPrimitive")
    veh = _certification_vehicle(vehicle, margin)
    w = _weights(weights, intent.n_harmonics)
    if phases is None:
        phases = _base_phases(intent, 0.0, omega_free=True)
    phases = np.asarray(phases, dtype=float)
    if backend == "clarabel":
        coef, status, obj, iters, elapsed, _ = _clarabel_projection(intent, veh, phases, w)
        if coef is None:
            coef = np.vstack([intent.a, intent.b])
    elif backend == "ipopt":
        coef, res = _ipopt_thrust_projection(intent, veh, phases, w)
        status, obj, iters, elapsed = res.status, res.objective, res.iterations, res.solve_time
    else:
        raise InvalidInput("backend", backend, "'clarabel' or 'ipopt'")
    return ThrustProjection(_with_coefficients(intent, coef), status, obj, iters, elapsed, backend)


# -- stage 2: single rotors (CasADi / IPOPT), sample phases as parameters ----------------------------------
def _symbolic_derivatives(coef: Any, omega: Any, phases: Any, n: int, order: int):
    """As :func:`quadopt.constraints.fourier_derivatives`, with the phases a CasADi symbol, so that
    one solver serves every refinement of the samples: (3, S).

    The basis is :func:`quadopt.primitive.fourier_basis` written in CasADi operations
    (``d^r cos(x) = cos(x + r pi/2)``); the test suite checks the two agree.
    """
    import casadi as ca

    k = ca.DM(np.arange(1, n + 1, dtype=float)).T  # (1, N)
    arg = ca.mtimes(phases, k) + order * (math.pi / 2)  # (S, N)
    gain = ca.diag(ca.DM(np.arange(1, n + 1, dtype=float) ** order))
    basis = ca.horzcat(ca.mtimes(ca.cos(arg), gain), ca.mtimes(ca.sin(arg), gain))
    return (omega**order * ca.mtimes(basis, coef)).T


@dataclasses.dataclass(frozen=True)
class _Nlp:
    solver: Any
    slots: int
    n: int
    mode: str  # "coef" (coefficients free) or "scale" (one common scale)
    omega_free: bool
    varying_yaw: bool


#: IPOPT for the rotor stage. A quasi-Newton Hessian: the exact one costs ~50 us per sample per
#: iteration in CasADi's virtual machine (about 5000 instructions of the rigid body), and the
#: limited-memory one reaches the same optima in about as many iterations (benchmarks/bench_repair.py).
#: The tolerances are looser than IPOPT_DEFAULTS: the checker, not IPOPT, decides feasibility, and
#: the sampled bounds are backed off by BACKOFF > constr_viol_tol. tol 1e-6 (was 1e-8) saves ~7 %
#: of the iterations on benchmarks/bench_repair.py's intents at the same distances (4 digits);
#: IPOPT's "acceptable" levels saved a little more but report Solved_To_Acceptable_Level, which is
#: "repaired_suboptimal", so they stay off.
#: "expand" turns the MX graph into SX, whose virtual machine evaluates the rigid body about a third
#: faster here (Fig. 1 at T = 4 s: 0.56 -> 0.39 s).
NLP_OPTIONS = {"expand": True, "ipopt.mu_strategy": "adaptive",
               "ipopt.hessian_approximation": "limited-memory",
               "ipopt.tol": 1e-6, "ipopt.constr_viol_tol": 1e-9}
WARM_START = True
#: Re-solves after a refinement start from the last primal-dual point.
WARM_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.mu_init": 1e-6}


def _geometry_key(v: Vehicle) -> tuple:
    return (v.mass, v.arm_length, tuple(v.inertia.tolist()), v.k, v.configuration)


_NLP_CACHE: dict[tuple, _Nlp] = {}


def _rotor_nlp(vehicle: Vehicle, n: int, slots: int, mode: str, omega_free: bool,
               yaw_value: float | None, warm: bool = False) -> _Nlp:
    """IPOPT on the sampled limits (12)-(13), built once per vehicle geometry, N, slot count, mode
    and constant yaw (the limits themselves are bounds, passed per solve).

    Parameters p: phases (slots), target coefficients (2N x 3), weights (2N x 3), the intent's
    omega, the tie weight, and for a varying yaw its (alpha, alpha', alpha'') per slot.
    """
    key = (_geometry_key(vehicle), n, slots, mode, omega_free, yaw_value, warm)
    hit = _NLP_CACHE.get(key)
    if hit is not None:
        return hit
    import casadi as ca

    from quadopt.physics.dynamics import casadi_rigid_body

    phases = ca.MX.sym("phases", slots)
    target = ca.MX.sym("target", 2 * n, 3)
    w = ca.MX.sym("w", 2 * n, 3)
    omega0 = ca.MX.sym("omega0")
    tie = ca.MX.sym("tie")
    params = [phases, ca.vec(target), ca.vec(w), omega0, tie]
    xs = []
    if mode == "coef":
        cvar = ca.MX.sym("coef", 2 * n, 3)
        coef = cvar
        xs.append(ca.vec(cvar))
        objective = 0.5 * ca.sum1(ca.vec(w * (coef - target) ** 2))
    else:
        scale = ca.MX.sym("scale")
        coef = scale * target
        xs.append(scale)
        objective = 0.5 * (1 - scale) ** 2 * ca.sum1(ca.vec(w * target**2))
    if omega_free:
        omega = ca.MX.sym("omega")
        xs.append(omega)
        objective = objective + tie * ((omega - omega0) / omega0) ** 2
    else:
        omega = omega0
    acc, jerk, snap = (_symbolic_derivatives(coef, omega, phases, n, r) for r in (2, 3, 4))
    if yaw_value is None:
        yaw_d = ca.MX.sym("yaw", 3, slots)
        params.append(ca.vec(yaw_d))
        out = casadi_rigid_body(vehicle, yaw=None).map(slots)(acc, jerk, snap, yaw_d)
    else:
        out = casadi_rigid_body(vehicle, yaw=yaw_value).map(slots)(acc, jerk, snap)
    # Rotors only, slot by slot: the rotor forces sum to the thrust (the mixer inverts eq. 8,
    # sum f_i = f), so 4 f_min <= f <= 4 f_max (eq. 13) follows from eq. (12) at every sample, and
    # the thrust rows would only make every IPOPT iteration dearer (its cost grows with the rows).
    g = ca.vec(out[1])
    solver = make_ipopt(ca.vertcat(*xs), objective, g, params=ca.vertcat(*params),
                        options={**NLP_OPTIONS, **(WARM_OPTIONS if warm else {})})
    nlp = _Nlp(solver, slots, n, mode, omega_free, yaw_value is None)
    _NLP_CACHE[key] = nlp
    return nlp


@dataclasses.dataclass(frozen=True, eq=False)
class _NlpFamily:
    """The solvers of one repair problem, one per sample count (built on first use, cached)."""

    vehicle: Vehicle
    n: int
    mode: str
    omega_free: bool
    yaw_value: float | None

    def __call__(self, slots: int, warm: bool = False) -> _Nlp:
        return _rotor_nlp(self.vehicle, self.n, slots, self.mode, self.omega_free, self.yaw_value,
                          warm)


def _bounds(vehicle: Vehicle, active: np.ndarray, backoff: float):
    """lbg, ubg for the rotor rows of :func:`_rotor_nlp`: inactive slots are unbounded."""
    slots = active.size
    lb_m = np.repeat(np.where(active, vehicle.f_min + backoff, -np.inf), 4)
    ub_m = np.repeat(np.where(active, vehicle.f_max - backoff, np.inf), 4)
    return lb_m, ub_m, slots


@dataclasses.dataclass
class _Outcome:
    primitive: FourierPrimitive | None = None
    report: FeasibilityReport | None = None
    status: Status = Status.FAILED
    native: str = ""
    iterations: int = 0
    refinements: int = 0
    scale: float | None = None
    backoff: float = 0.0
    polished: bool = False


def _slot_tier(samples: int) -> int:
    """The solver size (sample slots) for ``samples`` active samples: the smallest of
    :data:`SLOT_SIZES` that holds them, doubling beyond it. A solver is built once per size."""
    for size in SLOT_SIZES:
        if size >= samples:
            return size
    size = SLOT_SIZES[-1]
    while size < samples:
        size *= 2
    return size


def _grow_active(cand: FourierPrimitive, veh: Vehicle, yaw: Any, phases: np.ndarray,
                 active: np.ndarray) -> bool:
    """Mark active (in place) every sample at which some rotor's slack at ``cand`` is below
    :data:`ACTIVE_FRACTION` of f_max - f_min (the rotor forces through the one copy of the
    physics). True when the set grew."""
    from quadopt.physics.dynamics import rotor_forces

    f = rotor_forces(cand, veh, phases / cand.omega, yaw)  # (S, 4); phase = omega t
    slack = np.minimum(f - veh.f_min, veh.f_max - f).min(axis=1)
    new = (slack < ACTIVE_FRACTION * (veh.f_max - veh.f_min)) & ~active
    active |= new
    return bool(new.any())


def _solve_refined(intent: FourierPrimitive, veh: Vehicle, yaw: Any, nlp_for, x0: np.ndarray,
                   w: np.ndarray, omega_bounds: tuple[float, float]) -> _Outcome:
    """IPOPT on the active samples, then the checker; add the checker's worst times as samples
    (and back the sampled bounds off by its violation) until it certifies. ``nlp_for(slots)``
    gives the solver."""
    base = _base_phases(intent, yaw, nlp_for.omega_free)
    pool = np.concatenate([base, np.zeros(ADD_PER_REFINEMENT * 2 ** (SLOT_TIERS - 1))])
    active = np.zeros(pool.size, dtype=bool)
    used = base.size
    c0 = np.vstack([intent.a, intent.b])
    rms2 = 0.5 * float(np.sum(w * c0**2))
    backoff = BACKOFF
    out = _Outcome()
    lbx = np.full(x0.size, -np.inf)
    ubx = np.full(x0.size, np.inf)
    if nlp_for.mode == "scale":
        lbx[0], ubx[0] = 0.0, 1.0
    if nlp_for.omega_free:
        lbx[-1], ubx[-1] = omega_bounds
    x = x0
    lam: dict[int, np.ndarray] | None = None
    last_bad = None
    _grow_active(_candidate(intent, nlp_for, x)[0], veh, yaw, pool[:used], active[:used])
    for it in range(MAX_REFINEMENTS + 1):
        if not active[:used].any():  # nothing near a limit: keep one sample so IPOPT has rows
            active[0] = True
        kept = np.flatnonzero(active[:used])
        slots = _slot_tier(kept.size)
        nlp = nlp_for(slots, warm=lam is not None and WARM_START)
        phases = np.full(slots, pool[kept[0]])
        phases[: kept.size] = pool[kept]
        on = np.arange(slots) < kept.size
        p = [phases, c0.T.ravel(), w.T.ravel(), [intent.omega], [OMEGA_TIE * rms2]]
        if nlp.varying_yaw:
            p.append(yaw.derivatives(phases / intent.omega, 2).T.ravel())
        lbg, ubg, _ = _bounds(veh, on, backoff)
        lam0 = None
        if lam is not None and WARM_START:  # the multipliers of the samples carried over
            lam0 = np.zeros((slots, 4))
            for j, i in enumerate(kept):
                lam0[j] = lam.get(int(i), 0.0)
            lam0 = lam0.ravel()
        res: NlpResult = solve_ipopt(nlp.solver, x, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg,
                                     p=np.concatenate([np.ravel(v) for v in p]), lam_g0=lam0)
        lam = {int(i): res.lam_g[4 * j: 4 * j + 4] for j, i in enumerate(kept)}
        out.iterations += res.iterations
        out.status, out.native = res.status, res.native_status
        out.refinements = it
        if res.status in (Status.INFEASIBLE, Status.FAILED) or not np.all(np.isfinite(res.x)):
            return out
        x = res.x
        cand, scale = _candidate(intent, nlp_for, x)
        rep = check(cand, veh, yaw)
        out.primitive, out.report, out.scale = cand, rep, scale
        if rep.feasible:
            out.backoff = backoff
            if last_bad is not None:
                _polish(intent, veh, yaw, nlp_for, x, out)
            return out
        if rep.singular is not None:
            return out
        last_bad = x
        added = False
        start = used
        for t_add in _refinement_times(cand, veh, yaw, rep)[:ADD_PER_REFINEMENT]:
            ph = cand.omega * t_add
            if nlp_for.omega_free or hasattr(yaw, "value"):
                ph = math.fmod(ph, 2 * math.pi)
            if used >= pool.size or np.min(np.abs(pool[:used] - ph)) < PHASE_TOL:
                continue
            pool[used] = ph
            active[used] = True  # the checker's times are violated: always in
            used += 1
            added = True
        # samples that the new optimum brought near a limit join the active set
        added |= _grow_active(cand, veh, yaw, pool[:start], active[:start])
        if not added or it + 1 >= POINTS_ONLY_REFINEMENTS:
            # capped: beyond it the sampled problem no longer resembles the true one
            backoff = min(backoff + BACKOFF_GROWTH * -rep.margin,
                          MAX_BACKOFF * min(G / 4 - veh.f_min, veh.f_max - G / 4))
    return out


def _refinement_times(cand: FourierPrimitive, veh: Vehicle, yaw: Any,
                      rep: FeasibilityReport) -> list[float]:
    """Times to add as samples after the checker rejected ``cand``, most violated first.

    The checker's worst time of each violated bound first (exact minima); then every local minimum
    of a rotor's slack below :data:`NEAR_ACTIVE` on a grid of :data:`GRID_PER_HARMONIC` N points
    per period (the rotor forces through the one copy of the physics): the checker reports one
    minimum per bound, and a second peak of the same bound would otherwise cost a re-solve of
    its own. The grid only proposes samples; the checker still decides.
    """
    from quadopt.physics.dynamics import rotor_forces

    times = [b.time for b in sorted(rep.violations, key=lambda b: b.margin)]
    periods = max(1.0, cand.duration / cand.period)
    m = int(math.ceil(periods * GRID_PER_HARMONIC * cand.n_harmonics))
    t = cand.t0 + np.linspace(0.0, cand.duration, m, endpoint=False)
    f = rotor_forces(cand, veh, t, yaw)  # (m, 4)
    slack = np.concatenate([veh.f_max - f, f - veh.f_min], axis=1).T  # (8, m)
    left, right = np.roll(slack, 1, axis=1), np.roll(slack, -1, axis=1)  # periodic grid
    r, c = np.nonzero((slack <= left) & (slack < right) & (slack < NEAR_ACTIVE))
    order = np.argsort(slack[r, c], kind="stable")
    times += [float(t[k]) for k in c[order]]
    return times


def _candidate(intent: FourierPrimitive, nlp: Any, x: np.ndarray):
    n = intent.n_harmonics
    omega = float(x[-1]) if nlp.omega_free else intent.omega
    if nlp.mode == "coef":
        return _with_coefficients(intent, x[: 6 * n].reshape(3, 2 * n).T, omega), None
    c = float(x[0])
    return _with_coefficients(intent, c * np.vstack([intent.a, intent.b]), omega), c


def _polish(intent: FourierPrimitive, veh: Vehicle, yaw: Any, nlp: Any, x: np.ndarray,
            out: _Outcome) -> None:
    """Move a certified answer that the backoff left inside the limits back towards the intent,
    along the straight line in the optimiser's variables, as far as the checker allows (Brent's
    method on its certified margin). Only ever shortens the distance; every step is checked."""
    from scipy.optimize import brentq

    target = np.vstack([intent.a, intent.b]).T.ravel() if nlp.mode == "coef" else np.array([1.0])
    if nlp.omega_free:
        target = np.concatenate([target, [x[-1]]])  # the tempo stays where IPOPT put it

    def margin(lam: float) -> float:
        out.iterations += 1
        cand, _ = _candidate(intent, nlp, x + lam * (target - x))
        rep = check(cand, veh, yaw)
        return rep.margin if rep.singular is None else -1.0

    if margin(1.0) >= 0 or out.report is None or out.report.margin <= POLISH_MIN:
        return
    lam = brentq(margin, 0.0, 1.0, xtol=SCALE_XTOL)
    for _ in range(60):
        cand, scale = _candidate(intent, nlp, x + lam * (target - x))
        rep = check(cand, veh, yaw)
        out.iterations += 1
        if rep.feasible:
            if parseval_distance(intent, cand) <= parseval_distance(intent, out.primitive):
                out.primitive, out.report, out.scale = cand, rep, scale
                out.polished = True
            return
        lam = max(0.0, lam - SCALE_XTOL)


# -- the pure scaling ----------------------------------------------------------------------------------
def _margin_of(p: FourierPrimitive, veh: Vehicle, yaw: Any) -> float:
    """The checker's certified margin, m/s^2; -1 where the attitude is undefined (singular)."""
    rep = check(p, veh, yaw)
    return rep.margin if rep.singular is None else -1.0


def _largest_feasible(make, lo: float, hi: float, veh: Vehicle, yaw: Any,
                      scan: int) -> tuple[float | None, int]:
    """The largest x in [lo, hi] with ``make(x)`` accepted by the checker, and the number of checker
    calls. ``scan`` + 1 evenly spaced values are tried first and the largest feasible one brackets
    the boundary (with ``scan = 1`` the bracket is [lo, hi]); then Brent's method on the certified
    margin, stepping back until the checker accepts. None when no value tried passes."""
    from scipy.optimize import brentq

    calls = 0

    def f(x: float) -> float:
        nonlocal calls
        calls += 1
        return _margin_of(make(x), veh, yaw)

    grid = np.linspace(lo, hi, scan + 1)
    margins = np.array([f(float(x)) for x in grid])
    ok = np.flatnonzero(margins >= 0)
    if ok.size == 0:
        return None, calls
    i = int(ok[-1])
    if i == grid.size - 1:
        return hi, calls
    a, b = float(grid[i]), float(grid[i + 1])
    if margins[i] == 0.0:
        return a, calls
    x = brentq(f, a, b, xtol=SCALE_XTOL * max(1.0, abs(b)), rtol=4 * np.finfo(float).eps)
    step = SCALE_XTOL * max(1.0, abs(b))
    for _ in range(60):  # Brent's answer may sit a hair on the infeasible side
        if f(x) >= 0:
            return x, calls
        x = max(a, x - step)
    return a, calls


def _best_scale(intent: FourierPrimitive, veh: Vehicle, yaw: Any, scan: bool) -> tuple[float | None, int]:
    """The largest scale c in [0, 1] of the oscillation that the checker accepts (scanning
    :data:`SCALE_SCAN` scales first when ``scan``), and the number of checker calls."""
    return _largest_feasible(intent.scaled, 0.0, 1.0, veh, yaw, SCALE_SCAN if scan else 1)


def _scaling_guard(intent: FourierPrimitive, veh: Vehicle, yaw: Any,
                   distance: float) -> tuple[float | None, int]:
    """A certified scale of the oscillation nearer to the intent than ``distance`` (m), if one is
    found, and the number of checker calls.

    A scale c is at distance (1 - c) rms from the intent (Parseval, the centre kept), so only
    scales above c_eq = 1 - distance / rms can beat an answer at ``distance``. If c_eq passes the
    checker, Brent's method on [c_eq, 1] finds a certified boundary scale there (the intent, scale
    1, fails); if it fails, no scale in the first feasible interval [0, c1] of scales beats the
    answer (c_eq > c1), and None is returned: one checker call in the common case instead of a
    search over [0, 1].
    """
    rms = parseval_distance(intent, intent.scaled(0.0))
    c_eq = 1.0 - distance / rms if rms > 0 else 0.0
    return _largest_feasible(intent.scaled, max(0.0, c_eq), 1.0, veh, yaw, 1)


# -- the front door ------------------------------------------------------------------------------------
def repair(intent: FourierPrimitive, vehicle: Vehicle, fixed: Iterable[str] = ("omega",),
           margin: float = 0.0, yaw: Any = 0.0, weights: dict | None = None, *,
           omega_bounds: tuple[float, float] | None = None) -> RepairResult:
    """The nearest primitive to ``intent`` that ``vehicle`` can fly, keeping what is ``fixed``.

    Parameters
    ----------
    intent : FourierPrimitive
        What the choreographer wants (eq. 2). The repair keeps its number of harmonics, its
        interval (the number of periods when omega moves) and its centre.
    vehicle : Vehicle
    fixed : iterable of {"omega", "a0", "shape"}
        ``"omega"``: keep the tempo (default). ``"a0"``: keep the centre (always kept: the centre
        never enters the limits, eqs. 12-18 use only the derivatives). ``"shape"``: only one common
        scale ``c`` in [0, 1] of the oscillation may change (``intent.scaled(c)``), and the
        tempo is kept (as with ``max_amplitude``) unless ``omega_bounds`` is given. Without
        ``"omega"`` (and without ``"shape"``) the tempo moves within ``omega_bounds`` times the
        intent's.
    margin : float, m/s^2
        Slack kept from every rotor limit: the result is certified against
        ``vehicle.shrunk(margin)`` (real vehicles saturate before the model does, Fig. 7).
    yaw : float or FourierYaw
        Euler yaw alpha, rad, as for :func:`quadopt.check` (kept; a varying yaw needs a fixed omega).
    weights : dict, optional
        Multipliers of the Parseval terms: "a", "b" (a number or an array broadcastable to (N, 3)),
        "x", "y", "z" (per axis). ``distance`` stays the unweighted RMS.
    omega_bounds : (float, float), optional
        Factors of the intent's omega between which a free omega moves (default
        :data:`OMEGA_BOUNDS`, 0.5 and 2). Given with ``fixed=("shape",)``, it frees the tempo.

    Returns
    -------
    RepairResult

    Notes
    -----
    Objective (Parseval, over one period of the time-normalised paths):
    ``mean |s - s'|^2 = |a0 - a0'|^2 + 1/2 sum_k |a_k - a_k'|^2 + |b_k - b_k'|^2``.
    Stage 1 (omega fixed, coefficients free): :func:`thrust_projection` with Clarabel. Stage 2:
    IPOPT with eqs. (12)-(13) at sample phases through :func:`quadopt.dynamics.casadi_rigid_body`,
    refined with the checker's worst times until :func:`quadopt.check` certifies. With
    ``"shape"`` and ``"omega"`` fixed, the scale is the largest the checker accepts
    (a scan, then Brent's method on the certified margin), which is the shape's maximum amplitude.
    With the coefficients free the best pure scaling is computed too and returned if it is nearer.
    """
    start = time.perf_counter()
    if not isinstance(intent, FourierPrimitive):
        raise InvalidInput("intent", intent, "a FourierPrimitive")
    if not isinstance(vehicle, Vehicle):
        raise InvalidInput("vehicle", vehicle, "a quadopt.Vehicle")
    fx = _fixed(fixed)
    margin = finite_float("margin", margin, nonnegative=True)
    veh = _certification_vehicle(vehicle, margin)
    yaw = as_yaw(yaw)
    w = _weights(weights, intent.n_harmonics)
    bounds_given = omega_bounds is not None
    if omega_bounds is None:
        omega_bounds = OMEGA_BOUNDS
    lo_f = finite_float("omega_bounds[0]", omega_bounds[0], positive=True)
    hi_f = finite_float("omega_bounds[1]", omega_bounds[1], positive=True)
    if not lo_f <= 1.0 <= hi_f:
        raise InvalidInput("omega_bounds", omega_bounds, "(low, high) with low <= 1 <= high")
    # "shape": only one common scale changes, so the tempo stays too, unless the caller says how
    # far it may move (omega_bounds): then the scale and the tempo within those bounds
    omega_free = "omega" not in fx and ("shape" not in fx or bounds_given)
    if omega_free and not hasattr(yaw, "value"):
        raise InvalidInput("yaw", yaw, 'a constant yaw when omega is free (fix "omega" for a varying yaw)')
    shape = "shape" in fx

    def result(prim: FourierPrimitive, rep: FeasibilityReport, status: str, reason: str,
               iterations: int = 0, refinements: int = 0, scale: float | None = None) -> RepairResult:
        return RepairResult(intent, prim, rep, parseval_distance(intent, prim), status, reason,
                            iterations, refinements, time.perf_counter() - start, veh, fx, margin,
                            scale)

    first = check(intent, veh, yaw)
    if first.feasible:
        return result(intent, first, "already_feasible",
                      "the checker accepts the intent as it is: nothing to repair")

    # The best pure scaling: the answer when the shape is fixed with the tempo, the start when
    # only the scale and the tempo move, else a guard, searched after IPOPT (see _scaling_guard).
    scan = shape and not omega_free
    c_best, calls = _best_scale(intent, veh, yaw, scan=scan) if shape else (None, 0)
    scaled = None if c_best is None else intent.scaled(c_best)
    scaled_rep = None if scaled is None else check(scaled, veh, yaw)
    if shape and not omega_free:
        if scaled is None:
            hover = check(intent.scaled(0.0), veh, yaw)
            return result(intent, first, "impossible",
                          f"no scale of the oscillation in [0, 1] passes the checker ({calls} "
                          f"scales tried, omega and shape fixed); even hover (scale 0) fails: "
                          f"{hover.singular or hover.binding.describe()}", iterations=calls)
        return result(scaled, scaled_rep, "repaired",
                      f"largest certified scale of the oscillation at omega = {intent.omega:g} rad/s",
                      iterations=calls, scale=c_best)

    iterations = calls
    n = intent.n_harmonics
    yaw_value = float(yaw.value) if hasattr(yaw, "value") else None
    omega_range = (lo_f * intent.omega, hi_f * intent.omega)
    if omega_free:
        # Distance 0 if the unchanged shape flies at some tempo in range: the fastest such tempo
        # up to the intent's (the nearest in tempo, since the intent itself fails).
        w_best, calls = _largest_feasible(intent.with_omega, omega_range[0], intent.omega, veh, yaw,
                                          SCALE_SCAN)
        iterations += calls
        if w_best is not None:
            slow = intent.with_omega(w_best)
            return result(slow, check(slow, veh, yaw), "repaired",
                          f"the unchanged shape flies at omega = {w_best:.6g} rad/s (intent "
                          f"{intent.omega:g} rad/s; the fastest certified tempo in "
                          f"[{omega_range[0]:.4g}, {intent.omega:g}] rad/s)", iterations)
    if shape:  # omega free, one common scale
        nlp = _NlpFamily(vehicle, n, "scale", True, yaw_value)
        x0 = np.array([1.0 if c_best is None else c_best, intent.omega])
        stage1 = ""
    else:
        coef0 = np.vstack([intent.a, intent.b])
        base = _base_phases(intent, yaw, omega_free)
        proj, st1, _, it1, _, native1 = _clarabel_projection(intent, veh, base, w)
        iterations += it1
        stage1 = f"Clarabel thrust-only projection: {native1}"
        warm = proj if (proj is not None and st1 in (Status.SOLVED, Status.ALMOST_SOLVED)) else coef0
        nlp = _NlpFamily(vehicle, n, "coef", omega_free, yaw_value)
        x0 = warm.T.ravel()
        if omega_free:
            x0 = np.concatenate([x0, [intent.omega]])
    out = _solve_refined(intent, veh, yaw, nlp, x0, w, omega_range)
    iterations += out.iterations
    certified = out.report is not None and out.report.feasible
    what = (f"IPOPT: {out.native} after {out.refinements} refinement(s) of the samples"
            + (f" (bounds backed off {out.backoff:.3g} m/s^2" if out.backoff > 2 * BACKOFF else "")
            + ("; then moved back towards the intent as far as the checker allows)" if out.polished
               else ")" if out.backoff > 2 * BACKOFF else "")
            + (f"; {stage1}" if stage1 else ""))
    if certified:
        d_opt = parseval_distance(intent, out.primitive)
        if not shape:
            c_best, calls = _scaling_guard(intent, veh, yaw, d_opt)
            iterations += calls
            scaled = None if c_best is None else intent.scaled(c_best)
            scaled_rep = None if scaled is None else check(scaled, veh, yaw)
        if scaled is not None and parseval_distance(intent, scaled) < d_opt:
            return result(scaled, scaled_rep, "repaired_suboptimal",
                          f"the best pure scaling (c = {c_best:.6g}) is nearer than IPOPT's certified "
                          f"answer ({what})", iterations, out.refinements, c_best)
        status = "repaired" if out.status.ok else "repaired_suboptimal"
        return result(out.primitive, out.report, status,
                      f"certified by the checker over the whole interval; {what}",
                      iterations, out.refinements, out.scale)
    if not shape:
        c_best, calls = _best_scale(intent, veh, yaw, scan=False)
        iterations += calls
        scaled = None if c_best is None else intent.scaled(c_best)
        scaled_rep = None if scaled is None else check(scaled, veh, yaw)
    if scaled is not None:
        return result(scaled, scaled_rep, "repaired_suboptimal",
                      f"IPOPT found no certified answer ({what}); returned the best pure scaling "
                      f"c = {c_best:.6g}", iterations, out.refinements, c_best)
    hover = check(intent.scaled(0.0), veh, yaw)
    if out.status is Status.INFEASIBLE and not hover.feasible:
        return result(intent, first, "impossible",
                      f"IPOPT finds the sampled limits locally infeasible and even hover fails: "
                      f"{hover.singular or hover.binding.describe()}", iterations, out.refinements)
    prim = out.primitive if out.primitive is not None else intent
    rep = out.report if out.report is not None else first
    return result(prim, rep, "not_certified", f"no certified answer: {what}", iterations,
                  out.refinements, out.scale)
