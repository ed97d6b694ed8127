"""The checker's proof (issue 12, "unsound verdicts"): never optimistic by more than CERT_TOL.

References: a brute force independent of the checker's search -- dense sampling of the plain numpy
nominal inputs, then a bounded scalar minimiser polishing *every* local minimum of the samples that
lies near the smallest (the issue's families have several near-equal minima, so polishing only the
best sample, as a plain brute force does, can miss the deepest) -- and the paper's closed form for
the thrust of a side-to-side harmonic (eq. 17). The families put several near-equal minima of one
rotor, or of the thrust maximum, within 1e-7 m/s^2 of the limit, at random grid phases.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize_scalar

import quadopt as q
from quadopt.checking import _enclosure
from quadopt.checking._feasibility import check
from quadopt.errors import InvalidInput
from quadopt.physics import _kernel
from quadopt.physics.dynamics import evaluate, limit_slacks, monitor_slacks
from quadopt.physics.enclosures import enclose_slacks
from quadopt.physics.interval import Interval
from quadopt.trajectories.fourier import ConstantYaw
from quadopt.trajectories.piecewise import PiecewiseTrajectory, PolynomialPiece
from quadopt.trajectories.protocols import TrajectoryBase

FMA = q.Vehicle.preset("fma2011")
#: The issue's promise: no violation larger than this is missed, m/s^2.
CERT_TOL = _enclosure.CERT_TOL
#: Dense samples of the brute force per repetition of the dominant harmonic.
BRUTE_PER_LOBE = 2000
#: Local minima of the dense samples polished: those within this of the smallest sample, m/s^2
#: (far above the sampling error h^2 max|s''| / 8 of a near-equal minimum).
POLISH_WINDOW = 1e-4
#: The brute force's own error after polishing (xatol 1e-12 s at |s''| <= 1e4 m/s^4).
BRUTE_ATOL = 1e-12
#: Side-to-side harmonics of the families: x = A cos(k W t), W = 8/7 rad/s as in the issue.
OMEGA = 8.0 / 7.0
HARMONICS = (6, 7, 8)
#: How far above the truth the samples of a grid alone may lie on Fig. 1, m/s^2 (h^2 |s''| / 8).
SAMPLED_ATOL = 1e-3


def _slacks(p, t, yaw=0.0):
    """The ten slacks from the plain numeric nominal inputs, (10, T), m/s^2."""
    ni = q.nominal_inputs(p, FMA, np.atleast_1d(t), yaw)
    rows = [FMA.thrust_max - ni.thrust, ni.thrust - FMA.thrust_min]
    for i in range(4):
        rows += [FMA.f_max - ni.motor_forces[:, i], ni.motor_forces[:, i] - FMA.f_min]
    return np.vstack(rows)


def brute_force(p, lobes, yaw=0.0):
    """True minimum of every slack: dense samples, then every local minimum near the smallest
    polished by Brent's bounded minimiser."""
    t = np.linspace(p.t0, p.t0 + p.duration, BRUTE_PER_LOBE * lobes + 1)
    s = _slacks(p, t, yaw)
    h = t[1] - t[0]
    out = np.min(s, axis=1)
    for row in range(10):
        r = s[row]
        interior = np.flatnonzero((r[1:-1] <= r[:-2]) & (r[1:-1] <= r[2:])) + 1
        for j in interior[r[interior] <= out[row] + POLISH_WINDOW]:
            res = minimize_scalar(lambda x: _slacks(p, x, yaw)[row, 0], bounds=(t[j] - h, t[j] + h),
                                  method="bounded", options={"xatol": 1e-12})
            out[row] = min(out[row], res.fun)
    return out


def _assert_never_optimistic(report, ref):
    """Every reported margin and every proven lower bound against the brute force."""
    got = np.array([b.margin for b in report.bounds])
    lower = np.array([b.lower for b in report.bounds])
    scale = np.maximum(1.0, np.abs(ref))
    assert np.all(got <= ref + CERT_TOL * scale + BRUTE_ATOL), got - ref
    assert np.all(lower <= ref + BRUTE_ATOL), lower - ref  # a proof never claims more than the truth
    assert np.all(got - lower <= CERT_TOL * scale), got - lower  # and it is tight to CERT_TOL
    if np.min(ref) < -CERT_TOL:
        assert not report.feasible


