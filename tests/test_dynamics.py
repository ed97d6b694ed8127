"""Nominal inputs (eqs. 7-11, 16-17) against references that do not use quadopt.physics.dynamics.

- Hover: every rotor at g/4.
- The paper's closed forms: side-to-side eqs. (17), (22), (25)-(29) (with eq. (28) as corrected
  in PHYSICS.md), circle eqs. (31), (37), (38)-(40).
- Kinematics: the body rates are vee(R^T R_dot) of our own attitude (finite differences of R),
  and not the printed eq. (9) when the roll is non-zero.
- A forward simulation of the rigid body (eq. 7 for translation, eq. 8 for the thrust, eq. 11
  for the rotation, R_dot = R [w]x) driven by the computed rotor forces, integrated with scipy's
  DOP853: the flown position matches the primitive.
- The numeric jets and the CasADi function of the same physics agree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _oracles import G, bounded_primitives, simulate
from _oracles import rotor_torque as thrust_torque
from quadopt import FourierYaw, Vehicle, circle, figure1, hover, side_to_side
from quadopt.physics.dynamics import casadi_rigid_body, nominal_inputs

# -- tolerances --------------------------------------------------------------------------------
#: Closed forms vs code, both in double precision through a few transcendental functions;
#: rounding of O(10) m/s^2 and O(10) rad/s numbers.
ATOL_CLOSED_FORM = 1e-9
#: Central finite differences with step FD_H s on signals whose third derivative is O(1e3) in the
#: units of the signal per s^3: truncation ~ FD_H^2 / 6 * 1e3 ~ 2e-8, rounding ~ 1e-16 / FD_H.
FD_H = 1e-5
ATOL_FINITE_DIFFERENCE = 1e-6
#: PHYSICS.md prints the circle's body rates to two decimals.
ATOL_PRINTED = 5e-3
#: The issue's requirement for the forward simulation: flown position within 1e-6 m of the
#: primitive over a period. DOP853 at rtol = atol = _oracles.SIM_TOL keeps its own error ~1e-10 m.
ATOL_FLOWN_POSITION = 1e-6
#: Numeric jets vs CasADi: the same arithmetic in a different order; the issue asks for 1e-10.
ATOL_CASADI = 1e-10

FMA = Vehicle.preset("fma2011")
FMA_INF = Vehicle.preset("fma2011_k_inf")
CF2 = Vehicle.preset("crazyflie2").replace(rotor_drag=False)  # eqs. 7-11; drag: test_rotor_drag.py
FMA_X = FMA.replace(configuration="x", name="fma2011_x")


# -- references independent of quadopt.physics.dynamics ------------------------------------------------------
def rot_x(g):
    return np.array([[1, 0, 0], [0, math.cos(g), -math.sin(g)], [0, math.sin(g), math.cos(g)]])


def rot_y(b):
    return np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])


def rot_z(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def vee(m):
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def rotor_torque(vehicle: Vehicle, f: np.ndarray) -> np.ndarray:
    """Torque (N m) of rotor forces f (mass-normalised), eqs. (8), (10), (11) from the geometry
    (:func:`_oracles.rotor_torque` on the thrusts F = m f)."""
    return thrust_torque(vehicle, vehicle.mass * np.asarray(f))


def printed_eq9(beta, gamma, dgamma, dbeta, dalpha):
    """The body rates as eq. (9) prints them (wrong when gamma != 0, PHYSICS.md)."""
    m = np.array([[math.cos(beta) * math.cos(gamma), -math.sin(gamma), 0.0],
                  [math.cos(beta) * math.sin(gamma), math.cos(gamma), 0.0],
                  [-math.sin(beta), 0.0, 1.0]])
    return m @ np.array([dgamma, dbeta, dalpha])


def euler_zyx(r):
    """(alpha, beta, gamma) of R = Rz(alpha) Ry(beta) Rx(gamma), eq. (3)."""
    return np.array([math.atan2(r[1, 0], r[0, 0]), math.asin(-r[2, 0]), math.atan2(r[2, 1], r[2, 2])])


# -- strategies: primitives a quadrotor can fly, away from free fall --------------------------------
OMEGAS = st.floats(0.5, 3.0)


def flyable_primitives(max_harmonics: int = 3, acc_fraction: float = 0.6, omegas=OMEGAS):
    """Random eq. (2) primitives with |s_ddot| <= acc_fraction * g, so the thrust stays >= 0.4 g."""
    return bounded_primitives((1, max_harmonics), acc_fraction, omegas, offsets=st.floats(-2.0, 2.0))


@st.composite
def yaw_profiles(draw, omegas=OMEGAS):
    """A constant Euler yaw or a Fourier yaw with up to two harmonics of up to 0.6 rad."""
    if draw(st.booleans()):
        return draw(st.floats(-math.pi, math.pi))
    n = draw(st.integers(1, 2))
    a = np.array(draw(st.lists(st.floats(-0.6, 0.6), min_size=n, max_size=n)))
    b = np.array(draw(st.lists(st.floats(-0.6, 0.6), min_size=n, max_size=n)))
    return FourierYaw(draw(omegas), draw(st.floats(-math.pi, math.pi)), a, b)


def yaw_values(yaw, t, order=2):
    """(order + 1, T) yaw derivatives, for a float or a FourierYaw."""
    t = np.atleast_1d(t)
    if isinstance(yaw, FourierYaw):
        return yaw.derivatives(t, order)
    out = np.zeros((order + 1, t.size))
    out[0] = yaw
    return out


# -- hover -------------------------------------------------------------------------------------
@pytest.mark.parametrize("vehicle", [FMA, FMA_INF, CF2, FMA_X], ids=lambda v: v.name)
@pytest.mark.parametrize("alpha", [0.0, 0.7, -2.5])
def test_hover_every_rotor_at_g_over_4(vehicle, alpha):
    t = np.linspace(0.0, 1.0, 7)
    ni = nominal_inputs(hover((0.3, -1.0, 2.0)), vehicle, t, yaw=alpha)
    np.testing.assert_allclose(ni.motor_forces, G / 4, rtol=0, atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(ni.thrust, G, rtol=0, atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(ni.body_rates, 0.0, rtol=0, atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(ni.angular_acceleration, 0.0, rtol=0, atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(ni.attitude, np.broadcast_to(rot_z(alpha), (7, 3, 3)), rtol=0,
                               atol=ATOL_CLOSED_FORM)
    assert ni.motor_forces.shape == (7, 4)
    assert ni.attitude.shape == (7, 3, 3)
    assert ni.body_rates.shape == ni.angular_acceleration.shape == (7, 3)
    assert ni.thrust.shape == (7,)


# -- eq. (17) and the attitude for any primitive --------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(flyable_primitives(), yaw_profiles(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6))
def test_thrust_is_eq_17_and_attitude_is_eq_3(p, yaw, u):
    t = p.t0 + p.duration * np.array(u)
    ni = nominal_inputs(p, FMA, t, yaw=yaw)
    a = p.derivative(t, 2) + np.array([0.0, 0.0, G])
    np.testing.assert_allclose(ni.thrust, np.linalg.norm(a, axis=1), rtol=0, atol=ATOL_CLOSED_FORM)
    # eq. (7): R e3 f = s_ddot + g e3
    np.testing.assert_allclose(ni.attitude[:, :, 2] * ni.thrust[:, None], a, rtol=0,
                               atol=ATOL_CLOSED_FORM)
    alpha = yaw_values(yaw, t, 0)[0]
    for i, r in enumerate(ni.attitude):
        np.testing.assert_allclose(r.T @ r, np.eye(3), rtol=0, atol=ATOL_CLOSED_FORM)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=ATOL_CLOSED_FORM)
        # R = Rz(alpha) Ry(beta) Rx(gamma) with alpha the requested Euler yaw
        al, be, ga = euler_zyx(r)
        assert math.remainder(al - alpha[i], 2 * math.pi) == pytest.approx(0.0, abs=ATOL_CLOSED_FORM)
        np.testing.assert_allclose(r, rot_z(al) @ rot_y(be) @ rot_x(ga), rtol=0, atol=ATOL_CLOSED_FORM)
        np.testing.assert_allclose(ni.euler[i], [al, be, ga], rtol=0, atol=ATOL_CLOSED_FORM)


# -- side-to-side, Sec. V-A ----------------------------------------------------------------------
@pytest.mark.parametrize("amp,omega", [(0.5, 6.0), (0.2, 9.0), (1.5, 3.0), (0.05, 14.0)])
def test_side_to_side_closed_forms_eqs_25_to_29(amp, omega):
    p = side_to_side(amp, omega)
    t = np.linspace(0.0, p.period, 101)
    ni = nominal_inputs(p, FMA, t)
    c = amp * omega**2 / G
    u = -c * np.cos(omega * t)
    du = c * omega * np.sin(omega * t)
    ddu = c * omega**2 * np.cos(omega * t)
    beta = np.arctan(u)  # eq. (26)
    dbeta = du / (1 + u**2)
    ddbeta = ddu / (1 + u**2) - 2 * u * du**2 / (1 + u**2) ** 2
    f = G / np.cos(beta)  # eq. (25)
    np.testing.assert_allclose(ni.thrust, f, rtol=0, atol=ATOL_CLOSED_FORM)
    # eq. (17) on eq. (19): sqrt(A^2 W^4 cos^2 + g^2)
    np.testing.assert_allclose(ni.thrust, np.sqrt(amp**2 * omega**4 * np.cos(omega * t) ** 2 + G**2),
                               rtol=0, atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(ni.euler, np.column_stack([0 * t, beta, 0 * t]), rtol=0,
                               atol=ATOL_CLOSED_FORM)
    for i in range(t.size):
        np.testing.assert_allclose(ni.attitude[i], rot_y(beta[i]), rtol=0, atol=ATOL_CLOSED_FORM)
    # w = (0, beta_dot, 0) and w_dot = (0, beta_ddot, 0) (Sec. V-A; the text's "w_y = beta_ddot" is a slip)
    np.testing.assert_allclose(ni.body_rates, np.column_stack([0 * t, dbeta, 0 * t]), rtol=0,
                               atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(ni.angular_acceleration, np.column_stack([0 * t, ddbeta, 0 * t]),
                               rtol=0, atol=ATOL_CLOSED_FORM * max(1.0, omega**2))
    # eq. (28) as corrected in PHYSICS.md, and eq. (29)
    iy, m, L = FMA.inertia[1], FMA.mass, FMA.arm_length
    f1 = f / 4 - iy * ddbeta / (2 * m * L)
    f3 = f / 4 + iy * ddbeta / (2 * m * L)
    np.testing.assert_allclose(ni.motor_forces, np.column_stack([f1, f / 4, f3, f / 4]), rtol=0,
                               atol=ATOL_CLOSED_FORM * max(1.0, omega**2))


def test_side_to_side_thrust_bound_eq_22():
    """max over a period of the thrust is sqrt(A^2 W^4 + g^2): within 4 f_max iff
    A W^2 <= sqrt(f_max^2 - g^2)."""
    omega = 7.0
    limit = math.sqrt(FMA.thrust_max**2 - G**2) / omega**2  # A on the boundary, m
    for amp in (0.3, limit):
        p = side_to_side(amp, omega)
        t = np.linspace(0, p.period, 4001)  # includes t = 0 and T / 2, where cos^2 = 1
        top = float(np.max(nominal_inputs(p, FMA, t).thrust))
        assert top == pytest.approx(math.sqrt(amp**2 * omega**4 + G**2), abs=ATOL_CLOSED_FORM)
    assert float(np.max(nominal_inputs(side_to_side(limit, omega), FMA, [0.0]).thrust)) == \
        pytest.approx(FMA.thrust_max, abs=ATOL_CLOSED_FORM)


# -- circle, Sec. V-B ----------------------------------------------------------------------------
@pytest.mark.parametrize("amp,omega", [(0.5, 4.0), (1.0, 3.0), (0.2, 8.0)])
def test_circle_closed_forms_eqs_31_37_to_40(amp, omega):
    p = circle(amp, omega)
    t = np.linspace(0.0, p.period, 61)
    ni = nominal_inputs(p, FMA, t)
    # eq. (31): constant thrust
    np.testing.assert_allclose(ni.thrust, math.sqrt(amp**2 * omega**4 + G**2), rtol=0,
                               atol=ATOL_CLOSED_FORM)
    # eq. (37): the thrust axis is Rz(W t) Ry(mu) e3 with mu = atan(-A W^2 / g), nu = 0 (eq. 35)
    mu = math.atan(-amp * omega**2 / G)
    z_ref = np.column_stack([np.cos(omega * t) * math.sin(mu), np.sin(omega * t) * math.sin(mu),
                             np.full_like(t, math.cos(mu))])
    np.testing.assert_allclose(ni.attitude[:, :, 2], z_ref, rtol=0, atol=ATOL_CLOSED_FORM)
    # eq. (38) with alpha = 0 solved for beta and gamma
    gamma = -np.arcsin(np.sin(omega * t) * math.sin(mu))
    beta = np.arctan2(np.cos(omega * t) * math.sin(mu), math.cos(mu))
    np.testing.assert_allclose(ni.euler, np.column_stack([0 * t, beta, gamma]), rtol=0,
                               atol=ATOL_CLOSED_FORM)
    # eqs. (39)-(40): Euler-angle rates
    den = math.sqrt(G**2 + amp**2 * omega**4)
    dbeta = (amp * omega**3 / np.cos(gamma)
             * (np.tan(beta) * np.tan(gamma) * np.cos(omega * t) + np.sin(omega * t) / np.cos(beta)) / den)
    dgamma = amp * omega**3 / np.cos(gamma) * np.cos(omega * t) / den
    # ... against finite differences of our own Euler angles
    up = nominal_inputs(p, FMA, t + FD_H).euler
    down = nominal_inputs(p, FMA, t - FD_H).euler
    fd = (up - down) / (2 * FD_H)
    np.testing.assert_allclose(fd[:, 0], 0.0, rtol=0, atol=ATOL_FINITE_DIFFERENCE)
    np.testing.assert_allclose(fd[:, 1], dbeta, rtol=0, atol=ATOL_FINITE_DIFFERENCE * omega)
    np.testing.assert_allclose(fd[:, 2], dgamma, rtol=0, atol=ATOL_FINITE_DIFFERENCE * omega)
    # ... and through the exact kinematics of eq. (3) (alpha_dot = 0):
    # w = (gamma_dot, cos(gamma) beta_dot, -sin(gamma) beta_dot)
    w_ref = np.column_stack([dgamma, np.cos(gamma) * dbeta, -np.sin(gamma) * dbeta])
    np.testing.assert_allclose(ni.body_rates, w_ref, rtol=0, atol=ATOL_CLOSED_FORM * omega)
    # a constant Euler yaw still needs a body yaw rate on the circle (PHYSICS.md)
    assert np.max(np.abs(ni.body_rates[:, 2])) > 0.1


def test_circle_body_rates_are_not_printed_eq_9():
    """PHYSICS.md: circle A = 0.5 m, W = 4 rad/s, t = 0.3 s: vee(R^T R_dot) = (1.13, 2.26, -1.65),
    the printed eq. (9) gives (-0.77, 2.90, 0.32)."""
    p, t = circle(0.5, 4.0), 0.3
    ni = nominal_inputs(p, FMA, [t])
    np.testing.assert_allclose(ni.body_rates[0], [1.13, 2.26, -1.65], rtol=0, atol=ATOL_PRINTED)
    _, beta, gamma = ni.euler[0]
    euler = [nominal_inputs(p, FMA, [t + s * FD_H]).euler[0] for s in (1, -1)]
    d = (euler[0] - euler[1]) / (2 * FD_H)
    printed = printed_eq9(beta, gamma, d[2], d[1], d[0])
    np.testing.assert_allclose(printed, [-0.77, 2.90, 0.32], rtol=0, atol=ATOL_PRINTED)
    assert np.max(np.abs(ni.body_rates[0] - printed)) > 1.0
    # vee(R^T R_dot) from finite differences of R itself
    r0 = ni.attitude[0]
    rdot = (nominal_inputs(p, FMA, [t + FD_H]).attitude[0]
            - nominal_inputs(p, FMA, [t - FD_H]).attitude[0]) / (2 * FD_H)
    np.testing.assert_allclose(vee(r0.T @ rdot), ni.body_rates[0], rtol=0, atol=ATOL_FINITE_DIFFERENCE)


@settings(max_examples=30, deadline=None)
@given(flyable_primitives(), yaw_profiles(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=5))
def test_body_rates_are_vee_RT_Rdot_and_w_dot_their_derivative(p, yaw, u):
    vehicle = FMA
    t = p.t0 + p.duration * np.array(u)
    ni = nominal_inputs(p, vehicle, t, yaw=yaw)
    up, down = nominal_inputs(p, vehicle, t + FD_H, yaw=yaw), nominal_inputs(p, vehicle, t - FD_H, yaw=yaw)
    rdot = (up.attitude - down.attitude) / (2 * FD_H)
    for i in range(t.size):
        skew = ni.attitude[i].T @ rdot[i]
        np.testing.assert_allclose(skew, -skew.T, rtol=0, atol=2 * ATOL_FINITE_DIFFERENCE)
        np.testing.assert_allclose(ni.body_rates[i], vee(skew), rtol=0, atol=ATOL_FINITE_DIFFERENCE)
    wdot = (up.body_rates - down.body_rates) / (2 * FD_H)
    np.testing.assert_allclose(ni.angular_acceleration, wdot, rtol=0, atol=10 * ATOL_FINITE_DIFFERENCE)


# -- forward simulation ---------------------------------------------------------------------------
@pytest.mark.parametrize("vehicle", [FMA, CF2], ids=lambda v: v.name)
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=flyable_primitives(max_harmonics=2, omegas=st.floats(1.0, 3.0)),
       yaw=yaw_profiles(omegas=st.floats(1.0, 3.0)))
def test_forward_simulation_flies_the_primitive(vehicle, p, yaw):
    t, x = simulate(p, vehicle, yaw)
    err = np.max(np.abs(x[:, :3] - p.derivative(t, 0)))
    assert err <= ATOL_FLOWN_POSITION, f"flown position off by {err:.3g} m"
    # the flown attitude stays the nominal one too
    ni = nominal_inputs(p, vehicle, t, yaw=yaw)
    np.testing.assert_allclose(x[:, 6:15].reshape(-1, 3, 3), ni.attitude, rtol=0,
                               atol=1e3 * ATOL_FLOWN_POSITION)


@pytest.mark.parametrize("p,yaw", [(figure1(), 0.0), (circle(0.5, 4.0), 0.0),
                                   (side_to_side(0.5, 5.0), 0.3),
                                   (figure1(), FourierYaw(2 * math.pi / 10, 0.2, np.array([0.8]),
                                                          np.array([0.3])))],
                         ids=["figure1", "circle", "side_to_side", "figure1-yawing"])
def test_forward_simulation_paper_primitives(p, yaw):
    t, x = simulate(p, FMA, yaw)
    err = np.max(np.abs(x[:, :3] - p.derivative(t, 0)))
    assert err <= ATOL_FLOWN_POSITION, f"flown position off by {err:.3g} m"


def test_forward_simulation_notices_a_small_error_in_the_rotor_forces():
    """The reference is not vacuous: a pitch-torque error of 1e-4 m/s^2 on rotors 1 and 3 moves the
    flown path by far more than ATOL_FLOWN_POSITION over Fig. 1's 10 s (open loop, the attitude
    error integrates twice into position)."""
    p = figure1()
    t, x = simulate(p, FMA, 0.0, perturb=np.array([1e-4, 0.0, -1e-4, 0.0]))
    assert np.max(np.abs(x[:, :3] - p.derivative(t, 0))) > 1e3 * ATOL_FLOWN_POSITION


# -- numeric jets vs the CasADi function ------------------------------------------------------------
def _casadi_eval(vehicle, p, t, yaw):
    d = p.derivatives(t, 4)
    args = [d[2].T, d[3].T, d[4].T]
    if isinstance(yaw, FourierYaw):
        fn = casadi_rigid_body(vehicle, yaw=None)
        args.append(yaw.derivatives(t, 2))
    else:
        fn = casadi_rigid_body(vehicle, yaw=float(yaw))
    thrust, motors, cos_roll = fn.map(t.size)(*args)
    return np.asarray(thrust).ravel(), np.asarray(motors).T, np.asarray(cos_roll).ravel()


@pytest.mark.parametrize("vehicle", [FMA, FMA_INF, CF2, FMA_X], ids=lambda v: v.name)
@settings(max_examples=15, deadline=None)
@given(p=flyable_primitives(), yaw=yaw_profiles(),
       u=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8))
def test_casadi_function_equals_numeric_jets(vehicle, p, yaw, u):
    t = p.t0 + p.duration * np.array(u)
    ni = nominal_inputs(p, vehicle, t, yaw=yaw)
    thrust, motors, cos_roll = _casadi_eval(vehicle, p, t, yaw)
    np.testing.assert_allclose(thrust, ni.thrust, rtol=0, atol=ATOL_CASADI)
    np.testing.assert_allclose(motors, ni.motor_forces, rtol=0, atol=ATOL_CASADI)
    np.testing.assert_allclose(cos_roll, ni.cos_roll, rtol=0, atol=ATOL_CASADI)


def test_casadi_function_signature():
    fn = casadi_rigid_body(FMA)
    assert fn.n_in() == 3 and fn.n_out() == 3
    assert fn.size1_out(1) == 4
    fy = casadi_rigid_body(FMA, yaw=None)
    assert fy.n_in() == 4 and fy.size1_in(3) == 3


# -- k = inf, "x" configuration -------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(p=flyable_primitives(), yaw=yaw_profiles(), u=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6))
def test_k_inf_changes_only_the_yaw_torque_share(p, yaw, u):
    """k = inf (Fig. 6): same thrust, rates and roll/pitch torques; the yaw torque costs no force,
    so f1 - f2 + f3 - f4 = 0; with finite k that difference is tau_z / (m k)."""
    t = p.t0 + p.duration * np.array(u)
    fin, inf = nominal_inputs(p, FMA, t, yaw=yaw), nominal_inputs(p, FMA_INF, t, yaw=yaw)
    np.testing.assert_allclose(inf.thrust, fin.thrust, rtol=0, atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(inf.body_rates, fin.body_rates, rtol=0, atol=ATOL_CLOSED_FORM)
    for fi, ff, w, wd in zip(inf.motor_forces, fin.motor_forces, fin.body_rates,
                             fin.angular_acceleration):
        np.testing.assert_allclose(rotor_torque(FMA, fi)[:2], rotor_torque(FMA, ff)[:2], rtol=0,
                                   atol=ATOL_CLOSED_FORM)
        assert np.sum(fi) == pytest.approx(np.sum(ff), abs=ATOL_CLOSED_FORM)
        assert fi[0] - fi[1] + fi[2] - fi[3] == pytest.approx(0.0, abs=ATOL_CLOSED_FORM)
        # eq. (11), third row, with the body rates and w_dot: tau_z = Iz w_dot_z + (Iy - Ix) w_x w_y
        ix, iy, iz = FMA.inertia
        tau_z = iz * wd[2] + (iy - ix) * w[0] * w[1]
        assert rotor_torque(FMA, ff)[2] == pytest.approx(tau_z, abs=ATOL_CLOSED_FORM)


def test_side_to_side_needs_no_yaw_torque():
    """gamma = 0 and w_z = 0 on the side-to-side motion: k does not matter (Fig. 4 has one boundary)."""
    p = side_to_side(0.5, 6.0)
    t = np.linspace(0, p.period, 41)
    np.testing.assert_allclose(nominal_inputs(p, FMA_INF, t).motor_forces,
                               nominal_inputs(p, FMA, t).motor_forces, rtol=0, atol=ATOL_CLOSED_FORM)


def test_x_configuration_hover_and_pitch_share_two_rotors():
    """In "x" a pure pitch torque is shared by two pairs of rotors: tau_y = L/sqrt2 (-F1 + F2 + F3 - F4)."""
    p = side_to_side(0.5, 6.0)
    t = np.linspace(0, p.period, 41)
    plus, x = nominal_inputs(p, FMA, t), nominal_inputs(p, FMA_X, t)
    np.testing.assert_allclose(x.thrust, plus.thrust, rtol=0, atol=ATOL_CLOSED_FORM)
    for fx, fp in zip(x.motor_forces, plus.motor_forces):
        np.testing.assert_allclose(rotor_torque(FMA_X, fx), rotor_torque(FMA, fp), rtol=0,
                                   atol=ATOL_CLOSED_FORM)
    # rotors 1, 4 (front, +x side) share the load, as do 2, 3
    np.testing.assert_allclose(x.motor_forces[:, 0], x.motor_forces[:, 3], rtol=0, atol=ATOL_CLOSED_FORM)
    np.testing.assert_allclose(x.motor_forces[:, 1], x.motor_forces[:, 2], rtol=0, atol=ATOL_CLOSED_FORM)
