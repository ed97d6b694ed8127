"""The compiled proof loop (``checking/_certify.c``) is the numpy loop, step for step.

Reference: :func:`quadopt.checking._enclosure.certify` and :func:`quadopt.checking._newton.polish_rows`
in numpy (``QUADOPT_PROOF=python``), on the same paths. The two run the same algorithm on the same
kernels; they differ only in how the path's derivatives are summed (the C loop sums the series
itself, numpy through BLAS), so every count of work must be equal and every value agree to the
rounding of those sums, far below the proof's tolerance. (On random paths those last bits can
move a Hermite test or a Newton start, and so the work, by a few samples: see ``EFFORT_RTOL``.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quadopt as q
from quadopt.checking import _compiled_proof
from quadopt.checking._enclosure import tolerance

FMA = q.Vehicle.preset("fma2011")
CF2 = q.Vehicle.preset("crazyflie2")  # heading yaw, motor lag, rotor drag
FMA_LAG = FMA.replace(tau=0.03)
FMA_HEADING = FMA.replace(yaw_convention="heading")
#: How far the two loops' margins and proven bounds may differ: the rounding of the series sums
#: moves a row's value by ~1e-15 relative; through Newton's steps and the closing rule a located
#: minimum may move within the proof's own tolerance (``tolerance(best)``), never beyond.
AGREE = 1.0


def _issue12_reproducer():
    w = 8 / 7
    period = 2 * math.pi / w
    a = np.zeros((10, 3))
    a[6, 0], a[0, 0], a[9, 1] = 0.30513213229178926, 1e-6, 1e-13
    return q.FourierPrimitive(w, [0, 0, 3], a, np.zeros((10, 3)), t0=13 / 60 * period, duration=period)


def _both(monkeypatch, path, vehicle, yaw=0.0, **kw):
    monkeypatch.setenv("QUADOPT_PROOF", "python")
    ref = q.check(path, vehicle, yaw, **kw)
    monkeypatch.delenv("QUADOPT_PROOF")
    calls = []
    real = _compiled_proof.Compiled.certify

    def counted(self, *a, **k):
        calls.append(1)
        return real(self, *a, **k)

    monkeypatch.setattr(_compiled_proof.Compiled, "certify", counted)
    got = q.check(path, vehicle, yaw, **kw)
    return ref, got, len(calls)


#: On random paths the two sums' last bits can move a grid point's Hermite test, a Newton start or
#: stop (a row whose slope is ~1e-15 there), and so the work by a few samples: relative slack.
EFFORT_RTOL = 0.05


def _assert_same(ref, got, effort="exact"):
    assert got.feasible == ref.feasible
    assert got.singular == ref.singular
    e, f = ref.effort, got.effort
    if effort == "exact":
        assert f == e
    elif effort == "proof":  # the grid, proof and splits the same; the polish's starts may differ
        assert (f.samples, f.cells, f.enclosure_splits, f.enclosures) == \
            (e.samples, e.cells, e.enclosure_splits, e.enclosures)
    else:
        for name in ("samples", "cells", "enclosure_splits", "enclosures"):
            x, y = getattr(e, name), getattr(f, name)
            assert abs(x - y) <= EFFORT_RTOL * max(x, y) + 2, (name, e, f)
    for a, b in zip(ref.bounds, got.bounds, strict=True):
        tol = AGREE * float(tolerance(np.array([a.margin]))[0])
        assert abs(a.margin - b.margin) <= tol, (a, b)
        if math.isfinite(a.lower):
            assert abs(a.lower - b.lower) <= 2 * tol, (a, b)
            assert b.lower <= b.margin
        else:
            assert a.lower == b.lower


CASES = [
    ("side to side", q.side_to_side(0.5, 2.0), FMA, 0.0),
    ("issue 12 reproducer", _issue12_reproducer(), FMA, 0.0),
    ("circle, Fourier yaw", q.FourierPrimitive(4.0, [0, 0, 2], [[0.5, 0, 0]], [[0, 0.5, 0]]), FMA,
     q.FourierYaw(4.0, 0.0, np.array([0.3]), np.array([0.1]))),
    ("constant yaw", q.FourierPrimitive(3.0, [0, 0, 2], [[0.3, 0.1, 0]], [[0, 0.2, 0.1]]), FMA, 0.7),
    ("motor lag", q.FourierPrimitive(3.0, [0, 0, 2], [[0.2, 0.1, 0]], [[0, 0.2, 0.05]]), FMA_LAG, 0.0),
    ("heading", q.FourierPrimitive(3.0, [0, 0, 2], [[0.3, 0.1, 0]], [[0, 0.3, 0.1]]), FMA_HEADING, 0.4),
    ("crazyflie2", q.FourierPrimitive(3.0, [0, 0, 1], [[0.12, 0, 0]], [[0, 0.12, 0]]), CF2, 0.0),
]


@pytest.mark.parametrize("name,path,vehicle,yaw", CASES, ids=[c[0] for c in CASES])
def test_compiled_loop_is_the_numpy_loop(monkeypatch, name, path, vehicle, yaw):
    ref, got, calls = _both(monkeypatch, path, vehicle, yaw)
    assert calls >= 1, "the compiled loop was not used"
    # the reproducer's 1e-13 m harmonic leaves rows whose slope is ~1e-13 at grid points: the sums'
    # rounding flips its sign there, and so where Newton starts (not what the proof closes)
    _assert_same(ref, got, "proof" if name == "issue 12 reproducer" else "exact")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.sampled_from([FMA, FMA_LAG, FMA_HEADING, CF2]), st.floats(0.5, 6.0), st.integers(1, 4),
       st.integers(0, 2**32 - 1), st.floats(0.02, 0.4))
def test_compiled_loop_on_random_primitives(monkeypatch, vehicle, omega, n, seed, scale):
    rng = np.random.default_rng(seed)
    path = q.FourierPrimitive(omega, [0, 0, 2], rng.normal(size=(n, 3)) * scale / n,
                              rng.normal(size=(n, 3)) * scale / n)
    ref, got, calls = _both(monkeypatch, path, vehicle)
    assert calls >= 1
    _assert_same(ref, got, "close")


def test_envelope_takes_the_numpy_loop(monkeypatch):
    """The envelope's rows are enclosed in numpy (not in the interval kernel): the compiled loop
    declines them, and the verdict is the numpy loop's."""
    from quadopt.physics.envelope import Envelope

    path = q.FourierPrimitive(2.0, [0, 0, 2], [[0.3, 0, 0]], [[0, 0.3, 0]])
    env = Envelope(horizontal_speed=5.0, floor=0.5)
    ref, got, calls = _both(monkeypatch, path, FMA, envelope=env)
    assert calls == 0
    _assert_same(ref, got)


