"""The vehicle: presets (Table I, Crazyflie 2.x) and the mixer, the inverse of eqs. (8) and (11).

The forward map used as the reference here is written from the rotor geometry itself (rotor i at
azimuth theta_i, force F_i along body z, reaction torque +-k F_i), not from the code's mixer.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadopt import G, Vehicle

#: Mixer round trip: a 4x4 solve with entries O(1 / L) and O(1 / k); rounding only.
RTOL_MIXER = 1e-12
#: Unit conversions of the Crazyflie preset, reproduced from the cited numbers: exact arithmetic.
RTOL_CONVERSION = 1e-12

rotor_forces = st.lists(st.floats(0.0, 10.0), min_size=4, max_size=4).map(np.array)


def forward_map(vehicle: Vehicle, f: np.ndarray) -> np.ndarray:
    """(f, tau_x / m, tau_y / m, tau_z / m) produced by mass-normalised rotor forces f1..f4.

    Rotor i sits at r_i = L (cos theta_i, sin theta_i, 0) and pushes F_i e_z, so its torque is
    r_i x F_i e_z = L F_i (sin theta_i, -cos theta_i, 0); its drag torque is +k F_i for rotors 1, 3 and
    -k F_i for rotors 2, 4 (eq. 10 and the text after it). For "plus" theta = 0, 90, 180, 270 deg,
    which is eq. (11): tau_x = L (F2 - F4), tau_y = L (F3 - F1), tau_z = k (F1 - F2 + F3 - F4).
    "x" turns the frame by +45 deg (rotor 1 between +x and +y).
    """
    L = vehicle.arm_length
    if vehicle.configuration == "plus":
        tx = L * (f[1] - f[3])
        ty = L * (f[2] - f[0])
    else:
        c = L / math.sqrt(2.0)
        # rotors at (+,+), (-,+), (-,-), (+,-)
        tx = c * (f[0] + f[1] - f[2] - f[3])
        ty = c * (-f[0] + f[1] + f[2] - f[3])
    tz = vehicle.k * (f[0] - f[1] + f[2] - f[3])
    return np.array([f.sum(), tx, ty, tz])


# -- presets -----------------------------------------------------------------------------------
def test_fma2011_is_table_I():
    v = Vehicle.preset("fma2011")
    assert v.mass == 0.468
    assert v.arm_length == 0.17
    np.testing.assert_array_equal(v.inertia, [0.0023, 0.0023, 0.0046])
    assert v.k == 0.016
    assert v.f_min == 0.17
    assert v.f_max == 6.0
    assert v.configuration == "plus"
    assert v.name == "fma2011"
    # eq. (13)
    assert v.thrust_max == pytest.approx(24.0, rel=RTOL_CONVERSION)
    assert v.thrust_min == pytest.approx(0.68, rel=RTOL_CONVERSION)


def test_fma2011_k_inf_is_fig6():
    v, base = Vehicle.preset("fma2011_k_inf"), Vehicle.preset("fma2011")
    assert math.isinf(v.k) and v.k > 0
    for field in ("mass", "arm_length", "f_min", "f_max", "configuration"):
        assert getattr(v, field) == getattr(base, field)
    np.testing.assert_array_equal(v.inertia, base.inertia)


def test_crazyflie2_converted_numbers():
    """rotorpy's crazyflie_params (citing Forster 2015): m = 0.03 kg, d = 0.043 m,
    Ixx = Iyy = 1.43e-5, Izz = 2.89e-5 kg m^2, k_eta = 2.3e-8 N/(rad/s)^2, k_m = 7.8e-10 N m/(rad/s)^2,
    rotor speed up to 2500 rad/s, "x" frame."""
    v = Vehicle.preset("crazyflie2")
    assert v.mass == 0.03
    assert v.arm_length == 0.043
    np.testing.assert_allclose(v.inertia, [1.43e-5, 1.43e-5, 2.89e-5], rtol=RTOL_CONVERSION)
    assert v.configuration == "x"
    assert v.k == pytest.approx(7.8e-10 / 2.3e-8, rel=RTOL_CONVERSION)  # 0.0339 m
    assert v.k == pytest.approx(0.033913, rel=1e-4)
    f_max_newton = 2.3e-8 * 2500.0**2  # 0.14375 N per rotor
    assert f_max_newton == pytest.approx(0.14375, rel=RTOL_CONVERSION)
    assert v.f_max == pytest.approx(f_max_newton / 0.03, rel=RTOL_CONVERSION)  # 4.79 m/s^2
    assert v.f_min == 0.0
    # thrust-to-weight 1.95: it can hover, with little to spare
    assert v.thrust_max / G == pytest.approx(1.954, abs=1e-3)


def test_presets_are_fresh_and_equal():
    a, b = Vehicle.preset("fma2011"), Vehicle.preset("fma2011")
    assert a is not b
    assert a.mass == b.mass and a.k == b.k


def test_vehicle_is_frozen():
    v = Vehicle.preset("fma2011")
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.mass = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        v.inertia[0] = 1.0
    with pytest.raises(ValueError):
        v.mixer[0, 0] = 1.0


def test_limits_helpers():
    v = Vehicle.preset("fma2011")
    s = v.shrunk(0.5)
    assert (s.f_min, s.f_max) == pytest.approx((0.67, 5.5), rel=RTOL_CONVERSION)
    assert s.thrust_max == pytest.approx(22.0, rel=RTOL_CONVERSION)
    assert s.mass == v.mass and s.k == v.k
    w = v.with_limits(f_max=5.0)
    assert (w.f_min, w.f_max) == (0.17, 5.0)
    assert v.replace(mass=1.0).mass == 1.0


def test_scalar_inertia_broadcasts():
    v = Vehicle(mass=1.0, arm_length=0.2, inertia=0.01, k=0.01, f_min=0.0, f_max=5.0)
    np.testing.assert_array_equal(v.inertia, [0.01, 0.01, 0.01])


# -- mixer -------------------------------------------------------------------------------------
VEHICLES = {
    "plus": Vehicle.preset("fma2011"),
    "x": Vehicle.preset("crazyflie2"),
    "plus-other": Vehicle(mass=1.3, arm_length=0.25, inertia=(0.01, 0.012, 0.02), k=0.02,
                          f_min=0.5, f_max=8.0, configuration="plus"),
    "x-other": Vehicle(mass=1.3, arm_length=0.25, inertia=(0.01, 0.012, 0.02), k=0.02,
                       f_min=0.5, f_max=8.0, configuration="x"),
}


@pytest.mark.parametrize("name", sorted(VEHICLES))
@settings(max_examples=50, deadline=None)
@given(f=rotor_forces)
def test_mixer_inverts_the_forward_map(name, f):
    """Rotor forces -> (f, tau/m) by eq. (11) -> mixer -> the same rotor forces."""
    v = VEHICLES[name]
    u = forward_map(v, f)
    np.testing.assert_allclose(v.mixer @ u, f, rtol=0, atol=RTOL_MIXER * (1 + np.max(np.abs(f))))


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_mixer_is_the_matrix_inverse(name):
    v = VEHICLES[name]
    forward = np.column_stack([forward_map(v, e) for e in np.eye(4)])
    np.testing.assert_allclose(v.mixer @ forward, np.eye(4), rtol=0, atol=RTOL_MIXER)
    assert v.mixer.shape == (4, 4)


def test_plus_mixer_matches_eq_27_solution():
    """Side-to-side case: (f, 0, Iy bdd / m, 0) -> f1 = f/4 - Iy bdd / (2 m L) (PHYSICS.md's
    corrected eq. 28), f3 = f/4 + ..., f2 = f4 = f/4 (eq. 29)."""
    v = VEHICLES["plus"]
    f, ty = 11.0, 0.3  # tau_y / m, m^2/s^2
    got = v.mixer @ np.array([f, 0.0, ty, 0.0])
    L = v.arm_length
    np.testing.assert_allclose(got, [f / 4 - ty / (2 * L), f / 4, f / 4 + ty / (2 * L), f / 4],
                               rtol=RTOL_MIXER)


@settings(max_examples=50, deadline=None)
@given(u=st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4).map(np.array))
def test_k_inf_drops_the_yaw_row(u):
    """With k = inf (Fig. 6) yaw torque costs no rotor force: the mixer's yaw column is zero and the
    other three columns are those of any finite k; the forces then have f1 - f2 + f3 - f4 = 0."""
    base = Vehicle.preset("fma2011")
    for config in ("plus", "x"):
        finite = base.replace(configuration=config)
        inf = finite.replace(k=math.inf)
        np.testing.assert_array_equal(inf.mixer[:, 3], 0.0)
        np.testing.assert_allclose(inf.mixer[:, :3], finite.mixer[:, :3], rtol=0, atol=RTOL_MIXER)
        f = inf.mixer @ u
        assert abs(f[0] - f[1] + f[2] - f[3]) <= RTOL_MIXER * (1 + np.max(np.abs(u)) / base.arm_length)
        # thrust and roll/pitch torques are still produced exactly
        np.testing.assert_allclose(forward_map(finite, f)[:3], u[:3], rtol=0,
                                   atol=RTOL_MIXER * (1 + np.max(np.abs(u))))


# -- value semantics, rotor speeds, margins (issue 10) ---------------------------------------------
def test_vehicles_hash_and_compare_by_value():
    a, b = Vehicle.preset("fma2011"), Vehicle.preset("fma2011")
    assert a == b and hash(a) == hash(b)
    assert len({a, b, Vehicle.preset("crazyflie2")}) == 2
    assert a != a.replace(tau=0.01) and a != a.replace(yaw_convention="heading")
    assert a != a.replace(inertia=(0.0023, 0.0023, 0.0047))
    assert {a: 1}[b] == 1  # a vehicle keys a cache


def test_as_dict_is_json_and_complete():
    import json

    v = Vehicle.preset("fma2011_k_inf")
    d = json.loads(json.dumps(v.as_dict()))
    assert d["k"] == "inf" and d["inertia"] == [0.0023, 0.0023, 0.0046]
    assert set(d) == {f.name for f in dataclasses.fields(Vehicle)}


def test_crazyflie2_carries_rotorpys_motor_model():
    """rotorpy 3.0.0 crazyflie_params: tau_m = 0.072 s, k_eta = 2.3e-8, k_m = 7.8e-10,
    rotor speed 0..2500 rad/s, k_d = 10.2506e-7, k_z = 7.553e-7; its SE3Control builds the
    attitude from the heading."""
    v = Vehicle.preset("crazyflie2")
    assert v.tau == 0.072 and v.k_eta == 2.3e-8
    assert v.k_m == pytest.approx(7.8e-10, rel=RTOL_CONVERSION)
    assert v.rotor_speed_min == 0.0
    assert v.rotor_speed_max == pytest.approx(2500.0, rel=RTOL_CONVERSION)
    assert (v.k_d, v.k_z) == (10.2506e-7, 7.553e-7)
    assert v.yaw_convention == "heading" and v.has_lag
    # the paper's vehicle keeps the paper's model, so Figs. 4-6 stay as published
    f = Vehicle.preset("fma2011")
    assert f.tau == 0.0 and f.yaw_convention == "euler_zyx" and not f.has_lag and f.k_eta is None
    assert f.rotor_speed_max is None and f.k_m is None


def test_paper_model_removes_the_lag_and_the_drag_and_keeps_the_rest():
    """The paper's model (ACC 2011, eqs. 7-13) is a rigid body with instant rotors and no rotor drag;
    the yaw convention, the band (with its margin) and every other field stay the vehicle's."""
    v = Vehicle.preset("crazyflie2").with_margin(0.1)
    p = v.paper_model()
    assert (p.tau, p.rotor_drag, p.has_lag, p.has_drag, p.is_paper_model) == (0.0, False, False, False, True)
    assert p == v.replace(tau=0.0, rotor_drag=False)
    assert (p.yaw_convention, p.f_min, p.f_max, p.k_eta, p.k_d, p.name) == (
        v.yaw_convention, v.f_min, v.f_max, v.k_eta, v.k_d, v.name)
    assert not v.is_paper_model and v.beyond_paper() == ("motor lag", "rotor drag")
    assert v.beyond_paper(values=True) == ("motor lag tau = 72 ms", "rotor drag")
    # a vehicle that is the paper's model is its own, and leaves nothing out
    f = Vehicle.preset("fma2011")
    assert f.paper_model() is f and f.is_paper_model and f.beyond_paper() == ()
    lag_only = f.replace(tau=0.05)
    assert lag_only.beyond_paper() == ("motor lag",) and lag_only.paper_model() == f
    # drag flagged on with zero coefficients models no drag: already the paper's model
    no_drag = v.replace(tau=0.0, k_d=0.0, k_z=0.0)
    assert no_drag.is_paper_model and no_drag.paper_model() is no_drag


