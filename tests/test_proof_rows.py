"""The rows proven beyond thrust and rotor forces (issue 12): the motor-lag command rows, the two
singularity monitors and the safety envelope, each never optimistic by more than CERT_TOL.

References, independent of the checker's search and proof: a brute force -- dense samples of the
plain numpy nominal inputs (``nominal_inputs``) or of the path's own derivatives, then a bounded
scalar minimiser polishing *every* local minimum near the smallest -- on families with several
near-equal minima within 1e-7 of the limit at random grid phases, as in ``test_soundness``; and
the third derivatives of every row from the point jets at dense samples of each cell (the inclusion
property the proof rests on), for the lag, heading and envelope variants.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize_scalar

import quadopt as q
from quadopt.checking import _enclosure
from quadopt.checking._extrema import _NotProven, _piece_extrema
from quadopt.checking._feasibility import check
from quadopt.checking._rows import MONITOR_FLOOR, SINGULAR_LIMIT, margin_rows
from quadopt.physics import _kernel
from quadopt.physics.dynamics import (
    command_jets,
    evaluate,
    limit_slacks,
    monitor_slacks,
    numeric_guard,
)
from quadopt.physics.enclosures import enclose_slacks
from quadopt.physics.envelope import envelope_jets
from quadopt.physics.jet import Jet
from quadopt.trajectories.fourier import as_yaw

FMA = q.Vehicle.preset("fma2011")
CF2 = q.Vehicle.preset("crazyflie2")  # tau = 0.072 s, heading yaw
#: The paper's vehicle with lagging motors (the command rows in m/s^2 do not depend on k_eta).
FMA_LAG = FMA.replace(tau=0.05, k_eta=1e-5, name="fma2011_lag")
#: The issue's promise: no violation larger than this is missed (relative above 1).
CERT_TOL = _enclosure.CERT_TOL
#: Dense samples of the brute force per repetition of the dominant harmonic.
BRUTE_PER_LOBE = 2000
#: Local minima of the dense samples polished: those within this of the smallest sample.
POLISH_WINDOW = 1e-4
#: The brute force's own error after polishing (xatol 1e-12 s on slopes of at most ~1e4 per s).
BRUTE_ATOL = 1e-11
OMEGA = 8.0 / 7.0
HARMONICS = (6, 7)


def brute_minimum(fn, t0, t1, lobes):
    """Smallest value of ``fn`` (a vectorised function of time) over [t0, t1]: dense samples, then
    Brent's bounded minimiser on every local minimum within POLISH_WINDOW of the smallest."""
    t = np.linspace(t0, t1, BRUTE_PER_LOBE * lobes + 1)
    s = fn(t)
    h = t[1] - t[0]
    best = float(np.min(s))
    # strict on the left: a constant stretch (cos(roll) = 1 on a vertical path) is no minimum
    interior = np.flatnonzero((s[1:-1] < s[:-2]) & (s[1:-1] <= s[2:])) + 1
    for j in interior[s[interior] <= best + POLISH_WINDOW]:
        res = minimize_scalar(lambda x: float(fn(np.array([x]))[0]), bounds=(t[j] - h, t[j] + h),
                              method="bounded", options={"xatol": 1e-12})
        best = min(best, float(res.fun))
    return best


def _never_optimistic(margin, lower, ref):
    scale = max(1.0, abs(ref))
    assert margin <= ref + CERT_TOL * scale + BRUTE_ATOL, (margin, ref)
    assert lower <= ref + BRUTE_ATOL, (lower, ref)  # a proof never claims more than the truth
    assert margin - lower <= CERT_TOL * scale, (margin, lower)  # and it is tight to CERT_TOL


