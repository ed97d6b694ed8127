"""Several drones: each its own show (or a shared one placed in a formation), checked drone by
drone and for separation between every pair, ground to ground.

A :class:`Drone` flies a :class:`~quadopt.shows.Choreography` moved to its formation position,
shifted in phase along every primitive and started a whole number of beats late, optionally
taking off from rest on the floor and landing back at rest (degree-9 pieces on the beat grid,
continuous through snap like every transition). :func:`run_fleet` certifies

* every drone, item by item (segments, transitions, lead-in and lead-out, take-off, landing)
  with :func:`quadopt.check`, the items of all drones spread over an optional
  :class:`concurrent.futures.Executor` (a process pool, or a Dask ``Client.get_executor()``);
* the minimum separation between every pair over the whole show
  (:func:`~quadopt.shows._separation.certify_separation`).

Crazyswarm2's ``startTrajectory`` is relative to where the drone stands by default: the report
therefore gives every drone's start position and heading, and :func:`export_fleet` writes them
into the manifest beside one Crazyflie file per drone.
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import Executor
from typing import Any, Sequence

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.checking._envelope import FLOOR_CLEARANCE, Envelope
from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.shows._fleet_export import export_fleet
from quadopt.shows._grid import BeatGrid
from quadopt.shows._model import Choreography, ShowItem, ShowItemKind
from quadopt.shows._report import ItemReport, ShowReport
from quadopt.shows._separation import DOWNWASH_RADII, SeparationReport, Track, certify_separation
from quadopt.trajectories.fourier import FourierPrimitive
from quadopt.trajectories.piecewise import (
    TRANSITION_ORDER,
    YAW_TRANSITION_ORDER,
    PiecewiseTrajectory,
    PiecewiseYaw,
    transition,
    yaw_transition,
)

__all__ = ["Drone", "Fleet", "FleetReport", "DroneStart", "run_fleet", "export_fleet", "local_pool",
           "warm_worker"]


def _whole(field: str, value: Any) -> int:
    v = finite_float(field, value, nonnegative=True)
    if v != round(v):
        raise InvalidInput(field, value, "a whole number of beats >= 0")
    return int(round(v))


def _phase_shifted(p: FourierPrimitive, omega: float, phase: float) -> FourierPrimitive:
    """``p`` at tempo ``omega`` advanced by ``phase`` rad of its fundamental: p(t + phase / omega).

    ``a cos(k(Wt + phi)) + b sin(k(Wt + phi)) = (a cos k phi + b sin k phi) cos kWt
    + (b cos k phi - a sin k phi) sin kWt``: still eq. (2).
    """
    k = np.arange(1, p.n_harmonics + 1, dtype=float)[:, None]
    c, s = np.cos(k * phase), np.sin(k * phase)
    return FourierPrimitive(omega, p.a0, p.a * c + p.b * s, p.b * c - p.a * s)


@dataclasses.dataclass(frozen=True, eq=False)
class Drone:
    """One drone of a fleet.

    Parameters
    ----------
    name : str
        Its name in reports and the file names of its export.
    choreography : Choreography
        What it flies (its own, or the fleet's shared show).
    position : (3,) array, m
        Formation position: added to every primitive's centre (the transitions follow).
    phase : float, rad
        Advance along every segment's primitive, in radians of the segment's fundamental (drones on
        one circle at different angles). The yaw keeps its own phase.
    offset_beats : int
        Start this many beats after the fleet (a canon).
    takeoff_beats, landing_beats : int
        Take off from rest on the floor below the first point, and land at rest below the last,
        over this many beats (0: start and end hovering, as a plain show does).
    ground : float, m
        Height of the floor it stands on (z of the take-off and landing points).

    Notes
    -----
    The take-off matches the show's first state through snap; straight into a moving segment
    (no ``lead_in_beats``) that can swing the path far sideways over a long take-off, which the
    separation check then sees. A lead-in (rest at the first point) makes the take-off a rise.
    """

    name: str
    choreography: Choreography
    position: Any = (0.0, 0.0, 0.0)
    phase: float = 0.0
    offset_beats: int = 0
    takeoff_beats: int = 0
    landing_beats: int = 0
    ground: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.choreography, Choreography):
            raise InvalidInput(f"Drone({self.name!r}).choreography", self.choreography, "a Choreography")
        set_(self, "name", str(self.name))
        set_(self, "position", finite_array(f"Drone({self.name!r}).position", self.position, (3,)))
        set_(self, "phase", finite_float(f"Drone({self.name!r}).phase", self.phase))
        set_(self, "ground", finite_float(f"Drone({self.name!r}).ground", self.ground))
        for f in ("offset_beats", "takeoff_beats", "landing_beats"):
            set_(self, f, _whole(f"Drone({self.name!r}).{f}", getattr(self, f)))
        set_(self, "_items", None)

    def show(self) -> Choreography:
        """The drone's choreography in place: moved, phase-shifted, and started on its beat."""
        c = self.choreography
        segments = []
        for s in c.segments:
            loc = s.local_primitive(c.bpm)
            p = _phase_shifted(loc, loc.omega, self.phase) if self.phase else loc
            p = FourierPrimitive(p.omega, p.a0 + self.position, p.a, p.b)
            segments.append(dataclasses.replace(s, primitive=p))
        if c.grid is not None:  # on a song: start on the song's beat, k beats later
            k = self.offset_beats + self.takeoff_beats
            g = c.grid
            if k >= g.n_beats - 1:
                raise InvalidInput(f"Drone({self.name!r}).offset_beats", self.offset_beats,
                                   f"a start within the song's {g.n_beats} beats (with take-off)")
            grid = BeatGrid(g.times[k:], g.first_beat + k, g.source, g.song)
            return dataclasses.replace(c, segments=tuple(segments), grid=grid, t0=0.0)
        t0 = c.t0 + (self.offset_beats + self.takeoff_beats) * c.beat
        return dataclasses.replace(c, segments=tuple(segments), t0=t0)

    def items(self) -> tuple[ShowItem, ...]:
        """Take-off, the show's items, landing, in time order; beats counted from the fleet's start."""
        if self._items is not None:  # type: ignore[attr-defined]
            return self._items  # type: ignore[attr-defined]
        c = self.show()
        shift = self.offset_beats + self.takeoff_beats
        items = [dataclasses.replace(it, beat=it.beat + shift) for it in c.items()]
        ko, ky = TRANSITION_ORDER, YAW_TRANSITION_ORDER
        if self.takeoff_beats:
            first, first_yaw = items[0].trajectory, items[0].yaw
            state = first.derivatives(first.t0, ko)[:, 0]
            yaw_state = first_yaw.derivatives(first.t0, ky)[:, 0]
            d = self.choreography.span(self.offset_beats, self.takeoff_beats)
            t0 = float(first.t0) - d
            items.insert(0, ShowItem(ShowItemKind.TAKE_OFF, -1, "take-off",
                                     transition(self._floor(state), state, t0, d),
                                     self.offset_beats, self.takeoff_beats,
                                     yaw_transition(_rest(yaw_state), yaw_state, t0, d)))
        if self.landing_beats:
            last, last_yaw = items[-1].trajectory, items[-1].yaw
            t1 = float(last.t0 + last.duration)
            state = last.derivatives(t1, ko)[:, 0]
            yaw_state = last_yaw.derivatives(t1, ky)[:, 0]
            d = c.span(c.n_beats, self.landing_beats)
            items.append(ShowItem(ShowItemKind.LANDING, len(c.segments), "landing",
                                  transition(state, self._floor(state), t1, d),
                                  items[-1].beat + items[-1].beats, self.landing_beats,
                                  yaw_transition(yaw_state, _rest(yaw_state), t1, d)))
        out = tuple(items)
        object.__setattr__(self, "_items", out)
        return out

    def _floor(self, state: np.ndarray) -> np.ndarray:
        rest = np.zeros_like(state)
        rest[0] = (state[0, 0], state[0, 1], self.ground)
        return rest

    def trajectory(self) -> PiecewiseTrajectory:
        """The whole flight as one path (take-off to landing)."""
        return PiecewiseTrajectory(tuple(it.trajectory for it in self.items()))

    def yaw_trajectory(self) -> PiecewiseYaw:
        return PiecewiseYaw(tuple(it.yaw for it in self.items()))

    def start(self) -> "DroneStart":
        """Where and how it stands before the show (or hovers, without a take-off)."""
        it = self.items()[0]
        p = it.trajectory.derivatives(it.t0, 0)[0, 0]
        yaw = float(it.yaw.derivatives(it.t0, 0)[0, 0])
        return DroneStart(self.name, tuple(float(x) for x in p), yaw, it.t0,
                          on_floor=bool(self.takeoff_beats))


def _rest(state: np.ndarray) -> np.ndarray:
    rest = np.zeros_like(state)
    rest[0] = state[0]
    return rest


@dataclasses.dataclass(frozen=True)
class DroneStart:
    """A drone's start: where to place it and which way it faces.

    Attributes
    ----------
    name : str
    position : (float, float, float), m
    yaw : float, rad
        Euler yaw (heading) at the start.
    time : float, s
        When its trajectory starts (the fleet's clock).
    on_floor : bool
        Standing on the floor (a take-off), or hovering there.
    """

    name: str
    position: tuple[float, float, float]
    yaw: float
    time: float
    on_floor: bool


@dataclasses.dataclass(frozen=True, eq=False)
class Fleet:
    """Drones that fly one show together.

    Parameters
    ----------
    drones : sequence of Drone
        Names must differ.
    radii : float or (3,) array, m
        The safety volume between any two drones: a number is a minimum distance, three numbers
        an ellipsoid (default Crazyswarm's downwash ellipsoid, 0.12, 0.12, 0.3 m).
    name : str
    """

    drones: tuple[Drone, ...]
    radii: Any = DOWNWASH_RADII
    name: str = "fleet"

    def __post_init__(self) -> None:
        drones = tuple(self.drones)
        if not drones:
            raise InvalidInput("Fleet.drones", drones, "at least one Drone")
        for i, d in enumerate(drones):
            if not isinstance(d, Drone):
                raise InvalidInput(f"Fleet.drones[{i}]", d, "a Drone")
        names = [d.name for d in drones]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InvalidInput("Fleet.drones", dup[0], "distinct drone names")
        object.__setattr__(self, "drones", drones)
        r = np.broadcast_to(np.asarray(self.radii, dtype=float), (3,))
        object.__setattr__(self, "radii", finite_array("Fleet.radii", r, (3,)))
        if np.any(self.radii <= 0):
            raise InvalidInput("Fleet.radii", self.radii, "positive radii, m")

    def __len__(self) -> int:
        return len(self.drones)


# -- the report -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class FleetReport:
    """Verdicts for a fleet: every drone's show, and the separation of every pair.

    Attributes
    ----------
    fleet : Fleet
    vehicle : Vehicle
    drones : tuple of ShowReport
        One per drone, in the fleet's order (items include take-off and landing).
    separation : SeparationReport
    starts : tuple of DroneStart
    """

    fleet: Fleet
    vehicle: Vehicle
    drones: tuple[ShowReport, ...]
    separation: SeparationReport
    starts: tuple[DroneStart, ...]

    @property
    def feasible(self) -> bool:
        return all(r.feasible for r in self.drones) and self.separation.feasible

    @property
    def infeasible_drones(self) -> tuple[str, ...]:
        return tuple(d.name for d, r in zip(self.fleet.drones, self.drones) if not r.feasible)

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.fleet.name, "vehicle": self.vehicle.name, "feasible": self.feasible,
                "drones": [{"name": d.name, **r.as_dict()}
                           for d, r in zip(self.fleet.drones, self.drones)],
                "separation": self.separation.as_dict(),
                "starts": [dataclasses.asdict(s) for s in self.starts]}

    def __str__(self) -> str:
        head = "FEASIBLE" if self.feasible else "INFEASIBLE"
        lines = [f"{head}: fleet {self.fleet.name!r} of {len(self.fleet)} drones on {self.vehicle.name}"]
        lines.append(f"  {'drone':<12} {'verdict':<11} {'margin':>10}  {'items':>5}  binding")
        for d, r in zip(self.fleet.drones, self.drones):
            b = r.show.binding
            lines.append(f"  {d.name[:12]:<12} {'ok' if r.feasible else 'INFEASIBLE':<11} "
                         f"{r.margin:>+10.4f}  {len(r.items):>5}  {b.quantity} {b.bound} at "
                         f"t = {b.time:.3f} s")
            for ir in r.infeasible[:3]:
                rep = ir.report
                why = rep.binding if rep.motors_feasible and rep.thrust_feasible else None
                bad = [m for m in rep.envelope if not m.ok]
                text = (min(bad, key=lambda m: m.relative).describe() if bad and why is not None
                        else rep.singular or rep.binding.describe())
                lines.append(f"      {ir.item.kind} {ir.item.name!r}: {text}")
            eb = r.show.envelope_binding
            # standing on the floor at take-off and landing is the plan, not a near miss
            on_ground = (eb is not None and eb.quantity == "altitude" and eb.bound == "min"
                         and abs(eb.limit - d.ground) <= 10 * FLOOR_ATOL)
            if eb is not None and r.feasible and not on_ground:
                lines.append(f"      envelope: {eb.describe()}")
        lines.append("  separation: " + str(self.separation).replace("\n", "\n  "))
        lines.append("  start (place each drone here; Crazyswarm2's startTrajectory is relative "
                     "by default):")
        for s in self.starts:
            x, y, z = s.position
            where = "on the floor" if s.on_floor else "hovering"
            lines.append(f"    {s.name[:12]:<12} x {x:+8.3f}  y {y:+8.3f}  z {z:+7.3f} m  yaw "
                         f"{s.yaw:+.4f} rad ({math.degrees(s.yaw):+.1f} deg)  t = {s.time:.3f} s, "
                         f"{where}")
        return "\n".join(lines)


