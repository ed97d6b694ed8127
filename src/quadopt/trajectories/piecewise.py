"""Polynomial pieces and piecewise paths and yaws: smooth pieces back to back in global time.

A :class:`PiecewiseTrajectory` is a path made of smooth pieces (Fourier primitives, eq. 2, or
:class:`PolynomialPiece`); :func:`quadopt.check` iterates its :meth:`~PiecewiseTrajectory.pieces`
and certifies each over its own closed interval, so that a derivative may jump at a join without
the checker refining across it. :func:`transition` is the degree-9 polynomial that joins two states
through snap (rotor forces need the 4th derivative of the path, eqs. 7-11), :func:`yaw_transition`
its counterpart for the Euler yaw. The shows build on these types, the exporters fit them.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput
from quadopt.trajectories.protocols import BOUND_RTOL, Trajectory, TrajectoryBase, Yaw, YawBase, _implements

__all__ = [
    "JOIN_ATOL", "TRANSITION_DEGREE", "TRANSITION_ORDER", "YAW_TRANSITION_ORDER", "PiecewiseTrajectory",
    "PiecewiseYaw", "PolynomialPiece", "PolynomialYaw", "SegmentYaw", "hermite_piece", "transition",
    "yaw_jumps", "yaw_transition",
]

#: Derivative orders matched at each end of a transition: position .. snap. Rotor forces need the
#: 4th derivative of the path (eqs. 7-11), so matching through snap keeps them continuous.
TRANSITION_ORDER = 4
#: Degree of a transition polynomial: 2 (TRANSITION_ORDER + 1) conditions per axis.
TRANSITION_DEGREE = 2 * TRANSITION_ORDER + 1
#: Yaw derivatives matched at each end of a transition (and at a direct join): yaw .. its 4th.
#: The rotor forces need yaw, yaw rate and yaw acceleration (eqs. 9-11: the body rates and their
#: rate of change), so order 2 keeps them continuous; order 4, as for the position, also keeps
#: their first derivatives continuous, and the checker, which reads the yaw's derivatives up to
#: the 4th at a piece's ends from the global piecewise yaw, then sees that piece's own values.
YAW_TRANSITION_ORDER = 4
#: Joins of consecutive pieces must agree in time to this, s.
JOIN_ATOL = 1e-9


# -- polynomial pieces and piecewise paths ------------------------------------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class PolynomialPiece(TrajectoryBase):
    """One polynomial per axis in local time ``tau = t - t0``, ``tau in [0, duration]``.

    Parameters
    ----------
    coefficients : (D + 1, 3) array
        Row j holds the coefficient of ``tau**j`` (ascending powers) for x, y, z; m / s^j.
    t0 : float
        Global start time, s.
    duration : float
        Length, s, > 0.
    yaw : (D_yaw + 1,) array, optional
        Ascending-power coefficients of the Euler yaw, rad / s^j (carried for export; the checker
        takes the yaw separately).

    Notes
    -----
    Derivatives of every order are exact: ``d^r/dt^r tau^j = j!/(j-r)! tau^(j-r)``.
    """

    coefficients: np.ndarray
    t0: float
    duration: float
    yaw: np.ndarray | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "coefficients", finite_array("PolynomialPiece.coefficients", self.coefficients,
                                                (None, 3)))
        if self.coefficients.shape[0] == 0:
            raise InvalidInput("PolynomialPiece.coefficients", self.coefficients,
                               "at least one row (the constant term)")
        set_(self, "t0", finite_float("PolynomialPiece.t0", self.t0))
        set_(self, "duration", finite_float("PolynomialPiece.duration", self.duration, positive=True))
        if self.yaw is not None:
            set_(self, "yaw", finite_array("PolynomialPiece.yaw", self.yaw, (None,)))

    @property
    def degree(self) -> int:
        return int(self.coefficients.shape[0]) - 1

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def time_scale(self) -> float:
        """duration / degree, s: a degree-D polynomial has at most D - 1 turning points, so the
        checker's grid then holds ``SAMPLES_PER_FEATURE`` samples per turning point."""
        return self.duration / max(1, self.degree)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return ()

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Derivatives 0..max_order at global times ``t``: array (max_order + 1, T, 3), SI."""
        tau = np.atleast_1d(np.asarray(t, dtype=float)) - self.t0
        return _poly_derivatives(self.coefficients, tau, max_order)

    def yaw_derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Yaw derivatives 0..max_order at ``t``: (max_order + 1, T), rad, rad/s, ... (0 if no yaw)."""
        tau = np.atleast_1d(np.asarray(t, dtype=float)) - self.t0
        if self.yaw is None:
            return np.zeros((max_order + 1, tau.size))
        return _poly_derivatives(self.yaw[:, None], tau, max_order)[:, :, 0]

    def derivative(self, t: Any, order: int = 0) -> np.ndarray:
        scalar = np.ndim(t) == 0
        d = self.derivatives(t, order)[order]
        return d[0] if scalar else d

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> np.ndarray:
        """A bound of ``|x^(order)|`` over the piece, per coordinate: (3,) array, m/s^order."""
        return _poly_derivative_bound(self.coefficients, order, self.duration)

    def __repr__(self) -> str:
        return f"PolynomialPiece(degree={self.degree}, t0={self.t0:g}, duration={self.duration:g})"


