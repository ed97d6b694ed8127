"""Tracking controllers for the flight loop: quadopt's geometric SE(3) controller with full
feedforward, and rotorpy's ``SE3Control`` for comparison.

A controller sees the plant's state (rotorpy's dict: ``x``, ``v``, ``q`` as [i, j, k, w], ``w`` body
rates, ``rotor_speeds``) at step k of a :class:`Reference` and returns the rotor speed commands
(rad/s) for the hold [t_k, t_k + dt], before the plant clips them.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any, Protocol

import numpy as np

from quadopt.physics.vehicle import G, Vehicle

_E3 = np.array([0.0, 0.0, 1.0])


class ControllerKind(enum.Enum):
    """Which controller flies: quadopt's feedforward one, or rotorpy's own ``SE3Control``."""

    QUADOPT = "quadopt"
    ROTORPY_SE3 = "rotorpy_se3"


@dataclasses.dataclass(frozen=True, eq=False)
class Reference:
    """The nominal solution on the flight's step grid t_k = t0 + k dt, k = 0..K.

    Attributes
    ----------
    t : (K+1,) array, s
    position, velocity, acceleration, jerk, snap : (K+1, 3) arrays, m, m/s, ..., m/s^4
    yaw, yaw_rate : (K+1,) arrays, rad, rad/s
        The yaw in the vehicle's convention (Euler alpha of eq. 3, or the heading psi).
    thrust : (K+1,) array, m/s^2
    attitude : (K+1, 3, 3) array, body to inertial
    body_rates : (K+1, 3) array, rad/s
    angular_acceleration : (K+1, 3) array, rad/s^2
    motor_forces : (K+1, 4) array, m/s^2, quadopt's rotor numbering
    rotor_speeds : (K+1, 4) array, rad/s
    commands : (K, 4) array, rad/s
        The motor-lag feedforward, exact for the simulator's zero-order hold: holding
        ``[omega(t+dt) - e^(-dt/tau) omega(t)] / (1 - e^(-dt/tau))`` for dt takes the lagged rotor
        from omega(t) to omega(t+dt); it tends to omega + tau omega_dot as dt -> 0.
    dt, tau : float, s
    yaw_convention : str
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    thrust: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    angular_acceleration: np.ndarray
    motor_forces: np.ndarray
    rotor_speeds: np.ndarray
    commands: np.ndarray
    dt: float
    tau: float
    yaw_convention: str