def merge_reports(reports: Sequence[FeasibilityReport], t0: float, t_end: float,
                  vehicle: str) -> FeasibilityReport:
    """The verdict on consecutive pieces from the verdicts on each: each bound's smallest slack.

    Equal to :func:`quadopt.check` of the whole path, which also takes each bound's minimum over
    its smooth pieces on the same per-piece grids; a singular piece makes the whole singular.
    """
    bounds = []
    for k in range(len(reports[0].bounds)):
        bounds.append(min((r.bounds[k] for r in reports), key=lambda b: b.margin))
    singular = next((r.singular for r in reports if r.singular), None)
    thrust_ok = all(b.ok for b in bounds if b.quantity == "thrust")
    motors_ok = all(b.ok for b in bounds if b.quantity != "thrust") and singular is None
    # envelope limits by name (an item's floor may differ from its neighbours': take-off, landing)
    env: dict[tuple[str, str], Any] = {}
    for r in reports:
        for m in r.envelope:
            key = (m.quantity, m.bound)
            if key not in env or m.margin < env[key].margin:
                env[key] = m
    env_ok = all(m.ok for m in env.values())
    return FeasibilityReport(feasible=bool(thrust_ok and motors_ok and singular is None and env_ok),
                             thrust_feasible=bool(thrust_ok), motors_feasible=bool(motors_ok),
                             bounds=tuple(bounds), singular=singular, t0=float(t0),
                             t_end=float(t_end), vehicle=vehicle, envelope=tuple(env.values()))


