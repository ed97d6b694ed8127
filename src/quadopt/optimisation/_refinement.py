"""Stage 2 of the repair, the loop: IPOPT on the active samples, the checker, and the samples and
backoff refined where the checker disagrees, until it certifies; then a polish towards the intent."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport
from quadopt.optimisation._bracket import Bracket, Checker, shrink
from quadopt.optimisation._coefficients import _base_phases, _with_coefficients, parseval_distance
from quadopt.optimisation._rotor_nlp import _bounds
from quadopt.optimisation._settings import RepairSettings
from quadopt.optimisation._solvers import NlpResult, Status, solve_ipopt
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive


@dataclasses.dataclass
class _Outcome:
    primitive: FourierPrimitive | None = None
    report: FeasibilityReport | None = None
    status: Status = Status.FAILED
    native: str = ""
    iterations: int = 0  # IPOPT iterations, all solves
    solves: int = 0  # IPOPT solves
    refinements: int = 0
    scale: float | None = None
    backoff: float = 0.0
    polished: bool = False


def _slot_tier(samples: int, sizes: tuple[int, ...]) -> int:
    """The solver size (sample slots) for ``samples`` active samples: the smallest of ``sizes``
    that holds them, doubling beyond the last. A solver is built once per size."""
    for size in sizes:
        if size >= samples:
            return size
    size = sizes[-1]
    while size < samples:
        size *= 2
    return size


def _grow_active(cand: FourierPrimitive, veh: Vehicle, yaw: Any, phases: np.ndarray,
                 active: np.ndarray, fraction: float, envelope: Any = None) -> bool:
    """Mark active (in place) every sample at which some rotor's slack at ``cand`` is below
    ``fraction`` of f_max - f_min (the rotor forces, and with motor lag the commands, through the
    one copy of the physics; see :attr:`RepairSettings.active_fraction`), or an envelope row's
    below ``fraction`` of its scale. True when the set grew."""
    slack = _rotor_slacks(cand, veh, phases / cand.omega, yaw).min(axis=0)  # phase = omega t
    near = slack < fraction * (veh.f_max - veh.f_min)
    if envelope is not None:
        near |= (_envelope_slacks(cand, veh, phases / cand.omega, yaw, envelope) < fraction).any(axis=0)
    new = near & ~active
    active |= new
    return bool(new.any())


@dataclasses.dataclass
class _Samples:
    """The sample phases of one repair: the base phases, then the checker's times as they come.

    ``active`` marks the samples whose rotor rows IPOPT carries (see
    :attr:`RepairSettings.active_fraction`); ``used`` is the number of phases filled in ``pool``.
    """

    pool: np.ndarray
    active: np.ndarray
    used: int

    @classmethod
    def start(cls, base: np.ndarray, settings: RepairSettings) -> _Samples:
        spare = settings.add_per_refinement * 2 ** (settings.slot_tiers - 1)
        pool = np.concatenate([base, np.zeros(spare)])
        return cls(pool, np.zeros(pool.size, dtype=bool), base.size)

    def add_checker_times(self, cand: FourierPrimitive, times: list[float], wrap: bool,
                          settings: RepairSettings) -> bool:
        """Add the phases of ``times`` (s) not already sampled; True when any was added."""
        added = False
        for t_add in times[:settings.add_per_refinement]:
            ph = cand.omega * t_add
            if wrap:
                ph = math.fmod(ph, 2 * math.pi)
            near = np.min(np.abs(self.pool[:self.used] - ph)) < settings.phase_tol
            if self.used >= self.pool.size or near:
                continue
            self.pool[self.used] = ph
            self.active[self.used] = True  # the checker's times are violated: always in
            self.used += 1
            added = True
        return added


def _solve_active(intent: FourierPrimitive, veh: Vehicle, yaw: Any, nlp_for, samples: _Samples,
                  x: np.ndarray, bounds_x: tuple[np.ndarray, np.ndarray], w: np.ndarray,
                  backoff: float, lam: dict[int, np.ndarray] | None, settings: RepairSettings,
                  env_backoff: float = 0.0):
    """One IPOPT solve on the active samples, warm-started from the multipliers ``lam`` of the
    samples carried over; the envelope's rows (if any) are kept ``env_backoff`` times their scales
    inside. Returns the result and the new multipliers by sample index."""
    active, pool = samples.active, samples.pool
    if not active[:samples.used].any():  # nothing near a limit: keep one sample so IPOPT has rows
        active[0] = True
    kept = np.flatnonzero(active[:samples.used])
    slots = _slot_tier(kept.size, settings.slot_sizes)
    warm = lam is not None and settings.warm_start
    phases = np.full(slots, pool[kept[0]])
    phases[: kept.size] = pool[kept]
    on = np.arange(slots) < kept.size
    c0 = np.vstack([intent.a, intent.b])
    rms2 = 0.5 * float(np.sum(w * c0**2))
    p = [phases, c0.T.ravel(), w.T.ravel(), [intent.omega], [settings.omega_tie * rms2]]
    if yaw.constant is None:
        p.append(yaw.derivatives(phases / intent.omega, 3 if veh.has_lag else 2).T.ravel())
    lbg, ubg, _ = _bounds(veh, on, backoff)
    env = getattr(nlp_for, "envelope", None)  # its rows (>= 0) follow the rotors', R per slot
    rows = 0 if env is None else len(env.limits())
    n_env = rows * slots
    if rows:
        p.append(np.asarray(intent.a0, dtype=float))
        inside = np.tile(env_backoff * np.asarray(env.row_scales()), slots)
        lbg = np.concatenate([lbg, np.where(np.repeat(on, rows), inside, -np.inf)])
        ubg = np.concatenate([ubg, np.full(n_env, np.inf)])
    blocks = 2 if veh.has_lag else 1  # rotor rows, then (with lag) command rows, 4 per slot each
    lam0 = None
    if warm:  # the multipliers of the samples carried over (the envelope's start from zero)
        lam0 = np.zeros((blocks, slots, 4))
        for j, i in enumerate(kept):
            lam0[:, j] = np.reshape(lam.get(int(i), 0.0) * np.ones(4 * blocks), (blocks, 4))
        lam0 = lam0.ravel()
        if n_env:
            lam0 = np.concatenate([lam0, np.zeros(n_env)])
    pv = np.concatenate([np.ravel(v) for v in p])
    spent = 0
    for method in settings.rotor_solvers:  # each the fallback of the one before, from the same start
        nlp = nlp_for(slots, warm=warm, method=method)
        res: NlpResult = solve_ipopt(nlp.solver, x, lbx=bounds_x[0], ubx=bounds_x[1], lbg=lbg, ubg=ubg,
                                     p=pv, lam_g0=lam0, status=nlp.method.status)
        spent += res.iterations
        res = dataclasses.replace(res, native_status=f"{nlp.method.name}: {res.native_status}",
                                  iterations=spent)
        if res.status.ok and np.all(np.isfinite(res.x)):
            break
    per = res.lam_g[:blocks * slots * 4].reshape(blocks, slots, 4)
    return res, {int(i): per[:, j].ravel() for j, i in enumerate(kept)}


def _variable_bounds(nlp_for, size: int, omega_bounds: tuple[float, float]):
    """lbx, ubx of the optimiser's variables: the scale in [0, 1], a free omega within its bounds."""
    lbx = np.full(size, -np.inf)
    ubx = np.full(size, np.inf)
    if nlp_for.mode == "scale":
        lbx[0], ubx[0] = 0.0, 1.0
    if nlp_for.omega_free:
        lbx[-1], ubx[-1] = omega_bounds
    return lbx, ubx


