"""Music in: a song's tempo, beats, bars and tempo over time (the ``music`` extra, librosa).

``quadopt.music.analyse(path)`` reads WAV, FLAC, OGG (and MP3 where libsndfile decodes it) and
returns a frozen :class:`SongAnalysis`; :mod:`quadopt.music.synth` makes audio with a known beat
(numpy only) for tests and examples. This layer sits beside :mod:`quadopt.shows`: the problem
files, the command line and the figures use both.
"""

from quadopt.music._analysis import SectionKind, SongAnalysis, TempoSection, analyse
from quadopt.music._audio import SUPPORTED_FORMATS, load_audio

__all__ = ["SUPPORTED_FORMATS", "SectionKind", "SongAnalysis", "TempoSection", "analyse", "load_audio"]
