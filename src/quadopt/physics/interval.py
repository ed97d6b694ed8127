"""Interval coefficients for the jets: :func:`~quadopt.physics.dynamics.rigid_body` run on enclosures.

An :class:`Interval` is a centre and a radius, ``[mid - rad, mid + rad]``, each a numpy array
(vectorised over the checker's cells) or a CasADi SX symbol (so that the compiled kernel of
:mod:`._kernel` is generated from the same expressions). It supports what
:class:`~quadopt.physics.jet.Jet` asks of a coefficient: ``+ - * /`` with intervals and plain
numbers, ``sqrt``, ``sin`` and ``cos``. When the path's derivatives at every time of a cell lie in
the input intervals, every output interval holds the corresponding quantity at every time of the
cell: the inclusion property of interval arithmetic (Moore, Kearfott and Cloud, *Introduction to
Interval Analysis*, SIAM 2009, ch. 5), which turns a sampled check into a proof (see
:mod:`quadopt.checking._enclosure`).

Notes
-----
Midpoint-radius form (Rump, "Fast and parallel interval arithmetic", BIT 39, 1999): a product is
``c1 c2 +- (|c1| r2 + r1 (|c2| + r2))``, with no case analysis, so the compiled kernel is
straight-line code and a NaN (from a division by an interval holding 0) propagates to the output,
where the checker rejects it.

Rounding: IEEE 754 ``+ - * / sqrt`` are correctly rounded (relative error at most 2^-53 for normal
results, absolute 2^-1075 for subnormal ones). Each centre's rounding error is added to the radius
(``EPS |centre|``), every radius is computed from non-negative terms in at most eight roundings and
then multiplied by ``RAD_UP`` (which exceeds their compound error), and ``TINY`` covers underflow.
``sin`` and ``cos`` of the C and numpy libraries are not correctly rounded; their radius gets
``TRIG_ABS`` (a few ulps of 1). Compiled code must not fuse multiply-adds (``-ffp-contract=off``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:  # CasADi is a hard dependency, but keep the numeric path importable without it
    import casadi as _ca

    _SX_TYPES: tuple[type, ...] = (_ca.SX, _ca.MX)
except ImportError:  # pragma: no cover
    _ca = None
    _SX_TYPES = ()

#: Bound of the relative rounding error of a centre (2^-52, twice the unit roundoff).
EPS = 2.0**-52
#: Factor on every computed radius: (1 + 2^-53)^9 < 1 + 5 2^-52 < RAD_UP, so the radius stays an
#: upper bound through the roundings of its own computation (and of this product).
RAD_UP = 1.0 + 8 * EPS
#: Absolute allowance per operation for results in the subnormal range.
TINY = 1e-300
#: Error allowance of the library's sin and cos (their values are at most 1): 16 ulps of 1.
TRIG_ABS = 16 * EPS


def _symbolic(*xs: Any) -> bool:
    return bool(_SX_TYPES) and any(isinstance(x, _SX_TYPES) for x in xs)


def _abs(a: Any) -> Any:
    return _ca.fabs(a) if _symbolic(a) else np.abs(a)


def _call(name: str, x: Any) -> Any:
    return getattr(_ca, name)(x) if _symbolic(x) else getattr(np, name)(x)


def _where(cond: Any, a: Any, b: Any) -> Any:
    return _ca.if_else(cond, a, b) if _symbolic(cond, a, b) else np.where(cond, a, b)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool)


def _radius(terms: Any, centre: Any) -> Any:
    """Round a radius up: the terms (non-negative, rounded) plus the centre's rounding error."""
    return (terms + EPS * _abs(centre)) * RAD_UP + TINY


