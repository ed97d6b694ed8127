"""The nominal-input signals at many samples: the one entry to the compiled kernel and its numpy
fallback.

Every fast caller (the checker's margins, the maps' screens, :func:`rotor_forces`) asks
:func:`signals_from_derivatives` (or :func:`signals` for a trajectory) and gets a
:class:`Signals` whose columns are named by :class:`~quadopt.physics._kernel.Layout`. This
module picks the back-end: the compiled evaluator of the physics when a C compiler is available,
else the numpy jets (:func:`quadopt.physics.dynamics.numeric_jets`, with its one singularity
guard). Both compute the same expression graph.
"""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from quadopt.physics import _kernel
from quadopt.physics._kernel import Layout
from quadopt.physics._kernel_rows import limit_params
from quadopt.physics.dynamics import _times, first_path_order, numeric_jets
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import as_yaw
from quadopt.trajectories.protocols import Trajectory

__all__ = ["Layout", "Signals", "acceleration_derivatives", "limit_rows", "limit_rows_from_derivatives",
           "path_order", "rotor_forces", "signals", "signals_from_derivatives"]

#: Samples per chunk of :func:`rotor_forces` (small enough to stay in cache, large enough that the
#: per-call overhead vanishes).
ROTOR_CHUNK = 16384


@dataclasses.dataclass(frozen=True)
class Signals:
    """Signals and their time derivatives at T samples.

    Attributes
    ----------
    data : (K - 1, width, T) array
        ``data[k]`` is the k-th time derivative of the :class:`Layout` columns.
    layout : Layout
    """

    data: np.ndarray
    layout: Layout

    @property
    def thrust(self) -> np.ndarray:
        """(K - 1, T), m/s^2 (and per s^k)."""
        return self.data[:, Layout.thrust]

    @property
    def motors(self) -> np.ndarray:
        """(K - 1, 4, T), m/s^2: rotor forces f1..f4."""
        return self.data[:, Layout.motors]

    @property
    def cos_roll(self) -> np.ndarray:
        """(K - 1, T): the attitude's singularity monitor."""
        return self.data[:, Layout.cos_roll]

    @property
    def commands(self) -> np.ndarray | None:
        """(K - 1, 4, T), m/s^2: u_i = f_i + (tau/2) f_i' (None without motor lag)."""
        return self.data[:, Layout.commands] if self.layout.lag else None

    @property
    def roots(self) -> np.ndarray | None:
        """(K - 1, 4, T): sqrt(f_i) (None without motor lag)."""
        return self.data[:, Layout.roots] if self.layout.lag else None


def path_order(vehicle: Vehicle, order: int) -> int:
    """The jet order of the acceleration that margin order K needs: K, or K + 1 with motor lag."""
    return order + (1 if vehicle.has_lag else 0)


def acceleration_derivatives(trajectory: Any, t: np.ndarray, order: int,
                             vehicle: Vehicle | None = None) -> np.ndarray:
    """Derivatives 2..order+2 of the position, (T, 3 (order + 1)), in the kernel's input layout;
    1..order+2 for a vehicle with rotor drag, whose physics reads the velocity too."""
    first = 2 if vehicle is None else first_path_order(vehicle)
    return trajectory.derivatives_flat(t, first, order + 2)  # the Trajectory protocol


def signals_from_derivatives(d: np.ndarray, yaw: Any, vehicle: Vehicle, order: int,
                             parallel: bool = True) -> Signals:
    """The signals of margin order K (derivatives 0..K-2) from path derivatives.

    Parameters
    ----------
    d : (T, 3 (J + 1)) array
        Position derivatives 2..J+2 (1..J+2 with rotor drag; :func:`acceleration_derivatives`),
        J = :func:`path_order`.
    yaw : float or (T, J + 1) array
        A constant yaw (rad), or the yaw's derivatives 0..J at each sample.
    vehicle : Vehicle
    order : int, 2..4
        Margin order K.
    parallel : bool
        Let the compiled kernel split large arrays over two threads.
    """
    layout = Layout(vehicle.has_lag)
    jet_order = path_order(vehicle, order)
    n = d.shape[0]
    kern = _kernel.kernel(order, _kernel.variant_of(vehicle))
    if kern is not None:
        if isinstance(yaw, (int, float)):
            y = np.zeros((n, jet_order + 1))
            y[:, 0] = yaw
        else:
            y = yaw
        raw = kern(d, y, _kernel.vehicle_params(vehicle), parallel=parallel)
        return Signals(raw.reshape(n, order - 1, layout.width).transpose(1, 2, 0), layout)
    rb, commands, roots = numeric_jets(d, yaw, vehicle, jet_order)
    data = np.empty((order - 1, layout.width, n))
    for k in range(order - 1):
        fk = math.factorial(k)
        for c, x in enumerate(layout.pack(rb.thrust, rb.motors, rb.cos_roll, commands, roots)):
            data[k, c] = np.broadcast_to(x.c[k], (n,)) * fk
    return Signals(data, layout)


