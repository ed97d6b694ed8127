"""``fly``: a closed-loop flight of a primitive, a piecewise path or a show in rotorpy.

The plant is rotorpy's ``Multirotor`` (:mod:`quadopt.flight._plant`), started on the path with the
nominal state; the controller is quadopt's geometric one with full feedforward, or rotorpy's own
``SE3Control`` (:mod:`quadopt.flight._controller`). The paper's measure (Sec. VI, Fig. 7) is the
fraction of the time that some motor command is saturated, i.e. clipped by the simulator.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput
from quadopt.flight import _plant
from quadopt.flight._controller import (
    ControllerKind,
    GeometricController,
    Reference,
    RotorpySE3,
    lag_commands,
)
from quadopt.physics.dynamics import nominal_inputs
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw

#: Default simulator step, s: rotorpy's examples run at 100-500 Hz; 2 ms resolves the rotor
#: commands of a 10 rad/s primitive with 300 steps per period.
DEFAULT_DT = 0.002
#: Periods of a primitive flown by default: the first shows any start-up transient, the rest are
#: the steady state on which the tracking error is measured.
DEFAULT_PERIODS = 3


@dataclasses.dataclass(frozen=True, eq=False)
class FlightResult:
    """A flight in the simulator, its tracking error and its motor saturation.

    Attributes
    ----------
    t : (K+1,) array, s
        Step times; the plant holds each command over [t_k, t_k+1].
    position, reference_position : (K+1, 3) arrays, m
        Flown and intended path.
    attitude : (K+1, 3, 3) array
        Flown attitude, body to inertial.
    rotor_speeds : (K+1, 4) array, rad/s
        Flown rotor speeds, quadopt's rotor numbering.
    commands : (K, 4) array, rad/s
        Commanded rotor speeds as the controller asked for them (before clipping).
    clipped : (K, 4) bool array
        Where the simulator clipped a command to [rotor_speed_min, rotor_speed_max].
    rotor_speed_min, rotor_speed_max : float, rad/s
    periods : (P, 2) array, s
        Intervals over which :attr:`saturation_per_period` is counted: a primitive's periods, or
        the pieces of a piecewise path or show.
    saturation_per_period : (P,) array
        Fraction of the steps in each interval at which some motor command is saturated.
    saturation : float
        The paper's measure (Fig. 7 marks where it reaches 1 %): the same fraction over the steady
        flight, the periods after the first, as the paper measured in continuous flight. The plant
        starts on the path, but with rotor drag on and not modelled by the vehicle
        (``Vehicle.rotor_drag``), the drag appears at once and the feedback's answer to it can clip
        a 95 % circle for a few steps in the first period (measured). Over the
        whole flight when one period, a path or a show is flown (shows start from hover).
    tracking_rms, tracking_max : float, m
        Position error after the first period (over the whole flight when only one was flown).
    controller : str
    tau : float, s
        Motor time constant the plant flew.
    dt : float, s
    aero : bool
        rotorpy's rotor drag on or off.
    """

    t: np.ndarray
    position: np.ndarray
    reference_position: np.ndarray
    attitude: np.ndarray
    rotor_speeds: np.ndarray
    commands: np.ndarray
    clipped: np.ndarray
    rotor_speed_min: float
    rotor_speed_max: float
    periods: np.ndarray
    saturation_per_period: np.ndarray
    saturation: float
    tracking_rms: float
    tracking_max: float
    controller: str
    tau: float
    dt: float
    aero: bool

    @property
    def saturated(self) -> np.ndarray:
        """(K,) bool: some motor command saturated during the hold after step k."""
        return self.clipped.any(axis=1)

    @property
    def tracking_error(self) -> np.ndarray:
        """(K+1,) array, m: distance from the intended path at every step."""
        return np.linalg.norm(self.position - self.reference_position, axis=1)

    def as_dict(self, series: bool = False) -> dict[str, Any]:
        """The summary (and, with ``series``, the time series) as plain numbers for JSON."""
        doc: dict[str, Any] = {
            "controller": self.controller, "dt_s": self.dt, "tau_s": self.tau, "aero": self.aero,
            "duration_s": float(self.t[-1] - self.t[0]), "steps": int(self.commands.shape[0]),
            "saturation": self.saturation, "saturation_per_period": self.saturation_per_period.tolist(),
            "tracking_rms_m": self.tracking_rms, "tracking_max_m": self.tracking_max,
            "rotor_speed_limits_rad_s": [self.rotor_speed_min, self.rotor_speed_max],
        }
        if series:
            doc.update(t=self.t, position=self.position, reference_position=self.reference_position,
                       rotor_speeds=self.rotor_speeds, commands=self.commands, clipped=self.clipped)
        return doc

    def __str__(self) -> str:
        per = " ".join(f"{100 * s:.1f}" for s in self.saturation_per_period)
        return (f"flight ({self.controller} controller, dt {1e3 * self.dt:g} ms, tau {1e3 * self.tau:g} ms, "
                f"aero {'on' if self.aero else 'off'}): {self.t[-1] - self.t[0]:.2f} s\n"
                f"  saturated {100 * self.saturation:.2f} % of the time (per period: {per} %)\n"
                f"  tracking error after the first period: RMS {1e3 * self.tracking_rms:.3f} mm, "
                f"max {1e3 * self.tracking_max:.3f} mm")


def _resolve_motion(motion: Any, yaw: Any, periods: int | None) -> tuple[Any, Any, np.ndarray]:
    """The path, its yaw and the counting intervals (periods, or pieces) of what is flown."""
    if hasattr(motion, "choreography") and not hasattr(motion, "trajectory"):
        motion = motion.choreography  # a ShowReport flies its (possibly repaired) show
    if hasattr(motion, "trajectory") and hasattr(motion, "yaw_trajectory"):
        path = motion.trajectory()
        yaw_obj = as_yaw(motion.yaw_trajectory() if yaw is None else yaw)
    elif isinstance(motion, FourierPrimitive):
        n = DEFAULT_PERIODS if periods is None else periods
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InvalidInput("periods", periods, "a whole number of periods >= 1")
        path = motion.with_interval(motion.t0, n * motion.period)
        edges = motion.t0 + motion.period * np.arange(n + 1)
        return path, as_yaw(0.0 if yaw is None else yaw), np.column_stack([edges[:-1], edges[1:]])
    elif hasattr(motion, "derivatives") and hasattr(motion, "duration"):
        path, yaw_obj = motion, as_yaw(0.0 if yaw is None else yaw)
    else:
        raise InvalidInput("motion", motion, "a FourierPrimitive, a piecewise trajectory or a Choreography")
    if periods is not None:
        raise InvalidInput("periods", periods,
                           "None for a piecewise path or a show (it flies its own length)")
    pieces = getattr(path, "pieces", None)
    pieces = pieces() if callable(pieces) else pieces
    if pieces:
        iv = np.array([[p.t0, p.t0 + p.duration] for p in pieces])
    else:
        iv = np.array([[path.t0, path.t0 + path.duration]])
    return path, yaw_obj, iv


def reference(path: Any, vehicle: Vehicle, yaw: Any, dt: float, tau: float) -> Reference:
    """The nominal solution of ``path`` on the step grid (see :class:`Reference`)."""
    steps = max(1, int(round(path.duration / dt)))
    t = path.t0 + dt * np.arange(steps + 1)
    d = path.derivatives(t, 4)
    yd = yaw.derivatives(t, 1)
    ni = nominal_inputs(path, vehicle, t, yaw)
    speeds = ni.rotor_speeds
    if speeds is None:
        # a vehicle given by Table I's forces alone: its rotors turn at the plant's reference scale
        speeds = np.sqrt(np.maximum(ni.motor_forces, 0.0) * vehicle.mass / _plant.thrust_coefficient(vehicle))
    return Reference(t=t, position=d[0], velocity=d[1], acceleration=d[2], jerk=d[3], snap=d[4],
                     yaw=yd[0], yaw_rate=yd[1], thrust=ni.thrust, attitude=ni.attitude,
                     body_rates=ni.body_rates, angular_acceleration=ni.angular_acceleration,
                     motor_forces=ni.motor_forces, rotor_speeds=np.asarray(speeds, dtype=float),
                     commands=lag_commands(np.asarray(speeds, dtype=float), dt, tau), dt=dt, tau=tau,
                     yaw_convention=vehicle.yaw_convention)


def _wind_function(wind: Any) -> Callable[[float, np.ndarray], np.ndarray]:
    if wind is None:
        return lambda t, x: np.zeros(3)
    if hasattr(wind, "update"):  # a rotorpy wind profile (rotorpy.wind)
        return lambda t, x: np.asarray(wind.update(t, x), dtype=float)
    w = finite_array("wind", wind, (3,))
    return lambda t, x: w


def _matrix_to_quat(r: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(r).as_quat()


def _controller_kind(controller: Any) -> ControllerKind:
    """``controller`` as a :class:`ControllerKind` (None: quadopt's), or a clear error."""
    try:
        return ControllerKind(ControllerKind.QUADOPT if controller is None else controller)
    except ValueError as e:
        raise InvalidInput("controller", controller,
                           "one of " + ", ".join(repr(k.value) for k in ControllerKind)) from e


def fly(motion: Any, vehicle: Any, yaw: Any = None, periods: int | None = None, dt: float = DEFAULT_DT,
        controller: Any = None, aero: bool = True, wind: Any = None,
        progress: Callable[[int, int], None] | None = None) -> FlightResult:
    """Fly ``motion`` in rotorpy in closed loop and measure tracking and motor saturation.

    Parameters
    ----------
    motion : FourierPrimitive, piecewise trajectory, Choreography or ShowReport
        A primitive flies ``periods`` periods from its t0; a path or a show flies its own length.
    vehicle : Vehicle or preset name
        Its motor time constant ``tau`` (0: :data:`~quadopt.flight._plant.FAST_MOTOR_TAU`), rotor
        speed limits and yaw convention are flown as they are.
    yaw : float or yaw trajectory, optional
        Yaw in the vehicle's convention, rad; default 0 (a show's own yaw).
    periods : int, optional
        Periods of a primitive to fly (default 3); None for paths and shows.
    dt : float, s
        Simulator step: every command is held for dt (rotorpy's ``Multirotor.step``).
    controller : None, "quadopt", "rotorpy_se3" or ControllerKind
        quadopt's geometric controller with full feedforward (default), or rotorpy's SE3Control.
    aero : bool
        rotorpy's rotor drag (the vehicle's coefficients; the Crazyflie's from rotorpy's file).
        Fed forward when the vehicle models it (``Vehicle.rotor_drag``) and ``aero`` is on.
    wind : None, (3,) array (m/s) or a rotorpy wind profile (``update(t, x)``)
    progress : callable, optional
        ``progress(done, total)`` every hundred steps.

    Returns
    -------
    FlightResult

    Raises
    ------
    SimulatorMissing
        rotorpy is not installed (the message says how to get it).
    InvalidInput
        A bad argument, or a vehicle that cannot be simulated (k = inf).
    """
    _plant.require_rotorpy()
    vehicle = as_vehicle(vehicle)
    dt = finite_float("dt", dt, positive=True)
    kind = _controller_kind(controller)
    path, yaw_obj, intervals = _resolve_motion(motion, yaw, periods)
    if path.duration < 2 * dt:
        raise InvalidInput("dt", dt, f"a step well below the flight's duration {path.duration:g} s")
    params = _plant.rotorpy_params(vehicle)
    tau = params["tau_m"]
    # the controller feeds forward the rotor drag of the physics only where the plant has it
    modelled = vehicle if aero or not vehicle.has_drag else vehicle.replace(rotor_drag=False)
    ref = reference(path, modelled, yaw_obj, dt, tau)
    state = {"x": ref.position[0].copy(), "v": ref.velocity[0].copy(),
             "q": _matrix_to_quat(ref.attitude[0]), "w": ref.body_rates[0].copy(),
             "wind": np.zeros(3), "rotor_speeds": np.clip(ref.rotor_speeds[0], params["rotor_speed_min"],
                                                          params["rotor_speed_max"])}
    plant = _plant.make_plant(vehicle, state, aero)
    if kind is ControllerKind.QUADOPT:
        ctrl: Any = GeometricController(ref, modelled, params["k_eta"], np.asarray(vehicle.mixer))
    else:
        ctrl = RotorpySE3(ref, params)
    wind_at = _wind_function(wind)
    n = ref.t.size - 1
    lo, hi = params["rotor_speed_min"], params["rotor_speed_max"]
    pos = np.empty((n + 1, 3))
    quat = np.empty((n + 1, 4))
    speeds = np.empty((n + 1, 4))
    cmds = np.empty((n, 4))
    for k in range(n):
        pos[k], quat[k], speeds[k] = state["x"], state["q"], state["rotor_speeds"]
        state["wind"] = wind_at(float(ref.t[k]), state["x"])
        cmd = ctrl.command(k, state)
        cmds[k] = cmd
        state = plant.step(state, {"cmd_motor_speeds": cmd}, dt)
        if progress is not None and (k % 100 == 99 or k == n - 1):
            progress(k + 1, n)
    pos[n], quat[n], speeds[n] = state["x"], state["q"], state["rotor_speeds"]
    return _result(ref, pos, quat, speeds, cmds, lo, hi, intervals, kind, tau, dt, aero,
                   isinstance(motion, FourierPrimitive))


def _result(ref: Reference, pos: np.ndarray, quat: np.ndarray, speeds: np.ndarray, cmds: np.ndarray,
            lo: float, hi: float, intervals: np.ndarray, kind: ControllerKind, tau: float, dt: float,
            aero: bool, primitive: bool) -> FlightResult:
    from scipy.spatial.transform import Rotation

    clipped = (cmds > hi) | (cmds < lo)
    sat = clipped.any(axis=1)
    t_hold = ref.t[:-1]
    # a hold belongs to the interval its start lies in (the last interval is closed at the end)
    per = []
    for a, b in intervals:
        inside = (t_hold >= a - 1e-12) & (t_hold < b - 1e-12)
        per.append(float(sat[inside].mean()) if inside.any() else 0.0)
    err = np.linalg.norm(pos - ref.position, axis=1)
    # after the first period (or piece); over the whole flight when there is only one
    settled = ref.t >= intervals[0, 1] - 1e-12 if len(intervals) > 1 else np.ones(err.size, bool)
    e = err[settled]
    steady = sat[settled[:-1]] if primitive and len(intervals) > 1 else sat
    att = Rotation.from_quat(quat).as_matrix()
    return FlightResult(t=ref.t, position=pos, reference_position=ref.position, attitude=att,
                        rotor_speeds=speeds, commands=cmds, clipped=clipped, rotor_speed_min=lo,
                        rotor_speed_max=hi, periods=intervals, saturation_per_period=np.array(per),
                        saturation=float(steady.mean()), tracking_rms=float(math.sqrt(np.mean(e**2))),
                        tracking_max=float(e.max()), controller=kind.value, tau=tau, dt=dt, aero=bool(aero))
