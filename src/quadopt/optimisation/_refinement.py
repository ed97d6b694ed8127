"""Stage 2 of the repair, the loop: IPOPT on the active samples, the checker, and the samples and
backoff refined where the checker disagrees, until it certifies; then a polish towards the intent."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.optimisation._coefficients import _base_phases, _with_coefficients, parseval_distance
from quadopt.optimisation._rotor_nlp import WARM_START, _bounds
from quadopt.optimisation._scaling import SCALE_XTOL
from quadopt.optimisation._solvers import NlpResult, Status, solve_ipopt
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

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
#: With omega free, ties in distance (several tempos reach it) are broken towards the intent's
#: tempo by this weight (relative to the intent's own mean square oscillation) on
#: ((omega - omega_intent) / omega_intent)^2; small enough to move the distance by ~1e-6 of it.
#: (When the unchanged shape flies at some tempo in range, the fastest such tempo is found directly.).
OMEGA_TIE = 1e-6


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


@dataclasses.dataclass
class _Samples:
    """The sample phases of one repair: the base phases, then the checker's times as they come.

    ``active`` marks the samples whose rotor rows IPOPT carries (see :data:`ACTIVE_FRACTION`);
    ``used`` is the number of phases filled in ``pool``.
    """

    pool: np.ndarray
    active: np.ndarray
    used: int

    @classmethod
    def start(cls, base: np.ndarray) -> _Samples:
        pool = np.concatenate([base, np.zeros(ADD_PER_REFINEMENT * 2 ** (SLOT_TIERS - 1))])
        return cls(pool, np.zeros(pool.size, dtype=bool), base.size)

    def add_checker_times(self, cand: FourierPrimitive, times: list[float], wrap: bool) -> bool:
        """Add the phases of ``times`` (s) not already sampled; True when any was added."""
        added = False
        for t_add in times[:ADD_PER_REFINEMENT]:
            ph = cand.omega * t_add
            if wrap:
                ph = math.fmod(ph, 2 * math.pi)
            if self.used >= self.pool.size or np.min(np.abs(self.pool[:self.used] - ph)) < PHASE_TOL:
                continue
            self.pool[self.used] = ph
            self.active[self.used] = True  # the checker's times are violated: always in
            self.used += 1
            added = True
        return added


def _solve_active(intent: FourierPrimitive, veh: Vehicle, yaw: Any, nlp_for, samples: _Samples,
                  x: np.ndarray, bounds_x: tuple[np.ndarray, np.ndarray], w: np.ndarray,
                  backoff: float, lam: dict[int, np.ndarray] | None):
    """One IPOPT solve on the active samples, warm-started from the multipliers ``lam`` of the
    samples carried over. Returns the result and the new multipliers by sample index."""
    active, pool = samples.active, samples.pool
    if not active[:samples.used].any():  # nothing near a limit: keep one sample so IPOPT has rows
        active[0] = True
    kept = np.flatnonzero(active[:samples.used])
    slots = _slot_tier(kept.size)
    nlp = nlp_for(slots, warm=lam is not None and WARM_START)
    phases = np.full(slots, pool[kept[0]])
    phases[: kept.size] = pool[kept]
    on = np.arange(slots) < kept.size
    c0 = np.vstack([intent.a, intent.b])
    rms2 = 0.5 * float(np.sum(w * c0**2))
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
    res: NlpResult = solve_ipopt(nlp.solver, x, lbx=bounds_x[0], ubx=bounds_x[1], lbg=lbg, ubg=ubg,
                                 p=np.concatenate([np.ravel(v) for v in p]), lam_g0=lam0)
    return res, {int(i): res.lam_g[4 * j: 4 * j + 4] for j, i in enumerate(kept)}


def _variable_bounds(nlp_for, size: int, omega_bounds: tuple[float, float]):
    """lbx, ubx of the optimiser's variables: the scale in [0, 1], a free omega within its bounds."""
    lbx = np.full(size, -np.inf)
    ubx = np.full(size, np.inf)
    if nlp_for.mode == "scale":
        lbx[0], ubx[0] = 0.0, 1.0
    if nlp_for.omega_free:
        lbx[-1], ubx[-1] = omega_bounds
    return lbx, ubx


def _solve_refined(intent: FourierPrimitive, veh: Vehicle, yaw: Any, nlp_for, x0: np.ndarray,
                   w: np.ndarray, omega_bounds: tuple[float, float]) -> _Outcome:
    """IPOPT on the active samples, then the checker; add the checker's worst times as samples
    (and back the sampled bounds off by its violation) until it certifies. ``nlp_for(slots)``
    gives the solver."""
    samples = _Samples.start(_base_phases(intent, yaw, nlp_for.omega_free))
    bounds_x = _variable_bounds(nlp_for, x0.size, omega_bounds)
    backoff = BACKOFF
    out = _Outcome()
    x = x0
    lam: dict[int, np.ndarray] | None = None
    last_bad = None
    _grow_active(_candidate(intent, nlp_for, x)[0], veh, yaw, samples.pool[:samples.used],
                 samples.active[:samples.used])
    for it in range(MAX_REFINEMENTS + 1):
        res, lam = _solve_active(intent, veh, yaw, nlp_for, samples, x, bounds_x, w, backoff, lam)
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
        start = samples.used
        added = samples.add_checker_times(cand, _refinement_times(cand, veh, yaw, rep),
                                          wrap=nlp_for.omega_free or hasattr(yaw, "value"))
        # samples that the new optimum brought near a limit join the active set
        added |= _grow_active(cand, veh, yaw, samples.pool[:start], samples.active[:start])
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