def test_known_answer_of_the_library():
    lib = _compiled_proof.library()
    assert lib is not None, "a C compiler is on this machine: the compiled loop must be built"
    assert _compiled_proof._known_answer(lib)


@pytest.mark.parametrize("vehicle", [FMA, FMA_LAG, FMA_HEADING, CF2], ids=["euler", "lag", "heading", "cf2"])
def test_four_cell_interval_kernel_is_the_scalar_one_bit_for_bit(vehicle):
    """The vectorised interval kernel (physics/_kernel_lanes.py) computes each lane with the scalar
    kernel's operations in the scalar kernel's order: the same doubles, on a real path's cells (149
    of them: 37 groups of four and a remainder the scalar kernel takes), NaN where it gives NaN."""
    from quadopt.checking._enclosure import derivative_enclosures, plan
    from quadopt.physics import _kernel
    from quadopt.trajectories.fourier import as_yaw

    kern = _kernel.interval_kernel(_kernel.variant_of(vehicle))
    assert kern is not None
    path = q.FourierPrimitive(3.0, [0, 0, 2], [[0.3, 0.1, 0], [0.05, 0, 0.02]], [[0, 0.3, 0.1], [0, 0.02, 0]])
    yaw = as_yaw(q.FourierYaw(3.0, 0.2, np.array([0.3]), np.array([0.1])))
    a, b = 0.0, path.period
    how = plan(path, yaw, vehicle, a, b)
    edges = np.linspace(a, b, 150)
    enc = derivative_enclosures(path, yaw, a, b, edges[:-1], edges[1:], how.bounds, how.order, how.low)
    lanes = kern(*enc, vehicle)
    one = kern(*enc, vehicle, scalar=True)
    assert np.isfinite(one[0]).mean() > 0.5  # a real path: most enclosures finite
    for x, y in zip(lanes, one):
        assert np.array_equal(x, y, equal_nan=True)


def test_an_unknown_statement_is_refused_not_rewritten():
    from quadopt.physics._kernel_lanes import lanes_source

    src = ("static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
           "casadi_real* w, int mem) {\n  casadi_real a0000;\n  a0000=fmod(a0000,a0000);\n  return 0;\n}")
    with pytest.raises(ValueError, match="no vector form"):
        lanes_source(src, "casadi_f0", (2, 2), 2, "w", "s")
