"""The ``[show]`` table of a problem file (``task = "show"``); the schema is docs/problem-files.md.

Read with the same :class:`~quadopt.problem._reader._Table` as the rest of a problem file: every
number is checked as a number (``bpm = "120"`` is an error), every key taken is remembered and
the rest are errors naming their key path (``show.segments[1].primitive.omega``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

from quadopt.errors import AudioError, InvalidInput, ProblemFileError
from quadopt.problem._parts import parse_primitive, parse_yaw
from quadopt.problem._reader import _number, _Table, _vector
from quadopt.shows._grid import BeatGrid
from quadopt.shows._model import Choreography, Segment
from quadopt.trajectories.builders import BUILDERS, UNITS
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["load_show"]

_SHOW_KEYS = ("name", "bpm", "music", "offset", "transition_beats", "yaw", "lead_in_beats",
              "lead_out_beats", "t0", "segments")
_SEGMENT_KEYS = ("name", "beats_per_period", "periods", "beats", "seconds", "primitive", "yaw")
_LENGTHS = {"periods": "periods of the primitive", "beats": "beats", "seconds": "s"}
#: Relative tolerance for a primitive table's omega against the tempo's (both are floats computed
#: from the same bpm, so anything looser than round-off is a different tempo).
OMEGA_RTOL = 1e-9


def load_show(table: Any, source: str, key: str = "show") -> Choreography:
    """Build a :class:`~quadopt.shows.Choreography` from the ``[show]`` table of a problem file.

    Parameters
    ----------
    table : dict
        The parsed ``[show]`` table (schema: docs/problem-files.md, "task = show").
    source : str
        The file, for messages.
    key : str
        The table's key path, for messages.

    Raises
    ------
    ProblemFileError
        Naming the file and the key path, e.g. ``show.segments[1].primitive.omega``.
    """
    t = _Table(table, source, key)
    grid = _song_grid(t) if t.has("music") else None
    if grid is None:
        if t.has("offset"):
            raise t.error("offset", "only with music = \"song.wav\": where in the song the show starts")
        bpm = t.number("bpm", positive=True, unit="beats per minute")
    else:
        bpm = grid.mean_bpm
    name = t.string("name", "show")
    raw_segments = t.raw("segments")
    if not isinstance(raw_segments, list) or not raw_segments:
        raise t.error("segments", "expected a non-empty array of tables ([[show.segments]])")
    segments = [_segment(_Table(raw, source, f"{t.path('segments')}[{i}]"), bpm)
                for i, raw in enumerate(raw_segments)]
    kwargs: dict[str, Any] = {}
    if t.has("transition_beats"):
        raw_tb = t.raw("transition_beats")
        kwargs["transition_beats"] = (
            _vector(raw_tb, source, t.path("transition_beats"), None, "beats")
            if isinstance(raw_tb, list) else
            _number(raw_tb, source, t.path("transition_beats"), nonnegative=True, unit="beats"))
    for k, unit in (("lead_in_beats", "beats"), ("lead_out_beats", "beats")):
        if t.has(k):
            kwargs[k] = t.number(k, nonnegative=True, unit=unit)
    if t.has("yaw"):
        kwargs["yaw"] = t.number("yaw", unit="rad")
    if t.has("t0"):
        if grid is not None:
            raise t.error("t0", "not with music: the show starts on the song's first beat at or "
                                "after offset")
        kwargs["t0"] = t.number("t0", unit="s")
    t.done(_SHOW_KEYS)
    try:
        chor = Choreography(tuple(segments), bpm, name=name, grid=grid, **kwargs)
        chor.items()  # build the transitions now: a join that cannot be made is a file error
        return chor
    except InvalidInput as e:
        field = e.field.split(".", 1)[-1].split("[", 1)[0]
        raise ProblemFileError(source, t.path(field) if field in t.table else key, str(e)) from e


def _song_grid(t: _Table) -> BeatGrid:
    """``music = "song.wav"`` (a path relative to the problem file) and ``offset`` (s): the song's
    beats from the first at or after ``offset`` (:func:`quadopt.music.analyse`)."""
    if t.has("bpm"):
        raise t.error("bpm", "give bpm or music, not both: the song sets the tempo")
    raw = t.string("music")
    path = Path(raw)
    if not path.is_absolute() and Path(t.source).exists():
        path = Path(t.source).parent / path
    offset = t.number("offset", 0.0, nonnegative=True, unit="s")
    from quadopt.music import analyse  # the music extra: imported only for a show set to a song

    try:
        song = analyse(path)
    except AudioError as e:
        raise t.error("music", str(e)) from e
    try:
        first = song.beat_after(offset)
    except InvalidInput as e:
        raise t.error("offset", str(e)) from e
    if song.n_beats - first < 2:
        raise t.error("offset", f"{offset:g} s leaves {song.n_beats - first} beat(s) of the song")
    return BeatGrid(song.beats[first:], first, str(path), song)


def _segment(s: _Table, bpm: float) -> Segment:
    """One ``[[show.segments]]`` table."""
    bpp = s.number("beats_per_period", None, positive=True, unit="beats")
    tempo_omega = None if bpp is None else 2.0 * math.pi * (bpm / 60.0) / bpp
    prim = _segment_primitive(s.raw("primitive"), s.source, s.path("primitive"), tempo_omega)
    given = [k for k in _LENGTHS if s.has(k)]
    if len(given) != 1:
        raise ProblemFileError(s.source, s.key, "give exactly one of periods, beats or seconds"
                               + (f" (got {', '.join(given)})" if given else ""))
    lkey = given[0]
    length = s.number(lkey, positive=True, unit=_LENGTHS[lkey])
    yaw = None
    if s.has("yaw"):
        yaw = _segment_yaw(s.raw("yaw"), s.source, s.path("yaw"),
                           prim.omega if tempo_omega is None else tempo_omega)
    name = s.string("name", "")
    s.done(_SEGMENT_KEYS)
    try:
        seg = Segment(prim, bpp, name=name, yaw=yaw, **{lkey: length})
        seg.n_beats(bpm)
    except InvalidInput as e:
        raise s.error(lkey, str(e)) from e
    return seg


def _segment_primitive(raw: Any, source: str, path: str, tempo_omega: float | None) -> FourierPrimitive:
    """A segment's primitive: a library primitive by name, or Fourier coefficients (eq. 2)."""
    if isinstance(raw, Mapping) and ("library" in raw or "builder" in raw):
        return _named_primitive(_Table(raw, source, path), tempo_omega)
    p = _Table(raw, source, path)
    for k in ("t0", "duration"):
        if p.has(k):
            raise p.error(k, "not in a show: a segment's place and length come from the beat grid "
                             "(periods, beats or seconds)")
    fourier = dict(p.table)
    if not _given_tempo_agrees(p, tempo_omega):
        if tempo_omega is None:
            raise p.error("omega", "missing: give the segment's beats_per_period or the omega")
        fourier["omega"] = tempo_omega
    return parse_primitive(fourier, source, path)