def _rotor_family_amplitude(k: int) -> float:
    """The amplitude of x = A cos(k W t) at which rotor 1 just touches f_min (brute force)."""
    def margin(a):
        p = q.side_to_side(a, k * OMEGA)
        return brute_force(p, 1)[3]
    return brentq(margin, 0.15, 0.55, xtol=1e-15)


_AMPLITUDES: dict[int, float] = {}


def _near_equal_rotor_minima(k, offset, phase, eps1, eps2):
    if k not in _AMPLITUDES:
        _AMPLITUDES[k] = _rotor_family_amplitude(k)
    a = np.zeros((10, 3))
    a[k - 1, 0] = _AMPLITUDES[k] * (1.0 + offset)
    a[0, 0] = eps1  # breaks the tie between the k minima per period, by ~eps1 (kW)^2-ish
    b = np.zeros((10, 3))
    b[9, 1] = eps2
    period = 2 * math.pi / OMEGA
    return q.FourierPrimitive(OMEGA, [0, 0, 3], a, b, t0=phase * period, duration=period)


def test_the_issues_reproducer_is_infeasible():
    w = 8 / 7
    period = 2 * math.pi / w
    a = np.zeros((10, 3))
    a[6, 0] = 0.30513213229178926
    a[0, 0] = 1e-6
    a[9, 1] = 1e-13
    p = q.FourierPrimitive(w, [0, 0, 3], a, np.zeros((10, 3)), t0=13 / 60 * period, duration=period)
    r = check(p, "fma2011")
    assert not r.feasible and not r.motors_feasible
    truth = _slacks(p, 3.761048774)[3, 0]  # the issue's time of the deepest minimum
    assert truth == pytest.approx(-1.39e-8, abs=0.01e-8)
    assert r.bound("rotor 1", "min").margin <= truth + CERT_TOL
    _assert_never_optimistic(r, brute_force(p, 7))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(HARMONICS), st.floats(-3e-7, 3e-7), st.floats(0.0, 1.0),
       st.floats(-1e-6, 1e-6), st.floats(-1e-10, 1e-10))
def test_near_equal_rotor_minima_at_any_grid_phase(k, offset, phase, eps1, eps2):
    p = _near_equal_rotor_minima(k, offset, phase, eps1, eps2)
    _assert_never_optimistic(check(p, FMA), brute_force(p, k))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(HARMONICS), st.floats(-3e-7, 3e-7), st.floats(0.0, 1.0),
       st.floats(-1e-7, 1e-7))
def test_near_equal_thrust_maxima_at_any_grid_phase(k, offset, phase, eps):
    """x = A cos(k W t) has 2k equal thrust maxima per period, sqrt(A^2 (kW)^4 + g^2) (eq. 17):
    at A (1 + offset) around the eq. (22) boundary, perturbed by eps in another harmonic."""
    a_star = math.sqrt(FMA.thrust_max**2 - q.G**2) / (k * OMEGA) ** 2
    a = np.zeros((k + 1, 3))
    a[k - 1, 0] = a_star * (1.0 + offset)
    a[k, 2] = eps
    period = 2 * math.pi / OMEGA
    p = q.FourierPrimitive(OMEGA, [0, 0, 3], a, np.zeros((k + 1, 3)), t0=phase * period,
                           duration=period)
    r = check(p, FMA)
    ref = brute_force(p, 2 * k)
    _assert_never_optimistic(r, ref)
    if eps == 0.0:  # the closed form itself
        closed = FMA.thrust_max - math.hypot(a[k - 1, 0] * (k * OMEGA) ** 2, q.G)
        assert r.bound("thrust", "max").margin == pytest.approx(closed, abs=CERT_TOL)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(1.0, 5.0), st.integers(1, 5), st.integers(0, 2**31 - 1), st.floats(0.02, 0.3),
       st.floats(-0.5, 0.5))
