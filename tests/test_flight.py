"""Flights in rotorpy (a simulator quadopt did not write): the plant built from a Vehicle, the
motor-lag feedforward, quadopt's controller against the certified boundaries, Fig. 7's onsets, and
rotorpy's own controller for comparison."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadopt as q
from quadopt import InvalidInput
from quadopt.flight import ControllerKind, fly, rotorpy_params, saturation_onset
from quadopt.flight._fly import reference
from quadopt.flight._plant import make_plant
from quadopt.flight._saturation import MAX_DT, SATURATION_THRESHOLD, STEPS_PER_PERIOD
from quadopt.trajectories.fourier import as_yaw

#: Model-matched flights (aero off, tau = 1 ms) must not clip at this fraction of the certified
#: boundary and must clip at its inverse neighbour (issue 11).
INSIDE, OUTSIDE = 0.99, 1.01
#: Tracking error of a model-matched flight inside the boundary (issue 11: under 1 mm).
ATOL_TRACKING = 1e-3
#: The "tiny" motor lag of the model-matched flights, s (issue 10: "motors 1 ms fast").
TAU_FAST = 1e-3
#: The simulated 1 % onset lies within this fraction of the flight-realistic boundary (issue 11).
RTOL_ONSET = 0.02
#: Rotor speeds reached by the zero-order-hold commands, relative: rotorpy integrates the motor
#: ODE with solve_ivp at its default tolerances (rtol 1e-3 on each step's local error).
RTOL_ZOH = 1e-3
#: rotorpy's SE3Control without rate feedforward trails a 6 rad/s sway by centimetres (issue 11:
#: 0.1-0.5 m at 3-10 rad/s); quadopt's controller, fed forward, tracks under a millimetre.
SE3_TRAILS_BY = 0.05
#: The reserve the README recommends for a repair that will be flown: 5 % of the rotor band.
README_MARGIN_FRACTION = 0.05


def crazyflie(tau: float | None = None) -> q.Vehicle:
    v = q.Vehicle.preset("crazyflie2")
    return v if tau is None else v.replace(tau=tau)


def test_plant_is_rotorpys_crazyflie_in_quadopt_numbering():
    # rotorpy numbers the Crazyflie's rotors r1 front-left, r2 front-right, r3 rear-right, r4 rear-left;
    # matched by position every rotor must carry the same spin, and the constants must be its own
    from rotorpy.vehicles.crazyflie_params import quad_params as theirs

    ours = rotorpy_params(crazyflie())
    their_pos = {k: np.asarray(p) for k, p in theirs["rotor_pos"].items()}
    their_keys = list(theirs["rotor_pos"])
    for i, (key, pos) in enumerate(ours["rotor_pos"].items()):
        match = [k for k, p in their_pos.items() if np.allclose(p, pos, atol=1e-9)]
        assert len(match) == 1, (key, pos)
        assert ours["rotor_directions"][i] == theirs["rotor_directions"][their_keys.index(match[0])]
    for name in ("mass", "Ixx", "Iyy", "Izz", "k_eta", "k_m", "rotor_speed_min", "rotor_speed_max",
                 "tau_m", "k_d", "k_z"):
        assert ours[name] == pytest.approx(theirs[name], rel=1e-12), name


def test_lag_commands_take_rotorpys_motors_through_the_nominal_speeds():
    # open loop: hold each feedforward command for dt in rotorpy; its rotor speeds must land on the
    # nominal ones at every step (the zero-order-hold inversion of the motor lag)
    v = crazyflie()
    path = q.figure1().with_omega(2.0 * math.pi / 5.0).with_interval(0.0, 0.3)
    assert q.check(path, v).feasible  # no command reaches a limit, so none is clipped
    ref = reference(path, v, as_yaw(0.0), 0.002, rotorpy_params(v)["tau_m"])
    state = {"x": ref.position[0], "v": ref.velocity[0], "q": np.array([0.0, 0.0, 0.0, 1.0]),
             "w": ref.body_rates[0], "wind": np.zeros(3), "rotor_speeds": ref.rotor_speeds[0].copy()}
    plant = make_plant(v, state, aero=False)
    for k in range(ref.commands.shape[0]):
        state = plant.step(state, {"cmd_motor_speeds": ref.commands[k]}, ref.dt)
        np.testing.assert_allclose(state["rotor_speeds"], ref.rotor_speeds[k + 1], rtol=RTOL_ZOH)
    # the commands lead the speeds by about tau times their rate (the continuous-time limit)
    rate = np.gradient(ref.rotor_speeds, ref.dt, axis=0)[:-1]
    lead = ref.commands - ref.rotor_speeds[:-1]
    assert np.corrcoef(lead.ravel(), rate.ravel())[0, 1] > 0.99


@pytest.mark.parametrize("builder", [q.side_to_side, q.circle], ids=["side_to_side", "circle"])
@pytest.mark.parametrize("omega", [6.0, 10.0])
def test_model_matched_flight_clips_exactly_at_the_certified_boundary(builder, omega):
    v = crazyflie(TAU_FAST)
    shape = builder(1.0, omega)
    bound = q.max_amplitude(shape, v, omega=omega)
    inside = fly(shape.scaled(INSIDE * bound), v, periods=2, aero=False)
    assert not inside.clipped.any(), inside.saturation
    assert inside.tracking_max < ATOL_TRACKING
    outside = fly(shape.scaled(OUTSIDE * bound), v, periods=2, aero=False)
    assert outside.clipped.any()


def test_stock_crazyflie_saturates_at_the_flight_realistic_boundary():
    # rotorpy's stock Crazyflie (tau = 72 ms, rotor drag on): the 1 % onset, found by stepping and
    # bisecting as in the paper's Sec. VI, against the lag- and drag-aware certified boundary
    omega = 10.0
    v = crazyflie()
    shape = q.side_to_side(1.0, omega)
    bound = q.max_amplitude(shape, v, omega=omega)
    paper = q.max_amplitude(shape, v.replace(tau=0.0), omega=omega)
    onset = saturation_onset(shape, v, omega, bound * np.array([0.9, 0.96, 1.02, 1.08]), periods=2)
    assert abs(onset.onset / bound - 1.0) < RTOL_ONSET, (onset.onset, bound)
    assert onset.onset < paper * (1.0 - RTOL_ONSET)  # the lag matters here: the paper's model is off


@pytest.mark.parametrize("omega", [6.0, 7.0, 8.0, 9.0, 10.0, 11.0])
def test_stock_crazyflie_onset_within_2_percent_at_every_fast_tempo(omega):
    # issue 11: the 1 % onset within RTOL_ONSET of the flight-realistic boundary for every tempo
    # >= 6 rad/s, checked with two flights a tempo (saturation grows with the amplitude): under 1 %
    # at (1 - RTOL_ONSET) times the boundary, at least 1 % at (1 + RTOL_ONSET) times it
    v = crazyflie()
    shape = q.side_to_side(1.0, omega)
    bound = q.max_amplitude(shape, v, omega=omega)
    dt = min(2.0 * math.pi / omega / STEPS_PER_PERIOD, MAX_DT)
    below = fly(shape.scaled((1.0 - RTOL_ONSET) * bound), v, periods=2, dt=dt)
    above = fly(shape.scaled((1.0 + RTOL_ONSET) * bound), v, periods=2, dt=dt)
    assert below.saturation < SATURATION_THRESHOLD <= above.saturation, (below.saturation, above.saturation)
    paper = q.max_amplitude(shape, v.replace(tau=0.0), omega=omega)
    assert (1.0 + RTOL_ONSET) * bound < (1.0 - RTOL_ONSET) * paper  # the lag matters at these tempos


@pytest.mark.parametrize("intent", [q.side_to_side(0.4, 8.0), q.circle(0.3, 8.0)], ids=["sway", "circle"])
def test_a_repaired_primitive_flies_without_clipping(intent):
    v = crazyflie()  # stock: tau = 72 ms, rotor drag on
    assert fly(intent, v, periods=2).saturation > 0.01  # the intent saturates in flight
    fixed = q.repair(intent, v, margin=README_MARGIN_FRACTION * (v.f_max - v.f_min))
    assert fixed.report.feasible
    flown = fly(fixed.primitive, v, periods=3)
    # steady flight never clips; the circle's first period may, for a few steps, as the rotor drag
    # the nominal inputs leave out appears at once on a plant started on the path
    assert flown.saturation == 0.0 and not flown.saturated[flown.t[:-1] >= flown.periods[1, 0]].any()
    if intent.a[0, 1] == 0.0 and intent.b[0, 1] == 0.0:  # the sway: not even at the start
        assert not flown.clipped.any()


def test_rotorpys_own_controller_trails_where_quadopts_tracks():
    v = crazyflie()
    motion = q.side_to_side(0.2, 6.0)
    ours = fly(motion, v, periods=2, aero=False)
    theirs = fly(motion, v, periods=2, aero=False, controller=ControllerKind.ROTORPY_SE3)
    assert ours.tracking_max < ATOL_TRACKING
    assert theirs.tracking_max > SE3_TRAILS_BY


def test_flight_result_reports_per_period_and_overall():
    v = crazyflie()
    shape = q.side_to_side(1.0, 10.0)
    r = fly(shape.scaled(1.2 * q.max_amplitude(shape, v, omega=10.0)), v, periods=3)
    assert r.periods.shape == (3, 2) and r.saturation_per_period.shape == (3,)
    # the paper's measure over the steady flight: the periods after the first
    steady = r.t[:-1] >= r.periods[1, 0] - 1e-12
    assert r.saturation == pytest.approx(r.saturated[steady].mean())
    assert r.saturation == pytest.approx(r.saturation_per_period[1:].mean(), abs=1.0 / r.commands.shape[0])
    assert np.all(r.clipped == ((r.commands > r.rotor_speed_max) | (r.commands < r.rotor_speed_min)))
    # the simulator clipped what it was given: flown speeds never leave the limits
    assert r.rotor_speeds.max() <= r.rotor_speed_max + 1e-9
    doc = r.as_dict(series=True)
    assert doc["saturation"] == r.saturation and len(doc["t"]) == r.t.size


def test_fly_flies_a_show_piece_by_piece():
    from quadopt.problem import load_problem

    p = load_problem("problems/show_three_primitives.toml")
    r = fly(p.show, p.vehicle, dt=0.01, aero=False)
    chor_path = p.show.trajectory()
    assert r.t[0] == pytest.approx(chor_path.t0) and r.t[-1] == pytest.approx(chor_path.t_end, abs=0.01)
    assert r.periods.shape[0] == len(chor_path.pieces())
    assert not r.clipped.any()  # the shipped show is feasible with a wide margin on fma2011
    assert r.tracking_max < 0.01


@pytest.mark.parametrize("kwargs, field", [
    ({"periods": 0}, "periods"),
    ({"controller": "pid"}, "controller"),
    ({"dt": -1.0}, "dt"),
    ({"wind": [1.0, 2.0]}, "wind"),
])
def test_bad_flight_arguments_name_the_field(kwargs, field):
    with pytest.raises(InvalidInput) as e:
        fly(q.side_to_side(0.1, 6.0), "crazyflie2", **kwargs)
    assert e.value.field == field


def test_a_vehicle_with_free_yaw_torque_cannot_fly():
    with pytest.raises(InvalidInput, match="k = inf"):
        fly(q.side_to_side(0.1, 6.0), "fma2011_k_inf")
