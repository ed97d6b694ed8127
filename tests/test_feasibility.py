"""The checker against references with known answers: hover, the paper's closed forms (eq. 22),
brute force (dense sampling polished by a bounded scalar minimiser), and both sides of boundaries."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize_scalar

import quadopt as q
from quadopt.checking._feasibility import check
from quadopt.physics import _kernel

#: The issue's promise: no violation larger than this is ever missed (m/s^2).
MARGIN_ATOL = 1e-9
#: Relative width of the band around a boundary in which the verdicts are asserted.
BOUNDARY_RTOL = 1e-6
#: Dense samples per period of the brute-force reference before its local polish.
BRUTE_SAMPLES = 20001

FMA = q.Vehicle.preset("fma2011")


def _signals(p, vehicle, t, yaw=0.0):
    """The ten margins from the plain numeric nominal inputs, (10, T)."""
    ni = q.nominal_inputs(p, vehicle, t, yaw)
    rows = [vehicle.thrust_max - ni.thrust, ni.thrust - vehicle.thrust_min]
    for i in range(4):
        rows += [vehicle.f_max - ni.motor_forces[:, i], ni.motor_forces[:, i] - vehicle.f_min]
    return np.vstack(rows)


def brute_force_margins(p, vehicle, yaw=0.0):
    """True minimum of every margin: dense grid, then Brent polish around each row's grid minimum."""
    t = np.linspace(p.t0, p.t0 + p.duration, BRUTE_SAMPLES)
    s = _signals(p, vehicle, t, yaw)
    h = t[1] - t[0]
    out = np.empty(10)
    for row in range(10):
        j = int(np.argmin(s[row]))
        lo, hi = max(t[j] - h, p.t0), min(t[j] + h, p.t0 + p.duration)
        res = minimize_scalar(lambda x: _signals(p, vehicle, [x], yaw)[row, 0], bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-13})
        out[row] = min(s[row, j], res.fun)
    return out


def test_hover_margins_are_exact():
    r = check(q.hover(), FMA)
    g4 = q.G / 4
    assert r.feasible and r.thrust_feasible and r.motors_feasible and r.singular is None
    assert r.bound("thrust", "max").margin == pytest.approx(24.0 - q.G, abs=1e-12)
    assert r.bound("thrust", "min").margin == pytest.approx(q.G - 0.68, abs=1e-12)
    for i in range(1, 5):
        assert r.bound(f"rotor {i}", "max").margin == pytest.approx(6.0 - g4, abs=1e-12)
        assert r.bound(f"rotor {i}", "min").margin == pytest.approx(g4 - 0.17, abs=1e-12)


@pytest.mark.parametrize("omega", [3.0, 5.0, 8.0, 12.0])
@pytest.mark.parametrize("builder", [q.side_to_side, q.circle])
def test_thrust_verdict_on_both_sides_of_eq22(builder, omega):
    """Eq. (22)/(32): A W^2 <= sqrt(f_max^2 - g^2), with f_max = 24 m/s^2."""
    a_star = math.sqrt(24.0**2 - q.G**2) / omega**2
    inside = check(builder(a_star * (1 - BOUNDARY_RTOL), omega), FMA)
    outside = check(builder(a_star * (1 + BOUNDARY_RTOL), omega), FMA)
    assert inside.thrust_feasible
    assert not outside.thrust_feasible
    assert outside.bound("thrust", "max").margin < 0
    # the thrust peak of side-to-side is at t = 0 (and T/2); the circle's thrust is constant
    assert outside.bound("thrust", "max").value == pytest.approx(
        math.hypot(a_star * (1 + BOUNDARY_RTOL) * omega**2, q.G), rel=1e-12)


def _motor_boundary_brute(builder, omega, vehicle):
    """The single-rotor boundary by bisection on the brute-force margin."""
    def margin(a):
        return brute_force_margins(builder(a, omega), vehicle)[2:].min()
    return brentq(margin, 1e-3, math.sqrt(24.0**2 - q.G**2) / omega**2, xtol=1e-12)


@pytest.mark.parametrize("builder,omega", [(q.side_to_side, 8.0), (q.circle, 6.0)])
def test_motor_verdict_on_both_sides_of_the_brute_force_boundary(builder, omega):
    a_m = _motor_boundary_brute(builder, omega, FMA)
    assert check(builder(a_m * (1 - 1e-6), omega), FMA).motors_feasible
    assert not check(builder(a_m * (1 + 1e-6), omega), FMA).motors_feasible


