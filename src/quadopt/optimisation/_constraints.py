"""The limits (12)-(13) as sampled constraints on the Fourier coefficients, for the optimisers.

The map from coefficients to position derivatives is linear (eq. 2, :func:`fourier_basis`); the
rest is the one copy of the physics, :func:`quadopt.dynamics.casadi_rigid_body`, mapped over the
samples. Sampled constraints are a means of optimising only: every result is certified by
:func:`quadopt.check` over the whole interval, and the samples are refined where it disagrees.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt.physics.dynamics import casadi_rigid_body
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw, fourier_basis


@dataclasses.dataclass(frozen=True)
class SampledLimits:
    """Thrust and rotor forces at sample phases, as CasADi expressions.

    Attributes
    ----------
    thrust : (1, S) expression, m/s^2
    motors : (4, S) expression, m/s^2 (paper numbering)
    cos_roll : (1, S) expression
    commands, roots : (4, S) expressions or None
        With motor lag: ``u_i = f_i + (tau/2) f_i'`` (m/s^2) and ``sqrt(f_i)``
        (:func:`quadopt.physics.command_jets`); None without.
    """

    thrust: Any
    motors: Any
    cos_roll: Any
    commands: Any = None
    roots: Any = None

    def rows(self, vehicle: Vehicle, limit: str = "motors"):
        """``(g, lbg, ubg)`` for ``lbg <= g <= ubg``: thrust (eq. 13) and, for
        ``limit="motors"``, the four rotors (eq. 12) at every sample, and with motor lag the
        command limits ``sqrt(f_max) r_i - u_i >= 0``, ``u_i - sqrt(f_min) r_i >= 0``."""
        import casadi as ca

        s = self.thrust.shape[1]
        g = [ca.vec(self.thrust)]
        lb = [np.full(s, vehicle.thrust_min)]
        ub = [np.full(s, vehicle.thrust_max)]
        if limit == "motors":
            g.append(ca.vec(self.motors))
            lb.append(np.full(4 * s, vehicle.f_min))
            ub.append(np.full(4 * s, vehicle.f_max))
            if self.commands is not None:
                g.append(ca.vec(math.sqrt(vehicle.f_max) * self.roots - self.commands))
                g.append(ca.vec(self.commands - math.sqrt(vehicle.f_min) * self.roots))
                lb.append(np.zeros(8 * s))
                ub.append(np.full(8 * s, np.inf))
        elif limit != "thrust":
            raise ValueError(f"limit = {limit!r}: expected 'motors' or 'thrust'")
        return ca.vertcat(*g), np.concatenate(lb), np.concatenate(ub)


def fourier_derivatives(coefficients: Any, omega: Any, phases: np.ndarray, n_harmonics: int,
                        order: int):
    """Time derivative of the given order at ``phases`` (= omega t): a (3, S) CasADi expression.

    ``coefficients`` is (2N, 3): a_1..a_N stacked on b_1..b_N; ``omega`` a number or a symbol.
    The constant a0 only enters order 0, which the limits do not use.
    """
    import casadi as ca

    basis = fourier_basis(phases, n_harmonics, order)  # (S, 2N), numeric
    return (omega**order * ca.mtimes(ca.DM(basis), coefficients)).T


def sampled_limits(vehicle: Vehicle, coefficients: Any, omega: Any, phases: np.ndarray,
                   n_harmonics: int, yaw: Any = 0.0) -> SampledLimits:
    """Thrust and rotor forces of the primitive with ``coefficients`` at ``phases``.

    Parameters
    ----------
    coefficients : (2N, 3) CasADi expression (or array)
        [a_1..a_N; b_1..b_N], m.
    omega : float or CasADi expression
        rad/s.
    phases : (S,) array
        Sample phases omega t, rad (times t = phases / omega).
    yaw : float or FourierYaw
        A varying yaw needs a numeric omega (its derivatives are evaluated at t = phases / omega).
    """
    import casadi as ca

    lag = vehicle.has_lag
    acc, jerk, snap, *more = (fourier_derivatives(coefficients, omega, phases, n_harmonics, r)
                              for r in range(2, 6 if lag else 5))
    crackle = more[0] if lag else None
    vel = fourier_derivatives(coefficients, omega, phases, n_harmonics, 1) if vehicle.has_drag else None
    yaw = as_yaw(yaw)
    if yaw.constant is not None:
        return limits_at(vehicle, acc, jerk, snap, float(yaw.constant), crackle=crackle, vel=vel)
    if not isinstance(omega, (int, float)):
        raise ValueError("a varying yaw needs a fixed omega in the sampled constraints")
    d = yaw.derivatives(np.asarray(phases) / float(omega), 3 if lag else 2)  # (3 or 4, S)
    return limits_at(vehicle, acc, jerk, snap, ca.DM(d), crackle=crackle, vel=vel)


def limits_at(vehicle: Vehicle, acc: Any, jerk: Any, snap: Any, yaw: Any = 0.0, *,
              crackle: Any = None, vel: Any = None) -> SampledLimits:
    """Thrust and rotor forces (and with motor lag the command terms) at S samples whose path
    derivatives are given directly.

    Parameters
    ----------
    acc, jerk, snap : (3, S) CasADi expressions (or arrays)
        Position derivatives of order 2, 3, 4 at each sample, m/s^2, m/s^3, m/s^4. They may be
        symbols or parameters of an NLP, so one built solver serves any set of sample times.
    yaw : float or (3, S) expression
        A constant yaw (rad), or the yaw and its first two derivatives at each sample (and the
        third too, a fourth row, with motor lag).
    crackle : (3, S) expression
        The 5th derivative, m/s^5: needed (and only used) when the vehicle has motor lag.
    vel : (3, S) expression
        The velocity, m/s: needed (and only used) when the vehicle models rotor drag.
    """
    s = int(acc.shape[1])
    lag = vehicle.has_lag
    if lag and crackle is None:
        raise ValueError("a vehicle with motor lag needs the path's 5th derivative (crackle)")
    if vehicle.has_drag and vel is None:
        raise ValueError("a vehicle with rotor drag needs the path's velocity (vel)")
    args = ([vel] if vehicle.has_drag else []) + [acc, jerk, snap] + ([crackle] if lag else [])
    if isinstance(yaw, (int, float)):
        out = casadi_rigid_body(vehicle, yaw=float(yaw), commands=True).map(s)(*args)
    else:
        out = casadi_rigid_body(vehicle, yaw=None, commands=True).map(s)(*args, yaw)
    if lag:
        return SampledLimits(thrust=out[0], motors=out[1], cos_roll=out[2], commands=out[3], roots=out[4])
    return SampledLimits(thrust=out[0], motors=out[1], cos_roll=out[2])


def coefficient_matrix(primitive: FourierPrimitive) -> np.ndarray:
    """[a_1..a_N; b_1..b_N] of a primitive, (2N, 3), m: the layout :func:`sampled_limits` takes."""
    return np.vstack([primitive.a, primitive.b])


def uniform_phases(samples: int) -> np.ndarray:
    """``samples`` phases evenly over one period, [0, 2 pi)."""
    return np.linspace(0.0, 2 * np.pi, samples, endpoint=False)


def envelope_limits_at(vehicle: Vehicle, envelope: Any, derivatives: Any, yaw: Any = 0.0):
    """The safety envelope's rows at S samples, as ``(g, lbg, ubg)`` with ``0 <= g``.

    Parameters
    ----------
    vehicle : Vehicle
    envelope : Envelope
        Its rows are :func:`quadopt.physics.envelope.envelope_jets` (through
        :func:`~quadopt.physics.envelope.casadi_envelope`): the expressions the checker certifies.
    derivatives : sequence of 5 (3, S) CasADi expressions (or arrays)
        The path's position, velocity, acceleration, jerk and snap at each sample, m, m/s, ...
    yaw : float or (>= 3, S) expression
        A constant yaw (rad), or the yaw and its derivatives at each sample (the first three rows
        are used).

    Returns
    -------
    g : (R S,) expression, sample by sample (the R rows of ``Envelope.limits()`` of each sample)
    lbg, ubg : (R S,) arrays of 0 and inf
    """
    from quadopt.physics.envelope import casadi_envelope

    s = int(derivatives[2].shape[1])
    n_rows = len(envelope.limits())
    if isinstance(yaw, (int, float)):
        out = casadi_envelope(vehicle, envelope, float(yaw)).map(s)(*derivatives)
    else:
        out = casadi_envelope(vehicle, envelope, None).map(s)(*derivatives, yaw[:3, :])
    import casadi as ca

    return ca.vec(out), np.zeros(n_rows * s), np.full(n_rows * s, np.inf)
