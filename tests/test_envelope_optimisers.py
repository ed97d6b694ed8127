"""The safety envelope in the optimisers (issue 15, item 1): max_amplitude, trace_boundary,
feasibility_map, repair and the tempo answers give the largest motion inside the rotor limits AND
the envelope, certified by ``check(..., envelope=...)``, and name the binding limit.

References: closed forms (side-to-side ``x = A cos(W t)``: speed ``A W``, acceleration ``A W^2``,
tilt ``atan(A W^2 / g)``, eqs. 19, 25); a dense brute force of the tilt from the path's own
acceleration (``cos(tilt) = (z'' + g) / |s'' + g e3|``, eq. 17, independent of the rigid-body
jets); the checker on both sides of every answer; numbers recorded on main before the envelope
entered the optimisers (the envelope-free paths must not move by a bit).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import quadopt as q
from quadopt import Envelope, check
from quadopt.optimisation import parseval_distance
from quadopt.physics.vehicle import G
from quadopt.trajectories.builders import figure_eight, vertical_bounce

FMA = "fma2011"
#: max_amplitude's certificate: the checker accepts A and rejects A (1 + 1e-6)
#: (BoundarySettings.rtol_certify), so the answer lies within this of the true boundary, below it.
RTOL_CERTIFY = 1e-6
#: Brute force of the tilt on 400001 samples of one period: the sampled peak misses the true one
#: by at most (pi / 400000)^2 / 2 of its curvature scale, ~3e-11; the bisection stops at 1e-10.
RTOL_BRUTE = 1e-8


def _accepts(prim, envelope, vehicle=FMA) -> bool:
    return check(prim, vehicle, envelope=envelope).feasible


# -- max_amplitude: both sides of an envelope-bound boundary --------------------------------------
@pytest.mark.parametrize("omega", [2.0, 4.0])
def test_a_speed_limit_bounds_side_to_side_at_a_w_equal_v_max(omega):
    shape = q.side_to_side(1.0, omega)
    env = Envelope(horizontal_speed=1.0)
    a = q.max_amplitude(shape, FMA, envelope=env)
    exact = 1.0 / omega  # A W = v_max
    assert exact * (1 - RTOL_CERTIFY) <= a <= exact
    assert a < q.max_amplitude(shape, FMA)  # the rotors alone allow more
    assert _accepts(shape.scaled(a), env)
    assert not _accepts(shape.scaled(exact * (1 + 2 * RTOL_CERTIFY)), env)
    rep = check(shape.scaled(a), FMA, envelope=env)
    assert q.checking.binding_limit(rep) == "envelope: horizontal speed max 1"


def test_a_tilt_limit_bounds_side_to_side_at_its_closed_form():
    shape, lim = q.side_to_side(1.0, 5.0), 0.3
    a = q.max_amplitude(shape, FMA, envelope=Envelope(tilt=lim))
    exact = G * math.tan(lim) / 25.0  # tan(tilt) = A W^2 / g (eq. 25)
    assert exact * (1 - RTOL_CERTIFY) <= a <= exact


def _brute_tilt_amplitude(shape, lim: float) -> float:
    """Largest A with max tilt <= lim on a dense grid: bisection on the path's own acceleration."""
    t = shape.t0 + np.linspace(0.0, shape.duration, 400_001)
    acc = shape.derivatives(t, 2)[2]  # unit amplitude; s'' is linear in A

    def tilt(amp: float) -> float:
        a = amp * acc + np.array([0.0, 0.0, G])
        return float(np.max(np.arccos(np.clip(a[:, 2] / np.linalg.norm(a, axis=1), -1, 1))))

    lo, hi = 0.0, 10.0
    while hi - lo > 1e-10 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if tilt(mid) <= lim else (lo, mid)
    return lo


def test_a_tilt_limit_on_a_figure_eight_against_a_brute_force():
    # the figure eight's acceleration turns in its plane: no closed form for its largest tilt
    shape = figure_eight(1.0, 3.0, normal=(0.0, 0.6, 0.8))
    env = Envelope(tilt=0.4)
    a = q.max_amplitude(shape, FMA, envelope=env)
    brute = _brute_tilt_amplitude(shape, 0.4)
    assert a == pytest.approx(brute, rel=RTOL_BRUTE + RTOL_CERTIFY)
    assert a <= brute * (1 + RTOL_BRUTE)
    assert not _accepts(shape.scaled(brute * (1 + 1e-5)), env)


def test_the_rotors_bind_where_the_envelope_is_loose():
    shape = q.side_to_side(1.0, 8.0)
    loose = Envelope(horizontal_speed=50.0)
    a = q.max_amplitude(shape, FMA, envelope=loose)
    # the same certified boundary (the NLP carries other rows, so its last bits may differ)
    assert a == pytest.approx(q.max_amplitude(shape, FMA), rel=RTOL_CERTIFY)
    assert q.checking.binding_limit(check(shape.scaled(a), FMA, envelope=loose)).startswith("rotor force")


