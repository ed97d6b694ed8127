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
body rates are ``w = vee(R^T R_dot)`` with R built from the thrust direction and the yaw, by
the paper's Z-Y-X Euler angles or by the heading as the flight stacks do
(``Vehicle.yaw_convention``). With motor lag the command terms (:func:`command_jets`) need one
more derivative of the path (order 5).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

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
    #: ``|s_ddot + g e3|^2`` and ``|n|^2`` (n the attitude's unnormalised axis, ``|n| = cos_roll``)
    #: before the guard: the checker's singularity monitors.
    thrust_square: Jet | None = None
    roll_square: Jet | None = None


# long: the one copy of the physics, read top to bottom in the paper's order (thrust, attitude,
# body rates, torques, rotor forces, with lag and drag); split, its steps would pass every jet around
def rigid_body(acc: Vec, yaw: Jet | float, vehicle: Vehicle,
               guard: Callable[[Any], Any] | None = None, vel: Vec | None = None) -> RigidBodyJets:
    """Nominal inputs of the rigid body for a given acceleration jet (order K >= 2).

    Parameters
    ----------
    acc : 3 Jets of order K
        Taylor coefficients of the acceleration s_ddot (m/s^2) and its derivatives: K = 2 needs the
        path through snap, which is what the rotor forces depend on.
    yaw : Jet of order K, or float
        Yaw psi, rad (a float is a constant yaw): the Euler yaw alpha of eq. (3), or the heading
        angle, as ``vehicle.yaw_convention`` says.
    vehicle : Vehicle
    guard : callable, optional
        Applied to the squared thrust and the squared cos(roll) before their square roots; the
        numeric paths pass ``max(x, SINGULAR_EPS**2)`` so that singular points give finite
        numbers (the checker reports them), the optimisers pass nothing.
    vel : 3 Jets of order K, optional
        The velocity s_dot (m/s) and its derivatives: needed, and only used, when the vehicle
        models rotor drag (``vehicle.has_drag``).

    Notes
    -----
    Thrust, eq. (17): ``f = || s_ddot + g e3 ||``, ``z_b = (s_ddot + g e3) / f``. With rotor drag
    linearised as Faessler et al. (RA-L 2018), ``s_ddot = f z_b - g e3 - R D R^T s_dot`` with
    ``D = diag(d_xy, d_xy, d_z)`` (``vehicle.drag_force``): since ``R D R^T = d_xy I +
    (d_z - d_xy) z_b z_b^T``, the thrust direction is ``z_b = alpha / |alpha|`` with
    ``alpha = s_ddot + g e3 + d_xy s_dot``, and ``f = |alpha| + (d_z - d_xy) z_b . s_dot``
    (docs/flyable.md); the torque gains the drag's damping, ``+ b * w`` (``vehicle.drag_moment``).
    Attitude R = Rz(alpha) Ry(beta) Rx(gamma), eq. (3): its body x axis lies in the vertical plane
    of the heading ``x_c = (cos alpha, sin alpha, 0)``, so ``x_b = (y_c x z_b) / |y_c x z_b|`` with
    ``y_c = (-sin alpha, cos alpha, 0)`` and ``y_b = z_b x x_b``; ``|y_c x z_b| = cos(gamma)``.
    Heading convention (geometric SE(3) controllers, :data:`~quadopt.physics.vehicle.YAW_CONVENTIONS`):
    ``y_b = (z_b x c1) / |z_b x c1|`` with ``c1 = (cos psi, sin psi, 0)``, ``x_b = y_b x z_b``; the
    monitor ``cos_roll`` is then ``|z_b x c1|``. The two agree when z_b lies in the vertical
    plane of c1.
    Body rates ``w = vee(R^T R_dot)``: ``w_x = z_b . y_b'``, ``w_y = x_b . z_b'``, ``w_z = y_b . x_b'``.
    Torque per unit mass (eq. 11): ``tau/m = J w_dot + w x J w`` with ``J = I / m``; rotor forces
    from the vehicle's mixer (eqs. 8, 11).
    """
    drag_moment = None
    if vel is None:
        if getattr(vehicle, "has_drag", False):
            raise ValueError("a vehicle with rotor drag needs the velocity jets (vel=)")
        a = (acc[0], acc[1], acc[2] + G)
        thrust_square = dot(a, a)
        thrust = _guarded_norm(thrust_square, guard)
        z_b = scale(a, 1.0 / thrust)
    else:  # Faessler et al. 2018: z_b along alpha = s_ddot + g e3 + d_xy s_dot (Notes)
        d_xy, d_z = vehicle.drag_force
        drag_moment = vehicle.drag_moment
        a = (acc[0] + vel[0] * d_xy, acc[1] + vel[1] * d_xy, acc[2] + vel[2] * d_xy + G)
        thrust_square = dot(a, a)  # the attitude is undefined where alpha vanishes
        norm = _guarded_norm(thrust_square, guard)
        z_b = scale(a, 1.0 / norm)
        thrust = norm + dot(z_b, vel) * (d_z - d_xy)
    heading = getattr(vehicle, "yaw_convention", "euler_zyx") == "heading"

    if isinstance(yaw, Jet):
        s, c = yaw.sincos()
        if heading:  # z_b x c1 with c1 = (c, s, 0)
            n = (-(z_b[2] * s), z_b[2] * c, z_b[0] * s - z_b[1] * c)
        else:  # y_c x z_b with y_c = (-s, c, 0)
            n = (c * z_b[2], s * z_b[2], -(s * z_b[1]) - c * z_b[0])
    else:
        s, c = math.sin(yaw), math.cos(yaw)
        n = _heading_cross(s, c, z_b, heading)
    roll_square = dot(n, n)
    cos_roll = _guarded_norm(roll_square, guard)
    if heading:  # b2 = normalize(b3 x c1), b1 = b2 x b3
        y_b = scale(n, 1.0 / cos_roll)
        x_b = cross(y_b, z_b)
    else:  # the body x axis in the vertical plane of the heading, eq. (3)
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
    if drag_moment is not None:  # the rotors also hold off the drag's moment -b * w
        torque = tuple(tq + wi * b for tq, wi, b in zip(torque, w_lo, drag_moment))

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
    return RigidBodyJets(thrust, x_b, y_b, z_b, cos_roll, w, w_dot, torque, tuple(motors),
                         thrust_square, roll_square)