def test_violation_between_the_points_of_a_coarse_grid_is_found():
    """PHYSICS.md: 64 samples per period put the side-to-side boundary at 8 rad/s ~1.6 % too high.

    An amplitude in that band passes a 64-sample test but violates a rotor limit between samples.
    """
    omega = 8.0
    a_true = _motor_boundary_brute(q.side_to_side, omega, FMA)
    t64 = np.linspace(0, 2 * math.pi / omega, 64, endpoint=False)

    def sampled(a):
        return _signals(q.side_to_side(a, omega), FMA, t64)[2:].min()

    a_64 = brentq(sampled, a_true * 0.9, a_true * 1.2, xtol=1e-12)
    assert 0.005 < a_64 / a_true - 1 < 0.05  # the band PHYSICS.md describes
    a = 0.5 * (a_true + a_64)
    assert sampled(a) > 0  # the coarse grid says feasible
    r = check(q.side_to_side(a, omega), FMA)
    assert not r.motors_feasible and not r.feasible
    worst = r.binding
    # the violation it reports lies strictly between two of the coarse grid's points
    assert np.min(np.abs(((worst.time - t64[:, None]) % (2 * math.pi / omega)))) > 1e-4


prim_strategy = st.builds(
    lambda w, n, seed, amp: _random_primitive(w, n, seed, amp),
    st.floats(1.0, 5.0), st.integers(1, 4), st.integers(0, 2**31 - 1), st.floats(0.02, 0.3))


def _random_primitive(omega, n, seed, amp):
    rng = np.random.default_rng(seed)
    return q.FourierPrimitive(omega, rng.normal(size=3), amp * rng.normal(size=(n, 3)) / n,
                              amp * rng.normal(size=(n, 3)) / n)


def _assert_margins_match(p, yaw):
    """The checker never reports a margin above the truth (a missed violation), and every margin
    it reports is the true value of that bound at the reported time."""
    report = check(p, FMA, yaw)
    got = np.array([b.margin for b in report.bounds])
    ref = brute_force_margins(p, FMA, yaw)
    scale = max(1.0, np.max(np.abs(ref)))
    assert np.all(got <= ref + MARGIN_ATOL * scale), (got - ref)
    # a checker value below the polished brute force is a deeper minimum brute force missed: it
    # must still be a true value of the function, and near the reference
    at = np.array([_signals(p, FMA, [b.time], yaw)[i, 0] for i, b in enumerate(report.bounds)])
    np.testing.assert_allclose(got, at, rtol=0, atol=MARGIN_ATOL * scale)
    np.testing.assert_allclose(got, ref, rtol=BRUTE_RTOL, atol=MARGIN_ATOL * scale)


#: How far below the polished brute force a (deeper, true) checker minimum may lie: brute force
#: polishes only the best grid point of each bound, which near a sharp spike is not always the
#: deepest minimum.
BRUTE_RTOL = 1e-6


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(prim_strategy)
def test_margins_equal_brute_force(p):
    _assert_margins_match(p, 0.0)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(prim_strategy, st.floats(-0.8, 0.8), st.floats(-3, 3))
def test_margins_equal_brute_force_with_fourier_yaw(p, a1, a0):
    _assert_margins_match(p, q.FourierYaw(p.omega, a0, [a1, 0.2 * a1], [0.3, 0.0]))


def test_compiled_and_numpy_backends_agree(monkeypatch):
    if _kernel.kernel(3) is None:
        pytest.fail("the compiled evaluator is unavailable on this machine (no C compiler?)")
    cases = [q.figure1(), q.side_to_side(0.3, 7.0), q.circle(0.4, 5.0)]
    compiled = [check(p, FMA, 0.4) for p in cases]
    monkeypatch.setenv("QUADOPT_BACKEND", "numpy")
    assert _kernel.kernel(3) is None
    for p, rc in zip(cases, compiled):
        rn = check(p, FMA, 0.4)
        for bc, bn in zip(rc.bounds, rn.bounds):
            assert bc.margin == pytest.approx(bn.margin, abs=1e-10)


def test_yaw_torque_tightens_the_circle():
    """Fig. 5 vs Fig. 6: holding the Euler yaw on the circle costs rotor force unless k = inf."""
    p = q.circle(0.6, 5.0)
    finite = check(p, FMA)
    infinite = check(p, q.Vehicle.preset("fma2011_k_inf"))
    assert infinite.motor_margin > finite.motor_margin
    assert infinite.thrust_margin == pytest.approx(finite.thrust_margin, abs=1e-12)


