"""The paper's Fig. 7 in simulation: the amplitude at which motor commands saturate 1 % of the time.

Sec. VI of the paper: "The side-to-side motion was performed for various frequencies. The amplitude
was increased in small steps of 1 to 2 cm starting from 0 m ... Fig. 7 ... marks amplitudes where
motor commands are saturated 1 % of the time." :func:`saturation_map` does that in rotorpy, tempo by
tempo: it steps the amplitude up a given grid until a flight saturates at least the threshold, then
bisects between the last step below and the first above.
"""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput
from quadopt.flight import _plant
from quadopt.flight._fly import fly
from quadopt.physics.vehicle import as_vehicle
from quadopt.trajectories.fourier import FourierPrimitive

#: The paper's measure (Fig. 7): motor commands saturated 1 % of the time.
SATURATION_THRESHOLD = 0.01
#: Bisection stops when the bracket is this narrow relative to its top (0.2 %: ten times finer than
#: the 2 % agreement the tests ask of the onset).
BISECT_RTOL = 2e-3
#: Simulator steps per period of a sweep's flights (unless ``dt`` is given): the cost of a flight
#: is then the same at every tempo, and 1 % of a two-period flight is five steps.
STEPS_PER_PERIOD = 256
#: Longest step of a sweep's flights, s: the controller's 60 rad/s attitude loop wants
#: dt * 60 well below 1.
MAX_DT = 0.004


@dataclasses.dataclass(frozen=True, eq=False)
class SaturationOnset:
    """Where one tempo starts to saturate.

    Attributes
    ----------
    omega : float, rad/s
    onset : float, m
        Midpoint of :attr:`bracket`; ``nan`` when no amplitude of the grid reached the threshold.
    bracket : (float, float), m
        Largest amplitude flown below the threshold and smallest at or above it.
    amplitudes, saturations : (F,) arrays
        Every flight at this tempo, in the order flown (steps, then bisection).
    """

    omega: float
    onset: float
    bracket: tuple[float, float]
    amplitudes: np.ndarray
    saturations: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class SaturationMap:
    """Fig. 7 in simulation: the 1 % saturation onset per tempo beside the predicted boundaries.

    Attributes
    ----------
    omegas : (W,) array, rad/s
    onsets : tuple of SaturationOnset
    paper_boundary : (W,) array, m
        Certified single-rotor boundary of the paper's model (:meth:`quadopt.Vehicle.paper_model`: instant
        motors, no rotor drag).
    lag_boundary : (W,) array, m
        Certified boundary of the vehicle as flown (its motor lag and rotor drag; equal to the
        paper's for a vehicle with neither).
    threshold : float
    """

    omegas: np.ndarray
    onsets: tuple[SaturationOnset, ...]
    paper_boundary: np.ndarray
    lag_boundary: np.ndarray
    threshold: float

    @property
    def onset(self) -> np.ndarray:
        """(W,) array, m: the onset amplitude per tempo."""
        return np.array([o.onset for o in self.onsets])

    def as_dict(self) -> dict[str, Any]:
        return {"threshold": self.threshold, "omegas": self.omegas.tolist(),
                "paper_boundary_m": self.paper_boundary.tolist(),
                "lag_boundary_m": self.lag_boundary.tolist(),
                "tempos": [{"omega": o.omega, "onset_m": o.onset, "bracket_m": list(o.bracket),
                            "flights": [{"amplitude_m": a, "saturation": s}
                                        for a, s in zip(o.amplitudes.tolist(), o.saturations.tolist())]}
                           for o in self.onsets]}

    def __str__(self) -> str:
        lines = [f"  {'omega':>7} {'onset':>8} {'lag bound':>10} {'ratio':>7} {'paper bound':>12} "
                 f"{'ratio':>7} {'flights':>8}", "  " + "-" * 66]
        for o, lag, paper in zip(self.onsets, self.lag_boundary, self.paper_boundary):
            lines.append(f"  {o.omega:>7.3f} {o.onset:>8.4f} {lag:>10.4f} {o.onset / lag:>7.3f} "
                         f"{paper:>12.4f} {o.onset / paper:>7.3f} {o.amplitudes.size:>8d}")
        lines.append(f"  (rad/s, m; onset: {100 * self.threshold:g} % of the time some motor command "
                     "is clipped; bounds certified by the checker)")
        return "\n".join(lines)