def _guarded_norm(square: Jet, guard: Callable[[Any], Any] | None) -> Jet:
    """sqrt of a squared-norm jet; the guard keeps its value away from 0, where sqrt's own
    derivatives (1 / (2 sqrt)) would divide by zero."""
    if guard is not None:
        square = Jet([guard(square.c[0])] + square.c[1:])
    return square.sqrt()


def _heading_cross(s: float, c: float, z: Vec, heading: bool = False) -> Vec:
    """For a constant yaw: ``y_c x z`` (Euler Z-Y-X) or ``z x c1`` (heading), skipping the terms
    that are exactly zero (the paper's yaw 0 makes several)."""
    def lin(p: float, u: Jet, q: float, v: Jet):
        if p == 0.0:
            return v * q
        if q == 0.0:
            return u * p
        return u * p + v * q
    if heading:  # (-z2 s, z2 c, z0 s - z1 c)
        return (z[2] * -s if s != 0.0 else z[2] * 0.0, z[2] * c, lin(s, z[0], -c, z[1]))
    return (z[2] * c, z[2] * s if s != 0.0 else z[2] * 0.0, lin(-s, z[1], -c, z[0]))


def command_jets(motors: Sequence[Jet], tau: Any, guard: Callable[[Any], Any] | None = None):
    """The motor-command terms of the lag limits, one order below the rotor-force jets.

    Parameters
    ----------
    motors : 4 Jets of order K
        Mass-normalised rotor forces f_i, m/s^2.
    tau : float or symbol
        Motor time constant, s.
    guard : callable, optional
        Applied to f_i before its square root (the numeric paths keep it >= SINGULAR_EPS^2).

    Returns
    -------
    (commands, roots) : two tuples of 4 Jets of order K - 1
        ``u_i = f_i + (tau/2) f_i'`` (m/s^2) and ``r_i = sqrt(f_i)`` (sqrt(m/s^2)).

    Notes
    -----
    With thrust ``F_i = k_eta omega_i^2`` and the lag ``omega_i' = (omega_cmd,i - omega_i) / tau``,
    the command is ``omega_cmd,i = omega_i + tau omega_i'``. With ``omega_i = sqrt(m f_i / k_eta)``,
    ``omega_i' = sqrt(m / k_eta) f_i' / (2 sqrt(f_i))``, so
    ``omega_cmd,i = sqrt(m / k_eta) (f_i + (tau/2) f_i') / sqrt(f_i)``. The speed limits
    ``omega_min <= omega_cmd,i <= omega_max`` with ``f_lim = k_eta omega_lim^2 / m``, multiplied by
    ``sqrt(f_i) > 0``, read ``sqrt(f_min) r_i <= u_i <= sqrt(f_max) r_i``, i.e.
    ``sqrt(f_i f_min) <= f_i + (tau/2) f_i' <= sqrt(f_i f_max)``: independent of k_eta, and linear
    in (u_i, r_i), so their derivatives follow from the jets'. With f_min = 0 the lower limit is
    ``u_i >= 0`` (omega_cmd >= 0): written as ``sqrt(f_min) r_i`` it needs no special case, and no
    division by sqrt(f_i), which vanishes where a rotor stops. tau = 0 gives u_i = f_i and
    limits equivalent to eq. (12).
    """
    lo = motors[0].order - 1
    commands, roots = [], []
    for f in motors:
        commands.append(f.truncate(lo) + f.dt() * (0.5 * tau))
        sq = f.truncate(lo)
        if guard is not None:
            sq = Jet([guard(sq.c[0])] + sq.c[1:])
        roots.append(sq.sqrt())
    return tuple(commands), tuple(roots)
