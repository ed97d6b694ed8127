"""Several drones: formation, phase and canon; every drone checked as a show is; the whole-show
verdict from its items; take-off and landing; the [[drones]] tables; the executor; the export."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from quadopt import Envelope, Vehicle, check
from quadopt.checking._envelope import FLOOR_CLEARANCE
from quadopt.cli import main
from quadopt.errors import ProblemFileError
from quadopt.problem import load_problem, loads_problem
from quadopt.shows import Choreography, Segment, run_show
from quadopt.shows.export import read_crazyflie_csv
from quadopt.shows.fleet import Drone, Fleet, merge_reports, run_fleet
from quadopt.shows.library import build
from quadopt.trajectories.piecewise import TRANSITION_ORDER

ROOT = Path(__file__).resolve().parents[1]
FMA = Vehicle.preset("fma2011")
#: Derivatives through snap agree across a join to this, relative to max(1, |x^(k)|) (the Hermite
#: solve in the unit variable loses a few digits to its condition number, as in test_choreography).
JOIN_RTOL = 1e-8
#: Margins of the same check computed two ways (m/s^2): identical grids give identical numbers.
MARGIN_ATOL = 1e-12
#: Derivatives of a degree-9 piece evaluated at its far end, where it should be at rest: the
#: Hermite solve's round-off (a few 1e-12 in m/s^k for beats of 0.5 s), far below anything physical.
REST_ATOL = 1e-9


def _circle_show(radius=0.5, bpm=120):
    seg = Segment(build("circle", omega=1.0, radius=radius, centre=(0, 0, 1.5)), 4, periods=2)
    return Choreography((seg,), bpm, transition_beats=0)


def test_a_drone_in_formation_flies_the_shared_show_moved_and_phase_shifted():
    c = _circle_show()
    d = Drone("b", c, position=(2.0, 1.0, 0.0), phase=math.pi)
    t = np.linspace(0.0, c.duration, 101)
    shared = c.trajectory().derivatives(t, 0)[0]
    moved = d.trajectory().derivatives(t, 0)[0]
    # half a turn ahead on a circle about its own centre: the point opposite, plus the offset
    np.testing.assert_allclose(moved - [2.0, 1.0, 0.0] - [0, 0, 1.5], -(shared - [0, 0, 1.5]),
                               atol=1e-12)


def test_an_offset_drone_starts_later_on_the_beat():
    c = _circle_show()
    d = Drone("late", c, offset_beats=3)
    assert d.items()[0].beat == 3
    assert d.trajectory().t0 == pytest.approx(3 * c.beat)


def test_each_drone_is_checked_as_a_show_and_the_merged_verdict_is_the_whole_show_check():
    p = load_problem(ROOT / "problems" / "show_three_primitives.toml")
    alone = run_show(p.show, p.vehicle)
    rep = run_fleet(Fleet((Drone("a", p.show), Drone("b", p.show, position=(3, 0, 0)))), p.vehicle)
    for r in rep.drones:
        assert len(r.items) == len(alone.items)
        for mine, theirs in zip(r.items, alone.items):
            assert mine.report.margin == pytest.approx(theirs.report.margin, abs=MARGIN_ATOL)
        for b, b0 in zip(r.show.bounds, alone.show.bounds):
            assert (b.quantity, b.bound) == (b0.quantity, b0.bound)
            assert b.margin == pytest.approx(b0.margin, abs=MARGIN_ATOL)
            assert b.time == pytest.approx(b0.time, abs=1e-9)
        assert r.feasible == alone.feasible
    # the same show 3 m to the side: 3 m apart throughout
    assert rep.separation.closest.distance == pytest.approx(3.0, abs=1e-9)


def test_merge_reports_keeps_a_violation_and_a_singularity():
    ok = check(build("side_to_side", omega=2.0, amplitude=0.2), FMA)
    bad = check(build("side_to_side", omega=9.0, amplitude=1.5), FMA)
    merged = merge_reports([ok, bad], 0.0, 1.0, FMA.name)
    assert not merged.feasible and merged.margin == bad.margin


def test_takeoff_and_landing_are_continuous_through_snap_and_at_rest_on_the_floor():
    c = _circle_show()
    d = Drone("d", c, position=(1.0, -1.0, 0.0), takeoff_beats=6, landing_beats=6, ground=0.05)
    items = d.items()
    assert [it.kind for it in items][0] == "take-off" and items[-1].kind == "landing"
    path = d.trajectory()
    start = path.derivatives(path.t0, TRANSITION_ORDER)[:, 0]
    end = path.derivatives(path.t_end, TRANSITION_ORDER)[:, 0]
    for state in (start, end):
        assert state[0, 2] == pytest.approx(0.05, abs=REST_ATOL)
        np.testing.assert_allclose(state[1:], 0.0, atol=REST_ATOL)  # at rest through snap
    # under the show's first and last points
    first, last = items[1].trajectory, items[-2].trajectory
    np.testing.assert_allclose(start[0, :2], first.derivatives(first.t0, 0)[0, 0, :2], atol=REST_ATOL)
    np.testing.assert_allclose(end[0, :2], last.derivatives(last.t_end, 0)[0, 0, :2], atol=REST_ATOL)
    for p, q in zip(path.pieces()[:-1], path.pieces()[1:]):
        left = p.derivatives(q.t0, TRANSITION_ORDER)[:, 0]
        right = q.derivatives(q.t0, TRANSITION_ORDER)[:, 0]
        assert np.all(np.abs(left - right) <= JOIN_RTOL * np.maximum(1.0, np.abs(left)))
    assert items[0].beats == 6 and items[1].beat == 6  # on the beat grid
    s = d.start()
    assert s.on_floor and s.position == pytest.approx((1.0 + 0.5, -1.0, 0.05))
    rep = run_fleet(Fleet((d,)), FMA)
    assert rep.feasible and {r.item.kind for r in rep.drones[0].items} >= {"take-off", "landing"}


def test_a_fleet_file_parses_and_errors_name_the_key(tmp_path):
    p = load_problem(ROOT / "problems" / "show_fleet_canon.toml")
    assert [d.name for d in p.fleet.drones] == ["cf1", "cf2", "cf3", "cf4"]
    assert p.fleet.drones[1].phase == pytest.approx(math.pi)
    base = (ROOT / "problems" / "show_fleet_canon.toml").read_text()
    with pytest.raises(ProblemFileError, match=r"drones\[1\]\.position"):
        loads_problem(base.replace("position = [1.5, 0, 0]", "position = [1.5, 0]"), "f.toml")
    with pytest.raises(ProblemFileError, match=r"drones\[0\]\.colour"):
        loads_problem(base.replace('name = "cf1"', 'name = "cf1"\ncolour = 1'), "f.toml")
    with pytest.raises(ProblemFileError, match=r"fleet\.takeoff_beats"):
        loads_problem(base.replace("takeoff_beats = 8", "takeoff_beats = 2.5"), "f.toml")
    with pytest.raises(ProblemFileError, match=r"fleet\.min_distance"):
        loads_problem(base.replace('name = "square"', 'name = "square"\nradii = 0.3\nmin_distance = 0.3'),
                      "f.toml")
    no_show = base[:base.index("[show]")] + base[base.index("[fleet]"):]
    with pytest.raises(ProblemFileError, match=r"drones\[0\]\.show"):
        loads_problem(no_show, "f.toml")


def test_cli_fleet_reports_starts_and_writes_one_file_per_drone_and_a_manifest(tmp_path, capsys):
    code = main(["show", str(ROOT / "problems" / "show_fleet_canon.toml"), "-o", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "SEPARATED" in out and "on the floor" in out
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert [d["name"] for d in manifest["drones"]] == ["cf1", "cf2", "cf3", "cf4"]
    fleet = load_problem(ROOT / "problems" / "show_fleet_canon.toml").fleet
    for d, entry in zip(fleet.drones, manifest["drones"]):
        flown = read_crazyflie_csv(tmp_path / entry["file"])
        assert flown.derivatives(0.0, 0)[0, 0] == pytest.approx(entry["start_position"], abs=1e-9)
        assert entry["start_position"] == pytest.approx(d.start().position)
        assert entry["flown_feasible"]


def test_cli_fleet_that_collides_exits_1_and_names_the_pair(tmp_path, capsys):
    text = (ROOT / "problems" / "show_fleet_canon.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("position = [1.5, 0, 0]", "position = [0.5, 0, 0.1]"))
    code = main(["show", str(bad), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1
    sep = doc["fleet"]["separation"]
    assert not sep["feasible"] and sep["closest"]["names"] == ["cf1", "cf2"]


def test_in_a_show_the_floor_is_always_a_limit():
    # a vertical circle about z = 0.4 m of radius 0.5 m dips 0.1 m below the floor
    seg = Segment(build("circle", omega=1.0, radius=0.5, centre=(0, 0, 0.4)), 4, periods=1)
    low = Choreography((seg,), 120, transition_beats=0)
    # turn the circle into the x-z plane: swap the y and z rows of its coefficients
    prim = seg.primitive
    vertical = dataclasses.replace(seg, primitive=type(prim)(prim.omega, prim.a0, prim.a[:, [0, 2, 1]],
                                                             prim.b[:, [0, 2, 1]]))
    low = dataclasses.replace(low, segments=(vertical,))
    rep = run_fleet(Fleet((Drone("low", low),)), FMA)
    assert not rep.feasible
    alt = next(m for m in rep.drones[0].show.envelope if m.quantity == "altitude")
    # lowest point z = 0.4 - 0.5; the floor while flying is FLOOR_CLEARANCE above the ground
    assert alt.value == pytest.approx(-0.1, abs=1e-9)
    assert alt.margin == pytest.approx(-0.1 - FLOOR_CLEARANCE, abs=1e-9)
    assert "altitude" in str(rep)


def test_a_fleet_envelope_names_the_binding_limit():
    c = _circle_show(radius=0.5)  # 0.5 m at omega = pi rad/s: 1.57 m/s
    d = Drone("d", c)  # no take-off: the fastest point is on the circle (a take-off may be faster)
    ok = run_fleet(Fleet((d,)), FMA, envelope=Envelope(horizontal_speed=1.6))
    bad = run_fleet(Fleet((d,)), FMA, envelope=Envelope(horizontal_speed=1.5))
    assert ok.feasible and not bad.feasible
    speed = next(m for m in bad.drones[0].show.envelope if m.quantity == "horizontal speed")
    assert speed.value == pytest.approx(0.5 * math.pi, rel=1e-9)
    assert "horizontal speed" in str(bad)


def test_a_fleet_file_as_flown_is_certified_within_the_envelope(tmp_path):
    from quadopt.shows.fleet import export_fleet

    d = Drone("d", _circle_show(radius=0.5))  # 1.57 m/s on the circle
    ok = run_fleet(Fleet((d,)), FMA, envelope=Envelope(horizontal_speed=1.6))
    m = export_fleet(ok, tmp_path / "a", envelope=Envelope(horizontal_speed=1.6))
    assert m["written"] and m["drones"][0]["flown_feasible"]
    # the same report exported within a limit the flown file breaks: its verdict as flown sees it
    m = export_fleet(ok, tmp_path / "b", envelope=Envelope(horizontal_speed=1.5))
    assert not m["written"] and not m["drones"][0]["flown_feasible"]
    assert m["uncertified"].startswith("as flown") and not (tmp_path / "b").exists()


def test_cli_an_uncertified_fleet_is_exported_only_with_force(tmp_path, capsys):
    # issue 14 item 9 for fleets: two drones 0.5 m apart collide; without --force nothing is written
    text = (ROOT / "problems" / "show_fleet_canon.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("position = [1.5, 0, 0]", "position = [0.5, 0, 0.1]"))
    out = tmp_path / "files"
    code = main(["show", str(bad), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert "not exported" in err and "separation INFEASIBLE" in err and "--force" in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]  # no scratch folder left either
    code = main(["show", str(bad), "-o", str(out), "--force"])
    assert code == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["written"] and "separation INFEASIBLE" in manifest["uncertified"]
    for entry in manifest["drones"]:
        text = (out / entry["file"]).read_text()
        assert "UNCERTIFIED" in text
        read_crazyflie_csv(out / entry["file"])  # the readers skip the comment line
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [e["file"] for e in manifest["drones"]] + ["manifest.json"])
