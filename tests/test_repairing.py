"""Tests of quadopt.repair (module quadopt.optimisation._repair): the nearest feasible primitive to an intent.

Every repaired primitive is re-checked here by :func:`quadopt.check` (never trusting the result's
own report), compared with the best pure scaling of the intent from
:func:`quadopt.max_amplitude` (an independent, certified search), and, where one exists,
with a closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadopt import FourierPrimitive, FourierYaw, InvalidInput, Vehicle, check, figure1, side_to_side
from quadopt.optimisation import RepairSettings, max_amplitude
from quadopt.optimisation._repair import (
    OMEGA_BOUNDS,
    RepairResult,
    parseval_distance,
    repair,
    thrust_projection,
)
from quadopt.trajectories.fourier import fourier_basis

#: max_amplitude certifies its answer to a relative 1e-6 (BoundarySettings.rtol_certify); the
#: repair's scale search is certified to 1e-10. They must agree to the looser of the two.
RTOL_SCALE = 2e-6
#: "Never farther than the best pure scaling": the scaling distance is known to RTOL_SCALE.
RTOL_NOT_FARTHER = 2e-6
#: Clarabel (interior point, default tolerances ~1e-8) and IPOPT (tol 1e-10) on the same convex
#: problem: the coefficients agree to this, m.
ATOL_PROJECTION = 1e-5
#: The thrust projection of side-to-side is a pure scaling to A W^2 = sqrt(f_max^2 - g^2) (eq. 22);
#: a uniform grid through phase 0 samples the peak exactly, so only solver tolerances remain, m.
ATOL_CLOSED_FORM = 1e-6
#: Certified slack of a result against the original limits when margin = m: at least m, up to the
#: checker's accuracy (far below 1e-9 m/s^2).
ATOL_MARGIN = 1e-9
#: A tempo found by bisection with the checker: 1e-6 faster must fail (relative).
RTOL_TEMPO = 1e-6

FMA = Vehicle.preset("fma2011")


def rms(p: FourierPrimitive) -> float:
    """RMS of the oscillation over one period (Parseval), m."""
    return math.sqrt(0.5 * (np.sum(p.a**2) + np.sum(p.b**2)))


def scaling_distance(intent: FourierPrimitive, vehicle: Vehicle) -> float:
    """Distance of the best feasible pure scaling (first boundary in amplitude), m."""
    a = min(1.0, max_amplitude(intent, vehicle, omega=intent.omega))
    return (1.0 - a) * rms(intent)


def assert_certified(result: RepairResult, vehicle: Vehicle, yaw=0.0) -> None:
    rep = check(result.primitive, vehicle, yaw)
    assert rep.feasible, str(rep)
    assert result.feasible
    assert result.status in ("repaired", "repaired_suboptimal", "already_feasible")
    assert result.primitive.n_harmonics == result.intent.n_harmonics
    np.testing.assert_array_equal(result.primitive.a0, result.intent.a0)
    assert result.distance == pytest.approx(parseval_distance(result.intent, result.primitive),
                                            rel=1e-12, abs=1e-15)


def fig1_at(period: float) -> FourierPrimitive:
    return figure1().with_omega(2 * math.pi / period)


def random_intent(seed: int = 7) -> FourierPrimitive:
    """A random N = 3 intent, scaled to twice its certified maximum amplitude at 2 rad/s."""
    rng = np.random.default_rng(seed)
    shape = FourierPrimitive(2.0, [0.0, 0.0, 2.0], rng.normal(size=(3, 3)), rng.normal(size=(3, 3)))
    return shape.scaled(2.0 * max_amplitude(shape, FMA))


# -- the cases of the issue ----------------------------------------------------------------------
@pytest.mark.parametrize("margin", [0.0, 0.1])
def test_side_to_side_8_rad_s_half_metre(margin):
    intent = side_to_side(0.5, 8.0)
    assert not check(intent, FMA).feasible
    r = repair(intent, FMA, margin=margin)
    shrunk = FMA.shrunk(margin) if margin else FMA
    assert_certified(r, shrunk)
    assert r.status == "repaired"
    assert r.primitive.omega == intent.omega
    assert check(r.primitive, FMA).margin >= margin - ATOL_MARGIN
    assert 0 < r.distance <= scaling_distance(intent, shrunk) * (1 + RTOL_NOT_FARTHER)


@pytest.mark.parametrize("period", [4.0, 3.0])
def test_figure1_sped_up(period):
    intent = fig1_at(period)
    assert not check(intent, FMA).feasible
    r = repair(intent, FMA)
    assert_certified(r, FMA)
    assert r.primitive.omega == intent.omega
    assert r.distance <= scaling_distance(intent, FMA) * (1 + RTOL_NOT_FARTHER)


def test_random_n3_intent():
    intent = random_intent()
    assert not check(intent, FMA).feasible
    r = repair(intent, FMA)
    assert_certified(r, FMA)
    assert r.distance <= scaling_distance(intent, FMA) * (1 + RTOL_NOT_FARTHER)


def test_impossible_yaw_demand_with_shape_and_tempo_fixed():
    """A vertical bob under a violent yaw: no scale of it can fly, by a closed form.

    With the acceleration vertical the thrust points along e3, so roll = pitch = 0 and the body
    yaw rate is alpha'. Then tau_z / m = (Iz / m) alpha'' and, from eq. (11),
    f1 - f2 + f3 - f4 = tau_z / (m k), which the rotors can give only if it is within
    2 (f_max - f_min). Here it exceeds that at the yaw's peak for every scale of the bob.
    """
    omega = 4.0
    intent = FourierPrimitive(omega, [0, 0, 3.0], [[0.0, 0.0, 1.0]], [[0.0, 0.0, 0.0]])
    yaw = FourierYaw(omega, 0.0, [2.0], [0.0])  # alpha'' peaks at 2 * 4^2 = 32 rad/s^2
    demand = FMA.inertia[2] / FMA.mass * 2.0 * omega**2 / FMA.k
    assert demand > 2 * (FMA.f_max - FMA.f_min)  # the proof that no scale in [0, 1] flies
    r = repair(intent, FMA, fixed=("shape", "omega"), yaw=yaw)
    assert r.status == "impossible"
    assert not r.feasible
    assert not check(r.primitive, FMA, yaw).feasible
    assert "hover" in r.reason


def test_already_feasible_comes_back_unchanged():
    intent = side_to_side(0.2, 6.0)
    r = repair(intent, FMA)
    assert r.status == "already_feasible"
    assert r.primitive is intent
    assert r.distance == 0.0
    assert r.feasible


# -- what is fixed ---------------------------------------------------------------------------------
@pytest.mark.parametrize("intent", [side_to_side(0.5, 8.0), fig1_at(4.0)], ids=["side", "fig1"])
def test_fixed_shape_scale_is_max_amplitude(intent):
    r = repair(intent, FMA, fixed=("shape", "omega"))
    assert_certified(r, FMA)
    a = max_amplitude(intent, FMA, omega=intent.omega)
    assert r.scale == pytest.approx(a, rel=RTOL_SCALE)
    np.testing.assert_allclose(r.primitive.a, a * intent.a, rtol=RTOL_SCALE, atol=0)
    assert r.distance == pytest.approx((1 - a) * rms(intent), rel=RTOL_SCALE * 10)


def test_free_tempo_slows_to_the_fastest_feasible_omega():
    """Without "omega" fixed the unchanged swing flies slower: distance 0, and the tempo is the
    boundary of the shape at A = 0.5 m (1e-6 faster fails)."""
    intent = side_to_side(0.5, 8.0)
    r = repair(intent, FMA, fixed=())
    assert_certified(r, FMA)
    assert r.distance == 0.0
    w = r.primitive.omega
    assert OMEGA_BOUNDS[0] * 8.0 <= w < 8.0
    assert not check(intent.with_omega(w * (1 + RTOL_TEMPO)), FMA).feasible
    assert max_amplitude(side_to_side(1.0, w), FMA) == pytest.approx(0.5, rel=RTOL_SCALE)


def test_free_tempo_fixed_shape_within_narrow_bounds():
    """Tempo within +-5 %: slowing down to 7.6 rad/s is not enough, so the scale must shrink too;
    slower is easier, so the nearest is the largest scale at the slowest tempo."""
    intent = side_to_side(0.5, 8.0)
    r = repair(intent, FMA, fixed=("shape",), omega_bounds=(0.95, 1.05))
    assert_certified(r, FMA)
    assert r.primitive.omega == pytest.approx(7.6, rel=1e-6)
    a = max_amplitude(side_to_side(1.0, 7.6), FMA)
    assert r.primitive.a[0, 0] == pytest.approx(a, rel=1e-4)
    assert r.distance <= scaling_distance(intent, FMA)


def test_weights_keep_the_weighted_axis():
    intent = side_to_side(0.5, 8.0)
    plain = repair(intent, FMA)
    heavy = repair(intent, FMA, weights={"y": 1e3, "z": 1e3})
    assert_certified(heavy, FMA)
    off_axis = np.abs(heavy.primitive.a[:, 1:]).max() + np.abs(heavy.primitive.b[:, 1:]).max()
    assert off_axis < 1e-3
    assert heavy.distance >= plain.distance * (1 - 1e-3)


# -- the two stages ------------------------------------------------------------------------------
def test_thrust_projection_side_to_side_closed_form_and_backends_agree():
    intent = side_to_side(0.5, 8.0)
    a_star = math.sqrt(FMA.thrust_max**2 - 9.81**2) / 8.0**2  # eq. (22)
    clar = thrust_projection(intent, FMA, backend="clarabel")
    ipo = thrust_projection(intent, FMA, backend="ipopt")
    cvx = thrust_projection(intent, FMA, backend="cvxpy")
    for proj in (clar, ipo, cvx):
        assert proj.status.ok
        assert proj.primitive.a[0, 0] == pytest.approx(a_star, abs=ATOL_CLOSED_FORM)
        assert check(proj.primitive, FMA).thrust_margin >= -ATOL_CLOSED_FORM * 64


@pytest.mark.parametrize("period", [4.0, 3.0])
def test_thrust_projection_clarabel_and_ipopt_agree(period):
    intent = fig1_at(period)
    clar = thrust_projection(intent, FMA, backend="clarabel")
    ipo = thrust_projection(intent, FMA, backend="ipopt")
    assert clar.status.ok and ipo.status.ok
    np.testing.assert_allclose(clar.primitive.a, ipo.primitive.a, atol=ATOL_PROJECTION)
    np.testing.assert_allclose(clar.primitive.b, ipo.primitive.b, atol=ATOL_PROJECTION)
    assert clar.objective == pytest.approx(ipo.objective, rel=1e-5)


#: Clarabel's own API against the same program stated in cvxpy: both stop at Clarabel's default
#: gap (1e-8), where the objective agrees to about that and the coefficients to about its root.
RTOL_CONE_OBJECTIVE = 1e-7
ATOL_CONE_COEFFICIENTS = 1e-4


@pytest.mark.parametrize("intent", [fig1_at(4.0), fig1_at(3.0), random_intent()],
                         ids=["fig1-4s", "fig1-3s", "random"])
@pytest.mark.parametrize("weights", [None, {"x": 2.0, "b": 0.5}])
def test_thrust_projection_native_clarabel_and_cvxpy_agree(intent, weights):
    native = thrust_projection(intent, FMA, weights=weights, backend="clarabel")
    cvx = thrust_projection(intent, FMA, weights=weights, backend="cvxpy")
    assert native.status.ok and cvx.status.ok
    np.testing.assert_allclose(native.primitive.a, cvx.primitive.a, atol=ATOL_CONE_COEFFICIENTS)
    np.testing.assert_allclose(native.primitive.b, cvx.primitive.b, atol=ATOL_CONE_COEFFICIENTS)
    assert native.objective == pytest.approx(cvx.objective, rel=RTOL_CONE_OBJECTIVE)
    # the sampled thrust limits hold at the native answer (the cone program's own constraints)
    from quadopt.optimisation._coefficients import _base_phases
    from quadopt.physics.dynamics import nominal_inputs

    t = _base_phases(intent, 0.0, True) / intent.omega
    thrust = nominal_inputs(native.primitive, FMA, t).thrust
    assert np.all(thrust <= FMA.thrust_max * (1 + RTOL_CONE_OBJECTIVE))


@pytest.mark.parametrize("seed", range(4))
def test_clarabel_matrices_are_scipy_csc(seed):
    """The compressed columns the repair hands to Clarabel are scipy's, array for array."""
    from scipy import sparse

    from quadopt.optimisation._projection import _Csc

    rng = np.random.default_rng(seed)
    dense = rng.normal(size=(7, 5)) * (rng.random((7, 5)) < 0.4)
    dense[:, 2] = 0.0  # an empty column
    ref, ours = sparse.csc_matrix(dense), _Csc(dense)
    ref.sort_indices()
    assert ours.shape == ref.shape and ours.nnz == ref.nnz
    np.testing.assert_array_equal(ours.indptr, ref.indptr)
    np.testing.assert_array_equal(ours.indices, ref.indices)
    np.testing.assert_array_equal(ours.data, ref.data)


