"""The show workflow as a choreographer meets it (issue 14): problem files and API calls, their
output parsed. Each test is named after the item of the issue it covers."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

import quadopt as q
from quadopt.cli import main
from quadopt.errors import ProblemFileError
from quadopt.problem import loads_problem
from quadopt.shows import Choreography, RepairMode, ShowItemKind, character, character_change, run_show

#: Equal x and y amplitudes of a shape-kept circle: one common scale multiplies both, exactly up to
#: the last bit of the products (a relative 1e-12 is far below any visible difference).
RTOL_SHAPE = 1e-12
#: The --margin of the CLI test, m/s^2, and the checker's certification tolerance on a bound it
#: reports (its extrema are certified to 1e-9 m/s^2, the README's "what feasible means").
MARGIN = 0.05
CERT_ATOL = 1e-9
#: Aspect ratio above which a path is called a circle (quadopt.shows._character.LINE_ASPECT), and
#: below which it is a near-straight sway (7:1 or flatter).
ROUND = 0.9
FLAT = 0.15

CIRCLE_SHOW = """task = "show"
vehicle = "{vehicle}"
[show]
bpm = 120
transition_beats = 2
lead_in_beats = 4
lead_out_beats = 4
[[show.segments]]
name = "sway"
beats_per_period = 4
beats = 8
[show.segments.primitive]
library = "side_to_side"
amplitude = 0.3
centre = [0, 0, 2]
[[show.segments]]
name = "circle"
beats_per_period = 2          # one turn per 2 beats: omega = 2 pi rad/s
beats = 8
[show.segments.primitive]
library = "circle"
radius = 0.6
centre = [0, 0, 2]
[[show.segments]]
name = "hold"
beats = 4
[show.segments.primitive]
builder = "hover"
position = [0, 0, 2]
"""


def _circle_problem(vehicle: str):
    return loads_problem(CIRCLE_SHOW.format(vehicle=vehicle), f"circle_{vehicle}.toml")


# -- 1. a repair keeps the figure ------------------------------------------------------------------------
@pytest.mark.parametrize("vehicle", ["fma2011", "crazyflie2"])
def test_item1_repair_keeps_the_circle_a_circle_and_compares_with_the_free_repair(vehicle):
    problem = _circle_problem(vehicle)
    rep = run_show(problem, repair=True)
    assert rep.original is not None and not rep.original.feasible
    assert rep.feasible and all(r.feasible for r in rep.items), str(rep)  # certified, item by item
    (fix,) = [r for r in rep.repairs if r.index == 1]
    assert fix.mode == RepairMode.SHAPE and fix.character_change is None
    p = rep.choreography.segments[1].local_primitive(120)
    a, b = p.a[0], p.b[0]
    # still a circle: equal x/y amplitudes, 90 degrees apart, about the same centre, same tempo
    assert abs(a[0]) == pytest.approx(abs(b[1]), rel=RTOL_SHAPE) and a[0] < 0.6
    assert a[1] == 0 and a[2] == 0 and b[0] == 0 and b[2] == 0
    assert math.degrees(math.acos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))) == pytest.approx(90.0)
    np.testing.assert_array_equal(p.a0, [0, 0, 2])
    assert p.omega == pytest.approx(2 * math.pi, rel=RTOL_SHAPE)
    assert character(p).aspect > ROUND
    # the report compares it with the free RMS repair, which changes the figure
    assert fix.free is not None and fix.free.feasible and fix.free_character_change
    assert fix.free.distance <= fix.result.distance  # free is nearer in RMS, by construction
    text = str(rep)
    assert "kept its figure" in text and "the free RMS repair would move" in text
    # what the free repair makes of it: on fma2011 a near-straight sway (the 0.5 m line),
    # on crazyflie2 a 0.41 x 0.33 m-like ellipse; either way no longer round, and said so
    flat = character(fix.free.primitive).aspect
    assert flat < (FLAT if vehicle == "fma2011" else ROUND)
    assert fix.free_character_change.startswith("circle 1.2 m") and "became" in fix.free_character_change
    doc = rep.as_dict()
    assert doc["repairs"][0]["mode"] == "shape" and doc["repairs"][0]["free"]["character_change"]


def test_item1_free_repair_is_an_option_and_the_report_says_the_figure_changed():
    rep = run_show(_circle_problem("fma2011"), repair=True, mode="free")
    (fix,) = [r for r in rep.repairs if r.index == 1]
    assert fix.mode == RepairMode.FREE and rep.feasible
    assert fix.character_change and fix.character_change.startswith("circle 1.2 m")
    assert character(fix.result.primitive).aspect < FLAT  # the circle became a near-straight sway
    assert "figure: CHANGED" in str(rep)


def test_item1_character_names_what_changed():
    circ = q.circle(0.5, 2.0)
    assert character_change(circ, circ.scaled(0.3)) is None  # smaller is the same move
    reverse = q.FourierPrimitive(2.0, [0, 0, 0], [[0.5, 0, 0]], [[0, -0.5, 0]])
    assert "direction of travel reversed" in character_change(circ, reverse)
    assert "became a line" in character_change(circ, q.side_to_side(0.5, 2.0))
    turned = q.side_to_side(0.5, 2.0)
    along_y = q.FourierPrimitive(2.0, [0, 0, 0], [[0, 0.5, 0]], [[0, 0, 0]])
    assert "long axis turned by 90 degrees" in character_change(turned, along_y)


# -- 2. show repair works on the whole show; lengthen keeps the beats ------------------------------------
def test_item2_show_repair_certifies_every_item_or_says_what_is_impossible():
    rep = run_show(_circle_problem("fma2011"), repair=True, compare=False)
    kinds = {r.item.kind for r in rep.items}
    assert {ShowItemKind.LEAD_IN, ShowItemKind.LEAD_OUT, ShowItemKind.TRANSITION} <= kinds
    assert rep.feasible and not rep.impossible and all(r.feasible for r in rep.items)
    # a jump of 6 m in one beat, after a one-beat segment: no beat can be found for it
    text = """task = "show"
