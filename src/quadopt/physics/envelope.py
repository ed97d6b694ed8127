"""The safety envelope's limits and their rows on jets: speed, acceleration, tilt, body rates,
yaw rate, altitude and arena.

Each limit is a smooth function of the path's derivatives (and, for tilt and body rates, of the
nominal attitude from :func:`quadopt.physics.dynamics.rigid_body`: the one physics). This module
holds the limits (:class:`Envelope`, with their cited defaults) and :func:`envelope_jets`, the rows
as jets generic in their coefficients, so that the same expressions serve the checker (numpy,
:mod:`quadopt.checking._envelope`), the optimisers (CasADi symbols,
:mod:`quadopt.optimisation._constraints`) and the proof (intervals). Norm limits are rows in the
squares (``v_max^2 - |v_h|^2``), smooth where the norm itself has a kink at zero (hover).

Defaults (all optional, None is "no limit"):

* Crazyflie 2.x (:meth:`Envelope.preset` ``"crazyflie2"``): body rates within the gyro's range,
  2000 deg/s per axis (crazyflie-firmware ``sensors_bmi088_bmp388.c``:
  ``SENSORS_BMI088_GYRO_FS_CFG BMI088_GYRO_RANGE_2000_DPS``); beyond it the rate estimate saturates.
* Shows (:meth:`Envelope.show_defaults`), after Skybrush Studio's safety check
  (``sbstudio/model/safety_check.py``, ``SafetyCheckParams``): horizontal speed 8 m/s, vertical
  speed 3 m/s, acceleration 4 m/s^2, altitude 150 m. Those are outdoor-drone numbers; set your own
  for an indoor arena.
* In a show the floor is always a limit: ``FLOOR_CLEARANCE`` above the ground while flying.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from quadopt._validate import finite_float
from quadopt.errors import InvalidInput
from quadopt.physics.dynamics import rigid_body
from quadopt.physics.jet import Jet

__all__ = ["CRAZYFLIE_GYRO_RANGE", "Envelope", "FLOOR_CLEARANCE", "SKYBRUSH_DEFAULTS", "envelope_jets"]

#: The Crazyflie 2.x gyro's configured range, rad/s: 2000 deg/s (crazyflie-firmware
#: ``sensors_bmi088_bmp388.c``, ``BMI088_GYRO_RANGE_2000_DPS``).
CRAZYFLIE_GYRO_RANGE = math.radians(2000.0)
#: Clearance above the ground a show keeps while flying, m: a judgement (propeller guards of a
#: Crazyflie are ~2 cm below its centre; ground effect is strong within a rotor diameter, 5 cm).
FLOOR_CLEARANCE = 0.1
#: Skybrush Studio's safety-check defaults (``SafetyCheckParams``): m/s, m/s, m/s^2, m.
SKYBRUSH_DEFAULTS = {"horizontal_speed": 8.0, "vertical_speed": 3.0, "acceleration": 4.0,
                     "ceiling": 150.0}

_FIELDS = ("horizontal_speed", "climb_speed", "descent_speed", "acceleration", "tilt",
           "body_rate", "yaw_rate", "floor", "ceiling", "arena")


@dataclasses.dataclass(frozen=True)
class Envelope:
    """Limits on the motion beyond the rotors; every one optional (None: no limit).

    Parameters
    ----------
    horizontal_speed : float, m/s
        ``sqrt(vx^2 + vy^2) <=`` this.
    climb_speed, descent_speed : float, m/s
        ``-descent_speed <= vz <= climb_speed``.
    acceleration : float, m/s^2
        ``|s_ddot| <=`` this (the path's acceleration, gravity not included).
    tilt : float, rad
        Angle between the thrust axis z_b and the vertical, ``<=`` this.
    body_rate : float, rad/s
        Each body rate ``|w_i| <=`` this (``w = vee(R^T R_dot)``, the gyro's axes).
    yaw_rate : float, rad/s
        ``|alpha'| <=`` this (the Euler yaw's rate).
    floor, ceiling : float, m
        ``floor <= z <= ceiling``.
    arena : (x_min, x_max, y_min, y_max), m
        The horizontal geofence (the vertical one is floor and ceiling).
    """

    horizontal_speed: float | None = None
    climb_speed: float | None = None
    descent_speed: float | None = None
    acceleration: float | None = None
    tilt: float | None = None
    body_rate: float | None = None
    yaw_rate: float | None = None
    floor: float | None = None
    ceiling: float | None = None
    arena: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        for f in _FIELDS[:7]:
            v = getattr(self, f)
            if v is not None:
                object.__setattr__(self, f, finite_float(f"Envelope.{f}", v, positive=True))
        if self.tilt is not None and not self.tilt < math.pi / 2:
            raise InvalidInput("Envelope.tilt", self.tilt, "an angle in (0, pi/2) rad")
        for f in ("floor", "ceiling"):
            v = getattr(self, f)
            if v is not None:
                object.__setattr__(self, f, finite_float(f"Envelope.{f}", v))
        if self.floor is not None and self.ceiling is not None and not self.floor < self.ceiling:
            raise InvalidInput("Envelope.ceiling", self.ceiling, f"above the floor ({self.floor} m)")
        if self.arena is not None:
            try:
                a = tuple(finite_float(f"Envelope.arena[{i}]", x) for i, x in enumerate(self.arena))
            except TypeError as e:
                raise InvalidInput("Envelope.arena", self.arena, "(x_min, x_max, y_min, y_max), m") from e
            if len(a) != 4 or not (a[0] < a[1] and a[2] < a[3]):
                raise InvalidInput("Envelope.arena", self.arena,
                                   "(x_min, x_max, y_min, y_max), m, with x_min < x_max, y_min < y_max")
            object.__setattr__(self, "arena", a)

    @classmethod
    def preset(cls, vehicle: str) -> "Envelope":
        """The cited limits of a vehicle preset (empty for a vehicle without any)."""
        if vehicle.startswith("crazyflie"):
            return cls(body_rate=CRAZYFLIE_GYRO_RANGE)
        return cls()

    @classmethod
    def show_defaults(cls, ground: float = 0.0) -> "Envelope":
        """Skybrush Studio's safety-check defaults and the floor (``FLOOR_CLEARANCE`` above ground)."""
        d = SKYBRUSH_DEFAULTS
        return cls(horizontal_speed=d["horizontal_speed"], climb_speed=d["vertical_speed"],
                   descent_speed=d["vertical_speed"], acceleration=d["acceleration"],
                   floor=ground + FLOOR_CLEARANCE, ceiling=ground + d["ceiling"])

    def merged(self, other: "Envelope | None") -> "Envelope":
        """The tighter of two envelopes, limit by limit."""
        if other is None:
            return self
        kw: dict[str, Any] = {}
        for f in _FIELDS:
            a, b = getattr(self, f), getattr(other, f)
            if a is None or b is None:
                kw[f] = a if b is None else b
            elif f == "floor":
                kw[f] = max(a, b)
            elif f == "arena":
                kw[f] = (max(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), min(a[3], b[3]))
            else:
                kw[f] = min(a, b)
        return Envelope(**kw)

    def row_scales(self) -> list[float]:
        """The size of each row of :func:`envelope_jets` at rest, in the row's unit, in row order:
        ``limit^2`` for the squared norms, the limit for the vertical speeds, ``1 - cos(limit)``
        for the tilt, 1 m for positions. A row over its scale is a relative slack (the repair
        marks samples active where it is small)."""
        out = []
        for q, _, lim in self.limits():
            if q in ("horizontal speed", "acceleration", "yaw rate") or q.startswith("body rate"):
                out.append(lim * lim)
            elif q == "tilt":
                out.append(1.0 - math.cos(lim))
            elif q == "vertical speed":
                out.append(abs(lim))
            else:
                out.append(1.0)
        return out

    def motion(self) -> "Envelope":
        """The limits on the motion alone (speeds, acceleration, tilt, rates): without the floor,
        ceiling and arena, which depend on where the path is placed, not on how it moves."""
        return dataclasses.replace(self, floor=None, ceiling=None, arena=None)

    @property
    def empty(self) -> bool:
        return all(getattr(self, f) is None for f in _FIELDS)

    def needs_attitude(self) -> bool:
        return self.tilt is not None or self.body_rate is not None

    def limits(self) -> list[tuple[str, str, float]]:
        """(quantity, bound, limit) of every row, in row order (units: m, m/s, m/s^2, rad, rad/s)."""
        out: list[tuple[str, str, float]] = []
        if self.horizontal_speed is not None:
            out.append(("horizontal speed", "max", self.horizontal_speed))
        if self.climb_speed is not None:
            out.append(("vertical speed", "max", self.climb_speed))
        if self.descent_speed is not None:
            out.append(("vertical speed", "min", -self.descent_speed))
        if self.acceleration is not None:
            out.append(("acceleration", "max", self.acceleration))
        if self.tilt is not None:
            out.append(("tilt", "max", self.tilt))
        if self.body_rate is not None:
            out += [(f"body rate {a}", "max", self.body_rate) for a in "xyz"]
        if self.yaw_rate is not None:
            out.append(("yaw rate", "max", self.yaw_rate))
        if self.floor is not None:
            out.append(("altitude", "min", self.floor))
        if self.ceiling is not None:
            out.append(("altitude", "max", self.ceiling))
        if self.arena is not None:
            x0, x1, y0, y1 = self.arena
            out += [("x", "min", x0), ("x", "max", x1), ("y", "min", y0), ("y", "max", y1)]
        return out


def envelope_jets(position: Any, yaw: Any, vehicle: Any, envelope: Envelope,
                  guard: Any = None) -> list[Jet]:
    """The envelope's rows as jets, from the position's jets: generic in the coefficients.

    Parameters
    ----------
    position : 3 Jets of order R >= 3
        ``c[k] = p^(k) / k!`` of x, y, z (m); the rows come out of order R - 2 (R - 3 for tilt and
        body rates, which need the attitude's rate: snap and one order more per derivative).
    yaw : Jet of order R - 2, or float
        Euler yaw alpha, rad.
    vehicle : Vehicle
    envelope : Envelope
    guard : callable, optional
        Passed to :func:`quadopt.physics.dynamics.rigid_body` (the numeric paths keep the squared
        norms off zero).

    Returns
    -------
    list of Jet
        One per entry of :meth:`Envelope.limits`, in order: the slack, or for a norm
        ``limit^2 - norm^2``. Only ``+ - *`` and the rigid body's own operations are used, so the
        coefficients may be numpy arrays, CasADi symbols or intervals (the proof's enclosures).
    """
    e = envelope
    vel = tuple(p.dt() for p in position)
    acc = tuple(v.dt() for v in vel)
    rows: list[Jet] = []
    if e.horizontal_speed is not None:
        rows.append(e.horizontal_speed ** 2 - (vel[0] * vel[0] + vel[1] * vel[1]))
    if e.climb_speed is not None:
        rows.append(e.climb_speed - vel[2])
    if e.descent_speed is not None:
        rows.append(vel[2] + e.descent_speed)
    if e.acceleration is not None:
        rows.append(e.acceleration ** 2 - (acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2]))
    if e.needs_attitude():
        drag_vel = None
        if getattr(vehicle, "has_drag", False):  # rotor drag reads the velocity, at acc's order
            drag_vel = tuple(v.truncate(acc[0].order) for v in vel)
        j = rigid_body(acc, yaw, vehicle, guard=guard, vel=drag_vel)
        if e.tilt is not None:
            rows.append(j.z_b[2] - math.cos(e.tilt))  # z_b . e3 = cos(tilt)
        if e.body_rate is not None:
            rows += [e.body_rate ** 2 - w * w for w in j.body_rates]
    if e.yaw_rate is not None:
        if not isinstance(yaw, Jet):
            raise InvalidInput("yaw", yaw, "a yaw jet when the yaw rate is limited")
        rate = yaw.dt()
        rows.append(e.yaw_rate ** 2 - rate * rate)
    x, y, z = position
    if e.floor is not None:
        rows.append(z - e.floor)
    if e.ceiling is not None:
        rows.append(e.ceiling - z)
    if e.arena is not None:
        x0, x1, y0, y1 = e.arena
        rows += [x - x0, x1 - x, y - y0, y1 - y]
    return rows