def test_from_rotor_speeds_round_trips_the_speed_limits():
    v = Vehicle.from_rotor_speeds(mass=0.5, arm_length=0.2, inertia=(3e-3, 3e-3, 5e-3), k_eta=1e-5,
                                  k_m=2e-7, rotor_speed_min=100.0, rotor_speed_max=900.0,
                                  name="r", tau=0.03)
    assert v.f_min == pytest.approx(1e-5 * 100.0**2 / 0.5, rel=RTOL_CONVERSION)
    assert v.f_max == pytest.approx(1e-5 * 900.0**2 / 0.5, rel=RTOL_CONVERSION)
    assert v.k == pytest.approx(0.02, rel=RTOL_CONVERSION)
    assert v.rotor_speed_min == pytest.approx(100.0, rel=RTOL_CONVERSION)
    assert v.rotor_speed_max == pytest.approx(900.0, rel=RTOL_CONVERSION)
    np.testing.assert_allclose(v.rotor_speeds([v.f_min, v.f_max]), [100.0, 900.0], rtol=RTOL_CONVERSION)
    assert math.isinf(Vehicle.from_rotor_speeds(
        mass=0.5, arm_length=0.2, inertia=3e-3, k_eta=1e-5, k_m=None, rotor_speed_min=0.0,
        rotor_speed_max=900.0).k)


