"""The contracts of the lowest layer: what the checker, the optimisers and the exporters call.

A *trajectory* is the position (the first three flat outputs) with exact time derivatives of any
order over a finite interval; a *yaw* is the fourth flat output, the Euler yaw alpha of eq. (3).
Every quadopt type implements one of the two protocols below, and the layers above call exactly
these members, never ``hasattr``. A new kind of path inherits :class:`TrajectoryBase` (or a new
yaw :class:`YawBase`) for the defaults of a smooth, one-piece object and writes the rest.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["BOUND_RTOL", "RESOLUTION_ULPS", "Trajectory", "TrajectoryBase", "Yaw", "YawBase", "is_trajectory",
           "is_yaw", "resolvable"]

#: Relative allowance for the rounding of a derivative bound's own sum (N terms of a few roundings
#: each: (N + 12) 2^-53 stays below it for up to 10^4 terms).
BOUND_RTOL = 1e-12
#: An interval must span at least this many doubles (``np.spacing`` at its end) to be checked:
#: below it the checker's grid and its proof's bisections cannot place distinct times.
RESOLUTION_ULPS = 2**20


def resolvable(t0: float, duration: float) -> bool:
    """Whether [t0, t0 + duration] (finite) spans at least RESOLUTION_ULPS doubles."""
    a, b = float(t0), float(t0) + float(duration)
    if not (np.isfinite(a) and np.isfinite(b)):
        return False
    return bool(b - a >= RESOLUTION_ULPS * float(np.spacing(max(abs(a), abs(b)))))


@runtime_checkable
class Trajectory(Protocol):
    """What the checker, the plots and the exporters need of a path.

    Attributes
    ----------
    t0 : float
        Start time, s.
    duration : float
        Length of the interval, s; the path is defined on ``[t0, t0 + duration]``.
    time_scale : float
        Shortest time over which the path changes character, s (for a Fourier series the period
        of its highest harmonic). The checker's dense grid takes its base density per
        ``time_scale`` (see :mod:`quadopt.checking`).
    breakpoints : tuple of float
        Interior times where a piecewise path joins two pieces (derivatives above the path's
        continuity may jump there); the checker never refines across them.
    """

    t0: float
    duration: float

    @property
    def time_scale(self) -> float: ...

    @property
    def breakpoints(self) -> tuple[float, ...]: ...

    def derivatives(self, t: np.ndarray, max_order: int) -> np.ndarray:
        """Position derivatives 0..max_order at times ``t``: array (max_order + 1, T, 3), SI."""
        ...

    def derivatives_flat(self, t: np.ndarray, lo: int, hi: int) -> np.ndarray:
        """Derivatives of orders lo..hi side by side: (T, 3 (hi - lo + 1)); column
        ``3 (r - lo) + i`` is the r-th derivative of coordinate i (the compiled kernel's layout)."""
        ...

    def pieces(self) -> tuple["Trajectory", ...]:
        """The smooth pieces in time order, each certified by the checker on its own closed
        interval (a smooth path is its own single piece)."""
        ...

    def derivative_bound(self, order: int, t0: float | None = None,
                         t1: float | None = None) -> np.ndarray | None:
        """A rigorous bound of ``|x^(order)(t)|`` per coordinate, (3,) array in m/s^order, over
        the path's interval (or its part [t0, t1]); None when the path knows none. The checker's
        proof rests on it (:mod:`quadopt.checking._enclosure`): without one, nothing is certified."""
        ...


@runtime_checkable
class Yaw(Protocol):
    """What the checker and the optimisers need of the Euler yaw alpha (rad).

    Attributes
    ----------
    time_scale : float
        Shortest time over which the attitude changes character, s (inf for a constant yaw).
    constant : float or None
        The angle, rad, when the yaw is declared constant (the physics then treats it as a
        number, and the optimisers may sample one period only); None otherwise.
    """

    @property
    def time_scale(self) -> float: ...

    @property
    def constant(self) -> float | None: ...

    def time_scale_between(self, a: float, b: float) -> float:
        """The shortest time scale of the yaw on ``[a, b]``, s (a show's yaw differs per piece)."""
        ...

    def derivatives(self, t: np.ndarray, max_order: int) -> np.ndarray:
        """Yaw derivatives 0..max_order at ``t``: (max_order + 1, T), rad, rad/s, ..."""
        ...

    def derivative_bound(self, order: int, t0: float | None = None,
                         t1: float | None = None) -> float | None:
        """A rigorous bound of ``|alpha^(order)(t)|``, rad/s^order, as for a trajectory."""
        ...


class TrajectoryBase:
    """Defaults for a smooth path of one piece: override what a subclass can do better."""

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return ()

    def pieces(self) -> tuple[Any, ...]:
        return (self,)

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> Any:
        return None  # no bound known: the checker certifies nothing for this path

    def derivatives_flat(self, t: Any, lo: int, hi: int) -> np.ndarray:
        d = self.derivatives(np.atleast_1d(np.asarray(t, dtype=float)), hi)[lo:]  # type: ignore[attr-defined]
        return d.transpose(1, 0, 2).reshape(d.shape[1], -1)


class YawBase:
    """Defaults for a yaw that is not declared constant and has one time scale throughout."""

    @property
    def constant(self) -> float | None:
        return None

    def time_scale_between(self, a: float, b: float) -> float:
        return float(self.time_scale)  # type: ignore[attr-defined]

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> Any:
        return None  # no bound known: the checker certifies nothing with this yaw


#: Classes already seen to implement each protocol. ``isinstance`` against a runtime-checkable
#: protocol looks every member up again on each call (about 0.15 ms on Python 3.11, a fifth of a
#: whole check of the Fig. 1 primitive, and paid per piece of a show), so a class that passed once
#: is remembered. The sets hold classes only, so they stay as small as the code base.
_IMPLEMENTS: dict[type, set[type]] = {}


def _implements(obj: Any, protocol: type) -> bool:
    seen = _IMPLEMENTS.setdefault(protocol, set())
    if type(obj) in seen:
        return True
    if isinstance(obj, protocol):
        seen.add(type(obj))
        return True
    return False


def is_trajectory(obj: Any) -> bool:
    """``isinstance(obj, Trajectory)``, remembered per class."""
    return _implements(obj, Trajectory)


def is_yaw(obj: Any) -> bool:
    """``isinstance(obj, Yaw)``, remembered per class."""
    return _implements(obj, Yaw)