def test_the_repair_does_not_import_cvxpy():
    """cvxpy (with the scipy.stats it pulls in) is most of a cold repair's import time; the repair
    states its cone program for Clarabel directly, and cvxpy stays for the public modelling
    functions (thrust_limit_convex, thrust_projection(backend="cvxpy"))."""
    import subprocess
    import sys

    code = ("import math, sys, quadopt as q\n"
            "r = q.repair(q.figure1().with_omega(2 * math.pi / 4), q.Vehicle.preset('fma2011'))\n"
            "assert r.feasible, r\n"
            "assert 'cvxpy' not in sys.modules, 'cvxpy imported'\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_symbolic_basis_matches_fourier_basis():
    import casadi as ca

    from quadopt.optimisation._rotor_nlp import _symbolic_derivatives

    rng = np.random.default_rng(3)
    n, omega = 3, 1.7
    coef = rng.normal(size=(2 * n, 3))
    phases = rng.uniform(0, 2 * np.pi, 11)
    p = ca.MX.sym("p", phases.size)
    for r in range(5):
        f = ca.Function("f", [p], [_symbolic_derivatives(ca.DM(coef), omega, p, n, r)])
        got = np.array(f(phases))
        want = (omega**r * fourier_basis(phases, n, r) @ coef).T
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


# -- honest inputs and outputs -------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, field", [
    ({"fixed": ("tempo",)}, "fixed"),
    ({"margin": -0.1}, "margin"),
    ({"margin": 2.5}, "margin"),  # 4 (f_min + 2.5) > g: the shrunk vehicle cannot hover
    ({"weights": {"w": 1.0}}, "weights"),
    ({"weights": {"a": -1.0}}, "weights['a']"),
    ({"fixed": (), "yaw": FourierYaw(8.0, 0.0, [0.1], [0.0])}, "yaw"),
    ({"omega_bounds": (1.5, 2.0)}, "omega_bounds"),
])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InvalidInput) as e:
        repair(side_to_side(0.5, 8.0), FMA, **kwargs)
    assert e.value.field == field


