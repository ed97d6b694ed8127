"""Feasibility maps: :func:`feasibility_map`, the gray regions of Figs. 4-6, cell by cell.

Each cell is screened by sampled margins (:mod:`quadopt.optimisation._screen`) and the cells left
unsure are checked; beyond the certified convex thrust limit every cell is dark gray.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from quadopt.optimisation._context import _Problem, _sample_times, _scales_with_omega
from quadopt.optimisation._convex import thrust_limit_convex
from quadopt.optimisation._inputs import Limit, _envelope, _grid, _sweep_inputs
from quadopt.optimisation._screen import screen
from quadopt.optimisation._settings import BoundarySettings, boundary_settings
from quadopt.physics.envelope import Envelope
from quadopt.physics.vehicle import Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["feasibility_map"]


def feasibility_map(shape: FourierPrimitive, vehicle: Vehicle | str, amplitudes: Any, omegas: Any,
                    yaw: Any = 0.0, progress: Callable[[int, int], None] | None = None, *,
                    margin: float | None = None, settings: BoundarySettings | None = None,
                    envelope: Envelope | None = None) -> np.ndarray:
    """Feasibility of "A times ``shape``" on a grid: what Figs. 4-6 shade.

    Parameters
    ----------
    shape : FourierPrimitive
    vehicle : Vehicle or str
    amplitudes : (M,) array_like, m, >= 0
    omegas : (W,) array_like, rad/s, > 0
    yaw : float or FourierYaw
    progress : callable, optional
        ``progress(done, total)`` after each omega column.
    margin : float, optional
        A reserve for feedback, m/s^2 per rotor: every limit is that of
        ``vehicle.with_margin(margin)``.
    settings : BoundarySettings, optional
        Tuning knobs (defaults: ``BoundarySettings()``).
    envelope : Envelope, optional
        A safety envelope, screened with the rotors (its rows on the same samples) and certified by
        ``check(..., envelope=...)``: a cell inside eq. (18) that breaks it is class 1.

    Returns
    -------
    (M, W) int array
        0 feasible; 1 infeasible by single rotors only (eq. 12; light gray); 2 infeasible by
        collective thrust (eq. 18; dark gray). A cell is what :func:`quadopt.check` says of it:
        2 if not ``thrust_feasible``, else 1 if not ``feasible`` (a singular attitude counts as 1,
        and so does an envelope limit broken).

    Notes
    -----
    The feasible amplitudes need not form one interval, so no boundary is assumed: amplitudes
    beyond the certified thrust limit of the convex program are dark gray (the upper thrust bound
    is convex in A); every other cell is screened with sampled margins of all its amplitudes at once
    (a negative sample is a true violation; a margin larger than the sampling-error bound, which
    is estimated from second differences with a safety factor, counts as a pass) and the checker
    decides the cells in between.
    """
    amps = _grid("amplitudes", amplitudes, positive=False)
    omegas, v, progress = _sweep_inputs(shape, vehicle, omegas, progress, margin)
    cfg = boundary_settings(settings)
    pb = _Problem(v, yaw, Limit.MOTORS, cfg, _envelope(envelope))
    out = np.empty((amps.size, omegas.size), dtype=int)
    u_max = math.inf
    if _scales_with_omega(shape, v):
        # above this A W^2 the thrust exceeds 4 f_max for sure (convex in A, checker-rejected)
        u_max = thrust_limit_convex(shape, v, settings=cfg) * shape.omega**2 * (1 + 2 * cfg.rtol_certify)
    for j, w in enumerate(omegas):
        col = np.full(amps.size, 2)
        live = np.flatnonzero(amps * w**2 <= u_max)
        if live.size:
            col[live] = _column(pb, shape.with_omega(float(w)), amps[live])
        out[:, j] = col
        if progress is not None:
            progress(j + 1, omegas.size)
    return out


def _column(pb: _Problem, prim: FourierPrimitive, amps: np.ndarray) -> np.ndarray:
    """The classes of the amplitudes ``amps`` of one column: screened, the unsure ones screened
    again on a denser grid, and the rest checked."""
    tc, mc = screen(pb, prim, amps)
    unsure = np.flatnonzero((tc == 0) | ((tc == 1) & (mc == 0)))
    if unsure.size:  # a denser screen of the few cells near a limit, before the checker
        per_feature = pb.settings.screen_samples_per_feature * pb.settings.screen_refine
        dense = _sample_times(prim, per_feature, 2 * per_feature, True)
        tc[unsure], mc[unsure] = screen(pb, prim, amps[unsure], t=dense)
    cls = np.where(tc == -1, 2, np.where(mc == -1, 1, 0))
    for k in np.flatnonzero((tc == 0) | ((tc == 1) & (mc == 0))):
        rep = pb.check(prim, float(amps[k]))
        cls[k] = 2 if not rep.thrust_feasible else (0 if rep.feasible else 1)
    return cls
