"""The plant: rotorpy's ``Multirotor`` built from a quadopt :class:`~quadopt.Vehicle`.

rotorpy (Folk et al., PyPI ``rotorpy``, MIT) integrates a rigid body with first-order motor lag on
rotor speed, ``d(omega_i)/dt = (omega_cmd,i - omega_i) / tau_m`` with the command clipped to
``[rotor_speed_min, rotor_speed_max]`` (``Multirotor.step``), thrust ``k_eta omega_i^2`` along body z,
drag torque ``rotor_dir_i k_m omega_i^2`` about body z, and, with ``aero=True``, rotor drag
``H_i = -omega_i diag(k_d, k_d, k_z) u_i`` at each hub (``compute_body_wrench``). quadopt never
re-implements that step: :func:`make_plant` builds the simulator's own object and the flight loop
calls its ``step``.

The rotors are handed to rotorpy in quadopt's numbering (``ROTOR_AZIMUTHS``, ``ROTOR_SPIN``), so the
simulator's rotor i is quadopt's rotor i. rotorpy's own Crazyflie file numbers them otherwise
(r1 front-left, r2 front-right, r3 rear-right, r4 rear-left); matched by position, r1, r2, r3, r4 are
quadopt's 1, 4, 3, 2 with the same spins (tested against ``rotorpy.vehicles.crazyflie_params``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.errors import InvalidInput, QuadoptError
from quadopt.physics.vehicle import ROTOR_AZIMUTHS, ROTOR_SPIN, G, Vehicle

#: How to get the simulator, in the one line ``fly`` prints without it.
INSTALL_HINT = "quadopt.fly needs the simulator rotorpy: pip install 'quadopt[sim]' (or pip install rotorpy)"

#: Motor time constant (s) the plant uses for a vehicle with tau = 0 (the paper's instant motors):
#: rotorpy divides by tau_m, and 1 ms is fast next to every tempo quadopt handles (issue 10: "motors
#: 1 ms fast"); the result records the tau that was flown.
FAST_MOTOR_TAU = 1e-3

#: Reference rotor speed at f_max (rad/s) for a vehicle given only by Table I's normalised forces.
#: Any value gives the same flight: thrust is k_eta omega^2, so the lag condition
#: sqrt(f f_min) <= f + (tau/2) f' <= sqrt(f f_max) does not depend on the scale of omega.
REFERENCE_ROTOR_SPEED_MAX = 1000.0


class SimulatorMissing(QuadoptError, ImportError):
    """rotorpy is not installed; the message says in one line how to get it."""


def require_rotorpy() -> None:
    """Raise :class:`SimulatorMissing` (one line: how to install) unless rotorpy imports."""
    try:
        import rotorpy.vehicles.multirotor  # noqa: F401
    except ImportError as e:
        raise SimulatorMissing(INSTALL_HINT) from e


def motor_tau(vehicle: Vehicle) -> float:
    """The motor time constant the plant flies, s (``vehicle.tau``, or :data:`FAST_MOTOR_TAU` for 0)."""
    return vehicle.tau if vehicle.tau > 0 else FAST_MOTOR_TAU


def thrust_coefficient(vehicle: Vehicle) -> float:
    """k_eta, N s^2/rad^2: the vehicle's own, or the one that puts f_max at
    :data:`REFERENCE_ROTOR_SPEED_MAX`."""
    if vehicle.k_eta is not None:
        return vehicle.k_eta
    return vehicle.mass * vehicle.f_max / REFERENCE_ROTOR_SPEED_MAX**2


def rotor_speed_limits(vehicle: Vehicle) -> tuple[float, float]:
    """(omega_min, omega_max), rad/s, the command limits rotorpy clips to: ``sqrt(m f / k_eta)`` of
    the force limits (the vehicle's own rotor speed limits when it has k_eta)."""
    k_eta = thrust_coefficient(vehicle)
    return math.sqrt(vehicle.mass * vehicle.f_min / k_eta), math.sqrt(vehicle.mass * vehicle.f_max / k_eta)


def rotor_drag(vehicle: Vehicle) -> tuple[float, float]:
    """(k_d, k_z), kg/rad, of rotorpy's rotor drag: the vehicle's own (the ``crazyflie2`` preset
    carries rotorpy's), 0 where it gives none."""
    return float(vehicle.k_d or 0.0), float(vehicle.k_z or 0.0)


def rotorpy_params(vehicle: Vehicle) -> dict[str, Any]:
    """rotorpy's ``quad_params`` dict for ``vehicle``, rotors in quadopt's numbering.

    Raises
    ------
    InvalidInput
        ``k = inf`` (yaw torque for free, Fig. 6) is a modelling limit, not a vehicle: it cannot fly.
    """
    if not math.isfinite(vehicle.k):
        raise InvalidInput("vehicle.k", vehicle.k, "a finite drag-torque ratio to fly in a simulator "
                           "(k = inf, Fig. 6, is a modelling limit)")
    k_eta = thrust_coefficient(vehicle)
    k_m = vehicle.k * k_eta  # eq. (10): k = k_m / k_eta
    w_min, w_max = rotor_speed_limits(vehicle)
    k_d, k_z = rotor_drag(vehicle)
    az = ROTOR_AZIMUTHS[vehicle.configuration]
    L = vehicle.arm_length
    ix, iy, iz = (float(v) for v in vehicle.inertia)
    return {
        "mass": vehicle.mass, "Ixx": ix, "Iyy": iy, "Izz": iz, "Ixy": 0.0, "Ixz": 0.0, "Iyz": 0.0,
        "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
        "num_rotors": 4,
        "rotor_pos": {f"r{i + 1}": L * np.array([math.cos(a), math.sin(a), 0.0]) for i, a in enumerate(az)},
        "rotor_directions": np.array(ROTOR_SPIN),
        "rI": np.zeros(3),
        "k_eta": k_eta, "k_m": float(k_m), "k_d": k_d, "k_z": k_z, "k_h": 0.0, "k_flap": 0.0,
        "tau_m": motor_tau(vehicle),
        "rotor_speed_min": w_min, "rotor_speed_max": w_max,
        "motor_noise_std": 0.0,
        # rotorpy's Crazyflie attitude gains (crazyflie_params.py), read by its SE3Control
        "kp_att": 310.0, "kd_att": 57.0, "k_w": 200.0, "k_v": 10.0,
    }


#: Integrator options passed to rotorpy (None: its own default, solve_ivp RK45 at scipy's default
#: tolerances). Tighter tolerances (rtol 1e-8) change a model-matched flight's tracking error by
#: under 1 %: it comes from the zero-order hold, not the integration (measured), so the simulator
#: runs as it ships.
INTEGRATOR: dict[str, Any] | None = None


def make_plant(vehicle: Vehicle, initial_state: dict[str, np.ndarray], aero: bool) -> Any:
    """rotorpy's ``Multirotor`` for ``vehicle`` commanded by rotor speeds."""
    require_rotorpy()
    from rotorpy.vehicles.multirotor import Multirotor

    return Multirotor(rotorpy_params(vehicle), initial_state=initial_state,
                      control_abstraction="cmd_motor_speeds", aero=bool(aero),
                      integrator_kwargs=None if INTEGRATOR is None else dict(INTEGRATOR))


def hover_rotor_speed(vehicle: Vehicle) -> float:
    """Rotor speed that holds hover, rad/s (each rotor g/4)."""
    return math.sqrt(vehicle.mass * G / 4.0 / thrust_coefficient(vehicle))
