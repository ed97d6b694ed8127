"""Choreography: primitives in sequence, set to a tempo, joined by transitions smooth through snap.

The paper's fourth element of dance is *structure* (Sec. II): primitives "combined into sequences,
which can in turn be combined to create an overall choreographic performance". Here a show is an
ordered list of :class:`Segment` (a Fourier primitive, eq. 2, held for a whole number of beats),
played at one tempo. The tempo sets each primitive's fundamental frequency,

    omega = 2 pi (bpm / 60) / beats_per_period,

so that every segment starts and ends on a beat. Between two segments quadopt inserts a transition
of a whole number of beats: a degree-9 polynomial per axis that matches position, velocity,
acceleration, jerk and snap of both neighbours (10 conditions per axis). Rotor forces depend on
the snap of the path (eqs. 7-11 need its 4th derivative), so anything less smooth
would make them jump at the joins.

Yaw, the fourth flat output, is chosen per segment: a constant Euler yaw or a
:class:`~quadopt.FourierYaw` on the segment's tempo. The transitions turn the vehicle with a
degree-9 polynomial that matches yaw through its 4th derivative at both ends (the rotor forces
depend on yaw, yaw rate and yaw acceleration; matching through the 4th, like the position, keeps
their first derivatives continuous too). :meth:`Choreography.yaw_trajectory` is the show's yaw as
a :class:`PiecewiseYaw` with the same pieces as the path.

The whole show is a :class:`PiecewiseTrajectory` whose ``pieces()`` are the segments and the
transitions; :func:`quadopt.check` certifies it with its yaw, refining inside each smooth piece.
:func:`run_show` checks every segment and transition on its own and the show as a whole, and can
repair infeasible segments in place (tempo fixed) with :func:`quadopt.repairing.repair`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Sequence

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.errors import InvalidInput, ProblemFileError
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import ConstantYaw, FourierPrimitive, FourierYaw

__all__ = [
    "PolynomialPiece", "PiecewiseTrajectory", "Segment", "Choreography", "ShowItem", "ItemReport",
    "ShowReport", "SegmentRepair", "transition", "hermite_piece", "lengthen_transitions",
    "repair_segments", "run_show", "load_show", "PolynomialYaw", "SegmentYaw", "PiecewiseYaw",
    "yaw_transition", "yaw_jumps", "SHOW_TABLE_DOC",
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
#: Relative tolerance on "a whole number of beats" (lengths come from floats such as 60 / bpm).
BEAT_RTOL = 1e-9
#: Joins of consecutive pieces must agree in time to this, s.
JOIN_ATOL = 1e-9
#: A join without a transition (0 beats) needs the two states to agree through snap to this,
#: relative to the size of each derivative (scale max(1, |x^(k)|)).
DIRECT_JOIN_RTOL = 1e-9


# -- polynomial pieces and piecewise paths ------------------------------------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class PolynomialPiece:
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


class _Pieces:
    """What a piecewise path and a piecewise yaw share: pieces back to back in global time.

    Subclasses are frozen dataclasses with one field ``pieces_``, and set ``_KIND`` (the name in
    error messages) and ``_SHAPE`` (the trailing shape of one derivative: ``(3,)`` or ``()``).
    """

    _KIND = "pieces"
    _SHAPE: tuple[int, ...] = ()
    pieces_: tuple[Any, ...]

    def _validate(self) -> None:
        pieces = tuple(self.pieces_)
        if not pieces:
            raise InvalidInput(f"{self._KIND}.pieces", pieces, "at least one piece")
        for i, p in enumerate(pieces):
            for attr in ("t0", "duration", "time_scale", "derivatives"):
                if not hasattr(p, attr):
                    raise InvalidInput(f"{self._KIND}.pieces[{i}]", p, f"a piece with {attr!r}")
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
class PiecewiseTrajectory(_Pieces):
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
class PolynomialYaw:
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


@dataclasses.dataclass(frozen=True, eq=False)
class SegmentYaw:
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


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class PiecewiseYaw(_Pieces):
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


# -- the show ---------------------------------------------------------------------------------------
def _whole_beats(field: str, beats: float) -> int:
    n = round(beats)
    if abs(beats - n) > BEAT_RTOL * max(1.0, abs(beats)):
        raise InvalidInput(field, beats, "a whole number of beats, so that the next part starts "
                                         f"on a beat (nearest: {n})")
    return int(n)


@dataclasses.dataclass(frozen=True, eq=False)
class Segment:
    """A primitive held for a whole number of beats.

    Parameters
    ----------
    primitive : FourierPrimitive
        The shape (eq. 2) in its own time: phase 0 at the segment's start. Its ``t0`` and
        ``duration`` are ignored; its ``omega`` too unless ``beats_per_period`` is None.
    beats_per_period : float or None
        Beats in one period T of the primitive; the tempo then sets
        ``omega = 2 pi (bpm / 60) / beats_per_period``. None: keep the primitive's omega (its
        period in beats follows from the tempo).
    periods, beats, seconds : float
        The length, given exactly one way; it must come to a whole number of beats.
    name : str
        Shown in reports.
    yaw : float, FourierYaw or None
        The Euler yaw alpha during the segment: a constant (rad), or a
        :class:`~quadopt.FourierYaw` that rides on the segment's tempo: its harmonics are
        multiples of the segment's omega (its own ``omega`` is ignored, as the primitive's is) and
        it starts at phase 0 with the segment. None: the show's constant yaw.
        Yaw is not wrapped: a transition from 0 to 3 rad turns through 3 rad.
    """

    primitive: FourierPrimitive
    beats_per_period: float | None = 4.0
    periods: float | None = None
    beats: float | None = None
    seconds: float | None = None
    name: str = ""
    yaw: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.primitive, FourierPrimitive):
            raise InvalidInput("Segment.primitive", self.primitive, "a FourierPrimitive")
        if isinstance(self.yaw, ConstantYaw):
            object.__setattr__(self, "yaw", self.yaw.value)
        if self.yaw is not None and not isinstance(self.yaw, FourierYaw):
            if isinstance(self.yaw, bool) or not isinstance(self.yaw, (int, float, np.floating,
                                                                       np.integer)):
                raise InvalidInput("Segment.yaw", self.yaw,
                                   "a constant Euler yaw in rad, a FourierYaw, or None")
            object.__setattr__(self, "yaw", finite_float("Segment.yaw", self.yaw))
        if self.beats_per_period is not None:
            object.__setattr__(self, "beats_per_period", finite_float(
                "Segment.beats_per_period", self.beats_per_period, positive=True))
        given = [k for k in ("periods", "beats", "seconds") if getattr(self, k) is not None]
        if len(given) != 1:
            raise InvalidInput("Segment", {k: getattr(self, k) for k in ("periods", "beats", "seconds")},
                               "exactly one of periods, beats or seconds")
        object.__setattr__(self, given[0], finite_float(f"Segment.{given[0]}", getattr(self, given[0]),
                                                        positive=True))

    def omega(self, bpm: float) -> float:
        """Fundamental frequency at tempo ``bpm``, rad/s."""
        if self.beats_per_period is None:
            return self.primitive.omega
        return 2.0 * math.pi * (bpm / 60.0) / self.beats_per_period

    def n_beats(self, bpm: float) -> int:
        """Length in beats at tempo ``bpm`` (raises unless whole)."""
        beat = 60.0 / bpm
        if self.beats is not None:
            value = self.beats
        elif self.seconds is not None:
            value = self.seconds / beat
        else:
            value = self.periods * (2.0 * math.pi / self.omega(bpm)) / beat  # type: ignore[operator]
        label = self.name or "segment"
        return _whole_beats(f"Segment({label!r}).length", value)

    def local_primitive(self, bpm: float) -> FourierPrimitive:
        """The primitive at the tempo, in local time (t0 = 0), over the segment's length."""
        p = self.primitive
        return FourierPrimitive(self.omega(bpm), p.a0, p.a, p.b, t0=0.0,
                                duration=self.n_beats(bpm) * 60.0 / bpm)

    def local_yaw(self, bpm: float, default: float = 0.0) -> "ConstantYaw | FourierYaw":
        """The yaw at the tempo, in local time (phase 0 at t = 0); ``default`` if none is set."""
        if self.yaw is None:
            return ConstantYaw(default)
        if isinstance(self.yaw, FourierYaw):
            y = self.yaw
            return FourierYaw(self.omega(bpm), y.a0, y.a, y.b)
        return ConstantYaw(self.yaw)

    def with_primitive(self, primitive: FourierPrimitive) -> "Segment":
        return dataclasses.replace(self, primitive=primitive)