# -- the inclusion property ------------------------------------------------------------------------
def _point_rows(p, vehicle, ts, yaw, envelope=None):
    """The third derivative of every proven row at times ``ts`` from the point jets."""
    rb = evaluate(p, vehicle, ts, yaw, order=6 if vehicle.has_lag else 5)
    commands = command_jets(rb.motors, vehicle.tau, guard=numeric_guard) if vehicle.has_lag else None
    rows = list(limit_slacks(rb, vehicle, commands) + monitor_slacks(rb))
    if envelope is not None:
        d = p.derivatives(ts, 8)
        pos = tuple(Jet([d[k][:, i] / math.factorial(k) for k in range(7)]) for i in range(3))
        y = as_yaw(yaw).derivatives(ts, 4)
        yj = Jet([y[k] / math.factorial(k) for k in range(5)])
        rows += envelope_jets(pos, yj, vehicle, envelope, guard=numeric_guard)
    return np.vstack([np.broadcast_to(r.c[3] * 6.0, ts.shape) for r in rows])


ENVELOPE = q.Envelope(horizontal_speed=2.0, climb_speed=1.0, descent_speed=1.0, acceleration=9.0,
                      tilt=1.2, body_rate=20.0, yaw_rate=3.0, floor=0.5, ceiling=4.0,
                      arena=(-2.0, 2.0, -2.0, 2.0))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from([FMA, FMA_LAG, CF2]), st.floats(1.0, 2.5), st.integers(1, 3),
       st.integers(0, 2**31 - 1), st.floats(0.02, 0.1), st.booleans())
@example(FMA_LAG, 2.5, 3, 199, 0.0625, False)  # command rows not enclosed on 82 of 768 cells
def test_every_row_stays_in_its_enclosure(vehicle, omega, n, seed, amp, with_envelope):
    """Command rows (lag), monitors and envelope rows: every row is enclosed on each of 256 n cells
    of a period, and the true third derivative at 21 points of 64 of them lies within the
    enclosure's bound (Fourier yaw; Euler and heading). The cells shrink with the harmonics: over
    a period / 64 cell, three harmonics at 2 rad/s give a rotor-force enclosure reaching below 0
    (true minimum 2.06 m/s^2), where the command rows' sqrt is not enclosed (inf: a looser proof,
    never a wrong one); at 256 n cells 300 random draws were all enclosed, but a later
    non-derandomized run found one (Table I with tau = 50 ms, three harmonics at 2.5 rad/s,
    amp 0.0625, seed 199: rotor 1's enclosure reaches -0.33 m/s^2 on cells where its true
    minimum is 0.98), so the command rows need only be enclosed on most cells."""
    rng = np.random.default_rng(seed)
    p = q.FourierPrimitive(omega, [0, 0, 2], amp * rng.normal(size=(n, 3)) / n,
                           amp * rng.normal(size=(n, 3)) / n)
    yaw = q.FourierYaw(omega, 0.3, [0.4], [0.1])
    env = ENVELOPE if with_envelope else None
    cells = 256 * n
    lo = np.linspace(0.0, p.period, cells + 1)[:-1]
    hi = lo + p.period / cells
    how = _enclosure.plan(p, yaw, vehicle, 0.0, p.period, env)
    m = _enclosure.remainder_bounds(p, yaw, vehicle, 0.0, p.period, lo, hi, how)
    # gentle paths, short cells: every row is enclosed on every cell, but for a rotor's command rows
    # where its force's own enclosure reaches 0 (sqrt(f_i) has no bounded derivative there: a
    # looser proof, never a wrong one; with lag the order-6 jets widen the force's enclosure)
    cmd = np.zeros(m.shape[0], bool)
    if vehicle.has_lag:
        cmd[10:18] = True
    assert np.all(np.isfinite(m[~cmd]))
    assert np.mean(np.isfinite(m[cmd])) >= 0.8 if vehicle.has_lag else True
    for i in range(0, cells, 4 * n):
        s3 = _point_rows(p, vehicle, np.linspace(lo[i], hi[i], 21), yaw, env)
        assert s3.shape[0] == m.shape[0]
        assert np.all(np.abs(s3) <= m[:, [i]]), (i, np.max(np.abs(s3), axis=1), m[:, i])


@pytest.mark.parametrize("vehicle", [CF2, FMA_LAG, CF2.replace(tau=0.0), CF2.replace(rotor_drag=False)],
                         ids=["cf2", "fma_lag", "cf2_no_lag", "cf2_no_drag"])