def _poly_derivatives(coefficients: np.ndarray, tau: np.ndarray, max_order: int) -> np.ndarray:
    """Horner evaluation of every derivative of ascending-power polynomials (columns)."""
    n_rows, n_cols = coefficients.shape
    out = np.zeros((max_order + 1, tau.size, n_cols))
    for r in range(min(max_order, n_rows - 1) + 1):
        j = np.arange(r, n_rows)
        falling = np.array([math.perm(int(i), r) for i in j], dtype=float)
        c = coefficients[r:] * falling[:, None]
        acc = np.broadcast_to(c[-1], (tau.size, n_cols)).copy()
        for row in c[-2::-1]:
            acc = acc * tau[:, None] + row
        out[r] = acc
    return out


def _poly_derivative_bound(coefficients: np.ndarray, order: int, duration: float) -> np.ndarray:
    """``sum_j |c_j| j!/(j - r)! D^(j - r)`` (rounded up): bounds the r-th derivative of ascending-
    power polynomials (columns) on ``tau in [0, D]``; what the checker's enclosures rest on."""
    total = np.zeros(coefficients.shape[1:])
    for j in range(order, coefficients.shape[0]):
        total = total + np.abs(coefficients[j]) * (math.perm(j, order) * duration ** (j - order))
    return total * (1.0 + BOUND_RTOL)


