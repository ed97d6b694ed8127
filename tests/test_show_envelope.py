"""A show repaired inside its safety envelope (issue 15): ``quadopt show FILE --repair`` with an
``[envelope]`` the intended show exceeds gives a show certified within it, as planned and as its
Crazyflie file flies it, and names the binding limit.

References: closed forms (the sway ``x = A cos(W t)`` has ``|x''| <= A W^2``, reached at its turning
points; a circle of radius r at W has ``|s''| = r W^2`` and speed ``r W`` throughout; 120 bpm at 4
beats per period is W = pi rad/s), and a dense sampling of the repaired show's and of the file's
read-back polynomials' acceleration and speed, independent of the checker's rows and proof.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from quadopt import Envelope
from quadopt.cli import main
from quadopt.shows import reserved_envelope, run_show
from quadopt.shows._show_repair import EXPORT_RESERVE, RESERVE_STEPS
from quadopt.shows.export import read_crazyflie_csv

#: The show: a sway and a circle at 120 bpm, each 0.8 m at W = pi: 0.8 pi^2 = 7.9 m/s^2 of
#: acceleration, the circle 0.8 pi = 2.5 m/s fast, against a 3 m/s^2, 2 m/s envelope.
SHOW = """task = "show"
[vehicle]
preset = "fma2011"
[show]
bpm = 120
transition_beats = 4
lead_in_beats = 4
lead_out_beats = 4
[[show.segments]]
name = "sway"
beats_per_period = 4
periods = 2
[show.segments.primitive]
library = "side_to_side"
amplitude = 0.8
direction = [1, 0, 0]
centre = [0, 0, 2]
[[show.segments]]
name = "circle"
beats_per_period = 4
beats = 8
[show.segments.primitive]
library = "circle"
radius = 0.8
centre = [0, 0, 2]
[envelope]
acceleration = 3.0
horizontal_speed = 2.0
"""
W = math.pi  # rad/s: 120 bpm, 4 beats per period
A_MAX, V_MAX = 3.0, 2.0
#: The shape-keeping repair reaches the reserved limit from inside: its scale search stops at 1e-10,
#: its envelope back-off starts at 1e-7 and its polish within 1e-8 of a limit (RepairSettings).
RTOL_REPAIR = 1e-6
#: Dense sampling: 1 kHz on a 2 s period misses a peak of cos by at most (pi / 1000)^2 / 2 ~ 5e-6
#: relative; the checker's extreme is certified, the sampled one lies below it by at most that.
RTOL_SAMPLED = 1e-5
DENSE_RATE = 1000.0  # Hz


def _dense(path, rate=DENSE_RATE):
    """(acceleration norm, horizontal speed, times) of ``path`` sampled at ``rate`` Hz."""
    t = np.arange(path.t0, path.t0 + path.duration, 1.0 / rate)
    d = path.derivatives(t, 2)
    return np.linalg.norm(d[2], axis=-1), np.linalg.norm(d[1][..., :2], axis=-1), t


def test_show_repair_inside_the_envelope_is_certified_as_planned_and_as_flown(tmp_path, capsys):
    f = tmp_path / "show.toml"
    f.write_text(SHOW)
    assert main(["show", str(f), "--json"]) == 1  # as written it breaks the envelope
    before = json.loads(capsys.readouterr().out)["report"]
    eb = before["show"]["envelope_binding"]
    assert eb["quantity"] == "acceleration" and eb["margin"] < 0
    sway = next(it for it in before["items"] if it["name"] == "sway")
    acc = next(m for m in sway["envelope"] if m["quantity"] == "acceleration")
    assert acc["value"] == pytest.approx(0.8 * W**2, rel=RTOL_SAMPLED)  # A W^2 of the intent

    out = tmp_path / "cf.csv"
    assert main(["show", str(f), "--repair", "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rep = doc["report"]
    assert rep["feasible"] and not rep["impossible"]
    # the binding limit is named: the acceleration, kept within its reserve
    eb = rep["show"]["envelope_binding"]
    assert (eb["quantity"], eb["bound"], eb["limit"]) == ("acceleration", "max", A_MAX)
    assert 0.0 <= eb["margin"] <= EXPORT_RESERVE * A_MAX * (1 + RTOL_REPAIR)
    # closed form: the sway keeps its figure at A W^2 = (1 - reserve) 3 m/s^2; its start is x = A
    a_sway = (1 - EXPORT_RESERVE) * A_MAX / W**2
    assert doc["start"]["position"][0] == pytest.approx(a_sway, rel=RTOL_REPAIR)
    scales = {r["segment"]: r["scale"] for r in rep["repairs"]}
    assert scales[0] == pytest.approx(a_sway / 0.8, rel=RTOL_REPAIR)
    assert scales[1] == pytest.approx(a_sway / 0.8, rel=RTOL_REPAIR)  # the circle alike: r W^2
    # the file as flown: certified within the envelope by the CLI, and the dense reference agrees
    flown_report = doc["export"]["report"]
    assert flown_report["feasible"] and doc["export"]["uncertified"] is None
    flown = read_crazyflie_csv(out, t0=doc["start"]["time"])
    acc, speed, t = _dense(flown)
    assert acc.max() <= A_MAX and speed.max() <= V_MAX
    fb = flown_report["envelope_binding"]
    assert fb["quantity"] == "acceleration" and fb["value"] <= A_MAX
    assert acc.max() == pytest.approx(fb["value"], rel=RTOL_SAMPLED)
    assert acc.max() <= fb["value"] * (1 + 1e-12)  # the certified extreme bounds every sample


def test_run_show_repairs_inside_a_speed_limit():
    """The API path: a circle too fast for a 1 m/s limit (2.5 m/s) is scaled to r W = (1 - reserve)
    m/s, the speed named as binding; its transitions and leads are certified within it too."""
    from quadopt.problem import loads_problem

    problem = loads_problem(SHOW.replace("acceleration = 3.0\nhorizontal_speed = 2.0",
                                         "horizontal_speed = 1.0"), "speed.toml")
    env = problem.envelope
    report = run_show(problem, repair=True, envelope=env)
    assert report.feasible and not report.impossible
    eb = report.show.envelope_binding
    assert (eb.quantity, eb.limit) == ("horizontal speed", 1.0)
    circle = report.choreography.segments[1].local_primitive(report.choreography.bpm)
    radius = float(np.abs(circle.a).max())
    # the repair's reserve: the fraction of the rotor band kept, by which each envelope limit was
    # narrowed too (the transition from the sway needs more room than the first round's 1 %)
    veh = problem.vehicle
    fraction = next(r for r in report.repairs if r.index == 1).reserve / (veh.f_max - veh.f_min)
    assert EXPORT_RESERVE <= fraction <= RESERVE_STEPS[-1]
    assert radius * W == pytest.approx((1 - fraction) * 1.0, rel=RTOL_REPAIR)
    _, speed, t = _dense(report.choreography.trajectory())
    assert speed.max() <= 1.0
    assert speed.max() == pytest.approx(eb.value, rel=RTOL_SAMPLED)
    assert all(r.feasible and r.report.envelope for r in report.items)


def test_reserved_envelope_narrows_motion_limits_and_places_the_position_limits():
    env = Envelope(horizontal_speed=2.0, climb_speed=1.0, acceleration=4.0, tilt=0.5, floor=0.1,
                   ceiling=3.0, arena=(-2, 2, -1, 1))
    r = reserved_envelope(env, 0.05, 0.001)
    assert (r.horizontal_speed, r.climb_speed, r.acceleration, r.tilt) == pytest.approx(
        (1.9, 0.95, 3.8, 0.475), rel=1e-15)
    assert r.descent_speed is None and r.body_rate is None
    assert (r.floor, r.ceiling) == pytest.approx((0.101, 2.999), rel=1e-15)
    assert r.arena == pytest.approx((-1.999, 1.999, -0.999, 0.999), rel=1e-15)
    assert reserved_envelope(None, 0.05) is None
    tight = reserved_envelope(Envelope(floor=1.0, ceiling=1.001), 0.0, 0.001)
    assert (tight.floor, tight.ceiling) == (1.0, 1.001)  # a narrowing that would empty it: as given
