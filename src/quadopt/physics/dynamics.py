"""From the flat outputs to the nominal inputs and rotor forces: the physics, written once.

The path of the data is: position derivatives (flat outputs x, y, z and the Euler yaw alpha)
-> collective thrust and attitude (eqs. 7, 16-17) -> body rates and angular acceleration (from
R itself: ``[w]x = R^T R_dot``) -> torques (eq. 11) -> rotor forces (eqs. 8, 11).

:func:`rigid_body` works on :class:`~quadopt.jet.Jet` coefficients of any type. The checker calls
it with numpy arrays (vectorised over time); the optimisers call it with CasADi symbols through
:func:`casadi_rigid_body`. There is no second copy of these formulas.

Notes
-----
The paper's eq. (9) is not the body-rate map of its own attitude parametrisation, eq. (3), when the
roll angle is non-zero (README: "A note on the paper's eq. (9)"). quadopt never uses eq. (9): the
body rates are ``w = vee(R^T R_dot)`` with R built from the thrust direction and the Euler yaw.
"""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput
from quadopt.physics.jet import Jet, Vec, cross, dot, scale, vdt
from quadopt.physics.vehicle import G, Vehicle, as_vehicle
from quadopt.trajectories.fourier import as_yaw
from quadopt.trajectories.protocols import Trajectory, is_trajectory

#: Below this thrust (m/s^2) or this cos(roll), the attitude is taken as undefined: the numeric
#: path guards its divisions with it and the checker reports such points as infeasible.
SINGULAR_EPS = 1e-9


@dataclasses.dataclass
class RigidBodyJets:
    """Jets of the nominal inputs; order K for thrust and attitude, K-1 rates, K-2 torques/rotors."""

    thrust: Jet
    x_b: Vec
    y_b: Vec
    z_b: Vec
    cos_roll: Jet
    body_rates: Vec
    angular_acceleration: Vec
    torque: Vec
    motors: tuple[Jet, Jet, Jet, Jet]


def rigid_body(acc: Vec, yaw: Jet | float, vehicle: Vehicle,
               guard: Callable[[Any], Any] | None = None) -> RigidBodyJets:
    """Nominal inputs of the rigid body for a given acceleration jet (order K >= 2).

    Parameters
    ----------
    acc : 3 Jets of order K
        Taylor coefficients of the acceleration s_ddot (m/s^2) and its derivatives: K = 2 needs the
        path through snap, which is what the rotor forces depend on.
    yaw : Jet of order K, or float
        Euler yaw alpha, rad (a float is a constant yaw).
    vehicle : Vehicle
    guard : callable, optional
        Applied to the squared thrust and the squared cos(roll) before their square roots; the
        numeric paths pass ``max(x, SINGULAR_EPS**2)`` so that singular points give finite
        numbers (the checker reports them), the optimisers pass nothing.

    Notes
    -----
    Thrust, eq. (17): ``f = || s_ddot + g e3 ||``, ``z_b = (s_ddot + g e3) / f``.
    Attitude R = Rz(alpha) Ry(beta) Rx(gamma), eq. (3): its body x axis lies in the vertical plane
    of the heading ``x_c = (cos alpha, sin alpha, 0)``, so ``x_b = (y_c x z_b) / |y_c x z_b|`` with
    ``y_c = (-sin alpha, cos alpha, 0)`` and ``y_b = z_b x x_b``; ``|y_c x z_b| = cos(gamma)``.
    Body rates ``w = vee(R^T R_dot)``: ``w_x = z_b . y_b'``, ``w_y = x_b . z_b'``, ``w_z = y_b . x_b'``.
    Torque per unit mass (eq. 11): ``tau/m = J w_dot + w x J w`` with ``J = I / m``; rotor forces
    from the vehicle's mixer (eqs. 8, 11).
    """
    a = (acc[0], acc[1], acc[2] + G)
    thrust = _guarded_norm(dot(a, a), guard)
    z_b = scale(a, 1.0 / thrust)

    if isinstance(yaw, Jet):
        s, c = yaw.sincos()
        # y_c x z_b with y_c = (-s, c, 0)
        n = (c * z_b[2], s * z_b[2], -(s * z_b[1]) - c * z_b[0])
    else:
        s, c = math.sin(yaw), math.cos(yaw)
        n = _heading_cross(s, c, z_b)
    cos_roll = _guarded_norm(dot(n, n), guard)
    x_b = scale(n, 1.0 / cos_roll)
    y_b = cross(z_b, x_b)

    w = (dot(z_b, vdt(y_b)), dot(x_b, vdt(z_b)), dot(y_b, vdt(x_b)))
    w_dot = vdt(w)
    lo = w_dot[0].order
    w_lo = tuple(wi.truncate(lo) for wi in w)
    # inertia and mixer may be numbers or symbols (the compiled path takes them as parameters)
    jx, jy, jz = (vehicle.inertia[i] / vehicle.mass for i in range(3))
    jw = (w_lo[0] * jx, w_lo[1] * jy, w_lo[2] * jz)
    gyro = cross(w_lo, jw)
    torque = (w_dot[0] * jx + gyro[0], w_dot[1] * jy + gyro[1], w_dot[2] * jz + gyro[2])

    f_lo = thrust.truncate(lo)
    inputs = (f_lo, torque[0], torque[1], torque[2])
    motors = []
    for row in vehicle.mixer:
        total = None
        for coef, term in zip(row, inputs):
            if isinstance(coef, float) and coef == 0.0:
                continue
            piece = term * coef
            total = piece if total is None else total + piece
        motors.append(total)
    return RigidBodyJets(thrust, x_b, y_b, z_b, cos_roll, w, w_dot, torque, tuple(motors))


