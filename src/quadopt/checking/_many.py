"""Many checks in one call: the certificate of :func:`~quadopt.check`, its kernel calls batched.

Maps, libraries, shows and fleets certify hundreds of primitives at once. :func:`check_many` runs
exactly :func:`check` on each of them (same grid, same refinement, same report, tested equal to
a loop of ``check``), but evaluates the samples that every check is known in advance to need (the
base grid of each smooth piece and its first midpoints) for many primitives in one call of the
compiled kernel before their checks start, batch by batch (so that the memory stays bounded).
``margin_signals`` then serves those times from the batch; anything else (the adaptive splits,
the refinement) is evaluated as in ``check``. A batch that does not match what a check asks for
(a different grid) is simply not used: the speed can suffer, never the verdict. An executor
spreads runs of trajectories over processes.
"""
from __future__ import annotations

import math
import os
import pickle
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from quadopt.checking import _compiled_proof
from quadopt.checking import _feasibility as feas
from quadopt.checking._grid import MIN_CELLS, _pieces, grid_times
from quadopt.checking._rows import _PRECOMPUTED, GRID_ORDER, _slack_rows
from quadopt.errors import InvalidInput
from quadopt.limits import get_limits
from quadopt.physics import _kernel
from quadopt.physics.signals import (
    acceleration_derivatives,
    limit_rows_from_derivatives,
    path_order,
    signals_from_derivatives,
)
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import as_yaw
from quadopt.trajectories.protocols import is_trajectory

#: Samples evaluated per kernel call at most when batching (bounds the batch's memory: 6(K-1)
#: outputs and 4(K+1) inputs per sample, about 0.3 kB at K = 4).
BATCH_SAMPLES = 200_000


def _yaws(yaw: Any, n: int) -> list[Any]:
    """One yaw per trajectory: the same for all, or a sequence of n."""
    if isinstance(yaw, Sequence) and not isinstance(yaw, str):
        if len(yaw) != n:
            raise InvalidInput("yaw", f"a sequence of {len(yaw)}", f"one yaw, or one per trajectory ({n})")
        return [as_yaw(y) for y in yaw]
    return [as_yaw(yaw)] * n