def _shift(primitive: FourierPrimitive, t_start: float) -> FourierPrimitive:
    """The same motion with phase 0 at global time ``t_start``.

    ``a cos(kW(t - T)) + b sin(kW(t - T)) = (a cos kWT - b sin kWT) cos kWt
    + (a sin kWT + b cos kWT) sin kWt``: still a Fourier primitive, eq. (2).
    """
    k = np.arange(1, primitive.n_harmonics + 1, dtype=float)
    ph = (primitive.omega * k * t_start)[:, None]
    c, s = np.cos(ph), np.sin(ph)
    a = primitive.a * c - primitive.b * s
    b = primitive.a * s + primitive.b * c
    return FourierPrimitive(primitive.omega, primitive.a0, a, b, t0=t_start,
                            duration=primitive.duration)


def _rest_yaw(state: np.ndarray) -> np.ndarray:
    """The yaw state at rest: the same angle, every derivative zero."""
    rest = np.zeros_like(state)
    rest[0] = state[0]
    return rest


@dataclasses.dataclass(frozen=True)
class ShowItem:
    """One smooth part of a show.

    Attributes
    ----------
    kind : {"segment", "transition", "lead-in", "lead-out"}
    index : int
        Segment index (for a transition: the segment it leaves; -1 for the lead-in).
    name : str
    trajectory : FourierPrimitive or PolynomialPiece
        In global time.
    beat : int
        The beat on which it starts (0 = show start).
    beats : int
        Its length in beats.
    yaw : SegmentYaw or PolynomialYaw
        The Euler yaw over the same interval, in global time (what the checker takes with
        ``trajectory``).
    """

    kind: str
    index: int
    name: str
    trajectory: Any
    beat: int
    beats: int
    yaw: Any = None

    @property
    def t0(self) -> float:
        return float(self.trajectory.t0)

    @property
    def t_end(self) -> float:
        return float(self.trajectory.t0 + self.trajectory.duration)


