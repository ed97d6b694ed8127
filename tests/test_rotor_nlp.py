"""Tests of the repair's rotor stage solvers (quadopt.optimisation._rotor_nlp, _refinement): the SQP
(CasADi's sqpmethod with DAQP) beside IPOPT on the same sampled problem, the fallback from one to the
other, and the SQP's answers checked against the numpy physics (not CasADi's) and by the checker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadopt import RepairSettings, Vehicle, check, figure1, repair
from quadopt.optimisation._coefficients import _base_phases, _with_coefficients
from quadopt.optimisation._projection import _clarabel_projection
from quadopt.optimisation._refinement import _rotor_slacks
from quadopt.optimisation._rotor_nlp import _bounds, _NlpFamily
from quadopt.optimisation._solvers import Status, solve_ipopt, sqp_status
from quadopt.trajectories.fourier import as_yaw

FMA = Vehicle.preset("fma2011")
#: Both methods stop at a dual infeasibility of 1e-6 (sqpmethod's tol_du, IPOPT's tol) on an
#: objective of order 0.05 m^2: the optimal values agree to this, relative.
RTOL_OBJECTIVE = 1e-5
#: ... and the optima themselves (18 coefficients, m) to this.
ATOL_COEFFICIENTS = 1e-4
#: Primal feasibility of an optimum at the samples (both stop at 1e-9, sqpmethod's tol_pr and
#: IPOPT's constr_viol_tol), measured through the numpy physics, m/s^2.
ATOL_ROWS = 1e-8
#: The fallback replays IPOPT's own path from the same start: the same answer up to rounding.
RTOL_SAME_PATH = 1e-9


def _one_solve(method: str, intent):
    """The rotor stage's first solve (every base sample carried) from the Clarabel warm start."""
    yaw = as_yaw(0.0)
    base = _base_phases(intent, yaw, False)
    proj = _clarabel_projection(intent, FMA, base, np.ones((2 * intent.n_harmonics, 3)))[0]
    family = _NlpFamily(FMA, intent.n_harmonics, "coef", False, 0.0)
    nlp = family(base.size, method=method)
    c0 = np.vstack([intent.a, intent.b])
    p = np.concatenate([base, c0.T.ravel(), np.ones(c0.size), [intent.omega], [0.0]])
    lbg, ubg, _ = _bounds(FMA, np.ones(base.size, dtype=bool), 0.0)
    res = solve_ipopt(nlp.solver, proj.T.ravel(), lbg=lbg, ubg=ubg, p=p, status=nlp.method.status)
    return res, base


# At T = 3 s the problem is not convex enough for one answer: from the same start the two methods
# end in different local minima (the SQP's 0.4109 m^2 below IPOPT's 0.4144 m^2), so only
# feasibility at the samples is compared there.
@pytest.mark.parametrize(("period", "same_minimum"), [(4.0, True), (3.5, True), (3.0, False)])
def test_sqp_and_ipopt_agree_on_one_sampled_problem(period, same_minimum):
    intent = figure1().with_omega(2 * math.pi / period)
    sqp, base = _one_solve("sqp", intent)
    ipo, _ = _one_solve("ipopt", intent)
    assert sqp.status is Status.SOLVED and ipo.status is Status.SOLVED
    if same_minimum:
        assert sqp.objective == pytest.approx(ipo.objective, rel=RTOL_OBJECTIVE)
        np.testing.assert_allclose(sqp.x, ipo.x, atol=ATOL_COEFFICIENTS)
    # each optimum meets the sampled rotor limits, through the numpy physics of the checker
    for res in (sqp, ipo):
        cand = _with_coefficients(intent, res.x.reshape(3, -1).T)
        assert _rotor_slacks(cand, FMA, base / intent.omega, 0.0).min() >= -ATOL_ROWS


def test_sqp_status_mapping():
    assert sqp_status("Solve_Succeeded") is Status.SOLVED
    assert sqp_status("Maximum_Iterations_Exceeded") is Status.MAX_ITERATIONS
    assert sqp_status("Search_Direction_Becomes_Too_Small") is Status.FAILED
    assert sqp_status("QP_failure") is Status.FAILED


@pytest.mark.parametrize("period", [4.0, 3.0])
def test_repair_by_sqp_is_certified_and_says_so(period):
    intent = figure1().with_omega(2 * math.pi / period)
    r = repair(intent, FMA)
    assert r.feasible and check(r.primitive, FMA).feasible
    assert "SQP (DAQP): Solve_Succeeded" in r.reason
    ipopt_only = repair(intent, FMA, settings=RepairSettings(rotor_solvers=("ipopt",)))
    assert ipopt_only.feasible and "IPOPT: Solve_Succeeded" in ipopt_only.reason


def test_a_failed_sqp_falls_back_to_ipopt_from_the_same_start():
    intent = figure1().with_omega(2 * math.pi / 4.0)
    starved = RepairSettings().sqp_options + (("max_iter", 1),)  # the SQP cannot converge
    r = repair(intent, FMA, settings=RepairSettings(sqp_options=starved))
    ipopt_only = repair(intent, FMA, settings=RepairSettings(rotor_solvers=("ipopt",)))
    assert r.feasible and check(r.primitive, FMA).feasible
    assert "IPOPT: Solve_Succeeded" in r.reason
    assert r.distance == pytest.approx(ipopt_only.distance, rel=RTOL_SAME_PATH)
    assert r.iterations > ipopt_only.iterations  # the SQP's iterations are counted too


def test_the_grid_screen_sees_only_certain_violations_and_never_more_than_the_checker():
    from quadopt.optimisation._refinement import _screen

    cfg = RepairSettings(screen_refinements=True)
    bad = figure1().with_omega(2 * math.pi / 4.0)  # rotor 2 off by about 3 m/s^2
    rep = check(bad, FMA)
    times, violation = _screen(bad, FMA, as_yaw(0.0), cfg, last=False)
    assert times and 0.0 < violation <= -rep.margin  # a sampled slack is a true value
    assert _screen(bad, FMA, as_yaw(0.0), cfg, last=True) == (None, pytest.approx(math.nan, nan_ok=True))
    good = figure1()  # T = 10 s: feasible, so no grid slack is negative
    assert check(good, FMA).feasible
    assert _screen(good, FMA, as_yaw(0.0), cfg, last=False)[0] is None


@pytest.mark.parametrize("period", [4.0, 3.0])
def test_screened_refinements_ask_the_checker_less_and_stay_certified(period):
    intent = figure1().with_omega(2 * math.pi / period)
    screened = repair(intent, FMA, settings=RepairSettings(screen_refinements=True))
    plain = repair(intent, FMA)
    for r in (screened, plain):
        assert r.feasible and check(r.primitive, FMA).feasible
    assert screened.checks < plain.checks