class _Pieces:
    """What a piecewise path and a piecewise yaw share: pieces back to back in global time.

    Subclasses are frozen dataclasses with one field ``pieces_``, and set ``_KIND`` (the name in
    error messages), ``_SHAPE`` (the trailing shape of one derivative: ``(3,)`` or ``()``) and
    ``_CONTRACT`` (the protocol every piece implements: ``Trajectory`` or ``Yaw``).
    """

    _KIND = "pieces"
    _SHAPE: tuple[int, ...] = ()
    _CONTRACT: type = Trajectory
    pieces_: tuple[Any, ...]

    def _validate(self) -> None:
        pieces = tuple(self.pieces_)
        if not pieces:
            raise InvalidInput(f"{self._KIND}.pieces", pieces, "at least one piece")
        for i, p in enumerate(pieces):
            placed = isinstance(getattr(p, "t0", None), (int, float)) and \
                isinstance(getattr(p, "duration", None), (int, float))
            if not _implements(p, self._CONTRACT) or not placed:
                raise InvalidInput(f"{self._KIND}.pieces[{i}]", p,
                                   f"a {self._CONTRACT.__name__} with a float t0 and duration")
        for i, (p, q) in enumerate(zip(pieces[:-1], pieces[1:])):
            if abs(p.t0 + p.duration - q.t0) > JOIN_ATOL * max(1.0, abs(q.t0)):
                raise InvalidInput(f"{self._KIND}.pieces[{i + 1}].t0", q.t0,
                                   f"the end of piece {i}, t = {p.t0 + p.duration:.12g} s")
        object.__setattr__(self, "pieces_", pieces)
        object.__setattr__(self, "_starts", np.array([p.t0 for p in pieces]))

    def pieces(self) -> tuple[Any, ...]:
        """The smooth pieces, in time order (what :func:`quadopt.check` iterates)."""
        return self.pieces_

    def __len__(self) -> int:
        return len(self.pieces_)

    @property
    def t0(self) -> float:
        return float(self.pieces_[0].t0)

    @property
    def duration(self) -> float:
        last = self.pieces_[-1]
        return float(last.t0 + last.duration - self.t0)

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Interior joins, s."""
        return tuple(float(p.t0) for p in self.pieces_[1:])

    def piece_index(self, t: Any) -> np.ndarray:
        """Index of the piece that owns each time (the later piece at a join), clipped to range."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.searchsorted(self._starts, t, side="right") - 1  # type: ignore[attr-defined]
        return np.clip(idx, 0, len(self.pieces_) - 1)

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Derivatives 0..max_order at global times ``t``: (max_order + 1, T, *shape), SI."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((max_order + 1, t.size) + self._SHAPE)
        idx = self.piece_index(t)
        for i in np.unique(idx):
            sel = idx == i
            out[:, sel] = self.pieces_[i].derivatives(t[sel], max_order)
        return out

    def __repr__(self) -> str:
        return f"{self._KIND}({len(self.pieces_)} pieces, t = [{self.t0:g}, {self.t_end:g}] s)"


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class PiecewiseTrajectory(_Pieces, TrajectoryBase):
    """Smooth pieces back to back: a path the checker, the plots and the exporters accept.

    Parameters
    ----------
    pieces : sequence of trajectories
        Each with ``t0``, ``duration``, ``time_scale`` and ``derivatives`` (a
        :class:`~quadopt.FourierPrimitive`, a :class:`PolynomialPiece`, ...); piece i + 1 starts
        where piece i ends (to ``JOIN_ATOL``).

    Notes
    -----
    At a join, :meth:`derivatives` uses the later piece. The checker never crosses a join: it
    iterates :meth:`pieces` and certifies each smooth piece over its own closed interval.
    """

    pieces_: tuple[Any, ...]
    _KIND = "PiecewiseTrajectory"
    _SHAPE = (3,)
    _CONTRACT = Trajectory

    def __post_init__(self) -> None:
        self._validate()

    @property
    def time_scale(self) -> float:
        return min(p.time_scale for p in self.pieces_)

    def derivative(self, t: Any, order: int = 0) -> np.ndarray:
        scalar = np.ndim(t) == 0
        d = self.derivatives(t, order)[order]
        return d[0] if scalar else d


def transition(start: np.ndarray, end: np.ndarray, t0: float, duration: float) -> PolynomialPiece:
    """The degree-9 polynomial from state ``start`` to state ``end`` in ``duration`` seconds.

    Parameters
    ----------
    start, end : (5, 3) arrays
        Position, velocity, acceleration, jerk and snap (m, m/s, ..., m/s^4) at the two ends.
    t0 : float
        Global start time, s.
    duration : float
        s, > 0.

    Notes
    -----
    See :func:`hermite_piece`: 10 conditions per axis, degree 9.
    """
    start = finite_array("transition.start", start, (TRANSITION_ORDER + 1, 3))
    end = finite_array("transition.end", end, (TRANSITION_ORDER + 1, 3))
    return hermite_piece(start, end, t0, duration)


