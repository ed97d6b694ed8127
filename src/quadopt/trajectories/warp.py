"""A primitive at a changing tempo: a trajectory composed with a smooth monotone time warp.

A song that speeds up carries its beats closer together; a primitive danced to it keeps its shape
but runs through its phase faster. With the primitive ``p`` written in its own (local) time and a
warp ``phi`` from show time to local time, the flown path is

    x(t) = p(phi(t)),   phi' > 0,

so the instantaneous frequency is ``omega phi'(t)``: a tempo change moves the primitive's omega
with it. :class:`PolynomialWarp` is such a ``phi`` (a polynomial, monotone on its interval, checked
exactly); :class:`WarpedTrajectory` and :class:`WarpedYaw` are the composed path and yaw. They meet
the :class:`~quadopt.trajectories.fourier.Trajectory` contract, so the checker certifies what is
flown, with the warp's own derivatives in every rotor force.

Derivatives are exact: the Taylor series of ``x`` at ``t`` is the outer series of ``p`` at
``phi(t)`` evaluated at the inner series ``phi(t + h) - phi(t)`` (Faa di Bruno's formula, computed
by Horner's rule in truncated power series; the same arithmetic as :class:`quadopt.physics.jet.Jet`,
on numpy arrays that carry the sample axis, since this layer sits below physics).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput
from quadopt.trajectories.fourier import ConstantYaw
from quadopt.trajectories.protocols import TrajectoryBase, YawBase

__all__ = ["PolynomialWarp", "WarpedTrajectory", "WarpedYaw", "compose_derivatives"]

#: The warp's rate phi' must stay above this on its interval (local seconds per show second): a
#: rate near 0 would stop the dance, and a negative one would play it backwards.
MIN_RATE = 1e-6
#: Terms of the rate's derivative below this fraction of the largest (in the unit variable) are
#: dropped before its roots are taken: they move no turning point inside the interval.
RATE_TRIM = 1e-13
#: Tolerance on the ends of a fitted warp (local time), s.
END_ATOL = 1e-9


def _series_mul(a: np.ndarray, b: np.ndarray, order: int) -> np.ndarray:
    """Truncated product of power series with coefficient arrays ``a[k]``, ``b[k]`` (k = 0..order)."""
    out = np.zeros_like(a[: order + 1] * b[:1])
    for k in range(order + 1):
        for i in range(k + 1):
            out[k] = out[k] + a[i] * b[k - i]
    return out


def compose_derivatives(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """Derivatives of ``p(phi(t))`` from those of ``p`` at ``phi(t)`` and those of ``phi`` at ``t``.

    Parameters
    ----------
    outer : (K + 1, T, *shape) array
        ``p^(k)(phi(t))``, k = 0..K.
    inner : (K + 1, T) array
        ``phi^(k)(t)``, k = 0..K (row 0 is not used: only the increments of phi matter).

    Returns
    -------
    (K + 1, T, *shape) array
        ``d^k/dt^k p(phi(t))``, k = 0..K.

    Notes
    -----
    With ``P_k = p^(k) / k!`` and ``d(h) = sum_{k>=1} phi^(k) h^k / k!``, the Taylor series of
    ``x(t + h)`` is ``sum_k P_k d(h)^k``; Horner's rule ``(((P_K d + P_{K-1}) d + ...) d + P_0``
    in series arithmetic truncated at order K gives it exactly (``d`` has no constant term).
    """
    order = outer.shape[0] - 1
    extra = (1,) * (outer.ndim - 2)
    fact = np.array([math.factorial(k) for k in range(order + 1)], dtype=float)
    p = outer / fact.reshape((-1, 1) + extra)
    d = (inner / fact[:, None]).reshape(inner.shape + extra).copy()
    d[0] = 0.0
    acc = np.zeros_like(p)
    acc[0] = p[order]
    for k in range(order - 1, -1, -1):
        acc = _series_mul(acc, d, order)
        acc[0] = acc[0] + p[k]
    return acc * fact.reshape((-1, 1) + extra)


@dataclasses.dataclass(frozen=True, eq=False)
class PolynomialWarp:
    """Local time as a polynomial of show time: ``phi(t) = sum_j c_j (t - t0)^j``, increasing.

    Parameters
    ----------
    coefficients : (D + 1,) array
        Ascending powers of ``tau = t - t0``; ``c_0`` is the local time at ``t0`` (s), ``c_1``
        the rate there (local s per s, > 0), ...
    t0 : float
        Show time where the warp starts, s.
    duration : float
        Its length in show time, s, > 0.

    Raises
    ------
    InvalidInput
        When ``phi' <= MIN_RATE`` anywhere on ``[t0, t0 + duration]`` (found exactly: the rate's
        minimum is at an end or at a real root of ``phi''`` inside).
    """

    coefficients: np.ndarray
    t0: float
    duration: float

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        c = finite_array("PolynomialWarp.coefficients", self.coefficients, (None,))
        if c.size < 2:
            raise InvalidInput("PolynomialWarp.coefficients", c, "at least a constant and a rate")
        set_(self, "coefficients", c)
        set_(self, "t0", finite_float("PolynomialWarp.t0", self.t0))
        set_(self, "duration", finite_float("PolynomialWarp.duration", self.duration, positive=True))
        lo, hi = self.rate_range
        if not lo > MIN_RATE:
            raise InvalidInput("PolynomialWarp.coefficients", c, f"a warp increasing on [0, "
                               f"{self.duration:g}] s (its rate falls to {lo:.3g} there)")
        set_(self, "_rates", (lo, hi))

    @property
    def degree(self) -> int:
        return int(self.coefficients.size) - 1

    @property
    def rate_range(self) -> tuple[float, float]:
        """Least and greatest ``phi'`` on the interval (exact: ends and the real roots of phi'')."""
        cached = self.__dict__.get("_rates")
        if cached is not None:
            return cached
        rate = np.polynomial.Polynomial(self.coefficients).deriv()
        cand = [0.0, self.duration]
        # turning points of the rate, in the unit variable u = tau / duration (well scaled), with
        # negligible leading terms dropped (a 1e-300 cubic term is a quadratic, not a root at 1e300)
        curve = rate.deriv().coef * self.duration ** np.arange(1, rate.degree() + 1) if rate.degree() else []
        if len(curve) and np.max(np.abs(curve)) > 0:
            curve = np.polynomial.Polynomial(curve).trim(RATE_TRIM * float(np.max(np.abs(curve))))
            roots = curve.roots() if curve.degree() >= 1 else []
            cand += [float(r.real) * self.duration for r in roots
                     if abs(r.imag) < 1e-12 and 0 < r.real < 1]
        values = rate(np.array(cand))
        return float(np.min(values)), float(np.max(values))

    @property
    def time_scale(self) -> float:
        """duration / degree, s (as a polynomial piece's; inf for a linear warp)."""
        return self.duration / (self.degree - 1) if self.degree > 1 else math.inf

    def __call__(self, t: Any) -> np.ndarray:
        return self.derivatives(t, 0)[0]

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """``phi^(k)(t)``, k = 0..max_order: (max_order + 1, T) array (s, 1, 1/s, ...)."""
        tau = np.atleast_1d(np.asarray(t, dtype=float)) - self.t0
        poly = np.polynomial.Polynomial(self.coefficients)
        out = np.zeros((max_order + 1, tau.size))
        for k in range(max_order + 1):
            out[k] = poly(tau)
            poly = poly.deriv()
        return out

    @classmethod
    def through(cls, times: Any, targets: Any, degree: int) -> "PolynomialWarp":
        """The least-squares warp of ``degree`` through (times, targets), exact at both ends.

        Parameters
        ----------
        times : (N,) array
            Show times, s, increasing (e.g. a song's beats).
        targets : (N,) array
            The local times they should map to, s (e.g. beat k -> k * beat length).
        degree : int
            1 is a constant tempo; 2 a tempo changing linearly; ... (at most N - 1).

        Notes
        -----
        ``phi = l(t) + (t - t_a)(t - t_b) q(t)`` with ``l`` the straight line through the end points
        keeps the ends exact for any ``q`` of degree ``degree - 2``, fitted by least squares to the
        inner points. Raises if the result is not increasing.
        """
        t = finite_array("PolynomialWarp.through.times", times, (None,))
        y = finite_array("PolynomialWarp.through.targets", targets, (t.size,))
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise InvalidInput("PolynomialWarp.through.times", t, "at least 2 increasing times")
        if not isinstance(degree, (int, np.integer)) or not 1 <= degree <= t.size - 1:
            raise InvalidInput("PolynomialWarp.through.degree", degree, f"an integer in [1, {t.size - 1}]")
        tau = t - t[0]
        span = tau[-1]
        line = np.polynomial.Polynomial([y[0], (y[-1] - y[0]) / span])
        poly = line
        if degree >= 2:
            bubble = np.polynomial.Polynomial([0.0, -span, 1.0])  # tau (tau - span)
            basis = np.column_stack([bubble(tau) * tau**j for j in range(degree - 1)])
            q, *_ = np.linalg.lstsq(basis[1:-1], (y - line(tau))[1:-1], rcond=None)
            poly = line + bubble * np.polynomial.Polynomial(q)
        c = np.zeros(degree + 1)
        c[: poly.coef.size] = poly.coef[: degree + 1]
        return cls(c, float(t[0]), float(span))


