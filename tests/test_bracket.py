"""The one bracketing search on the checker's margin (optimisation/_bracket.py), the bounded solver
cache, the settings objects and the effort the results report."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadopt as q
from quadopt.errors import InvalidInput, SolverFailed
from quadopt.optimisation._bracket import Bracket, expand, shrink
from quadopt.optimisation._solvers import SolverCache

FMA = q.Vehicle.preset("fma2011")
#: The searches stop at this width; the answers are compared to closed forms within it.
XTOL = 1e-10
RTOL = 1e-6


def accept_below(root: float, counter: list[int] | None = None):
    """A checker-like verdict on x: accepted iff x <= root, margin root^2 - x^2 (a smooth margin
    with a known boundary)."""
    def evaluate(x: float):
        if counter is not None:
            counter.append(x)
        m = root * root - x * x
        return m >= 0, m, ("report at", x)
    return evaluate


@pytest.mark.parametrize("root", [math.sqrt(2.0), 1e-3, 37.5])
def test_shrink_brackets_the_boundary_with_lo_accepted(root):
    ev = accept_below(root)
    lo, hi = 0.0, 2.0 * root
    br = shrink(ev, Bracket(lo, hi, ev(lo)[1], ev(hi)[1]), xtol=XTOL * max(1.0, root))
    assert br.lo <= root <= br.hi
    assert br.hi - br.lo <= XTOL * max(1.0, root)
    assert br.info == ("report at", br.lo)  # what the verdict said at the accepted end


def test_shrink_relative_tolerance_and_fewer_evaluations_than_bisection():
    calls: list[int] = []
    ev = accept_below(math.pi, calls)
    br = shrink(ev, Bracket(0.0, 10.0, ev(0.0)[1], ev(10.0)[1]), rtol=RTOL)
    assert br.lo <= math.pi <= br.hi <= br.lo * (1 + RTOL)
    bisection_steps = math.ceil(math.log2(10.0 / (RTOL * math.pi)))
    assert len(calls) - 2 < bisection_steps / 2  # superlinear: Illinois, not halving


def test_shrink_stops_at_an_accepted_point_within_mtol_of_the_boundary():
    calls: list[int] = []
    ev = accept_below(math.pi, calls)
    full = shrink(ev, Bracket(0.0, 10.0, ev(0.0)[1], ev(10.0)[1]), xtol=1e-12)
    n_full = len(calls)
    calls.clear()
    mtol = 1e-6  # margin pi^2 - x^2: x within mtol / (2 pi) of the root
    br = shrink(ev, Bracket(0.0, 10.0, ev(0.0)[1], ev(10.0)[1]), xtol=1e-12, mtol=mtol)
    assert ev(br.lo)[0] and 0.0 <= ev(br.lo)[1] <= mtol  # accepted, on the boundary to mtol
    assert br.info == ("report at", br.lo)
    assert math.pi - br.lo <= mtol / (2 * math.pi) * (1 + 1e-9) and br.lo <= full.lo + 1e-12
    assert len(calls) < n_full


def test_shrink_reports_every_rejected_point():
    rejected = []
    ev = accept_below(1.0)
    shrink(ev, Bracket(0.0, 3.0, 1.0, -8.0), rtol=RTOL, on_reject=lambda x, info: rejected.append(x))
    assert rejected and all(x > 1.0 for x in rejected)


def test_shrink_on_a_kinked_margin():
    # the minimum of two margins (two bounds): the secant alone would stall on the kink
    def ev(x):
        m = min(2.0 - x, 0.5 * (2.2 - x) ** 3)
        return m >= 0, m, None
    br = shrink(ev, Bracket(0.0, 5.0, ev(0.0)[1], ev(5.0)[1]), xtol=XTOL)
    assert br.lo <= 2.0 <= br.hi and br.hi - br.lo <= XTOL


def test_expand_walks_up_to_the_first_rejection_and_fails_loudly_at_the_cap():
    ev = accept_below(10.0)
    br = expand(ev, 0.0, 100.0, cap=1e3, step=1.0, growth=2.0, failure="none")
    assert br.lo <= 10.0 < br.hi and ev(br.hi)[0] is False
    with pytest.raises(SolverFailed, match="nothing below the cap"):
        expand(ev, 0.0, 100.0, cap=5.0, step=1.0, growth=2.0, failure="nothing below the cap")


def test_shrink_needs_a_tolerance():
    with pytest.raises(ValueError):
        shrink(accept_below(1.0), Bracket(0.0, 2.0, 1.0, -3.0))


# -- the bounded solver cache ---------------------------------------------------------------------------
def test_solver_cache_drops_the_least_recently_used():
    built = []
    cache = SolverCache(maxsize=2)

    def build(k):
        return lambda: built.append(k) or f"solver {k}"

    assert cache.get("a", build("a")) == "solver a"
    cache.get("b", build("b"))
    assert cache.get("a", build("a")) == "solver a"  # a hit: "b" is now the oldest
    cache.get("c", build("c"))
    assert built == ["a", "b", "c"] and len(cache) == 2
    assert "a" in cache and "c" in cache and "b" not in cache
    assert (cache.hits, cache.misses) == (1, 3)
    with pytest.raises(ValueError):
        SolverCache(0)


def test_both_optimisers_share_the_one_cache():
    from quadopt.optimisation._solvers import SOLVERS

    q.max_amplitude(q.side_to_side(1.0, 6.0), FMA)
    q.repair(q.side_to_side(0.4, 8.0), FMA)
    q.thrust_projection(q.side_to_side(0.4, 8.0), FMA, backend="cvxpy")
    kinds = {key[0] for key in SOLVERS._items}
    assert {"amplitude", "rotor", "cvxpy thrust projection"} <= kinds
    assert len(SOLVERS) <= SOLVERS.maxsize


# -- settings ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("cls", "field", "value"), [
    (q.BoundarySettings, "rtol_certify", 0.0), (q.BoundarySettings, "max_rounds", -1),
    (q.BoundarySettings, "screen_safety", math.nan), (q.BoundarySettings, "ipopt_options", {"a": 1}),
    (q.RepairSettings, "active_fraction", -0.1), (q.RepairSettings, "slot_sizes", (16, 8)),
    (q.RepairSettings, "backoff", "1e-7"), (q.RepairSettings, "near_active", -1.0),
    (q.BoundarySettings, "max_rounds", 2.5), (q.RepairSettings, "slot_tiers", 4.0),
    (q.RepairSettings, "rotor_solvers", ("slsqp",)), (q.RepairSettings, "rotor_solvers", "ipopt"),
    (q.RepairSettings, "rotor_solvers", ())])
def test_settings_reject_bad_values_naming_the_field(cls, field, value):
    with pytest.raises(InvalidInput, match=f"{cls.__name__}.{field}"):
        cls(**{field: value})


def test_settings_are_frozen_and_checked_at_the_entry_points():
    s = q.RepairSettings()
    with pytest.raises(AttributeError):
        s.backoff = 1.0
    with pytest.raises(InvalidInput, match="settings"):
        q.repair(q.side_to_side(0.4, 8.0), FMA, settings=q.BoundarySettings())
    with pytest.raises(InvalidInput, match="settings"):
        q.max_amplitude(q.side_to_side(1.0, 8.0), FMA, settings=q.RepairSettings())


def test_a_looser_certification_tolerance_is_honoured():
    loose = q.BoundarySettings(rtol_certify=1e-3)
    shape = q.side_to_side(1.0, 8.0)
    a = q.max_amplitude(shape, FMA, settings=loose)
    assert q.check(shape.scaled(a), FMA).feasible
    assert not q.check(shape.scaled(a * (1 + 1e-3)), FMA).feasible
    np.testing.assert_allclose(a, q.max_amplitude(shape, FMA), rtol=1e-3)


# -- enums ---------------------------------------------------------------------------------------------------
def test_statuses_and_limits_are_enums_that_compare_as_strings():
    r = q.repair(q.side_to_side(0.4, 8.0), FMA)
    assert isinstance(r.status, q.RepairStatus)
    assert r.status == "repaired" and f"{r.status}" == "repaired" and r.status.certified
    assert r.as_dict()["status"] == "repaired"
    assert q.Limit.THRUST == "thrust"
    shape = q.side_to_side(1.0, 8.0)
    assert q.max_amplitude(shape, FMA, limit=q.Limit.THRUST) == q.max_amplitude(shape, FMA, limit="thrust")
    with pytest.raises(InvalidInput, match="limit"):
        q.max_amplitude(shape, FMA, limit="thrust_max")  # the cone program's own question, not public


# -- effort ------------------------------------------------------------------------------------------------
def test_repair_reports_the_checker_calls_it_made(monkeypatch):
    import quadopt.optimisation._bracket as bracket

    calls = []
    real = bracket.check

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(bracket, "check", counting)
    for fixed in (("omega",), ("shape",), ()):
        calls.clear()
        r = q.repair(q.figure1().with_omega(2 * math.pi / 4), FMA, fixed=fixed)
        assert r.checks == len(calls) > 0, fixed
        assert (r.solves > 0) == (fixed == ("omega",))  # the others are pure scalings or tempi
        assert r.as_dict()["checks"] == r.checks


def test_boundary_reports_the_checker_calls_it_made(monkeypatch):
    import quadopt.optimisation._context as context

    calls = []

    def counting(real):
        def counted(*args, **kwargs):
            calls.append(1)
            return real(*args, **kwargs)
        return counted

    # the thrust boundary's checks prove eq. (18) alone (check_thrust): both are checker calls
    monkeypatch.setattr(context, "check", counting(context.check))
    monkeypatch.setattr(context, "check_thrust", counting(context.check_thrust))
    b = q.trace_boundary(q.circle(1.0, 1.0), FMA, [6.0, 6.1, 6.2])
    assert b.checks == len(calls) > 0
    assert b.solves >= 1 and b.iterations >= b.solves
    assert b.as_dict()["checks"] == b.checks


def test_checker_keeps_reports_by_value_and_counts_only_real_checks(monkeypatch):
    import quadopt.optimisation._bracket as bracket

    calls = []
    real = bracket.check

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(bracket, "check", counting)
    checker = bracket.Checker(FMA, 0.0)
    p = q.figure1().with_omega(2 * math.pi / 4)
    first = checker(p)
    again = checker(p.scaled(1.0))  # a new object, the same values
    assert again is first and checker.calls == len(calls) == 1
    nudged = q.FourierPrimitive(p.omega, p.a0, p.a, p.b + np.nextafter(0.0, 1.0))
    assert checker(nudged) == q.check(nudged, FMA) and checker.calls == len(calls) == 2
    assert checker(p.with_interval(0.0, 2 * p.period)).feasible == q.check(
        p.with_interval(0.0, 2 * p.period), FMA).feasible and checker.calls == 3
