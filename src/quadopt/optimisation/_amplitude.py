"""The largest amplitude the checker accepts: :func:`max_amplitude` (the first boundary above zero).

Posed as the paper's limits (12)-(13) sampled on the Fourier coefficients and solved by
CasADi/IPOPT, then certified by :func:`quadopt.check` over the whole interval, re-solving with the
checker's worst times added until the checker agrees to ``rtol_certify``; the bracket is then
shrunk with the checker, and a screen of the amplitudes below makes sure it is the first boundary.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport
from quadopt.errors import InvalidInput
from quadopt.optimisation._bracket import Bracket, expand, shrink
from quadopt.optimisation._context import (
    _envelope_times,
    _in_limit,
    _margin,
    _ok,
    _Problem,
    _sample_times,
)
from quadopt.optimisation._inputs import Limit, _envelope, _limit, _shape_at, _vehicle
from quadopt.optimisation._screen import screen
from quadopt.optimisation._settings import BoundarySettings, boundary_settings
from quadopt.physics.envelope import Envelope
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["max_amplitude"]


# -- the certified first boundary ---------------------------------------------------------------------
@dataclasses.dataclass
class _Bracket(Bracket):
    """A checked feasible amplitude ``lo`` and a checked infeasible ``hi`` above it, m; ``info`` is
    the checker's report at ``lo`` (or None)."""

    times: list[float] = dataclasses.field(default_factory=list)  # the checker's worst times (fractions)

    @property
    def report(self) -> FeasibilityReport | None:
        return self.info


def _refine(pb: _Problem, prim: FourierPrimitive, br: _Bracket) -> _Bracket:
    """Shrink ``[lo, hi]`` with the checker until hi <= lo (1 + rtol_certify), collecting the
    checker's worst times at the rejected amplitudes."""
    keep = pb.settings.nlp_extra_samples

    def collect(_x: float, rep: FeasibilityReport) -> None:
        br.times = (br.times + _worst_times(rep, prim, pb.limit))[-keep:]

    shrink(pb.evaluator(prim), br, rtol=pb.settings.rtol_certify, on_reject=collect)
    return br


def _worst_times(rep: FeasibilityReport, prim: FourierPrimitive, limit: Limit) -> list[float]:
    times = [b.time for b in rep.bounds if b.margin < 0 and _in_limit(b, limit)]
    return [(t - prim.t0) / prim.duration for t in times + _envelope_times(rep, limit)]


def _cap(prim: FourierPrimitive, vehicle: Vehicle, settings: BoundarySettings) -> float:
    """An amplitude above which the thrust surely exceeds 4 f_max: ||A a + g e3|| >= A |a| - g."""
    n = settings.nlp_samples_per_feature
    t = _sample_times(prim, n, n, False)
    peak = float(np.max(np.linalg.norm(prim.derivatives(t, 2)[2], axis=1)))
    return math.inf if peak == 0.0 else 2.0 * (vehicle.thrust_max + G) / peak


def _first_boundary(pb: _Problem, prim: FourierPrimitive, guess: float | None = None,
                    seeds: Sequence[float] = (), cap: float | None = None) -> _Bracket:
    """Certified bracket of the first boundary above zero of "A times ``prim``"."""
    cfg = pb.settings
    cap = _cap(prim, pb.vehicle, cfg) if cap is None else cap
    if not math.isfinite(cap):
        raise _Unbounded
    uniform = _sample_times(prim, cfg.nlp_samples_per_feature, cfg.nlp_samples_per_feature, False)
    n_extra, rtol = cfg.nlp_extra_samples, cfg.rtol_certify
    extra = [float(s) for s in seeds][-n_extra:]
    lo, m_lo, hi, m_hi = 0.0, math.nan, math.inf, math.nan
    br: _Bracket | None = None
    guess = 0.0 if guess is None else guess
    for _ in range(cfg.max_rounds):
        slots = np.full(n_extra, uniform[0])
        if extra:
            slots[: len(extra)] = prim.t0 + prim.duration * np.asarray(extra[-n_extra:])
        res = pb.solve(prim, np.concatenate([uniform, slots]), guess, cap)
        if not res.status.ok:
            break
        a_s = float(res.x[0])
        below, above = a_s * (1 - 0.45 * rtol), a_s * (1 + 0.45 * rtol)
        rep = pb.check(prim, below)
        if _ok(rep, pb.limit):
            lo, m_lo = max(lo, below), _margin(rep, pb.limit)
            rep_hi = pb.check(prim, above)
            if not _ok(rep_hi, pb.limit):
                br = _Bracket(below, above, m_lo, _margin(rep_hi, pb.limit), rep, times=extra)
                break
            # the solver stopped short (a local answer): search upwards with the checker
            lo, m_lo = above, _margin(rep_hi, pb.limit)
            break
        if below < hi:
            hi, m_hi = below, _margin(rep, pb.limit)
        extra = (extra + _worst_times(rep, prim, pb.limit))[-n_extra:]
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
        found = expand(pb.evaluator(prim), lo, m_lo, cap, max(lo, cap * 1e-3), pb.settings.grow,
                       f"no infeasible amplitude found below the thrust cap {cap:g} m")
        lo, hi, m_lo, m_hi = found.lo, found.hi, found.m_lo, found.m_hi
    return _Bracket(lo, hi, m_lo, m_hi, times=times)


