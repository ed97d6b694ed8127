"""The screen: sampled margins of many amplitudes at once, through the one copy of the physics.

A sample value is a true value, so a negative sampled margin is a certain violation; a pass needs
every margin to clear a sampling-error bound estimated from second differences. What the screen
leaves unsure, the checker decides. Used by :func:`feasibility_map` and by the first-boundary scan
of :func:`max_amplitude`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.optimisation._context import _Problem, _sample_times
from quadopt.physics._kernel import Layout
from quadopt.physics.dynamics import numeric_guard
from quadopt.physics.envelope import envelope_jets
from quadopt.physics.jet import Jet
from quadopt.physics.signals import acceleration_derivatives, path_order, signals_from_derivatives
from quadopt.trajectories.fourier import FourierPrimitive


def screen(pb: _Problem, prim: FourierPrimitive, amplitudes: np.ndarray, t: np.ndarray | None = None):
    """Classify each amplitude of "A times ``prim``" by sampled margins against ``pb``'s vehicle and
    yaw: +1 surely inside, -1 surely violated, 0 unsure.

    Returns ``(thrust_class, motor_class)``, each (len(amplitudes),) int arrays; the motor class
    covers the rotor forces (eq. 12) and, for a vehicle with motor lag, the motor commands.
    """
    cfg = pb.settings
    if t is None:
        t = _sample_times(prim, cfg.screen_samples_per_feature, 2 * cfg.screen_samples_per_feature, True)
    amps = np.asarray(amplitudes, dtype=float)
    sig = _values(pb, prim, amps, t)  # (n, S, width): the Layout's columns
    v = pb.vehicle
    thrust, motors = sig[:, :, Layout.thrust], sig[:, :, Layout.motors]
    cos_roll = sig[:, :, Layout.cos_roll]
    unsure = (thrust.min(axis=1) < cfg.screen_singular) | (cos_roll.min(axis=1) < cfg.screen_singular)

    def band(q: np.ndarray, lo: float, hi: float) -> np.ndarray:  # smallest slack of each quantity
        return np.minimum(hi - q.max(axis=1), q.min(axis=1) - lo)

    groups = [[(thrust[:, :, None], band(thrust[:, :, None], v.thrust_min, v.thrust_max))],
              [(motors, band(motors, v.f_min, v.f_max))]]
    if v.has_lag:
        u, r = sig[:, :, Layout.commands], sig[:, :, Layout.roots]
        slack = np.concatenate([math.sqrt(v.f_max) * r - u, u - math.sqrt(v.f_min) * r], axis=2)
        groups[1].append((slack, slack.min(axis=1)))
    if pb.envelope is not None:  # the envelope's rows count with the rotors ("feasible")
        rows = _envelope_values(pb, prim, amps, t)
        groups[1].append((rows, rows.min(axis=1)))
    classes = []
    for group in groups:
        q = np.concatenate([g[0] for g in group], axis=2)
        lowest = np.concatenate([g[1] for g in group], axis=1)  # (n, Q)
        # a surely violated amplitude needs no error bound: second differences (the slack of
        # "max" and "min" of one quantity have the same) only for the others
        need = np.flatnonzero(np.all(lowest >= 0, axis=1))
        curvature = np.full(lowest.shape, np.inf)
        if t.size > 2 and need.size:
            qn = q[need]
            curvature[need] = np.abs(qn[:, 2:] - 2.0 * qn[:, 1:-1] + qn[:, :-2]).max(axis=1)
        classes.append(_classify(lowest, curvature, unsure, cfg.screen_safety))
    return classes[0], classes[1]


def _values(pb: _Problem, prim: FourierPrimitive, amps: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The :class:`~quadopt.physics._kernel.Layout` columns (thrust, rotor forces, cos(roll)[,
    commands, roots]) of "A times ``prim``" for each of the n amplitudes at the S times, as an
    (n, S, width) array, through :mod:`quadopt.physics.signals` (the compiled rigid body when
    it is available, ~5x the numpy jets on a map column)."""
    n, s = amps.size, t.size
    order = path_order(pb.vehicle, 2)
    unit = acceleration_derivatives(prim, t, order, pb.vehicle)  # at A = 1: linear in A
    d = (amps[:, None, None] * unit[None]).reshape(n * s, unit.shape[1])
    yaw: Any = pb.const_yaw
    if yaw is None:
        yaw = np.tile(pb.yaw.derivatives(t, order).T, (n, 1))
    sig = signals_from_derivatives(d, yaw, pb.vehicle, 2)
    return sig.data[0].T.reshape(n, s, sig.layout.width)


def _envelope_values(pb: _Problem, prim: FourierPrimitive, amps: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The envelope's rows (:func:`quadopt.physics.envelope.envelope_jets`, numpy jets) of "A times
    ``prim``" for each of the n amplitudes at the S times: (n, S, R). The centre a0 stays, every
    derivative is linear in A (eq. 2)."""
    n, s = amps.size, t.size
    top = 4 if pb.envelope.needs_attitude() else 2
    d = prim.derivatives(t, top)  # (top + 1, S, 3), unit amplitude
    a0 = np.asarray(prim.a0, dtype=float)
    scaled = [amps[:, None, None] * (d[k] - (a0 if k == 0 else 0.0))[None] + (a0 if k == 0 else 0.0)
              for k in range(top + 1)]  # (n, S, 3) each
    pos = tuple(Jet([scaled[k][:, :, i].ravel() / math.factorial(k) for k in range(top + 1)])
                for i in range(3))
    yaw: Any = pb.const_yaw
    if yaw is None or pb.envelope.yaw_rate is not None:
        y = pb.yaw.derivatives(t, max(top - 2, 1))
        yaw = Jet([np.tile(np.broadcast_to(y[k], t.shape), n) / math.factorial(k) for k in range(len(y))])
    rows = envelope_jets(pos, yaw, pb.vehicle, pb.envelope, guard=numeric_guard)
    return np.stack([np.broadcast_to(r.c[0], (n * s,)) for r in rows], axis=1).reshape(n, s, len(rows))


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