def hermite_piece(start: np.ndarray, end: np.ndarray, t0: float, duration: float) -> PolynomialPiece:
    """The polynomial of degree 2K + 1 matching derivatives 0..K at both ends.

    Parameters
    ----------
    start, end : (K + 1, 3) arrays
        Derivatives 0..K (m, m/s, ...) at ``t0`` and at ``t0 + duration``.
    t0, duration : float
        s; duration > 0.

    Notes
    -----
    Solved in the unit variable ``s = tau / duration`` (conditions ``duration^k x^(k)``) so that
    the Hermite system stays well conditioned for any duration, then rescaled:
    ``c_j = c~_j / duration^j``.
    """
    duration = finite_float("duration", duration, positive=True)
    return PolynomialPiece(_hermite_coefficients(start, end, duration), t0, duration)


def _hermite_coefficients(start: Any, end: Any, duration: float) -> np.ndarray:
    """Ascending-power coefficients (2K + 2, C) of the Hermite polynomials matching derivatives
    0..K of every column of ``start`` and ``end`` (each (K + 1, C)) at tau = 0 and tau = duration."""
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    order = start.shape[0] - 1
    n = 2 * (order + 1)
    m = np.zeros((n, n))
    rhs = np.zeros((n, start.shape[1]))
    for k in range(order + 1):
        m[k, k] = math.factorial(k)
        m[order + 1 + k, k:] = [math.perm(j, k) for j in range(k, n)]
        rhs[k] = start[k] * duration**k
        rhs[order + 1 + k] = end[k] * duration**k
    unit = np.linalg.solve(m, rhs)
    return unit / (duration ** np.arange(n))[:, None]


# -- yaw: the fourth flat output, piece by piece ---------------------------------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class PolynomialYaw(YawBase):
    """An Euler yaw polynomial in local time ``tau = t - t0``, ``tau in [0, duration]``.

    Parameters
    ----------
    coefficients : (D + 1,) array
        Ascending powers of tau, rad / s^j.
    t0 : float
        Global start time, s.
    duration : float
        s, > 0.
    """

    coefficients: np.ndarray
    t0: float
    duration: float

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "coefficients", finite_array("PolynomialYaw.coefficients", self.coefficients,
                                                (None,)))
        if self.coefficients.size == 0:
            raise InvalidInput("PolynomialYaw.coefficients", self.coefficients,
                               "at least one number (the constant term)")
        set_(self, "t0", finite_float("PolynomialYaw.t0", self.t0))
        set_(self, "duration", finite_float("PolynomialYaw.duration", self.duration, positive=True))

    @property
    def degree(self) -> int:
        return int(self.coefficients.size) - 1

    @property
    def time_scale(self) -> float:
        """duration / degree, s (as :attr:`PolynomialPiece.time_scale`; inf for a constant)."""
        return self.duration / self.degree if self.degree else math.inf

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Yaw derivatives 0..max_order at global times ``t``: (max_order + 1, T), rad, rad/s, ..."""
        tau = np.atleast_1d(np.asarray(t, dtype=float)) - self.t0
        return _poly_derivatives(self.coefficients[:, None], tau, max_order)[:, :, 0]

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> float:
        """A bound of ``|alpha^(order)|`` over the piece, rad/s^order."""
        return float(_poly_derivative_bound(self.coefficients[:, None], order, self.duration)[0])


@dataclasses.dataclass(frozen=True, eq=False)
class SegmentYaw(YawBase):
    """A segment's yaw (constant or :class:`~quadopt.FourierYaw`) placed at global time ``t0``.

    ``derivatives(t)`` is the segment's yaw at local time ``t - t0``, so a Fourier yaw starts at
    phase 0 with its segment, as the segment's primitive does.
    """

    local: Any
    t0: float
    duration: float

    @property
    def time_scale(self) -> float:
        return float(self.local.time_scale)

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return self.local.derivatives(t - self.t0, max_order)

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> Any:
        """The local yaw's bound (a shift in time changes no bound), rad/s^order."""
        return self.local.derivative_bound(order)


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class PiecewiseYaw(_Pieces, YawBase):
    """Yaw pieces back to back, in global time: the yaw :func:`quadopt.check` takes for a show.

    Parameters
    ----------
    pieces : sequence
        Each with ``t0``, ``duration``, ``time_scale`` and ``derivatives(t, K) -> (K + 1, T)``
        (:class:`PolynomialYaw`, :class:`SegmentYaw`); piece i + 1 starts where piece i ends.

    Notes
    -----
    At a join, :meth:`derivatives` uses the later piece, as :class:`PiecewiseTrajectory` does.
    The checker evaluates this object in global time on each piece of the path; a show's yaw
    pieces share the path's breakpoints and match yaw through ``YAW_TRANSITION_ORDER`` at each
    join, so the values the checker reads at a piece's end are that piece's own to round-off.
    """

    pieces_: tuple[Any, ...]
    _KIND = "PiecewiseYaw"
    _SHAPE = ()
    _CONTRACT = Yaw

    def __post_init__(self) -> None:
        self._validate()

    @property
    def time_scale(self) -> float:
        """The shortest time scale of any piece, s (the checker applies it to every piece)."""
        return min(float(p.time_scale) for p in self.pieces_)

    def time_scale_between(self, a: float, b: float) -> float:
        """The shortest time scale of the pieces that overlap [a, b], s."""
        inside = [p.time_scale for p in self.pieces_
                  if p.t0 < b - JOIN_ATOL and p.t0 + p.duration > a + JOIN_ATOL]
        return min(inside) if inside else self.time_scale

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> Any:
        """The largest bound of the pieces that overlap [t0, t1] (all pieces without a window);
        None when one of them gives none."""
        a = -math.inf if t0 is None else t0
        b = math.inf if t1 is None else t1
        inside = [p for p in self.pieces_ if p.t0 < b - JOIN_ATOL and p.t0 + p.duration > a + JOIN_ATOL]
        bounds = [p.derivative_bound(order) for p in (inside or self.pieces_)]
        return None if any(x is None for x in bounds) else max(float(x) for x in bounds)