def casadi_envelope(vehicle: Any, envelope: Envelope, yaw: float | None = 0.0):
    """A CasADi Function of one sample: the rows of :func:`envelope_jets` on SX symbols.

    ``(pos, vel, acc, jerk, snap[, yaw]) -> rows (R,)``, each input (3,) (the path's derivatives
    0..4, m, m/s, ...), ``yaw`` (3,) the yaw and its first two derivatives when ``yaw`` is None
    (else a constant yaw, rad). The rows are those of :meth:`Envelope.limits` in order, each
    ``>= 0`` inside its limit: the same expressions the checker evaluates on numpy arrays, so the
    optimisers pose the envelope with no second copy. ``Function.map(n)`` evaluates n samples.
    """
    import casadi as ca

    names = ["pos", "vel", "acc", "jerk", "snap"]
    args = [ca.SX.sym(nm, 3) for nm in names]
    position = tuple(Jet.from_derivatives([a[i] for a in args]) for i in range(3))
    yaw_jet: Any
    if yaw is None:
        y = ca.SX.sym("yaw", 3)
        yaw_jet = Jet.from_derivatives([y[k] for k in range(3)])
        args.append(y)
        names.append("yaw")
    elif envelope.yaw_rate is not None:  # a constant yaw as a jet: its rate row is then a number
        yaw_jet = Jet.constant(ca.SX(float(yaw)), 2)
    else:
        yaw_jet = float(yaw)
    rows = envelope_jets(position, yaw_jet, vehicle, envelope)
    out = ca.vertcat(*[ca.SX(r.c[0]) for r in rows]) if rows else ca.SX(0, 1)
    return ca.Function("envelope", args, [out], names, ["rows"])
