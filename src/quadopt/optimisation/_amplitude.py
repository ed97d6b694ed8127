"""The largest amplitude the checker accepts: :func:`max_amplitude` (the first boundary above zero).

Posed as the paper's limits (12)-(13) sampled on the Fourier coefficients and solved by
CasADi/IPOPT, then certified by :func:`quadopt.check` over the whole interval, re-solving with the
checker's worst times added until the checker agrees to :data:`RTOL_CERTIFY`; the bracket is then
shrunk with the checker, and a screen of the amplitudes below makes sure it is the first boundary.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport
from quadopt.errors import InvalidInput, SolverFailed
from quadopt.optimisation._context import (
    MAX_ROUNDS,
    NLP_EXTRA_SAMPLES,
    NLP_SAMPLES_PER_FEATURE,
    RTOL_CERTIFY,
    _margin,
    _ok,
    _Problem,
    _sample_times,
)
from quadopt.optimisation._inputs import _limit, _shape_at, _vehicle
from quadopt.optimisation._screen import screen
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["max_amplitude"]

#: Amplitudes screened below a candidate answer to make sure it is the first boundary above zero
#: (the feasible amplitudes of a general shape need not form one interval).
SCAN_AMPLITUDES = 16
#: Relative step of the upward search when a solver stopped short of the boundary.
GROW = 2.0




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
    while br.hi > br.lo * (1.0 + RTOL_CERTIFY) and br.hi - br.lo > 1e-300:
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
    tc, mc = screen(pb, prim, grid)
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


