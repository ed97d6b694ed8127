"""The one bracketing search on the checker's margin: the largest x whose candidate the checker accepts.

Every "how far may it go" question of the optimisers ends here: the largest amplitude
(:func:`max_amplitude`, :func:`thrust_limit_convex`, the boundaries), the largest scale or tempo
of the repair's pure scalings, and the repair's polish back towards the intent. Each asks an
``evaluate(x)`` that runs the checker on the candidate at x and returns ``(accepted, margin,
info)``; the search keeps ``lo`` accepted and ``hi`` rejected at every step, so its answer is a
checker verdict, never an interpolation.
"""

from __future__ import annotations

import collections
import dataclasses
from typing import Any, Callable, Hashable

from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.errors import SolverFailed
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["Bracket", "Checker", "expand", "shrink"]

#: ``evaluate(x) -> (accepted, margin, info)``: the checker's verdict on the candidate at x, its
#: margin (m/s^2, >= 0 where accepted, < 0 where not) and what to keep of it (e.g. the report).
Evaluate = Callable[[float], tuple[bool, float, Any]]
#: Smallest width the search ever asks for (x is an amplitude in m, a scale or a line parameter):
#: only a guard; the tolerances are relative or scaled (an absolute 1e-15 stopped the amplitude
#: search early above 5e4 rad/s, where amplitudes are below 1e-8 m).
MIN_WIDTH = 1e-300


@dataclasses.dataclass
class Bracket:
    """An accepted ``lo`` and a rejected ``hi`` above it, with their margins (m/s^2).

    ``info`` is what ``evaluate`` returned with ``lo`` (None if ``lo`` was not evaluated here).
    """

    lo: float
    hi: float
    m_lo: float
    m_hi: float
    info: Any = None


def shrink(evaluate: Evaluate, br: Bracket, *, rtol: float = 0.0, xtol: float = 0.0,
           on_reject: Callable[[float, Any], None] | None = None, mtol: float = 0.0) -> Bracket:
    """Shrink ``[lo, hi]`` until ``hi - lo <= max(xtol, rtol * lo)``, by Illinois regula falsi (or,
    with ``mtol`` > 0, until an accepted ``lo`` found here has a margin of at most ``mtol``).

    Parameters
    ----------
    evaluate : callable
        ``evaluate(x) -> (accepted, margin, info)``.
    br : Bracket
        Accepted ``lo``, rejected ``hi``; changed in place and returned.
    rtol, xtol : float
        Relative and absolute width at which to stop (one of them > 0).
    on_reject : callable, optional
        ``on_reject(x, info)`` for every rejected x (the boundary collects the checker's worst
        times there).
    mtol : float, m/s^2
        Stop as soon as an accepted x has a margin <= ``mtol``: it is on the boundary to that
        accuracy, whatever the width (the repair's polish: the last steps would move the answer
        by far less than the checker's own accuracy).

    Notes
    -----
    The secant of the two margins proposes x (bisection when a margin is not of its end's sign);
    an end kept twice in a row has its margin halved (Illinois), which keeps the convergence
    superlinear where the margin is a kink of several bounds. Each x stays a tenth of the
    tolerance inside both ends, so every evaluation shrinks the bracket.
    """
    if not (rtol > 0 or xtol > 0):
        raise ValueError("shrink needs rtol > 0 or xtol > 0")
    last = 0  # which end moved last: +1 lo, -1 hi (Illinois: halve the stale end's margin)
    while br.hi - br.lo > max(xtol, rtol * br.lo) and br.hi - br.lo > MIN_WIDTH:
        if br.m_lo > 0 > br.m_hi:
            x = br.lo + (br.hi - br.lo) * (br.m_lo / (br.m_lo - br.m_hi))
        else:
            x = 0.5 * (br.lo + br.hi)
        pad = 0.1 * max(xtol, rtol * br.lo)
        x = min(max(x, br.lo + pad), br.hi - pad) if br.hi - br.lo > 2 * pad else 0.5 * (br.lo + br.hi)
        ok, m, info = evaluate(x)
        if ok:
            br.lo, br.m_lo, br.info = x, max(m, 1e-300), info
            if mtol > 0 and m <= mtol:
                break
            if last == 1:
                br.m_hi *= 0.5
            last = 1
        else:
            br.hi, br.m_hi = x, min(m, -1e-300)
            if on_reject is not None:
                on_reject(x, info)
            if last == -1:
                br.m_lo *= 0.5
            last = -1
    return br


def expand(evaluate: Evaluate, lo: float, m_lo: float, cap: float, step: float, growth: float,
           failure: str) -> Bracket:
    """Walk up from an accepted ``lo`` by steps growing by ``growth`` until the checker rejects,
    never beyond ``cap``, where it must reject (else :class:`SolverFailed` with ``failure``)."""
    x = lo + step
    while True:
        ok, m, _ = evaluate(min(x, cap))
        if not ok:
            return Bracket(lo, min(x, cap), m_lo, m)
        if x >= cap:
            raise SolverFailed(failure)
        lo, m_lo = x, m
        step *= growth
        x = lo + step


#: Reports a :class:`Checker` keeps: a repair asks about the intent up to three times (its first
#: verdict, the polish's far end, the scaling guard's scale 1, a dozen checks apart), each a full
#: check otherwise. A Checker lives for one call (a repair, a search): the memo dies with it.
MEMO_SIZE = 32


def _memo_key(prim: Any) -> Hashable | None:
    """What a Fourier primitive's report depends on, by value (None for other paths: not kept)."""
    if not isinstance(prim, FourierPrimitive):
        return None
    return (type(prim), prim.omega, prim.t0, prim.duration, prim.a.shape, prim.a0.tobytes(),
            prim.a.tobytes(), prim.b.tobytes())


class Checker:
    """The checker on one vehicle, yaw and (optional) safety envelope, counted: the effort a result
    reports (``checks``).

    The last :data:`MEMO_SIZE` reports on Fourier primitives are kept by value, so that asking
    again about the same primitive costs no check (and is not counted).
    """

    def __init__(self, vehicle: Any, yaw: Any, envelope: Any = None):
        self.vehicle, self.yaw, self.calls = vehicle, yaw, 0
        self._memo: collections.OrderedDict[Hashable, FeasibilityReport] = collections.OrderedDict()
        self.envelope = None if envelope is None or envelope.empty else envelope

    def __call__(self, prim: Any) -> FeasibilityReport:
        key = _memo_key(prim)
        if key is not None and key in self._memo:
            return self._memo[key]
        self.calls += 1
        if self.envelope is None:
            rep = check(prim, self.vehicle, self.yaw)
        else:
            rep = check(prim, self.vehicle, self.yaw, envelope=self.envelope)
        if key is not None:
            self._memo[key] = rep
            if len(self._memo) > MEMO_SIZE:
                self._memo.popitem(last=False)
        return rep

    def verdict(self, prim: Any) -> tuple[bool, float, FeasibilityReport]:
        """(accepted, margin, report); the margin is -1 m/s^2 where the attitude is undefined.
        With an envelope the margin is the smallest of the rotor margin and the envelope's (each
        in its own unit: the searches need its sign, and that it changes continuously)."""
        rep = self(prim)
        m = rep.margin if rep.singular is None else -1.0
        if rep.envelope and rep.singular is None:
            m = min(m, min(e.margin for e in rep.envelope))
        return m >= 0, m, rep