#: Items are sent to an executor in at most this many batches: a batch costs one pickle of its
#: paths (~0.6 kB an item) and one scheduling round trip, small beside the ~0.1 s of CPU an item's
#: proof takes (benchmarks/bench_fleet.py), while a few hundred batches still keep any cluster busy.
MAX_BATCHES = 256


def _check_items(vehicle: Vehicle, batch: list[tuple[Any, Any, Any]]) -> list[FeasibilityReport]:
    """Items on a worker (a module-level function, so that process pools can pickle it)."""
    return [check(trajectory, vehicle, yaw, envelope=env) for trajectory, yaw, env in batch]


def warm_worker(vehicle: Vehicle | str = "crazyflie2") -> None:
    """A process pool's ``initializer``: load the compiled checker (and build it if no process has)
    once per worker, before its first task, by checking a hover.

    A worker started by ``spawn`` or ``forkserver`` (macOS, Windows; Linux from Python 3.14)
    imports quadopt afresh and would otherwise pay for loading and verifying the kernel in the
    first task it is given; a forked worker inherits it and this costs one small check.
    """
    from quadopt.trajectories.fourier import FourierPrimitive

    check(FourierPrimitive(1.0, (0.0, 0.0, 1.0), [[0.1, 0.0, 0.0]], [[0.0, 0.0, 0.0]]), as_vehicle(vehicle))