def _requests(trajectory: Any, yaw: Any, samples_per_feature: int) -> list[tuple[Any, np.ndarray]]:
    """The (piece, times) that ``check`` evaluates first on each smooth piece: the base grid and
    its midpoints in one call (``_grid.grid_times``)."""
    out = []
    cap = get_limits().check_samples
    for piece, a, b in _pieces(trajectory):
        scale = min(piece.time_scale, yaw.time_scale_between(a, b))
        if not (0 < scale < math.inf):
            continue  # check refuses it; nothing to batch
        cells = max(MIN_CELLS, int(min(math.ceil((b - a) / scale * samples_per_feature), cap)))
        cells = min(cells, cap // 2)
        out.append((piece, grid_times(a, b, cells, cap)[1]))
    return out


def _evaluate_batch(requests: list[tuple[Any, Any, np.ndarray]], vehicle: Vehicle, order: int) -> dict:
    """One kernel call for all requests (piece, yaw, times); the margin rows of each, keyed for
    ``margin_signals``."""
    jet_order = path_order(vehicle, order)  # one more with motor lag
    d = np.concatenate([acceleration_derivatives(p, t, jet_order, vehicle) for p, _, t in requests])
    y = np.concatenate([yw.derivatives(t, jet_order).T for _, yw, t in requests])
    compiled = limit_rows_from_derivatives(d, y, vehicle, order)
    rows = (list(compiled) if compiled is not None
            else _slack_rows(signals_from_derivatives(d, y, vehicle, order), vehicle, order))
    cache: dict = {}
    start = 0
    for piece, yw, t in requests:
        stop = start + t.size
        sig = [np.ascontiguousarray(r[:, start:stop]) for r in rows]
        cache.setdefault((id(piece), id(yw), order, t.size), []).append((t, sig))
        start = stop
    return cache


def check_many(trajectories: Iterable[Any], vehicle: Vehicle, yaw: Any = 0.0, *,
               samples_per_feature: int = feas.BASE_SAMPLES_PER_FEATURE, executor: Any = None
               ) -> tuple[feas.FeasibilityReport, ...]:
    """Certify many trajectories for one vehicle: the reports of :func:`check`, one per trajectory.

    Parameters
    ----------
    trajectories : iterable of Trajectory
        Fourier primitives (eq. 2), polynomial pieces, piecewise paths, in any mix.
    vehicle : Vehicle or str
    yaw : float, FourierYaw, or a sequence of them
        Euler yaw alpha, rad: one for every trajectory, or one per trajectory.
    samples_per_feature : int
        As for :func:`check`.
    executor : concurrent.futures.Executor, optional
        Where the checks run: ``None`` here, one after another; a ``ProcessPoolExecutor`` spreads
        consecutive runs of trajectories (``EXECUTOR_CHUNKS`` per core) over local cores. The
        reports are the same either way.

    Returns
    -------
    tuple of FeasibilityReport
        ``check(trajectories[i], vehicle, yaw[i], samples_per_feature=...)`` for each i, equal
        field by field.

    Notes
    -----
    The same certificate as :func:`check` (eqs. 12 and 18 over each whole interval); only the
    first kernel evaluations (each piece's grid and its midpoints) of consecutive trajectories are
    made together, in calls of about ``BATCH_SAMPLES`` samples, which also bounds the memory the
    batch holds.
    """
    trajectories = list(trajectories)
    vehicle = as_vehicle(vehicle)
    yaws = _yaws(yaw, len(trajectories))
    if executor is not None:
        if not hasattr(executor, "submit"):
            raise InvalidInput("check_many.executor", executor, "a concurrent.futures.Executor or None")
        return _on_executor(executor, trajectories, vehicle, yaws, samples_per_feature)
    kern = _kernel.kernel(GRID_ORDER, _kernel.variant_of(vehicle))
    batching = (kern is not None and isinstance(samples_per_feature, (int, np.integer))
                and samples_per_feature >= 2)
    out: list[feas.FeasibilityReport] = []
    start = 0
    while start < len(trajectories):
        stop, batch = _next_batch(trajectories, yaws, start, samples_per_feature, batching, vehicle)
        token = _PRECOMPUTED.set(_evaluate_batch(batch, vehicle, GRID_ORDER) if batch else {})
        try:
            out += [feas.check(tr, vehicle, yw, samples_per_feature=samples_per_feature)
                    for tr, yw in zip(trajectories[start:stop], yaws[start:stop])]
        finally:
            _PRECOMPUTED.reset(token)
        start = stop
    return tuple(out)


def _next_batch(trajectories: list, yaws: list, start: int, samples_per_feature: int,
                batching: bool, vehicle: Vehicle) -> tuple[int, list[tuple[Any, Any, np.ndarray]]]:
    """The trajectories from ``start`` whose first evaluations fill one batch (at least one
    trajectory; all of them without batching), and those evaluations (piece, yaw, times)."""
    if not batching:
        return len(trajectories), []
    batch: list[tuple[Any, Any, np.ndarray]] = []
    size = 0
    i = start
    while i < len(trajectories) and (size < BATCH_SAMPLES or i == start):
        trajectory, yw = trajectories[i], yaws[i]
        i += 1
        if not is_trajectory(trajectory):
            continue  # check raises InvalidInput for it, in its turn
        try:
            requests = _requests(trajectory, yw, samples_per_feature)
        except (ArithmeticError, TypeError, ValueError, AttributeError):
            continue  # a path check will refuse with its own InvalidInput: nothing to batch
        for piece, t in requests:
            if _compiled_proof.serves(piece, yw, vehicle):
                continue  # its check runs compiled from the grid on: no Python to save
            batch.append((piece, yw, t))
            size += t.size
    return i, batch


#: Runs of trajectories per core handed to an executor (a few, so that uneven costs even out).
EXECUTOR_CHUNKS = 4


def _on_executor(executor: Any, trajectories: list, vehicle: Vehicle, yaws: list,
                 samples_per_feature: int) -> tuple[feas.FeasibilityReport, ...]:
    """:func:`check_many` of consecutive runs of the trajectories on ``executor``, in order."""
    n = len(trajectories)
    if n == 0:
        return ()
    size = max(1, math.ceil(n / (EXECUTOR_CHUNKS * (os.cpu_count() or 1))))
    futures = [executor.submit(_checked_run, trajectories[i:i + size], vehicle, yaws[i:i + size],
                               samples_per_feature) for i in range(0, n, size)]
    out: list[feas.FeasibilityReport] = []
    for f in futures:
        result = f.result()
        if isinstance(result, _Refused):
            raise InvalidInput(result.field, result.value, result.expected)
        out += result
    return tuple(out)


class _Refused:
    """An InvalidInput raised on a worker, as plain data (the exception does not unpickle)."""

    def __init__(self, e: InvalidInput):
        self.field, self.expected = e.field, e.expected
        try:  # the value itself when it travels, else its repr
            pickle.dumps(e.value)
            self.value = e.value
        except (pickle.PicklingError, TypeError, AttributeError):
            self.value = repr(e.value)


def _checked_run(trajectories: list, vehicle: Vehicle, yaws: list, samples_per_feature: int):
    """One run on a worker: its reports, or what it refused."""
    try:
        return check_many(trajectories, vehicle, yaws, samples_per_feature=samples_per_feature)
    except InvalidInput as e:
        return _Refused(e)