def test_report_reads_like_a_sentence():
    r = check(q.side_to_side(0.5, 8.0), FMA)
    text = str(r)
    assert text.startswith("INFEASIBLE")
    assert "exceeds f_max by" in text and "m/s^2 at t = " in text
    b = r.binding
    assert b.margin < 0 and b.quantity.startswith(("rotor", "thrust"))
    d = r.as_dict()
    assert d["feasible"] is False and len(d["bounds"]) == 10


def test_partial_interval_and_offset_start():
    p = q.side_to_side(0.3, 6.0)
    whole = check(p, FMA)
    # the first quarter period contains the thrust peak at t = 0 but not the rotor-1 extremes
    quarter = check(p.with_interval(0.0, p.period / 8), FMA)
    assert quarter.bound("thrust", "max").margin == pytest.approx(whole.bound("thrust", "max").margin,
                                                                  abs=1e-12)
    assert quarter.t_end == pytest.approx(p.period / 8)
    shifted = check(p.with_interval(p.period / 4, p.period), FMA)
    assert shifted.margin == pytest.approx(whole.margin, abs=MARGIN_ATOL)


def test_free_fall_is_reported_not_nan():
    omega = 3.0
    p = q.FourierPrimitive(omega, [0, 0, 1], [[0, 0, q.G / omega**2]], [[0, 0, 0]])
    r = check(p, q.Vehicle.preset("crazyflie2"))  # f_min = 0: the thrust bound alone would pass
    assert not r.feasible and r.singular and "free fall" in r.singular
    assert all(math.isfinite(b.margin) for b in r.bounds)


@pytest.mark.parametrize("amplitude", [1e4, 1e12])
def test_a_path_too_fast_to_resolve_is_not_certified_and_never_exhausts_memory(amplitude):
    """A yaw winding at 2e4 rad/s and more: the checker caps its samples and says so."""
    r = check(q.side_to_side(0.1, 2.0), FMA, q.FourierYaw(2.0, 0.0, [amplitude], [0.0]))
    assert not r.feasible and not r.motors_feasible
    assert r.singular is not None and "not certified" in r.singular
    assert not any(math.isnan(b.margin) for b in r.bounds)


def test_top_level_names_stay_functions_after_their_modules_are_imported():
    """The review found quadopt.repair turning into a module on second use (a module of the same
    name shadowed the lazy function); the modules are now named after what they hold."""
    import importlib
    import subprocess
    import sys

    code = ("import quadopt as q, importlib\n"
            "first = q.repair\n"
            "importlib.import_module('quadopt.optimisation._repair')\n"
            "importlib.import_module('quadopt.checking._feasibility')\n"
            "import quadopt.shows._operations\n"
            "assert callable(q.repair) and q.repair is first, q.repair\n"
            "assert callable(q.check) and q.check.__module__ == 'quadopt.checking._feasibility'\n"
            "assert callable(q.max_amplitude) and callable(q.run_show)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert importlib.import_module("quadopt.checking._feasibility").check is q.check


@pytest.mark.parametrize("vehicle", ["fma2011", "crazyflie2"])
@pytest.mark.parametrize("path", [q.circle(0.3, 5.0), q.circle(1.5, 5.0), q.side_to_side(0.8, 6.0)],
                         ids=["circle_small", "circle_large", "side_to_side"])
def test_check_thrust_proves_the_thrust_rows_as_check_does_and_claims_nothing_else(vehicle, path):
    """The thrust boundaries' check: eq. (18)'s two bounds proven to check's tolerance (their
    margins within it of check's, their proven bounds within it below), the same verdict on them;
    the rotor rows unproven and no overall verdict given."""
    from quadopt.checking._enclosure import CERT_TOL
    from quadopt.checking._feasibility import check_thrust

    full, thrust = q.check(path, vehicle), check_thrust(path, vehicle)
    for a, b in zip(full.bounds[:2], thrust.bounds[:2]):
        tol = CERT_TOL * max(1.0, abs(a.margin))
        assert abs(a.margin - b.margin) <= tol and b.lower <= b.margin <= b.lower + tol
    assert thrust.thrust_feasible == full.thrust_feasible
    assert not thrust.feasible and not thrust.motors_feasible
    assert all(b.lower == -math.inf for b in thrust.bounds[2:])