def test_result_reads_and_serialises():
    r = repair(side_to_side(0.5, 8.0), FMA, fixed=("shape", "omega"))
    text = str(r)
    assert text.startswith("REPAIRED")
    assert "a1.x" in text and "FEASIBLE" in text
    d = r.as_dict()
    assert d["status"] == "repaired" and d["feasible"] is True
    assert d["primitive"]["a"][0][0] == pytest.approx(r.primitive.a[0, 0])
    assert d["changes"][0]["parameter"] == "a1.x"


def test_result_cannot_claim_feasible_when_checker_rejects():
    intent = side_to_side(0.5, 8.0)
    with pytest.raises(InvalidInput):
        RepairResult(intent, intent, check(intent, FMA), 0.0, "repaired", "", 0, 0, 0.0, FMA,
                     ("omega",), 0.0)


def test_varying_yaw_repair_is_certified_with_that_yaw():
    intent = side_to_side(0.5, 8.0)
    yaw = FourierYaw(8.0, 0.0, [0.1], [0.0])
    r = repair(intent, FMA, yaw=yaw)
    assert_certified(r, FMA, yaw)
    assert r.primitive.omega == intent.omega
    assert r.distance <= (1 - max_amplitude(intent, FMA, yaw=yaw)) * rms(intent) * (1 + RTOL_NOT_FARTHER)