@dataclasses.dataclass(frozen=True, eq=False)
class Choreography:
    """A show: segments in order at one tempo, with transitions smooth through snap.

    Parameters
    ----------
    segments : sequence of Segment
    bpm : float
        Tempo, beats per minute, > 0. One beat lasts ``60 / bpm`` s.
    transition_beats : int or sequence of int
        Length of the transition after each segment but the last (one number for all, or one per
        join). 0 joins two segments directly, which is allowed only when their states already
        agree through snap.
    yaw : float
        Constant Euler yaw alpha, rad, of every segment that sets no yaw of its own (the
        paper's alpha = 0). Segments may turn (:attr:`Segment.yaw`); the transitions then match
        yaw through its ``YAW_TRANSITION_ORDER``-th derivative, and :meth:`yaw_trajectory` is the
        show's yaw for the checker.
    lead_in_beats, lead_out_beats : int
        Optional transitions from rest (hover at the first segment's start point) and back to
        rest at the end, so that the exported show starts and ends hovering. 0: none.
    t0 : float
        Show start time, s.
    name : str
    """

    segments: tuple[Segment, ...]
    bpm: float
    transition_beats: Any = 2
    yaw: float = 0.0
    lead_in_beats: int = 0
    lead_out_beats: int = 0
    t0: float = 0.0
    name: str = "show"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        segments = tuple(self.segments)
        if not segments:
            raise InvalidInput("Choreography.segments", self.segments, "at least one Segment")
        for i, s in enumerate(segments):
            if not isinstance(s, Segment):
                raise InvalidInput(f"Choreography.segments[{i}]", s, "a Segment")
        set_(self, "segments", segments)
        set_(self, "bpm", finite_float("Choreography.bpm", self.bpm, positive=True))
        joins = len(segments) - 1
        tb = self.transition_beats
        if np.ndim(tb) == 0:
            tb = [tb] * joins
        tb = list(tb)
        if len(tb) != joins:
            raise InvalidInput("Choreography.transition_beats", self.transition_beats,
                               f"one number or {joins} (one per join)")
        tb = tuple(_whole_beats(f"Choreography.transition_beats[{i}]",
                                finite_float(f"Choreography.transition_beats[{i}]", v, nonnegative=True))
                   for i, v in enumerate(tb))
        set_(self, "transition_beats", tb)
        for f in ("lead_in_beats", "lead_out_beats"):
            v = finite_float(f"Choreography.{f}", getattr(self, f), nonnegative=True)
            set_(self, f, _whole_beats(f"Choreography.{f}", v))
        set_(self, "yaw", finite_float("Choreography.yaw", self.yaw))
        set_(self, "t0", finite_float("Choreography.t0", self.t0))
        for s in segments:  # every length must be whole beats: fail at construction
            s.n_beats(self.bpm)
        set_(self, "_items", None)

    @property
    def beat(self) -> float:
        """Length of one beat, s."""
        return 60.0 / self.bpm

    def beat_time(self, beat: Any) -> Any:
        """Global time of a beat number (0 = show start), s."""
        return self.t0 + np.asarray(beat, dtype=float) * self.beat

    def items(self) -> tuple[ShowItem, ...]:
        """Segments and transitions in time order, placed on the beat grid."""
        cached = self._items  # type: ignore[attr-defined]
        if cached is not None:
            return cached
        out: list[ShowItem] = []
        beat = 0
        locals_ = [s.local_primitive(self.bpm) for s in self.segments]
        yaws = [s.local_yaw(self.bpm, self.yaw) for s in self.segments]
        ky = YAW_TRANSITION_ORDER
        if self.lead_in_beats:
            first = locals_[0].derivatives(0.0, TRANSITION_ORDER)[:, 0]
            rest = np.zeros_like(first)
            rest[0] = first[0]
            first_yaw = yaws[0].derivatives(0.0, ky)[:, 0]
            d = self.lead_in_beats * self.beat
            out.append(ShowItem("lead-in", -1, "lead-in", transition(rest, first, self.t0, d),
                                beat, self.lead_in_beats,
                                yaw_transition(_rest_yaw(first_yaw), first_yaw, self.t0, d)))
            beat += self.lead_in_beats
        for i, (seg, loc) in enumerate(zip(self.segments, locals_)):
            n = seg.n_beats(self.bpm)
            start = float(self.beat_time(beat))
            placed = _shift(loc, start)
            placed_yaw = SegmentYaw(yaws[i], start, placed.duration)
            out.append(ShowItem("segment", i, seg.name or f"segment {i}", placed, beat, n,
                                placed_yaw))
            beat += n
            if i == len(self.segments) - 1:
                break
            tb = self.transition_beats[i]
            t_end = placed.t0 + placed.duration
            end_state = placed.derivatives(t_end, TRANSITION_ORDER)[:, 0]
            next_state = locals_[i + 1].derivatives(0.0, TRANSITION_ORDER)[:, 0]
            end_yaw = placed_yaw.derivatives(t_end, ky)[:, 0]
            next_yaw = yaws[i + 1].derivatives(0.0, ky)[:, 0]
            if tb == 0:
                scale = np.maximum(1.0, np.abs(end_state))
                jump = np.abs(end_state - next_state) / scale
                if np.any(jump > DIRECT_JOIN_RTOL):
                    k = int(np.argmax(np.max(jump, axis=1)))
                    raise InvalidInput(
                        f"Choreography.transition_beats[{i}]", 0,
                        f">= 1: segments {i} and {i + 1} do not meet through snap (derivative "
                        f"{k} jumps by {np.max(np.abs(end_state - next_state)[k]):.3g})")
                yaw_jump = np.abs(end_yaw - next_yaw) / np.maximum(1.0, np.abs(end_yaw))
                if np.any(yaw_jump > DIRECT_JOIN_RTOL):
                    k = int(np.argmax(yaw_jump))
                    raise InvalidInput(
                        f"Choreography.transition_beats[{i}]", 0,
                        f">= 1: the yaws of segments {i} and {i + 1} do not meet through "
                        f"derivative {ky} (yaw derivative {k} jumps by "
                        f"{abs(end_yaw[k] - next_yaw[k]):.3g} rad/s^{k})")
                continue
            d = tb * self.beat
            t_join = float(self.beat_time(beat))
            piece = transition(end_state, next_state, t_join, d)
            out.append(ShowItem("transition", i, f"transition {i}->{i + 1}", piece, beat, tb,
                                yaw_transition(end_yaw, next_yaw, t_join, d)))
            beat += tb
        if self.lead_out_beats:
            last, last_yaw = out[-1].trajectory, out[-1].yaw
            t_end = last.t0 + last.duration
            end_state = last.derivatives(t_end, TRANSITION_ORDER)[:, 0]
            rest = np.zeros_like(end_state)
            rest[0] = end_state[0]
            end_yaw = last_yaw.derivatives(t_end, ky)[:, 0]
            d = self.lead_out_beats * self.beat
            t_out = float(self.beat_time(beat))
            out.append(ShowItem("lead-out", len(self.segments), "lead-out",
                                transition(end_state, rest, t_out, d), beat, self.lead_out_beats,
                                yaw_transition(end_yaw, _rest_yaw(end_yaw), t_out, d)))
        items = tuple(out)
        object.__setattr__(self, "_items", items)
        return items

    def trajectory(self) -> PiecewiseTrajectory:
        """The whole show as one path (what :func:`quadopt.check` and the exporters take)."""
        return PiecewiseTrajectory(tuple(it.trajectory for it in self.items()))

    def yaw_trajectory(self) -> PiecewiseYaw:
        """The show's Euler yaw in global time, with the same pieces as :meth:`trajectory`: pass
        both to :func:`quadopt.check` (``check(show.trajectory(), vehicle, show.yaw_trajectory())``)."""
        return PiecewiseYaw(tuple(it.yaw for it in self.items()))

    @property
    def n_beats(self) -> int:
        last = self.items()[-1]
        return last.beat + last.beats

    @property
    def duration(self) -> float:
        return self.n_beats * self.beat

    def segment_boundaries(self) -> tuple[float, ...]:
        """Start and end times of every item (segments and transitions), s, on the beat grid."""
        items = self.items()
        return tuple([it.t0 for it in items] + [items[-1].t_end])

    def with_segments(self, segments: Sequence[Segment]) -> "Choreography":
        return dataclasses.replace(self, segments=tuple(segments))

    def __repr__(self) -> str:
        return (f"Choreography({self.name!r}, {len(self.segments)} segments, {self.bpm:g} bpm, "
                f"{self.n_beats} beats = {self.duration:.3g} s)")


