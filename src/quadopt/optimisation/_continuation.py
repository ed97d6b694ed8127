"""Boundaries over omega, by continuation: :func:`trace_boundary` and :class:`Boundary` (Figs. 4-6).

A predictor in omega, and Newton's method on the checker's margins as the corrector; the NLP of
:func:`max_amplitude` starts the curve and takes over wherever the corrector fails.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport
from quadopt.errors import InvalidInput
from quadopt.optimisation._amplitude import _Bracket, _first_below, _first_boundary, _hover_ok, _Unbounded
from quadopt.optimisation._context import (
    _binding,
    _in_limit,
    _margin,
    _ok,
    _Problem,
    _scales_with_omega,
    _whole_periods,
)
from quadopt.optimisation._inputs import Limit, _envelope, _sweep_inputs
from quadopt.optimisation._settings import BoundarySettings, boundary_settings
from quadopt.physics.envelope import Envelope
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["Boundary", "trace_boundary"]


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
    binding : tuple of str
        The limit that binds ``motor_limit`` at each omega, in words: ``"rotor force (rotor 2
        max)"``, ``"motor command (...)"``, ``"collective thrust (...)"`` or, with a safety
        envelope, ``"envelope: horizontal speed max 8"`` (empty where not traced).
    checks : int
        Checker calls spent on the curves (as scipy's ``OptimizeResult.nfev``).
    solves : int
        NLP solves (IPOPT) among them; the corrector gives most points without one.
    iterations : int
        IPOPT iterations plus Newton steps of the continuation's corrector (``nit``).
    """

    omegas: np.ndarray
    thrust_limit: np.ndarray
    motor_limit: np.ndarray
    binding: tuple[str, ...] = ()
    checks: int = 0
    solves: int = 0
    iterations: int = 0

    def __post_init__(self) -> None:
        for name in ("omegas", "thrust_limit", "motor_limit"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim != 1 or arr.shape != np.shape(self.omegas):
                raise InvalidInput(f"Boundary.{name}", getattr(self, name),
                                   f"a 1-D array of the length of omegas ({np.size(self.omegas)})")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def as_dict(self) -> dict[str, Any]:
        curves = {k: getattr(self, k).tolist() for k in ("omegas", "thrust_limit", "motor_limit")}
        return curves | {"binding": list(self.binding), "checks": self.checks, "solves": self.solves,
                         "iterations": self.iterations}


def _thrust_curve(pb: _Problem, shape: FourierPrimitive, omegas: np.ndarray) -> np.ndarray:
    """Eq. (18) boundary at each omega; s_ddot = A W^2 (unit shape at W = 1), so A W^2 is constant."""
    if _scales_with_omega(shape, pb.vehicle):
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
                        done: int, keep: int) -> tuple[list[float], np.ndarray | None]:
    """Sample times for the next omega (``keep`` at most): where each bound was tightest here, and
    where it will be, extrapolated linearly from the last two omegas (bounds matched by index)."""
    if br.report is None:
        return list(br.times[-keep:]), None
    times = [b.time for b in br.report.bounds] + [e.time for e in br.report.envelope]
    frac = np.array([(t - prim.t0) / prim.duration for t in times])
    seeds = list(frac)
    if frac_prev is not None and w_prev is not None and done < omegas.size and w != w_prev:
        w_next = float(omegas[order[done]])
        step = (frac - frac_prev + 0.5) % 1.0 - 0.5  # shortest way round the period
        seeds += list((frac + step * (w_next - w) / (w - w_prev)) % 1.0)
    return seeds[:keep], frac


# -- continuation in omega: predictor, Newton corrector on the checker's margins, certification -------
def _bound_rows(pb: _Problem, rep: FeasibilityReport) -> np.ndarray:
    """Which of the checker's bounds belong to the problem's limit, chosen by their names, and
    every envelope limit: each index is the row in :meth:`_Problem.signals` (the bounds first, as
    in :func:`quadopt.checking._feasibility.margin_signals`, the envelope from its offset)."""
    rows = [i for i, b in enumerate(rep.bounds) if _in_limit(b, pb.limit)]
    if pb.envelope is not None:
        rows += [pb.envelope_offset + j for j in range(len(rep.envelope))]
    return np.array(rows, dtype=int)


def _row_minimum(pb: _Problem, rep: FeasibilityReport, row: int) -> tuple[float, float]:
    """(margin, time) of row ``row`` of :meth:`_Problem.signals` in the checker's report."""
    if row < len(rep.bounds):
        return rep.bounds[row].margin, rep.bounds[row].time
    m = rep.envelope[row - pb.envelope_offset]
    return m.margin, m.time