def test_every_slack_stays_in_its_enclosure(omega, n, seed, amp, yaw_amp):
    """The interval enclosures hold the true third derivative of every slack at dense samples of
    every cell (the inclusion property the proof rests on), with a Fourier yaw."""
    rng = np.random.default_rng(seed)
    p = q.FourierPrimitive(omega, [0, 0, 2], amp * rng.normal(size=(n, 3)) / n,
                           amp * rng.normal(size=(n, 3)) / n)
    yaw = q.FourierYaw(omega, 0.3, [yaw_amp], [0.1])
    lo = np.linspace(0.0, p.period, 17)[:-1]
    hi = lo + p.period / 16
    m = _enclosure.remainder_bounds(p, yaw, FMA, 0.0, p.period, lo, hi)
    for i in range(lo.size):
        ts = np.linspace(lo[i], hi[i], 41)
        rb = evaluate(p, FMA, ts, yaw, order=5)
        rows = limit_slacks(rb, FMA) + monitor_slacks(rb)  # the bounds, then the two monitors
        s3 = np.vstack([np.broadcast_to(r.c[3] * 6.0, ts.shape) for r in rows])
        assert np.all(np.abs(s3) <= m[:, [i]]), (i, np.max(np.abs(s3), axis=1), m[:, i])


def test_compiled_and_numpy_enclosures_agree():
    """The compiled interval kernel is the same expressions as the numpy Interval path."""
    if _kernel.interval_kernel() is None:
        pytest.fail("no compiled interval kernel (a C compiler is part of the test setup)")
    p = q.circle(0.5, 4.0)
    yaw = q.FourierYaw(4.0, 0.1, [0.3], [0.2])
    lo = np.linspace(0.0, p.period, 33)[:-1]
    hi = lo + p.period / 32
    enc = _enclosure.derivative_enclosures(p, yaw, 0.0, p.period, lo, hi)
    c_lo, c_hi = _kernel.interval_kernel()(*enc, FMA)
    n_lo, n_hi = enclose_slacks(*enc, FMA)
    scale = np.maximum(1.0, np.abs(n_hi))
    np.testing.assert_allclose(c_lo, n_lo, rtol=0, atol=1e-9 * np.max(scale))
    np.testing.assert_allclose(c_hi, n_hi, rtol=0, atol=1e-9 * np.max(scale))


_centre = st.floats(-10, 10, allow_subnormal=False)


def _point_in(c: float, r: float, u: float) -> float:
    """A double in [c - r, c + r] exactly: ``c + (2u - 1) r`` rounded may leave the operand by half
    an ulp (3 + 1e-4 rounds up), and a point outside the operand proves nothing about inclusion."""
    p = c + (2 * u - 1) * r
    while abs(Fraction(p) - Fraction(c)) > Fraction(r):
        p = math.nextafter(p, c)
    return p


@given(_centre, st.floats(0, 1), _centre, st.floats(0, 1), st.floats(0, 1), st.floats(0, 1))
@example(3.0, 0.0, 3.0, 1e-4, 0.5, 1.0)  # the rounded point 3 + 1e-4 lay outside its operand
def test_interval_operations_hold_every_point(c1, r1, c2, r2, u, v):
    """Inclusion of + - * / sqrt sin cos at points drawn inside the operands."""
    x, y = Interval(np.array([c1]), np.array([r1])), Interval(np.array([c2]), np.array([r2]))
    px, py = _point_in(c1, r1, u), _point_in(c2, r2, v)
    cases = [(x + y, px + py), (x - y, px - py), (x * y, px * py), (x.sin(), math.sin(px)),
             (x.cos(), math.cos(px)), (x * 3.0, px * 3.0), (x / 7.0, px / 7.0)]
    if abs(c2) > r2 + 1e-3:
        cases.append((x / y, px / py))
    if c1 - r1 >= 0:
        cases.append((x.sqrt(), math.sqrt(px)))
    for iv, point in cases:
        assert iv.lo[0] <= point <= iv.hi[0]


def test_a_report_says_what_it_took():
    r = check(q.figure1(), FMA)
    e = r.effort
    assert e.samples > e.cells > 0 and e.enclosures > 0
    assert r.as_dict()["effort"]["samples"] == e.samples
    for b in r.bounds:
        assert b.lower <= b.margin <= b.lower + CERT_TOL * max(1.0, abs(b.margin))