def lag_commands(rotor_speeds: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """Zero-order-hold commands that take first-order motors through ``rotor_speeds`` exactly.

    Solving ``d omega/dt = (c - omega) / tau`` over a hold of length dt from omega_k gives
    ``omega_{k+1} = e^(-dt/tau) omega_k + (1 - e^(-dt/tau)) c``; this returns c for each step,
    an array with one row fewer than ``rotor_speeds``.
    """
    decay = math.exp(-dt / tau)
    return (rotor_speeds[1:] - decay * rotor_speeds[:-1]) / (1.0 - decay)


def desired_attitude(b3: np.ndarray, yaw: float, convention: str) -> np.ndarray:
    """Rotation (body to inertial) with body z along ``b3`` and the given yaw.

    ``"euler_zyx"``: R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 3): x_b = normalize(y_c x b3),
    y_c = (-sin alpha, cos alpha, 0). ``"heading"`` (Lee et al. 2010; Mellinger and Kumar 2011;
    rotorpy's SE3Control): b2 = normalize(b3 x c1), c1 = (cos psi, sin psi, 0), b1 = b2 x b3.
    """
    s, c = math.sin(yaw), math.cos(yaw)
    if convention == "heading":
        b2 = np.cross(b3, (c, s, 0.0))
        b2 /= np.linalg.norm(b2)
        b1 = np.cross(b2, b3)
    else:
        b1 = np.cross((-s, c, 0.0), b3)
        b1 /= np.linalg.norm(b1)
        b2 = np.cross(b3, b1)
    return np.column_stack([b1, b2, b3])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion [i, j, k, w] (rotorpy's and scipy's order)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _vee(m: np.ndarray) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class Controller(Protocol):
    """What the flight loop calls: one command per step."""

    name: str

    def command(self, k: int, state: dict[str, np.ndarray]) -> np.ndarray:
        """Rotor speed commands (4,), rad/s, unclipped, for the hold after step k."""
        ...


@dataclasses.dataclass(frozen=True)
class Gains:
    """Feedback gains of :class:`GeometricController`, per unit mass or inertia.

    The defaults are critically damped loops at 15 rad/s (position) and 60 rad/s (attitude): the
    feedback must reject what the nominal inputs leave out (rotor drag when the vehicle does not
    model it, what its linearisation misses, integration) at the tempos of primitives, up to about
    10 rad/s. Loops that fast through a 72 ms motor are possible because the
    controller inverts the lag. rotorpy's own gains (kp_pos 6.5, kd_pos 4, kp_att 310, kd_att 57)
    let the Crazyflie with rotor drag trail a 6 rad/s sway at its boundary by 21 mm, 5 % of the
    amplitude, which moves the saturation onset by as much (measured); these keep it near 2 mm.

    Attributes
    ----------
    position, velocity : (3,) arrays, 1/s^2 and 1/s
    attitude, rate : float, 1/s^2 and 1/s
    """

    position: tuple[float, float, float] = (225.0, 225.0, 225.0)
    velocity: tuple[float, float, float] = (30.0, 30.0, 30.0)
    attitude: float = 3600.0
    rate: float = 120.0


class GeometricController:
    """Geometric tracking on SE(3) (Lee, Leok, McClamroch, CDC 2010) feeding quadopt's nominal
    inputs forward.

    Feedforward: acceleration (thrust), attitude, body rates, angular acceleration and the rotor
    speeds of the nominal solution, in the vehicle's yaw convention; for a vehicle with rotor drag
    in the physics (``Vehicle.rotor_drag``) also the drag: the nominal thrust vector and the
    drag's damping moment. The motor lag is inverted
    exactly for the zero-order hold, from the rotor speeds the plant reports: the command takes
    the lagged rotor from its measured speed to the speed wanted at t + dt (the controller's
    speed now, advanced by the nominal change over the step), so with the plant on the path the
    command is :attr:`Reference.commands` to rounding.
    """

    name = "quadopt"

    def __init__(self, reference: Reference, vehicle: Vehicle, k_eta: float, mixer: np.ndarray,
                 gains: Gains | None = None):
        self.ref = reference
        self.gains = gains or Gains()
        self.kp = np.asarray(self.gains.position, dtype=float)
        self.kv = np.asarray(self.gains.velocity, dtype=float)
        self.J = np.asarray(vehicle.inertia, dtype=float) / vehicle.mass
        self.force_to_speed = vehicle.mass / k_eta
        self.mixer = mixer
        self.decay = math.exp(-reference.dt / reference.tau)
        # with rotor drag in the physics, the nominal thrust vector f z_b (not s_ddot + g e3)
        # and the drag's damping moment b * w are fed forward as well (rigid_body, Notes)
        self.drag = vehicle.has_drag
        self.drag_moment = np.asarray(vehicle.drag_moment, dtype=float)

    def command(self, k: int, state: dict[str, np.ndarray]) -> np.ndarray:
        r, g = self.ref, self.gains
        nominal = r.thrust[k] * r.attitude[k][:, 2] if self.drag else r.acceleration[k] + G * _E3
        force = nominal - self.kp * (state["x"] - r.position[k]) - self.kv * (state["v"] - r.velocity[k])
        R = quat_to_matrix(state["q"])
        thrust = float(force @ R[:, 2])
        Rc = desired_attitude(force / np.linalg.norm(force), float(r.yaw[k]), r.yaw_convention)
        w = state["w"]
        # the nominal rates belong to the nominal attitude; seen from the body they are R^T Rc w_d
        rel = R.T @ Rc
        w_d = rel @ r.body_rates[k]
        e_r = 0.5 * _vee(Rc.T @ R - R.T @ Rc)
        e_w = w - w_d
        J = self.J
        torque = (J * (-g.attitude * e_r - g.rate * e_w) + np.cross(w, J * w)
                  - J * (_hat(w) @ w_d - rel @ r.angular_acceleration[k]))
        if self.drag:
            torque = torque + self.drag_moment * w
        forces = self.mixer @ np.array([thrust, *torque])
        wanted = np.sqrt(np.maximum(forces, 0.0) * self.force_to_speed)
        target = wanted + (r.rotor_speeds[k + 1] - r.rotor_speeds[k])
        return (target - self.decay * state["rotor_speeds"]) / (1.0 - self.decay)


class RotorpySE3:
    """rotorpy's own ``SE3Control`` (no body-rate or angular-acceleration feedforward, no motor-lag
    compensation), fed the flat outputs of the reference, for comparison."""

    name = "rotorpy_se3"

    def __init__(self, reference: Reference, quad_params: dict[str, Any]):
        from rotorpy.controllers.quadrotor_control import SE3Control

        self.ref = reference
        self.inner = SE3Control(quad_params)

    def command(self, k: int, state: dict[str, np.ndarray]) -> np.ndarray:
        r = self.ref
        flat = {"x": r.position[k], "x_dot": r.velocity[k], "x_ddot": r.acceleration[k],
                "x_dddot": r.jerk[k], "x_ddddot": r.snap[k], "yaw": float(r.yaw[k]),
                "yaw_dot": float(r.yaw_rate[k])}
        return np.asarray(self.inner.update(float(r.t[k]), state, flat)["cmd_motor_speeds"], dtype=float)