def first_path_order(vehicle: Any) -> int:
    """The lowest path derivative the physics reads: 2 (the acceleration), or 1 (the velocity)
    for a vehicle with rotor drag. Column ``3 k + i`` of every flat derivative array is then
    derivative ``first + k`` of coordinate i."""
    return 1 if getattr(vehicle, "has_drag", False) else 2


def path_jets(column: Callable[[int], Any], order: int, first: int) -> tuple[Vec | None, Vec]:
    """(velocity or None, acceleration) jets of order ``order`` from a flat derivative layout
    (:func:`first_path_order`); ``column(c)`` returns column c (arrays, symbols or intervals)."""
    skip = 2 - first
    acc = tuple(Jet.from_derivatives([column(3 * (k + skip) + i) for k in range(order + 1)])
                for i in range(3))
    if first == 2:
        return None, acc  # type: ignore[return-value]
    vel = tuple(Jet.from_derivatives([column(3 * k + i) for k in range(order + 1)]) for i in range(3))
    return vel, acc  # type: ignore[return-value]


def limit_slacks(rb: RigidBodyJets, vehicle: Vehicle,
                 commands: tuple[Sequence[Jet], Sequence[Jet]] | None = None) -> tuple[Jet, ...]:
    """The slack of every bound the checker certifies, as jets, in its row order.

    Rows: collective thrust ``4 f_max - f`` and ``f - 4 f_min`` (eq. 13), then for rotors 1..4
    ``f_max - f_i`` and ``f_i - f_min`` (eq. 12); m/s^2, mass-normalised. With ``commands`` (the
    ``(u, r)`` of :func:`command_jets`, a vehicle with motor lag) eight more, for rotors 1..4:
    ``sqrt(f_max) r_i - u_i`` and ``u_i - sqrt(f_min) r_i``. A new limit on the nominal inputs is
    a new row here: the checker's enclosures (:func:`enclose_slacks` and the compiled interval
    kernel) then bound it over every cell with no other change.
    """
    rows = [vehicle.thrust_max - rb.thrust, rb.thrust - vehicle.thrust_min]
    for m in rb.motors:
        rows += [vehicle.f_max - m, m - vehicle.f_min]
    if commands is not None:
        root_min, root_max = root_limits(vehicle)
        for u, r in zip(*commands):
            rows += [r * root_max - u, u - r * root_min]
    return tuple(rows)


