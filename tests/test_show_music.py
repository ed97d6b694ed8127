"""Shows on a song's grid: beats from the song, segments fitted to them (warped where the tempo
changes), drift and song beats reported, the checker on what is flown, and `music =` in show files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import quadopt as q
from quadopt.cli import main
from quadopt.errors import ProblemFileError
from quadopt.music import synth
from quadopt.physics.dynamics import nominal_inputs
from quadopt.problem import load_problem, loads_problem
from quadopt.shows import Choreography, Segment, run_show
from quadopt.shows._grid import STEADY_DRIFT, BeatGrid, fit_segment
from quadopt.shows.library import build
from quadopt.trajectories.warp import WarpedTrajectory

ROOT = Path(__file__).parent.parent
#: Two placements of one constant-tempo show (grid and bpm) give the same numbers to round-off of
#: beat times summed from 60 / bpm.
RTOL_SAME = 1e-9
#: The show's derivatives through snap agree on both sides of every join to this (relative to
#: max(1, |x^(k)|)), as a show's transitions promise (Hermite, order 4).
RTOL_JOIN = 1e-7
#: The issue's tolerance on a tempo: 1 %.
RTOL_TEMPO = 0.01


#: Flying height of the test shows: in a show the floor is always a limit (issue 15).
HEIGHT = (0.0, 0.0, 1.5)


def _segments():
    return (Segment(build("side_to_side", amplitude=0.5, omega=1.0, centre=HEIGHT), 4.0, periods=1,
                    name="sway"),
            Segment(build("circle", radius=0.5, omega=1.0, centre=HEIGHT), 4.0, beats=8, name="circle"))


def test_a_constant_grid_is_the_show_at_that_tempo():
    beats = synth.constant_beats(120, 20.0, t_first=0.75)
    on_grid = Choreography(_segments(), None, transition_beats=4, lead_in_beats=2,
                           grid=BeatGrid(beats, first_beat=3))
    plain = Choreography(_segments(), 120.0, transition_beats=4, lead_in_beats=2, t0=0.75)
    assert on_grid.bpm == pytest.approx(120.0, rel=RTOL_SAME)
    t = np.linspace(plain.t0, plain.t0 + plain.duration, 777)
    np.testing.assert_allclose(on_grid.trajectory().derivatives(t, 4), plain.trajectory().derivatives(t, 4),
                               rtol=RTOL_SAME, atol=RTOL_SAME)
    v = q.Vehicle.preset("fma2011")
    a, b = run_show(on_grid, v), run_show(plain, v)
    assert a.margin == pytest.approx(b.margin, abs=1e-9)
    seg = [it for it in on_grid.items() if it.kind == "segment"]
    assert [it.song_beat for it in seg] == [3 + 2, 3 + 2 + 4 + 4]
    assert all(it.drift < 1e-9 and not isinstance(it.trajectory, WarpedTrajectory) for it in seg)


def _ramp_show():
    beats = synth.ramp_beats(100, 130, 16.0, t_first=0.5)
    return Choreography(_segments(), None, transition_beats=4, lead_in_beats=2, lead_out_beats=2,
                        grid=BeatGrid(beats, source="ramp")), beats


def test_a_ramp_warps_each_segment_onto_the_songs_beats():
    chor, beats = _ramp_show()
    for it in (it for it in chor.items() if it.kind == "segment"):
        assert isinstance(it.trajectory, WarpedTrajectory)
        warp = it.trajectory.warp
        n, b0 = it.beats, it.beat
        beat_len = warp.duration / n
        # oracle: where the primitive's phase reaches beat j, found by root finding on the warp
        hits = [brentq(lambda t, j=j: warp(t)[0] - j * beat_len, warp.t0 - 1, warp.t0 + warp.duration + 1)
                for j in range(n + 1)]
        miss = np.abs(np.array(hits) - beats[b0:b0 + n + 1])
        assert miss[0] < 1e-9 and miss[-1] < 1e-9  # starts and ends on the song's beats
        assert np.max(miss) == pytest.approx(it.drift, rel=1e-3, abs=1e-6)
        assert it.drift < STEADY_DRIFT
        # the omega follows the song: omega phi'(t) is 2 pi (the song's tempo / 60) / beats_per_period
        mids = 0.5 * (beats[b0:b0 + n] + beats[b0 + 1:b0 + n + 1])
        song_bpm = 60.0 / np.diff(beats[b0:b0 + n + 1])
        _, rate = warp.derivatives(mids, 1)
        omega_flown = it.trajectory.base.omega * rate
        np.testing.assert_allclose(omega_flown, 2 * math.pi * song_bpm / 60 / 4.0, rtol=RTOL_TEMPO)
        lo, hi = it.tempo
        assert lo < hi and lo == pytest.approx(song_bpm.min(), rel=RTOL_TEMPO)


def test_a_ramp_show_is_smooth_through_snap_at_every_join():
    chor, _ = _ramp_show()
    path = chor.trajectory()
    for p, nxt in zip(path.pieces()[:-1], path.pieces()[1:]):
        left = p.derivatives(nxt.t0, 4)[:, 0]
        right = nxt.derivatives(nxt.t0, 4)[:, 0]
        assert np.all(np.abs(left - right) <= RTOL_JOIN * np.maximum(1.0, np.abs(left)))


def test_the_checker_certifies_what_is_flown_on_a_ramp():
    chor, _ = _ramp_show()
    v = q.Vehicle.preset("fma2011")
    report = run_show(chor, v)
    for r in report.items:
        it = r.item
        if it.kind != "segment":
            continue
        # brute force: the rotor forces of the warped path on a fine grid (the same physics)
        t = np.linspace(it.t0, it.t_end, 20001)
        forces = nominal_inputs(it.trajectory, v, t, it.yaw).motor_forces
        sampled = min(float(np.min(forces)) - v.f_min, v.f_max - float(np.max(forces)))
        assert r.report.motor_margin <= sampled + 1e-9  # certified: never above what is sampled
        assert r.report.motor_margin == pytest.approx(sampled, abs=1e-5)


def test_fit_segment_keeps_a_steady_song_unwarped_and_short_of_the_song_is_an_error():
    grid = BeatGrid(synth.constant_beats(100, 10.0))
    fit = fit_segment(grid, 0, 8)
    assert fit.warp is None and fit.bpm == pytest.approx(100.0, rel=1e-12)
    with pytest.raises(q.InvalidInput, match="show length"):
        Choreography(_segments(), None, transition_beats=4, grid=grid).items()


def test_shipped_show_on_the_song(capsys):
    path = ROOT / "problems" / "show_on_song.toml"
    problem = load_problem(path)
    grid = problem.show.grid
    truth = synth.example_song()
    assert grid.first_beat == 0 and np.max(np.abs(grid.times - truth.beats)) < 0.020
    code = main(["show", str(path), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["report"]["feasible"]
    segs = [it for it in doc["report"]["items"] if it["kind"] == "segment"]
    assert [s["song_beat"] for s in segs] == [2, 10]
    assert all(s["drift_s"] < STEADY_DRIFT for s in segs)
    assert all(s["tempo_bpm"][1] > s["tempo_bpm"][0] for s in segs)  # the song speeds up under both
    assert doc["report"]["music"]["max_drift_s"] == max(s["drift_s"] for s in segs)
    code = main(["show", str(path)])
    out = capsys.readouterr().out
    assert code == 0 and "song beat" in out and "drift" in out and "starts on its beat 0" in out


def test_figure_of_a_show_on_its_song(tmp_path, capsys):
    out = tmp_path / "song.png"
    code = main(["plot", str(ROOT / "problems" / "show_on_song.toml"), "-o", str(out)])
    capsys.readouterr()
    assert code == 0 and out.stat().st_size > 20_000


def _show_text(extra: str, song: str = "song.wav") -> str:
    return f"""