def _solve_refined(intent: FourierPrimitive, checker: Checker, nlp_for, x0: np.ndarray, w: np.ndarray,
                   omega_bounds: tuple[float, float], settings: RepairSettings) -> _Outcome:
    """IPOPT on the active samples, then the checker; add the checker's worst times as samples
    (and back the sampled bounds off by its violation) until it certifies. ``nlp_for(slots)``
    gives the solver."""
    veh, yaw, cfg = checker.vehicle, checker.yaw, settings
    samples = _Samples.start(_base_phases(intent, yaw, nlp_for.omega_free, cfg), cfg)
    bounds_x = _variable_bounds(nlp_for, x0.size, omega_bounds)
    backoff = cfg.backoff
    env_backoff = cfg.backoff / (veh.f_max - veh.f_min)  # relative, as the rotors' start
    out = _Outcome()
    x = x0
    lam: dict[int, np.ndarray] | None = None
    last_bad = None
    env = checker.envelope
    _grow_active(_candidate(intent, nlp_for, x)[0], veh, yaw, samples.pool[:samples.used],
                 samples.active[:samples.used], cfg.active_fraction, env)
    for it in range(cfg.max_refinements + 1):
        res, lam = _solve_active(intent, veh, yaw, nlp_for, samples, x, bounds_x, w, backoff, lam, cfg,
                                 env_backoff)
        out.iterations += res.iterations
        out.solves += 1
        out.status, out.native = res.status, res.native_status
        out.refinements = it
        if res.status in (Status.INFEASIBLE, Status.FAILED) or not np.all(np.isfinite(res.x)):
            return out
        x = res.x
        cand, scale = _candidate(intent, nlp_for, x)
        rep = None  # the checker's report of this round, if the grid screen leaves it to it
        times, violation = _screen(cand, veh, yaw, cfg, last=it == cfg.max_refinements)
        if times is None:  # the grid does not show a violation: the checker decides
            rep = checker(cand)
            out.primitive, out.report, out.scale = cand, rep, scale
            if rep.feasible:
                out.backoff = backoff
                if last_bad is not None:
                    _polish(intent, checker, nlp_for, x, out, cfg)
                return out
            if rep.singular is not None:
                return out
            times, violation = _refinement_times(cand, veh, yaw, rep, cfg), -min(rep.margin, 0.0)
        last_bad = x
        start = samples.used
        added = samples.add_checker_times(cand, times, nlp_for.omega_free or yaw.constant is not None, cfg)
        # samples that the new optimum brought near a limit join the active set
        added |= _grow_active(cand, veh, yaw, samples.pool[:start], samples.active[:start],
                              cfg.active_fraction, env)
        if not added or it + 1 >= cfg.points_only_refinements:
            # capped: beyond it the sampled problem no longer resembles the true one (the rotor
            # margin is < 0 here unless only the envelope failed: then the rotors keep theirs)
            backoff = min(backoff + cfg.backoff_growth * max(violation, 0.0),
                          cfg.max_backoff * min(G / 4 - veh.f_min, veh.f_max - G / 4))
            worst = min((e.relative for e in rep.envelope), default=0.0) if rep is not None else 0.0
            env_backoff = min(env_backoff + cfg.backoff_growth * -min(worst, 0.0), cfg.max_backoff)
    return out


