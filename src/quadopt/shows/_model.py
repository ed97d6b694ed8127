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
from quadopt.shows._grid import BeatGrid, fit_segment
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
from quadopt.trajectories.warp import WarpedTrajectory, WarpedYaw

__all__ = ["BEAT_RTOL", "DIRECT_JOIN_RTOL", "Choreography", "Segment", "ShowItem", "ShowItemKind"]

#: Relative tolerance on "a whole number of beats" (lengths come from floats such as 60 / bpm).
BEAT_RTOL = 1e-9
#: A join without a transition (0 beats) needs the two states to agree through snap to this,
#: relative to the size of each derivative (scale max(1, |x^(k)|)).
DIRECT_JOIN_RTOL = 1e-9


#: Most beats one part of a show may last: a day at 300 bpm (beyond, a beat count overflows or loses
#: its last digit in double precision long before any show ends).
MAX_BEATS = 300 * 60 * 24


class ShowItemKind(enum.StrEnum):
    """The kinds of smooth part a show is made of (a StrEnum: ``kind == "segment"`` still works)."""

    SEGMENT = "segment"
    TRANSITION = "transition"
    LEAD_IN = "lead-in"
    LEAD_OUT = "lead-out"
    #: a drone of a fleet rising from rest on the floor, and settling back on it
    #: (:class:`quadopt.shows.fleet.Drone`)
    TAKE_OFF = "take-off"
    LANDING = "landing"


