"""Certified separation between drones: crossings between samples, the closest approach against a
dense brute force, the downwash ellipsoid's shape, and the rigorous derivative bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadopt.errors import InvalidInput
from quadopt.shows._separation import (
    DOWNWASH_RADII,
    LOCATE_TOL,
    Track,
    certify_separation,
    derivative_bound,
)
from quadopt.trajectories.builders import circle
from quadopt.trajectories.fourier import FourierPrimitive
from quadopt.trajectories.piecewise import PolynomialPiece, hermite_piece

#: The brute force samples a million points: its minimum lies above the true one by at most
#: v_rel^2 dt^2 / (8 d) (a smooth minimum, sampled every dt); with v_rel ~ 3 m/s, dt ~ 4e-6 s and
#: d ~ 0.05 m that is ~1e-9 m, and the certified value must match it to this.
ATOL_BRUTE = 1e-7
#: Round-off on bounds and values of order one.
ROUNDOFF = 1e-12


def _brute(a, b, t0, t1, radii, n=1_000_001):
    t = np.linspace(t0, t1, n)
    d = a.derivatives(t, 0)[0] - b.derivatives(t, 0)[0]
    clear = np.linalg.norm(d / np.asarray(radii), axis=1)
    k = int(np.argmin(clear))
    return float(clear[k]), float(t[k]), float(np.linalg.norm(d[k]))


def _line(start, velocity, t0=0.0, duration=2.0):
    return PolynomialPiece(np.array([start, velocity], dtype=float), t0, duration)


def test_two_drones_crossing_between_samples_are_caught():
    # a and b cross the origin at t = 1 s, 3 cm apart, each at 3 m/s: sampled at 5 Hz (t = 0.1,
    # 0.3, ...) they are never closer than 0.40 m (t = 1.1 s), so a 0.3 m distance check passes
    a = _line([-3.0, 0.0, 1.0], [3.0, 0.0, 0.0])
    b = _line([0.03, -3.0, 1.0], [0.0, 3.0, 0.0])
    t = np.arange(0.1, 2.0, 0.2)
    sampled = np.min(np.linalg.norm(a.derivatives(t, 0)[0] - b.derivatives(t, 0)[0], axis=1))
    assert sampled > 0.3  # the sampled check misses it
    rep = certify_separation([Track("a", (a,)), Track("b", (b,))], 0.3)
    assert not rep.feasible and rep.certified
    (v,) = rep.violations
    # closed form: |d(t)|^2 = (3t - 3 - 0.03)^2 + (3 - 3t)^2, smallest at t = 1 + 0.005 s
    assert v.time == pytest.approx(1.005, abs=1e-9)
    assert v.distance == pytest.approx(0.03 / math.sqrt(2), abs=1e-9)
    assert v.margin == pytest.approx(0.03 / math.sqrt(2) - 0.3, abs=1e-9)
    assert v.names == ("a", "b")
    assert rep.closest == v


def test_closest_approach_of_curved_paths_equals_a_dense_brute_force():
    # a circle and a figure that sweeps through it off-centre: the minimum is interior and curved
    a = FourierPrimitive(2.0, [0, 0, 1.0], [[0.8, 0, 0]], [[0, 0.8, 0]], duration=6.0)
    b = FourierPrimitive(3.0, [0.5, 0.1, 1.1], [[0.0, 0.7, 0.05], [0.1, 0, 0]],
                         [[0.6, 0, 0], [0, 0.05, 0]], duration=6.0)
    for radii in (0.3, DOWNWASH_RADII):
        rep = certify_separation([Track("a", (a,)), Track("b", (b,))], radii)
        clear, t_star, dist = _brute(a, b, 0.0, 6.0, np.broadcast_to(radii, (3,)))
        assert rep.closest.clearance == pytest.approx(clear, abs=ATOL_BRUTE)
        assert rep.closest.clearance <= clear + ROUNDOFF  # a true value, never above the samples
        assert rep.lower_bound <= rep.closest.clearance + ROUNDOFF
        assert rep.closest.clearance - rep.lower_bound <= 10 * LOCATE_TOL
        assert rep.closest.time == pytest.approx(t_star, abs=1e-4)
        assert rep.closest.distance == pytest.approx(dist, abs=1e-5)


@settings(max_examples=6, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=12, max_size=12), st.floats(1.0, 4.0))
def test_closest_of_three_drones_equals_brute_force_over_all_pairs(c, omega):
    c = np.array(c).reshape(4, 3)
    prims = [FourierPrimitive(omega, c[0] + [0, 0, 2], [c[1]], [c[2]], duration=3.0),
             FourierPrimitive(omega * 1.5, c[3] + [0, 0, 2], [c[2][::-1]], [c[1][::-1]], duration=3.0),
             FourierPrimitive(omega, [0.5, 0.5, 2], [c[3]], [c[0]], duration=3.0)]
    tracks = [Track(f"d{i}", (p,)) for i, p in enumerate(prims)]
    rep = certify_separation(tracks, 0.25)
    t = np.linspace(0.0, 3.0, 100_001)
    pos = [p.derivatives(t, 0)[0] / 0.25 for p in prims]
    best = min(float(np.min(np.linalg.norm(pos[i] - pos[j], axis=1)))
               for i in range(3) for j in range(i + 1, 3))
    # 1e5 samples at relative speeds < 30 m/s over d >= ~0.01 m: within ~4e-5 of the true minimum
    assert rep.closest.clearance == pytest.approx(best, abs=1e-4)
    assert rep.closest.clearance <= best + ROUNDOFF
    assert rep.lower_bound <= rep.closest.clearance + ROUNDOFF
    assert rep.feasible == (best >= 1.0) or abs(best - 1.0) < 1e-4


def test_the_downwash_ellipsoid_is_taller_than_wide():
    # 0.25 m apart horizontally: clear of 0.12 m; 0.25 m apart vertically: inside 0.3 m
    h = _line([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    side = _line([0.25, 0.0, 1.0], [0.0, 0.0, 0.0])
    above = _line([0.0, 0.0, 1.25], [0.0, 0.0, 0.0])
    ok = certify_separation([Track("h", (h,)), Track("s", (side,))])
    bad = certify_separation([Track("h", (h,)), Track("a", (above,))])
    assert ok.feasible and ok.closest.clearance == pytest.approx(0.25 / 0.12)
    assert not bad.feasible and bad.closest.clearance == pytest.approx(0.25 / 0.3)
    assert bad.closest.margin == pytest.approx(0.25 - 0.3)


def test_a_drone_waits_at_its_ends_outside_its_own_interval():
    # b starts at t = 2 s where a has been parked since t = 1 s: they touch during a's wait
    a = _line([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.0, 1.0)  # ends at x = 1 at t = 1
    b = _line([1.0, 0.1, 1.0], [0.0, 1.0, 0.0], 2.0, 1.0)  # waits at (1, 0.1) until t = 2
    rep = certify_separation([Track("a", (a,)), Track("b", (b,))], 0.3)
    assert not rep.feasible
    assert rep.closest.distance == pytest.approx(0.1, abs=1e-9)
    assert 1.0 - 1e-9 <= rep.closest.time <= 2.0 + 1e-9


def test_many_drones_in_a_grid_screen_most_pairs_and_find_the_nearest_neighbours():
    # 36 drones on a 1 m grid flying the same circle: every neighbour pair stays exactly 1 m apart
    base = circle(0.4, 2.0)
    tracks = [Track(f"d{i}", (FourierPrimitive(2.0, base.a0 + [i % 6, i // 6, 1.5], base.a, base.b,
                                               duration=6.0),)) for i in range(36)]
    rep = certify_separation(tracks, 0.3)
    assert rep.feasible and rep.pairs == 36 * 35 // 2
    assert rep.closest.distance == pytest.approx(1.0, abs=1e-9)
    # only the neighbours and the diagonals (1.41 m) come within the closest approach seen (1 m) of
    # each other: 110 of 630 pairs
    assert rep.screened > 0.8


def test_derivative_bounds_hold_on_dense_samples():
    rng = np.random.default_rng(3)
    p = FourierPrimitive(2.5, [0, 0, 1], rng.normal(size=(3, 3)), rng.normal(size=(3, 3)))
    q = hermite_piece(rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), 1.0, 0.7)
    for piece in (p, q):
        t = np.linspace(piece.t0, piece.t0 + piece.duration, 20001)
        d = piece.derivatives(t, 4)
        for r in range(5):
            assert np.max(np.linalg.norm(d[r], axis=1)) <= derivative_bound(piece, r) * (1 + ROUNDOFF)


def test_bad_radii_and_unknown_pieces_are_rejected():
    a = Track("a", (_line([0, 0, 1], [0, 0, 0]),))
    with pytest.raises(InvalidInput, match="radii"):
        certify_separation([a, a], (0.1, -0.1, 0.3))
    with pytest.raises(InvalidInput, match="bound on its derivatives"):
        derivative_bound(object(), 2)


# -- issue 15: the lower bound is proven, every rounding included ------------------------------------
def _exact_poly(piece, t: float, order: int) -> list:
    """The r-th derivative of a polynomial piece at the double ``t``, in exact rational arithmetic."""
    from fractions import Fraction

    tau = Fraction(t) - Fraction(piece.t0)
    out = []
    for axis in range(3):
        total = Fraction(0)
        for j in range(order, piece.coefficients.shape[0]):
            total += Fraction(float(piece.coefficients[j, axis])) * math.perm(j, order) * tau ** (j - order)
        out.append(total)
    return out


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 1.0))
def test_the_value_error_bounds_hold_against_exact_arithmetic(seed, frac):
    from fractions import Fraction

    from quadopt.shows._separation import value_errors

    rng = np.random.default_rng(seed)
    # a degree-9 transition far out in time (a long show): tau = t - t0 rounds, Horner rounds
    piece = hermite_piece(rng.normal(size=(5, 3)) * 3, rng.normal(size=(5, 3)) * 3, 117.3, 1.9)
    t = piece.t0 + frac * piece.duration
    err = value_errors(piece)
    got = piece.derivatives(np.array([t]), 2)[:, 0]
    for r in range(3):
        exact = _exact_poly(piece, t, r)
        for axis in range(3):
            assert abs(Fraction(float(got[r, axis])) - exact[axis]) <= Fraction(float(err[r, axis]))


def test_a_near_touching_pair_is_proven_separated_and_its_bound_never_above_the_truth():
    # b hovers 1e-9 m outside a's 0.3 m sphere at a's nearest point on its circle (t = 0, x = 0.8)
    a = FourierPrimitive(2.0, [0, 0, 1.0], [[0.8, 0, 0]], [[0, 0.8, 0]], duration=6.0)
    b = _line([0.8 + 0.3 + 1e-9, 0.0, 1.0], [0.0, 0.0, 0.0], 0.0, 6.0)
    rep = certify_separation([Track("a", (a,)), Track("b", (b,))], 0.3)
    clear, t_star, _ = _brute(a, b, 0.0, 6.0, (0.3, 0.3, 0.3), n=2_000_001)
    exact = (0.3 + 1e-9) / 0.3  # at t = 0 and every period, where the circle comes closest
    assert clear == pytest.approx(exact, abs=1e-15)
    assert rep.feasible and rep.certified  # proven outside, by 3.3e-9 of the radius
    assert 1.0 <= rep.lower_bound <= exact
    assert rep.closest.clearance == pytest.approx(exact, abs=ROUNDOFF)
    # the same pair 1e-9 m inside: caught
    b_in = _line([0.8 + 0.3 - 1e-9, 0.0, 1.0], [0.0, 0.0, 0.0], 0.0, 6.0)
    bad = certify_separation([Track("a", (a,)), Track("b", (b_in,))], 0.3)
    assert not bad.feasible and bad.closest.clearance < 1.0


def test_the_grid_keeps_every_join():
    from quadopt.shows._separation import _grid

    # a join 1e-13 s from a uniform grid point: the point goes, the join stays
    join = 1.0 + 1e-13
    a = Track("a", (_line([0, 0, 1], [1, 0, 0], 0.0, join), _line([1, 0, 1], [0, 1, 0], join, 1.0)))
    b = Track("b", (_line([5, 0, 1], [0, 0, 0], 0.0, 2.0 + 1e-13),))
    t = _grid([a, b])
    assert set(a.joins.tolist()) <= set(t.tolist()) and set(b.joins.tolist()) <= set(t.tolist())
