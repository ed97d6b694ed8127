"""The safety envelope in the checker: its rows at sample times and the margins of the report.

The limits and their rows on jets live in :mod:`quadopt.physics.envelope` (:class:`Envelope`,
:func:`envelope_jets`), shared with the optimisers. Here they become extra margin rows beside the
thrust and rotor rows of :func:`quadopt.check`, with their first and second time derivatives from
the same Taylor jets, and so go through the same grid, midpoint test and Newton refinement: a
limit crossed between two samples is found like a rotor limit is. The report gives the norm.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt.physics.envelope import (
    CRAZYFLIE_GYRO_RANGE,
    FLOOR_CLEARANCE,
    SKYBRUSH_DEFAULTS,
    Envelope,
    envelope_jets,
)
from quadopt.physics.jet import Jet

__all__ = ["Envelope", "EnvelopeMargin", "binding_limit", "envelope_rows", "envelope_margins",
           "envelope_jets", "CRAZYFLIE_GYRO_RANGE", "FLOOR_CLEARANCE", "SKYBRUSH_DEFAULTS"]


def envelope_rows(trajectory: Any, vehicle: Any, t: np.ndarray, yaw: Any, order: int,
                  envelope: Envelope) -> list[np.ndarray]:
    """The envelope's margin rows at times ``t`` and their time derivatives (as the checker's).

    Parameters
    ----------
    trajectory, vehicle, yaw
        As for :func:`quadopt.check` (``yaw`` through ``as_yaw``).
    t : (T,) array, s
    order : int, 2..4
        Margin order K: derivatives 0..K-2 of every row.
    envelope : Envelope

    Returns
    -------
    list of (R, T) arrays
        ``out[k]`` is the k-th time derivative of the R rows of :meth:`Envelope.limits`, in their
        order (:func:`envelope_jets` on numpy jets); :func:`envelope_margins` turns rows into
        margins.
    """
    from quadopt.physics.dynamics import SINGULAR_EPS

    n_der = order - 2
    top = n_der + 4 if envelope.needs_attitude() else n_der + 2  # attitude rates need snap
    d = trajectory.derivatives(t, top)
    pos = tuple(Jet([d[k][:, i] / math.factorial(k) for k in range(top + 1)]) for i in range(3))
    yaw_order = max(top - 2, n_der + 1)  # the attitude's, and the yaw rate's through n_der
    if hasattr(yaw, "value") and envelope.yaw_rate is None:
        yaw_jet: Any = float(yaw.value)  # a constant: the rigid body's cheaper path
    else:
        y = yaw.derivatives(t, yaw_order)
        yaw_jet = Jet([np.broadcast_to(y[k], t.shape) / math.factorial(k) for k in range(yaw_order + 1)])
    rows = envelope_jets(pos, yaw_jet, vehicle, envelope,
                         guard=lambda x: np.maximum(x, SINGULAR_EPS ** 2))
    out = []
    for k in range(n_der + 1):
        f = math.factorial(k)
        out.append(np.vstack([np.broadcast_to(r.c[k] * f, t.shape) for r in rows])
                   if rows else np.zeros((0, t.size)))
    return out


@dataclasses.dataclass(frozen=True)
class EnvelopeMargin:
    """The smallest slack of one envelope limit over the whole interval.

    Attributes
    ----------
    quantity : str
        ``"horizontal speed"``, ``"vertical speed"``, ``"acceleration"``, ``"tilt"``,
        ``"body rate x|y|z"``, ``"yaw rate"``, ``"altitude"``, ``"x"``, ``"y"``.
    bound : str
        ``"max"`` or ``"min"``.
    limit : float
        In the quantity's unit (m, m/s, m/s^2, rad, rad/s).
    margin : float
        ``limit - value`` for "max", ``value - limit`` for "min"; negative when violated.
    time : float, s
    value : float
        The quantity at ``time`` (a norm for speed, acceleration, rates; the angle for tilt).
    lower : float
        A proven lower bound of the margin over the whole interval, in the quantity's unit: the
        row (the squared norm's slack for a norm) is proven to within ``CERT_TOL max(1, |row|)``
        of its smallest value, and mapped to the margin by the same increasing function as
        ``margin`` (-inf where nothing is proven).
    """

    quantity: str
    bound: str
    limit: float
    margin: float
    time: float
    value: float
    lower: float = -math.inf

    @property
    def ok(self) -> bool:
        return self.margin >= 0.0

    @property
    def relative(self) -> float:
        """Margin over the limit's size: how the binding limit is chosen across units."""
        return self.margin / max(abs(self.limit), 1e-300) if self.limit else self.margin

    def describe(self) -> str:
        unit = _UNITS.get(self.quantity.split(" ")[0] if self.quantity.startswith("body") else
                          self.quantity, "")
        lim = "the floor" if (self.quantity == "altitude" and self.bound == "min") else (
            "the ceiling" if self.quantity == "altitude" else f"its {self.bound}")
        if self.margin < 0:
            return (f"{self.quantity} {self.value:.4g} {unit} passes {lim} {self.limit:.4g} {unit} by "
                    f"{-self.margin:.3g} {unit} at t = {self.time:.3f} s")
        return (f"{self.quantity} stays {self.margin:.3g} {unit} inside {lim} {self.limit:.4g} {unit} "
                f"(closest at t = {self.time:.3f} s)")


_UNITS = {"horizontal speed": "m/s", "vertical speed": "m/s", "acceleration": "m/s^2",
          "tilt": "rad", "body": "rad/s", "yaw rate": "rad/s", "altitude": "m", "x": "m", "y": "m"}


def envelope_margins(envelope: Envelope, rows: np.ndarray, times: np.ndarray,
                     lower: np.ndarray | None = None) -> tuple[EnvelopeMargin, ...]:
    """Margins from the smallest value of each row (``rows``) and when (``times``); ``lower``,
    proven lower bounds of the rows, become the margins' ``lower``."""
    out = []
    lower = np.full(len(rows), -np.inf) if lower is None else lower
    for (q, b, lim), r, t, low in zip(envelope.limits(), rows, times, lower):
        value, margin = _value_and_margin(q, b, lim, float(r))
        proven = -math.inf if not low > -math.inf else min(_value_and_margin(q, b, lim, float(low))[1],
                                                            margin)
        out.append(EnvelopeMargin(q, b, float(lim), float(margin), float(t), float(value), float(proven)))
    return tuple(out)


def _value_and_margin(q: str, b: str, lim: float, r: float) -> tuple[float, float]:
    """The quantity and its margin from a row's value: an increasing function of the row, so a
    lower bound of the row maps to a lower bound of the margin."""
    if q in ("horizontal speed", "acceleration") or q.startswith("body rate") or q == "yaw rate":
        value = math.sqrt(max(lim * lim - r, 0.0))  # row = lim^2 - norm^2
        return value, lim - value
    if q == "tilt":
        cos_t = r + math.cos(lim)  # row = cos(tilt) - cos(limit)
        value = math.acos(min(1.0, max(-1.0, cos_t)))
        return value, lim - value
    if q == "vertical speed":
        return (lim - r if b == "max" else r + lim), r
    return (lim + r if b == "min" else lim - r), r  # positions: the row is the slack in metres


def binding_limit(report: Any) -> str:
    """The limit that binds a :class:`~quadopt.checking.FeasibilityReport`, in words.

    ``"collective thrust (thrust max)"``, ``"rotor force (rotor 2 max)"``, ``"motor command (rotor
    1 command max)"`` or ``"envelope: horizontal speed max 8"``: of the rotor bounds and the
    envelope limits, the one nearest its bound relative to its size (a rotor margin over
    f_max - f_min, an envelope margin over its limit, :attr:`EnvelopeMargin.relative`).
    """
    b = report.binding
    kind = {"thrust": "collective thrust", "force": "rotor force", "command": "motor command"}[b.kind]
    span = report.bound("rotor 1", "max").limit - report.bound("rotor 1", "min").limit
    e = report.envelope_binding
    if e is not None and e.relative < b.margin / span:
        return f"envelope: {e.quantity} {e.bound} {e.limit:.4g}"
    return f"{kind} ({b.quantity} {b.bound})"
