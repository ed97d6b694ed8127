"""The show against the music: onset strength with the beat grid, the segments laid on it with
their margins, and the song's tempo over time.

The beats come from :func:`quadopt.music.analyse` and the margins from a show report (certified by
the checker, :func:`quadopt.shows.run_show`): nothing is computed here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.music._analysis import SectionKind, SongAnalysis
from quadopt.plot.figures import new_figure
from quadopt.plot.style import BINDING_COLOR, style_context

__all__ = ["plot_song"]

#: Onset envelope colour, and the grays of beats and bar lines.
ONSET_COLOR = "#56B4E9"
BEAT_GRAY, BAR_GRAY = "0.70", "0.25"
#: Segment spans (Okabe-Ito, as the show figures); transitions are left unshaded.
SEGMENT_COLORS = ("#0072B2", "#009E73", "#CC79A7", "#E69F00")
#: Alpha of a changing tempo section's shading in the tempo panel.
CHANGING_ALPHA = 0.15


def plot_song(song: SongAnalysis, show: Any = None, *, title: str | None = None):
    """Onset strength with beats and bar lines; optionally a show's segments with their margins.

    Parameters
    ----------
    song : SongAnalysis
        From :func:`quadopt.music.analyse`.
    show : ShowReport, optional
        Its segments are laid on the song's time axis, each labelled with its name, the beat it
        starts on and its certified margin (m/s^2); infeasible ones in the binding colour.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: onsets and beat grid (with the show), and tempo over time with the tempo
        sections (changing sections shaded).
    """
    if not isinstance(song, SongAnalysis):
        raise InvalidInput("song", song, "a SongAnalysis from quadopt.music.analyse")
    with style_context():
        fig = new_figure((10.0, 4.8))
        top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2.0, 1.0))
        env = song.onset_strength / max(float(np.max(song.onset_strength)), 1e-12)
        top.fill_between(song.onset_times, env, color=ONSET_COLOR, lw=0, label="onset strength")
        for t in song.beats:
            top.axvline(t, color=BEAT_GRAY, lw=0.5, zorder=1)
        if song.downbeats is not None:
            for t in song.downbeats:
                top.axvline(t, color=BAR_GRAY, lw=1.0, zorder=1)
        top.set_ylim(0, 1.35)
        top.set_ylabel("onset strength\n(normalised)")
        if show is not None:
            _lay_show(top, show)
        bars = f", {song.beats_per_bar} beats a bar" if song.beats_per_bar else ""
        head = f"{title}: " if title else ""
        top.set_title(f"{head}{song.n_beats} beats, mean {song.tempo:.2f} bpm{bars}")
        bottom.plot(song.beats, song.local_tempo, color="black", lw=1.2)
        ends = [s.start for s in song.sections[1:]] + [float(song.beats[-1])]
        for s, end in zip(song.sections, ends):
            if s.kind is SectionKind.CHANGING:  # to the next section's first beat: no gaps
                bottom.axvspan(s.start, end, color="0.5", alpha=CHANGING_ALPHA, lw=0)
            bottom.axvline(s.start, color=BAR_GRAY, lw=0.6, ls=":")
        lo, hi = float(np.min(song.local_tempo)), float(np.max(song.local_tempo))
        pad = max(2.0, 0.1 * (hi - lo))
        bottom.set_ylim(lo - pad, hi + pad)
        bottom.set_ylabel("tempo [bpm]")
        bottom.set_xlabel("time in the song [s]")
        bottom.set_xlim(0.0, song.duration)
    return fig


def _lay_show(ax: Any, show: Any) -> None:
    """Shade each segment of a show report over its time, labelled with beat and margin."""
    items = getattr(show, "items", None)
    if items is None:
        raise InvalidInput("show", show, "a ShowReport (quadopt.shows.run_show)")
    k = 0
    for r in items:
        it = r.item
        if it.kind != "segment":
            continue
        color = SEGMENT_COLORS[k % len(SEGMENT_COLORS)] if r.feasible else BINDING_COLOR
        k += 1
        ax.axvspan(it.t0, it.t_end, ymin=0.76, ymax=0.98, color=color, alpha=0.35, lw=0)
        beat = it.song_beat if getattr(it, "song_beat", None) is not None else it.beat
        label = f"{it.name}\nbeat {beat}, margin {r.report.margin:+.2f} m/s$^2$"
        ax.text(0.5 * (it.t0 + it.t_end), 1.16, label,
                ha="center", va="center", fontsize=7.5, color="black" if r.feasible else BINDING_COLOR)