def _screen(cand: FourierPrimitive, veh: Vehicle, yaw: Any, settings: RepairSettings,
            last: bool) -> tuple[list[float] | None, float]:
    """The refinement times and the violation (m/s^2) without the checker, when the grid of
    :func:`_grid_minima` already shows a rotor limit violated (a sampled slack is a true value, so
    a negative one is a certain violation: the checker would reject); (None, NaN) otherwise, and
    always on the ``last`` round (whose answer must carry the checker's report) or without
    ``settings.screen_refinements``. The violation found on the grid is at most the true one."""
    if last or not settings.screen_refinements:
        return None, math.nan
    times, lowest = _grid_minima(cand, veh, yaw, dataclasses.replace(settings, near_active=0.0))
    if not lowest < 0.0 or not times:  # NaN (undefined attitude) or nothing violated on the grid
        return None, math.nan
    return times, -lowest


def _refinement_times(cand: FourierPrimitive, veh: Vehicle, yaw: Any, rep: FeasibilityReport,
                      settings: RepairSettings) -> list[float]:
    """Times to add as samples after the checker rejected ``cand``, most violated first.

    The checker's worst time of each violated bound first (exact minima); then every local minimum
    of a rotor's slack below ``near_active`` on a grid of ``grid_per_harmonic`` N points per period
    (the rotor forces through the one copy of the physics): the checker reports one minimum per
    bound, and a second peak of the same bound would otherwise cost a re-solve of its own. The
    grid only proposes samples; the checker still decides.
    """
    times = [b.time for b in sorted(rep.violations, key=lambda b: b.margin)]
    times += [e.time for e in sorted(rep.envelope, key=lambda e: e.relative) if e.margin < 0]
    return times + _grid_minima(cand, veh, yaw, settings)[0]


def _grid_minima(cand: FourierPrimitive, veh: Vehicle, yaw: Any,
                 settings: RepairSettings) -> tuple[list[float], float]:
    """The times of every local minimum of a rotor's slack below ``near_active`` on the grid of
    :func:`_refinement_times`, lowest first, and the lowest slack on the grid, m/s^2 (NaN where
    the grid meets an undefined attitude)."""
    periods = max(1.0, cand.duration / cand.period)
    m = int(math.ceil(periods * settings.grid_per_harmonic * cand.n_harmonics))
    t = cand.t0 + np.linspace(0.0, cand.duration, m, endpoint=False)
    slack = _rotor_slacks(cand, veh, t, yaw)  # (8 or 16, m)
    left, right = np.roll(slack, 1, axis=1), np.roll(slack, -1, axis=1)  # periodic grid
    r, c = np.nonzero((slack <= left) & (slack < right) & (slack < settings.near_active))
    order = np.argsort(slack[r, c], kind="stable")
    lowest = float(np.min(slack)) if np.all(np.isfinite(slack)) else math.nan
    return [float(t[k]) for k in c[order]], lowest