def yaw_transition(start: Any, end: Any, t0: float, duration: float) -> PolynomialYaw:
    """The yaw polynomial of degree 2K + 1 from yaw state ``start`` to ``end`` in ``duration`` s.

    Parameters
    ----------
    start, end : (K + 1,) arrays
        Yaw and its derivatives 0..K (rad, rad/s, ...) at the two ends; a show's transitions use
        K = ``YAW_TRANSITION_ORDER`` (degree 9), the Crazyflie fit K = 3 (degree 7).
    t0, duration : float
        s; duration > 0.

    Notes
    -----
    The Hermite solve of :func:`hermite_piece`. Holding a yaw (equal angles, zero derivatives)
    gives exactly the constant polynomial.
    """
    start = finite_array("yaw_transition.start", start, (None,))
    end = finite_array("yaw_transition.end", end, (start.size,))
    if start.size == 0:
        raise InvalidInput("yaw_transition.start", start, "at least the yaw angle")
    duration = finite_float("yaw_transition.duration", duration, positive=True)
    if np.all(start[1:] == 0) and np.all(end == start):  # holding a yaw: exactly the constant
        return PolynomialYaw(start[:1], t0, duration)
    return PolynomialYaw(_hermite_coefficients(start[:, None], end[:, None], duration)[:, 0], t0,
                         duration)


def yaw_jumps(yaw: PiecewiseYaw, order: int = YAW_TRANSITION_ORDER) -> np.ndarray:
    """Relative jumps of yaw derivatives 0..order at each join: (joins, order + 1) array.

    Entry (j, k) is ``|left - right| / max(1, |left|)`` for derivative k at join j, with each side
    evaluated on its own piece (the check that a show's yaw is continuous where its pieces meet).
    """
    pieces = yaw.pieces()
    out = np.zeros((len(pieces) - 1, order + 1))
    for j, (p, q) in enumerate(zip(pieces[:-1], pieces[1:])):
        left = p.derivatives(q.t0, order)[:, 0]
        right = q.derivatives(q.t0, order)[:, 0]
        out[j] = np.abs(left - right) / np.maximum(1.0, np.abs(left))
    return out
