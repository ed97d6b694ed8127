"""Every problem file quadopt writes loads again, with the same numbers (issue 12).

``quadopt repair -o`` wrote a title with a carriage return raw, so its own output was not valid
TOML. Property: for any primitive, vehicle, yaw, title, description and comment,
``loads_problem(problem_to_toml(...))`` gives back exactly what was written.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import quadopt as q
from quadopt.problem import loads_problem, problem_to_toml
from quadopt.trajectories.fourier import COEFFICIENT_MAX, OMEGA_RANGE

#: The writer leaves out a duration within this of one period (the reader then takes the period).
RTOL_DURATION = 1e-15

coef = st.floats(-COEFFICIENT_MAX, COEFFICIENT_MAX, allow_nan=False, allow_infinity=False)
omegas = st.floats(OMEGA_RANGE[0], OMEGA_RANGE[1], allow_nan=False)
text = st.text(max_size=40)  # any code points: quotes, backslashes, control characters, CR, ...


@st.composite
def primitives(draw):
    n = draw(st.integers(0, 4))
    rows = st.lists(st.lists(coef, min_size=3, max_size=3), min_size=n, max_size=n)
    p = q.FourierPrimitive(draw(omegas), draw(st.lists(coef, min_size=3, max_size=3)), draw(rows) or
                           np.zeros((0, 3)), draw(rows) or np.zeros((0, 3)))
    if draw(st.booleans()):
        p = p.with_interval(draw(st.floats(-1e6, 1e6)), draw(st.floats(1e-3, 1e4)))
    return p


@st.composite
def vehicles(draw):
    if draw(st.booleans()):
        return q.Vehicle.preset(draw(st.sampled_from(["fma2011", "fma2011_k_inf", "crazyflie2"])))
    pos = st.floats(1e-4, 1e2)  # within every field's range (quadopt.physics.vehicle.RANGES)
    return q.Vehicle(mass=draw(pos), arm_length=draw(pos),
                     inertia=draw(st.lists(pos, min_size=3, max_size=3)),
                     k=draw(st.one_of(pos, st.just(math.inf))), f_min=draw(st.floats(0.0, 2.4)),
                     f_max=draw(st.floats(2.5, 1e3)), configuration=draw(st.sampled_from(["plus", "x"])),
                     name=draw(text))


yaws = st.one_of(st.floats(-1e6, 1e6), st.builds(
    lambda w, a0, a, b: q.FourierYaw(w, a0, a, b[: len(a)] + [0.0] * (len(a) - len(b))),
    omegas, st.floats(-1e6, 1e6), st.lists(st.floats(-1e6, 1e6), max_size=3),
    st.lists(st.floats(-1e6, 1e6), max_size=3)))


def _same_primitive(p, r):
    assert r.omega == p.omega and r.t0 == p.t0
    assert np.array_equal(r.a0, p.a0) and np.array_equal(r.a, p.a) and np.array_equal(r.b, p.b)
    assert math.isclose(r.duration, p.duration, rel_tol=RTOL_DURATION, abs_tol=0.0)


@settings(max_examples=150, deadline=None)
@given(primitives(), vehicles(), yaws, text, text, text, st.sampled_from(["check", "repair"]))
def test_every_written_problem_loads_again(prim, vehicle, yaw, title, description, comment, task):
    options = {"fixed": ["omega"], "margin": 0.0} if task == "repair" else None
    written = problem_to_toml(prim, vehicle, yaw, task=task, title=title, description=description,
                              options=options, comment=comment)
    back = loads_problem(written)
    assert back.task == task and back.title == title and back.description == description
    _same_primitive(prim, back.primitive)
    for f in ("mass", "arm_length", "k", "f_min", "f_max", "configuration"):
        assert getattr(back.vehicle, f) == getattr(vehicle, f), f
    assert np.array_equal(back.vehicle.inertia, vehicle.inertia)
    assert back.vehicle.name == vehicle.name
    if isinstance(yaw, q.FourierYaw):
        assert back.yaw.omega == yaw.omega and back.yaw.a0 == yaw.a0
        assert np.array_equal(back.yaw.a, yaw.a) and np.array_equal(back.yaw.b, yaw.b)
    else:
        assert back.yaw == yaw


def test_the_carriage_return_title_of_the_review():
    written = problem_to_toml(q.figure1(), q.Vehicle.preset("fma2011"), title="fig 1\r(repaired)",
                              comment="from a\rb.toml\x00")
    assert loads_problem(written).title == "fig 1\r(repaired)"
