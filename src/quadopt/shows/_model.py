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
:func:`~quadopt.shows.run_show` checks every segment and transition on its own and the show as a
whole, and can repair it in place (:mod:`quadopt.shows._operations`); the verdicts are a
:class:`~quadopt.shows.ShowReport` (:mod:`quadopt.shows._report`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any, Sequence

import numpy as np

from quadopt._validate import finite_float
from quadopt.errors import InvalidInput
from quadopt.trajectories.fourier import ConstantYaw, FourierPrimitive, FourierYaw
from quadopt.trajectories.piecewise import (
    TRANSITION_ORDER,
    YAW_TRANSITION_ORDER,
    PiecewiseTrajectory,
    PiecewiseYaw,
    SegmentYaw,
    transition,
    yaw_transition,
)

__all__ = ["BEAT_RTOL", "DIRECT_JOIN_RTOL", "Choreography", "Segment", "ShowItem", "ShowItemKind"]

#: Relative tolerance on "a whole number of beats" (lengths come from floats such as 60 / bpm).
BEAT_RTOL = 1e-9
#: A join without a transition (0 beats) needs the two states to agree through snap to this,
#: relative to the size of each derivative (scale max(1, |x^(k)|)).
DIRECT_JOIN_RTOL = 1e-9


class ShowItemKind(enum.StrEnum):
    """The kinds of smooth part a show is made of (a StrEnum: ``kind == "segment"`` still works)."""

    SEGMENT = "segment"
    TRANSITION = "transition"
    LEAD_IN = "lead-in"
    LEAD_OUT = "lead-out"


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
            object.__setattr__(self, "yaw", self.yaw.constant)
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
    kind : ShowItemKind
        SEGMENT, TRANSITION, LEAD_IN or LEAD_OUT (equal to "segment", "transition", "lead-in", "lead-out").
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

    kind: ShowItemKind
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
            out.append(ShowItem(ShowItemKind.LEAD_IN, -1, "lead-in", transition(rest, first, self.t0, d),
                                beat, self.lead_in_beats,
                                yaw_transition(_rest_yaw(first_yaw), first_yaw, self.t0, d)))
            beat += self.lead_in_beats
        for i, (seg, loc) in enumerate(zip(self.segments, locals_)):
            n = seg.n_beats(self.bpm)
            start = float(self.beat_time(beat))
            placed = _shift(loc, start)
            placed_yaw = SegmentYaw(yaws[i], start, placed.duration)
            out.append(ShowItem(ShowItemKind.SEGMENT, i, seg.name or f"segment {i}", placed, beat, n,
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
            out.append(ShowItem(ShowItemKind.TRANSITION, i, f"transition {i}->{i + 1}", piece, beat, tb,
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
            out.append(ShowItem(ShowItemKind.LEAD_OUT, len(self.segments), "lead-out",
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
