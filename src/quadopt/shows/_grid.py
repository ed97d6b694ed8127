"""A song's beats as the grid of a show: where each beat falls, and how a segment is fitted to them.

Without a song, a show's beat k falls at ``t0 + 60 k / bpm``. With one (``music = "song.wav"`` in a
show file, :class:`BeatGrid`), beat k falls where the song has it, and a segment over beats
``b .. b + n`` is played on those beats:

- its reference tempo is the segment's own mean, ``60 n / (T[b + n] - T[b])`` bpm, which sets
  the primitive's omega (``Segment.omega``);
- when the song holds that tempo over the segment (a straight line through its beats misses none
  by more than ``STEADY_DRIFT``), the segment is the plain primitive, shifted to start at T[b];
- otherwise it is the primitive composed with a monotone polynomial warp
  (:class:`~quadopt.trajectories.warp.PolynomialWarp`, degree up to ``WARP_DEGREE``, exact at
  both ends so the segment starts and ends on the song's beats) fitted to the song's beats: a
  segment at a changing tempo, whose omega follows the song (``omega phi'(t)``).

Either way the *drift*, the largest distance between a beat of the primitive (where its phase
reaches a whole beat) and the song's beat, is reported.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from quadopt._validate import finite_array
from quadopt.errors import InvalidInput
from quadopt.trajectories.warp import PolynomialWarp

__all__ = ["BeatGrid", "SegmentFit", "fit_segment", "STEADY_DRIFT", "WARP_DEGREE"]

#: A segment is played at one tempo when a straight line through its beats misses none by more than
#: this, s: below what beat detection resolves (a few ms) and far below what a viewer sees.
STEADY_DRIFT = 0.005
#: Highest degree of a segment's warp: 3 follows a tempo that rises and levels off within a segment
#: (phase ~ quadratic for a linear ramp, cubic for a curved one) without chasing beat jitter.
WARP_DEGREE = 3


@dataclasses.dataclass(frozen=True, eq=False)
class BeatGrid:
    """The beats a show is placed on: beat k of the show at ``times[k]``.

    Parameters
    ----------
    times : (B,) array
        Beat times, s, increasing; ``times[0]`` is the show's first beat (its ``t0``).
    first_beat : int
        The index of ``times[0]`` among the song's beats (for reports: "starts on beat 17").
    source : str
        Where the beats came from (the song's path).
    song : object, optional
        The analysis the beats came from (a :class:`quadopt.music.SongAnalysis`), kept for
        figures and reports; not used to place the show.
    """

    times: np.ndarray
    first_beat: int = 0
    source: str = ""
    song: Any = None

    def __post_init__(self) -> None:
        t = finite_array("BeatGrid.times", self.times, (None,))
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise InvalidInput("BeatGrid.times", t, "at least 2 increasing beat times, s")
        object.__setattr__(self, "times", t)
        fb = self.first_beat
        if isinstance(fb, bool) or not isinstance(fb, (int, np.integer)) or fb < 0:
            raise InvalidInput("BeatGrid.first_beat", self.first_beat, "an integer >= 0")
        object.__setattr__(self, "first_beat", int(self.first_beat))

    @property
    def n_beats(self) -> int:
        return int(self.times.size)

    @property
    def t0(self) -> float:
        return float(self.times[0])

    @property
    def mean_bpm(self) -> float:
        """Tempo of a straight-line fit of every beat, bpm."""
        k = np.arange(self.times.size, dtype=float)
        return 60.0 / float(np.polyfit(k, self.times, 1)[0])

    def time(self, beat: Any) -> Any:
        """Time of show beat ``beat`` (an integer or an integer array), s."""
        b = np.asarray(beat)
        if np.any(b < 0) or np.any(b >= self.times.size):
            need = int(np.max(b)) + 1
            raise InvalidInput("show length", f"{need} beats", f"at most the {self.times.size} beats the "
                               f"song has from the show's start{self._from()}")
        out = self.times[b.astype(int)]
        return float(out) if out.ndim == 0 else out

    def span(self, beat: int, n: int) -> float:
        """Seconds from show beat ``beat`` to beat ``beat + n``."""
        return float(self.time(beat + n) - self.time(beat))

    def _from(self) -> str:
        src = f" ({self.source})" if self.source else ""
        return f", song beat {self.first_beat} on{src}"


@dataclasses.dataclass(frozen=True, eq=False)
class SegmentFit:
    """How a segment of ``n`` beats sits on the song's beats.

    Attributes
    ----------
    bpm : float
        The segment's reference tempo: its mean over its beats, bpm.
    warp : PolynomialWarp or None
        Show time -> the primitive's own time (phase 0 at the segment's start); None when the
        song holds the tempo over the segment (the plain primitive at ``bpm``).
    drift : float
        Largest distance between a beat of the primitive and the song's beat, s.
    """

    bpm: float
    warp: PolynomialWarp | None
    drift: float


def _drift(warp: PolynomialWarp, times: np.ndarray, beat: float) -> float:
    """Largest |t_j - T_j| where the warp reaches j beats at t_j (to first order in the miss)."""
    phi, rate = warp.derivatives(times, 1)
    miss = phi - beat * np.arange(times.size)
    return float(np.max(np.abs(miss / rate)))


def fit_segment(grid: BeatGrid, beat: int, n: int) -> SegmentFit:
    """Fit a segment over show beats ``beat .. beat + n`` to the song (see the module notes)."""
    times = np.asarray(grid.time(np.arange(beat, beat + n + 1)), dtype=float)
    span = float(times[-1] - times[0])
    bpm = 60.0 * n / span
    beat_len = span / n
    targets = beat_len * np.arange(n + 1)
    line = PolynomialWarp([0.0, 1.0], float(times[0]), span)
    drift = _drift(line, times, beat_len)
    if drift <= STEADY_DRIFT or n < 2:
        return SegmentFit(bpm, None, drift)
    best = SegmentFit(bpm, None, drift)
    for degree in range(min(WARP_DEGREE, n), 1, -1):
        try:
            warp = PolynomialWarp.through(times, targets, degree)
        except InvalidInput:  # not increasing at this degree: try a lower one
            continue
        d = _drift(warp, times, beat_len)
        if d < best.drift:
            best = SegmentFit(bpm, warp, d)
        break
    return best