def _rotor_slacks(cand: FourierPrimitive, veh: Vehicle, t: np.ndarray, yaw: Any) -> np.ndarray:
    """The single-rotor slacks at times ``t`` (m/s^2), (8, T): f_max - f_i, f_i - f_min; with motor
    lag (16, T), the command slacks too: sqrt(f_max) r_i - u_i, u_i - sqrt(f_min) r_i. Through
    :func:`quadopt.physics.signals` (the one copy of the physics)."""
    from quadopt.physics.signals import signals
    from quadopt.trajectories.fourier import as_yaw

    sig = signals(cand, veh, np.asarray(t, dtype=float), as_yaw(yaw), 2)
    f = sig.motors[0]  # (4, T)
    parts = [veh.f_max - f, f - veh.f_min]
    if veh.has_lag:
        u, r = sig.commands[0], sig.roots[0]
        parts += [math.sqrt(veh.f_max) * r - u, u - math.sqrt(veh.f_min) * r]
    return np.concatenate(parts, axis=0)


def _envelope_slacks(cand: FourierPrimitive, veh: Vehicle, t: np.ndarray, yaw: Any,
                     envelope: Any) -> np.ndarray:
    """The envelope's rows at times ``t`` over their scales (:meth:`Envelope.row_scales`), (R, T):
    through :func:`quadopt.physics.envelope.envelope_jets`, as the checker evaluates them."""
    from quadopt.checking._envelope import envelope_rows
    from quadopt.trajectories.fourier import as_yaw

    rows = envelope_rows(cand, veh, np.asarray(t, dtype=float), as_yaw(yaw), 2, envelope)[0]
    return rows / np.asarray(envelope.row_scales())[:, None]


def _candidate(intent: FourierPrimitive, nlp: Any, x: np.ndarray):
    n = intent.n_harmonics
    omega = float(x[-1]) if nlp.omega_free else intent.omega
    if nlp.mode == "coef":
        return _with_coefficients(intent, x[: 6 * n].reshape(3, 2 * n).T, omega), None
    c = float(x[0])
    return _with_coefficients(intent, c * np.vstack([intent.a, intent.b]), omega), c


def _polish(intent: FourierPrimitive, checker: Checker, nlp: Any, x: np.ndarray, out: _Outcome,
            settings: RepairSettings) -> None:
    """Move a certified answer that the backoff left inside the limits back towards the intent,
    along the straight line in the optimiser's variables, as far as the checker allows (the
    bracketing search on its certified margin). Only ever shortens the distance; every step is
    checked."""
    target = np.vstack([intent.a, intent.b]).T.ravel() if nlp.mode == "coef" else np.array([1.0])
    if nlp.omega_free:
        target = np.concatenate([target, [x[-1]]])  # the tempo stays where IPOPT put it

    def evaluate(lam: float):
        # the far end exactly (x + (target - x) is not target in floating point): at a fixed
        # tempo it is the intent, whose report the checker already holds
        cand, scale = _candidate(intent, nlp, target if lam == 1.0 else x + lam * (target - x))
        if lam != 1.0 and settings.screen_refinements:
            lowest = _grid_minima(cand, checker.vehicle, checker.yaw, settings)[1]
            if lowest < 0.0:  # a certain violation: rejected without the checker
                return False, lowest, None
        ok, m, rep = checker.verdict(cand)
        return ok, m, (cand, scale, rep)

    ok_end, m_end, _ = evaluate(1.0)
    if ok_end or out.report is None or out.report.margin <= settings.polish_min:
        return
    br = shrink(evaluate, Bracket(0.0, 1.0, out.report.margin, m_end), xtol=settings.scale_xtol,
                mtol=settings.polish_margin)
    if br.info is None:  # nothing accepted beyond the start
        return
    cand, scale, rep = br.info
    if rep.feasible and parseval_distance(intent, cand) <= parseval_distance(intent, out.primitive):
        out.primitive, out.report, out.scale = cand, rep, scale
        out.polished = True
