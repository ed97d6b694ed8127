"""Audio with a known beat: click tracks and drum loops made with numpy, for tests and examples.

Nothing here needs the ``music`` extra: the signals are plain numpy arrays and :func:`write_wav`
uses the standard library's :mod:`wave`. Every signal comes with the beat times it was built on,
so a beat tracker can be compared with the truth (no recording, no copyright).

Tempo shapes
------------
``constant``: beat k at ``t_first + 60 k / bpm``. ``ramp``: the tempo rises linearly *in time*
from ``bpm0`` at the first beat to ``bpm1`` at ``t_first + duration``, so the beat count is
``n(t) = (bpm0 tau + (bpm1 - bpm0) tau^2 / (2 D)) / 60`` with ``tau = t - t_first``, and beat k is
the positive root of ``n(t) = k`` (closed form below).
"""

from __future__ import annotations

import dataclasses
import math
import wave
from pathlib import Path

import numpy as np

from quadopt._validate import finite_float
from quadopt.errors import InvalidInput

__all__ = ["SyntheticSong", "constant_beats", "ramp_beats", "click_track", "drum_loop", "write_wav",
           "example_song", "EXAMPLE_SONG"]

#: Sample rate of the synthetic audio, Hz (a common rate; the analysis resamples anyway).
SAMPLE_RATE = 22050


@dataclasses.dataclass(frozen=True, eq=False)
class SyntheticSong:
    """A generated signal and the truth it was built on.

    Attributes
    ----------
    samples : (S,) array
        Mono audio in [-1, 1].
    sample_rate : int
        Hz.
    beats : (B,) array
        Times of the quarter-note beats, s, increasing.
    downbeats : (D,) array
        Times of the first beat of every bar, s (a subset of ``beats``).
    """

    samples: np.ndarray
    sample_rate: int
    beats: np.ndarray
    downbeats: np.ndarray

    @property
    def duration(self) -> float:
        """Length, s."""
        return self.samples.size / self.sample_rate

    def tempo_at(self, t: np.ndarray) -> np.ndarray:
        """Instantaneous tempo, bpm, at times ``t``: 60 over the beat interval that holds ``t``,
        linearly interpolated between interval midpoints (exact for a constant tempo)."""
        mids = 0.5 * (self.beats[1:] + self.beats[:-1])
        return np.interp(t, mids, 60.0 / np.diff(self.beats))


def constant_beats(bpm: float, duration: float, t_first: float = 0.5) -> np.ndarray:
    """Beat times, s, of a constant tempo ``bpm`` from ``t_first`` to before ``duration``."""
    bpm = finite_float("bpm", bpm, positive=True)
    duration = finite_float("duration", duration, positive=True)
    n = int(math.floor((duration - t_first) * bpm / 60.0 - 1e-9)) + 1
    return t_first + 60.0 / bpm * np.arange(max(n, 0))


def ramp_beats(bpm0: float, bpm1: float, duration: float, t_first: float = 0.5) -> np.ndarray:
    """Beat times, s, of a tempo rising linearly in time from ``bpm0`` (at ``t_first``) to ``bpm1``
    (at ``t_first + duration``); see the module notes for the closed form."""
    bpm0 = finite_float("bpm0", bpm0, positive=True)
    bpm1 = finite_float("bpm1", bpm1, positive=True)
    duration = finite_float("duration", duration, positive=True)
    rate = (bpm1 - bpm0) / duration  # bpm per second
    total = (bpm0 * duration + 0.5 * rate * duration**2) / 60.0
    k = np.arange(int(math.floor(total + 1e-9)) + 1, dtype=float)
    if abs(rate) < 1e-12:
        return t_first + 60.0 * k / bpm0
    # 0.5 rate tau^2 + bpm0 tau - 60 k = 0, positive root written to avoid cancellation
    tau = 120.0 * k / (bpm0 + np.sqrt(bpm0**2 + 120.0 * rate * k))
    return t_first + tau


def _envelope(n: int, sample_rate: int, decay: float) -> np.ndarray:
    t = np.arange(n) / sample_rate
    return np.exp(-t / decay)


def _add(signal: np.ndarray, at: float, sound: np.ndarray, sample_rate: int) -> None:
    i = int(round(at * sample_rate))
    if i >= signal.size or i < 0:
        return
    m = min(sound.size, signal.size - i)
    signal[i:i + m] += sound[:m]


def _finish(signal: np.ndarray, noise: float, rng: np.random.Generator) -> np.ndarray:
    """Add white noise of rms ``noise`` (relative to the signal's peak) and normalise to 0.9."""
    peak = float(np.max(np.abs(signal))) or 1.0
    signal = signal / peak + noise * rng.standard_normal(signal.size)
    return 0.9 * signal / float(np.max(np.abs(signal)))