# -- the show report ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ItemReport:
    """The checker's verdict on one segment or transition.

    Attributes
    ----------
    item : ShowItem
    report : FeasibilityReport
        Certified over the item's whole interval.
    """

    item: ShowItem
    report: FeasibilityReport

    @property
    def feasible(self) -> bool:
        return self.report.feasible

    def as_dict(self) -> dict[str, Any]:
        it = self.item
        return {"kind": it.kind, "index": it.index, "name": it.name, "beat": it.beat,
                "beats": it.beats, "t0": it.t0, "t_end": it.t_end, **self.report.as_dict()}


@dataclasses.dataclass(frozen=True)
class SegmentRepair:
    """What repair in place did to one segment.

    Attributes
    ----------
    index : int
        Segment index.
    result : RepairResult
        From :func:`quadopt.repairing.repair` (tempo fixed); certified by the checker.
    """

    index: int
    result: Any

    @property
    def feasible(self) -> bool:
        return bool(self.result.feasible)


@dataclasses.dataclass(frozen=True)
class ShowReport:
    """Verdicts for a whole show: per segment, per transition, and the show as one path.

    Attributes
    ----------
    choreography : Choreography
        The show that was checked (after repair, if any).
    vehicle : Vehicle
    items : tuple of ItemReport
        In time order.
    show : FeasibilityReport
        ``check(choreography.trajectory(), vehicle, choreography.yaw_trajectory())``: the whole
        show, every join included, with its yaw.
    repairs : tuple of SegmentRepair
        Segments repaired in place before this check (empty if none).
    original : ShowReport or None
        The report before repair.
    """

    choreography: Choreography
    vehicle: Vehicle
    items: tuple[ItemReport, ...]
    show: FeasibilityReport
    repairs: tuple[SegmentRepair, ...] = ()
    original: "ShowReport | None" = None

    @property
    def feasible(self) -> bool:
        return self.show.feasible

    @property
    def margin(self) -> float:
        return self.show.margin

    @property
    def infeasible(self) -> tuple[ItemReport, ...]:
        return tuple(r for r in self.items if not r.feasible)

    def segments(self) -> tuple[ItemReport, ...]:
        return tuple(r for r in self.items if r.item.kind == "segment")

    def transitions(self) -> tuple[ItemReport, ...]:
        return tuple(r for r in self.items if r.item.kind != "segment")

    def as_dict(self) -> dict[str, Any]:
        c = self.choreography
        return {
            "name": c.name, "bpm": c.bpm, "beats": c.n_beats, "duration": c.duration,
            "vehicle": self.vehicle.name, "feasible": self.feasible, "margin": self.margin,
            "show": self.show.as_dict(), "items": [r.as_dict() for r in self.items],
            "repairs": [{"segment": r.index, **r.result.as_dict()} for r in self.repairs],
            "original": None if self.original is None else {
                "feasible": self.original.feasible, "margin": self.original.margin,
                "infeasible": [r.item.name for r in self.original.infeasible]},
        }

    def __str__(self) -> str:
        c = self.choreography
        head = "FEASIBLE" if self.feasible else "INFEASIBLE"
        lines = [f"{head}: show {c.name!r} on {self.vehicle.name}: {len(c.segments)} segments at "
                 f"{c.bpm:g} bpm, {c.n_beats} beats = {c.duration:.3f} s, margin "
                 f"{self.margin:+.4g} m/s^2"]
        if self.original is not None:
            bad = ", ".join(r.item.name for r in self.original.infeasible) or "none"
            lines.append(f"  before repair: {'feasible' if self.original.feasible else 'INFEASIBLE'}"
                         f" (infeasible: {bad})")
        for r in self.repairs:
            res = r.result
            lines.append(f"  repaired segment {r.index} ({c.segments[r.index].name or r.index}): "
                         f"status {res.status}, moved {res.distance:.4g} m, "
                         f"{'feasible' if r.feasible else 'STILL INFEASIBLE'}")
        lines.append(f"  {'kind':<10} {'name':<22} {'beats':>11} {'t [s]':>17}  verdict     "
                     f"{'thrust':>9} {'rotors':>9}  binding")
        for r in self.items:
            it, rep = r.item, r.report
            verdict = "ok" if rep.feasible else "INFEASIBLE"
            b = rep.binding
            lines.append(f"  {it.kind:<10} {it.name[:22]:<22} {it.beat:>4}..{it.beat + it.beats:<5}"
                         f" {it.t0:>7.3f}..{it.t_end:<8.3f} {verdict:<10} {rep.thrust_margin:>+9.3f} "
                         f"{rep.motor_margin:>+9.3f}  {b.quantity} {b.bound} at t = {b.time:.3f} s")
        if any(seg.yaw is not None for seg in c.segments):
            lines.append("  yaw: " + "; ".join(
                f"{seg.name or i}: {_describe_yaw(seg.local_yaw(c.bpm, c.yaw))}"
                for i, seg in enumerate(c.segments)))
        lines.append("  whole show: " + str(self.show).splitlines()[0])
        return "\n".join(lines)


