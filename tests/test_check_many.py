"""check_many: the certificate of check, its first kernel evaluations batched across primitives.

Reference: a loop of :func:`quadopt.check` on the same primitives; the reports must be equal field
by field (exact: the batch evaluates each sample with the same compiled code on the same inputs).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quadopt as q
from quadopt.checking._enclosure import CERT_TOL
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
    """Calls of the compiled point kernel, through either entry (its signals, or the margin rows
    it writes itself)."""

    def __init__(self, monkeypatch):
        self.calls = 0
        for name in ("__call__", "rows"):
            orig = getattr(_kernel._Kernel, name)

            def counted(kern, *args, _orig=orig, **kwargs):
                self.calls += 1
                return _orig(kern, *args, **kwargs)

            monkeypatch.setattr(_kernel._Kernel, name, counted)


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
    """Each check's base grid and first midpoints (one kernel call per primitive) come from one
    batched call; the rest of each check is unchanged. (With the numpy proof loop: the compiled
    one evaluates everything from the grid on in C, see the next test.)"""
    if _kernel.kernel(2) is None:
        pytest.fail("the compiled kernel is unavailable: the batching cannot be tested")
    monkeypatch.setenv("QUADOPT_PROOF", "python")
    prims = _random_primitives(10, seed=3)
    count = _CountKernelCalls(monkeypatch)
    for p in prims:
        q.check(p, VEHICLE)
    loop_calls = count.calls
    count.calls = 0
    q.check_many(prims, VEHICLE)
    # if this fails, the batch no longer matches what check asks for first: GRID_ORDER (in
    # checking/_feasibility.py) must be the order _adaptive_grid evaluates its grid at
    assert count.calls == loop_calls - len(prims) + 1


def test_compiled_checks_call_no_kernel_from_python(monkeypatch):
    """With the compiled proof loop a Fourier primitive's check -- grid, proof, polish -- runs in
    C, calling the kernels there: no batch to gain, so check_many sends none, and its reports are
    a loop's."""
    from quadopt.checking import _compiled_proof

    if _compiled_proof.library() is None:
        pytest.fail("a C compiler is on this machine: the compiled proof loop must be built")
    prims = _random_primitives(10, seed=3)
    count = _CountKernelCalls(monkeypatch)
    loop = tuple(q.check(p, VEHICLE) for p in prims)
    many = q.check_many(prims, VEHICLE)
    assert many == loop
    assert not VEHICLE.has_lag  # (with lag the report evaluates the command limits at their times)
    assert count.calls == 0


def test_equal_on_an_executor():
    """Runs of trajectories on worker processes give the same reports, in order; a refusal on a
    worker is the same InvalidInput here."""
    prims = _random_primitives(9, seed=5)
    with ProcessPoolExecutor(2) as pool:
        assert q.check_many(prims, VEHICLE, executor=pool) == tuple(q.check(p, VEHICLE) for p in prims)
        with pytest.raises(InvalidInput, match="trajectory"):
            q.check_many([*prims[:3], "not a path"], VEHICLE, executor=pool)
    with pytest.raises(InvalidInput, match="executor"):
        q.check_many(prims, VEHICLE, executor="pool")


def test_batches_are_bounded_and_each_equal(monkeypatch):
    """With a batch of a few hundred samples every primitive gets its own batch: the same reports."""
    from quadopt.checking import _many

    prims = _random_primitives(5, seed=9)
    monkeypatch.setattr(_many, "BATCH_SAMPLES", 300)
    assert q.check_many(prims, VEHICLE) == tuple(q.check(p, VEHICLE) for p in prims)


def test_bad_input():
    assert q.check_many([], VEHICLE) == ()
    with pytest.raises(InvalidInput, match="yaw"):
        q.check_many(_random_primitives(2, seed=1), VEHICLE, yaw=[0.0])
    with pytest.raises(InvalidInput, match="trajectory"):
        q.check_many([q.figure1(), "not a path"], VEHICLE)


# -- property: any mix of primitives, feasible, infeasible and singular ---------------------------
_VEHICLES = {"fma2011": q.Vehicle.preset("fma2011"), "crazyflie2": q.Vehicle.preset("crazyflie2")}


@st.composite
def _primitive(draw):
    """An N = 1..3 primitive over a 1.5-8 s period: gentle (feasible), violent (infeasible), or with
    a vertical harmonic of exactly g / omega^2 (free fall at its lowest point: singular)."""
    omega = 2 * np.pi / draw(st.floats(1.5, 8.0))
    n = draw(st.integers(1, 3))
    scale = draw(st.floats(0.01, 0.6))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    a, b = scale * rng.normal(size=(n, 3)), scale * rng.normal(size=(n, 3))
    if draw(st.booleans()) and draw(st.booleans()):  # a quarter of them fall freely
        a = np.zeros((1, 3))
        a[0, 2] = q.G / omega**2
        b = np.zeros((1, 3))
    return q.FourierPrimitive(omega, [0, 0, 2], a, b)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_primitive(), min_size=1, max_size=3), st.sampled_from(sorted(_VEHICLES)))
def test_property_check_many_equals_a_loop_of_check(prims, vehicle):
    """Every report of the batch is check's, field by field, whatever the verdicts."""
    veh = _VEHICLES[vehicle]
    many = q.check_many(prims, veh)
    loop = tuple(q.check(p, veh) for p in prims)
    assert many == loop  # exact: each sample is evaluated by the same code on the same inputs
    for r in many:  # never less sound than check: every verdict carries its proof
        if r.singular is None:
            for b in r.bounds[:10]:
                assert b.lower <= b.margin <= b.lower + CERT_TOL * max(1.0, abs(b.margin))


def test_singular_and_infeasible_primitives_in_one_batch():
    omega = 3.0
    fall = q.FourierPrimitive(omega, [0, 0, 1], [[0, 0, q.G / omega**2]], [[0, 0, 0]])
    prims = [q.figure1(), fall, q.figure1().with_omega(2 * np.pi / 3), fall]
    many = q.check_many(prims, VEHICLE)
    assert many == tuple(q.check(p, VEHICLE) for p in prims)
    assert [r.feasible for r in many] == [True, False, False, False]
    assert many[1].singular is not None and "free fall" in many[1].singular