def click_track(beats: np.ndarray, duration: float, *, beats_per_bar: int = 4, accent: float = 2.0,
                noise: float = 0.01, sample_rate: int = SAMPLE_RATE, seed: int = 0) -> SyntheticSong:
    """A metronome: a 20 ms, 1 kHz click on every beat (1.5 kHz and ``accent`` times louder on
    the first beat of each bar), plus white noise of rms ``noise`` relative to the click peak."""
    if beats_per_bar < 1:
        raise InvalidInput("beats_per_bar", beats_per_bar, "an integer >= 1")
    beats = np.asarray(beats, dtype=float)
    rng = np.random.default_rng(seed)
    signal = np.zeros(int(round(duration * sample_rate)))
    n = int(0.02 * sample_rate)
    t = np.arange(n) / sample_rate
    env = _envelope(n, sample_rate, 0.004)
    low = np.sin(2 * np.pi * 1000.0 * t) * env
    high = accent * np.sin(2 * np.pi * 1500.0 * t) * env
    for k, tb in enumerate(beats):
        _add(signal, tb, high if k % beats_per_bar == 0 else low, sample_rate)
    return SyntheticSong(_finish(signal, noise, rng), sample_rate, beats, beats[::beats_per_bar])


def drum_loop(beats: np.ndarray, duration: float, *, swing: float = 0.5, noise: float = 0.03,
              sample_rate: int = SAMPLE_RATE, seed: int = 0) -> SyntheticSong:
    """A 4/4 rock beat: kick on 1 and 3 (louder on 1), snare on 2 and 4, hi-hat on the eighths.

    Parameters
    ----------
    beats : (B,) array
        Quarter-note times, s; bar lines every 4 beats from the first.
    duration : float
        s.
    swing : float
        Where the off-beat eighth falls, as a fraction of its beat: 0.5 straight, 2/3 the
        triplet swing of jazz and shuffle.
    noise : float
        White-noise rms relative to the peak of the drums.
    """
    swing = finite_float("swing", swing, positive=True)
    if not swing < 1:
        raise InvalidInput("swing", swing, "a fraction of a beat in (0, 1)")
    beats = np.asarray(beats, dtype=float)
    rng = np.random.default_rng(seed)
    sr = sample_rate
    signal = np.zeros(int(round(duration * sr)))
    t = np.arange(int(0.25 * sr)) / sr
    sweep = 2 * np.pi * (50.0 * t + (150.0 - 50.0) * 0.03 * (1 - np.exp(-t / 0.03)))  # 150 -> 50 Hz
    kick = np.sin(sweep) * np.exp(-t / 0.12)
    snare_n = int(0.15 * sr)
    snare = (0.7 * rng.standard_normal(snare_n) + 0.5 * np.sin(2 * np.pi * 190.0 * t[:snare_n])) \
        * _envelope(snare_n, sr, 0.05)
    hat_n = int(0.04 * sr)
    hat = np.diff(rng.standard_normal(hat_n + 1)) * _envelope(hat_n, sr, 0.01)  # differenced: bright
    gaps = np.diff(beats, append=beats[-1] + (beats[-1] - beats[-2] if beats.size > 1 else 0.5))
    for k, (tb, gap) in enumerate(zip(beats, gaps)):
        pos = k % 4
        if pos in (0, 2):
            _add(signal, tb, kick * (1.0 if pos == 0 else 0.6), sr)
        else:
            _add(signal, tb, snare * 0.8, sr)
        _add(signal, tb, hat * 0.3, sr)
        _add(signal, tb + swing * gap, hat * 0.2, sr)
    return SyntheticSong(_finish(signal, noise, rng), sr, beats, beats[::4])


def write_wav(path: str | Path, samples: np.ndarray, sample_rate: int = SAMPLE_RATE) -> Path:
    """Write mono 16-bit PCM WAV (standard library only)."""
    p = Path(path)
    pcm = np.clip(np.round(np.asarray(samples, dtype=float) * 32767.0), -32768, 32767).astype("<i2")
    with wave.open(str(p), "wb") as fh:
        fh.setnchannels(1)
        fh.setsampwidth(2)
        fh.setframerate(int(sample_rate))
        fh.writeframes(pcm.tobytes())
    return p


#: The shipped example, ``problems/drum_loop_ramp.wav``: made by :func:`example_song`.
EXAMPLE_SONG = "drum_loop_ramp.wav"


def example_song() -> SyntheticSong:
    """The song shipped in ``problems/``: a 4/4 drum loop speeding up from 110 to 125 bpm over 11 s
    (12 s of audio, mono, 11.025 kHz, 16 bit: 265 kB). A test rebuilds it and compares the bytes.

    Rebuild it with ``python -c "from quadopt.music import synth; s = synth.example_song();
    synth.write_wav('problems/drum_loop_ramp.wav', s.samples, s.sample_rate)"``.
    """
    return drum_loop(ramp_beats(110.0, 125.0, 11.0, t_first=0.5), 12.0, sample_rate=11025, seed=16)
