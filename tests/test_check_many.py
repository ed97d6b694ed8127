"""check_many: the certificate of check, its first kernel evaluations batched across primitives.

Reference: a loop of :func:`quadopt.check` on the same primitives; the reports must be equal field
by field (exact: the batch evaluates each sample with the same compiled code on the same inputs).
"""

from __future__ import annotations

import numpy as np
import pytest

import quadopt as q
from quadopt.errors import InvalidInput
from quadopt.physics import _kernel

VEHICLE = q.Vehicle.preset("fma2011")


def _random_primitives(count: int, seed: int) -> list:
    """N = 3 primitives over 1-3 s periods, amplitudes so that some are feasible and some not."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        period = rng.uniform(1.0, 3.0)
        scale = rng.uniform(0.02, 0.4)
        out.append(q.FourierPrimitive(2 * np.pi / period, [0, 0, 2], scale * rng.normal(size=(3, 3)),
                                      scale * rng.normal(size=(3, 3))))
    return out


class _CountKernelCalls:
    def __init__(self, monkeypatch):
        self.calls = 0
        orig = _kernel._Kernel.__call__

        def counted(kern, *args, **kwargs):
            self.calls += 1
            return orig(kern, *args, **kwargs)

        monkeypatch.setattr(_kernel._Kernel, "__call__", counted)


def test_equal_to_a_loop_of_check_on_random_primitives():
    prims = _random_primitives(40, seed=13)
    loop = [q.check(p, VEHICLE) for p in prims]
    many = q.check_many(prims, VEHICLE)
    assert len(many) == len(loop)
    assert many == tuple(loop)
    verdicts = {r.feasible for r in loop}
    assert verdicts == {True, False}  # the sample holds both answers


def test_equal_with_a_yaw_per_trajectory_and_mixed_paths():
    prims = _random_primitives(6, seed=7)
    piece = q.PolynomialPiece(np.array([[0, 0, 2], [0.5, 0, 0], [0, 0.3, 0], [0.1, 0, 0.2]]), 0.0, 1.5)
    yaws = [0.0, 0.3, q.FourierYaw(prims[2].omega, 0.0, [0.2], [0.1]), 0.0, -1.0, 0.5, 0.2]
    paths = [*prims, piece]
    many = q.check_many(paths, VEHICLE, yaw=yaws)
    assert many == tuple(q.check(p, VEHICLE, y) for p, y in zip(paths, yaws))


def test_the_first_kernel_calls_are_batched(monkeypatch):
    """Each check's base grid and first midpoints (two kernel calls per primitive) come from one
    batched call; the rest of each check is unchanged."""
    if _kernel.kernel(2) is None:
        pytest.fail("the compiled kernel is unavailable: the batching cannot be tested")
    prims = _random_primitives(10, seed=3)
    count = _CountKernelCalls(monkeypatch)
    for p in prims:
        q.check(p, VEHICLE)
    loop_calls = count.calls
    count.calls = 0
    q.check_many(prims, VEHICLE)
    # if this fails, the batch no longer matches what check asks for first: GRID_ORDER (in
    # checking/_feasibility.py) must be the order _adaptive_grid evaluates its grid at
    assert count.calls == loop_calls - 2 * len(prims) + 1


def test_bad_input():
    assert q.check_many([], VEHICLE) == ()
    with pytest.raises(InvalidInput, match="yaw"):
        q.check_many(_random_primitives(2, seed=1), VEHICLE, yaw=[0.0])
    with pytest.raises(InvalidInput, match="trajectory"):
        q.check_many([q.figure1(), "not a path"], VEHICLE)