def test_a_floor_applies_where_the_shape_is_and_refuses_a_shape_below_it():
    env = Envelope(floor=1.0)
    bounce = vertical_bounce(1.0, 3.0, centre=(0.0, 0.0, 1.5))
    a = q.max_amplitude(bounce, FMA, envelope=env)
    assert 0.5 * (1 - RTOL_CERTIFY) <= a <= 0.5  # z = 1.5 - A >= 1
    with pytest.raises(q.errors.InvalidInput, match="altitude"):
        q.max_amplitude(vertical_bounce(1.0, 3.0), FMA, envelope=env)  # centred at z = 0


# -- boundaries and maps ----------------------------------------------------------------------------
def test_a_boundary_under_a_speed_limit_is_the_smaller_of_both_and_names_it():
    shape = q.side_to_side(1.0, 4.0)
    omegas = np.array([2.0, 4.0, 8.0, 10.0])
    env = Envelope(horizontal_speed=2.0)
    b = q.trace_boundary(shape, FMA, omegas, envelope=env)
    free = q.trace_boundary(shape, FMA, omegas)
    want = np.minimum(2.0 / omegas, free.motor_limit)
    assert np.all(b.motor_limit <= want * (1 + 1e-12))
    assert np.all(b.motor_limit >= want * (1 - 2 * RTOL_CERTIFY))
    assert np.array_equal(b.thrust_limit, free.thrust_limit)  # eq. (18) alone
    speed = 2.0 / omegas < free.motor_limit
    assert all(s.startswith("envelope: horizontal speed") for s in np.array(b.binding)[speed])
    assert all(s.startswith("rotor force") for s in np.array(b.binding)[~speed])
    for w, a in zip(omegas, b.motor_limit):  # every point certified, with the envelope
        prim = shape.with_omega(float(w))
        assert _accepts(prim.scaled(a), env)
        assert not _accepts(prim.scaled(a * (1 + 2 * RTOL_CERTIFY)), env)


def test_a_map_under_an_envelope_is_what_check_with_it_says():
    shape = q.side_to_side(1.0, 4.0)
    amps, omegas = np.linspace(0.05, 1.0, 9), np.array([2.0, 4.0, 6.0])
    env = Envelope(horizontal_speed=1.5, tilt=0.5)
    m = q.feasibility_map(shape, FMA, amps, omegas, envelope=env)
    for i, a in enumerate(amps):
        for j, w in enumerate(omegas):
            rep = check(shape.with_omega(float(w)).scaled(float(a)), FMA, envelope=env)
            assert m[i, j] == (2 if not rep.thrust_feasible else 0 if rep.feasible else 1)
    assert np.any(m == 1) and np.any(m == 0)


# -- the envelope-free answers have not moved by a bit (recorded on main 84577e0, without the envelope) --
def test_envelope_free_answers_are_unchanged_to_the_bit():
    s2s, circ = q.side_to_side(1.0, 4.0), q.circle(1.0, 4.0)
    assert q.max_amplitude(s2s, FMA, omega=8.0) == 0.3051320059847097
    assert q.max_amplitude(circ, FMA, omega=6.0) == 0.20196627182236568
    b = q.trace_boundary(circ, FMA, [3.0, 6.0, 9.0])
    assert b.motor_limit.tolist() == [1.4320991973283679, 0.20196627095940164, 0.0518715076793576]
    assert b.thrust_limit.tolist() == [2.4337226174117177, 0.6084306543529294, 0.27041362415685755]
    m = q.feasibility_map(s2s, FMA, np.linspace(0.05, 1.5, 12), [3.0, 6.0, 9.0, 12.0])
    assert m[:, 1].tolist() == [0] * 5 + [2] * 7 and m[:, 3].tolist() == [0] + [2] * 11
    # re-recorded when the proof's refinement changed (1aa3614: split cells enclose their own
    # bounds): the points it evaluates moved, and with them the repair's last bit; and again when
    # the proof loop was compiled (it sums the Fourier series itself, not through BLAS: the rows'
    # last bits at the located times move, and the repair's distance by 1.1e-15)
    assert q.repair(q.circle(0.8, 6.0), FMA).distance == 0.544670968606023


# -- repair ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fixed", [("omega",), ("shape",)])
def test_repair_inside_a_speed_limit_is_certified_and_no_farther_than_the_best_scaling(fixed):
    intent = q.circle(0.5, 3.0)  # 1.5 m/s all the way round
    env = Envelope(horizontal_speed=1.2)
    assert not _accepts(intent, env) and _accepts(intent, None)
    r = q.repair(intent, FMA, fixed=fixed, envelope=env)
    assert r.feasible and _accepts(r.primitive, env) and r.report.envelope_feasible
    c = 1.2 / 1.5  # the largest scaling: the circle's speed is R W
    assert r.distance <= parseval_distance(intent, intent.scaled(c * (1 - 2e-6)))
    assert r.primitive.omega == intent.omega


