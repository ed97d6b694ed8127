"""Feasibility boundaries and maps (issue 3): certified against the checker and the paper's closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadopt as q
from quadopt.errors import InvalidInput
from quadopt.optimisation._context import _Problem
from quadopt.optimisation._continuation import _Scaled
from quadopt.optimisation._screen import screen

#: The relative accuracy of every certified amplitude (the default of BoundarySettings).
RTOL_CERTIFY = q.BoundarySettings().rtol_certify

#: The issue's tolerance for boundary points against a brute-force bisection with the checker.
RTOL_BOUNDARY = 1e-4
#: Certification: the checker accepts A (1 - 1e-6) and rejects A (1 + 1e-4) (the issue's numbers).
RTOL_ACCEPT = 1e-6
RTOL_REJECT = 1e-4
#: Eq. (22)/(32) against the certified thrust limits: both are within RTOL_CERTIFY of the truth.
RTOL_EQ22 = 2 * RTOL_CERTIFY
#: Clarabel against IPOPT on the thrust limit: each is certified to RTOL_CERTIFY.
RTOL_SOLVERS = 2 * RTOL_CERTIFY
#: Bisection steps of the brute-force reference: 2^-40 of the bracket is far below RTOL_BOUNDARY.
BISECTION_STEPS = 40
#: PHYSICS.md: a boundary from 64 samples per period lies ~1.6 % above the true one (side-to-side,
#: Table I, 8 rad/s); we assert at least this much of it, so the test shows the certified answer
#: is below the naive one by a real margin and not by rounding.
MIN_SAMPLING_OVERESTIMATE = 0.01

EQ22 = math.sqrt(24.0**2 - q.G**2)  # sqrt(f_max^2 - g^2), m/s^2, Table I


@pytest.fixture(scope="module")
def fma():
    return q.Vehicle.preset("fma2011")


@pytest.fixture(scope="module")
def fma_k_inf():
    return q.Vehicle.preset("fma2011_k_inf")


def bisect_with_checker(shape, vehicle, limit="motors", yaw=0.0):
    """Brute force: bisection on the checker's verdict from A = 0 (feasible) up."""
    ok = (lambda r: r.feasible) if limit == "motors" else (lambda r: r.thrust_feasible)
    lo, hi = 0.0, 1e-3
    while ok(q.check(shape.scaled(hi), vehicle, yaw)):
        lo, hi = hi, 2 * hi
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if ok(q.check(shape.scaled(mid), vehicle, yaw)):
            lo = mid
        else:
            hi = mid
    return lo


def sampled_boundary(shape, vehicle, samples):
    """The naive answer: bisection on rotor forces at ``samples`` uniform times per period."""
    t = np.linspace(0.0, shape.period, samples, endpoint=False)

    def ok(a):
        f = q.nominal_inputs(shape.scaled(a), vehicle, t).motor_forces
        return bool(np.all(f >= vehicle.f_min) and np.all(f <= vehicle.f_max))

    lo, hi = 0.0, 10.0
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


