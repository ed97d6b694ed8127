"""A song's tempo, beats, bars and tempo over time, from librosa's beat tracker refined to the onsets.

The pipeline (see docs/music.md for the comparison with aubio that chose it):

1. Onset strength (spectral flux on a mel spectrogram, ``librosa.onset.onset_strength``) at hop
   256 (11.6 ms at 22.05 kHz), and a tempo estimate per frame (``librosa.feature.tempo`` with
   ``aggregate=None``), so that a song that speeds up is tracked at its own pace.
2. Beats: Ellis' dynamic programme (``librosa.beat.beat_track``) with that time-varying tempo.
   Its beats sit on the frames of a 93 ms analysis window and come out 20-40 ms late on sharp
   attacks, more than a choreography may be off.
3. Refinement: each beat moves to the peak of a fine onset envelope (512-point window, hop 64 =
   2.9 ms) within a quarter of the local beat interval, with parabolic interpolation between
   frames. On the test signals this leaves beats 3-10 ms after the true attack.
   librosa trims weak beats at the ends; a beat one interval beyond either end is added back
   while the fine envelope there peaks at ``EDGE_PEAK_RATIO`` of the beats' median peak or more.
4. Tempo over time: at every beat, a quadratic least-squares fit of beat time against beat number
   over ``TEMPO_WINDOW_BEATS`` beats either side; the local tempo is ``60 / (dt/dk)``. The mean
   tempo is ``60 /`` the slope of a straight-line fit through all beats.
5. Tempo sections: maximal runs of beats whose local tempi stay within ``SECTION_SPREAD``.
6. Bars: the downbeat is the beat phase (for 3 and 4 beats a bar) with the strongest mean onset
   accent; it is reported only when that accent stands out (a Welch t statistic of at least
   ``DOWNBEAT_MIN_T``, and a mean ``DOWNBEAT_MIN_CONTRAST`` above the other beats'); otherwise
   ``downbeats`` is None. The accent is read first below
   ``BASS_HZ`` (kick and bass mark the bar; a snare's backbeat on 2 and 4 is loudest over the
   whole band and would win there), then over the whole band (a metronome accents its first
   click at every frequency).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadopt.errors import AudioError, InvalidInput
from quadopt.music._audio import load_audio, require

__all__ = ["SongAnalysis", "TempoSection", "SectionKind", "analyse", "MIN_BEATS"]

#: Hop of the tracking onset envelope, samples (11.6 ms at 22.05 kHz).
TRACK_HOP = 256
#: Window and hop of the refinement envelope, samples (23 ms window, 2.9 ms hop).
FINE_N_FFT, FINE_HOP = 512, 64
#: A beat moves at most this fraction of its beat interval when refined: less than half the
#: distance to an eighth note, a swung eighth (2/3) included.
REFINE_REACH = 0.25
#: An extrapolated edge beat is kept when its onset peak reaches this fraction of the median beat's.
EDGE_PEAK_RATIO = 0.5
#: Beats either side of a beat in the local tempo fit: long enough to average detection jitter of
#: a few ms down to ~0.1 % of the tempo, short enough to follow a ramp.
TEMPO_WINDOW_BEATS = 4
#: A tempo section holds beats whose local tempi differ by at most this fraction.
SECTION_SPREAD = 0.04
#: Fewer beats than this is no pulse to choreograph to.
MIN_BEATS = 4
#: Welch t statistic the downbeat accent must reach to report bars.
DOWNBEAT_MIN_T = 3.0
#: ... and the accented phase must be this much stronger than the rest, relative: identical clicks
#: have so little spread that a t statistic alone finds "bars" in the noise.
DOWNBEAT_MIN_CONTRAST = 0.15
#: Frames either side of a beat whose onset strength makes its accent (+-35 ms).
ACCENT_FRAMES = 3
#: Meters tried for the bars when none is given.
METERS = (4, 3)
#: Upper edge of the band where the bar's accent is read first, Hz (kick drum and bass).
BASS_HZ = 250.0


class SectionKind(enum.Enum):
    """Whether a tempo section holds its tempo (spread under half ``SECTION_SPREAD``) or moves."""

    STEADY = "steady"
    CHANGING = "changing"


@dataclasses.dataclass(frozen=True)
class TempoSection:
    """A run of beats at one tempo, to within ``SECTION_SPREAD``.

    Attributes
    ----------
    first_beat, n_beats : int
        Index of its first beat in :attr:`SongAnalysis.beats` and its number of beats.
    start, end : float
        Times of its first and last beat, s.
    bpm, bpm_min, bpm_max : float
        Median, least and greatest local tempo over its beats, beats per minute.
    kind : SectionKind
    """

    first_beat: int
    n_beats: int
    start: float
    end: float
    bpm: float
    bpm_min: float
    bpm_max: float
    kind: SectionKind

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["kind"] = self.kind.value
        return d


@dataclasses.dataclass(frozen=True, eq=False)
class SongAnalysis:
    """What :func:`analyse` found in a song.

    Attributes
    ----------
    path : str
    duration : float
        Length of the audio, s.
    tempo : float
        Mean tempo, beats per minute (from a straight-line fit of all beats).
    beats : (B,) array
        Beat times, s, increasing.
    local_tempo : (B,) array
        Tempo at each beat, bpm (the tempo over time).
    sections : tuple of TempoSection
        The song cut where its tempo moves by more than ``SECTION_SPREAD``.
    beats_per_bar : int or None
        Meter found (or given); None when no accent marks the bars.
    downbeats : (D,) array or None
        Times of the first beat of each bar, s; None as for ``beats_per_bar``.
    downbeat_t : float
        The accent's t statistic (how clearly the bars stand out; nan when not measured).
    onset_times, onset_strength : (F,) arrays
        The tracking onset envelope (s, and librosa's units, >= 0), for figures.
    backend : str
        The library and version that found the beats.
    """

    path: str
    duration: float
    tempo: float
    beats: np.ndarray
    local_tempo: np.ndarray
    sections: tuple[TempoSection, ...]
    beats_per_bar: int | None
    downbeats: np.ndarray | None
    downbeat_t: float
    onset_times: np.ndarray
    onset_strength: np.ndarray
    backend: str

    @property
    def n_beats(self) -> int:
        return int(self.beats.size)

    def tempo_at(self, t: Any) -> np.ndarray:
        """Local tempo, bpm, at times ``t`` (linear between beats, held beyond the ends)."""
        return np.interp(np.asarray(t, dtype=float), self.beats, self.local_tempo)

    def beat_after(self, t: float) -> int:
        """Index of the first beat at or after ``t`` s (within 1 ms); raises past the last beat."""
        i = int(np.searchsorted(self.beats, float(t) - 1e-3))
        if i >= self.beats.size:
            raise InvalidInput("offset", t, f"a time before the song's last beat "
                                            f"({self.beats[-1]:.3f} s)")
        return i

    def as_dict(self) -> dict[str, Any]:
        return {"path": self.path, "duration_s": self.duration, "tempo_bpm": self.tempo,
                "n_beats": self.n_beats, "beats_s": self.beats.tolist(),
                "local_tempo_bpm": self.local_tempo.tolist(),
                "sections": [s.as_dict() for s in self.sections],
                "beats_per_bar": self.beats_per_bar,
                "downbeats_s": None if self.downbeats is None else self.downbeats.tolist(),
                "downbeat_t": self.downbeat_t, "backend": self.backend}

    def __str__(self) -> str:
        bars = (f"{self.beats_per_bar} beats a bar, first downbeat at {self.downbeats[0]:.3f} s "
                f"(accent t = {self.downbeat_t:.1f})" if self.downbeats is not None
                else "bars: no clear accent, not reported")
        lines = [f"{Path(self.path).name}: {self.duration:.2f} s, {self.n_beats} beats, mean tempo "
                 f"{self.tempo:.2f} bpm ({self.backend})", bars,
                 f"  {'section':<8} {'beats':>11} {'from s':>9} {'to s':>9} {'bpm':>8} {'range':>15}  kind"]
        for i, s in enumerate(self.sections):
            lines.append(f"  {i:<8} {s.first_beat:>5}-{s.first_beat + s.n_beats - 1:<5} {s.start:>9.3f} "
                         f"{s.end:>9.3f} {s.bpm:>8.2f} {s.bpm_min:>7.2f}-{s.bpm_max:<7.2f}  {s.kind.value}")
        return "\n".join(lines)


def analyse(path: str | Path, beats_per_bar: int | None = None) -> SongAnalysis:
    """The tempo, beats, bars and tempo over time of a song.

    Parameters
    ----------
    path : str or Path
        WAV, FLAC, OGG, or MP3 where libsndfile decodes it.
    beats_per_bar : int, optional
        The meter, if known; by default 4 and 3 are tried and the clearer accent wins.

    Returns
    -------
    SongAnalysis

    Raises
    ------
    AudioError
        The file cannot be read (see :func:`quadopt.music.load_audio`), or holds fewer than
        ``MIN_BEATS`` beats; also when the ``music`` extra (librosa) is missing.
    """
    if beats_per_bar is not None and (isinstance(beats_per_bar, bool) or int(beats_per_bar) != beats_per_bar
                                      or beats_per_bar < 2):
        raise InvalidInput("beats_per_bar", beats_per_bar, "an integer >= 2, or None to detect it")
    librosa = require("librosa", path)
    y, sr, duration = load_audio(path)
    env = librosa.onset.onset_strength(y=y, sr=sr, hop_length=TRACK_HOP)
    if not np.any(env > 0):
        raise AudioError(path, "no onsets: the audio holds no attack to take a beat from")
    frame_tempo = librosa.feature.tempo(onset_envelope=env, sr=sr, hop_length=TRACK_HOP, aggregate=None)
    _, coarse = librosa.beat.beat_track(onset_envelope=env, sr=sr, hop_length=TRACK_HOP,
                                        bpm=frame_tempo, units="time")
    if coarse.size < MIN_BEATS:
        raise AudioError(path, f"found {coarse.size} beat(s), fewer than {MIN_BEATS}: too short, or "
                               "no steady pulse")
    fine = librosa.onset.onset_strength(y=y, sr=sr, hop_length=FINE_HOP, n_fft=FINE_N_FFT)
    beats = extend_beats(refine_beats(coarse, fine, sr / FINE_HOP), fine, sr / FINE_HOP)
    local = local_tempo(beats)
    k = np.arange(beats.size, dtype=float)
    tempo = 60.0 / float(np.polyfit(k, beats, 1)[0])
    meter, downbeats, t_stat = None, None, math.nan
    for accent_env in (_bass_onsets(librosa, y, sr), env):
        meter, downbeats, t_stat = find_bars(beats, accent_env, sr / TRACK_HOP, beats_per_bar)
        if downbeats is not None:
            break
    onset_times = np.arange(env.size) * TRACK_HOP / sr
    return SongAnalysis(str(path), duration, tempo, _frozen(beats), _frozen(local),
                        tempo_sections(beats, local), meter,
                        None if downbeats is None else _frozen(downbeats), t_stat,
                        _frozen(onset_times), _frozen(env.astype(float)),
                        f"librosa {librosa.__version__}")


def _bass_onsets(librosa: Any, y: np.ndarray, sr: int) -> np.ndarray:
    """Onset strength of the mel bands below ``BASS_HZ``, on the tracking frames."""
    n_mels = 128
    n_low = int(np.searchsorted(librosa.mel_frequencies(n_mels=n_mels, fmax=sr / 2), BASS_HZ))
    multi = librosa.onset.onset_strength_multi(y=y, sr=sr, hop_length=TRACK_HOP, n_mels=n_mels,
                                               channels=[0, max(n_low, 1), n_mels])
    return multi[0]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def refine_beats(coarse: np.ndarray, fine: np.ndarray, frame_rate: float) -> np.ndarray:
    """Move each beat to the fine envelope's peak within ``REFINE_REACH`` of its local interval.

    Parameters
    ----------
    coarse : (B,) array
        Beat times from the tracker, s.
    fine : (F,) array
        Onset envelope at ``frame_rate`` frames per s.

    Notes
    -----
    The peak is placed between frames by the vertex of the parabola through it and its two
    neighbours. A beat whose window holds no rise (a rest on the beat) keeps the tracker's time.
    """
    gaps = np.diff(coarse)
    left = np.concatenate([gaps[:1], gaps])
    right = np.concatenate([gaps, gaps[-1:]])
    out = coarse.astype(float).copy()
    for i, b in enumerate(coarse):
        reach = REFINE_REACH * min(left[i], right[i])
        lo = max(1, int(math.floor((b - reach) * frame_rate)))
        hi = min(fine.size - 1, int(math.ceil((b + reach) * frame_rate)) + 1)
        if hi - lo < 1 or not np.any(fine[lo:hi] > 0):
            continue
        j = lo + int(np.argmax(fine[lo:hi]))
        a, c, e = float(fine[j - 1]), float(fine[j]), float(fine[j + 1]) if j + 1 < fine.size else 0.0
        den = a - 2.0 * c + e
        shift = 0.5 * (a - e) / den if den < 0 else 0.0
        out[i] = (j + float(np.clip(shift, -0.5, 0.5))) / frame_rate
    keep = np.concatenate([[True], np.diff(out) > 0])  # two beats refined onto one onset: keep one
    return out[keep]


def _peak(fine: np.ndarray, frame_rate: float, t: float, reach: float) -> tuple[float, float]:
    """(time, height) of the fine envelope's largest value within ``reach`` s of ``t``."""
    lo = max(0, int(math.floor((t - reach) * frame_rate)))
    hi = min(fine.size, int(math.ceil((t + reach) * frame_rate)) + 1)
    if hi - lo < 1:
        return t, 0.0
    j = lo + int(np.argmax(fine[lo:hi]))
    return j / frame_rate, float(fine[j])


def extend_beats(beats: np.ndarray, fine: np.ndarray, frame_rate: float) -> np.ndarray:
    """Add back edge beats the tracker trimmed: one interval beyond each end, while an onset is there.

    The candidate is the end beat plus (minus) the last (first) interval; it is kept, refined as
    in :func:`refine_beats`, when the fine envelope peaks within ``REFINE_REACH`` of an interval
    at ``EDGE_PEAK_RATIO`` of the beats' median peak or higher.
    """
    if beats.size < 2:
        return beats
    reach = REFINE_REACH * float(np.median(np.diff(beats)))
    typical = float(np.median([_peak(fine, frame_rate, b, 1.0 / frame_rate)[1] for b in beats]))
    edge = 2.0 * FINE_N_FFT / FINE_HOP / frame_rate
    out = list(beats)
    for step, end in ((-1, 0), (1, -1)):
        while len(out) >= 2:
            gap = out[end] - out[end - step] if step > 0 else out[1] - out[0]
            guess = out[end] + step * gap
            # the whole search window inside the file, clear of the envelope's edge frames (the
            # noise floor starting or stopping there is an onset of its own)
            if guess - reach < edge or guess + reach > fine.size / frame_rate - edge:
                break
            t, height = _peak(fine, frame_rate, guess, reach)
            if height < EDGE_PEAK_RATIO * typical:
                break
            refined = refine_beats(np.array([t - gap, t, t + gap]), fine, frame_rate)
            t = float(refined[1]) if refined.size == 3 else t
            out.insert(0, t) if step < 0 else out.append(t)
    return np.array(out)


def local_tempo(beats: np.ndarray, window: int = TEMPO_WINDOW_BEATS) -> np.ndarray:
    """Tempo at each beat, bpm: 60 over d(time)/d(beat) of a local quadratic least-squares fit."""
    n = beats.size
    k = np.arange(n, dtype=float)
    out = np.empty(n)
    width = min(n, 2 * window + 1)
    for i in range(n):
        lo = min(max(0, i - window), n - width)
        sel = slice(lo, lo + width)
        deg = 2 if width >= 5 else 1
        c = np.polyfit(k[sel] - i, beats[sel], deg)
        out[i] = 60.0 / c[-2]  # slope at k = i
    return out


def tempo_sections(beats: np.ndarray, local: np.ndarray,
                   spread: float = SECTION_SPREAD) -> tuple[TempoSection, ...]:
    """Cut the beats into runs whose local tempi stay within ``spread`` of each other.

    The greedy cut uses the even spread ``(max / min)^(1/n) - 1`` for the fewest sections ``n``
    that ``spread`` allows, so that a ramp is cut into sections of similar size rather than full
    ones and a sliver at the end.
    """
    ratio = float(np.max(local) / np.min(local))
    n = max(1, math.ceil(math.log(ratio) / math.log1p(spread) - 1e-12))
    spread = min(spread, ratio ** (1.0 / n) - 1.0 + 1e-12) if n > 1 else spread
    sections = []
    start = 0
    lo = hi = local[0]
    for i in range(1, local.size + 1):
        if i < local.size:
            lo_n, hi_n = min(lo, local[i]), max(hi, local[i])
            if hi_n / lo_n - 1.0 <= spread:
                lo, hi = lo_n, hi_n
                continue
        run = local[start:i]
        kind = SectionKind.STEADY if hi / lo - 1.0 <= 0.5 * spread else SectionKind.CHANGING
        sections.append(TempoSection(start, i - start, float(beats[start]), float(beats[i - 1]),
                                     float(np.median(run)), float(lo), float(hi), kind))
        if i < local.size:
            start, lo, hi = i, local[i], local[i]
    return tuple(sections)


def find_bars(beats: np.ndarray, env: np.ndarray, frame_rate: float,
              beats_per_bar: int | None) -> tuple[int | None, np.ndarray | None, float]:
    """The meter and downbeats from the onset accent on each beat phase (None when unclear).

    Returns ``(beats_per_bar, downbeats, t)``: ``t`` is the Welch t statistic of the accented
    phase's onset strength against the other phases' (nan if too few bars to measure).
    """
    # the area of the onset envelope within +-ACCENT_FRAMES of each beat: a peak's sampled height
    # depends on where the attack falls between frames (a pattern that repeats every few beats)
    idx = np.clip(np.round(beats * frame_rate).astype(int), 0, env.size - 1)
    lo, hi = np.clip(idx - ACCENT_FRAMES, 0, env.size - 1), np.clip(idx + ACCENT_FRAMES + 1, 1, env.size)
    accent = np.array([float(np.sum(env[a:b])) for a, b in zip(lo, hi)])
    best = (None, None, math.nan)
    for m in ((beats_per_bar,) if beats_per_bar else METERS):
        if beats.size < 2 * m:
            continue
        phase_means = [accent[p::m].mean() for p in range(m)]
        p = int(np.argmax(phase_means))
        on, off = accent[p::m], np.delete(accent, np.arange(p, accent.size, m))
        var = on.var(ddof=1) / on.size + off.var(ddof=1) / off.size if on.size > 1 else 0.0
        t = (on.mean() - off.mean()) / math.sqrt(var) if var > 0 else math.inf
        if math.isnan(best[2]) or t > best[2]:
            best = (m, p, t)
    m, p, t = best
    if m is None or not t >= DOWNBEAT_MIN_T:
        return None, None, t
    on = accent[p::m].mean()
    off = np.delete(accent, np.arange(p, accent.size, m)).mean()
    if not on >= (1.0 + DOWNBEAT_MIN_CONTRAST) * off:
        return None, None, t
    return m, beats[p::m], t