def root_limits(vehicle: Any) -> tuple[Any, Any]:
    """``(sqrt(f_min), sqrt(f_max))``, the doubles of the command rows (the symbolic vehicle of
    the compiled interval kernel carries them as parameters, ``root_limits``)."""
    given = getattr(vehicle, "root_limits", None)
    if given is not None:
        return given
    return math.sqrt(vehicle.f_min), math.sqrt(vehicle.f_max)


def monitor_slacks(rb: RigidBodyJets) -> tuple[Jet, Jet]:
    """The two singularity monitors as jets: the squared thrust and the squared cos(roll) (the
    attitude is undefined where either vanishes; the squares are smooth where the norms have a
    kink)."""
    if rb.thrust_square is None or rb.roll_square is None:
        raise ValueError("rigid_body sets thrust_square and roll_square")
    return rb.thrust_square, rb.roll_square


# -- numeric front ---------------------------------------------------------------------------------
def numeric_guard(x: np.ndarray) -> np.ndarray:
    """The one singularity guard of the numeric paths: squared norms (and the rotor forces under
    a square root) are kept >= SINGULAR_EPS^2, so singular points give finite numbers."""
    return np.maximum(x, SINGULAR_EPS**2)


def numeric_jets(acc_derivatives: np.ndarray, yaw: Any, vehicle: Vehicle, order: int):
    """:func:`rigid_body` (and, with motor lag, :func:`command_jets`) on numpy arrays.

    Parameters
    ----------
    acc_derivatives : (T, 3 (order + 1)) array
        Position derivatives 2..order+2 in the compiled kernel's input layout (x, y, z of each
        order in turn), m/s^2, m/s^3, ...; 1..order+2 for a vehicle with rotor drag
        (:func:`first_path_order`).
    yaw : float or (T, order + 1) array
        A constant yaw (rad) or its derivatives 0..order at each sample.
    vehicle : Vehicle
    order : int
        Jet order K of the acceleration (>= 2).

    Returns
    -------
    (RigidBodyJets, commands, roots); the last two are None without motor lag.
    """
    d = np.asarray(acc_derivatives, dtype=float)
    vel, acc = path_jets(lambda c: d[:, c], order, first_path_order(vehicle))
    if isinstance(yaw, (int, float)):
        yaw_jet: Jet | float = float(yaw)
    else:
        y = np.asarray(yaw, dtype=float)
        yaw_jet = Jet.from_derivatives([y[:, k] for k in range(order + 1)])
    rb = rigid_body(acc, yaw_jet, vehicle, guard=numeric_guard, vel=vel)  # type: ignore[arg-type]
    if not vehicle.has_lag:
        return rb, None, None
    commands, roots = command_jets(rb.motors, vehicle.tau, guard=numeric_guard)
    return rb, commands, roots