def _whole_beats(field: str, beats: float) -> int:
    if not math.isfinite(beats) or abs(beats) > MAX_BEATS:  # round(inf) is an OverflowError
        raise InvalidInput(field, beats, f"a whole number of beats, at most {MAX_BEATS:g}")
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
    song_beat : int or None
        On a song's grid: the song's beat it starts on (its index among the song's beats).
    drift : float or None
        On a song's grid, for a segment: the largest distance, s, between a beat of the primitive
        (its phase at a whole beat) and the song's beat (see :mod:`quadopt.shows._grid`).
    tempo : (float, float) or None
        On a song's grid, for a segment: the least and greatest tempo it is played at, bpm (equal
        unless the segment is warped: its omega follows the song).
    """

    kind: ShowItemKind
    index: int
    name: str
    trajectory: Any
    beat: int
    beats: int
    yaw: Any = None
    song_beat: int | None = None
    drift: float | None = None
    tempo: tuple[float, float] | None = None

    @property
    def t0(self) -> float:
        return float(self.trajectory.t0)

    @property
    def t_end(self) -> float:
        return float(self.trajectory.t0 + self.trajectory.duration)


def _direct_join(i: int, end_state: np.ndarray, next_state: np.ndarray, end_yaw: np.ndarray,
                 next_yaw: np.ndarray) -> None:
    """A join without a transition: the states must already agree through snap (and the yaws)."""
    ky = YAW_TRANSITION_ORDER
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
        Show start time, s (with a ``grid``: the grid's first beat, and t0 must be left 0).
    name : str
    grid : BeatGrid, optional
        A song's beats (:class:`~quadopt.shows.BeatGrid`): beat k of the show falls on the
        grid's beat k, each segment is fitted to the song's beats over its length (its own mean
        tempo, and a time warp where the tempo changes, :func:`~quadopt.shows._grid.fit_segment`),
        and ``bpm`` may be None (then the grid's mean tempo; it converts seconds to beats).
    """

    segments: tuple[Segment, ...]
    bpm: float | None
    transition_beats: Any = 2
    yaw: float = 0.0
    lead_in_beats: int = 0
    lead_out_beats: int = 0
    t0: float = 0.0
    name: str = "show"
    grid: BeatGrid | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        segments = tuple(self.segments)
        if not segments:
            raise InvalidInput("Choreography.segments", self.segments, "at least one Segment")
        for i, s in enumerate(segments):
            if not isinstance(s, Segment):
                raise InvalidInput(f"Choreography.segments[{i}]", s, "a Segment")
        set_(self, "segments", segments)
        if self.grid is not None:
            if not isinstance(self.grid, BeatGrid):
                raise InvalidInput("Choreography.grid", self.grid, "a BeatGrid (a song's beats) or None")
            if self.t0 not in (0.0, self.grid.t0):  # dataclasses.replace passes the grid's back
                raise InvalidInput("Choreography.t0", self.t0, "0 with a grid: the show starts on "
                                                               "the grid's first beat")
            set_(self, "t0", self.grid.t0)
            if self.bpm is None:
                set_(self, "bpm", self.grid.mean_bpm)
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
        """Global time of a beat number (0 = show start), s: on the grid if there is one."""
        if self.grid is not None:
            return self.grid.time(beat)
        return self.t0 + np.asarray(beat, dtype=float) * self.beat

    def span(self, beat: int, n: int) -> float:
        """Seconds from beat ``beat`` to beat ``beat + n`` (n beats of the tempo, or of the song)."""
        return n * self.beat if self.grid is None else self.grid.span(beat, n)

    def _song_beat(self, beat: int) -> int | None:
        return None if self.grid is None else self.grid.first_beat + beat

    def _place(self, i: int, beat: int) -> tuple[Any, Any, Any, Any, float | None, Any]:
        """Segment i on ``beat``: (path, yaw, start state, start yaw state, drift, tempo range).

        Without a grid: the primitive at the show's tempo, shifted to its start. On a grid: at the
        segment's own mean tempo, warped where the song's tempo changes under it.
        """
        seg = self.segments[i]
        n = seg.n_beats(self.bpm)
        start = float(self.beat_time(beat))
        if self.grid is None:
            loc, yaw = seg.local_primitive(self.bpm), seg.local_yaw(self.bpm, self.yaw)
            placed = _shift(loc, start)
            return (placed, SegmentYaw(yaw, start, placed.duration),
                    loc.derivatives(0.0, TRANSITION_ORDER)[:, 0],
                    yaw.derivatives(0.0, YAW_TRANSITION_ORDER)[:, 0], None, None)
        fit = fit_segment(self.grid, beat, n)
        span = self.span(beat, n)
        p = seg.primitive
        loc = FourierPrimitive(seg.omega(fit.bpm), p.a0, p.a, p.b, t0=0.0, duration=span)
        yaw = seg.local_yaw(fit.bpm, self.yaw)
        if fit.warp is None:
            placed, placed_yaw = _shift(loc, start), SegmentYaw(yaw, start, span)
            tempo = (fit.bpm, fit.bpm)
        else:
            placed, placed_yaw = WarpedTrajectory(loc, fit.warp), WarpedYaw(yaw, fit.warp)
            lo, hi = fit.warp.rate_range
            tempo = (fit.bpm * lo, fit.bpm * hi)
        return (placed, placed_yaw, placed.derivatives(start, TRANSITION_ORDER)[:, 0],
                placed_yaw.derivatives(start, YAW_TRANSITION_ORDER)[:, 0], fit.drift, tempo)

    def _segment_beats(self) -> list[int]:
        """The beat each segment starts on."""
        starts, beat = [], self.lead_in_beats
        for i, seg in enumerate(self.segments):
            starts.append(beat)
            beat += seg.n_beats(self.bpm) + (self.transition_beats[i] if i < len(self.segments) - 1 else 0)
        return starts

    def items(self) -> tuple[ShowItem, ...]:
        """Segments and transitions in time order, placed on the beat grid."""
        cached = self._items  # type: ignore[attr-defined]
        if cached is not None:
            return cached
        out: list[ShowItem] = []
        beat = 0
        placed = [self._place(i, b) for i, b in enumerate(self._segment_beats())]
        ky = YAW_TRANSITION_ORDER
        if self.lead_in_beats:
            first, first_yaw = placed[0][2], placed[0][3]
            rest = np.zeros_like(first)
            rest[0] = first[0]
            d = self.span(beat, self.lead_in_beats)
            out.append(ShowItem(ShowItemKind.LEAD_IN, -1, "lead-in", transition(rest, first, self.t0, d),
                                beat, self.lead_in_beats,
                                yaw_transition(_rest_yaw(first_yaw), first_yaw, self.t0, d),
                                song_beat=self._song_beat(beat)))
            beat += self.lead_in_beats
        for i, seg in enumerate(self.segments):
            n = seg.n_beats(self.bpm)
            path, path_yaw, _, _, drift, tempo = placed[i]
            out.append(ShowItem(ShowItemKind.SEGMENT, i, seg.name or f"segment {i}", path, beat, n,
                                path_yaw, song_beat=self._song_beat(beat), drift=drift, tempo=tempo))
            beat += n
            if i == len(self.segments) - 1:
                break
            tb = self.transition_beats[i]
            t_end = path.t0 + path.duration
            end_state = path.derivatives(t_end, TRANSITION_ORDER)[:, 0]
            next_state, next_yaw = placed[i + 1][2], placed[i + 1][3]
            end_yaw = path_yaw.derivatives(t_end, ky)[:, 0]
            if tb == 0:
                _direct_join(i, end_state, next_state, end_yaw, next_yaw)
                continue
            d = self.span(beat, tb)
            t_join = float(self.beat_time(beat))
            piece = transition(end_state, next_state, t_join, d)
            out.append(ShowItem(ShowItemKind.TRANSITION, i, f"transition {i}->{i + 1}", piece, beat, tb,
                                yaw_transition(end_yaw, next_yaw, t_join, d),
                                song_beat=self._song_beat(beat)))
            beat += tb
        if self.lead_out_beats:
            last, last_yaw = out[-1].trajectory, out[-1].yaw
            t_end = last.t0 + last.duration
            end_state = last.derivatives(t_end, TRANSITION_ORDER)[:, 0]
            rest = np.zeros_like(end_state)
            rest[0] = end_state[0]
            end_yaw = last_yaw.derivatives(t_end, ky)[:, 0]
            d = self.span(beat, self.lead_out_beats)
            t_out = float(self.beat_time(beat))
            out.append(ShowItem(ShowItemKind.LEAD_OUT, len(self.segments), "lead-out",
                                transition(end_state, rest, t_out, d), beat, self.lead_out_beats,
                                yaw_transition(end_yaw, _rest_yaw(end_yaw), t_out, d),
                                song_beat=self._song_beat(beat)))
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
        if self.grid is not None:
            return self.grid.span(0, self.n_beats)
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
