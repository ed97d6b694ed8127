"""The screen: sampled margins of many amplitudes at once, through the one copy of the physics.

A sample value is a true value, so a negative sampled margin is a certain violation; a pass needs
every margin to clear a sampling-error bound estimated from second differences. What the screen
leaves unsure, the checker decides. Used by :func:`feasibility_map` and by the first-boundary scan
of :func:`max_amplitude`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quadopt.optimisation._context import _Problem, _sample_times
from quadopt.physics import _kernel
from quadopt.physics.dynamics import SINGULAR_EPS, rigid_body
from quadopt.physics.jet import Jet
from quadopt.trajectories.fourier import FourierPrimitive


def screen(pb: _Problem, prim: FourierPrimitive, amplitudes: np.ndarray, t: np.ndarray | None = None):
    """Classify each amplitude of "A times ``prim``" by sampled margins against ``pb``'s vehicle and
    yaw: +1 surely inside, -1 surely violated, 0 unsure.

    Returns ``(thrust_class, motor_class)``, each (len(amplitudes),) int arrays.
    """
    cfg = pb.settings
    if t is None:
        t = _sample_times(prim, cfg.screen_samples_per_feature, 2 * cfg.screen_samples_per_feature, True)
    amps = np.asarray(amplitudes, dtype=float)
    vals = _values(pb, prim, amps, t)  # (n, S, 6): thrust, f1..f4, cos(roll)
    v = pb.vehicle
    low = vals.min(axis=1)  # (n, 6)
    high = vals[:, :, :5].max(axis=1)
    unsure = (low[:, 0] < cfg.screen_singular) | (low[:, 5] < cfg.screen_singular)
    upper = np.array([v.thrust_max] + [v.f_max] * 4)
    lower = np.array([v.thrust_min] + [v.f_min] * 4)
    lowest = np.minimum(upper - high, low[:, :5] - lower)  # (n, 5): smallest slack of each
    classes = []
    for cols in (slice(0, 1), slice(1, 5)):
        # a surely violated amplitude needs no error bound: second differences (the slack of
        # "max" and "min" of one quantity have the same) only for the others
        need = np.flatnonzero(np.all(lowest[:, cols] >= 0, axis=1))
        curvature = np.full((amps.size, cols.stop - cols.start), np.inf)
        if t.size > 2 and need.size:
            q = vals[need, :, cols]
            curvature[need] = np.abs(q[:, 2:] - 2.0 * q[:, 1:-1] + q[:, :-2]).max(axis=1)
        classes.append(_classify(lowest[:, cols], curvature, unsure, cfg.screen_safety))
    return classes[0], classes[1]


def _values(pb: _Problem, prim: FourierPrimitive, amps: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Thrust, rotor forces f1..f4 (m/s^2) and cos(roll) of "A times ``prim``" for each of the
    n amplitudes at the S times, as an (n, S, 6) array: the compiled rigid body when it is
    available (the checker's fast path, ~5x the numpy jets on a map column), else the jets."""
    n, s = amps.size, t.size
    kern = _kernel.kernel(2)
    if kern is not None:
        unit = _kernel.acceleration_derivatives(prim, t, 2)  # (S, 9), at A = 1
        d = (amps[:, None, None] * unit[None]).reshape(n * s, 9)
        y = np.tile(pb.yaw.derivatives(t, 2).T, (n, 1))
        return kern(d, y, _kernel.vehicle_params(pb.vehicle)).reshape(n, s, 6)
    d = prim.derivatives(t, 4)
    acc = tuple(Jet.from_derivatives([(amps[:, None] * d[2 + r][None, :, i]).ravel()
                                      for r in range(3)]) for i in range(3))
    if pb.const_yaw is not None:
        yaw_jet: Any = pb.const_yaw
    else:
        yd = pb.yaw.derivatives(t, 2)
        yaw_jet = Jet.from_derivatives([np.broadcast_to(yd[r], (n, s)).ravel() for r in range(3)])
    rb = rigid_body(acc, yaw_jet, pb.vehicle, guard=lambda x: np.maximum(x, SINGULAR_EPS))
    return np.stack([np.broadcast_to(x.c[0], (n * s,)).reshape(n, s)
                     for x in (rb.thrust, *rb.motors, rb.cos_roll)], axis=2)


def _classify(lowest: np.ndarray, curvature: np.ndarray, unsure: np.ndarray, safety: float) -> np.ndarray:
    """``lowest``: (n, Q) smallest sampled slack of each quantity; ``curvature``: (n, Q) largest
    second difference of it; +1 surely inside, -1 surely violated, 0 unsure (the sampling error
    of a minimum is at most curvature / 8, times ``safety``: :class:`BoundarySettings`)."""
    lower = lowest - safety * curvature / 8.0
    out = np.zeros(lowest.shape[0], dtype=int)
    out[np.all(lower > 0, axis=1)] = 1
    out[np.any(lowest < 0, axis=1)] = -1  # a sample value is a true value: certain
    out[unsure & (out == 1)] = 0
    return out