def saturation_onset(shape: FourierPrimitive, vehicle: Any, omega: float, amplitudes: Any,
                     threshold: float = SATURATION_THRESHOLD, rtol: float = BISECT_RTOL,
                     progress: Callable[[int, int], None] | None = None,
                     **fly_options: Any) -> SaturationOnset:
    """Step "A times ``shape``" at ``omega`` up ``amplitudes`` until a flight saturates, then bisect.

    Parameters
    ----------
    shape : FourierPrimitive
        Unit shape (A multiplies every a_k, b_k; a0 kept), retimed to ``omega``.
    vehicle : Vehicle or preset name
    omega : float, rad/s
    amplitudes : (S,) array_like, m, increasing, > 0
        The steps (the paper: 1 to 2 cm from 0).
    threshold : float
        Saturation fraction that marks the onset (default 1 %).
    rtol : float
        Relative width at which the bisection stops.
    progress : callable, optional
        ``progress(done, total)`` after each flight (total is an estimate while stepping).
    **fly_options
        Passed to :func:`~quadopt.flight.fly` (periods, dt, controller, aero, wind); ``dt``
        defaults to the period over :data:`STEPS_PER_PERIOD`, at most :data:`MAX_DT`.
    """
    vehicle = as_vehicle(vehicle)
    omega = finite_float("omega", omega, positive=True)
    steps = finite_array("amplitudes", amplitudes, (None,))
    if steps.size == 0 or np.any(steps <= 0) or np.any(np.diff(steps) <= 0):
        raise InvalidInput("amplitudes", amplitudes, "increasing amplitudes > 0, m")
    threshold = finite_float("threshold", threshold, positive=True)
    rtol = finite_float("rtol", rtol, positive=True)
    prim = shape.with_omega(omega)
    fly_options.setdefault("dt", min(prim.period / STEPS_PER_PERIOD, MAX_DT))
    flown: list[tuple[float, float]] = []
    n_bisect = max(1, math.ceil(math.log2(1.0 / rtol)))

    def run(a: float) -> float:
        s = fly(prim.scaled(a), vehicle, **fly_options).saturation
        flown.append((a, s))
        if progress is not None:
            progress(len(flown), len(flown) + n_bisect)
        return s

    below, above = 0.0, math.nan
    for a in steps:
        if run(float(a)) >= threshold:
            above = float(a)
            break
        below = float(a)
    if math.isnan(above):
        onset = math.nan
    else:
        while above - below > rtol * above:
            mid = 0.5 * (below + above)
            if run(mid) >= threshold:
                above = mid
            else:
                below = mid
        onset = 0.5 * (below + above)
    a, s = (np.array(x) for x in zip(*flown))
    return SaturationOnset(omega, onset, (below, above), a, s)


def _onset_job(args: tuple[Any, ...]) -> SaturationOnset:
    shape, vehicle, omega, amplitudes, threshold, rtol, fly_options = args
    return saturation_onset(shape, vehicle, omega, amplitudes, threshold, rtol, **fly_options)


def saturation_map(shape: FourierPrimitive, vehicle: Any, omegas: Any, amplitudes: Any,
                   threshold: float = SATURATION_THRESHOLD, rtol: float = BISECT_RTOL,
                   workers: int | None = None, progress: Callable[[int, int], None] | None = None,
                   margin: float | None = None, **fly_options: Any) -> SaturationMap:
    """Fig. 7 in simulation: :func:`saturation_onset` at each tempo, with the predicted boundaries.

    Parameters
    ----------
    shape, vehicle, amplitudes, threshold, rtol, **fly_options
        As :func:`saturation_onset`.
    omegas : (W,) array_like, rad/s
    workers : int, optional
        Processes flying tempos side by side (default: one per core, at most one per tempo; 1 flies
        them in this process).
    progress : callable, optional
        ``progress(done, total)`` after each tempo.
    margin : float, optional
        m/s^2 per rotor: the reserve of the predicted boundaries (the flights fly the vehicle itself).

    Returns
    -------
    SaturationMap
        With the single-rotor boundaries of :func:`quadopt.max_amplitude` for the paper's model
        and for the vehicle as flown, each certified by the checker.
    """
    from quadopt.optimisation import max_amplitude

    _plant.require_rotorpy()
    vehicle = as_vehicle(vehicle)
    omegas = finite_array("omegas", np.atleast_1d(np.asarray(omegas, dtype=float)), (None,))
    if omegas.size == 0 or np.any(omegas <= 0):
        raise InvalidInput("omegas", omegas, "one or more frequencies > 0, rad/s")
    if not isinstance(shape, FourierPrimitive):
        raise InvalidInput("shape", shape, "a FourierPrimitive (the unit shape)")
    jobs = [(shape, vehicle, float(w), amplitudes, threshold, rtol, fly_options) for w in omegas]
    n = len(jobs)
    workers = min(n, os.cpu_count() or 1) if workers is None else int(workers)
    onsets: list[SaturationOnset] = []
    if workers <= 1:
        for job in jobs:
            onsets.append(_onset_job(job))
            if progress is not None:
                progress(len(onsets), n)
    else:
        with ProcessPoolExecutor(workers) as pool:
            for o in pool.map(_onset_job, jobs):
                onsets.append(o)
                if progress is not None:
                    progress(len(onsets), n)
    paper = np.array([max_amplitude(shape, vehicle.paper_model(), omega=w, margin=margin) for w in omegas])
    lag = np.array([max_amplitude(shape, vehicle, omega=w, margin=margin) for w in omegas]) \
        if not vehicle.is_paper_model else paper.copy()
    return SaturationMap(omegas, tuple(onsets), paper, lag, threshold)


#: Tempos on which :func:`predicted_curves` traces the gray regions of the figure.
CURVE_POINTS = 40


def predicted_curves(shape: FourierPrimitive, vehicle: Any, omegas: Any,
                     progress: Callable[[int, int], None] | None = None,
                     margin: float | None = None) -> tuple[np.ndarray, ...]:
    """(omegas, paper, lag): certified single-rotor boundaries (m) on a dense grid over the range of
    ``omegas``, for the paper's model and for the vehicle as flown (:func:`quadopt.trace_boundary`)."""
    from quadopt.optimisation import trace_boundary

    vehicle = as_vehicle(vehicle)
    w = np.asarray(omegas, dtype=float)
    dense = np.linspace(w.min(), w.max(), CURVE_POINTS) if w.size > 1 else w
    paper = trace_boundary(shape, vehicle.paper_model(), dense, progress=progress, margin=margin).motor_limit
    lag = trace_boundary(shape, vehicle, dense, progress=progress, margin=margin).motor_limit \
        if not vehicle.is_paper_model else paper
    return dense, paper, lag
