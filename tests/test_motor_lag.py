"""Motor lag and the flight stack's yaw (issue 10) against references that do not use the jets.

- A forward simulation of the rigid body *with* first-order motor lag (rotorpy's motor model,
  ``omega_i' = (omega_cmd,i - omega_i) / tau``, thrust ``k_eta omega_i^2``), driven only by the
  computed rotor speed commands, integrated with scipy's DOP853: it flies the primitive.
- Finite differences of the rotor forces and speeds: the rates and the commands.
- The heading attitude written as rotorpy's SE3Control writes it (b3, c1, b2, b1).
- ``tau = 0`` gives today's numbers, recorded from commit 5275130 (before this work).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from _oracles import G, bounded_primitives, simulate_with_lag
from quadopt import FourierPrimitive, FourierYaw, Vehicle, circle, figure1, side_to_side
from quadopt.checking import check, margin_signals
from quadopt.optimisation import max_amplitude
from quadopt.physics.dynamics import nominal_inputs
from quadopt.trajectories.fourier import as_yaw

#: The issue's requirement: the flown position within 1e-6 m of the primitive over a period.
#: DOP853 at rtol = atol = _oracles.SIM_TOL keeps its own error far below that.
ATOL_FLOWN_POSITION = 1e-6
#: The issue's requirement for heading vs Z-Y-X Euler on the side-to-side motion.
ATOL_SAME_CONVENTION = 1e-9
#: Central differences with step FD_H on signals whose third derivative is O(1e4) per s^3 in
#: their units (rotor speeds ~2e3 rad/s): truncation ~ FD_H^2 / 6 * 1e4, rounding ~ 1e-13 / FD_H.
FD_H = 1e-5
RTOL_FINITE_DIFFERENCE = 1e-6
#: Values recorded from commit 5275130 and the numbers computed now: same arithmetic, same order.
RTOL_RECORDED = 1e-13
#: Closed forms and rotation matrices in double precision.
ATOL_ROTATION = 1e-12

# tau = 0.072 s, heading; the rigid body without rotor drag (with it: test_rotor_drag.py)
CF2 = Vehicle.preset("crazyflie2").replace(rotor_drag=False)
CF2_EULER = CF2.replace(yaw_convention="euler_zyx")
FMA = Vehicle.preset("fma2011")
# the paper's vehicle with a lagging motor and a made-up thrust coefficient (the lag limits in
# the normalised forces do not depend on k_eta; the rad/s numbers do)
FMA_LAG = FMA.replace(tau=0.05, k_eta=1e-5, name="fma2011_lag")

GENTLE_OMEGAS = st.floats(1.0, 4.0)


def gentle_primitives(omegas=GENTLE_OMEGAS):
    """Random eq. (2) primitives with |s_ddot| <= 0.3 g, so every rotor keeps pushing."""
    return bounded_primitives((1, 2), 0.3, omegas, t0s=st.floats(-2.0, 2.0))


yaws = st.one_of(st.floats(-math.pi, math.pi),
                 st.builds(lambda w, a0, a1, b1: FourierYaw(w, a0, [a1], [b1]), st.floats(1.0, 3.0),
                           st.floats(-math.pi, math.pi), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))


@pytest.mark.parametrize("vehicle", [CF2, CF2_EULER, FMA_LAG], ids=["cf2-heading", "cf2-euler", "fma-lag"])
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=gentle_primitives(), yaw=yaws)
def test_forward_simulation_with_motor_lag_flies_the_primitive(vehicle, p, yaw):
    t = np.linspace(p.t0, p.t0 + p.duration, 64)
    assume(np.min(nominal_inputs(p, vehicle, t, yaw).motor_forces) > 0.2)  # rotors keep turning
    t, x = simulate_with_lag(p, vehicle, yaw)
    err = np.max(np.abs(x[:, :3] - p.derivative(t, 0)))
    assert err <= ATOL_FLOWN_POSITION, f"flown position off by {err:.3g} m"


def test_forward_simulation_with_lag_notices_uncommanded_lag():
    """The reference is not vacuous: driven by the rotor speeds themselves (as if tau = 0), the
    lagging motors fall behind and the flown circle leaves the primitive by far more."""
    p = circle(0.3, 4.0)
    fake = CF2.replace(tau=1e-9)  # its commands are the speeds, but the simulated lag is CF2's

    _, x = simulate_with_lag(p, CF2, 0.0, n_eval=2, commander=fake, duration=0.5, tol=1e-10)
    assert np.max(np.abs(x[-1, :3] - p.derivative(p.t0 + 0.5, 0))) > 1e3 * ATOL_FLOWN_POSITION


# -- rates and commands against finite differences ---------------------------------------------------
@pytest.mark.parametrize("vehicle", [CF2, FMA_LAG], ids=lambda v: v.name)
@settings(max_examples=10, deadline=None)
@given(p=gentle_primitives(), yaw=yaws, u=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=5))
def test_rates_and_commands_are_the_derivatives(vehicle, p, yaw, u):
    t = p.t0 + p.duration * np.array(u)
    ni = nominal_inputs(p, vehicle, t, yaw)
    assume(np.min(ni.motor_forces) > 0.2)
    up, down = nominal_inputs(p, vehicle, t + FD_H, yaw), nominal_inputs(p, vehicle, t - FD_H, yaw)
    rate = (up.motor_forces - down.motor_forces) / (2 * FD_H)
    scale = np.max(np.abs(ni.motor_force_rates)) + 1.0
    np.testing.assert_allclose(ni.motor_force_rates, rate, rtol=0, atol=RTOL_FINITE_DIFFERENCE * scale)
    speed_rate = (up.rotor_speeds - down.rotor_speeds) / (2 * FD_H)
    cmd = ni.rotor_speeds + vehicle.tau * speed_rate  # omega_cmd = omega + tau omega'
    np.testing.assert_allclose(ni.rotor_speed_commands, cmd, rtol=0,
                               atol=RTOL_FINITE_DIFFERENCE * np.max(ni.rotor_speeds))
    np.testing.assert_allclose(ni.rotor_speeds, np.sqrt(vehicle.mass * ni.motor_forces / vehicle.k_eta),
                               rtol=1e-14)


@settings(max_examples=10, deadline=None)
@given(p=gentle_primitives(omegas=st.floats(4.0, 12.0)), yaw=yaws,
       u=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6))
def test_command_margins_are_the_speed_limits(p, yaw, u):
    """The checker's command rows ``sqrt(f_max) sqrt(f) - u`` and ``u - sqrt(f_min) sqrt(f)`` have the
    sign of ``omega_max - omega_cmd`` and ``omega_cmd - omega_min`` (rad/s, from nominal_inputs),
    and equal ``sqrt(f) (omega_lim - omega_cmd) / sqrt(m / k_eta)`` (the derivation's last step)."""
    veh = CF2.with_margin(0.3)  # f_min > 0, so both sides of the band are exercised
    t = p.t0 + p.duration * np.array(u)
    ni = nominal_inputs(p, veh, t, yaw)
    assume(np.min(ni.motor_forces) > 0.05)
    rows = margin_signals(p, veh, t, as_yaw(yaw), 2)[0]
    root = np.sqrt(ni.motor_forces).T
    s = math.sqrt(veh.mass / veh.k_eta)
    np.testing.assert_allclose(rows[10:18:2], root * (veh.rotor_speed_max - ni.rotor_speed_commands.T) / s,
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rows[11:18:2], root * (ni.rotor_speed_commands.T - veh.rotor_speed_min) / s,
                               rtol=1e-9, atol=1e-9)


# -- the flight stack's yaw -----------------------------------------------------------------------------
def se3_attitude(acc: np.ndarray, psi: float) -> np.ndarray:
    """rotorpy's SE3Control (controllers/quadrotor_control.py): b3 = normalize(F_des), c1 =
    (cos psi, sin psi, 0), b2 = normalize(b3 x c1), b1 = b2 x b3, R = [b1 b2 b3]."""
    b3 = (acc + [0.0, 0.0, G]) / np.linalg.norm(acc + [0.0, 0.0, G])
    c1 = np.array([math.cos(psi), math.sin(psi), 0.0])
    b2 = np.cross(b3, c1) / np.linalg.norm(np.cross(b3, c1))
    return np.column_stack([np.cross(b2, b3), b2, b3])


@settings(max_examples=20, deadline=None)
@given(p=gentle_primitives(), psi=st.floats(-math.pi, math.pi), u=st.floats(0.0, 1.0))
def test_heading_attitude_is_rotorpys(p, psi, u):
    t = p.t0 + p.duration * u
    ni = nominal_inputs(p, CF2, [t], psi)
    np.testing.assert_allclose(ni.attitude[0], se3_attitude(p.derivative(t, 2), psi), rtol=0,
                               atol=ATOL_ROTATION)


@pytest.mark.parametrize("vehicle", [CF2, FMA.replace(yaw_convention="heading")], ids=["cf2", "fma"])
def test_heading_equals_euler_for_side_to_side_and_differs_for_the_circle(vehicle):
    euler = vehicle.replace(yaw_convention="euler_zyx")
    t = np.linspace(0.0, 2.0, 401)
    s2s = side_to_side(0.4, 5.0)
    np.testing.assert_allclose(nominal_inputs(s2s, vehicle, t).motor_forces,
                               nominal_inputs(s2s, euler, t).motor_forces, rtol=0, atol=ATOL_SAME_CONVENTION)
    np.testing.assert_allclose(nominal_inputs(s2s, vehicle, t).attitude,
                               nominal_inputs(s2s, euler, t).attitude, rtol=0, atol=ATOL_SAME_CONVENTION)
    c = circle(0.4, 5.0)
    diff = np.max(np.abs(nominal_inputs(c, vehicle, t).motor_forces
                         - nominal_inputs(c, euler, t).motor_forces))
    # the Euler yaw 0 turns the body about z (w_z = -sin(gamma) beta' != 0, PHYSICS.md), the
    # heading holds b1 in the heading's plane: different yaw torque, different rotor forces
    assert diff > 1e-2, diff


# -- tau = 0 is today's model -------------------------------------------------------------------------
#: check(...).margin and bounds, max_amplitude and nominal rotor forces at commit 5275130.
RECORDED = {
    "figure1": (2.2115205485299705, [13.208185194641318, 8.866725184174411, 3.294645919499976,
                                     2.2115205485299705]),
    "circle": (1.3241451907724198, [11.341560127725058, 11.97843987227494, 1.3612311075723227,
                                    1.5204510437097931]),
    "s2s": (-3.8569463038528293, [6.3272497895771735, 9.13, 0.0694460918141413, -3.856946303852828]),
}


@pytest.mark.parametrize("name,p,yaw", [("figure1", figure1(), 0.0), ("circle", circle(0.5, 4.0), 0.0),
                                        ("s2s", side_to_side(0.3, 7.0), 0.4)])
def test_tau_zero_reproduces_the_recorded_numbers(name, p, yaw):
    r = check(p, FMA.replace(tau=0.0), yaw)
    margin, first = RECORDED[name]
    assert r.margin == pytest.approx(margin, rel=RTOL_RECORDED)
    np.testing.assert_allclose([b.margin for b in r.bounds[:4]], first, rtol=RTOL_RECORDED)
    assert len(r.bounds) == 10 and r.command_margin is None


def test_tau_zero_reproduces_the_recorded_amplitudes_and_forces():
    assert max_amplitude(side_to_side(1.0, 8.0), FMA) == pytest.approx(0.3051320059847118, rel=1e-9)
    assert max_amplitude(circle(1.0, 6.0), FMA) == pytest.approx(0.20196627182236576, rel=1e-9)
    np.testing.assert_allclose(nominal_inputs(circle(0.5, 4.0), FMA, [0.1, 0.3]).motor_forces,
                               [[2.424836554492116, 3.7430451770909454, 2.6678789127907425,
                                 3.8226792279011366],
                                [1.855110747643871, 4.160512196132879, 2.064639277651427,
                                 4.578177650846764]], rtol=RTOL_RECORDED)


# -- the lag-aware boundary, certified --------------------------------------------------------------
#: The certified boundaries agree with the checker to this (max_amplitude's RTOL_CERTIFY).
RTOL_CERTIFY = 1e-6
#: Dense brute force (nominal_inputs, numpy jets: not the checker's kernel) on BRUTE_SAMPLES
#: samples: its minimum overestimates the true one by at most max|m''| h^2 / 8 ~ 1e-7 m/s^2 here.
BRUTE_SAMPLES = 200_001
ATOL_BRUTE = 1e-6


def command_slack_brute(p, vehicle, yaw=0.0):
    """Smallest command slack over a dense grid, from the rotor forces and their rates alone."""
    t = np.linspace(p.t0, p.t0 + p.duration, BRUTE_SAMPLES)
    ni = nominal_inputs(p, vehicle, t, yaw)
    f, u = ni.motor_forces, ni.motor_forces + 0.5 * vehicle.tau * ni.motor_force_rates
    return min(float(np.min(np.sqrt(f * vehicle.f_max) - u)), float(np.min(u - np.sqrt(f * vehicle.f_min))))


@pytest.mark.parametrize("shape", [side_to_side(1.0, 10.0), circle(1.0, 10.0), figure1().with_omega(3.0)],
                         ids=["side_to_side", "circle", "figure1"])
def test_lag_boundary_is_certified_on_both_sides(shape):
    a = max_amplitude(shape, CF2)
    inside, outside = check(shape.scaled(a), CF2), check(shape.scaled(a * (1 + RTOL_CERTIFY)), CF2)
    assert inside.feasible and not outside.feasible
    assert outside.binding.kind == "command", str(outside)
    # the paper's model of the same vehicle allows more: the lag is what binds
    assert max_amplitude(shape, CF2.replace(tau=0.0)) > a * 1.05
    # the checker's command margin is the dense brute force's (an independent path)
    brute = command_slack_brute(shape.scaled(a * (1 + RTOL_CERTIFY)), CF2)
    assert outside.command_margin == pytest.approx(brute, abs=ATOL_BRUTE)


def test_lag_violation_between_samples_is_found():
    """Fig. 1's shape at 3 rad/s: 64 samples a period (any phase) pass amplitudes up to ~2 % above
    the lag-aware boundary; the checker rejects them, at the command limit."""
    shape = figure1().with_omega(3.0)
    a = max_amplitude(shape, CF2)
    a_mid = a * 1.01
    t = shape.t0 + shape.duration * (np.arange(64) + 0.37) / 64
    sampled = margin_signals(shape.scaled(a_mid), CF2, t, as_yaw(0.0), 2)[0][:18]
    assert np.min(sampled) > 0, "the samples see no violation"
    rep = check(shape.scaled(a_mid), CF2)
    assert not rep.feasible and rep.binding.kind == "command"
    assert rep.binding.margin == pytest.approx(command_slack_brute(shape.scaled(a_mid), CF2), abs=ATOL_BRUTE)
    assert rep.binding.speed > CF2.rotor_speed_max  # the command asks for more than 2500 rad/s
    assert "motor lag" in str(rep) and "rad/s" in str(rep)


#: Samples a check of one period of a side-to-side motion takes on the Crazyflie (a few hundred):
#: a grid that splits to the sample limit (Limits.check_samples = 200000) is far above it.
GRID_BUDGET = 2_000
#: Dense brute force of the rotor forces (nominal_inputs on BRUTE_SAMPLES samples, f'' ~ 2e3 m/s^4
#: at 19 rad/s): its minimum overestimates the true one by at most f'' h^2 / 8 ~ 1e-9 m/s^2.
ATOL_FORCE_BRUTE = 1e-6


@pytest.mark.parametrize("vehicle", [CF2, Vehicle.preset("crazyflie2")], ids=["no drag", "drag"])
def test_a_rotor_pushed_below_zero_gets_a_verdict_not_an_exhausted_grid(vehicle):
    """Far above the lag-aware boundary (what a boundary search probes) rotors 1 and 3 are asked for
    negative forces. There the command rows hold sqrt(f_i), whose derivative has no bound as
    f_i -> 0: the grid used to split to its sample limit and report "not certified" (107001
    samples, 3 s a check), and the proof could not close on those rows either. The path is
    infeasible by eq. (12) wherever that happens, so the command rows need no refinement there: an
    infeasible verdict with its true force minimum, every other row proven."""
    p = side_to_side(0.04536021, 19.052631578947366)
    rep = check(p, vehicle)
    assert not rep.feasible and rep.singular is None, str(rep)
    assert rep.effort.samples < GRID_BUDGET
    t = np.linspace(p.t0, p.t0 + p.duration, BRUTE_SAMPLES)
    f_low = nominal_inputs(p, vehicle, t).motor_forces.min()
    assert f_low < vehicle.f_min
    rotor_min = min(b.margin for b in rep.bounds if b.kind == "force" and b.bound == "min")
    assert rotor_min == pytest.approx(f_low - vehicle.f_min, abs=ATOL_FORCE_BRUTE)
    # the thrust and force rows keep proven lower bounds at their margins (CERT_TOL)
    for b in rep.bounds:
        if b.kind != "command":
            assert b.margin - ATOL_FORCE_BRUTE <= b.lower <= b.margin


def test_feasible_paths_keep_their_grid_to_the_bit(monkeypatch):
    """The command rows are exempt from the grid's refinement and the proof's tightening only where
    a rotor already violates eq. (12): a feasible check never meets one, so its report is the one
    without the exemptions."""
    from quadopt.checking import _extrema, _grid

    shape = side_to_side(1.0, 10.0)
    p = shape.scaled(max_amplitude(shape, CF2))
    with_rule = check(p, CF2)
    monkeypatch.setattr(_grid, "_drop_undefined_commands", lambda *a: None)
    monkeypatch.setattr(_extrema, "_exempt_undefined_commands", lambda *a: None)
    without = check(p, CF2)
    assert with_rule.feasible and without.feasible
    assert [(b.margin, b.time) for b in with_rule.bounds] == [(b.margin, b.time) for b in without.bounds]
    assert with_rule.effort == without.effort


def test_vertical_bounce_lower_command_limit_closed_form():
    """z = A cos(W t): every rotor at f = (g - A W^2 cos)/4 with f' = A W^3 sin / 4, so
    u = f + (tau/2) f' has its minimum (g - A W^2 sqrt(1 + (tau W / 2)^2)) / 4: with f_min = 0 the
    command limit u >= 0 (omega_cmd >= 0) gives A = g / (W^2 sqrt(1 + (tau W / 2)^2)), below the
    free fall at A = g / W^2 that bounds the paper's model."""
    veh = CF2.with_limits(f_max=12.0)  # a strong vehicle: the lower limit binds first
    for w in (3.0, 8.0, 15.0):
        shape = FourierPrimitive(w, np.zeros(3), [[0.0, 0.0, 1.0]], [[0.0, 0.0, 0.0]])
        expected = G / (w**2 * math.sqrt(1.0 + (veh.tau * w / 2) ** 2))
        a = max_amplitude(shape, veh)
        assert a == pytest.approx(expected, rel=2 * RTOL_CERTIFY)
        rep = check(shape.scaled(a * (1 + RTOL_CERTIFY)), veh)
        assert rep.binding.kind == "command" and rep.binding.bound == "min", str(rep)
        assert rep.force_margin > 0  # every rotor still pushes: only the command fails


# -- a reserve on every entry point -----------------------------------------------------------------
def test_margin_on_check_and_max_amplitude_is_the_narrowed_vehicle():
    p = circle(0.4, 4.0)
    assert check(p, FMA, margin=0.3).bounds == check(p, FMA.with_margin(0.3)).bounds
    assert check(p, FMA, margin=0.3).force_margin == pytest.approx(check(p, FMA).force_margin - 0.3, abs=1e-9)
    shape = side_to_side(1.0, 8.0)
    a = max_amplitude(shape, CF2, margin=0.2)
    assert a == max_amplitude(shape, CF2.with_margin(0.2))
    assert check(shape.scaled(a), CF2.with_margin(0.2)).feasible
    assert a < max_amplitude(shape, CF2)


def test_repair_poses_the_command_limits_and_is_certified():
    """Fig. 1's shape at 3 rad/s, 0.14 m: feasible for the paper's model of the Crazyflie, not with
    its 72 ms motors. The repair's NLP carries the command rows: its answer is certified by the
    checker against the lagging vehicle and is no farther than the best pure scaling."""
    from quadopt.optimisation import repair

    intent = figure1().with_omega(3.0).scaled(0.14)
    assert check(intent, CF2.replace(tau=0.0)).feasible and not check(intent, CF2).feasible
    r = repair(intent, CF2, fixed=("omega",))
    scaled = repair(intent, CF2, fixed=("shape",))
    assert r.status == "repaired" and check(r.primitive, CF2).feasible
    assert r.report.binding.kind == "command"
    assert r.distance <= scaled.distance * (1 + 1e-9)


def test_compiled_and_numpy_backends_agree_with_lag_and_heading(monkeypatch):
    """The compiled kernel's lag-and-heading variant and the numpy jets: one expression graph."""
    from quadopt.physics import _kernel

    if _kernel.kernel(3, _kernel.variant_of(CF2)) is None:
        pytest.fail("the compiled evaluator is unavailable on this machine (no C compiler?)")
    cases = [(figure1().with_omega(3.0).scaled(0.12), 0.3),
             (circle(0.1, 9.0), FourierYaw(9.0, 0.2, [0.3], [0.1]))]
    compiled = [check(p, CF2, y) for p, y in cases]
    monkeypatch.setenv("QUADOPT_BACKEND", "numpy")
    assert _kernel.kernel(3, _kernel.variant_of(CF2)) is None
    for (p, y), rc in zip(cases, compiled):
        rn = check(p, CF2, y)
        assert len(rn.bounds) == 18
        for bc, bn in zip(rc.bounds, rn.bounds):
            assert bc.margin == pytest.approx(bn.margin, abs=1e-10), bc.quantity