def _guarded_norm(square: Jet, guard: Callable[[Any], Any] | None) -> Jet:
    """sqrt of a squared-norm jet; the guard keeps its value away from 0, where sqrt's own
    derivatives (1 / (2 sqrt)) would divide by zero."""
    if guard is not None:
        square = Jet([guard(square.c[0])] + square.c[1:])
    return square.sqrt()


def _heading_cross(s: float, c: float, z: Vec) -> Vec:
    """``y_c x z`` for a constant heading, skipping the terms that are exactly zero."""
    def lin(p: float, u: Jet, q: float, v: Jet):
        if p == 0.0:
            return v * q
        if q == 0.0:
            return u * p
        return u * p + v * q
    return (z[2] * c, z[2] * s if s != 0.0 else z[2] * 0.0, lin(-s, z[1], -c, z[0]))


# -- numeric front ---------------------------------------------------------------------------------
def _np_guard(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, SINGULAR_EPS**2)  # applied to squared norms


def evaluate(trajectory: Trajectory, vehicle: Vehicle, t: Any, yaw: Any = 0.0,
             order: int = 2) -> RigidBodyJets:
    """Jets of the nominal inputs at times ``t`` (order K = ``order`` >= 2, see :func:`rigid_body`)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    d = trajectory.derivatives(t, order + 2)
    acc = tuple(Jet.from_derivatives([d[2 + k][:, i] for k in range(order + 1)]) for i in range(3))
    yaw = as_yaw(yaw)
    if yaw.constant is not None:
        yaw_jet: Jet | float = float(yaw.constant)
    else:
        yaw_jet = Jet.from_derivatives(list(yaw.derivatives(t, order)))
    return rigid_body(acc, yaw_jet, vehicle, guard=_np_guard)  # type: ignore[arg-type]


@dataclasses.dataclass(frozen=True, eq=False)
class NominalInputs:
    """The nominal inputs of a trajectory at sample times.

    Attributes
    ----------
    t : (T,) array, s
    thrust : (T,) array, m/s^2
        Mass-normalised collective thrust f, eq. (17).
    attitude : (T, 3, 3) array
        Rotation matrix R (body to inertial), eq. (3): columns are the body axes.
    body_rates : (T, 3) array, rad/s
        w = vee(R^T R_dot), the body-frame angular velocity (inputs of Fig. 3).
    angular_acceleration : (T, 3) array, rad/s^2
        w_dot in the body frame.
    motor_forces : (T, 4) array, m/s^2
        Mass-normalised rotor forces f1..f4 in the paper's numbering (eq. 11).
    cos_roll : (T,) array
        cos(gamma); the attitude parametrisation is singular where it reaches 0.
    """

    t: np.ndarray
    thrust: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    angular_acceleration: np.ndarray
    motor_forces: np.ndarray
    cos_roll: np.ndarray

    @property
    def euler(self) -> np.ndarray:
        """(T, 3) array of ZYX Euler angles (yaw alpha, pitch beta, roll gamma), rad, eq. (3)."""
        r = self.attitude
        alpha = np.arctan2(r[:, 1, 0], r[:, 0, 0])
        beta = np.arcsin(np.clip(-r[:, 2, 0], -1.0, 1.0))
        gamma = np.arctan2(r[:, 2, 1], r[:, 2, 2])
        return np.column_stack([alpha, beta, gamma])


def _times(trajectory: Any, t: Any) -> np.ndarray:
    """Validate the path and the sample times (s) of :func:`nominal_inputs` and :func:`rotor_forces`."""
    if not is_trajectory(trajectory):
        raise InvalidInput("trajectory", trajectory, "a path with t0, duration, time_scale, breakpoints "
                           "and derivatives(t, max_order), e.g. a quadopt.FourierPrimitive")
    if not isinstance(t, (list, tuple, np.ndarray)):
        t = [finite_float("t", t)]
    return finite_array("t", np.atleast_1d(t) if isinstance(t, np.ndarray) else t, (None,))


def nominal_inputs(trajectory: Trajectory, vehicle: Vehicle, t: Any, yaw: Any = 0.0) -> NominalInputs:
    """Thrust, attitude, body rates, angular acceleration and rotor forces at times ``t``.

    Parameters
    ----------
    trajectory : Trajectory
        E.g. a :class:`~quadopt.FourierPrimitive`.
    vehicle : Vehicle
    t : array_like, s
    yaw : float or FourierYaw
        Euler yaw alpha (rad): a constant (the paper's alpha = 0) or a scalar Fourier series.
    """
    t = _times(trajectory, t)
    vehicle = as_vehicle(vehicle)
    j = evaluate(trajectory, vehicle, t, yaw, order=2)
    n = t.size

    def col(x: Jet, k: int = 0) -> np.ndarray:
        return np.broadcast_to(np.asarray(x.c[k], dtype=float), (n,)) * math.factorial(k)

    att = np.empty((n, 3, 3))
    for i, axis in enumerate((j.x_b, j.y_b, j.z_b)):
        for r in range(3):
            att[:, r, i] = col(axis[r])
    return NominalInputs(
        t=t,
        thrust=col(j.thrust),
        attitude=att,
        body_rates=np.column_stack([col(w) for w in j.body_rates]),
        angular_acceleration=np.column_stack([col(w) for w in j.angular_acceleration]),
        motor_forces=np.column_stack([col(m) for m in j.motors]),
        cos_roll=col(j.cos_roll),
    )


# -- symbolic front (CasADi) -------------------------------------------------------------------------
def casadi_rigid_body(vehicle: Vehicle, yaw: float | None = 0.0):
    """A CasADi Function of one sample: ``(acc, jerk, snap[, yaw]) -> (thrust, motors (4,), cos_roll)``,
    built from :func:`rigid_body` with SX symbols.

    ``yaw`` is a constant Euler yaw (rad); ``None`` adds an input ``yaw = (alpha, alpha_dot,
    alpha_ddot)`` for a yaw that varies.

    ``Function.map(n)`` evaluates it over n samples (columns). This is the same physics the checker
    uses: the optimisers pose eqs. (12)-(13) through it.
    """
    import casadi as ca

    acc = ca.SX.sym("acc", 3)
    jerk = ca.SX.sym("jerk", 3)
    snap = ca.SX.sym("snap", 3)
    jets = tuple(Jet.from_derivatives([acc[i], jerk[i], snap[i]]) for i in range(3))
    args = [acc, jerk, snap]
    yaw_jet: Jet | float
    if yaw is None:
        y = ca.SX.sym("yaw", 3)
        yaw_jet = Jet.from_derivatives([y[0], y[1], y[2]])
        args.append(y)
    else:
        yaw_jet = float(yaw)
    rb = rigid_body(jets, yaw_jet, vehicle)  # type: ignore[arg-type]
    motors = ca.vertcat(*[m.c[0] for m in rb.motors])
    names = ["acc", "jerk", "snap"] + (["yaw"] if yaw is None else [])
    return ca.Function("rigid_body", args, [rb.thrust.c[0], motors, rb.cos_roll.c[0]],
                       names, ["thrust", "motors", "cos_roll"])


#: Samples per chunk of :func:`rotor_forces` (small enough to stay in cache, large enough that the
#: per-call overhead vanishes).
ROTOR_CHUNK = 16384


def rotor_forces(trajectory: Trajectory, vehicle: Vehicle, t: Any, yaw: Any = 0.0) -> np.ndarray:
    """Mass-normalised rotor forces f1..f4 at times ``t``: (T, 4) array, m/s^2, paper numbering.

    The fast path for many samples: the compiled evaluator of :func:`rigid_body` when a C compiler
    is available (see :mod:`quadopt._kernel`), the numpy jets otherwise. Same numbers as
    :func:`nominal_inputs` ``.motor_forces``.
    """
    from quadopt.physics import _kernel

    t = _times(trajectory, t)
    vehicle = as_vehicle(vehicle)
    kern = _kernel.kernel(2)
    if kern is None:
        return nominal_inputs(trajectory, vehicle, t, yaw).motor_forces
    yaw = as_yaw(yaw)
    params = _kernel.vehicle_params(vehicle)
    out = np.empty((t.size, 4))

    def run(chunk: slice) -> None:
        tc = t[chunk]
        raw = kern(_kernel.acceleration_derivatives(trajectory, tc, 2), yaw.derivatives(tc, 2).T,
                   params, parallel=False)
        out[chunk] = raw[:, 1:5]

    # the whole pipeline (derivatives, then the kernel) chunk by chunk on every core: numpy and
    # ctypes release the GIL, and a chunk stays in cache between the two stages
    chunks = [slice(i, i + ROTOR_CHUNK) for i in range(0, t.size, ROTOR_CHUNK)]
    if len(chunks) > 1 and (os.cpu_count() or 1) > 1:
        with ThreadPoolExecutor(min(os.cpu_count() or 1, 4)) as pool:
            list(pool.map(run, chunks))
    else:
        run(slice(0, t.size))
    return out