def _named_primitive(p: _Table, tempo_omega: float | None) -> FourierPrimitive:
    """``library = NAME`` or ``builder = NAME`` (one registry) with its named parameters; the tempo
    sets omega, and the beat grid the place and length (no t0 or duration)."""
    if p.has("builder") and p.has("library"):
        raise p.error("library", "give builder or library (the same registry), not both")
    key = "library" if p.has("library") else "builder"
    name = p.string(key)
    if name not in BUILDERS:
        raise p.error(key, f"{name!r} is not in the library (one of {', '.join(BUILDERS)})")
    entry = BUILDERS[name]
    params: dict[str, Any] = {}
    if "omega" in entry.parameters:
        omega = tempo_omega
        for k in ("omega", "period"):
            if p.has(k):
                omega = _agreeing_omega(p, k, tempo_omega)
        if omega is None:
            raise p.error("omega", "missing: give the segment's beats_per_period or the omega")
        params["omega"] = float(omega)
    for k in p.table:
        if k in (key, "omega", "period") and k in p.used:
            continue
        if k in ("t0", "duration"):
            raise p.error(k, "not in a show: a segment's place and length come from the beat grid "
                             "(periods, beats or seconds)")
        if k not in entry.parameters:
            raise p.error(k, f"unknown parameter of {name!r} (expected one of "
                             f"{', '.join(q for q in entry.parameters if q != 'duration')})")
        value = p.raw(k)
        params[k] = (_vector(value, p.source, p.path(k), None) if isinstance(value, list)
                     else _number(value, p.source, p.path(k), unit=UNITS.get(k, "")))
    p.done()
    try:
        return entry.build(**params)
    except InvalidInput as e:
        raise p.error(e.field.rsplit(".", 1)[-1], str(e)) from e


def _agreeing_omega(t: _Table, key: str, expected: float | None) -> float:
    """``omega`` (rad/s) or ``period`` (s) read from ``t``; it must agree with the tempo's omega."""
    if key == "period":
        w = 2.0 * math.pi / t.number("period", positive=True, unit="s")
    else:
        w = t.number("omega", positive=True, unit="rad/s")
    if expected is not None and not math.isclose(w, expected, rel_tol=OMEGA_RTOL):
        raise t.error(key, f"{w:.10g} rad/s disagrees with the tempo: beats_per_period and bpm "
                           f"give {expected:.10g} rad/s (give one)")
    return w


def _given_tempo_agrees(t: _Table, expected: float | None) -> bool:
    """Whether the table gives its own ``omega`` or ``period``; if it does, it must agree with the
    tempo's ``expected`` omega (errors name the key path)."""
    for key in ("omega", "period"):
        if t.has(key):
            _agreeing_omega(t, key, expected)
            return True
    return False


def _segment_yaw(raw: Any, source: str, path: str, segment_omega: float) -> Any:
    """A segment's yaw: a number (rad) or a Fourier yaw table (:func:`parse_yaw`) whose omega, when
    given, must be the segment's (it rides on the tempo); left out, it is filled in."""
    if isinstance(raw, Mapping):
        y = _Table(raw, source, path)
        raw = dict(raw)
        if not _given_tempo_agrees(y, segment_omega):
            raw["omega"] = segment_omega
    return parse_yaw(raw, source, path)