def local_pool(workers: int, vehicle: Vehicle | str = "crazyflie2") -> Executor:
    """A local process pool for :func:`run_fleet` whose workers are warmed (:func:`warm_worker`)."""
    from concurrent.futures import ProcessPoolExecutor

    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InvalidInput("workers", workers, "a number of processes >= 1")
    name = vehicle if isinstance(vehicle, str) else as_vehicle(vehicle)
    return ProcessPoolExecutor(max_workers=workers, initializer=warm_worker, initargs=(name,))


#: A drone standing on the floor touches it: the floor of a take-off or a landing is the ground
#: itself, less round-off of the degree-9 piece at its ends (m).
FLOOR_ATOL = 1e-9


def item_envelope(envelope: Envelope | None, drone: Drone, kind: str) -> Envelope:
    """The limits one item is checked against: the user's, and always the floor.

    In a show the floor is always a limit (issue 15): ``FLOOR_CLEARANCE`` above the drone's ground
    while it flies, the ground itself during its take-off and landing (it starts and ends there).
    """
    floor = drone.ground - FLOOR_ATOL if kind in ("take-off", "landing") else drone.ground + FLOOR_CLEARANCE
    base = Envelope(floor=floor)
    if envelope is None:
        return base
    if kind in ("take-off", "landing") and envelope.floor is not None:
        envelope = dataclasses.replace(envelope, floor=None)  # the ground rules near it
    return envelope.merged(base)


