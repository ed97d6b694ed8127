"""The sampled CSV of a show: its nominal inputs at a fixed rate, with units in the header and a
beat and show-item column (re-exported by :mod:`quadopt.shows.export`)."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadopt._validate import finite_float
from quadopt.errors import InvalidInput
from quadopt.physics.dynamics import nominal_inputs
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.shows._model import Choreography
from quadopt.trajectories.fourier import as_yaw
from quadopt.trajectories.protocols import is_trajectory

__all__ = ["SAMPLE_COLUMNS", "SAMPLE_UNITS", "SAMPLE_HEADER", "sample_show", "write_samples_csv"]


def _as_path(obj: Any, yaw: Any) -> tuple[Any, Any]:
    """The path and its yaw object (a show's own yaw unless ``yaw`` is given; else 0)."""
    if isinstance(obj, Choreography):
        return obj.trajectory(), as_yaw(obj.yaw_trajectory() if yaw is None else yaw)
    if not is_trajectory(obj):
        raise InvalidInput("trajectory", obj, "a Choreography or a quadopt.trajectories.Trajectory")
    return obj, as_yaw(0.0 if yaw is None else yaw)



# -- the sampled CSV ---------------------------------------------------------------------------------------
#: Columns of the sampled CSV and their units: time s; position m; velocity m/s; acceleration
#: m/s^2; Euler yaw rad; collective thrust m/s^2 (mass-normalised, eq. 17); body rates rad/s
#: (w = vee(R^T R_dot)); rotor forces m/s^2 (mass-normalised, paper numbering, eq. 11).
SAMPLE_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw", "thrust",
                  "wx", "wy", "wz", "f1", "f2", "f3", "f4")
#: The unit of each column of :data:`SAMPLE_COLUMNS`.
SAMPLE_UNITS = dict(zip(SAMPLE_COLUMNS, ("s",) + ("m",) * 3 + ("m/s",) * 3 + ("m/s^2",) * 3 + ("rad",)
                        + ("m/s^2",) + ("rad/s",) * 3 + ("m/s^2",) * 4))
#: The header of the sampled CSV: every column with its unit, then the beat (beats since the show's
#: start, on its beat grid; empty for a path that is not a show) and the show item (segment,
#: transition, lead-in or lead-out) that owns the sample.
SAMPLE_HEADER = tuple(f"{c} [{SAMPLE_UNITS[c]}]" for c in SAMPLE_COLUMNS) + ("beat", "item")


def sample_show(trajectory: Any, vehicle: Vehicle, rate: float = 100.0, yaw: Any = None) -> np.ndarray:
    """The show sampled at ``rate`` Hz: an array (T, 19) with the columns of :data:`SAMPLE_COLUMNS`.

    The samples are ``t0 + k / rate`` and the end time; at a join, the later piece's values.
    """
    path, yaw = _as_path(trajectory, yaw)
    vehicle = as_vehicle(vehicle)
    rate = finite_float("rate", rate, positive=True)
    n = int(math.floor(path.duration * rate + 1e-9))
    t = path.t0 + np.arange(n + 1) / rate
    if path.t0 + path.duration - t[-1] > 1e-9:
        t = np.append(t, path.t0 + path.duration)
    d = path.derivatives(t, 2)
    yv = yaw.derivatives(t, 0)[0]
    ni = nominal_inputs(path, vehicle, t, yaw)
    return np.column_stack([t, d[0], d[1], d[2], yv, ni.thrust, ni.body_rates, ni.motor_forces])


def write_samples_csv(trajectory: Any, vehicle: Vehicle, path: str | Path, rate: float = 100.0,
                      yaw: Any = None) -> Path:
    """Write :func:`sample_show` as a CSV with the header :data:`SAMPLE_HEADER`; returns the path.

    Units are in the header (``x [m]``); for a show the last two columns are the beat (a float:
    beat 4.5 is half way through the fifth beat) and the name of the item playing.
    """
    data = sample_show(trajectory, vehicle, rate, yaw)
    beats, names = _beats_and_items(trajectory, data[:, 0])
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(SAMPLE_HEADER)
        for row, beat, name in zip(data, beats, names):
            w.writerow([repr(float(x)) for x in row] + [beat, name])
    return path


def _beats_and_items(trajectory: Any, t: np.ndarray) -> tuple[list[str], list[str]]:
    """Per sample time: the beat (text) and the show item's name, or empty cells for a bare path."""
    if not isinstance(trajectory, Choreography):
        return [""] * t.size, [""] * t.size
    items = trajectory.items()
    starts = np.array([it.t0 for it in items])
    owner = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(items) - 1)
    beats = (t - trajectory.t0) / trajectory.beat
    return [repr(float(b)) for b in beats], [items[i].name for i in owner]