def test_hover_is_proven_exactly():
    r = check(q.hover((0, 0, 1), 2.0), FMA)
    for b in r.bounds:
        assert b.margin - b.lower <= CERT_TOL


@pytest.mark.parametrize("t0, duration", [(1e16, 1.0), (1.0, 1e-300), (1e10, 1e-6)])
def test_intervals_floating_point_cannot_resolve_are_refused(t0, duration):
    with pytest.raises(InvalidInput, match="floating point resolves"):
        check(q.side_to_side(100, 100).with_interval(t0, duration), FMA)
    with pytest.raises(InvalidInput, match="floating point resolves"):  # the checker's own guard
        check(_Stretched(duration, 1.0, t0), FMA)


class _Stretched(TrajectoryBase):
    """Fig. 1 over a window and with a time scale set by hand (the primitive refuses such values
    itself: this is the checker's own guard for any path)."""

    def __init__(self, duration, time_scale, t0=0.0):
        self.p = q.figure1()
        self.t0, self.duration, self.time_scale = t0, duration, time_scale

    def derivatives(self, t, max_order):
        return self.p.derivatives(t, max_order)

    def derivative_bound(self, order, t0=None, t1=None):
        return self.p.derivative_bound(order)


@pytest.mark.parametrize("duration, time_scale", [(math.inf, 1.0), (10.0, math.inf), (10.0, 0.0),
                                                  (10.0, math.nan)])
def test_infinite_periods_and_time_scales_are_refused(duration, time_scale):
    with pytest.raises(InvalidInput):
        check(_Stretched(duration, time_scale), FMA)


def test_a_show_with_a_segment_of_1e18_beats_is_refused_not_ok():
    """The show refuses it when it is built; the checker itself refuses the piece it would make."""
    from quadopt.shows import Choreography, Segment
    from quadopt.shows.library import build

    c = (0.0, 0.0, 2.0)
    with pytest.raises(InvalidInput):
        segs = [Segment(build("side_to_side", amplitude=0.8, omega=1.0, centre=c), 4, periods=2),
                Segment(build("circle", radius=0.8, omega=1.0, centre=c), 4, beats=1e18),
                Segment(build("side_to_side", amplitude=0.8, omega=1.0, centre=c), 4, periods=2)]
        show = Choreography(segs, 120.0, transition_beats=4)
        check(show.trajectory(), FMA, show.yaw_trajectory())
    late = PolynomialPiece(np.array([[0.0, 0.0, 1.0]]), t0=5e17, duration=1.0)  # 5e17 + 1 == 5e17
    path = PiecewiseTrajectory((PolynomialPiece(np.array([[0.0, 0.0, 1.0]]), 5e17 - 1e9, 1e9), late))
    with pytest.raises(InvalidInput, match=r"pieces\[1\].*floating point resolves"):
        check(path, FMA)


def test_a_path_without_a_derivative_bound_is_not_certified():
    class Bare(TrajectoryBase):
        """A path with exact derivatives but no bound on them: nothing between samples is proven."""

        def __init__(self, p):
            self.p, self.t0, self.duration, self.time_scale = p, p.t0, p.duration, p.time_scale

        def derivatives(self, t, max_order):
            return self.p.derivatives(t, max_order)

    r = check(Bare(q.figure1()), FMA)
    assert not r.feasible and "derivative_bound" in r.singular
    sampled = np.array([b.margin for b in r.bounds])
    proven = np.array([b.lower for b in check(q.figure1(), FMA).bounds])
    assert np.all(sampled >= proven) and np.all(sampled - proven < SAMPLED_ATOL)
    assert all(b.lower == -math.inf for b in r.bounds)


def test_constant_yaw_other_than_zero_is_enclosed():
    p = q.circle(0.5, 4.0)
    lo = np.array([0.1])
    hi = np.array([0.15])
    m = _enclosure.remainder_bounds(p, ConstantYaw(0.7), FMA, 0.0, p.period, lo, hi)
    assert np.all(np.isfinite(m))
