"""Fourier primitives, eq. (2), and the Fourier yaw: derivatives, Parseval, shaping, builders.

References used here, each independent of the code under test:
- the closed form of eq. (2) differentiated through complex exponentials,
  ``d^r/dt^r Re[(a_k - i b_k) e^{i k W t}] = Re[(a_k - i b_k) (i k W)^r e^{i k W t}]``;
- central finite differences of the next lower derivative;
- Parseval's identity for a trigonometric polynomial, evaluated with a uniform rule that is exact
  for trigonometric polynomials of degree below its number of points.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import quadopt
from quadopt import FourierPrimitive, FourierYaw, circle, figure1, hover, side_to_side
from quadopt.trajectories.fourier import fourier_basis

# -- tolerances --------------------------------------------------------------------------------
#: Closed form vs code: both are sums of at most ~10 products of O(scale) numbers; the only error
#: is rounding (a few ulp of the scale of the derivative, which grows like (N W)^r).
RTOL_CLOSED_FORM = 1e-12
#: Central difference with step h = FD_STEP / (N W): truncation error ~ (hNW)^2 / 6 = 1.7e-9 of
#: the next derivative's scale, rounding ~ 1e-16 / (hNW) = 1e-12 of it. 1e-7 leaves ample room.
FD_STEP = 1e-4
RTOL_FINITE_DIFFERENCE = 1e-7
#: Rounding of the two differenced values, a few ulp of their size (then divided by the step).
FD_ROUNDING = 8 * np.finfo(float).eps
#: Parseval with an exact quadrature rule: rounding only.
RTOL_PARSEVAL = 1e-12
#: Identities that hold to rounding (scaling, time rescaling).
RTOL_EXACT = 1e-12

MAX_ORDER = 6

# -- strategies --------------------------------------------------------------------------------
# subnormal coefficients only test the arithmetic of denormals, not the primitive
coef = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False, allow_subnormal=False).map(
    lambda x: 0.0 if abs(x) < 1e-100 else x)  # and near-underflow ones, whose differences underflow
omegas = st.floats(0.2, 6.0)


@st.composite
def primitives(draw, max_harmonics: int = 4) -> FourierPrimitive:
    n = draw(st.integers(0, max_harmonics))
    a = np.array(draw(st.lists(st.lists(coef, min_size=3, max_size=3), min_size=n, max_size=n)),
                 dtype=float).reshape(n, 3)
    b = np.array(draw(st.lists(st.lists(coef, min_size=3, max_size=3), min_size=n, max_size=n)),
                 dtype=float).reshape(n, 3)
    a0 = draw(st.lists(coef, min_size=3, max_size=3))
    return FourierPrimitive(draw(omegas), a0, a, b, t0=draw(st.floats(-5.0, 5.0)))


@st.composite
def yaws(draw, max_harmonics: int = 3) -> FourierYaw:
    n = draw(st.integers(0, max_harmonics))
    a = draw(st.lists(coef, min_size=n, max_size=n))
    b = draw(st.lists(coef, min_size=n, max_size=n))
    return FourierYaw(draw(omegas), draw(coef), np.array(a, dtype=float), np.array(b, dtype=float))


times = st.lists(st.floats(-20.0, 20.0), min_size=1, max_size=8).map(np.array)


# -- independent references --------------------------------------------------------------------
def closed_form(omega, a0, a, b, t, order):
    """r-th derivative of eq. (2) via complex exponentials; works for (N, 3) or (N,) coefficients."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    k = np.arange(1, a.shape[0] + 1)
    phasor = (1j * k * omega) ** order * np.exp(1j * np.outer(t, k * omega))  # (T, N)
    out = np.real(phasor @ (a - 1j * b))
    if order == 0:
        out = out + np.asarray(a0, dtype=float)
    return out