def evaluate(trajectory: Trajectory, vehicle: Vehicle, t: Any, yaw: Any = 0.0,
             order: int = 2) -> RigidBodyJets:
    """Jets of the nominal inputs at times ``t`` (order K = ``order`` >= 2, see :func:`rigid_body`)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    d = trajectory.derivatives(t, order + 2)
    acc = tuple(Jet.from_derivatives([d[2 + k][:, i] for k in range(order + 1)]) for i in range(3))
    vel = None
    if vehicle.has_drag:
        vel = tuple(Jet.from_derivatives([d[1 + k][:, i] for k in range(order + 1)]) for i in range(3))
    yaw = as_yaw(yaw)
    if yaw.constant is not None:
        yaw_jet: Jet | float = float(yaw.constant)
    else:
        yaw_jet = Jet.from_derivatives(list(yaw.derivatives(t, order)))
    return rigid_body(acc, yaw_jet, vehicle, guard=numeric_guard, vel=vel)  # type: ignore[arg-type]


@dataclasses.dataclass(frozen=True, eq=False)
class NominalInputs:
    """The nominal inputs of a trajectory at sample times.

    Attributes
    ----------
    t : (T,) array, s
    thrust : (T,) array, m/s^2
        Mass-normalised collective thrust f, eq. (17).
    attitude : (T, 3, 3) array
        Rotation matrix R (body to inertial), eq. (3) or the heading convention of the vehicle
        (``Vehicle.yaw_convention``): columns are the body axes.
    body_rates : (T, 3) array, rad/s
        w = vee(R^T R_dot), the body-frame angular velocity (inputs of Fig. 3).
    angular_acceleration : (T, 3) array, rad/s^2
        w_dot in the body frame.
    motor_forces : (T, 4) array, m/s^2
        Mass-normalised rotor forces f1..f4 in the paper's numbering (eq. 11).
    cos_roll : (T,) array
        The attitude's singularity monitor: cos(gamma) for Z-Y-X Euler (eq. 3), |b3 x c1| for
        the heading convention; the attitude is undefined where it reaches 0.
    motor_force_rates : (T, 4) array, m/s^3
        df_i/dt: the rotor forces' rate, exact from the path's 5th derivative.
    rotor_speeds : (T, 4) array, rad/s, or None
        ``omega_i = sqrt(m f_i / k_eta)``; None when the vehicle has no ``k_eta``.
    rotor_speed_commands : (T, 4) array, rad/s, or None
        ``omega_i + tau d(omega_i)/dt``: the commands that make lagging motors (time constant
        ``Vehicle.tau``) produce these rotor speeds; equal to ``rotor_speeds`` when tau = 0. None
        without ``k_eta``.
    """

    t: np.ndarray
    thrust: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    angular_acceleration: np.ndarray
    motor_forces: np.ndarray
    cos_roll: np.ndarray
    motor_force_rates: np.ndarray
    rotor_speeds: np.ndarray | None = None
    rotor_speed_commands: np.ndarray | None = None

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
    """Thrust, attitude, body rates, angular acceleration, rotor forces and rates at times ``t``.

    Parameters
    ----------
    trajectory : Trajectory
        E.g. a :class:`~quadopt.FourierPrimitive`; derivatives through order 5 are used.
    vehicle : Vehicle or str
        A vehicle or a preset name. With ``k_eta`` the result carries rotor speeds and, for a
        lagging motor (``tau``), the speed commands, in rad/s.
    t : array_like, s
    yaw : float or FourierYaw
        Yaw psi (rad): a constant (the paper's alpha = 0) or a scalar Fourier series; how it
        builds the attitude is ``vehicle.yaw_convention``.
    """
    t = _times(trajectory, t)
    vehicle = as_vehicle(vehicle)
    j = evaluate(trajectory, vehicle, t, yaw, order=3)
    n = t.size

    def col(x: Jet, k: int = 0) -> np.ndarray:
        return np.broadcast_to(np.asarray(x.c[k], dtype=float), (n,)) * math.factorial(k)

    att = np.empty((n, 3, 3))
    for i, axis in enumerate((j.x_b, j.y_b, j.z_b)):
        for r in range(3):
            att[:, r, i] = col(axis[r])
    forces = np.column_stack([col(m) for m in j.motors])
    rates = np.column_stack([col(m, 1) for m in j.motors])
    speeds = commands = None
    if vehicle.k_eta is not None:
        speeds = vehicle.rotor_speeds(forces)
        # omega + tau omega' = sqrt(m / k_eta) (f + (tau/2) f') / sqrt(f)  (command_jets, Notes)
        root = np.sqrt(numeric_guard(forces))
        commands = math.sqrt(vehicle.mass / vehicle.k_eta) * (forces + 0.5 * vehicle.tau * rates) / root
    return NominalInputs(
        t=t,
        thrust=col(j.thrust),
        attitude=att,
        body_rates=np.column_stack([col(w) for w in j.body_rates]),
        angular_acceleration=np.column_stack([col(w) for w in j.angular_acceleration]),
        motor_forces=forces,
        cos_roll=col(j.cos_roll),
        motor_force_rates=rates,
        rotor_speeds=speeds,
        rotor_speed_commands=commands,
    )


# -- symbolic front (CasADi) -------------------------------------------------------------------------
def casadi_rigid_body(vehicle: Vehicle, yaw: float | None = 0.0, *, commands: bool = False):
    """A CasADi Function of one sample, built from :func:`rigid_body` (and :func:`command_jets`
    for a vehicle with motor lag) with SX symbols.

    By default: ``(acc, jerk, snap[, yaw]) -> (thrust, motors (4,), cos_roll)``. With
    ``commands=True`` and a vehicle with motor lag (``vehicle.tau > 0``), what the optimisers
    pass, the path's 5th derivative ``crackle`` is an input too (and the yaw input has one more
    derivative), and two outputs follow: ``commands`` (4,), the terms
    ``u_i = f_i + (tau/2) f_i'``, and ``roots`` (4,), ``r_i = sqrt(f_i)``, whose limits are
    ``sqrt(f_min) r_i <= u_i <= sqrt(f_max) r_i``.

    ``yaw`` is a constant yaw (rad); ``None`` adds the input ``yaw`` with its derivatives 0..2
    (0..3 with lag) for a yaw that varies. A vehicle with rotor drag (``vehicle.has_drag``) takes
    the velocity ``vel`` as a first input (the path derivatives are then 1..4, or 1..5).

    ``Function.map(n)`` evaluates it over n samples (columns). This is the same physics the checker
    uses: the optimisers pose eqs. (12)-(13) and the command limits through it.
    """
    import casadi as ca

    lag = commands and vehicle.has_lag
    drag = vehicle.has_drag
    names = (["vel"] if drag else []) + ["acc", "jerk", "snap"] + (["crackle"] if lag else [])
    args = [ca.SX.sym(nm, 3) for nm in names]
    order = len(names) - 1 - (1 if drag else 0)
    vel, jets = path_jets(lambda c: args[c // 3][c % 3], order, first_path_order(vehicle))
    yaw_jet: Jet | float
    if yaw is None:
        y = ca.SX.sym("yaw", order + 1)
        yaw_jet = Jet.from_derivatives([y[k] for k in range(order + 1)])
        args.append(y)
        names.append("yaw")
    else:
        yaw_jet = float(yaw)
    rb = rigid_body(jets, yaw_jet, vehicle, vel=vel)  # type: ignore[arg-type]
    outs = [rb.thrust.c[0], ca.vertcat(*[m.c[0] for m in rb.motors]), rb.cos_roll.c[0]]
    out_names = ["thrust", "motors", "cos_roll"]
    if lag:
        # a floor under sqrt(f_i): IPOPT may step through f_i <= 0, where the nominal rows are
        # violated anyway, and the derivative of sqrt must stay finite there
        us, roots = command_jets(rb.motors, vehicle.tau, guard=lambda x: ca.fmax(x, SINGULAR_EPS**2))
        outs += [ca.vertcat(*[u.c[0] for u in us]), ca.vertcat(*[r.c[0] for r in roots])]
        out_names += ["commands", "roots"]
    return ca.Function("rigid_body", args, outs, names, out_names)