def limit_rows_from_derivatives(d: np.ndarray, yaw: Any, vehicle: Vehicle, order: int,
                                parallel: bool = True) -> np.ndarray | None:
    """The checker's margin rows from path derivatives, written by the compiled kernel:
    (K - 1, rows, T) in the checker's row order (:mod:`quadopt.physics._kernel_rows`), or None
    when no compiled kernel is available (the checker then forms them from :func:`signals`).

    Parameters as for :func:`signals_from_derivatives`.
    """
    kern = _kernel.kernel(order, _kernel.variant_of(vehicle))
    if kern is None:
        return None
    if isinstance(yaw, (int, float)):
        y = np.zeros((d.shape[0], path_order(vehicle, order) + 1))
        y[:, 0] = yaw
    else:
        y = yaw
    return kern.rows(d, y, _kernel.vehicle_params(vehicle), _limits(vehicle), parallel=parallel)


def limit_rows(trajectory: Trajectory, vehicle: Vehicle, t: np.ndarray, yaw: Any, order: int,
               parallel: bool = True) -> np.ndarray | None:
    """:func:`limit_rows_from_derivatives` of a trajectory at times ``t``."""
    if _kernel.kernel(order, _kernel.variant_of(vehicle)) is None:
        return None
    jet_order = path_order(vehicle, order)
    return limit_rows_from_derivatives(acceleration_derivatives(trajectory, t, jet_order, vehicle),
                                       _yaw_input(yaw, t, jet_order), vehicle, order, parallel)


_LIMITS: dict[int, tuple] = {}


def _limits(vehicle: Vehicle) -> np.ndarray:
    """The rows' limit parameters of a vehicle, kept for the last few vehicles (frozen)."""
    hit = _LIMITS.get(id(vehicle))
    if hit is not None and hit[0] is vehicle:
        return hit[1]
    if len(_LIMITS) >= 16:
        _LIMITS.clear()
    _LIMITS[id(vehicle)] = (vehicle, limit_params(vehicle))  # kept alive with it: ids stay unique
    return _LIMITS[id(vehicle)][1]


def _yaw_input(yaw: Any, t: np.ndarray, jet_order: int) -> Any:
    """A constant yaw as its value, else its derivatives (T, J + 1)."""
    if yaw.constant is not None:
        return float(yaw.constant)
    return yaw.derivatives(t, jet_order).T


def signals(trajectory: Trajectory, vehicle: Vehicle, t: np.ndarray, yaw: Any, order: int,
            parallel: bool = True) -> Signals:
    """:func:`signals_from_derivatives` of a trajectory at times ``t`` (yaw through ``as_yaw``)."""
    jet_order = path_order(vehicle, order)
    return signals_from_derivatives(acceleration_derivatives(trajectory, t, jet_order, vehicle),
                                    _yaw_input(yaw, t, jet_order), vehicle, order, parallel)


def rotor_forces(trajectory: Trajectory, vehicle: Vehicle, t: Any, yaw: Any = 0.0) -> np.ndarray:
    """Mass-normalised rotor forces f1..f4 at times ``t``: (T, 4) array, m/s^2, paper numbering.

    The fast path for many samples (compiled when a C compiler is available); the same numbers
    as :func:`quadopt.nominal_inputs` ``.motor_forces``.
    """
    t = _times(trajectory, t)
    vehicle = as_vehicle(vehicle)
    # rotor forces alone need no command terms: the paper's variant of the same vehicle
    vehicle = vehicle.replace(tau=0.0) if vehicle.has_lag else vehicle
    yaw = as_yaw(yaw)
    out = np.empty((t.size, 4))

    def run(chunk: slice) -> None:
        out[chunk] = signals(trajectory, vehicle, t[chunk], yaw, 2, parallel=False).motors[0].T

    # the whole pipeline (derivatives, then the kernel) chunk by chunk on every core: numpy and
    # ctypes release the GIL, and a chunk stays in cache between the two stages
    chunks = [slice(i, i + ROTOR_CHUNK) for i in range(0, t.size, ROTOR_CHUNK)]
    if len(chunks) > 1 and (os.cpu_count() or 1) > 1:
        with ThreadPoolExecutor(min(os.cpu_count() or 1, 4)) as pool:
            list(pool.map(run, chunks))
    else:
        run(slice(0, t.size))
    return out