def _describe_yaw(yaw: Any) -> str:
    if isinstance(yaw, ConstantYaw):
        return f"{yaw.value:.4g} rad"
    return f"{yaw.a0:.4g} rad + Fourier, {yaw.a.size} harmonic(s) of {yaw.omega:.4g} rad/s"


def _check_items(choreography: Choreography, vehicle: Vehicle) -> tuple[ItemReport, ...]:
    return tuple(ItemReport(it, check(it.trajectory, vehicle, it.yaw))
                 for it in choreography.items())


def repair_segments(choreography: Choreography, vehicle: Vehicle, *, margin: float = 0.0,
                    only: Iterable[int] | None = None,
                    item_reports: Sequence[ItemReport] | None = None,
                    ) -> tuple[Choreography, tuple[SegmentRepair, ...]]:
    """Repair infeasible segments in place, tempo fixed (``fixed=("omega",)``).

    Each infeasible segment's primitive (at the show's tempo) is handed to
    :func:`quadopt.repairing.repair`; the nearest feasible primitive it returns replaces it, and the
    transitions around it are rebuilt from the new end states. Re-check the result with
    :func:`run_show`: a rebuilt transition is not certified by the repair of its neighbours.

    Parameters
    ----------
    choreography : Choreography
    vehicle : Vehicle
    margin : float
        Slack to keep from every rotor limit, m/s^2 (passed to ``repair``).
    only : iterable of int, optional
        Segment indices to consider; default all.
    item_reports : sequence of ItemReport, optional
        Verdicts already computed for ``choreography`` (saves re-checking).
    """
    from quadopt.optimisation import repair  # CasADi: import on first use

    reports = item_reports if item_reports is not None else _check_items(choreography, vehicle)
    wanted = None if only is None else set(only)
    segments = list(choreography.segments)
    done: list[SegmentRepair] = []
    for r in reports:
        it = r.item
        if it.kind != "segment" or r.feasible or (wanted is not None and it.index not in wanted):
            continue
        seg = segments[it.index]
        intent = seg.local_primitive(choreography.bpm)
        result = repair(intent, vehicle, fixed=("omega",), margin=margin,
                        yaw=seg.local_yaw(choreography.bpm, choreography.yaw))
        done.append(SegmentRepair(it.index, result))
        if result.feasible:
            p = result.primitive
            if not math.isclose(p.omega, intent.omega, rel_tol=1e-12):
                raise InvalidInput("repair(...).primitive.omega", p.omega,
                                   f"the show's tempo, omega = {intent.omega:.12g} rad/s")
            segments[it.index] = seg.with_primitive(
                FourierPrimitive(p.omega, p.a0, p.a, p.b))
    return choreography.with_segments(segments), tuple(done)