task = "show"
[vehicle]
preset = "fma2011"
[show]
music = "{song}"
{extra}
[[show.segments]]
beats_per_period = 4
beats = 4
[show.segments.primitive]
library = "side_to_side"
amplitude = 0.3
"""


@pytest.fixture()
def song_dir(tmp_path, monkeypatch):
    s = synth.click_track(synth.constant_beats(120, 6.0), 6.0)
    synth.write_wav(tmp_path / "song.wav", s.samples, s.sample_rate)
    (tmp_path / "noise.wav").write_text("not a song", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("extra,song,key,words", [
    ("bpm = 120", "song.wav", "show.bpm", "not both"),
    ("t0 = 1.0", "song.wav", "show.t0", "not with music"),
    ("offset = 100.0", "song.wav", "show.offset", "before the song's last beat"),
    ("offset = -1.0", "song.wav", "show.offset", ">= 0"),
    ("", "noise.wav", "show.music", "not audio"),
    ("", "gone.wav", "show.music", "no such file"),
])
def test_bad_music_in_a_show_file(song_dir, extra, song, key, words):
    with pytest.raises(ProblemFileError, match=words) as e:
        loads_problem(_show_text(extra, song), source=str(song_dir / "show.toml"))
    assert e.value.key == key


def test_offset_without_music_is_an_error():
    text = _show_text("offset = 1.0").replace('music = "song.wav"', "bpm = 120")
    with pytest.raises(ProblemFileError, match="only with music") as e:
        loads_problem(text)
    assert e.value.key == "show.offset"


def test_offset_starts_the_show_on_the_next_beat(song_dir):
    problem = loads_problem(_show_text("offset = 2.1"), source=str(song_dir / "show.toml"))
    grid = problem.show.grid
    song = grid.song
    assert grid.times[0] >= 2.1 - 1e-3 and song.beats[grid.first_beat - 1] < 2.1
    assert problem.show.t0 == grid.times[0]


def test_a_turning_segment_on_a_ramp_keeps_its_yaw_smooth():
    from quadopt.trajectories.fourier import FourierYaw
    from quadopt.trajectories.piecewise import yaw_jumps

    beats = synth.ramp_beats(100, 130, 16.0, t_first=0.5)
    turning = Segment(build("circle", radius=0.5, omega=1.0, centre=HEIGHT), 4.0, beats=8, name="turn",
                      yaw=FourierYaw(1.0, 0.0, [0.3], [0.1]))
    chor = Choreography((_segments()[0], turning), None, transition_beats=4, grid=BeatGrid(beats))
    assert np.all(yaw_jumps(chor.yaw_trajectory()) <= RTOL_JOIN)
    seg = next(it for it in chor.items() if it.name == "turn")
    assert isinstance(seg.trajectory, WarpedTrajectory) and seg.yaw.warp is seg.trajectory.warp
    report = run_show(chor, q.Vehicle.preset("fma2011"))
    t = np.linspace(seg.t0, seg.t_end, 20001)
    forces = nominal_inputs(seg.trajectory, report.vehicle, t, seg.yaw).motor_forces
    item = next(r for r in report.items if r.item.name == "turn")
    sampled = min(float(np.min(forces)) - report.vehicle.f_min, report.vehicle.f_max - float(np.max(forces)))
    assert item.report.motor_margin == pytest.approx(sampled, abs=1e-5)


def test_repair_on_a_song_is_rechecked_as_flown():
    # a sway too large at the song's tempo: repaired at the fastest tempo it is played at, then the
    # show (warp and all) is certified again; the verdict is the checker's on the flown path
    chor, _ = _ramp_show()
    too_big = build("side_to_side", amplitude=3.2, omega=1.0, centre=HEIGHT)
    big = chor.with_segments((chor.segments[0].with_primitive(too_big), chor.segments[1]))
    v = q.Vehicle.preset("fma2011")
    report = run_show(big, v, repair=True)
    assert report.original is not None and not report.original.feasible
    assert report.repairs and report.repairs[0].index == 0
    flown = report.choreography
    assert flown.grid is big.grid
    again = q.check(flown.trajectory(), v, flown.yaw_trajectory())
    assert again.feasible == report.feasible and again.margin == pytest.approx(report.margin, abs=1e-9)
    sway = next(r for r in report.items if r.item.name == "sway")
    assert sway.report.margin > -0.05  # repaired at the fastest tempo: close to the boundary, either side


def test_lengthened_transitions_span_the_songs_beats():
    from quadopt.shows import lengthen_transitions

    beats = synth.ramp_beats(100, 130, 16.0, t_first=0.5)
    chor = Choreography(_segments(), None, transition_beats=1, grid=BeatGrid(beats))
    v = q.Vehicle.preset("fma2011")
    longer, found = lengthen_transitions(chor, v)
    assert found[0] is not None and found[0] > 1
    it = next(i for i in longer.items() if i.kind == "transition")
    assert it.trajectory.duration == pytest.approx(beats[it.beat + it.beats] - beats[it.beat], abs=1e-12)
    assert q.check(it.trajectory, v, it.yaw).feasible


def test_a_drone_of_a_fleet_starts_on_the_songs_beat():
    from quadopt.shows.fleet import Drone

    beats = synth.ramp_beats(100, 130, 24.0, t_first=0.5)
    chor = Choreography(_segments(), None, transition_beats=4, grid=BeatGrid(beats, first_beat=0))
    drone = Drone("late", chor, position=(1.0, 0.0, 2.0), offset_beats=4, takeoff_beats=2, landing_beats=2)
    items = drone.items()
    take_off, first, landing = items[0], items[1], items[-1]
    assert take_off.t0 == pytest.approx(beats[4], abs=1e-12)       # take-off on the song's beat 4
    assert first.t0 == pytest.approx(beats[6], abs=1e-12)          # the show from beat 4 + 2
    assert first.song_beat == 6 and first.beat == 6
    end = items[-2].t_end
    k = int(np.argmin(np.abs(beats - end)))
    assert end == pytest.approx(beats[k], abs=1e-12)
    assert landing.t_end == pytest.approx(beats[k + 2], abs=1e-12)  # two of the song's beats