class Interval:
    """``[mid - rad, mid + rad]`` (``rad >= 0``); ``mid`` and ``rad`` are arrays or CasADi symbols.
    Plain numbers and arrays combine with it as exact points."""

    __slots__ = ("mid", "rad")
    # ndarray (op) Interval must come here, not be broadcast by numpy element by element
    __array_ufunc__ = None

    def __init__(self, mid: Any, rad: Any = 0.0):
        self.mid = mid
        self.rad = rad

    @classmethod
    def from_bounds(cls, lo: Any, hi: Any) -> "Interval":
        """The smallest representable interval of this form holding ``[lo, hi]``."""
        mid = 0.5 * (lo + hi)
        half = (hi - lo) * 0.5
        return cls(mid, _radius(half, mid))

    @property
    def lo(self) -> Any:
        """Lower bound, rounded down."""
        x = self.mid - self.rad
        return x - (EPS * _abs(x) + TINY)

    @property
    def hi(self) -> Any:
        """Upper bound, rounded up."""
        x = self.mid + self.rad
        return x + (EPS * _abs(x) + TINY)

    def __repr__(self) -> str:
        return f"Interval(mid={self.mid!r}, rad={self.rad!r})"

    # -- arithmetic ---------------------------------------------------------------------------------
    def __add__(self, other: Any) -> "Interval":
        if isinstance(other, Interval):
            c = self.mid + other.mid
            return Interval(c, _radius(self.rad + other.rad, c))
        if _is_number(other) and other == 0:
            return self
        c = self.mid + other
        return Interval(c, _radius(self.rad, c))

    __radd__ = __add__

    def __neg__(self) -> "Interval":
        return Interval(-self.mid, self.rad)  # exact

    def __sub__(self, other: Any) -> "Interval":
        return self + (-other)

    def __rsub__(self, other: Any) -> "Interval":
        return (-self) + other

    def __mul__(self, other: Any) -> "Interval":
        if isinstance(other, Interval):
            c = self.mid * other.mid
            terms = _abs(self.mid) * other.rad + self.rad * (_abs(other.mid) + other.rad)
            return Interval(c, _radius(terms, c))
        if _is_number(other) and other == 1:
            return self
        c = self.mid * other
        return Interval(c, _radius(self.rad * _abs(other), c))

    __rmul__ = __mul__

    def reciprocal(self) -> "Interval":
        """``1 / x`` over the interval: ``|1/x - 1/c| <= r / ((|c| - r) |c|)``; NaN where it holds 0."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            c = 1.0 / self.mid
            a = _abs(self.mid)
            gap = a - self.rad
            terms = _where(gap > 0, self.rad / (gap * a), np.nan)
        return Interval(c, _radius(terms, c))

    def __truediv__(self, other: Any) -> "Interval":
        if isinstance(other, Interval):
            return self * other.reciprocal()
        if _is_number(other) and other == 1:
            return self
        c = self.mid / other
        return Interval(c, _radius(self.rad / _abs(other), c))

    def __rtruediv__(self, other: Any) -> "Interval":
        return self.reciprocal() * other

    # -- functions (called through quadopt.physics.jet._fn) ----------------------------------------
    def sqrt(self) -> "Interval":
        """``|sqrt(x) - sqrt(c)| = |x - c| / (sqrt(x) + sqrt(c)) <= min(r / sqrt(c), sqrt(r))``;
        NaN where the interval reaches below 0."""
        with np.errstate(divide="ignore", invalid="ignore"):
            root = _call("sqrt", self.mid)
            holder = _call("sqrt", self.rad)
            slope = self.rad / root
            terms = _where(slope < holder, slope, holder)  # also when 0 / 0
            terms = _where(self.mid - self.rad >= 0, terms, np.nan)
        return Interval(root, _radius(terms, root))

    def _trig(self, name: str) -> "Interval":
        v = _call(name, self.mid)  # |sin'|, |cos'| <= 1
        return Interval(v, _radius(self.rad + TRIG_ABS, v))

    def sin(self) -> "Interval":
        return self._trig("sin")

    def cos(self) -> "Interval":
        return self._trig("cos")

    def at_least(self, value: float) -> "Interval":
        """``[max(lo, value), max(hi, value)]``: the guard of a squared norm before its sqrt."""
        lo, hi = self.lo, self.hi
        lo = _where(lo > value, lo, value)
        hi = _where(hi > value, hi, value)
        return Interval.from_bounds(lo, hi)