def lengthen_transitions(choreography: Choreography, vehicle: Vehicle, *, max_beats: int = 16,
                         ) -> tuple[Choreography, tuple[int | None, ...]]:
    """Give each infeasible transition more beats until the checker accepts it.

    Transition i is rebuilt with ``transition_beats[i] + 1, + 2, ...`` up to ``max_beats`` beats
    (its end states do not change, so the other parts are untouched) and certified on its own
    with :func:`quadopt.check`.

    Returns
    -------
    (Choreography, tuple)
        The new show, and per join the beats now used (None where no length up to ``max_beats``
        is feasible; that join keeps its old length).
    """
    if isinstance(max_beats, bool) or int(max_beats) != max_beats or max_beats < 1:
        raise InvalidInput("max_beats", max_beats, "an integer >= 1")
    beats = list(choreography.transition_beats)
    found: list[int | None] = list(beats)
    by_join = {it.index: it for it in choreography.items() if it.kind == "transition"}
    for i, it in sorted(by_join.items()):
        if check(it.trajectory, vehicle, it.yaw).feasible:
            continue
        start = it.trajectory.derivatives(it.t0, TRANSITION_ORDER)[:, 0]
        end = it.trajectory.derivatives(it.t_end, TRANSITION_ORDER)[:, 0]
        start_yaw = it.yaw.derivatives(it.t0, YAW_TRANSITION_ORDER)[:, 0]
        end_yaw = it.yaw.derivatives(it.t_end, YAW_TRANSITION_ORDER)[:, 0]
        found[i] = None
        for n in range(beats[i] + 1, int(max_beats) + 1):
            d = n * choreography.beat
            trial = transition(start, end, it.t0, d)
            if check(trial, vehicle, yaw_transition(start_yaw, end_yaw, it.t0, d)).feasible:
                found[i] = beats[i] = n
                break
    return dataclasses.replace(choreography, transition_beats=tuple(beats)), tuple(found)


def run_show(problem_or_choreography: Any, vehicle: Vehicle | None = None, *, repair: bool = False,
             margin: float = 0.0) -> ShowReport:
    """Check a show segment by segment, transition by transition, and as a whole.

    Parameters
    ----------
    problem_or_choreography : Choreography, or a Problem with ``choreography`` (or ``show``)
        and ``vehicle`` attributes (``quadopt.problem.load_problem`` of a ``task = "show"`` file).
    vehicle : Vehicle, optional
        Overrides the problem's vehicle; required with a bare Choreography.
    repair : bool
        Repair infeasible segments in place (tempo fixed) and re-check the show; the report keeps
        the verdict before repair in ``original``.
    margin : float
        Slack for the repair, m/s^2.

    Returns
    -------
    ShowReport
    """
    chor = problem_or_choreography
    if not isinstance(chor, Choreography):
        found = getattr(chor, "choreography", None) or getattr(chor, "show", None)
        if not isinstance(found, Choreography):
            raise InvalidInput("run_show.problem_or_choreography", chor,
                               "a Choreography or a show problem (task = \"show\")")
        if vehicle is None:
            vehicle = getattr(chor, "vehicle", None)
        top_yaw = getattr(chor, "yaw", 0.0)
        if not isinstance(top_yaw, (int, float)):
            raise InvalidInput("yaw", top_yaw, "a constant Euler yaw (rad) for a show")
        if top_yaw and not found.yaw:  # the file's top-level yaw, when [show] gives none
            found = dataclasses.replace(found, yaw=float(top_yaw))
        chor = found
    if not isinstance(vehicle, Vehicle):
        raise InvalidInput("run_show.vehicle", vehicle, "a Vehicle (e.g. Vehicle.preset('fma2011'))")
    items = _check_items(chor, vehicle)
    report = ShowReport(chor, vehicle, items, check(chor.trajectory(), vehicle, chor.yaw_trajectory()))
    if not repair or all(r.feasible for r in items if r.item.kind == "segment"):
        return report
    fixed, repairs = repair_segments(chor, vehicle, margin=margin, item_reports=items)
    items2 = _check_items(fixed, vehicle)
    return ShowReport(fixed, vehicle, items2, check(fixed.trajectory(), vehicle,
                                                    fixed.yaw_trajectory()),
                      repairs=repairs, original=report)


