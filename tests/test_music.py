"""quadopt.music on audio the tests make: click tracks and drum loops at known tempos (constant, a
ramp from 100 to 130 bpm, a swing, a tempo change), with noise, against the beat times they were
built on; every audio format promised; bad audio; the `beats` and `tempo SONG` commands; the figure."""

from __future__ import annotations

import json
import math
from pathlib import Path

import librosa  # noqa: F401  -- the music extra: a missing install fails here, loudly, not as a skip
import numpy as np
import pytest
import soundfile as sf

from quadopt.cli import main
from quadopt.errors import AudioError, InvalidInput
from quadopt.music import SectionKind, analyse, synth

#: The issue's acceptance: the detected tempo within 1 % of the truth ...
RTOL_TEMPO = 0.01
#: ... and every detected beat within 20 ms of a true beat.
ATOL_BEAT = 0.020
#: The tracker may drop the first and the last beat (librosa trims weak edge beats); every other
#: true beat must be found.
EDGE_BEATS = 1
#: Seconds of audio per test signal: 12-16 bars, enough for a tempo and its bars.
DURATION = 24.0


def _song(kind: str) -> synth.SyntheticSong:
    if kind == "click 120":
        return synth.click_track(synth.constant_beats(120, DURATION), DURATION)
    if kind == "drums 97, noisy":
        return synth.drum_loop(synth.constant_beats(97, DURATION), DURATION, noise=0.1, seed=3)
    if kind == "drums ramp 100-130":
        return synth.drum_loop(synth.ramp_beats(100, 130, DURATION), DURATION + 1, seed=1)
    if kind == "click ramp 100-130":
        return synth.click_track(synth.ramp_beats(100, 130, DURATION), DURATION + 1, seed=2)
    if kind == "swing 110":
        return synth.drum_loop(synth.constant_beats(110, DURATION), DURATION, swing=2 / 3, seed=4)
    if kind == "waltz click 90":
        return synth.click_track(synth.constant_beats(90, DURATION), DURATION, beats_per_bar=3, seed=5)
    raise KeyError(kind)


KINDS = ["click 120", "drums 97, noisy", "drums ramp 100-130", "click ramp 100-130", "swing 110",
         "waltz click 90"]


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """Each signal written as WAV and analysed once (librosa's first call compiles for seconds)."""
    folder = tmp_path_factory.mktemp("songs")
    out = {}
    for kind in KINDS:
        s = _song(kind)
        path = synth.write_wav(folder / (kind.replace(" ", "_").replace(",", "") + ".wav"), s.samples,
                               s.sample_rate)
        out[kind] = (s, analyse(path))
    return out


def _nearest(truth: np.ndarray, found: np.ndarray) -> np.ndarray:
    """For each found time, the signed distance to the nearest true time, s."""
    i = np.clip(np.searchsorted(truth, found), 1, truth.size - 1)
    left, right = found - truth[i - 1], found - truth[i]
    return np.where(np.abs(left) < np.abs(right), left, right)


@pytest.mark.parametrize("kind", KINDS)
def test_beats_within_20_ms_and_none_missed(analysed, kind):
    truth, song = analysed[kind]
    assert np.all(np.abs(_nearest(truth.beats, song.beats)) <= ATOL_BEAT)
    # every true beat but the edge ones has a detected beat within 20 ms: none missed, none doubled
    inner = truth.beats[EDGE_BEATS:-EDGE_BEATS]
    assert np.all(np.abs(_nearest(song.beats, inner)) <= ATOL_BEAT)
    assert song.n_beats <= truth.beats.size
    assert np.all(np.diff(song.beats) > 0)