def run_fleet(fleet: Fleet, vehicle: Vehicle | str, *, executor: Executor | None = None,
              envelope: Envelope | None = None) -> FleetReport:
    """Check every drone of a fleet and the separation of every pair, certified.

    Parameters
    ----------
    fleet : Fleet
    vehicle : Vehicle or str
        Every drone's vehicle.
    executor : concurrent.futures.Executor, optional
        Where the items (segments, transitions, take-offs, landings) of all drones are checked:
        ``None`` checks them here, one after another; a ``ProcessPoolExecutor`` spreads them over
        local cores; a Dask ``distributed.Client(...).get_executor()`` over a cluster, unchanged.
        The report is the same either way.
    envelope : Envelope, optional
        Speed, acceleration, tilt, rate, altitude and arena limits for every drone
        (:class:`~quadopt.checking.Envelope`); the floor is always one (:func:`item_envelope`).

    Returns
    -------
    FleetReport
    """
    if not isinstance(fleet, Fleet):
        raise InvalidInput("run_fleet.fleet", fleet, "a Fleet")
    vehicle = as_vehicle(vehicle)
    if executor is not None and not isinstance(executor, Executor) and not hasattr(executor, "submit"):
        raise InvalidInput("run_fleet.executor", executor, "a concurrent.futures.Executor or None")
    items = [d.items() for d in fleet.drones]
    if envelope is not None and not isinstance(envelope, Envelope):
        raise InvalidInput("run_fleet.envelope", envelope, "a quadopt.checking.Envelope or None")
    tasks = [(it.trajectory, it.yaw, item_envelope(envelope, d, it.kind))
             for d, its in zip(fleet.drones, items) for it in its]
    tracks = [Track(d.name, tuple(it.trajectory for it in its)) for d, its in zip(fleet.drones, items)]
    if executor is None:
        verdicts = _check_items(vehicle, tasks)
        sep = certify_separation(tracks, fleet.radii)
    else:
        size = max(1, -(-len(tasks) // MAX_BATCHES))
        futures = [executor.submit(_check_items, vehicle, tasks[k:k + size])
                   for k in range(0, len(tasks), size)]
        # the separation here, while the workers check (this process would only wait otherwise)
        sep = certify_separation(tracks, fleet.radii)
        verdicts = [v for f in futures for v in f.result()]
    reports, k = [], 0
    for d, its in zip(fleet.drones, items):
        rep = tuple(ItemReport(it, v) for it, v in zip(its, verdicts[k:k + len(its)]))
        k += len(its)
        whole = merge_reports([r.report for r in rep], its[0].t0, its[-1].t_end, vehicle.name)
        reports.append(ShowReport(d.show(), vehicle, rep, whole))
    return FleetReport(fleet, vehicle, tuple(reports), sep, tuple(d.start() for d in fleet.drones))