vehicle = "fma2011"
[show]
bpm = 120
transition_beats = 1
[[show.segments]]
name = "here"
beats = 1
[show.segments.primitive]
builder = "hover"
position = [0, 0, 2]
[[show.segments]]
name = "there"
beats = 4
[show.segments.primitive]
builder = "hover"
position = [6, 0, 2]
"""
    rep = run_show(loads_problem(text), repair=True, max_beats=4)
    assert not rep.feasible
    assert any(w.startswith("transition 0->1:") and "segment 0 has 1 beat(s)" in w
               for w in rep.impossible)
    assert "impossible: transition 0->1" in str(rep)
    # with the later segments allowed to move, two beats (1 s) are still too few for 6 m
    rep = run_show(loads_problem(text), repair=True, max_beats=2, keep_timing=False)
    assert any("no length up to 2 beats is certified" in w for w in rep.impossible), rep.impossible


def test_item2_lengthen_transitions_keeps_later_segments_on_their_beats():
    from quadopt.shows import lengthen_transitions

    show = _circle_problem("crazyflie2").show
    show = Choreography(show.segments[:1] + show.segments[2:], 120, transition_beats=1)
    before = {it.name: it.t0 for it in show.items() if it.kind == "segment"}
    assert not run_show(show, q.Vehicle.preset("fma2011")).feasible
    longer, beats = lengthen_transitions(show, q.Vehicle.preset("fma2011"), max_beats=8)
    after = {it.name: it.t0 for it in longer.items() if it.kind == "segment"}
    assert beats[0] is not None and beats[0] > 1
    assert after == before  # every segment starts on the beat it started on
    assert run_show(longer, q.Vehicle.preset("fma2011")).feasible


def test_item2_cli_lengthen_and_margin(tmp_path, capsys):
    f = tmp_path / "circle.toml"
    f.write_text(CIRCLE_SHOW.format(vehicle="crazyflie2").replace("transition_beats = 2",
                                                                   "transition_beats = 1"))
    assert main(["show", str(f), "--repair", "--margin", str(MARGIN), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)["report"]
    assert doc["feasible"] and doc["lengthened"] and not doc["impossible"]
    # --margin: every rotor force of every item stays 0.05 m/s^2 inside the vehicle's own limits
    cf = q.Vehicle.preset("crazyflie2")
    rotor = [b for it in doc["items"] for b in it["bounds"] if b["quantity"] != "thrust"]
    assert rotor and all(it["feasible"] for it in doc["items"])
    for b in rotor:
        if b["bound"] == "min":
            assert b["value"] >= cf.f_min + MARGIN - CERT_ATOL
        else:
            assert b["value"] <= cf.f_max - MARGIN + CERT_ATOL
    assert main(["show", str(f), "--lengthen-transitions", "--max-beats", "0"]) == 2
    assert "max_beats" in capsys.readouterr().err


# -- 3. hover for N beats ----------------------------------------------------------------------------------
def test_item3_hover_builder_holds_a_point_for_n_beats():
    show = _circle_problem("fma2011").show
    hold = [it for it in show.items() if it.name == "hold"][0]
    assert hold.beats == 4 and hold.trajectory.duration == pytest.approx(2.0)  # 4 beats at 120 bpm
    t = np.linspace(hold.t0, hold.t_end, 9)
    d = hold.trajectory.derivatives(t, 4)
    np.testing.assert_array_equal(d[0], np.tile([0.0, 0.0, 2.0], (9, 1)))
    assert np.all(d[1:] == 0)
    with pytest.raises(ProblemFileError, match=r"segments\[2\]\.primitive\.duration: not in a show"):
        loads_problem(CIRCLE_SHOW.format(vehicle="fma2011").replace('position = [0, 0, 2]\n',
                                                                     'position = [0, 0, 2]\nduration = 2\n'))


# -- 4. every number in a show file is checked as a number -------------------------------------------------
@pytest.mark.parametrize("old, new, path", [
    ("bpm = 120", 'bpm = "120"', "show.bpm"),
    ("lead_in_beats = 4", 'lead_in_beats = "4"', "show.lead_in_beats"),
    ("transition_beats = 2", 'transition_beats = ["2", 2]', r"show.transition_beats\[0\]"),
    ("beats = 8\n[show.segments.primitive]\nlibrary = \"side",
     "beats = \"8\"\n[show.segments.primitive]\nlibrary = \"side", r"show.segments\[0\].beats"),
    ("amplitude = 0.3", 'amplitude = "0.3"', r"show.segments\[0\].primitive.amplitude"),
    ("centre = [0, 0, 2]\n[[show.segments]]\nname = \"circle\"",
     "centre = [0, \"0\", 2]\n[[show.segments]]\nname = \"circle\"",
     r"show.segments\[0\].primitive.centre\[1\]"),
    ("beats_per_period = 2 ", 'beats_per_period = "2" ', r"show.segments\[1\].beats_per_period"),
    ("bpm = 120", "bpm = 120\nyaw = true", "show.yaw"),
])
def test_item4_strings_and_booleans_are_rejected_naming_the_key(old, new, path):
    text = CIRCLE_SHOW.format(vehicle="fma2011")
    assert old in text
    with pytest.raises(ProblemFileError, match=rf"{path}: expected a number"):
        loads_problem(text.replace(old, new, 1))


# -- 6. figures and CSV speak music ----------------------------------------------------------------------
def test_item6_show_plot_has_a_beat_axis_labelled_limits_and_leads():
    import matplotlib

    matplotlib.use("Agg")
    from quadopt.plot.show import plot_show

    text = CIRCLE_SHOW.format(vehicle="crazyflie2").replace("radius = 0.6", "radius = 0.2")
    problem = loads_problem(text)
    ax = plot_show(problem.show, problem.vehicle)
    ax.figure.savefig(io.BytesIO(), format="png")  # lay the figure out as a file would
    beat_axes = [c for c in ax.child_axes if "beat" in c.get_xlabel()]
    assert len(beat_axes) == 1
    top = beat_axes[0]
    for beat in (0, 4, 17, problem.show.n_beats):  # beat b sits over t = b * 0.5 s (120 bpm)
        x_top = top.transData.transform((beat, 0))[0]
        x_time = ax.transData.transform((beat * 0.5, 0))[0]
        assert x_top == pytest.approx(x_time, abs=1e-6)
    texts = [t.get_text() for t in ax.texts]
    assert any(t.startswith("f_max = ") for t in texts) and any(t.startswith("f_min = ") for t in texts)
    assert "lead-in" in texts and "lead-out" in texts
    shaded = {p.get_label() for p in ax.patches}
    assert {"lead-in", "lead-out", "transition"} <= shaded


def test_item6_sampled_csv_has_units_beats_and_items(tmp_path):
    from quadopt.shows.export import SAMPLE_HEADER, write_samples_csv

    problem = _circle_problem("crazyflie2")
    path = write_samples_csv(problem.show, problem.vehicle, tmp_path / "s.csv", rate=10.0)
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0].keys()) == SAMPLE_HEADER
    assert "t [s]" in SAMPLE_HEADER and "x [m]" in SAMPLE_HEADER and "f1 [m/s^2]" in SAMPLE_HEADER
    beat = np.array([float(r["beat"]) for r in rows])
    t = np.array([float(r["t [s]"]) for r in rows])
    np.testing.assert_allclose(beat, t / 0.5)  # 120 bpm: half a second per beat
    at = {r["item"] for r in rows if 2.0 <= float(r["beat"]) < 3.0}
    assert at == {"lead-in"}
    assert {r["item"] for r in rows if 6.0 <= float(r["beat"]) < 11.0} == {"sway"}
    assert rows[-1]["item"] == "lead-out"


# -- 9. an uncertified show is exported only with --force, and then says so -----------------------------
def test_item9_uncertified_export_needs_force_and_is_marked(tmp_path, capsys):
    f = tmp_path / "circle.toml"
    f.write_text(CIRCLE_SHOW.format(vehicle="fma2011"))
    out = tmp_path / "cf.csv"
    assert main(["show", str(f), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert not out.exists() and "not exported" in err and "--force" in err
    assert main(["show", str(f), "-o", str(out), "--force"]) == 1
    lines = out.read_text().splitlines()
    assert lines[0].lower().startswith("duration,x^0") and lines[1].startswith("# UNCERTIFIED")
    # the readers skip the note: quadopt's, and numpy's loadtxt as Crazyswarm calls it
    from quadopt.shows.export import read_crazyflie_csv

    back = read_crazyflie_csv(out)
    data = np.loadtxt(out, delimiter=",", skiprows=1, usecols=range(33), ndmin=2)
    assert len(back) == data.shape[0] and np.sum(data[:, 0]) == pytest.approx(back.duration)


@pytest.mark.parametrize("vehicle", ["crazyflie2", "fma2011"])
def test_item9_a_repaired_show_exports_without_force(vehicle, tmp_path, capsys):
    # no dead end: the repaired show keeps room for the fit, so the file read back is certified too.
    # On the stock preset (72 ms motors, heading yaw): with only the first round's export reserve the
    # degree-7 fit put the circle's motor command 0.0021 m/s^2 over its limit (t = 9.508 s), and on
    # fma2011 rotor 2 0.061 m/s^2 below f_min (t = 9.333 s), so the repair now certifies the show as
    # its export flies it and adds reserve where that fails.
    f = tmp_path / "circle.toml"
    f.write_text(CIRCLE_SHOW.format(vehicle=vehicle))
    out = tmp_path / "cf.csv"
    assert main(["show", str(f), "--repair", "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["report"]["feasible"] and doc["export"]["written"] and doc["export"]["report"]["feasible"]
    assert "UNCERTIFIED" not in out.read_text()


def test_item9_the_first_reserve_alone_leaves_the_export_infeasible_on_the_stock_crazyflie(tmp_path):
    # why the repair certifies the export as flown: without that (fit_tolerance=None) the circle
    # show repaired with the first round's reserve is certified as planned, but its degree-7 fit
    # breaks a motor command (the command rows need the 5th derivative, where the fit errs most)
    from quadopt.shows.export import export_crazyflie

    problem = _circle_problem("crazyflie2")
    assert problem.vehicle.tau > 0 and problem.vehicle.yaw_convention == "heading"  # the stock preset
    plain = run_show(problem, repair=True, compare=False, fit_tolerance=None)
    assert plain.feasible and not plain.impossible
    out = tmp_path / "plain.csv"
    exp = export_crazyflie(plain.choreography, out, plain.vehicle)
    assert not exp.written and not out.exists()
    assert exp.report.force_margin > 0 > exp.report.command_margin  # only a command fails
    assert exp.report.binding.kind == "command"


def test_item9_the_export_reserve_is_sized_from_the_measured_fit_error(tmp_path, monkeypatch):
    # issue 15: where only the export as flown fails, the next reserve is sized from the deficit the
    # fit caused (the circle's motor command 0.00093 m/s^2 over its limit as flown) instead of the
    # next fixed step (2 % of the band): it keeps more of the figure, and its export is certified
    from quadopt.shows import _show_repair
    from quadopt.shows.export import export_crazyflie

    problem = _circle_problem("crazyflie2")
    band = problem.vehicle.f_max - problem.vehicle.f_min
    sized = run_show(problem, repair=True, compare=False)
    assert sized.feasible and not sized.impossible
    out = export_crazyflie(sized.choreography, tmp_path / "sized.csv", sized.vehicle)
    assert out.written and out.report.feasible  # the export it was sized for is certified
    circle = next(r for r in sized.repairs if r.index == 1)
    assert _show_repair.EXPORT_RESERVE < circle.reserve / band < _show_repair.RESERVE_STEPS[0]
    # the reference: the fixed steps alone (no sized round), as before: a larger cut of the circle
    monkeypatch.setattr(_show_repair, "MAX_SIZED_ROUNDS", 0)
    fixed = run_show(problem, repair=True, compare=False)
    assert fixed.feasible and next(r for r in fixed.repairs if r.index == 1).reserve / band == pytest.approx(
        _show_repair.RESERVE_STEPS[0], rel=1e-12)
    bpm = problem.show.bpm
    radius = [float(np.abs(c.choreography.segments[1].local_primitive(bpm).a).max()) for c in (sized, fixed)]
    assert radius[0] > radius[1]


def test_item9_the_sized_reserve_follows_the_measured_deficit_and_its_rate():
    from types import SimpleNamespace as NS

    from quadopt.shows._show_repair import FIT_DEFICIT_SLACK, MAX_SIZED_ROUNDS, RESERVE_STEPS, _next_reserve

    band = 5.0

    def failing(margin, envelope=(), singular=None):
        return [NS(report=NS(margin=margin, envelope=envelope, singular=singular))]

    history = []
    # first round: a rotor row 0.01 m/s^2 short as flown; a unit of reserve is taken to win a unit
    r1 = _next_reserve(0.01, failing(-0.01), band, history)
    assert r1 == pytest.approx(0.01 + FIT_DEFICIT_SLACK * 0.01 / band, rel=1e-12)
    # second: half the added reserve showed up (a command row): the secant rate is 0.5
    d1 = 0.01 / band - 0.5 * (r1 - 0.01)
    r2 = _next_reserve(r1, failing(-d1 * band), band, history)
    assert r2 == pytest.approx(r1 + FIT_DEFICIT_SLACK * d1 / 0.5, rel=1e-9)
    # an envelope motion limit 0.5 % past, relative to itself, sizes it too; a floor does not
    env = (NS(quantity="acceleration", relative=-0.005), NS(quantity="altitude", relative=-0.5))
    assert _next_reserve(0.01, failing(0.1, env), band, []) == pytest.approx(0.01 + FIT_DEFICIT_SLACK * 0.005)
    # the fixed steps: items failing as planned, a singular item, a size past the next step, or
    # the sized rounds used up
    assert _next_reserve(0.01, None, band, []) == RESERVE_STEPS[0]
    assert _next_reserve(0.01, failing(-0.01, singular="thrust zero"), band, []) == RESERVE_STEPS[0]
    assert _next_reserve(0.01, failing(-1.0), band, []) == RESERVE_STEPS[0]
    assert _next_reserve(0.01, failing(-0.01), band, [(0.0, 1.0)] * MAX_SIZED_ROUNDS) == RESERVE_STEPS[0]


def test_item9_a_repaired_shipped_show_exports_on_the_stock_crazyflie(tmp_path, capsys):
    # a second shipped show, on the stock preset: problems/show_three_primitives.toml (written for
    # fma2011) at 160 bpm, where its circle needs a repair on the Crazyflie
    from quadopt.shows.export import flown_yaw, read_crazyflie_csv

    root = Path(__file__).resolve().parents[1]
    text = (root / "problems" / "show_three_primitives.toml").read_text()
    assert 'preset = "fma2011"' in text and "bpm = 120" in text
    f = tmp_path / "three.toml"
    f.write_text(text.replace('preset = "fma2011"', 'preset = "crazyflie2"')
                 .replace("bpm = 120", "bpm = 160"))
    out = tmp_path / "three.csv"
    assert main(["show", str(f), "--repair", "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert not doc["report"]["original"]["feasible"] and doc["report"]["repairs"]  # it needed a repair
    assert doc["report"]["feasible"] and not doc["report"]["impossible"]
    assert doc["export"]["written"] and doc["export"]["report"]["feasible"]
    assert "UNCERTIFIED" not in out.read_text()
    # the file itself, read back independently of the export, is certified on the stock preset
    flown = read_crazyflie_csv(out)
    assert q.check(flown, q.Vehicle.preset("crazyflie2"), flown_yaw(flown)).feasible


def test_item9_a_certified_show_exports_without_force(tmp_path, capsys):
    f = tmp_path / "small.toml"
    f.write_text(CIRCLE_SHOW.format(vehicle="crazyflie2").replace("radius = 0.6", "radius = 0.2"))
    out = tmp_path / "cf.csv"
    assert main(["show", str(f), "-o", str(out)]) == 0
    assert "UNCERTIFIED" not in out.read_text()
    assert Path(out).exists()


# -- 7. the library is visible ---------------------------------------------------------------------------
def test_item7_quadopt_library_lists_every_named_primitive_with_units(capsys):
    from quadopt.trajectories import BUILDERS

    assert main(["library", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    listed = {p["name"]: p for p in doc["primitives"]}
    assert set(listed) == set(BUILDERS) and "hover" in listed
    params = {p["name"]: p for p in listed["circle"]["parameters"]}
    assert params["radius"]["unit"] == "m" and params["radius"]["required"]
    assert params["omega"]["unit"] == "rad/s" and params["centre"]["default"] == [0.0, 0.0, 0.0]
    assert listed["circle"]["size"] == "radius" and listed["hover"]["size"] is None
    assert main(["library"]) == 0
    text = capsys.readouterr().out
    assert "circle" in text and "radius" in text and "rad/s" in text


def test_item7_quadopt_library_at_a_tempo_gives_certified_sizes(capsys):
    from quadopt.shows import library

    assert main(["library", "--bpm", "120", "--vehicle", "crazyflie2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    cf = q.Vehicle.preset("crazyflie2")
    env = q.Envelope.preset("crazyflie2").merged(q.Envelope.show_defaults()).motion()
    assert doc["envelope"]["acceleration"] == 4.0
    sized = [p for p in doc["primitives"] if p["size"] is not None]
    assert sized and all("max_size" in p for p in sized)
    for p in sized:
        at = library.build(p["name"], **{p["size"]: p["max_size"]}, bpm=120, beats_per_period=4)
        assert at.omega == pytest.approx(p["omega_rad_s"]) == pytest.approx(math.pi)
        assert q.check(at, cf).feasible  # the size it lists is certified at that tempo
        # and inside the show envelope, the default of `library --bpm` as of `tempo`
        assert q.check(at, cf, envelope=env).feasible


def test_item7_library_needs_no_dummy_omega_in_a_segment():
    from quadopt.shows import library

    seg = library.segment("circle", radius=0.5, centre=(0, 0, 2), beats_per_period=4, beats=8)
    show = Choreography((seg, library.segment("hover", position=(0.5, 0, 2), beats=4)), 120,
                        transition_beats=2)
    p = show.segments[0].local_primitive(show.bpm)
    assert p.omega == pytest.approx(math.pi) and seg.name == "circle"
    np.testing.assert_allclose(p.a[0], [0.5, 0, 0])
    assert library.build("circle", radius=0.5, bpm=120, beats_per_period=4).omega == pytest.approx(math.pi)
    with pytest.raises(q.InvalidInput, match="no omega"):
        library.segment("circle", radius=0.5, omega=3.0, beats=8)


# -- 8. interop with Crazyswarm ----------------------------------------------------------------------------
def _horner(c: np.ndarray, tau: float) -> float:
    """The polynomial of a Crazyswarm row (ascending powers) at local time tau, by Horner's rule."""
    x = 0.0
    for coefficient in c[::-1]:
        x = x * tau + coefficient
    return x