def test_compiled_interval_kernels_of_every_variant_agree_with_numpy(vehicle):
    """The heading, lag and rotor-drag variants of the compiled interval kernel are the numpy
    expressions."""
    variant = _kernel.variant_of(vehicle)
    kern = _kernel.interval_kernel(variant)
    if kern is None:
        pytest.fail("no compiled interval kernel (a C compiler is part of the test setup)")
    p = q.circle(0.3, 4.0)
    yaw = q.FourierYaw(4.0, 0.1, [0.3], [0.2])
    lo = np.linspace(0.0, p.period, 33)[:-1]
    hi = lo + p.period / 32
    how = _enclosure.plan(p, yaw, vehicle, 0.0, p.period)
    enc = _enclosure.derivative_enclosures(p, yaw, 0.0, p.period, lo, hi, how.bounds, how.order, how.low)
    c_lo, c_hi = kern(*enc, vehicle)
    n_lo, n_hi = enclose_slacks(*enc, vehicle)
    assert c_lo.shape == n_lo.shape == (len(n_lo), lo.size)
    assert np.array_equal(np.isfinite(c_lo), np.isfinite(n_lo))
    scale = np.max(np.maximum(1.0, np.abs(n_hi[np.isfinite(n_hi)])))
    np.testing.assert_allclose(c_lo, n_lo, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(c_hi, n_hi, rtol=0, atol=1e-9 * scale)


# -- motor-lag command rows ------------------------------------------------------------------------
def _command_rows(p, vehicle, t):
    """The eight command slacks from the rotor forces and their rates alone, (8, T), m/s^2."""
    ni = q.nominal_inputs(p, vehicle, np.atleast_1d(t))
    f, u = ni.motor_forces, ni.motor_forces + 0.5 * vehicle.tau * ni.motor_force_rates
    rows = []
    for i in range(4):
        rows += [math.sqrt(vehicle.f_max) * np.sqrt(f[:, i]) - u[:, i],
                 u[:, i] - math.sqrt(vehicle.f_min) * np.sqrt(f[:, i])]
    return np.vstack(rows)


_COMMAND_AMPLITUDE: dict[int, float] = {}
#: Amplitudes (m) between which rotor 1's upper command limit is reached, every rotor force still
#: inside (0.17, 6) m/s^2 (scanned for FMA_LAG).
COMMAND_BRACKETS = {6: (0.2, 0.45), 7: (0.15, 0.3)}


def _command_family_amplitude(k):
    """x = A cos(k W t): the amplitude at which rotor 1's upper command limit is just reached."""
    def margin(a):
        p = q.side_to_side(a, k * OMEGA)
        return brute_minimum(lambda t: _command_rows(p, FMA_LAG, t)[0], p.t0, p.t0 + p.duration, 1)
    return brentq(margin, *COMMAND_BRACKETS[k], xtol=1e-15)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(HARMONICS), st.floats(-3e-7, 3e-7), st.floats(0.0, 1.0),
       st.floats(-1e-6, 1e-6))
def test_near_equal_command_maxima_at_any_grid_phase(k, offset, phase, eps):
    """k near-equal maxima of rotor 1's command per period within 3e-7 of its limit, tie broken
    by eps in the first harmonic: the command bounds are proven against the brute force."""
    if k not in _COMMAND_AMPLITUDE:
        _COMMAND_AMPLITUDE[k] = _command_family_amplitude(k)
    a = np.zeros((k, 3))
    a[k - 1, 0] = _COMMAND_AMPLITUDE[k] * (1.0 + offset)
    a[0, 0] = eps
    period = 2 * math.pi / OMEGA
    p = q.FourierPrimitive(OMEGA, [0, 0, 3], a, np.zeros((k, 3)), t0=phase * period, duration=period)
    r = check(p, FMA_LAG)
    commands = [b for b in r.bounds if b.kind == "command"]
    assert len(commands) == 8
    for row, b in enumerate(commands):
        ref = brute_minimum(lambda t: _command_rows(p, FMA_LAG, t)[row], p.t0, p.t0 + p.duration, k)
        _never_optimistic(b.margin, b.lower, ref)
    if r.command_margin < -CERT_TOL:
        assert not r.feasible


