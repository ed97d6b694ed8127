"""The library of named primitives: geometry of each builder, closed-form feasibility, and the
cached feasible regions ("what may I do at 120 bpm?")."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import quadopt
from quadopt import Vehicle, check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import G
from quadopt.shows import library as lib

FMA = Vehicle.preset("fma2011")
#: Geometry of the builders (sums of sines and cosines at exact phases).
GEOM_ATOL = 1e-12
#: boundary.max_amplitude certifies to a relative 1e-6 or better of the true boundary; this is
#: the agreement we ask with the closed form of the vertical bounce.
BOUNDARY_RTOL = 1e-5
#: Just past a certified boundary the checker must say no.
PAST_BOUNDARY = 1e-3
#: Interpolating the cached region in log-log between grid tempos (a reading, not a certificate).
INTERP_RTOL = 0.05


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("QUADOPT_CACHE", str(tmp_path / "cache"))


def test_tempo_omega():
    assert lib.tempo_omega(120, 4) == pytest.approx(math.pi, rel=1e-15)
    assert lib.tempo_omega(90, 3) == pytest.approx(2 * math.pi * 1.5 / 3, rel=1e-15)
    with pytest.raises(InvalidInput, match="bpm"):
        lib.tempo_omega(0, 4)


def test_side_to_side_along_a_direction():
    p = lib.build("side_to_side", amplitude=0.5, omega=2.0, direction=(0, 3, 4), centre=(1, 1, 1))
    x = p.derivatives(np.array([0.0, p.period / 2]), 0)[0]
    assert np.allclose(x[0], [1, 1 + 0.3, 1 + 0.4], atol=GEOM_ATOL)
    assert np.allclose(x[1], [1, 1 - 0.3, 1 - 0.4], atol=GEOM_ATOL)


def test_circle_radius_speed_and_plane():
    normal = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    p = lib.build("circle", radius=0.7, omega=3.0, normal=normal, direction=(1, 0, 0), centre=(0, 0, 2))
    t = np.linspace(0, p.period, 50)
    d = p.derivatives(t, 1)
    rel = d[0] - [0, 0, 2]
    assert np.allclose(np.linalg.norm(rel, axis=1), 0.7, atol=GEOM_ATOL)
    assert np.allclose(rel @ normal, 0.0, atol=GEOM_ATOL)
    assert np.allclose(np.linalg.norm(d[1], axis=1), 0.7 * 3.0, atol=GEOM_ATOL)
    # turns positively about the normal
    assert np.all(np.cross(rel, d[1]) @ normal > 0)


def test_figure_eight_and_helix_extents():
    e = lib.build("figure_eight", size=1.0, omega=1.0)
    t = np.linspace(0, e.period, 2001)
    x = e.derivatives(t, 0)[0]
    assert np.ptp(x[:, 0]) == pytest.approx(2.0, abs=1e-6)
    assert np.ptp(x[:, 1]) == pytest.approx(1.0, abs=1e-6)
    h = lib.build("helix", radius=0.5, omega=1.0, height_ratio=0.8, turns=3, centre=(0, 0, 2))
    x = h.derivatives(np.linspace(0, h.period, 3001), 0)[0]
    assert np.allclose(np.hypot(x[:, 0], x[:, 1]), 0.5, atol=GEOM_ATOL)
    assert x[:, 2].min() == pytest.approx(2 - 0.2, abs=1e-9)
    assert x[:, 2].max() == pytest.approx(2 + 0.2, abs=1e-6)
    with pytest.raises(InvalidInput, match="turns"):
        lib.build("helix", radius=0.5, omega=1.0, turns=1.5)


def test_figure1_is_the_papers():
    p = lib.build("figure1", scale=1.0)
    q = quadopt.figure1()
    assert p.omega == pytest.approx(q.omega)
    assert np.allclose(p.a, q.a) and np.allclose(p.b, q.b) and np.allclose(p.a0, q.a0)


def test_unknown_names_and_parameters():
    with pytest.raises(InvalidInput, match="one of side_to_side"):
        lib.build("moonwalk", amplitude=1, omega=1)
    with pytest.raises(InvalidInput, match="radius"):
        lib.build("side_to_side", radius=1, omega=1)
    with pytest.raises(InvalidInput, match="direction"):
        lib.build("circle", radius=1, omega=1, direction=(0, 0, 1))  # parallel to the normal


def test_vertical_bounce_closed_form():
    # z = A cos W t: thrust f = g - A W^2 cos W t, no rotation, every rotor f / 4 (eqs. 7-13)
    a, w = 0.4, 4.0
    rep = check(lib.build("vertical_bounce", amplitude=a, omega=w), FMA)
    assert rep.bound("thrust", "max").value == pytest.approx(G + a * w**2, abs=1e-9)
    assert rep.bound("thrust", "min").value == pytest.approx(G - a * w**2, abs=1e-9)
    assert rep.bound("rotor 1", "max").value == pytest.approx((G + a * w**2) / 4, abs=1e-9)


def test_what_at_tempo_is_certified_and_matches_the_closed_form(monkeypatch):
    answers = {a.name: a for a in lib.what_at_tempo(FMA, 120, 4)}
    assert set(answers) == set(lib.LIBRARY)
    # the bounce: A W^2 <= min(g - 4 f_min, 4 f_max - g) (eq. 13), no rotor differences
    w = math.pi
    closed = min(G - FMA.thrust_min, FMA.thrust_max - G) / w**2
    assert answers["vertical_bounce"].max_size == pytest.approx(closed, rel=BOUNDARY_RTOL)
    for a in answers.values():
        assert a.omega == pytest.approx(w)
        assert check(a.primitive, FMA).feasible, a
        entry = lib.LIBRARY[a.name]
        bigger = entry.build(**{entry.size: a.max_size * (1 + PAST_BOUNDARY), "omega": w})
        assert not check(bigger, FMA).feasible, a
    # asked again: from the cache, without the optimiser
    import quadopt.optimisation as boundary

    def boom(*args, **kwargs):
        raise AssertionError("recomputed despite the cache")

    monkeypatch.setattr(boundary, "max_amplitude", boom)
    again = lib.what_at_tempo(FMA, 120, 4)
    assert [a.max_size for a in again] == [answers[n].max_size for n in lib.LIBRARY]


def test_feasible_region_is_cached_and_keyed_by_vehicle(monkeypatch, tmp_path):
    import quadopt.optimisation as boundary

    calls = []
    real = boundary.trace_boundary

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(boundary, "trace_boundary", counting)
    omegas = (2.0, 3.0, 4.5)
    r1 = lib.feasible_region("circle", FMA, omegas)
    r2 = lib.feasible_region("circle", FMA, omegas, centre=(5, 5, 5))  # centre: not in the key
    assert not r1.cached and r2.cached and len(calls) == 1
    assert np.array_equal(r1.motor_limit, r2.motor_limit)
    # the circle's thrust limit: A W^2 = sqrt(f_max^2 - g^2), eq. (32)
    assert np.allclose(r1.thrust_limit * np.array(omegas) ** 2,
                       math.sqrt(FMA.thrust_max**2 - G**2), rtol=BOUNDARY_RTOL)
    assert np.all(r1.motor_limit <= r1.thrust_limit)
    # another vehicle is another entry
    r3 = lib.feasible_region("circle", Vehicle.preset("fma2011_k_inf"), omegas)
    assert not r3.cached and len(calls) == 2
    assert np.all(r3.motor_limit >= r1.motor_limit * (1 - BOUNDARY_RTOL))  # Fig. 6 vs Fig. 5
    files = sorted((tmp_path / "cache").glob("region-circle-*.json"))
    assert len(files) == 2
    assert json.loads(files[0].read_text())["key"]["name"] == "circle"
    # a reading between grid tempos
    between = r1.max_size(3.5)
    assert min(r1.motor_limit[1:]) * (1 - INTERP_RTOL) <= between <= max(r1.motor_limit[1:])


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("QUADOPT_CACHE", str(tmp_path / "q"))
    assert lib.cache_dir() == tmp_path / "q"
    monkeypatch.delenv("QUADOPT_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert lib.cache_dir() == tmp_path / "xdg" / "quadopt"