def test_item8_reads_crazyswarm_style_files(tmp_path):
    from quadopt.shows.export import read_crazyflie_csv

    rng = np.random.default_rng(8)
    rows = np.hstack([[[1.05], [0.7]], rng.normal(size=(2, 32)) * 0.1])
    header = "duration," + ",".join(f"{a}^{j}" for a in ("x", "y", "z", "yaw") for j in range(8))
    body = "".join(",".join(f"{v:.6f}" for v in r) + ",\n" for r in rows)
    for head in (header + ",", "# " + header):  # Crazyswarm's figure8.csv; numpy savetxt(header=)
        f = tmp_path / "figure8.csv"
        f.write_text(head + "\n" + body)
        back = read_crazyflie_csv(f)
        assert len(back) == 2 and back.duration == pytest.approx(1.75)
        for piece, row in zip(back.pieces(), np.round(rows, 6)):
            tau = 0.3
            x = piece.derivatives(piece.t0 + tau, 0)[0, 0]
            assert x == pytest.approx([_horner(row[1 + 8 * k: 9 + 8 * k], tau) for k in range(3)])
            assert piece.yaw_derivatives(piece.t0 + tau, 0)[0, 0] == pytest.approx(_horner(row[25:33], tau))


def test_item8_one_piece_show_is_readable_by_crazyswarms_loader(tmp_path):
    from quadopt.shows.export import export_crazyflie
    from quadopt.trajectories import PiecewiseTrajectory, PolynomialPiece

    c = np.zeros((6, 3))
    c[:, 0] = [0.1, 0.2, -0.3, 0.05, 0.01, -0.002]
    c[0, 2] = 1.5
    source = PiecewiseTrajectory((PolynomialPiece(c, 0.0, 3.0),))  # fits in one degree-7 piece
    out = export_crazyflie(source, tmp_path / "one.csv", yaw=0.3)
    assert out.n_pieces == 1 and out.written
    # Crazyswarm's (v1) uav_trajectory.loadcsv: np.loadtxt without ndmin, then one row per piece
    data = np.loadtxt(tmp_path / "one.csv", delimiter=",", skiprows=1, usecols=range(33))
    assert data.ndim == 2 and np.sum(data[:, 0]) == pytest.approx(3.0)
    t, start = 0.0, []
    for row in data:
        start.append(t)
        t += row[0]
    for tt in np.linspace(0.0, 3.0, 13):
        k = max(i for i, s in enumerate(start) if s <= tt + 1e-12)
        row, tau = data[k], tt - start[k]
        flown = [_horner(row[1 + 8 * a: 9 + 8 * a], tau) for a in range(3)]
        np.testing.assert_allclose(flown, source.derivatives(tt, 0)[0, 0], atol=1e-9)
        assert _horner(row[25:33], tau) == pytest.approx(0.3)