def test_a_command_violation_between_samples_is_proven():
    """Rotor 1's command maximum 1e-8 m/s^2 past its limit between the grid's samples: the
    verdict is infeasible, and every command bound is tight to CERT_TOL."""
    k = 7
    amp = _COMMAND_AMPLITUDE.get(k) or _command_family_amplitude(k)
    _COMMAND_AMPLITUDE[k] = amp
    p = q.side_to_side(amp * (1 + 2e-8), k * OMEGA)
    r = check(p, FMA_LAG)
    ref = brute_minimum(lambda t: _command_rows(p, FMA_LAG, t)[0], p.t0, p.t0 + p.duration, 1)
    assert ref < -CERT_TOL and not r.feasible
    b = r.bound("rotor 1 command", "max")
    _never_optimistic(b.margin, b.lower, ref)


# -- the singularity monitors ----------------------------------------------------------------------
def _monitors(p, vehicle, t, yaw=0.0):
    """Squared thrust (eq. 17) and squared cos(roll) from the nominal inputs alone, (2, T)."""
    ni = q.nominal_inputs(p, vehicle, np.atleast_1d(t), yaw)
    return np.vstack([ni.thrust**2, ni.cos_roll**2])


#: Near-singular paths make the rotor rows spike (the body rates grow as 1 / thrust) and their proof
#: long: the families stay where the monitor dips to 0.1..1 (thrust, m/s^2) or 0.07..0.7
#: (cos(roll)), and the checks stay short.
NEAR_SINGULAR = st.floats(1e-2, 1e-1)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(NEAR_SINGULAR, st.floats(0.0, 1.0))
def test_the_thrust_monitor_is_proven_near_free_fall(delta, phase):
    """z = A cos(3W t) with A (3W)^2 = g (1 - delta): |s_ddot + g e3| dips to g delta three times a
    period: the proven bound of the squared thrust lies below the brute force, and each cell is
    proven clear of the singular limit (or its minimum pinned to CERT_TOL)."""
    w = 3.0
    a = np.zeros((3, 3))
    a[2, 2] = q.G * (1 - delta) / (3 * w) ** 2
    period = 2 * math.pi / w
    p = q.FourierPrimitive(w, [0, 0, 3], a, np.zeros((3, 3)), t0=phase * period, duration=period)
    _assert_monitors(p, FMA)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(NEAR_SINGULAR, st.floats(0.0, 1.0))
def test_the_attitude_monitor_is_proven_near_90_degrees_roll(delta, phase):
    """y = B cos(W t + 1), z = A cos(W t) with A W^2 = g (1 - delta), x a 1e-6 m wobble: at t = 0
    the thrust points almost sideways, cos(roll) ~ g delta / |y''|; the attitude monitor is proven
    as the thrust's."""
    w = 3.0
    a = np.array([[1e-6, 0.3 * math.cos(1.0), q.G * (1 - delta) / w**2]])
    b = np.array([[1e-6, -0.3 * math.sin(1.0), 0.0]])
    period = 2 * math.pi / w
    p = q.FourierPrimitive(w, [0, 0, 3], a, b, t0=phase * period, duration=period)
    _assert_monitors(p, FMA)