def test_repair_inside_a_tilt_limit_with_the_coefficients_free():
    intent = q.side_to_side(0.5, 5.0)
    env = Envelope(tilt=0.6)
    r = q.repair(intent, FMA, envelope=env)
    assert r.feasible and _accepts(r.primitive, env)
    c = G * math.tan(0.6) / (0.5 * 25.0)  # tan(tilt) = c A W^2 / g
    assert r.distance <= parseval_distance(intent, intent.scaled(c * (1 - 2e-6)))


def test_the_nlp_rows_are_the_checker_rows():
    # one copy: the CasADi envelope rows evaluated at numbers equal the checker's numpy rows
    from quadopt.checking._envelope import envelope_rows
    from quadopt.physics.envelope import casadi_envelope
    from quadopt.trajectories.fourier import as_yaw

    prim = figure_eight(0.4, 3.0, normal=(0.0, 0.6, 0.8), centre=(0.1, 0.0, 1.0))
    env = Envelope(horizontal_speed=1.0, climb_speed=0.5, acceleration=3.0, tilt=0.4, body_rate=3.0,
                   floor=0.5, ceiling=2.0, arena=(-1, 1, -1, 1))
    t = np.linspace(0.0, 2.0, 7)
    want = envelope_rows(prim, q.Vehicle.preset(FMA), t, as_yaw(0.3), 2, env)[0]
    d = prim.derivatives(t, 4)
    got = casadi_envelope(q.Vehicle.preset(FMA), env, 0.3).map(t.size)(*[d[k].T for k in range(5)])
    assert np.allclose(np.array(got), want, rtol=1e-13, atol=1e-13)


# -- tempo ---------------------------------------------------------------------------------------------
def test_tempo_with_the_show_envelope_offers_what_it_allows_and_names_the_limit(capsys, tmp_path,
                                                                                monkeypatch):
    from quadopt.cli import main

    monkeypatch.setenv("QUADOPT_CACHE", str(tmp_path))
    assert main(["tempo", "120", "--vehicle", "crazyflie2", "--envelope", "show", "--json",
                 ]) == 0
    doc = json.loads(capsys.readouterr().out)
    side = next(a for a in doc["answers"] if a["name"] == "side_to_side")
    exact = 4.0 / math.pi**2  # 120 bpm, 4 beats: W = pi; Skybrush's 4 m/s^2 = A W^2
    assert exact * (1 - RTOL_CERTIFY) <= side["max_size_m"] <= exact
    assert side["binding"] == "envelope: acceleration max 4"
    assert doc["envelope"]["acceleration"] == 4.0 and doc["envelope"]["floor"] is None
    for a in doc["answers"]:  # every answer certified inside the envelope's motion limits
        env = q.Envelope.preset("crazyflie2").merged(q.Envelope.show_defaults()).motion()
        prim = q.library.build(a["name"], **{a["size_parameter"]: a["max_size_m"]}, omega=a["omega_rad_s"])
        assert check(prim, "crazyflie2", envelope=env).feasible
    assert main(["tempo", "120", "--vehicle", "crazyflie2", "--envelope", "none"]) == 0
    out = capsys.readouterr().out
    assert "motor command" in out and "rotor limits only" in out


# -- problem files ---------------------------------------------------------------------------------------
_BOUNDARY = """
task = "boundary"
vehicle = "fma2011"
[primitive]
builder = "side_to_side"
[boundary]
omegas = [2.0, 4.0, 9.0]
[envelope]
horizontal_speed = 2.0
"""


def test_a_boundary_file_takes_the_envelope_and_reports_the_binding_limit(tmp_path, capsys):
    from quadopt.cli import main
    from quadopt.problem import load_problem

    f = tmp_path / "b.toml"
    f.write_text(_BOUNDARY)
    assert load_problem(f).envelope.horizontal_speed == 2.0
    assert main(["boundary", str(f), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["motor_limit"][0] == pytest.approx(1.0, rel=RTOL_CERTIFY)
    assert doc["binding"][0].startswith("envelope: horizontal speed")
    assert doc["binding"][2].startswith("rotor force")
    repair = _BOUNDARY.replace('task = "boundary"', 'task = "repair"')
    repair = repair.replace("[boundary]\nomegas = [2.0, 4.0, 9.0]\n", "")
    f.write_text(repair.replace('"side_to_side"', '"side_to_side"\namplitude = 0.6\nomega = 4.0'))
    assert main(["repair", str(f), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["result"]["report"]["feasible"] and doc["result"]["report"]["envelope"]
