"""The vehicle: rigid-body parameters and rotor limits (Sec. III, Table I).

Rotor forces are mass-normalised, ``f_i = F_i / m`` in m/s^2, as in the paper (eq. 8).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput

#: Gravitational acceleration, m/s^2, as in the paper (Sec. III-A uses g along -z).
G = 9.81

#: Rotor azimuths (rad, from the body x axis towards y) for each frame configuration, in the
#: paper's numbering: in "plus" rotor 1 is on +x, 2 on +y, 3 on -x, 4 on -y, so that eq. (11)
#: reads tau_x = L (F2 - F4), tau_y = L (F3 - F1). "x" is the same frame turned by 45 degrees:
#: rotor 1 front-left (+x, +y), 2 rear-left, 3 rear-right, 4 front-right, counter-clockwise seen
#: from above, rotors 1 and 3 pushing +z reaction torque. A vehicle's own motor labels (e.g. a
#: Crazyflie's M1..M4) may run in another order: map them by position and spin, not by number.
ROTOR_AZIMUTHS = {
    "plus": (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi),
    "x": (0.25 * math.pi, 0.75 * math.pi, 1.25 * math.pi, 1.75 * math.pi),
}
#: Reaction-torque sign of each rotor: rotors 1 and 3 push +z, 2 and 4 push -z (eq. 11).
ROTOR_SPIN = (1.0, -1.0, 1.0, -1.0)


#: Yaw conventions: how the attitude is built from the thrust direction and the yaw psi.
#: "euler_zyx": the paper's R = Rz(psi) Ry(beta) Rx(gamma), eq. (3): the body x axis lies in the
#: vertical plane of the heading. "heading": the geometric SE(3) controllers' (Lee et al.;
#: Mellinger and Kumar, ICRA 2011): b3 along the thrust, b2 = normalize(b3 x c1) with
#: c1 = (cos psi, sin psi, 0), b1 = b2 x b3, so the body y axis is horizontal. The second is what
#: rotorpy's SE3Control (rotorpy 3.0.0, controllers/quadrotor_control.py, ``b2_des =
#: normalize(cross(b3_des, c1_des))``) and the Crazyflie's Mellinger controller
#: (bitcraze crazyflie-firmware, src/modules/src/controller_mellinger.c, ``y_axis_desired =
#: vnormalize(vcross(z_axis_desired, x_c_des))``) fly. They agree when the thrust stays in the
#: vertical plane of the heading (side-to-side along x with psi = 0), and differ otherwise.
YAW_CONVENTIONS = ("euler_zyx", "heading")
#: Longest motor time constant accepted, s: a motor slower than this flies no primitive (rotorpy's
#: Crazyflie has 0.072 s), and larger values only make the command terms overflow.
TAU_MAX = 10.0


@dataclasses.dataclass(frozen=True, eq=False)
class Vehicle:
    """A quadrotor as the paper models it (eqs. 7-13), with the terms a flown vehicle adds.

    Parameters
    ----------
    mass : float
        m, kg, > 0.
    arm_length : float
        L, distance from each rotor to the centre, m, > 0.
    inertia : (3,) array
        Principal moments (Ix, Iy, Iz), kg m^2, each > 0 (the vehicle axes are principal axes).
    k : float
        Rotor drag-torque to thrust ratio, m (eq. 10), > 0. ``math.inf`` means yaw torque costs
        no rotor force (the paper's Fig. 6).
    f_min, f_max : float
        Per-rotor force limits, mass-normalised, m/s^2 (eq. 12); 0 <= f_min < f_max.
    configuration : {"plus", "x"}
        Frame layout. "plus" is the paper's (rotors on the body axes).
    name : str
        Free text shown in reports.
    tau : float
        Motor time constant, s, >= 0: the rotor speeds follow their commands by
        ``d(omega_i)/dt = (omega_cmd,i - omega_i) / tau`` (rotorpy's motor model). The limits then
        hold for the commands, ``sqrt(f_i f_min) <= f_i + (tau/2) f_i' <= sqrt(f_i f_max)``
        (:func:`quadopt.physics.dynamics.command_jets`). 0 is the paper's model (instant rotors).
    yaw_convention : {"euler_zyx", "heading"}
        How the attitude is built from the thrust direction and the yaw (:data:`YAW_CONVENTIONS`).
    k_eta : float or None
        Thrust coefficient, N s^2/rad^2: ``F_i = k_eta omega_i^2``. Optional; with it the rotor
        speeds are known in rad/s (:attr:`rotor_speed_max`, ``nominal_inputs(...).rotor_speeds``).
    k_d, k_z : float or None
        rotorpy's rotor drag coefficients (in-plane and induced inflow), kg/rad: each rotor feels
        ``H_i = -omega_i diag(k_d, k_d, k_z) u_i`` at its local airspeed ``u_i`` (rotorpy's
        ``compute_body_wrench``). Used by the physics only with ``rotor_drag``.
    rotor_drag : bool
        Model the rotor drag in the physics (default off: the paper's model), linearised about
        hover as in Faessler, Franchi, Scaramuzza, RA-L 2018 (docs/flyable.md): a force
        ``-R diag(d_xy, d_xy, d_z) R^T v`` (:attr:`drag_force`) and a moment ``-m b * w``
        (:attr:`drag_moment`), so that the flatness map stays closed-form. Needs ``k_eta``,
        ``k_d`` and ``k_z``.

    Notes
    -----
    Vehicles compare and hash by value, so a vehicle can key a cache. :meth:`from_rotor_speeds`
    builds one from k_eta, k_m and rotor speed limits; :meth:`with_margin` narrows the band.
    """

    mass: float
    arm_length: float
    inertia: np.ndarray
    k: float
    f_min: float
    f_max: float
    configuration: str = "plus"
    name: str = "custom"
    tau: float = 0.0
    yaw_convention: str = "euler_zyx"
    k_eta: float | None = None
    k_d: float | None = None
    k_z: float | None = None
    rotor_drag: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mass", finite_float("Vehicle.mass", self.mass, positive=True))
        set_(self, "arm_length", finite_float("Vehicle.arm_length", self.arm_length, positive=True))
        inertia = self.inertia
        if not isinstance(inertia, (list, tuple, np.ndarray)) or _ndim(inertia) == 0:
            # one number: the same moment about every axis (validated as a number first)
            inertia = [finite_float("Vehicle.inertia", inertia, positive=True)] * 3
        inertia = finite_array("Vehicle.inertia", inertia, (3,))
        if not np.all(inertia > 0):
            raise InvalidInput("Vehicle.inertia", self.inertia, "three moments (Ix, Iy, Iz) > 0, kg m^2")
        set_(self, "inertia", inertia)
        set_(self, "k", finite_float("Vehicle.k", self.k, positive=True, allow_inf=True))
        set_(self, "f_min", finite_float("Vehicle.f_min", self.f_min, nonnegative=True))
        set_(self, "f_max", finite_float("Vehicle.f_max", self.f_max, positive=True))
        # an f_max too small to hover is the f_max's fault, not the f_min's above it
        if not 4 * self.f_max > G:
            raise InvalidInput("Vehicle.f_max", self.f_max,
                               f"4 f_max > g = {G} m/s^2 so that the vehicle can hover")
        if self.f_min > self.f_max:
            raise InvalidInput("Vehicle.f_min", self.f_min,
                               f"a value <= f_max = {self.f_max} m/s^2")
        if not isinstance(self.configuration, str) or self.configuration not in ROTOR_AZIMUTHS:
            raise InvalidInput("Vehicle.configuration", self.configuration,
                               "one of " + ", ".join(repr(c) for c in ROTOR_AZIMUTHS))
        if not isinstance(self.name, str):
            raise InvalidInput("Vehicle.name", self.name, "a string")
        if not 4 * self.f_min < G:
            raise InvalidInput("Vehicle.f_min", self.f_min,
                               f"4 f_min < g = {G} m/s^2 so that the vehicle can hover")
        _within_ranges(self)
        set_(self, "tau", finite_float("Vehicle.tau", self.tau, nonnegative=True))
        if self.tau > TAU_MAX:
            raise InvalidInput("Vehicle.tau", self.tau, f"a motor time constant in [0, {TAU_MAX:g}] s")
        if not isinstance(self.yaw_convention, str) or self.yaw_convention not in YAW_CONVENTIONS:
            raise InvalidInput("Vehicle.yaw_convention", self.yaw_convention,
                               "one of " + ", ".join(repr(c) for c in YAW_CONVENTIONS))
        for field in ("k_eta", "k_d", "k_z"):
            value = getattr(self, field)
            if value is not None:
                set_(self, field, finite_float(f"Vehicle.{field}", value,
                                               positive=field == "k_eta", nonnegative=True))
        if not isinstance(self.rotor_drag, (bool, np.bool_)):
            raise InvalidInput("Vehicle.rotor_drag", self.rotor_drag, "true or false")
        set_(self, "rotor_drag", bool(self.rotor_drag))
        if self.rotor_drag:
            for field in ("k_eta", "k_d", "k_z"):
                if getattr(self, field) is None:
                    raise InvalidInput(f"Vehicle.{field}", None,
                                       "a coefficient (rotor_drag needs k_eta, k_d and k_z)")
        set_(self, "_mixer", _mixer(self))

    # -- value semantics: a vehicle can key a cache ------------------------------------------------
    def _key(self) -> tuple:
        return tuple(tuple(float(x) for x in v) if isinstance(v, np.ndarray) else v
                     for v in (getattr(self, f.name) for f in dataclasses.fields(self)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Vehicle):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def as_dict(self) -> dict[str, Any]:
        """Every field as plain JSON-able values (``k = inf`` as the string ``"inf"``): a stable
        key for disk caches and files (``hash()`` of strings changes between processes)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v = [float(x) for x in v]
            elif isinstance(v, float) and math.isinf(v):
                v = "inf"
            out[f.name] = v
        return out

    # -- derived quantities ------------------------------------------------------------------------
    @property
    def thrust_min(self) -> float:
        """Collective thrust lower limit f_min = 4 f_i,min, m/s^2 (eq. 13)."""
        return 4.0 * self.f_min

    @property
    def thrust_max(self) -> float:
        """Collective thrust upper limit f_max = 4 f_i,max, m/s^2 (eq. 13)."""
        return 4.0 * self.f_max

    @property
    def mixer(self) -> np.ndarray:
        """(4, 4) array M with ``f_rotors = M @ (f, tau_x/m, tau_y/m, tau_z/m)`` (eqs. 8, 11)."""
        return self._mixer  # type: ignore[attr-defined]

    @property
    def has_lag(self) -> bool:
        """True when the motors lag (tau > 0): the command limits apply besides eq. (12)."""
        return self.tau > 0.0

    @property
    def has_drag(self) -> bool:
        """True when the physics models the rotor drag (``rotor_drag`` with a non-zero k_d or k_z):
        the rigid body then needs the path's velocity besides its acceleration."""
        return self.rotor_drag and (bool(self.k_d) or bool(self.k_z))

    @property
    def hover_rotor_speed(self) -> float | None:
        """Rotor speed at hover, rad/s: ``sqrt(m g / (4 k_eta))`` (None without k_eta)."""
        return None if self.k_eta is None else math.sqrt(self.mass * G / (4.0 * self.k_eta))

    @property
    def drag_force(self) -> tuple[float, float]:
        """(d_xy, d_z), 1/s: the linear rotor drag per unit mass, ``-R diag(d_xy, d_xy, d_z) R^T v``.

        rotorpy's ``sum_i H_i = -diag(k_d, k_d, k_z) sum_i omega_i u_i`` with every rotor at the
        hover speed omega_h and ``sum_i u_i = 4 v_b`` (the ``w x r_i`` parts cancel over a
        symmetric frame): ``d_xy = 4 k_d omega_h / m``, ``d_z = 4 k_z omega_h / m``. (0, 0)
        without ``rotor_drag``.
        """
        if not self.has_drag:
            return 0.0, 0.0
        w = 4.0 * self.hover_rotor_speed / self.mass  # type: ignore[operator]
        return float(self.k_d or 0.0) * w, float(self.k_z or 0.0) * w

    @property
    def drag_moment(self) -> np.ndarray:
        """(3,) array, m^2/s: the rotor drag's moment per unit mass is ``-drag_moment * w`` (body).

        ``sum_i r_i x H_i`` with every rotor at omega_h: the ``v_b`` parts cancel (``sum_i r_i = 0``),
        and ``H_i``'s part ``-omega_h diag(k_d, k_d, k_z) (w x r_i)`` gives, with
        ``sum r_x^2 = sum r_y^2 = 2 L^2`` and ``sum r_x r_y = 0`` (plus and x frames),
        ``-omega_h (2 k_z L^2 w_x, 2 k_z L^2 w_y, 4 k_d L^2 w_z)``. Zeros without ``rotor_drag``.
        """
        if not self.has_drag:
            return np.zeros(3)
        s = self.hover_rotor_speed * self.arm_length**2 / self.mass  # type: ignore[operator]
        kd, kz = float(self.k_d or 0.0), float(self.k_z or 0.0)
        return np.array([2.0 * kz * s, 2.0 * kz * s, 4.0 * kd * s])

    @property
    def k_m(self) -> float | None:
        """Yaw-moment coefficient k_m = k k_eta, N m s^2/rad^2 (None without k_eta)."""
        return None if self.k_eta is None else self.k * self.k_eta

    @property
    def rotor_speed_min(self) -> float | None:
        """Lowest rotor speed, rad/s: ``sqrt(m f_min / k_eta)`` (None without k_eta)."""
        return None if self.k_eta is None else math.sqrt(self.mass * self.f_min / self.k_eta)

    @property
    def rotor_speed_max(self) -> float | None:
        """Highest rotor speed, rad/s: ``sqrt(m f_max / k_eta)`` (None without k_eta)."""
        return None if self.k_eta is None else math.sqrt(self.mass * self.f_max / self.k_eta)

    @classmethod
    def from_rotor_speeds(cls, *, mass: float, arm_length: float, inertia: Any, k_eta: float,
                          k_m: float | None, rotor_speed_min: float, rotor_speed_max: float,
                          **fields: Any) -> "Vehicle":
        """A vehicle given by its rotors as simulators give it (rotorpy's quad_params).

        Parameters
        ----------
        k_eta : float
            Thrust coefficient, N s^2/rad^2 (``F_i = k_eta omega_i^2``), > 0.
        k_m : float or None
            Yaw-moment coefficient, N m s^2/rad^2 (``M_i = k_m omega_i^2``); None means yaw torque
            costs no rotor force (k = inf).
        rotor_speed_min, rotor_speed_max : float
            Rotor speed limits, rad/s, 0 <= min < max.
        **fields
            Any other :class:`Vehicle` field (``configuration``, ``name``, ``tau``, ...).

        Notes
        -----
        ``k = k_m / k_eta`` (eq. 10), ``f_min = k_eta omega_min^2 / m``, ``f_max = k_eta omega_max^2 / m``.
        """
        k_eta = finite_float("k_eta", k_eta, positive=True)
        mass = finite_float("mass", mass, positive=True)
        w_lo = finite_float("rotor_speed_min", rotor_speed_min, nonnegative=True)
        w_hi = finite_float("rotor_speed_max", rotor_speed_max, positive=True)
        if not w_lo < w_hi:
            raise InvalidInput("rotor_speed_min", rotor_speed_min,
                               f"a speed < rotor_speed_max = {w_hi:g} rad/s")
        k = math.inf if k_m is None else finite_float("k_m", k_m, positive=True) / k_eta
        return cls(mass=mass, arm_length=arm_length, inertia=inertia, k=k,
                   f_min=k_eta * w_lo**2 / mass, f_max=k_eta * w_hi**2 / mass, k_eta=k_eta, **fields)

    def rotor_speeds(self, forces: Any) -> np.ndarray:
        """Rotor speeds, rad/s, of mass-normalised rotor forces (m/s^2): ``sqrt(m f / k_eta)``.

        Forces below zero (which no rotor gives) map to 0. Needs :attr:`k_eta`.
        """
        if self.k_eta is None:
            raise InvalidInput("Vehicle.k_eta", None, "a thrust coefficient (N s^2/rad^2) to "
                               "convert rotor forces to rotor speeds")
        return np.sqrt(self.mass * np.maximum(np.asarray(forces, dtype=float), 0.0) / self.k_eta)

    def with_limits(self, f_min: float | None = None, f_max: float | None = None) -> "Vehicle":
        return dataclasses.replace(self, f_min=self.f_min if f_min is None else f_min,
                                   f_max=self.f_max if f_max is None else f_max)

    def with_margin(self, margin: float | None = None, *, fraction: float | None = None) -> "Vehicle":
        """The same vehicle with [f_min, f_max] narrowed at each end: a reserve for feedback.

        Parameters
        ----------
        margin : float, optional
            m/s^2 per rotor, >= 0.
        fraction : float, optional
            Instead of ``margin``: this fraction of the band, ``margin = fraction (f_max - f_min)``,
            0 <= fraction < 1/2.

        Every limit follows the narrowed band: eq. (12), eq. (13) and, with motor lag, the command
        limits (the rotor speed limits ``sqrt(m f / k_eta)`` of the narrowed forces).
        """
        if (margin is None) == (fraction is None):
            raise InvalidInput("margin", margin, "either a margin (m/s^2) or fraction=, not both")
        if fraction is not None:
            fraction = finite_float("fraction", fraction, nonnegative=True)
            m = fraction * (self.f_max - self.f_min)
            field, value = "fraction", fraction
        else:
            m = finite_float("margin", margin, nonnegative=True)
            field, value = "margin", m
        if m == 0.0:
            return self
        lo, hi = self.f_min + m, self.f_max - m
        if not (lo < hi and 4 * lo < G < 4 * hi):
            raise InvalidInput(field, value,
                               f"a reserve leaving 4 (f_min + m) < g < 4 (f_max - m) (m = {m:g} m/s^2, "
                               f"band [{self.f_min:g}, {self.f_max:g}] m/s^2)")
        return dataclasses.replace(self, f_min=lo, f_max=hi)

    def shrunk(self, margin: float) -> "Vehicle":
        """The same vehicle with [f_min, f_max] narrowed by ``margin`` m/s^2 at each end
        (:meth:`with_margin`)."""
        margin = finite_float("margin", margin, nonnegative=True)
        lo, hi = self.f_min + margin, self.f_max - margin
        if lo > hi:
            raise InvalidInput("margin", margin,
                               f"a margin < (f_max - f_min)/2 = {(self.f_max - self.f_min) / 2:g} m/s^2")
        return dataclasses.replace(self, f_min=lo, f_max=hi)

    def replace(self, **changes: Any) -> "Vehicle":
        return dataclasses.replace(self, **changes)

    @property
    def is_paper_model(self) -> bool:
        """True when the physics is the paper's rigid body: no motor lag and no rotor drag."""
        return not self.has_lag and not self.has_drag

    def paper_model(self) -> "Vehicle":
        """The same vehicle as the paper models it (ACC 2011, eqs. 7-13): instant motors
        (``tau = 0``) and no rotor drag (``rotor_drag = False``).

        Everything else is kept: mass, arm, inertia, k, the rotor band (with any margin already
        applied), the coefficients k_eta, k_d, k_z (unused without drag) and the name.

        Notes
        -----
        The yaw convention is kept too, although the paper's attitude is Z-Y-X Euler (eq. 3): a
        curve of this model beside the vehicle's own then differs only by what the actuators
        (the lag) and the air (the drag) add, not by how the flight stack builds its attitude
        from the yaw (a separate 4-9 % on the Crazyflie's circle, ``docs/flyable.md``). The
        vehicle itself when it already is the paper's model (:attr:`is_paper_model`).
        """
        if self.is_paper_model:
            return self
        return dataclasses.replace(self, tau=0.0, rotor_drag=False)

    def beyond_paper(self, values: bool = False) -> tuple[str, ...]:
        """The terms of this vehicle's physics that the paper's model (:meth:`paper_model`) leaves
        out, for legends and reports: ``("motor lag", "rotor drag")``, either or none.

        ``values``: with the motor time constant, ``"motor lag tau = 72 ms"``.
        """
        lag = f"motor lag tau = {self.tau * 1e3:g} ms" if values else "motor lag"
        return tuple(t for t, on in ((lag, self.has_lag), ("rotor drag", self.has_drag)) if on)

    @classmethod
    def preset(cls, name: str) -> "Vehicle":
        """A named vehicle: ``"fma2011"`` (Table I), ``"crazyflie2"`` (Crazyflie 2.x)."""
        if not isinstance(name, str) or name not in PRESETS:
            raise InvalidInput("Vehicle.preset", name, "one of " + ", ".join(repr(p) for p in PRESETS))
        return PRESETS[name]()

    def __repr__(self) -> str:
        extra = ""
        if self.tau > 0:
            extra += f", tau={self.tau:g} s"
        if self.yaw_convention != "euler_zyx":
            extra += f", yaw {self.yaw_convention}"
        if self.has_drag:
            extra += ", rotor drag"
        return (f"Vehicle({self.name!r}, m={self.mass:g} kg, L={self.arm_length:g} m, "
                f"I={self.inertia.tolist()}, k={self.k:g} m, f_i in [{self.f_min:g}, {self.f_max:g}] "
                f"m/s^2, {self.configuration}{extra})")


#: Ranges of the fields (SI, rotor limits mass-normalised), from a 1 g insect robot to a 1 t
#: multicopter with margin either side: beyond them the mixer (L, k) or the torques (I / m) over- or
#: underflow in double precision, and no such vehicle flies. Rotor limits stay below 1e4 m/s^2
#: (1000 g per rotor).
RANGES = {"mass": (1e-4, 1e4, "kg"), "arm_length": (1e-4, 1e2, "m"), "inertia": (1e-12, 1e4, "kg m^2"),
          "k": (1e-6, 1e2, "m"), "f_max": (0.0, 1e4, "m/s^2")}


def _within_ranges(v: "Vehicle") -> None:
    for field, (lo, hi, unit) in RANGES.items():
        value = np.asarray(getattr(v, field))
        if field == "k" and math.isinf(v.k):
            continue  # k = inf: yaw torque costs no rotor force (Fig. 6)
        if not (np.all(value >= lo) and np.all(value <= hi)):
            raise InvalidInput(f"Vehicle.{field}", getattr(v, field),
                               f"values in [{lo:g}, {hi:g}] {unit}" + (" or inf" if field == "k" else ""))


def _ndim(value: Any) -> int:
    """np.ndim, or 1 for a ragged list (finite_array then names the field and the shape)."""
    try:
        return int(np.ndim(value))
    except ValueError:
        return 1


def as_vehicle(vehicle: Any, field: str = "vehicle") -> Vehicle:
    """A :class:`Vehicle`, or the preset of that name; anything else is an :class:`InvalidInput`."""
    if isinstance(vehicle, Vehicle):
        return vehicle
    if isinstance(vehicle, str):
        if vehicle not in PRESETS:
            raise InvalidInput(field, vehicle, "a quadopt.Vehicle or a preset name, one of "
                               + ", ".join(repr(p) for p in PRESETS))
        return PRESETS[vehicle]()
    raise InvalidInput(field, vehicle, "a quadopt.Vehicle or a preset name such as 'fma2011'")


def _mixer(v: Vehicle) -> np.ndarray:
    """Invert eqs. (8) and (11) for the rotor forces.

    Rows of the forward map, per unit mass: sum f_i = f; L sum f_i sin(theta_i) = tau_x/m;
    -L sum f_i cos(theta_i) = tau_y/m; sum s_i f_i = tau_z / (m k). With k = inf the last
    right-hand side is 0: yaw torque costs no rotor force.
    """
    th = np.array(ROTOR_AZIMUTHS[v.configuration])
    forward = np.vstack([np.ones(4), v.arm_length * np.sin(th), -v.arm_length * np.cos(th),
                         np.array(ROTOR_SPIN)])
    inv = np.linalg.inv(forward)
    inv[np.abs(inv) < 1e-15] = 0.0  # exact zeros keep the "plus" mixing sparse
    col_yaw = inv[:, 3] / v.k if math.isfinite(v.k) else np.zeros(4)
    inv = np.column_stack([inv[:, :3], col_yaw])
    inv.setflags(write=False)
    return inv


def _fma2011() -> Vehicle:
    # Table I of Schoellig, Hehn, Lupashin, D'Andrea, ACC 2011 (ETH Flying Machine Arena vehicle),
    # already mass-normalised in the paper. Note Table I prints Iz's unit as "kg m"; kg m^2 is meant.
    return Vehicle(mass=0.468, arm_length=0.17, inertia=(0.0023, 0.0023, 0.0046), k=0.016,
                   f_min=0.17, f_max=6.0, configuration="plus", name="fma2011")


def _fma2011_k_inf() -> Vehicle:
    # Table I with k = inf: the paper's Fig. 6, "yaw control needs no additional control effort".
    return dataclasses.replace(_fma2011(), k=math.inf, name="fma2011_k_inf")


def _crazyflie2() -> Vehicle:
    # Crazyflie 2.x following rotorpy's parameter file (rotorpy 3.0.0,
    # rotorpy/vehicles/crazyflie_params.py, Folk et al., which cites Forster 2015, "System
    # Identification of the Crazyflie 2.0 Nano Quadrocopter", ETH Zurich):
    #   mass 0.03 kg; Ixx = Iyy = 1.43e-5, Izz = 2.89e-5 kg m^2; rotors at d = 0.043 m on the
    #   diagonals ("x" frame); thrust coefficient k_eta = 2.3e-8 N/(rad/s)^2; yaw-moment
    #   coefficient k_m = 7.8e-10 N m/(rad/s)^2; rotor speed 0..2500 rad/s; motor response time
    #   tau_m = 0.072 s; rotor drag k_d = 10.2506e-7, induced inflow k_z = 7.553e-7 kg/rad
    #   (rotorpy's file: "k_drag is mostly made up"; its frame's parasitic drag c_Dx.. is 0).
    # Converted: k = k_m / k_eta = 0.0339 m (Forster's own identification gives about 0.006 m;
    # the sources disagree several-fold, so treat yaw-limited verdicts for this preset with care);
    # F_max = k_eta * 2500^2 = 0.14375 N per rotor, f_max = F_max / m = 4.79 m/s^2; f_min = 0
    # (rotor speed 0). Thrust-to-weight 4 * 4.79 / 9.81 = 1.95.
    # Yaw: the attitude its flight stacks fly (rotorpy's SE3Control, the firmware's Mellinger
    # controller) is built from the heading, not from Z-Y-X Euler angles (YAW_CONVENTIONS).
    # Rotor drag on, linearised about hover (docs/flyable.md): flown in rotorpy with its drag, the
    # saturation onsets then meet the certified boundary within 0.6 % at 4-11 rad/s instead of
    # 0.2-6.7 % (benchmarks/results/fly.md).
    return Vehicle.from_rotor_speeds(
        mass=0.03, arm_length=0.043, inertia=(1.43e-5, 1.43e-5, 2.89e-5), k_eta=2.3e-8,
        k_m=7.8e-10, rotor_speed_min=0.0, rotor_speed_max=2500.0, configuration="x",
        name="crazyflie2", tau=0.072, yaw_convention="heading", k_d=10.2506e-7, k_z=7.553e-7,
        rotor_drag=True)


PRESETS = {"fma2011": _fma2011, "fma2011_k_inf": _fma2011_k_inf, "crazyflie2": _crazyflie2}
