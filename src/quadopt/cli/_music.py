"""``quadopt beats``: a song's tempo, beats and bars."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from quadopt.cli._common import EXIT_OK, optional_module, print_json, save


def cmd_beats(args: argparse.Namespace) -> int:
    music = optional_module("music")
    song = music.analyse(args.song, beats_per_bar=args.beats_per_bar)
    if args.output:
        from quadopt.plot.music import plot_song

        fig = plot_song(song, title=Path(song.path).name)
        args.out.write(args.output, lambda p: save(fig, p))
    if args.json:
        print_json({"command": "beats", **song.as_dict()})
        return EXIT_OK
    print(str(song))
    print(f"  {'beat':>5} {'time s':>9} {'bpm':>8}  bar")
    down = set() if song.downbeats is None else set(np.round(song.downbeats, 9).tolist())
    bar = 0
    for i, (t, bpm) in enumerate(zip(song.beats, song.local_tempo)):
        mark = ""
        if round(float(t), 9) in down:
            bar += 1
            mark = f"| bar {bar}"
        print(f"  {i:>5} {t:>9.3f} {bpm:>8.2f}  {mark}")
    return EXIT_OK