@dataclasses.dataclass
class _Tracked:
    """What the continuation carries from one omega to the next."""

    rows: np.ndarray  # (J,) int: which of the checker's bounds each tracked time belongs to
    frac: np.ndarray  # (J,) float: the tracked times, as fractions of the interval
    history: list[tuple[float, float]]  # (omega, certified A) of the last omegas

    def predict(self, w: float, points: int) -> float:
        """A at ``w`` from A W^2 extrapolated over the last ``points`` omegas."""
        pts = self.history[-points:]
        ws = np.array([p[0] for p in pts])
        us = np.array([p[1] * p[0] ** 2 for p in pts])
        u = float(np.polyval(np.polyfit(ws, us, len(pts) - 1), w)) if len(pts) > 1 else us[0]
        return u / w**2 if u > 0 else pts[-1][1] * (pts[-1][0] / w) ** 2

    def add(self, base: int, rows: Sequence[int], frac: Sequence[float], max_times: int) -> None:
        """Track more times, ``max_times`` at most; the ``base`` first (one per bound) stay, the
        oldest others go."""
        keep = max_times - base
        self.rows = np.concatenate([self.rows[:base], np.concatenate(
            [self.rows[base:], np.asarray(rows, dtype=int)])[-keep:]])
        self.frac = np.concatenate([self.frac[:base], np.concatenate(
            [self.frac[base:], np.asarray(frac, dtype=float)])[-keep:]])


