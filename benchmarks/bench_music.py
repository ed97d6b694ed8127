"""Benchmark of the music issue: which beat tracker, and what a user waits for.

1. Accuracy on the same audio (the tests' signals, 30 s each, made with numpy at known tempos):
   quadopt.music.analyse (librosa's tracker + onset refinement), librosa's ``beat_track`` alone,
   and aubio's ``tempo`` (the alternative; not a dependency of quadopt: skipped with a note when
   it is not installed). Per tracker: the tempo error, the largest and median distance of a found
   beat to the nearest true beat, and the true beats missed (none within 20 ms).
2. Whole processes, as a user waits: ``quadopt --version`` (the baseline: Python, quadopt's CLI)
   against ``quadopt beats SONG`` (librosa, numba's compilation on import and first call).

Writes ``benchmarks/results/music.md``. Run: ``.venv/bin/python benchmarks/bench_music.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from _common import machine  # noqa: E402

from quadopt.music import analyse, synth  # noqa: E402
from quadopt.music._audio import load_audio  # noqa: E402

DURATION = 30.0
#: A true beat counts as found when a tracker's beat lies within this, s (the issue's tolerance).
ATOL_BEAT = 0.020
REPEATS = 3


def _signals():
    d = DURATION
    yield "click 120", synth.click_track(synth.constant_beats(120, d), d)
    yield "drums 97", synth.drum_loop(synth.constant_beats(97, d), d)
    yield "drums 140, noise 0.1", synth.drum_loop(synth.constant_beats(140, d), d, noise=0.1)
    yield "drums ramp 100-130", synth.drum_loop(synth.ramp_beats(100, 130, d), d + 1)
    yield "swing 110", synth.drum_loop(synth.constant_beats(110, d), d, swing=2 / 3)


def _librosa_plain(path):
    import librosa

    y, sr, _ = load_audio(path)
    tempo, beats = librosa.beat.beat_track(y=y, sr=sr, units="time")
    return float(np.atleast_1d(tempo)[0]), beats


def _aubio(path):
    import aubio

    y, sr, _ = load_audio(path)
    hop = 256
    tracker = aubio.tempo("default", 1024, hop, sr)
    y = np.concatenate([y, np.zeros(-y.size % hop, dtype=np.float32)])
    beats = [tracker.get_last_s() for i in range(0, y.size, hop) if tracker(y[i:i + hop])]
    return float(tracker.get_bpm()), np.array(beats)


def _quadopt(path):
    song = analyse(path)
    return song.tempo, song.beats


def _score(truth, tempo, beats):
    d = np.array([np.min(np.abs(truth.beats - b)) for b in beats]) if len(beats) else np.array([np.inf])
    if len(beats):
        missed = sum(np.min(np.abs(beats - t)) > ATOL_BEAT for t in truth.beats)
    else:
        missed = truth.beats.size
    true_tempo = 60.0 * (truth.beats.size - 1) / (truth.beats[-1] - truth.beats[0])
    return 100 * (tempo / true_tempo - 1), 1e3 * d.max(), 1e3 * np.median(d), int(missed), truth.beats.size


def _timed_process(argv):
    best = float("inf")
    for _ in range(REPEATS):
        t = time.perf_counter()
        # this checkout's quadopt, whatever the venv has installed
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
        subprocess.run(argv, check=True, capture_output=True, env=env)
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    trackers = {"quadopt (librosa + refinement)": _quadopt, "librosa beat_track": _librosa_plain}
    try:
        import aubio  # noqa: F401

        trackers["aubio tempo"] = _aubio
    except ImportError:
        print("aubio not installed: its rows are left out")
    lines = ["# Music: beat trackers on the same audio, and what a user waits for", "",
             f"Machine: {machine()}", "",
             "## Accuracy (30 s signals made with numpy; tempo error against the true mean tempo)", "",
             "| signal | tracker | tempo error % | worst beat ms | median beat ms | true beats missed |",
             "| --- | --- | ---: | ---: | ---: | ---: |"]
    with tempfile.TemporaryDirectory() as tmp:
        for name, s in _signals():
            path = synth.write_wav(Path(tmp) / "song.wav", s.samples, s.sample_rate)
            for label, fn in trackers.items():
                err, worst, median, missed, total = _score(s, *fn(path))
                lines.append(f"| {name} | {label} | {err:+.2f} | {worst:.1f} | {median:.1f} | "
                             f"{missed} of {total} |")
        lines += ["", "(a ramp's tempo error is against its mean tempo; quadopt reports the tempo over "
                      "time too, within 1 % in the tests)", ""]
        s = synth.drum_loop(synth.constant_beats(120, DURATION), DURATION)
        path = synth.write_wav(Path(tmp) / "song.wav", s.samples, s.sample_rate)
        py = sys.executable
        base = _timed_process([py, "-m", "quadopt", "--version"])
        beats = _timed_process([py, "-m", "quadopt", "beats", str(path)])
        lines += ["## Whole processes (best of 3)", "",
                  "| command | s |", "| --- | ---: |",
                  f"| `quadopt --version` (baseline) | {base:.2f} |",
                  f"| `quadopt beats` on a 30 s WAV | {beats:.2f} |"]
    out = ROOT / "benchmarks" / "results" / "music.md"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