def composed_bound(base: Any, warp: PolynomialWarp, order: int) -> Any:
    """A rigorous bound of ``|d^r/dt^r base(warp(t))|`` over the warp's interval, r = ``order``.

    Faa di Bruno's formula has non-negative coefficients, so replacing every derivative of the base
    by its bound ``B_j`` (over the local times the warp reaches) and every derivative of the warp by
    ``W_k = sum_j |c_j| j!/(j-k)! D^(j-k)`` majorises it: the bound is ``r!`` times the coefficient of
    ``h^r`` in ``sum_j B_j / j! (sum_k W_k h^k / k!)^j``. None when the base knows no bound.
    """
    if order == 0:
        return base.derivative_bound(0)
    c, dur = warp.coefficients, warp.duration
    w = np.zeros(order + 1)  # majorant of the inner series phi(t + h) - phi(t), by powers of h
    for k in range(1, order + 1):
        w[k] = sum(abs(c[j]) * math.perm(j, k) * dur ** (j - k) for j in range(k, c.size)) / math.factorial(k)
    local = (float(c[0]), float(warp(warp.t0 + warp.duration)[0]))
    total: Any = 0.0
    power = np.zeros(order + 1)
    power[0] = 1.0
    for j in range(1, order + 1):
        power = np.convolve(power, w)[:order + 1]
        b = base.derivative_bound(j, *local)
        if b is None:
            return None
        total = total + np.asarray(b, dtype=float) * (power[order] / math.factorial(j))
    return total * math.factorial(order) * (1.0 + 1e-12 * (order + c.size))


