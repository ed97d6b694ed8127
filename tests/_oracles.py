"""Independent references the tests share: the rigid body flown open loop by scipy's DOP853, the
rotor geometry, and hypothesis strategies of primitives a quadrotor can fly.

Nothing here uses quadopt.physics.dynamics' formulas: only the inputs under test (rotor forces,
rotor-speed commands) and the initial nominal state come from quadopt.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from quadopt import FourierPrimitive, Vehicle
from quadopt.physics.dynamics import nominal_inputs

G = 9.81  # the paper's gravity (Sec. III-A), written here so the reference does not import it
#: DOP853 rtol = atol of the forward simulations: their own error is far below the tolerances on
#: the flown position.
SIM_TOL = 1e-12

# (tiny non-zero coefficients only exercise floating-point underflow)
coef = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False).map(
    lambda x: 0.0 if abs(x) < 1e-100 else x)


@st.composite
def bounded_primitives(draw, harmonics: tuple[int, int], acc_fraction: float, omegas: Any,
                       offsets: Any = None, t0s: Any = None) -> FourierPrimitive:
    """Random eq. (2) primitives with |s_ddot| <= acc_fraction * g, so the thrust stays >= (1 -
    acc_fraction) g.

    ``harmonics``: the range of N; ``offsets``: a strategy of each a0 component (None: a0 = 0);
    ``t0s``: of the start time, s (default uniform in [-3, 3]).
    """
    n = draw(st.integers(*harmonics))
    omega = draw(omegas)
    a = np.array(draw(st.lists(coef, min_size=3 * n, max_size=3 * n))).reshape(n, 3)
    b = np.array(draw(st.lists(coef, min_size=3 * n, max_size=3 * n))).reshape(n, 3)
    k = np.arange(1, n + 1)
    bound = float(np.sum((k * omega) ** 2 * (np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1))))
    if bound > 0:
        s = min(1.0, acc_fraction * G / bound)
        a, b = a * s, b * s
    a0 = np.zeros(3) if offsets is None else draw(st.lists(offsets, min_size=3, max_size=3))
    return FourierPrimitive(omega, a0, a, b, t0=draw(st.floats(-3.0, 3.0) if t0s is None else t0s))


def hat(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotor_torque(vehicle: Vehicle, F: np.ndarray) -> np.ndarray:
    """Torque (N m) of rotor thrusts F (N) from the rotor geometry, eqs. (10), (11).

    "plus": eq. (11) as printed. "x": the same rotors turned by +45 deg (rotor 1 between +x and +y).
    Drag torque k F_i.
    """
    L = vehicle.arm_length
    if vehicle.configuration == "plus":
        tx, ty = L * (F[1] - F[3]), L * (F[2] - F[0])
    else:
        c = L / math.sqrt(2.0)
        tx, ty = c * (F[0] + F[1] - F[2] - F[3]), c * (-F[0] + F[1] + F[2] - F[3])
    return np.array([tx, ty, vehicle.k * (F[0] - F[1] + F[2] - F[3])])


def _fly(p: Any, vehicle: Vehicle, yaw: Any, inputs: Callable, extra0: list, n_eval: int,
         duration: float | None, tol: float):
    """Integrate position, velocity, R (row-major 9), w and the extra states from the nominal state
    at ``p.t0``. ``inputs(t, x) -> (thrust per mass m/s^2, rotor thrusts N, extra derivatives)``.
    Translation by eq. (7); rotation by R_dot = R [w]x and I w_dot = tau - w x I w (eq. 11)."""
    inertia = np.asarray(vehicle.inertia, dtype=float)
    t0 = p.t0
    init = nominal_inputs(p, vehicle, [t0], yaw=yaw)
    x0 = np.concatenate([p.derivative(t0, 0), p.derivative(t0, 1), init.attitude[0].ravel(),
                         init.body_rates[0], *[e(init) for e in extra0]])

    def rhs(t, x):
        thrust, F, extra = inputs(t, x)
        r = x[6:15].reshape(3, 3)
        w = x[15:18]
        acc = r[:, 2] * thrust - np.array([0.0, 0.0, G])
        wdot = (rotor_torque(vehicle, F) - np.cross(w, inertia * w)) / inertia  # N m / kg m^2
        return np.concatenate([x[3:6], acc, (r @ hat(w)).ravel(), wdot, extra])

    t_end = t0 + (p.duration if duration is None else duration)
    t_eval = np.linspace(t0, t_end, n_eval)
    sol = solve_ivp(rhs, (t0, t_end), x0, method="DOP853", rtol=tol, atol=tol, t_eval=t_eval)
    assert sol.success, sol.message
    return t_eval, sol.y.T


def simulate(p, vehicle, yaw, n_eval=33, perturb=None):
    """Fly the rigid body open loop over one duration of ``p`` from its initial nominal state.

    State: position, velocity, R (row-major 9), w. Thrust f = sum f_i (eq. 8); torques from the
    rotor forces by the rotor geometry. Only the rotor forces come from quadopt (the inputs being
    tested). ``perturb`` (4,) m/s^2 is added to them, to show that the reference notices a wrong input.
    """
    def inputs(t, x):
        f = nominal_inputs(p, vehicle, [t], yaw=yaw).motor_forces[0]
        if perturb is not None:
            f = f + perturb
        return np.sum(f), vehicle.mass * np.asarray(f), np.zeros(0)

    return _fly(p, vehicle, yaw, inputs, [], n_eval, None, SIM_TOL)


def simulate_with_lag(p, vehicle, yaw, n_eval=33, *, commander=None, duration=None, tol=SIM_TOL):
    """Fly the rigid body with lagging motors, open loop, over one duration of ``p``.

    State: position, velocity, R (row-major 9), w, rotor speeds (4, rad/s). The motors follow
    ``omega' = (cmd - omega) / tau``; thrust ``F_i = k_eta omega_i^2`` along body z; torques from
    the rotor geometry with drag torque k F_i; ``I w' = tau - w x I w``. Only the commands come from
    quadopt (and the initial state, the nominal one at t0). ``commander``: the vehicle whose
    commands drive the motors (default ``vehicle``; another to show that the reference notices them).
    """
    commander = vehicle if commander is None else commander

    def inputs(t, x):
        cmd = nominal_inputs(p, commander, [t], yaw=yaw).rotor_speed_commands[0]
        speeds = x[18:22]
        F = vehicle.k_eta * speeds**2
        return np.sum(F) / vehicle.mass, F, (cmd - speeds) / vehicle.tau

    return _fly(p, vehicle, yaw, inputs, [lambda init: init.rotor_speeds[0]], n_eval, duration, tol)
