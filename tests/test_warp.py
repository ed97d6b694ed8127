"""Time-warped primitives: derivatives against the physics layer's jets and closed forms, the
constant-tempo special case, the monotone warp, and the checker on what is flown."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import quadopt as q
from quadopt.errors import InvalidInput
from quadopt.physics.jet import Jet
from quadopt.trajectories import ConstantYaw, FourierPrimitive, FourierYaw, Trajectory, Yaw
from quadopt.trajectories.warp import PolynomialWarp, WarpedTrajectory, WarpedYaw, compose_derivatives

#: Two exact routes (series composition, trig of a jet) agree to round-off of ~10 terms of size
#: (omega rate)^k: relative to the largest derivative of each order.
RTOL_EXACT = 1e-10
#: A linear warp is a Fourier primitive at omega * rate: the same numbers up to round-off.
RTOL_LINEAR = 1e-11
#: Certified margins of two exact descriptions of one path agree to the checker's refinement.
ATOL_MARGIN = 1e-7
ORDER = 6  # the checker needs snap and two more for its refinement


def _primitive() -> FourierPrimitive:
    a = np.array([[0.4, 0.0, 0.1], [0.0, 0.2, 0.0], [0.05, 0.0, 0.0]])
    b = np.array([[0.0, 0.3, 0.0], [0.1, 0.0, 0.05], [0.0, 0.02, 0.0]])
    return FourierPrimitive(2.5, [0.0, 0.0, 2.0], a, b)


def _jet_route(p: FourierPrimitive, warp: PolynomialWarp, t: np.ndarray, order: int) -> np.ndarray:
    """x = a0 + sum_k a_k cos(k W phi) + b_k sin(k W phi), with phi a Jet: the physics layer's
    arithmetic (Jet.sincos), an independent route to the same derivatives."""
    phi = Jet.from_derivatives(list(warp.derivatives(t, order)))
    out = np.zeros((order + 1, t.size, 3))
    for k in range(1, p.n_harmonics + 1):
        s, c = (phi * (k * p.omega)).sincos()
        for axis in range(3):
            jet = c * p.a[k - 1, axis] + s * p.b[k - 1, axis]
            out[:, :, axis] += np.array(jet.derivatives())
    out[0] += p.a0
    return out


def _ramp_warp(t0: float = 1.0, duration: float = 3.0) -> PolynomialWarp:
    # tempo rising from 1.0 to 1.3 times the primitive's own, with a little cubic term
    return PolynomialWarp([0.2, 1.0, 0.05, 0.004], t0, duration)


def test_derivatives_match_the_jets():
    p, w = _primitive(), _ramp_warp()
    t = np.linspace(w.t0, w.t0 + w.duration, 37)
    got = WarpedTrajectory(p, w).derivatives(t, ORDER)
    want = _jet_route(p, w, t, ORDER)
    for k in range(ORDER + 1):
        scale = np.max(np.abs(want[k]))
        np.testing.assert_allclose(got[k], want[k], rtol=0, atol=RTOL_EXACT * scale)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.3, 3.0), st.floats(-0.2, 0.2), st.floats(-0.02, 0.02), st.floats(0.5, 4.0))
@example(1.0, 0.125, 2.2250738585e-313, 1.0)  # a subnormal cubic term: no root at 1e300
def test_derivatives_match_the_jets_for_any_increasing_warp(rate, curve, cubic, duration):
    c = [0.0, rate, curve / duration, cubic / duration**2]
    try:
        w = PolynomialWarp(c, 0.5, duration)
    except InvalidInput:
        return  # not increasing on this interval: rejected, as it must be (tested below)
    p = _primitive()
    t = np.linspace(0.5, 0.5 + duration, 11)
    got, want = WarpedTrajectory(p, w).derivatives(t, 5), _jet_route(p, w, t, 5)
    for k in range(6):
        scale = max(1.0, np.max(np.abs(want[k])))
        np.testing.assert_allclose(got[k], want[k], rtol=0, atol=RTOL_EXACT * scale)


def test_first_and_second_derivative_by_the_chain_rule():
    # closed form: x = A cos(W phi): x' = -A W phi' sin, x'' = -A W^2 phi'^2 cos - A W phi'' sin
    A, W = 0.7, 3.0
    w = _ramp_warp()
    t = np.linspace(w.t0, w.t0 + w.duration, 25)
    d = WarpedTrajectory(q.side_to_side(A, W), w).derivatives(t, 2)[:, :, 0]
    phi, r, a = w.derivatives(t, 2)
    np.testing.assert_allclose(d[0], A * np.cos(W * phi), atol=1e-14)
    np.testing.assert_allclose(d[1], -A * W * r * np.sin(W * phi), atol=1e-13)
    np.testing.assert_allclose(d[2], -A * W**2 * r**2 * np.cos(W * phi) - A * W * a * np.sin(W * phi),
                               atol=1e-12)


def test_a_linear_warp_is_the_primitive_at_a_scaled_tempo():
    p, rate, t0 = _primitive(), 1.25, 2.0
    w = PolynomialWarp([0.0, rate], t0, 4.0)
    t = np.linspace(t0, t0 + 4.0, 50)
    # p(rate (t - t0)) = the same coefficients at omega * rate, phase 0 at t0
    k = np.arange(1, p.n_harmonics + 1)[:, None]
    ph = p.omega * rate * k * t0
    a = p.a * np.cos(ph) - p.b * np.sin(ph)
    b = p.a * np.sin(ph) + p.b * np.cos(ph)
    plain = FourierPrimitive(p.omega * rate, p.a0, a, b, t0=t0, duration=4.0)
    got, want = WarpedTrajectory(p, w).derivatives(t, ORDER), plain.derivatives(t, ORDER)
    for j in range(ORDER + 1):
        np.testing.assert_allclose(got[j], want[j], rtol=0, atol=RTOL_LINEAR * np.max(np.abs(want[j])))
    assert WarpedTrajectory(p, w).time_scale == pytest.approx(plain.time_scale)


def test_the_checker_certifies_the_warped_path_like_the_plain_one():
    p, rate = q.circle(0.5, 3.0), 1.4
    w = PolynomialWarp([0.0, rate], 0.0, 2 * math.pi / (3.0 * rate))
    warped = WarpedTrajectory(p, w)
    assert isinstance(warped, Trajectory) and isinstance(WarpedYaw(ConstantYaw(0.0), w), Yaw)
    turning = (FourierYaw(3.0, 0.0, [0.2], [0.1]), FourierYaw(3.0 * rate, 0.0, [0.2], [0.1]))
    for yaw_base, yaw_plain in ((ConstantYaw(0.3), ConstantYaw(0.3)), turning):
        a = q.check(warped, "fma2011", WarpedYaw(yaw_base, w))
        b = q.check(q.circle(0.5, 3.0 * rate), "fma2011", yaw_plain)
        assert a.margin == pytest.approx(b.margin, abs=ATOL_MARGIN)
        assert a.feasible == b.feasible


def test_the_checker_sees_the_tempo_change():
    # side-to-side at a rising tempo: the thrust peak follows A (W phi')^2 and A W phi'' (eq. 17);
    # brute force on a fine grid of the closed form is the oracle of the certified thrust margin
    A, W = 1.0, 3.2
    w = PolynomialWarp([0.0, 1.0, 0.08], 0.0, 2.0)
    report = q.check(WarpedTrajectory(q.side_to_side(A, W), w), "fma2011")
    t = np.linspace(0, 2.0, 400001)
    phi, r, acc = w.derivatives(t, 2)
    xdd = -A * W**2 * r**2 * np.cos(W * phi) - A * W * acc * np.sin(W * phi)
    thrust = np.hypot(xdd, 9.81)
    top = next(b for b in report.bounds if b.quantity == "thrust" and b.bound == "max")
    assert top.value == pytest.approx(thrust.max(), rel=1e-9)
    # faster than the plain primitive ever goes: the warp's own peak is above the unwarped one
    assert thrust.max() > math.hypot(A * W**2, 9.81)


def test_warp_must_increase():
    with pytest.raises(InvalidInput, match="increasing"):
        PolynomialWarp([0.0, 1.0, -0.5], 0.0, 2.0)  # rate 1 - t: zero at t = 1
    with pytest.raises(InvalidInput, match="increasing"):
        PolynomialWarp([0.0, -1.0], 0.0, 1.0)
    with pytest.raises(InvalidInput, match="constant and a rate"):
        PolynomialWarp([1.0], 0.0, 1.0)
    lo, hi = PolynomialWarp([0.0, 1.0, -0.2], 0.0, 2.0).rate_range
    assert (lo, hi) == pytest.approx((0.2, 1.0))


def test_warp_through_points_is_exact_at_the_ends_and_recovers_a_quadratic():
    t = np.array([0.5, 1.0, 1.6, 2.1, 2.7, 3.2])
    truth = np.polynomial.Polynomial([0.0, 0.9, 0.07])  # in tau = t - 0.5
    y = truth(t - 0.5)
    w = PolynomialWarp.through(t, y, 2)
    np.testing.assert_allclose(w(t), y, atol=1e-12)
    w1 = PolynomialWarp.through(t, y, 1)
    assert w1(t[0])[0] == pytest.approx(y[0], abs=1e-12) and w1(t[-1])[0] == pytest.approx(y[-1], abs=1e-12)
    with pytest.raises(InvalidInput, match="degree"):
        PolynomialWarp.through(t, y, 6)


def test_compose_handles_scalars_like_vectors():
    w = _ramp_warp()
    yaw = FourierYaw(2.0, 0.1, [0.3, 0.05], [0.0, 0.2])
    t = np.linspace(1.0, 4.0, 9)
    scalar = WarpedYaw(yaw, w).derivatives(t, 5)
    inner = w.derivatives(t, 5)
    vector = compose_derivatives(np.repeat(yaw.derivatives(inner[0], 5)[:, :, None], 3, axis=2), inner)
    np.testing.assert_allclose(scalar, vector[:, :, 1], rtol=0, atol=1e-12)