def _check_interval(field: str, warp: PolynomialWarp, base: Any) -> None:
    if not isinstance(warp, PolynomialWarp):
        raise InvalidInput(f"{field}.warp", warp, "a PolynomialWarp")
    if not hasattr(base, "derivatives") or not hasattr(base, "time_scale"):
        raise InvalidInput(f"{field}.base", base, "a trajectory (or yaw) with derivatives and time_scale")


class _Warped:
    """What a warped path and a warped yaw share: ``base`` played through ``warp``, whose interval
    is theirs, and derivatives by composition (:func:`compose_derivatives`).

    The subclasses are dataclasses with the fields ``base`` and ``warp``.
    """

    base: Any
    warp: PolynomialWarp

    def __post_init__(self) -> None:
        _check_interval(type(self).__name__, self.warp, self.base)

    @property
    def t0(self) -> float:
        return self.warp.t0

    @property
    def duration(self) -> float:
        return self.warp.duration

    @property
    def time_scale(self) -> float:
        """The base's divided by the warp's greatest rate (the base runs that much faster at most),
        or the warp's own, whichever is shorter."""
        return min(float(self.base.time_scale) / self.warp.rate_range[1], self.warp.time_scale)

    def _composed(self, t: Any, max_order: int) -> np.ndarray:
        inner = self.warp.derivatives(t, max_order)
        return compose_derivatives(self.base.derivatives(inner[0], max_order), inner)


@dataclasses.dataclass(frozen=True, eq=False)
class WarpedTrajectory(_Warped, TrajectoryBase):
    """A path in its own time played through a warp: ``x(t) = base(warp(t))``.

    Parameters
    ----------
    base : Trajectory
        The path in local time (e.g. a :class:`~quadopt.FourierPrimitive` with phase 0 at local
        time 0), evaluated at ``warp(t)``; its own ``t0``/``duration`` are not used.
    warp : PolynomialWarp
        Show time -> local time; its interval is this trajectory's.

    Notes
    -----
    ``time_scale`` is the base's divided by the warp's greatest rate (the base runs that much
    faster at most), or the warp's own, whichever is shorter.
    """

    base: Any
    warp: PolynomialWarp

    @property
    def t_end(self) -> float:
        return self.warp.t0 + self.warp.duration

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Exact derivatives 0..max_order at show times ``t``: (max_order + 1, T, 3), SI."""
        return self._composed(t, max_order)

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> Any:
        """A bound of ``|x^(order)|`` over the interval, (3,) array (see :func:`composed_bound`)."""
        return composed_bound(self.base, self.warp, order)

    def derivative(self, t: Any, order: int = 0) -> np.ndarray:
        scalar = np.ndim(t) == 0
        d = self.derivatives(t, order)[order]
        return d[0] if scalar else d

    def __repr__(self) -> str:
        lo, hi = self.warp.rate_range
        return (f"WarpedTrajectory({type(self.base).__name__}, t0={self.t0:g}, duration={self.duration:g}, "
                f"rate {lo:.4g}-{hi:.4g})")


@dataclasses.dataclass(frozen=True, eq=False)
class WarpedYaw(_Warped, YawBase):
    """A yaw in its own time played through the same warp as its segment's path."""

    base: Any
    warp: PolynomialWarp

    @property
    def constant(self) -> float | None:
        """The base's constant angle, rad (a warp does not turn a held yaw), else None."""
        if isinstance(self.base, ConstantYaw):
            return float(self.base.value)
        value = getattr(self.base, "constant", None)
        return None if value is None else float(value)

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> Any:
        """A bound of ``|alpha^(order)|`` over the interval, rad/s^order."""
        b = composed_bound(self.base, self.warp, order)
        return None if b is None else float(b)

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Yaw derivatives 0..max_order at show times ``t``: (max_order + 1, T), rad, rad/s, ..."""
        return self._composed(t, max_order)
