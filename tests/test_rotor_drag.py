"""Rotor drag (issue 10 item 4) against references that do not use the jets.

- A forward simulation of the rigid body with rotorpy's rotor drag written rotor by rotor
  (``H_i = -omega_h diag(k_d, k_d, k_z) (v_b + w x r_i)`` at each hub, its moment ``r_i x H_i``),
  with every rotor's drag taken at the hover speed as the linear model does, and with the motor
  lag, driven only by the computed rotor speed commands (DOP853): it flies the primitive.
- Without the drag in the commands the same simulation leaves the path (the check is not vacuous).
- Zero drag is the paper's model to the bit; the CasADi function and the compiled kernel are the
  numpy jets; the checker certifies both sides of the drag-aware boundary.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from scipy.integrate import solve_ivp

import quadopt as q
from _oracles import hat, rotor_torque
from quadopt import InvalidInput, Vehicle
from quadopt.checking import check
from quadopt.optimisation import max_amplitude
from quadopt.physics import _kernel
from quadopt.physics.dynamics import (
    casadi_rigid_body,
    nominal_inputs,
    numeric_jets,
    path_jets,
    rigid_body,
)
from quadopt.physics.signals import acceleration_derivatives, signals_from_derivatives
from quadopt.physics.vehicle import ROTOR_AZIMUTHS
from test_motor_lag import gentle_primitives, yaws

G = 9.81  # the paper's gravity (Sec. III-A)

#: The issue's requirement: the flown position within 1e-6 m of the primitive over a period.
ATOL_FLOWN_POSITION = 1e-6
#: DOP853 tolerance: its own error far below ATOL_FLOWN_POSITION.
SIM_TOL = 1e-12
#: The commands without the drag must move the flown path by much more than the requirement.
LEFT_OUT_BY = 1e3 * ATOL_FLOWN_POSITION
#: numpy jets, the CasADi function and the compiled C evaluate the same graph: rounding apart.
ATOL_BACKENDS = 1e-9
#: How far past the certified boundary the checker must say infeasible (the boundary's own
#: certification tolerance is far finer).
OUTSIDE = 1.002

CF2 = Vehicle.preset("crazyflie2")  # tau 72 ms, heading, rotor drag
CF2_EULER = CF2.replace(yaw_convention="euler_zyx")
# the paper's vehicle with lagging motors, a made-up thrust coefficient and rotor drag of the
# Crazyflie's size relative to its mass (d_xy ~ 0.25 1/s): a "plus" frame
FMA_DRAG = Vehicle.preset("fma2011").replace(tau=0.05, k_eta=1e-5, k_d=2e-5, k_z=1.5e-5, rotor_drag=True,
                                             name="fma2011_drag")


def rotor_positions(vehicle: Vehicle) -> np.ndarray:
    """(4, 3) hub positions, m, body frame, quadopt's numbering."""
    az = ROTOR_AZIMUTHS[vehicle.configuration]
    return vehicle.arm_length * np.array([[math.cos(a), math.sin(a), 0.0] for a in az])