@pytest.mark.parametrize("kind", KINDS)
def test_tempo_within_1_percent_over_time(analysed, kind):
    truth, song = analysed[kind]
    # the tempo over time, against the truth's instantaneous tempo at each detected beat
    np.testing.assert_allclose(song.local_tempo, truth.tempo_at(song.beats), rtol=RTOL_TEMPO)
    # the mean tempo: true beats per minute over the span the detected beats cover
    i0, i1 = (int(np.argmin(np.abs(truth.beats - t))) for t in (song.beats[0], song.beats[-1]))
    true_mean = 60.0 * (i1 - i0) / (truth.beats[i1] - truth.beats[i0])
    assert song.tempo == pytest.approx(true_mean, rel=RTOL_TEMPO)


def test_constant_tempo_is_one_steady_section_at_the_true_tempo(analysed):
    for kind, bpm in (("click 120", 120.0), ("drums 97, noisy", 97.0), ("swing 110", 110.0)):
        song = analysed[kind][1]
        assert song.tempo == pytest.approx(bpm, rel=RTOL_TEMPO)
        assert len(song.sections) == 1 and song.sections[0].kind is SectionKind.STEADY
        assert song.sections[0].bpm == pytest.approx(bpm, rel=RTOL_TEMPO)


def test_swing_is_counted_in_quarter_notes_not_eighths(analysed):
    truth, song = analysed["swing 110"]
    # a swung eighth at 2/3 of the beat must neither double the tempo nor pull the beats
    assert song.tempo == pytest.approx(110.0, rel=RTOL_TEMPO)
    assert song.n_beats >= truth.beats.size - 2 * EDGE_BEATS


def test_ramp_is_cut_into_rising_sections(analysed):
    truth, song = analysed["drums ramp 100-130"]
    bpms = [s.bpm for s in song.sections]
    assert len(bpms) >= 5 and np.all(np.diff(bpms) > 0)
    for s in song.sections:
        assert s.bpm_max / s.bpm_min - 1 <= 0.04 + 1e-12
    assert song.sections[0].bpm_min == pytest.approx(truth.tempo_at(song.beats[0]), rel=RTOL_TEMPO)
    assert song.sections[-1].bpm_max == pytest.approx(truth.tempo_at(song.beats[-1]), rel=RTOL_TEMPO)


@pytest.mark.parametrize("kind,meter", [("click 120", 4), ("drums 97, noisy", 4),
                                        ("drums ramp 100-130", 4), ("swing 110", 4),
                                        ("waltz click 90", 3)])
def test_bars_on_the_accented_beat(analysed, kind, meter):
    truth, song = analysed[kind]
    assert song.beats_per_bar == meter and song.downbeat_t >= 3.0
    assert np.all(np.abs(_nearest(truth.downbeats, song.downbeats)) <= ATOL_BEAT)
    assert song.downbeats.size >= truth.downbeats.size - 1


def test_no_accent_no_bars(tmp_path):
    # every click alike: nothing marks the bar, so no downbeats are claimed
    s = synth.click_track(synth.constant_beats(100, 16.0), 16.0, accent=1.0, beats_per_bar=1)
    song = analyse(synth.write_wav(tmp_path / "even.wav", s.samples, s.sample_rate))
    assert song.downbeats is None and song.beats_per_bar is None
    assert song.tempo == pytest.approx(100.0, rel=RTOL_TEMPO)


@pytest.mark.parametrize("fmt,ext", [("WAV", "wav"), ("FLAC", "flac"), ("OGG", "ogg"), ("MP3", "mp3")])
def test_every_promised_format(tmp_path, fmt, ext):
    s = synth.drum_loop(synth.constant_beats(124, 12.0), 12.0, seed=6)
    path = tmp_path / f"loop.{ext}"
    if fmt not in sf.available_formats():
        # "MP3 where the platform decodes it": where it does not, the error says so
        path.write_bytes(b"\xff\xfb\x90\x00" + bytes(2000))
        with pytest.raises(AudioError, match="not audio, or a format this platform does not decode"):
            analyse(path)
        return
    # stereo (mixed down to mono) at 44.1 kHz (resampled to the analysis rate)
    stereo = np.column_stack([s.samples, 0.5 * s.samples])
    sf.write(str(path), np.repeat(stereo, 2, axis=0), 2 * s.sample_rate, format=fmt)
    song = analyse(path)
    assert song.duration == pytest.approx(12.0, abs=0.1)
    assert song.tempo == pytest.approx(124.0, rel=RTOL_TEMPO)
    assert np.all(np.abs(_nearest(s.beats, song.beats)) <= ATOL_BEAT)