def test_free_tempo_and_coefficients_within_narrow_bounds():
    intent = side_to_side(0.5, 8.0)
    r = repair(intent, FMA, fixed=(), omega_bounds=(0.95, 1.05))
    assert_certified(r, FMA)
    assert 0.95 * 8.0 * (1 - 1e-9) <= r.primitive.omega <= 1.05 * 8.0 * (1 + 1e-9)
    assert r.distance <= scaling_distance(intent, FMA) * (1 + RTOL_NOT_FARTHER)


def test_fixed_shape_with_margin_is_max_amplitude_of_the_shrunk_vehicle():
    intent = side_to_side(0.5, 8.0)
    r = repair(intent, FMA, fixed=("shape", "omega"), margin=0.1)
    assert_certified(r, FMA.shrunk(0.1))
    assert r.scale == pytest.approx(max_amplitude(intent, FMA.shrunk(0.1)), rel=RTOL_SCALE)
    assert check(r.primitive, FMA).margin >= 0.1 - ATOL_MARGIN


def test_fixed_shape_alone_keeps_the_tempo_and_equals_max_amplitude():
    """Issue 4: fixed=("shape",) gives the same scale as max_amplitude for that shape and omega
    (only one common scale of the oscillation may change)."""
    intent = side_to_side(0.5, 8.0)
    r = repair(intent, FMA, fixed=("shape",))
    assert_certified(r, FMA)
    assert r.primitive.omega == intent.omega
    assert r.primitive.a[0, 0] == pytest.approx(max_amplitude(side_to_side(1.0, 8.0), FMA), rel=RTOL_SCALE)