# -- the [show] table of a problem file ----------------------------------------------------------------
SHOW_TABLE_DOC = '''
The ``[show]`` table (``task = "show"``)
----------------------------------------

A show is a list of segments at one tempo; quadopt inserts transitions smooth through snap.

    task = "show"

    [vehicle]
    preset = "fma2011"

    [show]
    name = "three primitives"      # optional
    bpm = 120                      # tempo, beats per minute (> 0)
    transition_beats = 2           # beats per transition: one integer, or a list (one per join)
    yaw = 0.0                      # constant Euler yaw, rad (optional, default 0)
    lead_in_beats = 4              # optional: rise from hover at the start point (default 0)
    lead_out_beats = 4             # optional: settle back to hover at the end (default 0)
    t0 = 0.0                       # optional: show start time, s

    [[show.segments]]
    name = "sway"                  # optional
    beats_per_period = 4           # one period of the primitive lasts this many beats
    periods = 2                    # length: exactly one of periods, beats, seconds
    [show.segments.primitive]      # a library primitive by name ...
    library = "side_to_side"       # side_to_side, circle, figure_eight, vertical_bounce, helix, figure1
    amplitude = 0.6                # the primitive's size parameter, m
    direction = [1, 0, 0]          # its other named parameters (see quadopt.shows.library)
    centre = [0, 0, 2]

    [[show.segments]]
    beats = 8
    beats_per_period = 4
    yaw = 0.5                      # optional: this segment's constant Euler yaw, rad ...
    [show.segments.primitive]      # ... or Fourier coefficients (eq. 2), as in a check problem
    a0 = [0, 0, 2]                 # (or builder = "circle", radius = 0.5: quadopt.problem's builders)
    a = [[0.5, 0, 0]]
    b = [[0, 0.5, 0]]

    [[show.segments]]
    beats = 8
    beats_per_period = 4
    [show.segments.primitive]
    library = "circle"
    radius = 0.5
    centre = [0, 0, 2]
    [show.segments.yaw]            # ... or a Fourier yaw on the segment's tempo (quadopt.problem's
    a0 = 0.5                       # yaw table; omega, if given, must be the segment's), rad
    a = [0.0]
    b = [0.4]

A segment without ``yaw`` flies the show's ``yaw``. Between segments the yaw is matched through
its 4th derivative, as the position is through snap; yaw is not wrapped (0 -> 3 turns by 3 rad).
Every length must come to a whole number of beats, so segments start on beats. The tempo sets
each primitive's frequency, omega = 2 pi (bpm/60) / beats_per_period; a primitive table may
give ``omega`` (or ``period``) only if it agrees, or leave out ``beats_per_period`` to keep the
primitive's own. ``t0`` and ``duration`` are not allowed in a segment's primitive (the beat grid
places it). Unknown keys are errors. Repair is a run option: ``quadopt show FILE --repair``.
'''

_SHOW_KEYS = {"name", "bpm", "transition_beats", "yaw", "lead_in_beats", "lead_out_beats", "segments",
              "t0"}
_SEGMENT_KEYS = {"name", "beats_per_period", "periods", "beats", "seconds", "primitive", "yaw"}
#: Relative tolerance for a primitive table's omega against the tempo's.
OMEGA_RTOL = 1e-9


def load_show(table: dict, source: str, key: str = "show") -> Choreography:
    """Build a :class:`Choreography` from the ``[show]`` table of a problem file.

    Parameters
    ----------
    table : dict
        The parsed ``[show]`` table (see :data:`SHOW_TABLE_DOC` for the schema).
    source : str
        The file, for messages.
    key : str
        The table's key path, for messages.

    Raises
    ------
    ProblemFileError
        Naming the file and the key path, e.g. ``show.segments[1].primitive.omega``.
    """
    def fail(path: str, message: str) -> ProblemFileError:
        return ProblemFileError(source, path, message)

    if not isinstance(table, dict):
        raise fail(key, f"expected a table, got {type(table).__name__}")
    unknown = sorted(set(table) - _SHOW_KEYS)
    if unknown:
        raise fail(f"{key}.{unknown[0]}", f"unknown key (expected one of {', '.join(sorted(_SHOW_KEYS))})")
    if "bpm" not in table:
        raise fail(f"{key}.bpm", "missing: the tempo in beats per minute")
    raw_segments = table.get("segments")
    if not isinstance(raw_segments, list) or not raw_segments:
        raise fail(f"{key}.segments", "expected a non-empty array of tables ([[show.segments]])")
    try:
        bpm = finite_float("bpm", table["bpm"], positive=True)
    except InvalidInput as e:
        raise fail(f"{key}.bpm", str(e)) from e
    segments = []
    for i, raw in enumerate(raw_segments):
        path = f"{key}.segments[{i}]"
        if not isinstance(raw, dict):
            raise fail(path, f"expected a table, got {type(raw).__name__}")
        bad = sorted(set(raw) - _SEGMENT_KEYS)
        if bad:
            raise fail(f"{path}.{bad[0]}", "unknown key (expected one of "
                       f"{', '.join(sorted(_SEGMENT_KEYS))})")
        if "primitive" not in raw:
            raise fail(f"{path}.primitive", "missing: a library primitive or Fourier coefficients")
        bpp = raw.get("beats_per_period", None)
        if bpp is not None:
            try:
                bpp = finite_float("beats_per_period", bpp, positive=True)
            except InvalidInput as e:
                raise fail(f"{path}.beats_per_period", str(e)) from e
        tempo_omega = None if bpp is None else 2.0 * math.pi * (bpm / 60.0) / bpp
        prim = _parse_segment_primitive(raw["primitive"], source, f"{path}.primitive", tempo_omega)
        lengths = {k: raw[k] for k in ("periods", "beats", "seconds") if k in raw}
        if len(lengths) != 1:
            raise fail(path, "give exactly one of periods, beats or seconds"
                       + (f" (got {', '.join(lengths)})" if lengths else ""))
        (lkey, lval), = lengths.items()
        yaw = None
        if "yaw" in raw:
            yaw = _parse_segment_yaw(raw["yaw"], source, f"{path}.yaw",
                                     prim.omega if tempo_omega is None else tempo_omega)
        try:
            seg = Segment(prim, bpp, name=str(raw.get("name", "")), yaw=yaw, **{lkey: lval})
            seg.n_beats(bpm)
        except InvalidInput as e:
            raise fail(f"{path}.{lkey}", str(e)) from e
        segments.append(seg)
    kwargs = {k: table[k] for k in ("transition_beats", "yaw", "lead_in_beats", "lead_out_beats", "t0")
              if k in table}
    try:
        chor = Choreography(tuple(segments), bpm, name=str(table.get("name", "show")), **kwargs)
        chor.items()  # build the transitions now: a join that cannot be made is a file error
        return chor
    except InvalidInput as e:
        field = e.field.split(".", 1)[-1].split("[", 1)[0]
        sub = field if field in table else ""
        raise fail(f"{key}.{sub}" if sub else key, str(e)) from e


