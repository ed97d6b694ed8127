"""The declared contracts of the lowest layer: every quadopt path is a Trajectory, every yaw a Yaw,
and the one registry of named primitives serves the Python API, the library and problem files."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadopt as q
from quadopt.problem import loads_problem, parse_primitive
from quadopt.shows import Choreography, Segment, ShowItemKind, library
from quadopt.trajectories import (
    BUILDERS,
    ConstantYaw,
    FourierYaw,
    PiecewiseTrajectory,
    PolynomialYaw,
    Trajectory,
    Yaw,
    transition,
    yaw_transition,
)

FMA = q.Vehicle.preset("fma2011")


def _show() -> Choreography:
    sway = Segment(q.side_to_side(0.3, 1.0), beats_per_period=4, periods=1, name="sway")
    turn = Segment(q.circle(0.3, 1.0), beats_per_period=4, periods=1, yaw=FourierYaw(1.0, 0.2, [0.1], [0.0]))
    return Choreography((sway, turn), bpm=120, transition_beats=2)


def test_every_path_is_a_trajectory_with_pieces_and_flat_derivatives():
    show = _show()
    paths = [q.figure1(), transition(np.zeros((5, 3)), np.ones((5, 3)), 0.0, 2.0), show.trajectory()]
    for p in paths:
        assert isinstance(p, Trajectory)
        t = np.linspace(p.t0, p.t0 + p.duration, 7)
        d = p.derivatives(t, 4)
        flat = p.derivatives_flat(t, 2, 4)  # the compiled kernel's layout: orders side by side
        np.testing.assert_array_equal(flat, d[2:].transpose(1, 0, 2).reshape(t.size, -1))
    smooth = q.figure1()
    assert smooth.pieces() == (smooth,)  # a smooth path is its own single piece
    pieces = show.trajectory().pieces()
    assert len(pieces) == 3 and all(isinstance(p, Trajectory) for p in pieces)


def test_every_yaw_declares_whether_it_is_constant():
    show = _show()
    assert ConstantYaw(0.4).constant == 0.4
    assert FourierYaw(1.0, 0.2, [0.1], [0.0]).constant is None
    assert yaw_transition([0.0, 1.0], [1.0, 0.0], 0.0, 1.0).constant is None
    for y in (ConstantYaw(0.4), FourierYaw(1.0), PolynomialYaw([0.1, 0.2], 0.0, 1.0), show.yaw_trajectory()):
        assert isinstance(y, Yaw)
        assert y.time_scale_between(0.0, 1.0) >= min(y.time_scale, math.inf)
    with pytest.raises(q.InvalidInput, match="PiecewiseTrajectory.pieces"):
        PiecewiseTrajectory(("not a path",))


def test_show_item_kinds_are_an_enum_that_compares_as_strings():
    kinds = [it.kind for it in _show().items()]
    assert kinds == [ShowItemKind.SEGMENT, ShowItemKind.TRANSITION, ShowItemKind.SEGMENT]
    assert kinds[1] == "transition" and isinstance(kinds[0], ShowItemKind)


def test_one_registry_for_the_api_the_library_and_problem_files():
    assert q.figure1 is library.figure1 is BUILDERS["figure1"].function
    assert q.side_to_side is library.side_to_side and q.circle is library.circle and q.hover is library.hover
    assert set(library.LIBRARY) == {n for n, b in BUILDERS.items() if b.size is not None}
    # builder = and library = are one key for one registry, in [primitive] as in [show]
    for name, params in (("figure_eight", {"size": 0.4}), ("circle", {"radius": 0.5}),
                         ("figure1", {"scale": 0.5})):
        a = parse_primitive({"builder": name, "omega": 2.0, **params}, "f.toml")
        b = parse_primitive({"library": name, "omega": 2.0, **params}, "f.toml")
        c = library.build(name, omega=2.0, **params)
        for p in (a, b):
            np.testing.assert_array_equal(p.a, c.a)
            np.testing.assert_array_equal(p.b, c.b)
            np.testing.assert_array_equal(p.a0, c.a0)
            assert p.omega == c.omega
    with pytest.raises(q.ProblemFileError, match="primitive.library: give builder or library"):
        parse_primitive({"builder": "circle", "library": "circle", "radius": 1, "omega": 1}, "f.toml")


def test_show_segments_take_builder_as_library():
    text = """task = "show"
vehicle = "fma2011"
[show]
bpm = 120
transition_beats = 2
[[show.segments]]
beats_per_period = 4
beats = 4
[show.segments.primitive]
builder = "circle"
radius = 0.4
centre = [0, 0, 2]
"""
    show = loads_problem(text).show
    p = show.segments[0].local_primitive(show.bpm)
    np.testing.assert_allclose(p.a[0], [0.4, 0, 0])
    np.testing.assert_allclose(p.b[0], [0, 0.4, 0])
    assert p.omega == pytest.approx(math.pi)
