"""Reading a song: decode with libsndfile (through soundfile), mix to mono, resample.

Formats: WAV, FLAC and OGG (Vorbis, Opus) always; MP3 where the platform's libsndfile decodes it
(1.1.0 and later; the soundfile wheels ship 1.2). Every failure is an :class:`AudioError` naming
the file: missing, empty, not audio, a format libsndfile does not decode, no samples, silence.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import numpy as np

from quadopt.errors import AudioError

__all__ = ["ANALYSIS_RATE", "SUPPORTED_FORMATS", "load_audio", "require"]

#: Sample rate of the analysis, Hz: librosa's default, enough for onsets (drums reach well below
#: 11 kHz) and it keeps the onset envelope's frames short (hop 256 -> 11.6 ms).
ANALYSIS_RATE = 22050
#: The containers quadopt promises to read (libsndfile's names); others libsndfile decodes are read
#: too, but only these are tested.
SUPPORTED_FORMATS = ("WAV", "FLAC", "OGG", "MP3")
#: Peak amplitude below which a file counts as silent (-80 dBFS: below 16-bit dither).
SILENCE_PEAK = 1e-4

_EXTRA_HINT = "install the optional extra: pip install 'quadopt[music]'"


def require(module: str, path: object) -> Any:
    """Import a module of the ``music`` extra, or raise an :class:`AudioError` saying how to get it."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise AudioError(path, f"analysing audio needs {module.split('.')[0]}: {_EXTRA_HINT}") from e


def load_audio(path: str | Path) -> tuple[np.ndarray, int, float]:
    """Decode ``path`` to mono float32 at :data:`ANALYSIS_RATE`.

    Returns
    -------
    samples : (S,) float32 array
        Mono (the mean of the channels), resampled to :data:`ANALYSIS_RATE`.
    sample_rate : int
        :data:`ANALYSIS_RATE`, Hz.
    duration : float
        Length of the file, s (before resampling).

    Raises
    ------
    AudioError
        Missing, empty, not audio or not decodable here, no samples, or silent.
    """
    p = Path(path)
    if not p.exists():
        raise AudioError(p, "no such file")
    if not p.is_file():
        raise AudioError(p, "not a file")
    if p.stat().st_size == 0:
        raise AudioError(p, "the file is empty (0 bytes): expected audio (WAV, FLAC, OGG or MP3)")
    sf = require("soundfile", p)
    try:
        data, rate = sf.read(str(p), dtype="float32", always_2d=True)
    except (sf.LibsndfileError, RuntimeError, TypeError) as e:
        # libsndfile says "Format not recognised" for text, MIDI, AAC, ...: say it plainly
        known = ", ".join(f for f in SUPPORTED_FORMATS if f in sf.available_formats())
        suffix = p.suffix.lower() or "no extension"
        raise AudioError(p, f"not audio, or a format this platform does not decode ({suffix}; "
                            f"libsndfile said: {' '.join(str(e).split())}): expected {known}") from e
    if data.shape[0] == 0:
        raise AudioError(p, "the file holds no samples: expected at least a few seconds of audio")
    mono = data.mean(axis=1)
    if not np.all(np.isfinite(mono)):
        raise AudioError(p, "the samples are not finite (NaN or inf): a corrupt file")
    peak = float(np.max(np.abs(mono)))
    if peak < SILENCE_PEAK:
        raise AudioError(p, f"the audio is silent (peak {peak:.2g} < {SILENCE_PEAK:g}): no beats to find")
    duration = mono.size / float(rate)
    if rate != ANALYSIS_RATE:
        librosa = require("librosa", p)
        mono = librosa.resample(mono, orig_sr=rate, target_sr=ANALYSIS_RATE)
    return np.ascontiguousarray(mono, dtype=np.float32), ANALYSIS_RATE, duration
