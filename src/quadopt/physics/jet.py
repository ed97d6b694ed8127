"""Truncated Taylor series ("jets") with coefficients of any array-like type.

A :class:`Jet` of order K carries ``c[k] = x^(k)(t) / k!`` for k = 0..K. The coefficients may be
numpy arrays (vectorised over sample times), CasADi symbols, or
:class:`~quadopt.physics.interval.Interval` enclosures over a time cell: the arithmetic below uses only
``+ - * /`` and the backend's ``sqrt``, ``sin`` and ``cos``, so one implementation of the physics
serves the numeric checker and the optimisers. Derivatives of any order of attitude, body rates
and rotor forces follow exactly from those of the position, with no finite differences.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from quadopt.physics.interval import Interval

try:  # CasADi is a hard dependency, but keep the numeric path importable without it
    import casadi as _ca

    _CASADI_TYPES: tuple[type, ...] = (_ca.SX, _ca.MX, _ca.DM)
except ImportError:  # pragma: no cover
    _ca = None
    _CASADI_TYPES = ()


def _fn(name: str, x: Any) -> Any:
    if isinstance(x, Interval):  # an enclosure over a cell (the checker's proof)
        return getattr(x, name)()
    if _CASADI_TYPES and isinstance(x, _CASADI_TYPES):
        return getattr(_ca, name)(x)
    return getattr(np, name)(x)


class Jet:
    """Taylor coefficients ``c[0..K]`` of a scalar signal (each coefficient an array or symbol)."""

    __slots__ = ("c",)

    def __init__(self, c: Sequence[Any]):
        self.c = list(c)

    @property
    def order(self) -> int:
        return len(self.c) - 1

    @classmethod
    def from_derivatives(cls, d: Sequence[Any]) -> "Jet":
        """Build from plain derivatives ``d[k] = x^(k)``."""
        return cls([dk / math.factorial(k) for k, dk in enumerate(d)])

    @classmethod
    def constant(cls, value: Any, order: int) -> "Jet":
        return cls([value] + [0.0] * order)

    def derivatives(self) -> list[Any]:
        """Plain derivatives ``x^(k) = k! c[k]``."""
        return [ck * math.factorial(k) for k, ck in enumerate(self.c)]

    def truncate(self, order: int) -> "Jet":
        return Jet(self.c[: order + 1])

    def dt(self) -> "Jet":
        """Time derivative, one order lower."""
        return Jet([(k + 1) * self.c[k + 1] for k in range(self.order)])

    # -- arithmetic --------------------------------------------------------------------------------
    def _lift(self, other: Any) -> "Jet":
        return other if isinstance(other, Jet) else Jet.constant(other, self.order)

    def __add__(self, other: Any) -> "Jet":
        if not isinstance(other, Jet):
            return Jet([self.c[0] + other] + self.c[1:])
        n = min(self.order, other.order) + 1
        return Jet([x + y for x, y in zip(self.c[:n], other.c[:n])])

    __radd__ = __add__

    def __neg__(self) -> "Jet":
        return Jet([-x for x in self.c])

    def __sub__(self, other: Any) -> "Jet":
        return self + (-other)

    def __rsub__(self, other: Any) -> "Jet":
        return (-self) + other

    def __mul__(self, other: Any) -> "Jet":
        if not isinstance(other, Jet):
            return Jet([x * other for x in self.c])
        n = min(self.order, other.order) + 1
        a, b = self.c, other.c
        out = []
        for k in range(n):
            acc = a[0] * b[k]
            for i in range(1, k + 1):
                acc = acc + a[i] * b[k - i]
            out.append(acc)
        return Jet(out)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> "Jet":
        if not isinstance(other, Jet):
            return Jet([x / other for x in self.c])
        n = min(self.order, other.order) + 1
        a, b = self.c, other.c
        inv_b0 = 1.0 / b[0]
        w: list[Any] = []
        for k in range(n):
            acc = a[k]
            for i in range(1, k + 1):
                acc = acc - b[i] * w[k - i]
            w.append(acc * inv_b0)
        return Jet(w)

    def __rtruediv__(self, other: Any) -> "Jet":
        return self._lift(other) / self

    def sqrt(self) -> "Jet":
        a = self.c
        u0 = _fn("sqrt", a[0])
        half_inv = 0.5 / u0
        u = [u0]
        for k in range(1, self.order + 1):
            acc = a[k]
            for i in range(1, k):
                acc = acc - u[i] * u[k - i]
            u.append(acc * half_inv)
        return Jet(u)

    def sincos(self) -> tuple["Jet", "Jet"]:
        """(sin x, cos x), from s' = c x' and c' = -s x' coefficient by coefficient."""
        x = self.c
        s = [_fn("sin", x[0])]
        c = [_fn("cos", x[0])]
        for k in range(1, self.order + 1):
            ds = sum((i * x[i] * c[k - i] for i in range(2, k + 1)), x[1] * c[k - 1])
            dc = sum((i * x[i] * s[k - i] for i in range(2, k + 1)), x[1] * s[k - 1])
            s.append(ds / k)
            c.append(-dc / k)
        return Jet(s), Jet(c)


# -- 3-vectors of jets -------------------------------------------------------------------------------
Vec = tuple[Jet, Jet, Jet]


def dot(u: Vec, v: Vec) -> Jet:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def cross(u: Vec, v: Vec) -> Vec:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def scale(u: Vec, s: Jet) -> Vec:
    return (u[0] * s, u[1] * s, u[2] * s)


def vdt(u: Vec) -> Vec:
    return (u[0].dt(), u[1].dt(), u[2].dt())