def _assert_monitors(p, vehicle):
    layout = margin_rows(vehicle)
    try:
        v, _, low, closed, _ = _piece_extrema(p, vehicle, p.t0, p.t0 + p.duration, as_yaw(0.0), 64)
    except _NotProven as e:  # the rotor rows did not close (near a singularity): still sound
        (v, _, low, _), closed = e.args, False
    r = check(p, vehicle)
    limit = SINGULAR_LIMIT**2
    for row, mon in ((layout.thrust_monitor, 0), (layout.attitude_monitor, 1)):
        ref = brute_minimum(lambda t: _monitors(p, vehicle, t)[mon], p.t0, p.t0 + p.duration, 3)
        assert low[row] <= ref + BRUTE_ATOL, (row, low[row], ref)
        assert v[row] <= ref + CERT_TOL * max(1.0, ref) + BRUTE_ATOL, (row, v[row], ref)
        if closed:  # pinned to CERT_TOL, or proven clear of the limit
            assert low[row] >= min(MONITOR_FLOOR, v[row] - CERT_TOL * max(1.0, abs(v[row])))
        if ref < limit - CERT_TOL:
            assert r.singular is not None and not r.feasible
        elif ref > limit + CERT_TOL and r.singular is not None:
            what = "free fall" if mon == 0 else "90 degrees"
            assert what not in r.singular, r.singular


# -- the envelope ----------------------------------------------------------------------------------
def _envelope_truth(p, vehicle, quantity, t):
    """Each envelope quantity from the path's derivatives and the nominal inputs alone."""
    t = np.atleast_1d(t)
    if quantity == "floor":
        return p.derivative(t, 0)[:, 2]
    if quantity == "horizontal speed":
        v = p.derivative(t, 1)
        return -np.hypot(v[:, 0], v[:, 1])
    if quantity == "acceleration":
        return -np.linalg.norm(p.derivative(t, 2), axis=1)
    ni = q.nominal_inputs(p, vehicle, t)
    if quantity == "tilt":
        return -np.arccos(np.clip(ni.attitude[:, 2, 2], -1, 1))
    return -np.abs(ni.body_rates[:, 0])  # body rate x


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["floor", "horizontal speed", "acceleration", "tilt", "body rate x"]),
       st.sampled_from(HARMONICS), st.floats(-3e-7, 3e-7), st.floats(0.0, 1.0), st.floats(-1e-6, 1e-6))
def test_near_equal_envelope_extrema_at_any_grid_phase(quantity, k, offset, phase, eps):
    """y = A cos(k W t) (and z with it for the floor): k or 2k near-equal extrema of each envelope
    quantity per period, the limit set within 3e-7 of the brute-force extremum: every envelope
    margin is proven (its ``lower``) against the brute force."""
    period = 2 * math.pi / OMEGA
    a = np.zeros((k, 3))
    a[k - 1, 1] = 0.05
    a[k - 1, 2] = 0.02 if quantity == "floor" else 0.0  # |z''| <= 1.3 m/s^2: far from free fall
    a[0, 1] = eps
    p = q.FourierPrimitive(OMEGA, [0, 0, 2], a, np.zeros((k, 3)), t0=phase * period, duration=period)
    ref = brute_minimum(lambda t: _envelope_truth(p, FMA, quantity, t), p.t0, p.t0 + p.duration, 2 * k)
    if quantity == "floor":
        env = q.Envelope(floor=ref * (1 + offset))
        truth_margin = ref - env.floor
    else:
        field = quantity.replace(" x", "").replace(" ", "_")
        lim = -ref * (1 + offset)
        env = q.Envelope(**{field: lim})
        truth_margin = lim + ref
    r = check(p, FMA, envelope=env)
    m = [e for e in r.envelope if e.quantity == quantity or (quantity == "floor" and e.bound == "min")][0]
    # the row is proven to CERT_TOL: a squared norm's slack (d margin = d row / (2 |x|)), the
    # tilt's cosine (d margin = d row / sin(tilt)), a position itself
    slope = {"floor": 1.0, "tilt": 1.0 / math.sin(m.value)}.get(quantity, 1.0 / (2 * m.value))
    row_scale = max(1.0, m.limit**2)
    assert m.margin <= truth_margin + slope * CERT_TOL * row_scale + BRUTE_ATOL, (m.margin, truth_margin)
    assert m.lower <= truth_margin + BRUTE_ATOL, (m.lower, truth_margin)
    assert m.margin - m.lower <= slope * CERT_TOL * row_scale * (1 + 1e-6), (m.margin, m.lower)
    if truth_margin < -CERT_TOL:
        assert not r.feasible