def drag_wrench(vehicle: Vehicle, v_body: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """rotorpy's rotor drag (``Multirotor.compute_body_wrench``) with every rotor at the hover speed:
    force (N) and moment (N m) in the body frame, summed rotor by rotor."""
    k = np.diag([vehicle.k_d, vehicle.k_d, vehicle.k_z])
    w_h = math.sqrt(vehicle.mass * G / (4.0 * vehicle.k_eta))
    force, moment = np.zeros(3), np.zeros(3)
    for r in rotor_positions(vehicle):
        h = -w_h * (k @ (v_body + np.cross(w, r)))
        force += h
        moment += np.cross(r, h)
    return force, moment


def simulate(p, vehicle, yaw, commands_of=None, n_eval=33):
    """Fly the rigid body with lagging motors and rotor drag, open loop, over ``p``'s duration.

    State: position, velocity, R (row-major 9), w, rotor speeds. Thrust ``k_eta omega_i^2`` along
    body z, rotor torques from the geometry (``rotor_torque``), the drag of :func:`drag_wrench`;
    only the commands come from quadopt (those of ``commands_of``, default ``vehicle``).
    """
    inertia = np.asarray(vehicle.inertia, dtype=float)
    source = vehicle if commands_of is None else commands_of
    init = nominal_inputs(p, source, [p.t0], yaw=yaw)
    x0 = np.concatenate([p.derivative(p.t0, 0), p.derivative(p.t0, 1), init.attitude[0].ravel(),
                         init.body_rates[0], init.rotor_speeds[0]])

    def rhs(t, x):
        cmd = nominal_inputs(p, source, [t], yaw=yaw).rotor_speed_commands[0]
        r = x[6:15].reshape(3, 3)
        w, speeds = x[15:18], x[18:22]
        F = vehicle.k_eta * speeds**2
        f_drag, m_drag = drag_wrench(vehicle, r.T @ x[3:6], w)
        acc = (r[:, 2] * np.sum(F) + r @ f_drag) / vehicle.mass - np.array([0.0, 0.0, G])
        wdot = (rotor_torque(vehicle, F) + m_drag - np.cross(w, inertia * w)) / inertia
        return np.concatenate([x[3:6], acc, (r @ hat(w)).ravel(), wdot, (cmd - speeds) / vehicle.tau])

    t_eval = np.linspace(p.t0, p.t0 + p.duration, n_eval)
    sol = solve_ivp(rhs, (p.t0, p.t0 + p.duration), x0, method="DOP853", rtol=SIM_TOL, atol=SIM_TOL,
                    t_eval=t_eval)
    assert sol.success, sol.message
    return t_eval, sol.y.T


@pytest.mark.parametrize("vehicle", [CF2, CF2_EULER, FMA_DRAG], ids=["cf2-heading", "cf2-euler", "fma-plus"])
@settings(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=gentle_primitives(), yaw=yaws)
def test_forward_simulation_with_rotor_drag_flies_the_primitive(vehicle, p, yaw):
    t = np.linspace(p.t0, p.t0 + p.duration, 64)
    assume(np.min(nominal_inputs(p, vehicle, t, yaw).motor_forces) > 0.2)  # rotors keep turning
    assume(np.max(np.abs(p.derivatives(t, 1)[1])) > 0.1)  # it moves: the drag is there to fly
    t, x = simulate(p, vehicle, yaw)
    err = np.max(np.abs(x[:, :3] - p.derivative(t, 0)))
    assert err <= ATOL_FLOWN_POSITION, f"flown position off by {err:.3g} m"


def test_the_simulation_notices_drag_left_out_of_the_commands():
    p = q.side_to_side(0.3, 3.0)
    t, x = simulate(p, CF2, 0.0, commands_of=CF2.replace(rotor_drag=False))
    assert np.max(np.abs(x[:, :3] - p.derivative(t, 0))) > LEFT_OUT_BY


def test_zero_drag_is_the_paper_model_to_the_bit():
    # the drag's expressions with zero coefficients give the drag-free numbers exactly, so the
    # default (rotor_drag off) and a vehicle without coefficients change nothing
    p = q.circle(0.4, 5.0)
    t = np.linspace(0.0, p.period, 50)
    v = Vehicle.preset("crazyflie2").replace(rotor_drag=False)
    assert not v.replace(rotor_drag=True, k_d=0.0, k_z=0.0).has_drag
    d = acceleration_derivatives(p, t, 3, CF2)  # derivatives 1..5 (velocity first)
    vel, acc = path_jets(lambda c: d[:, c], 3, 1)

    class ZeroDrag:
        inertia, mass, mixer, yaw_convention = v.inertia, v.mass, v.mixer, v.yaw_convention
        has_drag, drag_force, drag_moment = True, (0.0, 0.0), np.zeros(3)

    with_zero = rigid_body(acc, 0.0, ZeroDrag(), guard=lambda x: np.maximum(x, 1e-18), vel=vel)
    plain = rigid_body(acc, 0.0, v, guard=lambda x: np.maximum(x, 1e-18))
    for a, b in zip(with_zero.motors + (with_zero.thrust,), plain.motors + (plain.thrust,)):
        for ca, cb in zip(a.c, b.c):
            assert np.array_equal(ca, cb)
    ni = nominal_inputs(p, v, t)
    assert np.array_equal(ni.motor_forces, nominal_inputs(p, v.replace(k_d=0.0, k_z=0.0, rotor_drag=True),
                                                          t).motor_forces)


def test_the_linear_model_is_rotorpys_drag_at_hover_speed():
    # Vehicle.drag_force and drag_moment against the rotor-by-rotor sum of drag_wrench
    for vehicle in (CF2, FMA_DRAG):
        rng = np.random.default_rng(3)
        for _ in range(5):
            v_b, w = rng.normal(size=3), rng.normal(size=3)
            force, moment = drag_wrench(vehicle, v_b, w)
            d_xy, d_z = vehicle.drag_force
            np.testing.assert_allclose(force / vehicle.mass, -np.array([d_xy, d_xy, d_z]) * v_b,
                                       rtol=1e-12, atol=0)
            np.testing.assert_allclose(moment / vehicle.mass, -vehicle.drag_moment * w,
                                       rtol=1e-12, atol=1e-20)


@pytest.mark.parametrize("vehicle", [CF2, CF2_EULER, FMA_DRAG], ids=["cf2-heading", "cf2-euler", "fma-plus"])
def test_numpy_casadi_and_compiled_agree_with_drag(vehicle):
    p = q.FourierPrimitive(3.0, [0, 0, 1], [[0.3, -0.2, 0.1], [0.05, 0.1, -0.02]],
                           [[0.1, 0.25, -0.05], [0.0, -0.04, 0.03]])
    t = np.linspace(0.0, p.period, 23)
    d = acceleration_derivatives(p, t, 3, vehicle)
    rb, commands, roots = numeric_jets(d, 0.2, vehicle, 3)
    kern = _kernel.kernel(2, _kernel.variant_of(vehicle))
    if kern is None:
        pytest.fail("no compiled evaluator (a C compiler is part of the test setup)")
    compiled = signals_from_derivatives(d, 0.2, vehicle, 2)
    np.testing.assert_allclose(compiled.motors[0].T, np.column_stack([m.c[0] for m in rb.motors]),
                               rtol=0, atol=ATOL_BACKENDS)
    np.testing.assert_allclose(compiled.commands[0].T, np.column_stack([u.c[0] for u in commands]),
                               rtol=0, atol=ATOL_BACKENDS)
    fn = casadi_rigid_body(vehicle, yaw=0.2, commands=True)
    assert fn.name_in(0) == "vel"
    out = fn.map(t.size)(*(d[:, 3 * k:3 * k + 3].T for k in range(5)))
    np.testing.assert_allclose(np.asarray(out[1]).T, compiled.motors[0].T, rtol=0, atol=ATOL_BACKENDS)
    np.testing.assert_allclose(np.asarray(out[3]).T, compiled.commands[0].T, rtol=0, atol=ATOL_BACKENDS)
    # and the drag moves them: it is not a no-op
    plain = nominal_inputs(p, vehicle.replace(rotor_drag=False), t, yaw=0.2).motor_forces
    assert np.max(np.abs(plain - compiled.motors[0].T)) > 1e3 * ATOL_BACKENDS


@pytest.mark.parametrize("builder, omega", [(q.side_to_side, 11.0), (q.circle, 6.0)],
                         ids=["side_to_side-11", "circle-6"])
def test_checker_certifies_both_sides_of_the_drag_aware_boundary(builder, omega):
    shape = builder(1.0, omega)
    bound = max_amplitude(shape, CF2, omega=omega)
    assert check(shape.scaled(bound), CF2).feasible
    assert not check(shape.scaled(OUTSIDE * bound), CF2).feasible
    plain = max_amplitude(shape, CF2.replace(rotor_drag=False), omega=omega)
    assert bound != plain


def test_rotor_drag_needs_its_coefficients():
    with pytest.raises(InvalidInput, match="k_eta"):
        Vehicle.preset("fma2011").replace(k_d=1e-6, k_z=1e-6, rotor_drag=True)
    with pytest.raises(InvalidInput, match="rotor_drag"):
        Vehicle.preset("crazyflie2").replace(rotor_drag="yes")
    assert not Vehicle.preset("fma2011").has_drag  # the paper's model stays drag-free
    assert Vehicle.preset("crazyflie2").has_drag  # rotorpy's Crazyflie flies with it