def _first_below(pb: _Problem, prim: FourierPrimitive, br: _Bracket) -> _Bracket:
    """Make sure no amplitude in (0, lo) is infeasible: screen a grid, check the unsure points."""
    k = pb.settings.scan_amplitudes
    grid = br.lo * np.arange(1, k) / k
    tc, mc = screen(pb, prim, grid)
    cls = tc if pb.limit == Limit.THRUST else np.minimum(tc, mc)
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
                         _margin(rep, pb.limit), rep_lo, times=_worst_times(rep, prim, pb.limit))
        return _first_below(pb, prim, _refine(pb, prim, inner))
    return br


class _Unbounded(Exception):
    """The shape has no acceleration: every amplitude is flown like hover."""


def _hover_ok(pb: _Problem, prim: FourierPrimitive) -> None:
    rep = pb.check(prim, 0.0)
    if not _ok(rep, pb.limit) and rep.thrust_feasible and rep.motors_feasible and rep.singular is None:
        bad = "; ".join(m.describe() for m in rep.envelope if not m.ok)
        raise InvalidInput("envelope", pb.envelope, "limits the shape meets at amplitude 0 (its centre "
                           f"a0 = {list(prim.a0)} m, hovering), which fails: {bad}")
    if not _ok(rep, pb.limit):
        raise InvalidInput("yaw", pb.yaw, "a yaw the vehicle can follow while hovering (amplitude 0 "
                           f"is infeasible: {rep.binding.describe()})")


def max_amplitude(shape: FourierPrimitive, vehicle: Vehicle | str, omega: float | None = None,
                  limit: Limit | str = "motors", yaw: Any = 0.0, *, margin: float | None = None,
                  settings: BoundarySettings | None = None, envelope: Envelope | None = None) -> float:
    """The largest amplitude A such that "A times ``shape``" is feasible for every A' in [0, A].

    Parameters
    ----------
    shape : FourierPrimitive
        The unit shape: A multiplies every a_k, b_k (k >= 1) and keeps a0 (eq. 2).
    vehicle : Vehicle or str
        A vehicle or a preset name.
    omega : float, optional
        rad/s; replaces the shape's omega (the number of periods of its interval is kept).
    limit : Limit or {"motors", "thrust"}
        "motors": the single-rotor limits, eq. (12) (they include the thrust); "thrust": the
        collective-thrust test, eq. (18), alone.
    yaw : float or FourierYaw
        Euler yaw alpha, rad (the paper's alpha = 0); a FourierYaw is a function of time and is not
        retimed with omega.
    margin : float, optional
        A reserve for feedback, m/s^2 per rotor: every limit is that of
        ``vehicle.with_margin(margin)``.
    settings : BoundarySettings, optional
        Tuning knobs (defaults: ``BoundarySettings()``); none of them changes what is certified.
    envelope : Envelope, optional
        A safety envelope (speed, acceleration, tilt, body and yaw rates, altitude, arena;
        :class:`quadopt.Envelope`), with ``limit="motors"``: A is then the largest amplitude that
        satisfies the rotor limits and the envelope (its rows in the NLP, every verdict by
        ``check(..., envelope=...)``). Altitude and arena limits apply to the shape where it is,
        about its centre a0.

    Returns
    -------
    float
        A in the units of the shape's coefficients times m (for a unit shape, m). Certified: the
        checker accepts A and rejects A (1 + rtol_certify), 1e-6 by default. ``inf`` if the shape
        has no acceleration. A plain float, as it always was: the effort of the search is reported
        by :func:`trace_boundary`'s :class:`Boundary` (one point of it is this number).

    Notes
    -----
    The feasible amplitudes of a general shape need not form one interval; this returns the first
    boundary above zero (later feasible islands are ignored; :func:`feasibility_map` shows them).
    That no violation lies below A is screened on ``scan_amplitudes`` amplitudes in (0, A) (the
    unsure ones checked): a feasible gap narrower than about A / scan_amplitudes could be missed.
    IPOPT maximises A subject to (12)-(13) sampled at ``nlp_samples_per_feature`` times per feature;
    sampling alone overestimates (~1.6 % for side-to-side at 8 rad/s with 64 samples, tested),
    so the checker's worst times are added and the NLP re-solved until the checker agrees.
    """
    prim = _shape_at(shape, omega)
    pb = _Problem(_vehicle(vehicle, margin), yaw, _limit(limit), boundary_settings(settings),
                  _envelope(envelope, limit))
    _hover_ok(pb, prim)
    try:
        return _first_boundary(pb, prim).lo
    except _Unbounded:
        return math.inf