def _tracked_from(pb: _Problem, rep: FeasibilityReport, prim: FourierPrimitive, cfg: BoundarySettings,
                  extra: _Tracked | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The checker's minima of the limit's bounds first, then the extra tracked times (deduplicated
    against them), as (rows, fractions)."""
    rows = _bound_rows(pb, rep)
    frac = np.array([(_row_minimum(pb, rep, r)[1] - prim.t0) / prim.duration for r in rows])
    if extra is not None:  # the times the checker added, less those that joined a bound's minimum
        seen = list(zip(rows.tolist(), frac.tolist(), strict=True))
        for r, f in zip(extra.rows[rows.size:].tolist(), extra.frac[rows.size:].tolist(), strict=True):
            if all(r != r2 or abs(f - f2) > cfg.track_same for r2, f2 in seen):
                seen.append((r, f))
        seen = seen[:cfg.track_max_times]
        rows = np.array([r for r, _ in seen], dtype=int)
        frac = np.array([f for _, f in seen])
    return rows, frac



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
    return pb.signals(_Scaled(prim, amp), t, 2)[0][rows, np.arange(rows.size)]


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
    cfg = pb.settings
    t0, dur = prim.t0, prim.duration
    wrap = _whole_periods(prim)
    max_dt = cfg.track_max_step * prim.time_scale
    t = t0 + dur * frac
    cols = np.arange(rows.size)
    for _ in range(cfg.track_iterations):
        pb.iterations += 1
        m, m1, m2 = (s[rows, cols] for s in pb.signals(_Scaled(prim, amp), t, 4))
        m_up = _tracked_margins(pb, prim, amp * (1 + cfg.slope_step), t, rows)
        slope = (m_up - m) / (amp * cfg.slope_step)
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
        if abs(a_new - amp) <= cfg.track_rtol * amp:
            return a_new, (t - t0) / dur
        amp = a_new
    return None


def _track(pb: _Problem, prim: FourierPrimitive, tr: _Tracked, w: float) -> _Bracket | None:
    """The certified first boundary at ``w`` by predictor and corrector, or None (the NLP decides).

    The corrector's root A is certified by the checker: it must accept A (1 - 0.45 rtol_certify)
    and reject A (1 + 0.45 rtol_certify). When it accepts neither, its worst times join the tracked
    ones and the corrector runs again.
    """
    cfg = pb.settings
    amp = tr.predict(w, cfg.predictor_points)
    for _ in range(cfg.track_rounds):
        res = _correct(pb, prim, amp, tr.rows, tr.frac)
        if res is None:
            return None
        amp, tr.frac = res
        lo, hi = amp * (1 - 0.45 * cfg.rtol_certify), amp * (1 + 0.45 * cfg.rtol_certify)
        rep = pb.check(prim, lo)
        if not _ok(rep, pb.limit):
            rows = _bound_rows(pb, rep)
            bad = [r for r in rows if _row_minimum(pb, rep, r)[0] < 0]
            tr.add(rows.size, bad, [(_row_minimum(pb, rep, r)[1] - prim.t0) / prim.duration for r in bad],
                   cfg.track_max_times)
            amp = lo
            continue
        # a negative margin at a real time is a certain violation: hi needs no search
        m_hi = float(np.min(_tracked_margins(pb, prim, hi, prim.t0 + prim.duration * tr.frac, tr.rows)))
        if not m_hi < 0:
            rep_hi = pb.check(prim, hi)
            if _ok(rep_hi, pb.limit):
                return None  # the tracked margins missed the root
            m_hi = _margin(rep_hi, pb.limit)
        return _Bracket(lo, hi, _margin(rep, pb.limit), m_hi, rep)
    return None


def _point(motors: _Problem, shape: FourierPrimitive, prim: FourierPrimitive, tracked: _Tracked | None,
           w: float, thrust: float, guess: float | None, seeds: list[float]) -> _Bracket:
    """The certified first boundary at ``w``: by the continuation's corrector when it converges,
    else (the first omega, or the corrector gave up) by the NLP and the checker."""
    if tracked is not None:
        br = _track(motors, prim, tracked, w)
        if br is not None:
            return _first_below(motors, prim, br)
    capped = math.isfinite(thrust) and _scales_with_omega(shape, motors.vehicle)
    return _first_boundary(motors, prim, guess, seeds, thrust * (1 + 1e-3) if capped else None)


def trace_boundary(shape: FourierPrimitive, vehicle: Vehicle | str, omegas: Any, yaw: Any = 0.0,
                   progress: Callable[[int, int], None] | None = None, *,
                   margin: float | None = None, settings: BoundarySettings | None = None,
                   envelope: Envelope | None = None) -> Boundary:
    """Thrust and single-rotor boundaries of "A times ``shape``" at each omega, by continuation.

    Parameters
    ----------
    shape : FourierPrimitive
    vehicle : Vehicle or str
    omegas : (W,) array_like, rad/s, > 0
    yaw : float or FourierYaw
    progress : callable, optional
        ``progress(done, total)`` after each omega.
    margin : float, optional
        A reserve for feedback, m/s^2 per rotor: every limit is that of
        ``vehicle.with_margin(margin)``.
    settings : BoundarySettings, optional
        Tuning knobs (defaults: ``BoundarySettings()``).
    envelope : Envelope, optional
        A safety envelope: ``motor_limit`` is then the first amplitude at which a rotor limit or
        an envelope limit fails (the envelope's rows join the NLP, the corrector's tracked margins
        and every verdict); ``thrust_limit`` stays eq. (18) alone. ``binding`` names which.

    Returns
    -------
    Boundary
        With the binding limit per omega and the effort spent (checker calls, NLP solves,
        iterations).

    Notes
    -----
    Predictor and corrector in omega: the predictor extrapolates A W^2 over the last omegas; the
    corrector is Newton's method on the checker's own margin functions at the tracked times of
    each bound's minimum (the times move to the minima with the exact time derivatives, A to the
    first root). Each point is certified: the checker accepts A, and A (1 + rtol_certify) has a
    negative margin at a real time (a certain violation; the checker is asked when the tracked
    times do not show one). When the checker finds a violation the tracked times missed, its
    time joins them; the NLP of :func:`max_amplitude` starts the curve and takes over wherever
    the corrector does not converge. The thrust curve is ``u / W^2`` with u certified once (eqs. 17-18
    depend on the path only through s_ddot = A W^2 x shape'' (W t)), when the interval starts at 0
    or spans whole periods.
    """
    omegas, v, progress = _sweep_inputs(shape, vehicle, omegas, progress, margin)
    cfg = boundary_settings(settings)
    motors = _Problem(v, yaw, Limit.MOTORS, cfg, _envelope(envelope))
    _hover_ok(motors, shape)
    thrust_pb = _Problem(v, yaw, Limit.THRUST, cfg)
    thrust = _thrust_curve(thrust_pb, shape, omegas)
    order = np.argsort(omegas)
    motor = np.empty(omegas.size)
    binding = [""] * omegas.size
    guess: float | None = None
    seeds: list[float] = []
    w_prev = None
    frac_prev: np.ndarray | None = None
    tracked: _Tracked | None = None
    for done, i in enumerate(order, start=1):
        w = float(omegas[i])
        prim = shape.with_omega(w)
        try:
            g0 = None if guess is None else guess * (w_prev / w) ** 2
            br = _point(motors, shape, prim, tracked, w, float(thrust[i]), g0, seeds)
            motor[i] = min(br.lo, thrust[i])
            seeds, frac_prev = _continuation_seeds(br, prim, frac_prev, w_prev, w, omegas, order, done,
                                                   cfg.nlp_extra_samples)
            guess, w_prev = br.lo, w
            rep = br.report if br.report is not None else motors.check(prim, br.lo)
            binding[i] = _binding(rep, v) if br.lo <= thrust[i] else "collective thrust (thrust max)"
            rows, frac = _tracked_from(motors, rep, prim, cfg, tracked)
            history = ([] if tracked is None else tracked.history)[-cfg.predictor_points + 1:] + [(w, br.lo)]
            tracked = _Tracked(rows, frac, history)
        except _Unbounded:
            motor[i] = np.inf
        if progress is not None:
            progress(done, omegas.size)
    return Boundary(omegas=omegas, thrust_limit=thrust, motor_limit=motor, binding=tuple(binding),
                    checks=motors.checks + thrust_pb.checks, solves=motors.solves + thrust_pb.solves,
                    iterations=motors.iterations + thrust_pb.iterations)