def _bad_files(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    empty = tmp_path / "empty.wav"
    empty.write_bytes(b"")
    silent = synth.write_wav(tmp_path / "silence.wav", np.zeros(22050 * 5))
    text = tmp_path / "notes.wav"
    text.write_text("this is a shopping list, not a song\n", encoding="utf-8")
    midi = tmp_path / "tune.mid"  # a MIDI file: music, but no audio to decode
    midi.write_bytes(b"MThd\x00\x00\x00\x06\x00\x00\x00\x01\x00\x60MTrk\x00\x00\x00\x04\x00\xff\x2f\x00")
    no_samples = tmp_path / "nosamples.wav"
    sf.write(str(no_samples), np.zeros(0), 22050)
    short = tmp_path / "short.wav"
    s = synth.click_track(np.array([0.2, 0.7]), 1.0)
    synth.write_wav(short, s.samples)
    return {"empty": (empty, "empty"), "silence": (silent, "silent"), "text": (text, "not audio"),
            "midi": (midi, "not audio"), "no samples": (no_samples, "no samples"),
            "too short": (short, "fewer than 4"), "missing": (tmp_path / "gone.flac", "no such file")}


@pytest.mark.parametrize("case", ["empty", "silence", "text", "midi", "no samples", "too short", "missing"])
def test_bad_audio_is_a_clear_error_and_exit_2(tmp_path, capsys, case):
    path, words = _bad_files(tmp_path)[case]
    with pytest.raises(AudioError, match=words) as e:
        analyse(path)
    assert str(path) in str(e.value)
    for argv in (["beats", str(path)], ["beats", str(path), "--json"], ["tempo", str(path)]):
        code = main(argv)
        out, err = capsys.readouterr()
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
        assert words in err and str(path) in err and "Traceback" not in err


def test_bad_meter_is_invalid_input(tmp_path):
    with pytest.raises(InvalidInput, match="beats_per_bar"):
        analyse(tmp_path / "x.wav", beats_per_bar=1)


def test_beats_command_table_and_json(analysed, tmp_path, capsys):
    truth = _song("click 120")
    path = synth.write_wav(tmp_path / "click.wav", truth.samples, truth.sample_rate)
    code = main(["beats", str(path), "--json"])
    out, _ = capsys.readouterr()
    doc = json.loads(out)
    song = analysed["click 120"][1]
    assert code == 0 and doc["command"] == "beats"
    np.testing.assert_allclose(doc["beats_s"], song.beats, rtol=0, atol=1e-12)
    assert doc["tempo_bpm"] == pytest.approx(120.0, rel=RTOL_TEMPO) and doc["beats_per_bar"] == 4
    fig = tmp_path / "beats.png"
    code = main(["beats", str(path), "-o", str(fig)])
    out, _ = capsys.readouterr()
    assert code == 0 and fig.stat().st_size > 10_000
    assert "mean tempo 120.00 bpm" in out and out.count("| bar") == len(song.downbeats)
    rows = [line.split() for line in out.splitlines()
            if line.strip()[:1].isdigit() and len(line.split()) >= 3]
    times = np.array([float(r[1]) for r in rows[-song.n_beats:]])
    np.testing.assert_allclose(times, song.beats, atol=5e-4)  # printed to the millisecond


def test_tempo_of_a_song_answers_per_section(tmp_path, capsys):
    # a song that changes tempo: 8 beats at 100 bpm, then 120 bpm
    first = synth.constant_beats(100, 5.3)
    beats = np.concatenate([first, first[-1] + 0.6 + 0.5 * np.arange(12)])
    s = synth.click_track(beats, beats[-1] + 0.8, seed=9)
    path = synth.write_wav(tmp_path / "change.wav", s.samples, s.sample_rate)
    code = main(["tempo", str(path), "--json", "--envelope", "none"])  # the paper's answer
    out, _ = capsys.readouterr()
    doc = json.loads(out)
    assert code == 0 and len(doc["sections"]) >= 2
    from quadopt.shows.library import what_at_tempo

    first_sec, last_sec = doc["sections"][0], doc["sections"][-1]
    assert first_sec["bpm"] == pytest.approx(100.0, rel=RTOL_TEMPO)
    assert last_sec["bpm"] == pytest.approx(120.0, rel=RTOL_TEMPO)
    for sec in (first_sec, last_sec):
        want = {a.name: a.max_size for a in what_at_tempo("fma2011", sec["answered_at_bpm"])}
        assert {a["name"]: a["max_size_m"] for a in sec["answers"]} == pytest.approx(want, rel=1e-12)
    # the side-to-side motion within the thrust bound of eq. (22), A W^2 <= sqrt(f_max^2 - g^2),
    # and smaller at the faster tempo
    side = [next(a for a in sec["answers"] if a["name"] == "side_to_side") for sec in (first_sec, last_sec)]
    for a in side:
        assert a["max_size_m"] * a["omega_rad_s"] ** 2 <= math.sqrt(24.0**2 - 9.81**2) * (1 + 1e-9)
    assert side[1]["max_size_m"] < side[0]["max_size_m"]
    code = main(["tempo", str(path), "--envelope", "none"])
    out, _ = capsys.readouterr()
    assert code == 0 and "section 0" in out and "side_to_side" in out and "certified" in out


def test_tempo_bpm_still_takes_a_number(capsys):
    code = main(["tempo", "-5"])
    _, err = capsys.readouterr()
    assert code == 2 and "beats per minute > 0" in err


def test_synthetic_ramp_beats_follow_the_integrated_tempo():
    # oracle: beat k is where the integral of bpm(t)/60 reaches k (trapezoid rule is exact: linear)
    beats = synth.ramp_beats(100, 130, 20.0, t_first=0.25)
    tau = beats - 0.25
    count = (100.0 * tau + 0.5 * (30.0 / 20.0) * tau**2) / 60.0
    np.testing.assert_allclose(count, np.arange(beats.size), atol=1e-9)
    assert beats.size == math.floor((100 * 20 + 0.5 * 30 * 20) / 60) + 1


def test_figure_of_a_song(analysed):
    from quadopt.plot import plot_song

    song = analysed["drums ramp 100-130"][1]
    fig = plot_song(song, title="ramp")
    top, bottom = fig.axes
    assert len(top.lines) == song.n_beats + len(song.downbeats)
    np.testing.assert_allclose(bottom.lines[0].get_ydata(), song.local_tempo)
    with pytest.raises(InvalidInput, match="SongAnalysis"):
        plot_song("song.wav")


def test_shipped_example_is_the_generated_song(tmp_path):
    shipped = Path(__file__).parent.parent / "problems" / synth.EXAMPLE_SONG
    truth = synth.example_song()
    rebuilt = synth.write_wav(tmp_path / "again.wav", truth.samples, truth.sample_rate)
    assert shipped.read_bytes() == rebuilt.read_bytes()  # made by numpy, no recording
    assert shipped.stat().st_size < 300_000
    song = analyse(shipped)
    assert np.all(np.abs(_nearest(truth.beats, song.beats)) <= ATOL_BEAT)
    assert song.n_beats == truth.beats.size
    np.testing.assert_allclose(song.local_tempo, truth.tempo_at(song.beats), rtol=RTOL_TEMPO)
    assert song.beats_per_bar == 4
    assert np.all(np.abs(_nearest(truth.downbeats, song.downbeats)) <= ATOL_BEAT)