def _parse_segment_primitive(raw: Any, source: str, path: str, tempo_omega: float | None):
    if not isinstance(raw, dict):
        raise ProblemFileError(source, path, f"expected a table, got {type(raw).__name__}")
    raw = dict(raw)
    if "library" in raw:
        from quadopt.shows.library import LIBRARY

        name = raw.pop("library")
        if name not in LIBRARY:
            raise ProblemFileError(source, f"{path}.library",
                                   f"{name!r} is not in the library (one of {', '.join(LIBRARY)})")
        entry = LIBRARY[name]
        omega = raw.pop("omega", None)
        if omega is None and tempo_omega is None:
            raise ProblemFileError(source, f"{path}.omega",
                                   "missing: give the segment's beats_per_period or the omega")
        if omega is not None:
            _check_omega(omega, tempo_omega, source, f"{path}.omega")
        for k in raw:
            if k not in entry.parameters:
                raise ProblemFileError(source, f"{path}.{k}", "unknown parameter of "
                                       f"{name!r} (expected one of {', '.join(entry.parameters)})")
        try:
            return entry.build(omega=float(omega if omega is not None else tempo_omega), **raw)
        except InvalidInput as e:
            raise ProblemFileError(source, f"{path}.{e.field.rsplit('.', 1)[-1]}", str(e)) from e
    for k in ("t0", "duration"):
        if k in raw:
            raise ProblemFileError(source, f"{path}.{k}", "not in a show: a segment's place and "
                                   "length come from the beat grid (periods, beats or seconds)")
    if not _given_tempo_agrees(raw, tempo_omega, source, path):
        if tempo_omega is None:
            raise ProblemFileError(source, f"{path}.omega",
                                   "missing: give the segment's beats_per_period or the omega")
        raw["omega"] = tempo_omega
    return _parse_fourier(raw, source, path)


def _given_tempo_agrees(raw: dict, expected: float | None, source: str, path: str) -> bool:
    """Whether the table gives its own ``omega`` or ``period``; if it does, it must agree with the
    tempo's ``expected`` omega (checked by :func:`_check_omega`, errors naming the key path)."""
    if "omega" in raw:
        _check_omega(raw["omega"], expected, source, f"{path}.omega")
        return True
    if "period" in raw:
        try:
            period = finite_float("period", raw["period"], positive=True)
        except InvalidInput as e:
            raise ProblemFileError(source, f"{path}.period", str(e)) from e
        _check_omega(2.0 * math.pi / period, expected, source, f"{path}.period")
        return True
    return False


def _parse_segment_yaw(raw: Any, source: str, path: str, segment_omega: float) -> Any:
    """A segment's yaw: a number (rad) or a Fourier yaw table (``quadopt.problem.parse_yaw``) whose
    omega, when given, must be the segment's (it rides on the tempo); left out, it is filled in."""
    from quadopt.problem import parse_yaw

    if isinstance(raw, dict):
        raw = dict(raw)
        if not _given_tempo_agrees(raw, segment_omega, source, path):
            raw["omega"] = segment_omega
    return parse_yaw(raw, source, path)


def _check_omega(omega: Any, tempo_omega: float | None, source: str, path: str) -> None:
    try:
        w = finite_float("omega", omega, positive=True)
    except InvalidInput as e:
        raise ProblemFileError(source, path, str(e)) from e
    if tempo_omega is not None and not math.isclose(w, tempo_omega, rel_tol=OMEGA_RTOL):
        raise ProblemFileError(source, path, f"{w:.10g} rad/s disagrees with the tempo: "
                               f"beats_per_period and bpm give {tempo_omega:.10g} rad/s (give one)")


def _parse_fourier(raw: dict, source: str, path: str) -> FourierPrimitive:
    """Fourier coefficients through the front door's parser when it exists (one schema)."""
    try:
        from quadopt.problem import parse_primitive
    except ImportError:  # the problem module is not written yet: the same keys, parsed here
        parse_primitive = None
    if parse_primitive is not None:
        return parse_primitive(raw, source, path)
    allowed = {"omega", "a0", "a", "b"}
    bad = sorted(set(raw) - allowed)
    if bad:
        raise ProblemFileError(source, f"{path}.{bad[0]}",
                               f"unknown key (expected one of {', '.join(sorted(allowed))})")
    try:
        a = raw.get("a", [])
        b = raw.get("b", np.zeros_like(np.asarray(a, dtype=float)).tolist())
        return FourierPrimitive(raw["omega"], raw.get("a0", [0.0, 0.0, 0.0]), a, b)
    except InvalidInput as e:
        raise ProblemFileError(source, f"{path}.{e.field.rsplit('.', 1)[-1]}", str(e)) from e