def test_with_margin_narrows_the_band_in_m_s2_or_as_a_fraction():
    v = Vehicle.preset("fma2011")
    m = v.with_margin(0.5)
    assert (m.f_min, m.f_max) == pytest.approx((0.67, 5.5), rel=RTOL_CONVERSION)
    assert m == v.shrunk(0.5)
    fr = v.with_margin(fraction=0.1)
    band = v.f_max - v.f_min
    assert (fr.f_min, fr.f_max) == pytest.approx((0.17 + 0.1 * band, 6.0 - 0.1 * band), rel=RTOL_CONVERSION)
    assert v.with_margin(0.0) is v
    cf = Vehicle.preset("crazyflie2").with_margin(0.2)
    # the reserve narrows the rotor speed limits too: omega = sqrt(m f / k_eta)
    assert cf.rotor_speed_max == pytest.approx(math.sqrt(0.03 * (cf.f_max) / 2.3e-8), rel=RTOL_CONVERSION)
    assert cf.rotor_speed_max < 2500.0 and cf.tau == 0.072


@pytest.mark.parametrize("kwargs", [{}, {"margin": 0.1, "fraction": 0.1}, {"margin": -0.1},
                                    {"margin": 3.0}, {"fraction": 0.6}, {"margin": float("nan")}])
def test_with_margin_rejects(kwargs):
    from quadopt.errors import InvalidInput

    with pytest.raises(InvalidInput):
        Vehicle.preset("fma2011").with_margin(**kwargs)


@pytest.mark.parametrize("field,value", [("tau", -0.1), ("tau", float("inf")),
                                         ("yaw_convention", "xyz"), ("k_eta", 0.0), ("k_d", -1.0)])
def test_new_fields_are_validated(field, value):
    from quadopt.errors import InvalidInput

    with pytest.raises(InvalidInput, match=field):
        Vehicle.preset("fma2011").replace(**{field: value})
