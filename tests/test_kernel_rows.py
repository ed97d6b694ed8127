"""The margin rows written by the compiled kernel (physics/_kernel_rows.py) against the numpy form
the checker falls back to (checking/_rows.py ``_slack_rows`` of ``signals``): the same doubles,
bit for bit, for every variant (Euler and heading yaw, with and without motor lag), every margin
order and any sample count; and the checker's rows come from the kernel when it is available."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import quadopt as q
from quadopt.checking import _rows
from quadopt.physics import _kernel
from quadopt.trajectories.fourier import as_yaw

signals_module = importlib.import_module("quadopt.physics.signals")

#: The numpy jets and the compiled kernel evaluate the same expressions in different orders.
RTOL_BACKENDS = 1e-12
ATOL_BACKENDS = 1e-9

VEHICLES = {
    "fma2011": q.Vehicle.preset("fma2011"),
    "crazyflie2 (heading yaw, lag)": q.Vehicle.preset("crazyflie2"),
    "fma2011 with tau = 50 ms": q.Vehicle.preset("fma2011").replace(tau=0.05),
}


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_compiled_rows_equal_the_numpy_rows_bit_for_bit(name):
    vehicle = VEHICLES[name]
    if _kernel.kernel(4, _kernel.variant_of(vehicle)) is None:
        pytest.fail("the compiled kernel is unavailable: its rows cannot be tested")
    rng = np.random.default_rng(len(name))
    for i in range(6):
        scale = rng.uniform(0.02, 0.6)  # gentle to violent (rotor forces far past their limits)
        p = q.FourierPrimitive(2 * np.pi / rng.uniform(1, 4), [0, 0, 2], scale * rng.normal(size=(3, 3)),
                               scale * rng.normal(size=(3, 3)))
        yaw = as_yaw(0.3 if i % 2 else q.FourierYaw(p.omega, 0.1, [0.3], [0.1]))
        t = np.sort(rng.uniform(0.0, 4.0, size=int(rng.integers(1, 200))))
        for order in (2, 3, 4):
            compiled = signals_module.limit_rows(p, vehicle, t, yaw, order)
            numpy_rows = _rows._slack_rows(signals_module.signals(p, vehicle, t, yaw, order), vehicle, order)
            assert compiled.shape == (order - 1, _rows.margin_rows(vehicle).size, t.size)
            for level, (a, b) in enumerate(zip(compiled, numpy_rows)):
                np.testing.assert_array_equal(a, b, err_msg=f"order {order}, level {level}")


def test_split_over_two_threads_gives_the_same_rows():
    vehicle = VEHICLES["fma2011"]
    kern = _kernel.kernel(4, _kernel.variant_of(vehicle))
    if kern is None:
        pytest.fail("the compiled kernel is unavailable: its rows cannot be tested")
    t = np.linspace(0.0, 10.0, _kernel.PARALLEL_MIN_SAMPLES + 7)
    p = q.figure1()
    whole = signals_module.limit_rows(p, vehicle, t, as_yaw(0.0), 4, parallel=False)
    split = signals_module.limit_rows(p, vehicle, t, as_yaw(0.0), 4, parallel=True)
    np.testing.assert_array_equal(whole, split)


def test_without_a_kernel_the_checker_forms_the_rows_in_numpy(monkeypatch):
    """QUADOPT_BACKEND=numpy: no compiled rows, and margin_signals gives the numpy form."""
    vehicle = VEHICLES["fma2011"]
    t = np.linspace(0.0, 10.0, 9)
    compiled = _rows.margin_signals(q.figure1(), vehicle, t, as_yaw(0.0), 4)
    monkeypatch.setenv("QUADOPT_BACKEND", "numpy")
    assert signals_module.limit_rows(q.figure1(), vehicle, t, as_yaw(0.0), 4) is None
    fallback = _rows.margin_signals(q.figure1(), vehicle, t, as_yaw(0.0), 4)
    for a, b in zip(compiled, fallback):  # numpy jets vs compiled kernel: the same graph
        np.testing.assert_allclose(a, b, rtol=RTOL_BACKENDS, atol=ATOL_BACKENDS)