CASES = {
    "side_to_side": (q.side_to_side(1.0, 8.0), "fma2011"),
    "circle": (q.circle(1.0, 8.0), "fma2011"),
    "circle_k_inf": (q.circle(1.0, 8.0), "fma2011_k_inf"),
    "figure1": (q.figure1(), "fma2011"),
    "figure1_fast": (q.figure1().with_omega(3.0), "fma2011"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_max_amplitude_matches_brute_force_bisection(name):
    shape, preset = CASES[name]
    v = q.Vehicle.preset(preset)
    a = q.max_amplitude(shape, v)
    ref = bisect_with_checker(shape, v)
    assert a == pytest.approx(ref, rel=RTOL_BOUNDARY)


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("limit", ["motors", "thrust"])
def test_max_amplitude_is_certified(name, limit):
    shape, preset = CASES[name]
    v = q.Vehicle.preset(preset)
    a = q.max_amplitude(shape, v, limit=limit)
    ok = (lambda r: r.feasible) if limit == "motors" else (lambda r: r.thrust_feasible)
    assert ok(q.check(shape.scaled(a * (1 - RTOL_ACCEPT)), v))
    assert ok(q.check(shape.scaled(a), v))
    assert not ok(q.check(shape.scaled(a * (1 + RTOL_REJECT)), v))


def test_omega_argument_replaces_the_shapes_omega(fma):
    a = q.max_amplitude(q.side_to_side(1.0, 1.0), fma, omega=8.0)
    assert a == pytest.approx(q.max_amplitude(q.side_to_side(1.0, 8.0), fma), rel=RTOL_ACCEPT)


def test_sampling_alone_overestimates_and_the_certified_answer_is_below(fma):
    # PHYSICS.md: side-to-side, Table I, 8 rad/s, 64 samples per period: ~1.6 % too high.
    shape = q.side_to_side(1.0, 8.0)
    certified = q.max_amplitude(shape, fma)
    naive = sampled_boundary(shape, fma, 64)
    assert naive / certified - 1 > MIN_SAMPLING_OVERESTIMATE
    assert not q.check(shape.scaled(0.5 * (certified + naive)), fma).feasible


@pytest.mark.parametrize("builder", [q.side_to_side, q.circle])
@pytest.mark.parametrize("omega", [2.0, 8.0, 15.0])
def test_thrust_limit_is_eq22_for_ipopt_and_clarabel(builder, omega, fma):
    shape = builder(1.0, omega)
    exact = EQ22 / omega**2  # eq. (22) side-to-side, eq. (32) circle
    ipopt = q.max_amplitude(shape, fma, limit="thrust")
    clarabel = q.thrust_limit_convex(shape, fma)
    assert ipopt == pytest.approx(exact, rel=RTOL_EQ22)
    assert clarabel == pytest.approx(exact, rel=RTOL_EQ22)
    assert clarabel == pytest.approx(ipopt, rel=RTOL_SOLVERS)
    assert ipopt <= exact and clarabel <= exact  # certified answers sit on the feasible side


#: A reserve for feedback that narrows Table I's band [0.17, 6.0] to [0.67, 5.5] m/s^2 per rotor.
THRUST_MARGIN = 0.5


@pytest.mark.parametrize("builder", [q.side_to_side, q.circle])
@pytest.mark.parametrize("omega", [2.0, 8.0])
def test_thrust_limit_convex_with_a_margin_is_eq22_of_the_narrowed_band(builder, omega, fma):
    # eq. (22)/(32) with the collective limit of the narrowed band, 4 (f_max - m) = 22 m/s^2
    shape = builder(1.0, omega)
    exact = math.sqrt((4 * (6.0 - THRUST_MARGIN)) ** 2 - q.G**2) / omega**2
    got = q.thrust_limit_convex(shape, fma, margin=THRUST_MARGIN)
    assert got == pytest.approx(exact, rel=RTOL_EQ22) and got <= exact
    assert got < EQ22 / omega**2 * (1 - 10 * RTOL_EQ22)  # the margin changed the answer
    # the same meaning as everywhere else: the narrowed vehicle, and max_amplitude's margin
    assert got == q.thrust_limit_convex(shape, fma.with_margin(THRUST_MARGIN))
    frac = THRUST_MARGIN / (fma.f_max - fma.f_min)
    assert q.thrust_limit_convex(shape, fma.with_margin(fraction=frac)) == pytest.approx(got, rel=RTOL_EQ22)
    assert got == pytest.approx(q.max_amplitude(shape, fma, limit="thrust", margin=THRUST_MARGIN),
                                rel=RTOL_SOLVERS)
    narrowed = fma.with_margin(THRUST_MARGIN)
    assert q.check(shape.scaled(got), narrowed).thrust_feasible
    assert not q.check(shape.scaled(got * (1 + RTOL_REJECT)), narrowed).thrust_feasible


def test_thrust_limit_convex_rejects_a_margin_that_leaves_no_hover(fma):
    with pytest.raises(q.InvalidInput, match="margin"):
        q.thrust_limit_convex(q.side_to_side(1.0, 2.0), fma, margin=3.5)


def test_trace_boundary_thrust_curve_and_points(fma):
    omegas = np.array([3.0, 6.0, 8.0, 12.0, 18.0])
    calls = []
    b = q.trace_boundary(q.side_to_side(1.0, 1.0), fma, omegas, progress=lambda d, n: calls.append((d, n)))
    assert isinstance(b, q.Boundary)
    np.testing.assert_allclose(b.thrust_limit, EQ22 / omegas**2, rtol=RTOL_EQ22)
    assert np.all(b.motor_limit <= b.thrust_limit)
    assert calls[-1] == (omegas.size, omegas.size)
    for w, a in zip(omegas, b.motor_limit, strict=True):
        assert a == pytest.approx(q.max_amplitude(q.side_to_side(1.0, w), fma), rel=RTOL_BOUNDARY)
        assert q.check(q.side_to_side(a, w), fma).feasible
        assert not q.check(q.side_to_side(a * (1 + RTOL_REJECT), w), fma).feasible


def test_trace_boundary_any_order_of_omegas_and_brute_force(fma_k_inf):
    omegas = np.array([10.0, 4.0, 7.0])
    b = q.trace_boundary(q.circle(1.0, 1.0), fma_k_inf, omegas)
    for w, a in zip(omegas, b.motor_limit, strict=True):
        assert a == pytest.approx(bisect_with_checker(q.circle(1.0, w), fma_k_inf), rel=RTOL_BOUNDARY)


#: Omegas of the continuation tests: steps like the benchmark's (0.09 rad/s) and a few jumps.
CONTINUATION_OMEGAS = np.concatenate([np.linspace(2.0, 5.0, 34), [8.0, 11.5, 16.0, 20.0]])


@pytest.mark.parametrize("name", ["side_to_side", "circle", "circle_k_inf"])
def test_trace_boundary_every_point_certified_and_the_nlp_only_starts_it(name, monkeypatch):
    # The continuation's corrector (Newton on the checker's margins) must give every point, not
    # the NLP fallback, and each point is accepted by the checker and rejected 1e-6 above it.
    shape, preset = CASES[name]
    v = q.Vehicle.preset(preset)
    motor_solves = []
    solve = _Problem.solve

    def counted(self, *args):
        if self.limit == "motors":
            motor_solves.append(args[0].omega)
        return solve(self, *args)

    monkeypatch.setattr(_Problem, "solve", counted)
    b = q.trace_boundary(shape, v, CONTINUATION_OMEGAS)
    assert set(motor_solves) == {CONTINUATION_OMEGAS[0]}
    for w, a in zip(CONTINUATION_OMEGAS, b.motor_limit, strict=True):
        s = shape.with_omega(float(w))
        assert q.check(s.scaled(a), v).feasible
        assert not q.check(s.scaled(a * (1 + RTOL_CERTIFY)), v).feasible


def test_trace_boundary_numpy_backend_agrees(monkeypatch, fma):
    # without the compiled evaluator the corrector reads the numpy jets: the same certified points
    omegas = np.array([6.0, 6.1, 6.2, 9.0])
    compiled = q.trace_boundary(q.circle(1.0, 1.0), fma, omegas).motor_limit
    monkeypatch.setenv("QUADOPT_BACKEND", "numpy")
    numpy = q.trace_boundary(q.circle(1.0, 1.0), fma, omegas).motor_limit
    np.testing.assert_allclose(numpy, compiled, rtol=2 * RTOL_CERTIFY)


def test_scaled_view_has_the_derivatives_of_the_scaled_primitive():
    shape = q.figure1()
    t = np.linspace(0.0, shape.period, 7)
    np.testing.assert_allclose(_Scaled(shape, 0.7).derivatives(t, 6), shape.scaled(0.7).derivatives(t, 6),
                               rtol=1e-14, atol=1e-12)


@pytest.mark.parametrize("name", ["circle", "figure1"])
def test_screen_compiled_and_numpy_backends_classify_alike(name, monkeypatch):
    shape, preset = CASES[name]
    pb = _Problem(q.Vehicle.preset(preset), 0.0, "motors")
    amps = np.linspace(0.0, 1.5 * q.max_amplitude(shape, preset), 40)
    compiled = screen(pb, shape, amps)
    monkeypatch.setenv("QUADOPT_BACKEND", "numpy")
    numpy = screen(pb, shape, amps)
    for c, n in zip(compiled, numpy, strict=True):
        np.testing.assert_array_equal(c, n)
    assert {-1, 1} <= set(compiled[1].tolist())  # both certain outcomes occur


def test_paper_ordering_of_figs_4_to_6(fma, fma_k_inf):
    # Sec. V-B: the circle's single-rotor boundary lies below side-to-side; k = inf raises it.
    omegas = np.array([5.0, 10.0, 15.0])
    s2s = q.trace_boundary(q.side_to_side(1.0, 1.0), fma, omegas).motor_limit
    circ = q.trace_boundary(q.circle(1.0, 1.0), fma, omegas).motor_limit
    circ_inf = q.trace_boundary(q.circle(1.0, 1.0), fma_k_inf, omegas).motor_limit
    assert np.all(circ < s2s)
    assert np.all(circ < circ_inf)


def checker_category(shape, vehicle, a, yaw=0.0):
    r = q.check(shape.scaled(a), vehicle, yaw)
    return 2 if not r.thrust_feasible else (0 if r.feasible else 1)


@pytest.mark.parametrize("name", ["side_to_side", "circle", "figure1"])
def test_map_agrees_with_the_checker_cell_by_cell(name):
    shape, preset = CASES[name]
    v = q.Vehicle.preset(preset)
    if name == "figure1":
        # the band between the rotor and thrust limits is narrow for this shape (5.50 vs 5.63 m at
        # its own omega): pack amplitudes there
        amps = np.array([0.0, 2.0, 4.0, 5.0, 5.3, 5.45, 5.55, 5.6, 5.7, 6.0, 8.0])
        omegas = np.array([0.55, 0.6, 2 * math.pi / 10, 0.65, 0.7, 1.0])
    else:
        amps = np.linspace(0.0, 0.8, 11)
        omegas = np.linspace(2.0, 14.0, 7)
    fmap = q.feasibility_map(shape, v, amps, omegas)
    assert fmap.shape == (amps.size, omegas.size) and fmap.dtype.kind == "i"
    ref = np.array([[checker_category(shape.with_omega(w), v, a) for w in omegas] for a in amps])
    np.testing.assert_array_equal(fmap, ref)
    assert set(np.unique(fmap)) == {0, 1, 2}


def test_map_near_the_boundary_agrees_with_the_checker(fma):
    # cells packed around the certified boundary, where sampled screening is unsure
    shape = q.side_to_side(1.0, 8.0)
    a = q.max_amplitude(shape, fma)
    amps = a * np.array([0.98, 0.999, 0.99999, 1.00001, 1.001, 1.01, 1.02])
    fmap = q.feasibility_map(shape, fma, amps, [8.0])
    np.testing.assert_array_equal(fmap[:, 0], [0, 0, 0, 1, 1, 1, 1])


def test_varying_yaw_is_certified(fma):
    yaw = q.FourierYaw(omega=4.0, a0=0.0, a=[0.3], b=[0.0])
    shape = q.circle(1.0, 4.0)
    a = q.max_amplitude(shape, fma, yaw=yaw)
    assert q.check(shape.scaled(a * (1 - RTOL_ACCEPT)), fma, yaw).feasible
    assert not q.check(shape.scaled(a * (1 + RTOL_REJECT)), fma, yaw).feasible
    assert a != pytest.approx(q.max_amplitude(shape, fma), rel=RTOL_REJECT)


def test_hover_shape_is_unbounded(fma):
    assert q.max_amplitude(q.hover(), fma) == math.inf
    assert q.thrust_limit_convex(q.hover(), fma) == math.inf


@pytest.mark.parametrize("kwargs, field", [
    ({"limit": "rotor"}, "limit"),
    ({"omega": -1.0}, "omega"),
    ({"omega": float("nan")}, "omega"),
])
def test_bad_input_raises_invalid_input(kwargs, field, fma):
    with pytest.raises(InvalidInput) as e:
        q.max_amplitude(q.side_to_side(1.0, 8.0), fma, **kwargs)
    assert e.value.field == field


def test_bad_grids_and_shapes_raise(fma):
    shape = q.side_to_side(1.0, 8.0)
    with pytest.raises(InvalidInput, match="shape"):
        q.max_amplitude("side_to_side", fma)
    with pytest.raises(InvalidInput, match="vehicle"):
        q.max_amplitude(shape, 3.0)
    with pytest.raises(InvalidInput, match="omegas"):
        q.trace_boundary(shape, fma, [1.0, 0.0])
    with pytest.raises(InvalidInput, match="amplitudes"):
        q.feasibility_map(shape, fma, [-0.1, 0.2], [1.0])
    with pytest.raises(InvalidInput, match="omegas"):
        q.feasibility_map(shape, fma, [0.1], [])
    with pytest.raises(InvalidInput, match="progress"):
        q.trace_boundary(shape, fma, [1.0], progress=3)
    with pytest.raises(InvalidInput, match="Boundary.motor_limit"):
        q.Boundary(omegas=[1.0, 2.0], thrust_limit=[1.0, 1.0], motor_limit=[1.0])


def test_preset_name_is_accepted():
    assert q.max_amplitude(q.side_to_side(1.0, 8.0), "fma2011") == pytest.approx(
        q.max_amplitude(q.side_to_side(1.0, 8.0), q.Vehicle.preset("fma2011")), rel=RTOL_ACCEPT)


FIGURE_FILES = ["fig4_side_to_side.toml", "fig5_circle.toml", "fig6_circle_k_inf.toml"]
PROBLEMS = __import__("pathlib").Path(__file__).resolve().parent.parent / "problems"
#: Coarsening of the figure files' grids in the cell-by-cell test (every 4th amplitude and omega).
FIGURE_GRID_STRIDE = 4


@pytest.mark.parametrize("name", FIGURE_FILES)
def test_figure_problem_files_map_agrees_with_checker_and_renders(name, tmp_path):
    from quadopt.plot.maps import plot_feasibility_map

    p = q.load_problem(PROBLEMS / name)
    amps = p.options.amplitudes[::FIGURE_GRID_STRIDE]
    omegas = p.options.omegas[::FIGURE_GRID_STRIDE]
    fmap = q.feasibility_map(p.primitive, p.vehicle, amps, omegas, yaw=p.yaw)
    ref = np.array([[checker_category(p.primitive.with_omega(w), p.vehicle, a, p.yaw) for w in omegas]
                    for a in amps])
    np.testing.assert_array_equal(fmap, ref)
    b = q.trace_boundary(p.primitive, p.vehicle, omegas, yaw=p.yaw)
    ax = plot_feasibility_map(amps, omegas, fmap, b, title=p.title)
    assert ax.get_xlabel().startswith("frequency") and ax.get_ylabel().startswith("amplitude")
    out = tmp_path / "fig.png"
    ax.figure.savefig(out)
    assert out.stat().st_size > 0


def test_plot_feasibility_map_rejects_a_wrong_shape():
    from quadopt.plot.maps import plot_feasibility_map

    with pytest.raises(InvalidInput, match="fmap"):
        plot_feasibility_map([0.0, 1.0], [1.0, 2.0, 3.0], np.zeros((3, 2), dtype=int))
    with pytest.raises(InvalidInput, match="fmap"):
        plot_feasibility_map([0.0, 1.0], [1.0], np.full((2, 1), 5))