def derivative_scale(omega, a, b, order):
    """sum_k (k W)^r (|a_k| + |b_k|): a bound on |d^r s / dt^r| (per component, taken as max)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape[0] == 0:
        return 0.0
    k = np.arange(1, a.shape[0] + 1)
    per_k = np.abs(a).reshape(len(k), -1).sum(axis=1) + np.abs(b).reshape(len(k), -1).sum(axis=1)
    return float(np.sum((k * omega) ** order * per_k))


# -- derivatives -------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(primitives(), times)
def test_derivatives_match_closed_form(p, t):
    d = p.derivatives(t, MAX_ORDER)
    assert d.shape == (MAX_ORDER + 1, t.size, 3)
    for r in range(MAX_ORDER + 1):
        ref = closed_form(p.omega, p.a0, p.a, p.b, t, r)
        scale = derivative_scale(p.omega, p.a, p.b, r) + (np.max(np.abs(p.a0)) if r == 0 else 0.0)
        np.testing.assert_allclose(d[r], ref, rtol=0, atol=RTOL_CLOSED_FORM * max(scale, 1.0))
        # derivative(t, r) is the same row
        np.testing.assert_array_equal(p.derivative(t, r), d[r])


@settings(max_examples=60, deadline=None)
@given(primitives(), times)
def test_derivatives_match_finite_differences(p, t):
    if p.n_harmonics == 0:
        d = p.derivatives(t, MAX_ORDER)
        assert np.all(d[1:] == 0.0)
        np.testing.assert_array_equal(d[0], np.broadcast_to(p.a0, d[0].shape))
        return
    h = FD_STEP / (p.n_harmonics * p.omega)
    up, down = p.derivatives(t + h, MAX_ORDER), p.derivatives(t - h, MAX_ORDER)
    d = p.derivatives(t, MAX_ORDER)
    for r in range(MAX_ORDER):
        fd = (up[r] - down[r]) / (2 * h)
        scale = derivative_scale(p.omega, p.a, p.b, r + 1)
        # rounding of the differenced values (which include a0 for r = 0), divided by the step
        size = derivative_scale(p.omega, p.a, p.b, r) + (float(np.max(np.abs(p.a0))) if r == 0 else 0)
        rounding = FD_ROUNDING * size / h
        np.testing.assert_allclose(d[r + 1], fd, rtol=0,
                                   atol=RTOL_FINITE_DIFFERENCE * scale + rounding)


@settings(max_examples=60, deadline=None)
@given(yaws(), times)
def test_yaw_derivatives_match_closed_form_and_finite_differences(y, t):
    d = y.derivatives(t, MAX_ORDER)
    assert d.shape == (MAX_ORDER + 1, t.size)
    for r in range(MAX_ORDER + 1):
        ref = closed_form(y.omega, y.a0, y.a, y.b, t, r)
        scale = derivative_scale(y.omega, y.a, y.b, r) + (abs(y.a0) if r == 0 else 0.0)
        np.testing.assert_allclose(d[r], ref, rtol=0, atol=RTOL_CLOSED_FORM * max(scale, 1.0))
    if y.a.size:
        h = FD_STEP / (y.a.size * y.omega)
        up, down = y.derivatives(t + h, MAX_ORDER), y.derivatives(t - h, MAX_ORDER)
        for r in range(MAX_ORDER):
            scale = derivative_scale(y.omega, y.a, y.b, r + 1)
            size = derivative_scale(y.omega, y.a, y.b, r) + (abs(y.a0) if r == 0 else 0.0)
            np.testing.assert_allclose(d[r + 1], (up[r] - down[r]) / (2 * h), rtol=0,
                                       atol=RTOL_FINITE_DIFFERENCE * scale + FD_ROUNDING * size / h)
    else:
        assert np.all(d[0] == y.a0) and np.all(d[1:] == 0.0)


@settings(max_examples=40, deadline=None)
@given(primitives(), times, st.integers(0, MAX_ORDER))
def test_fourier_basis_is_the_linear_coefficient_map(p, t, r):
    """time derivative of order r = omega**r * fourier_basis(omega t, N, r) @ vstack([a, b])."""
    basis = fourier_basis(p.omega * t, p.n_harmonics, r)
    assert basis.shape == (t.size, 2 * p.n_harmonics)
    lin = p.omega**r * basis @ np.vstack([p.a, p.b])
    if r == 0:
        lin = lin + p.a0
    scale = derivative_scale(p.omega, p.a, p.b, r) + (np.max(np.abs(p.a0)) if r == 0 else 0.0)
    np.testing.assert_allclose(p.derivative(t, r), lin, rtol=0,
                               atol=RTOL_CLOSED_FORM * max(scale, 1.0))


def test_derivative_of_scalar_time_is_a_vector():
    p = figure1()
    assert p.derivative(1.3, 2).shape == (3,)
    assert p.derivative([1.3], 2).shape == (1, 3)
    np.testing.assert_array_equal(p.position(0.0), p.derivative(0.0, 0))


# -- Parseval ----------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(primitives(), st.integers(0, 3))
def test_parseval_mean_square_over_a_period(p, r):
    """mean over a period of |d^r s_j|^2 = [r == 0] a0_j^2 + sum_k (k W)^{2r} (a_kj^2 + b_kj^2) / 2."""
    # M uniform points integrate trigonometric polynomials of degree < M exactly; |s|^2 has degree 2N.
    m = 2 * p.n_harmonics + 3
    t = p.t0 + p.period * np.arange(m) / m
    mean_sq = np.mean(p.derivative(t, r) ** 2, axis=0)
    k = np.arange(1, p.n_harmonics + 1)[:, None]
    ref = np.sum((k * p.omega) ** (2 * r) * (p.a**2 + p.b**2), axis=0) / 2
    if r == 0:
        ref = ref + p.a0**2
    scale = derivative_scale(p.omega, p.a, p.b, r) ** 2 + (np.sum(p.a0**2) if r == 0 else 0.0)
    np.testing.assert_allclose(mean_sq, ref, rtol=0, atol=RTOL_PARSEVAL * max(scale, 1.0))


def test_parseval_with_dense_trapezoid_on_figure1():
    """The same identity by a plain dense rule (independent of the choice of points above)."""
    p = figure1()
    t = np.linspace(0, p.period, 20001)[:-1]
    mean_sq = np.mean(p.position(t) ** 2, axis=0)
    # x = cos(2Wt): 1/2; y = sin(3Wt): 1/2; z = 3 + cos(Wt): 9 + 1/2
    np.testing.assert_allclose(mean_sq, [0.5, 0.5, 9.5], rtol=RTOL_PARSEVAL)


# -- shaping -----------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(primitives(), st.floats(-3.0, 3.0), times)
def test_scaled_multiplies_the_oscillation_and_keeps_the_centre(p, amp, t):
    q = p.scaled(amp)
    np.testing.assert_array_equal(q.a0, p.a0)
    np.testing.assert_allclose(q.a, amp * p.a, rtol=RTOL_EXACT, atol=0)
    np.testing.assert_allclose(q.b, amp * p.b, rtol=RTOL_EXACT, atol=0)
    assert (q.omega, q.t0, q.duration) == (p.omega, p.t0, p.duration)
    for r in range(4):
        ref = amp * (p.derivative(t, r) - (p.a0 if r == 0 else 0.0)) + (p.a0 if r == 0 else 0.0)
        scale = derivative_scale(p.omega, p.a, p.b, r) * max(abs(amp), 1.0) + float(np.max(np.abs(p.a0)))
        np.testing.assert_allclose(q.derivative(t, r), ref, rtol=0, atol=RTOL_EXACT * max(scale, 1.0))


@settings(max_examples=40, deadline=None)
@given(primitives(), st.floats(0.2, 6.0), times)
def test_with_omega_rescales_time(p, w2, t):
    """s_new(t) = s(t W2 / W): derivatives scale by (W2 / W)^r, the number of periods is kept."""
    q = p.with_omega(w2)
    assert q.omega == w2
    np.testing.assert_array_equal(q.a, p.a)
    np.testing.assert_array_equal(q.b, p.b)
    np.testing.assert_array_equal(q.a0, p.a0)
    assert q.duration / q.period == pytest.approx(p.duration / p.period, rel=RTOL_EXACT)
    assert q.t0 == p.t0
    ratio = w2 / p.omega
    for r in range(4):
        ref = ratio**r * p.derivative(t * ratio, r)
        scale = derivative_scale(w2, p.a, p.b, r) + (float(np.max(np.abs(p.a0))) if r == 0 else 0.0)
        # the phase W2 t is computed two ways; its rounding is ~ulp(W2 t) times the derivative scale
        atol = 1e3 * RTOL_EXACT * max(scale, 1.0) * (1.0 + float(np.max(np.abs(t))) * w2)
        np.testing.assert_allclose(q.derivative(t, r), ref, rtol=0, atol=atol)
    kept = p.with_omega(w2, keep_periods=False)
    assert kept.duration == p.duration


def test_default_duration_is_one_period_and_time_scale_is_top_harmonic():
    p = FourierPrimitive(2.0, [0, 0, 1], [[1, 0, 0], [0, 0, 0], [0, 0, 0]],
                         [[0, 0, 0], [0, 0.5, 0], [0, 0, 0]])
    assert p.duration == pytest.approx(math.pi, rel=RTOL_EXACT)
    assert p.period == pytest.approx(math.pi, rel=RTOL_EXACT)
    assert p.n_harmonics == 3
    # harmonic 3 is all zero: the highest present is 2
    assert p.time_scale == pytest.approx(math.pi / 2, rel=RTOL_EXACT)
    assert p.breakpoints == ()
    assert p.t_end == pytest.approx(p.t0 + p.duration)
    q = FourierPrimitive(2.0, [0, 0, 1], [[1, 0, 0]], [[0, 0, 0]], t0=1.5, duration=7.0)
    assert (q.t0, q.duration, q.t_end) == (1.5, 7.0, 8.5)


# -- builders ----------------------------------------------------------------------------------
def test_side_to_side_is_eq_19():
    amp, w = 0.7, 5.0
    p = side_to_side(amp, w)
    assert p.n_harmonics == 1 and p.omega == w
    np.testing.assert_array_equal(p.a0, [0, 0, 0])
    np.testing.assert_array_equal(p.a, [[amp, 0, 0]])
    np.testing.assert_array_equal(p.b, [[0, 0, 0]])
    assert p.duration == pytest.approx(2 * math.pi / w, rel=RTOL_EXACT)
    t = np.linspace(0, p.period, 17)
    ref = np.column_stack([amp * np.cos(w * t), 0 * t, 0 * t])
    np.testing.assert_allclose(p.position(t), ref, rtol=0, atol=RTOL_EXACT)
    ref2 = np.column_stack([-amp * w**2 * np.cos(w * t), 0 * t, 0 * t])
    np.testing.assert_allclose(p.derivative(t, 2), ref2, rtol=0, atol=RTOL_EXACT * amp * w**2)


def test_circle_is_sec_V_B():
    amp, w = 0.5, 4.0
    p = circle(amp, w)
    np.testing.assert_array_equal(p.a, [[amp, 0, 0]])
    np.testing.assert_array_equal(p.b, [[0, amp, 0]])
    np.testing.assert_array_equal(p.a0, [0, 0, 0])
    t = np.linspace(0, p.period, 17)
    pos = p.position(t)
    np.testing.assert_allclose(pos, np.column_stack([amp * np.cos(w * t), amp * np.sin(w * t), 0 * t]),
                               rtol=0, atol=RTOL_EXACT)
    np.testing.assert_allclose(np.linalg.norm(pos, axis=1), amp, rtol=RTOL_EXACT)
    # centripetal acceleration A W^2 everywhere, pointing to the centre
    np.testing.assert_allclose(p.derivative(t, 2), -w**2 * pos, rtol=0, atol=RTOL_EXACT * amp * w**2)


def test_figure1_has_the_issue_coefficients():
    p = figure1()
    assert p.n_harmonics == 3
    assert p.period == pytest.approx(10.0, rel=RTOL_EXACT)
    assert p.duration == pytest.approx(10.0, rel=RTOL_EXACT)
    assert p.omega == pytest.approx(2 * math.pi / 10, rel=RTOL_EXACT)
    np.testing.assert_array_equal(p.a0, [0, 0, 3])
    np.testing.assert_array_equal(p.a, [[0, 0, 1], [1, 0, 0], [0, 0, 0]])
    np.testing.assert_array_equal(p.b, [[0, 0, 0], [0, 0, 0], [0, 1, 0]])
    w = p.omega
    t = np.linspace(0, 10, 23)
    ref = np.column_stack([np.cos(2 * w * t), np.sin(3 * w * t), 3 + np.cos(w * t)])
    np.testing.assert_allclose(p.position(t), ref, rtol=0, atol=RTOL_EXACT * 4)


def test_hover_has_no_harmonics():
    p = hover((1.0, -2.0, 3.0), duration=4.0)
    assert p.n_harmonics == 0 and p.a.shape == (0, 3) and p.b.shape == (0, 3)
    assert p.duration == 4.0
    d = p.derivatives(np.linspace(0, 4, 9), MAX_ORDER)
    np.testing.assert_array_equal(d[0], np.tile([1.0, -2.0, 3.0], (9, 1)))
    assert np.all(d[1:] == 0.0)
    # N = 0 straight from the constructor, with empty lists
    q = FourierPrimitive(1.0, [0, 0, 0], [], [])
    assert q.n_harmonics == 0
    assert np.all(q.derivatives([0.0, 1.0], 4)[1:] == 0.0)


# -- frozen and copied -------------------------------------------------------------------------
def test_primitive_is_frozen_and_its_arrays_read_only():
    p = figure1()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.omega = 1.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.a = np.zeros((3, 3))  # type: ignore[misc]
    for arr in (p.a0, p.a, p.b):
        with pytest.raises(ValueError):
            arr[0] = 99.0


def test_primitive_does_not_alias_the_callers_arrays():
    a = np.array([[1.0, 0.0, 0.0]])
    b = np.zeros((1, 3))
    a0 = np.zeros(3)
    p = FourierPrimitive(1.0, a0, a, b)
    a[0, 0] = 5.0
    b[0, 1] = 5.0
    a0[2] = 5.0
    np.testing.assert_array_equal(p.a, [[1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(p.b, [[0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(p.a0, [0.0, 0.0, 0.0])
    assert a.flags.writeable  # the caller's array is untouched


def test_yaw_is_frozen():
    y = FourierYaw(1.0, 0.2, np.array([0.1]), np.array([0.0]))
    with pytest.raises(dataclasses.FrozenInstanceError):
        y.a0 = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        y.a[0] = 1.0
    c = quadopt.ConstantYaw(0.3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.value = 1.0  # type: ignore[misc]
    d = c.derivatives(np.array([0.0, 1.0]), 3)
    np.testing.assert_array_equal(d, [[0.3, 0.3], [0, 0], [0, 0], [0, 0]])


def test_satisfies_the_trajectory_protocol():
    assert isinstance(figure1(), quadopt.Trajectory)


@pytest.mark.parametrize("scale", [1e308, 1.0, 5e-324])
def test_a_direction_of_any_finite_size_is_its_unit_vector(scale):
    """[1e308, 0, 0] overflowed the norm (found by the problem-file fuzz); subnormals underflow it."""
    p = side_to_side(0.5, 2.0, direction=(scale, 0.0, 0.0))
    np.testing.assert_array_equal(p.a[0], [0.5, 0.0, 0.0])
    c = side_to_side(0.5, 2.0, direction=(scale, scale, 0.0))
    np.testing.assert_allclose(c.a[0], [0.5 / np.sqrt(2)] * 2 + [0.0], rtol=1e-15)