#: The active set (rows only at samples near a limit) against every sample carrying its rows: the
#: active set's certified distance is no larger than this more (relative, 0.5 %). Not equality:
#: the refinement is a local, path-dependent method (a constant-yaw optimum slides between
#: samples), and on Fig. 1 at T = 3 s the full set ends 3 % farther (0.7047 m against 0.6816 m).
RTOL_ACTIVE_SET = 5e-3


@pytest.mark.parametrize("intent", [fig1_at(3.0), random_intent()], ids=["fig1-3s", "random"])
def test_active_set_reaches_the_distance_of_all_samples(intent, monkeypatch):
    """Dropping the rows of samples far from every limit changes the sampled problem only where it
    cannot bind: the certified distance is no worse than with the full sample set."""
    r = repair(intent, FMA)
    full = repair(intent, FMA, settings=RepairSettings(active_fraction=math.inf))  # every sample active
    assert_certified(r, FMA)
    assert_certified(full, FMA)
    assert r.distance <= full.distance * (1 + RTOL_ACTIVE_SET)


def test_active_set_marks_only_samples_near_a_limit():
    """Hover is far from both rotor limits (f = g/4 each, eq. 12); the side-to-side peak of
    eq. (22) at A omega^2 = sqrt((4 f_max)^2 - g^2) puts the collective thrust on 4 f_max at phases
    0 and pi, so those two samples, and no sample a quarter period away, are near a limit."""
    from quadopt.optimisation._refinement import _grow_active
    from quadopt.physics.vehicle import G

    fraction = RepairSettings().active_fraction

    assert min(FMA.f_max - G / 4, G / 4 - FMA.f_min) > fraction * (FMA.f_max - FMA.f_min)
    omega = 6.0
    phases = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    hover = FourierPrimitive(omega, [0.0, 0.0, 1.0], [[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    active = np.zeros(phases.size, dtype=bool)
    assert not _grow_active(hover, FMA, 0.0, phases, active, fraction)
    assert not active.any()
    amp = math.sqrt((4 * FMA.f_max) ** 2 - G**2) / omega**2
    peak = side_to_side(amp, omega)
    assert _grow_active(peak, FMA, 0.0, phases, active, fraction)
    assert active[0] and active[12]
    assert not active[6] and not active[18]
