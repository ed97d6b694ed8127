"""Shows: polynomial pieces, transitions smooth through snap, the beat grid, the show report,
repair in place, and the [show] table of a problem file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import quadopt
from quadopt import FourierYaw, Vehicle, check, hover, nominal_inputs, side_to_side
from quadopt.errors import InvalidInput, ProblemFileError
from quadopt.physics.vehicle import G
from quadopt.problem import load_show
from quadopt.shows import Choreography, Segment, run_show
from quadopt.shows.library import build
from quadopt.trajectories.piecewise import (
    YAW_TRANSITION_ORDER,
    PiecewiseTrajectory,
    PiecewiseYaw,
    PolynomialPiece,
    hermite_piece,
    transition,
    yaw_jumps,
    yaw_transition,
)

ROOT = Path(__file__).resolve().parents[1]
FMA = Vehicle.preset("fma2011")

#: Derivatives through snap agree across a join to this, relative to max(1, |x^(k)|): the 10 x 10
#: Hermite solve in the unit variable loses a few digits to its condition number (~1e5).
JOIN_RTOL = 1e-8
#: Rotor forces (m/s^2) on the two sides of a join: they follow from derivatives through snap,
#: which agree to JOIN_RTOL.
FORCE_JUMP_ATOL = 1e-6
#: Exact polynomial derivatives against numpy's polyder (both exact; round-off only).
POLY_RTOL = 1e-12
#: Beat times from float arithmetic (60 / bpm times an integer).
BEAT_ATOL = 1e-9
#: A shifted Fourier primitive against the original at local time (trigonometric identities).
SHIFT_ATOL = 1e-12
#: Slack (m/s^2) the in-place repair keeps from the rotor limits, so that the transitions rebuilt
#: from the repaired segment's end states start inside the limits too.
REPAIR_MARGIN = 0.5
#: The thrust closed form for side-to-side, eqs. (22) and (17); checker accuracy << this.
CLOSED_FORM_ATOL = 1e-9
#: Yaw derivatives 0..4 agree across a join to this, relative to max(1, |alpha^(k)|): the same
#: 10 x 10 Hermite solve as the position's (JOIN_RTOL).
YAW_JOIN_RTOL = JOIN_RTOL
#: A planted jump in the yaw must stand out from round-off by far more than this factor.
PLANTED_JUMP_FACTOR = 1e3
#: Hover with a yaw swing: the threshold amplitude is found to this relative step each side.
YAW_THRESHOLD_STEP = 1e-3


def _show(bpm=120.0, transition_beats=4, amplitudes=(0.8, 0.8, 1.2), **kw) -> Choreography:
    c = (0.0, 0.0, 2.0)
    segs = [Segment(build("side_to_side", amplitude=amplitudes[0], omega=1.0, centre=c), 4, periods=2,
                    name="sway"),
            Segment(build("circle", radius=amplitudes[1], omega=1.0, centre=c), 4, beats=8, name="circle"),
            Segment(build("figure_eight", size=amplitudes[2], omega=1.0, direction=(0, 1, 0), centre=c),
                    8, periods=1, name="eight")]
    return Choreography(segs, bpm, transition_beats=transition_beats, **kw)


# -- polynomial pieces ------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=1, max_size=10), st.floats(0.0, 2.0), st.integers(0, 11))
def test_polynomial_piece_derivatives_are_exact(coefs, tau, order):
    c = np.column_stack([coefs, np.multiply(coefs, -0.5), np.ones(len(coefs))])
    piece = PolynomialPiece(c, t0=1.5, duration=2.0)
    got = piece.derivatives(1.5 + tau, order)[order, 0]
    ref = [np.polynomial.polynomial.polyval(tau, np.polynomial.polynomial.polyder(c[:, i], order))
           if order < len(coefs) else 0.0 for i in range(3)]
    assert np.allclose(got, ref, rtol=POLY_RTOL, atol=POLY_RTOL * max(1.0, np.max(np.abs(ref))))


def test_polynomial_piece_rejects_bad_input():
    with pytest.raises(InvalidInput, match="duration"):
        PolynomialPiece(np.zeros((2, 3)), 0.0, 0.0)
    with pytest.raises(InvalidInput, match="coefficients"):
        PolynomialPiece(np.zeros((2, 2)), 0.0, 1.0)


def test_piecewise_rejects_gaps():
    a = PolynomialPiece(np.zeros((1, 3)), 0.0, 1.0)
    b = PolynomialPiece(np.zeros((1, 3)), 1.5, 1.0)
    with pytest.raises(InvalidInput, match="end of piece 0"):
        PiecewiseTrajectory((a, b))


def test_hermite_piece_matches_both_ends():
    rng = np.random.default_rng(1)
    start, end = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    p = transition(start, end, t0=2.0, duration=0.7)
    assert p.degree == 9
    d = p.derivatives([2.0, 2.7], 4)
    for k in range(5):
        assert np.allclose(d[k, 0], start[k], rtol=JOIN_RTOL, atol=JOIN_RTOL)
        assert np.allclose(d[k, 1], end[k], rtol=JOIN_RTOL, atol=JOIN_RTOL)
    assert hermite_piece(start[:4], end[:4], 0.0, 1.0).degree == 7


# -- the show -----------------------------------------------------------------------------------------
def test_tempo_sets_omega_and_beats_land_on_boundaries():
    show = _show(bpm=120.0, lead_in_beats=4, lead_out_beats=4)
    items = show.items()
    assert items[1].trajectory.omega == pytest.approx(math.pi, rel=1e-15)  # 2 pi * 2 Hz / 4 beats
    assert items[5].trajectory.omega == pytest.approx(math.pi / 2, rel=1e-15)
    beat = 60.0 / 120.0
    for it in items:
        assert it.t0 == pytest.approx(it.beat * beat, abs=BEAT_ATOL)
        assert it.t_end == pytest.approx((it.beat + it.beats) * beat, abs=BEAT_ATOL)
    assert [it.beats for it in items] == [4, 8, 4, 8, 4, 8, 4]
    assert show.n_beats == 40 and show.duration == pytest.approx(20.0)
    # consecutive items meet exactly on the beat grid
    for a, b in zip(items[:-1], items[1:]):
        assert b.beat == a.beat + a.beats
    bounds = np.array(show.segment_boundaries())
    assert np.allclose(bounds / beat, np.round(bounds / beat), atol=BEAT_ATOL)


def test_lengths_off_the_beat_are_rejected():
    prim = side_to_side(0.5, 1.0)
    with pytest.raises(InvalidInput, match="whole number of beats"):
        Choreography([Segment(prim, 3, periods=1.5)], 120)  # 4.5 beats
    with pytest.raises(InvalidInput, match="whole number of beats"):
        Choreography([Segment(prim, 4, seconds=1.3)], 120)
    with pytest.raises(InvalidInput, match="exactly one of"):
        Segment(prim, 4, periods=1, beats=4)
    Choreography([Segment(prim, 4, seconds=1.5)], 120)  # 3 beats: fine


def test_segments_start_at_phase_zero():
    show = _show()
    for it, seg in zip([i for i in show.items() if i.kind == "segment"], show.segments):
        local = seg.local_primitive(show.bpm)
        tau = np.linspace(0, local.duration, 7)
        assert np.allclose(it.trajectory.derivatives(it.t0 + tau, 4), local.derivatives(tau, 4),
                           atol=SHIFT_ATOL)


def _jumps(traj: PiecewiseTrajectory):
    pieces = traj.pieces()
    for left, right in zip(pieces[:-1], pieces[1:]):
        t = right.t0
        yield t, left.derivatives(t, 4)[:, 0], right.derivatives(t, 4)[:, 0], left, right


@pytest.mark.parametrize("kw", [{}, {"lead_in_beats": 2, "lead_out_beats": 3}, {"transition_beats": 1}])
def test_transitions_are_continuous_through_snap(kw):
    show = _show(**kw)
    traj = show.trajectory()
    n = 0
    for t, left, right, lp, rp in _jumps(traj):
        scale = np.maximum(1.0, np.abs(left))
        assert np.all(np.abs(left - right) <= JOIN_RTOL * scale), (t, np.abs(left - right).max())
        # and so are the rotor forces, which depend on snap (eqs. 7-11)
        f_left = nominal_inputs(lp, FMA, t).motor_forces
        f_right = nominal_inputs(rp, FMA, t).motor_forces
        assert np.max(np.abs(f_left - f_right)) <= FORCE_JUMP_ATOL
        n += 1
    assert n == len(traj) - 1 == 4 + (2 if kw.get("lead_in_beats") else 0)


def test_lead_in_and_out_rest_at_the_ends():
    show = _show(lead_in_beats=4, lead_out_beats=4)
    traj = show.trajectory()
    d = traj.derivatives([traj.t0, traj.t_end], 4)
    assert np.allclose(d[1:], 0.0, atol=JOIN_RTOL)
    first = show.items()[1].trajectory
    assert np.allclose(d[0, 0], first.derivatives(first.t0, 0)[0, 0], atol=JOIN_RTOL)


def test_direct_join_needs_matching_states():
    prim = side_to_side(0.5, 1.0)
    same = Choreography([Segment(prim, 4, periods=1), Segment(prim, 4, periods=2)], 120,
                        transition_beats=0)
    assert len(same.trajectory()) == 2
    with pytest.raises(InvalidInput, match="do not meet through snap"):
        Choreography([Segment(prim, 4, periods=1), Segment(side_to_side(0.3, 1.0), 4, periods=1)], 120,
                     transition_beats=0).items()


# -- the report ----------------------------------------------------------------------------------------
def test_show_report_agrees_with_the_checker_on_every_part():
    show = _show(lead_in_beats=4, lead_out_beats=4)
    rep = run_show(show, FMA)
    assert rep.feasible
    for r in rep.items:
        again = check(r.item.trajectory, FMA, show.yaw)
        assert r.report.margin == pytest.approx(again.margin, abs=CLOSED_FORM_ATOL)
    # check() works unchanged on the whole show: its margin is the worst part's
    assert rep.show.margin == pytest.approx(min(r.report.margin for r in rep.items), abs=CLOSED_FORM_ATOL)
    text = str(rep)
    assert "FEASIBLE" in text and "transition 1->2" in text and "lead-out" in text
    d = rep.as_dict()
    assert d["feasible"] and len(d["items"]) == 7 and d["items"][2]["kind"] == "transition"


def test_sway_segment_thrust_matches_closed_form():
    show = _show()
    rep = run_show(show, FMA)
    sway = rep.items[0]
    a, w = 0.8, math.pi
    # side-to-side: f = sqrt(g^2 + (A W^2 cos W t)^2), largest A W^2 (eqs. 17, 22)
    assert sway.report.bound("thrust", "max").value == pytest.approx(math.hypot(G, a * w**2),
                                                                     abs=CLOSED_FORM_ATOL)


def test_infeasible_segment_is_caught():
    # 2.5 m at pi rad/s: A W^2 = 24.7 > sqrt(24^2 - g^2) = 21.9 m/s^2 (eq. 22)
    show = _show(amplitudes=(2.5, 0.8, 1.2))
    rep = run_show(show, FMA)
    assert not rep.feasible
    bad = [r.item.name for r in rep.infeasible]
    assert "sway" in bad and "circle" not in bad and "eight" not in bad
    sway = rep.segments()[0].report
    assert not sway.thrust_feasible
    assert "INFEASIBLE" in str(rep)


def test_infeasible_segment_is_repaired_in_place_and_the_show_rechecked():
    # sway at 2.5 m, pi rad/s: A W^2 = 24.7 > 21.9 m/s^2, infeasible by thrust (eq. 22). A repair
    # that keeps REPAIR_MARGIN of slack leaves room for the rebuilt transitions around it.
    show = _show(amplitudes=(2.5, 0.8, 1.2), transition_beats=6)
    before = run_show(show, FMA)
    assert not before.segments()[0].feasible
    rep = run_show(show, FMA, repair=True, margin=REPAIR_MARGIN)
    assert rep.original is not None and not rep.original.feasible
    assert [r.index for r in rep.repairs] == [0]
    fixed = rep.choreography.segments[0].local_primitive(show.bpm)
    assert fixed.omega == pytest.approx(math.pi, rel=1e-12)  # tempo fixed
    assert rep.segments()[0].feasible  # certified by the checker on the placed segment
    assert rep.feasible, str(rep)
    assert rep.choreography.segments[1] is show.segments[1]  # the others untouched
    assert "repaired segment 0" in str(rep)


# -- the problem file -------------------------------------------------------------------------------------
def _table(**over):
    t = {"bpm": 120, "transition_beats": 4, "segments": [
        {"name": "a", "beats_per_period": 4, "periods": 2,
         "primitive": {"library": "side_to_side", "amplitude": 0.5, "centre": [0, 0, 2]}},
        {"beats_per_period": 4, "beats": 8,
         "primitive": {"a0": [0, 0, 2], "a": [[0.5, 0, 0]], "b": [[0, 0.5, 0]]}},
    ]}
    t.update(over)
    return t


def test_load_show_builds_the_choreography():
    show = load_show(_table(), "x.toml")
    assert len(show.segments) == 2 and show.bpm == 120
    assert show.items()[2].trajectory.omega == pytest.approx(math.pi)


def test_load_show_errors_name_the_key_path():
    t = _table()
    t["segments"][1]["primitive"]["omega"] = 3.0
    with pytest.raises(ProblemFileError, match=r"show\.segments\[1\]\.primitive\.omega"):
        load_show(t, "x.toml")
    t = _table(colour="red")
    with pytest.raises(ProblemFileError, match=r"show\.colour.*unknown key"):
        load_show(t, "x.toml")
    t = _table()
    t["segments"][0]["periods"] = 1.3
    with pytest.raises(ProblemFileError, match=r"show\.segments\[0\]\.periods.*whole number of beats"):
        load_show(t, "x.toml")
    t = _table()
    t["segments"][0]["primitive"]["library"] = "moonwalk"
    with pytest.raises(ProblemFileError, match=r"segments\[0\]\.primitive\.library"):
        load_show(t, "x.toml")
    t = _table()
    t["segments"][0]["primitive"]["radius"] = 1.0
    with pytest.raises(ProblemFileError, match=r"segments\[0\]\.primitive\.radius.*unknown parameter"):
        load_show(t, "x.toml")
    t = _table(transition_beats=0)
    with pytest.raises(ProblemFileError, match=r"show\.transition_beats.*do not meet through snap"):
        load_show(t, "x.toml")
    t = _table()
    t["segments"][0]["tempo"] = 3
    with pytest.raises(ProblemFileError, match=r"show\.segments\[0\]\.tempo.*unknown key"):
        load_show(t, "x.toml")
    t = _table()
    t["segments"][1]["primitive"]["duration"] = 3
    with pytest.raises(ProblemFileError, match=r"segments\[1\]\.primitive\.duration"):
        load_show(t, "x.toml")
    t = _table()
    del t["bpm"]
    with pytest.raises(ProblemFileError, match=r"show\.bpm"):
        load_show(t, "x.toml")


def test_shipped_show_is_feasible_as_is():
    problem = quadopt.load_problem(ROOT / "problems" / "show_three_primitives.toml")
    rep = run_show(problem)
    assert rep.feasible, str(rep)
    assert rep.choreography.bpm == 120 and len(rep.choreography.segments) == 3


def test_show_figure_marks_every_boundary(tmp_path):
    from quadopt.plot.figures import save_figure
    from quadopt.plot.show import plot_show, plot_show_report

    show = _show(amplitudes=(2.5, 0.8, 1.2))
    rep = run_show(show, FMA)
    ax = plot_show(rep)
    boundaries = {round(float(line.get_xdata()[0]), 9) for line in ax.lines
                  if len(line.get_xdata()) == 2 and line.get_xdata()[0] == line.get_xdata()[1]}
    assert {round(t, 9) for t in show.segment_boundaries()} <= boundaries
    assert "INFEASIBLE" in ax.get_title()
    beats = ax.xaxis.get_minor_locator().tick_values(0, show.duration)  # beats on the minor ticks
    assert np.allclose(beats, show.beat_time(np.arange(show.n_beats + 1)), atol=BEAT_ATOL)
    fig = plot_show_report(show, FMA, title="demo")
    assert save_figure(fig, tmp_path / "show.png").stat().st_size > 0


def test_short_transitions_are_lengthened_until_certified():
    from quadopt.shows import lengthen_transitions

    show = _show(transition_beats=1)
    before = run_show(show, FMA)
    bad = [r.item.index for r in before.transitions() if not r.feasible]
    assert bad  # one beat is too abrupt for these joins
    # keep_timing=False: the end states stay, later segments move (keep_timing: test_show_workflow)
    longer, beats = lengthen_transitions(show, FMA, max_beats=12, keep_timing=False)
    after = run_show(longer, FMA)
    assert after.feasible, str(after)
    for i in bad:
        assert beats[i] is not None and beats[i] > 1
        # the shortest feasible length: one beat less still fails
        it = [t for t in longer.items() if t.kind == "transition" and t.index == i][0]
        shorter = transition(it.trajectory.derivatives(it.t0, 4)[:, 0],
                             it.trajectory.derivatives(it.t_end, 4)[:, 0], it.t0,
                             (beats[i] - 1) * longer.beat)
        assert not check(shorter, FMA).feasible
    assert all(r.item.beat == round(r.item.t0 / longer.beat) for r in after.items)


# -- yaw: per segment, transitions, the checker ------------------------------------------------------------
def _turning_show(**kw) -> Choreography:
    """The three primitives, turning: sway facing +x, circle a quarter turn round, eight swinging
    its heading +-0.6 rad (the shipped problems/show_turning.toml)."""
    c = (0.0, 0.0, 2.0)
    segs = [Segment(build("side_to_side", amplitude=0.8, omega=1.0, centre=c), 4, periods=2, name="sway"),
            Segment(build("circle", radius=0.8, omega=1.0, centre=c), 4, beats=8, name="circle",
                    yaw=math.pi / 2),
            Segment(build("figure_eight", size=1.2, omega=1.0, direction=(0, 1, 0), centre=c), 8,
                    periods=1, name="eight", yaw=FourierYaw(1.0, math.pi / 2, [0.0], [0.6]))]
    kw.setdefault("transition_beats", 4)
    return Choreography(segs, 120, **kw)


@pytest.mark.parametrize("kw", [{}, {"lead_in_beats": 2, "lead_out_beats": 3}, {"transition_beats": 1}])
def test_yaw_is_continuous_through_the_4th_derivative_at_joins(kw):
    show = _turning_show(**kw)
    traj, yaw = show.trajectory(), show.yaw_trajectory()
    assert yaw.breakpoints == traj.breakpoints  # the same pieces as the path
    jumps = yaw_jumps(yaw)
    assert jumps.shape == (len(traj) - 1, YAW_TRANSITION_ORDER + 1)
    assert np.all(jumps <= YAW_JOIN_RTOL), jumps.max()
    # and so are the rotor forces, each side computed from its own piece of path and yaw
    for (t, _, _, lp, rp), ly, ry in zip(_jumps(traj), yaw.pieces()[:-1], yaw.pieces()[1:]):
        f_left = nominal_inputs(lp, FMA, t, ly).motor_forces
        f_right = nominal_inputs(rp, FMA, t, ry).motor_forces
        assert np.max(np.abs(f_left - f_right)) <= FORCE_JUMP_ATOL
    # the show does turn: a quarter turn by the circle, a swing in the eight
    items = {it.name: it for it in show.items()}
    assert items["circle"].yaw.derivatives(items["circle"].t0, 0)[0, 0] == pytest.approx(math.pi / 2)
    eight = items["eight"]
    assert np.ptp(eight.yaw.derivatives(np.linspace(eight.t0, eight.t_end, 9), 0)[0]) == \
        pytest.approx(1.2)


def test_a_yaw_jump_at_a_join_would_be_caught():
    show = _turning_show()
    yaw = show.yaw_trajectory()
    pieces = list(yaw.pieces())
    k = [i for i, it in enumerate(show.items()) if it.kind == "transition"][0]
    it = show.items()[k]
    a, b = (it.yaw.derivatives(t, YAW_TRANSITION_ORDER)[:, 0] for t in (it.t0, it.t_end))
    # a transition that matches the yaw only through its 2nd derivative (degree 5): the 3rd and
    # 4th derivatives jump where it meets its neighbours, and the numeric test says so
    pieces[k] = yaw_transition(a[:3], b[:3], it.t0, it.t_end - it.t0)
    jumps = yaw_jumps(PiecewiseYaw(tuple(pieces)))
    assert np.all(jumps[:, :3] <= YAW_JOIN_RTOL)
    assert np.max(jumps[k - 1:k + 1, 3:]) > PLANTED_JUMP_FACTOR * YAW_JOIN_RTOL
    # a direct join (0 beats) between segments whose yaws differ is refused
    prim = side_to_side(0.5, 1.0)
    with pytest.raises(InvalidInput, match="yaws of segments 0 and 1 do not meet"):
        Choreography([Segment(prim, 4, periods=1), Segment(prim, 4, periods=1, yaw=0.3)], 120,
                     transition_beats=0).items()
    same = Choreography([Segment(prim, 4, periods=1, yaw=0.3), Segment(prim, 4, periods=1, yaw=0.3)],
                        120, transition_beats=0)
    assert np.all(yaw_jumps(same.yaw_trajectory()) == 0.0)


def test_segment_yaw_rides_on_the_tempo_from_phase_zero():
    show = _turning_show()
    eight = [it for it in show.items() if it.name == "eight"][0]
    w = eight.trajectory.omega  # the tempo's: 8 beats per period at 120 bpm = pi/2 rad/s
    assert w == pytest.approx(math.pi / 2, rel=1e-12)
    tau = np.linspace(0.0, eight.t_end - eight.t0, 7)
    got = eight.yaw.derivatives(eight.t0 + tau, 2)
    ref = [math.pi / 2 + 0.6 * np.sin(w * tau), 0.6 * w * np.cos(w * tau), -0.6 * w**2 * np.sin(w * tau)]
    assert np.allclose(got, ref, atol=SHIFT_ATOL)
    with pytest.raises(InvalidInput, match="Segment.yaw"):
        Segment(side_to_side(0.5, 1.0), 4, periods=1, yaw="north")


def test_checker_takes_the_show_yaw_piece_by_piece():
    show = _turning_show(lead_in_beats=4, lead_out_beats=4)
    rep = run_show(show, FMA)
    assert rep.feasible, str(rep)
    for r in rep.items:
        again = check(r.item.trajectory, FMA, r.item.yaw)
        assert r.report.margin == pytest.approx(again.margin, abs=CLOSED_FORM_ATOL)
    # check() on the whole show with the piecewise yaw in global time: the worst part's margin
    whole = check(show.trajectory(), FMA, show.yaw_trajectory())
    assert whole.margin == pytest.approx(min(r.report.margin for r in rep.items), abs=CLOSED_FORM_ATOL)
    assert rep.show.margin == pytest.approx(whole.margin, abs=CLOSED_FORM_ATOL)
    # the yaw matters: the same path with the show's constant yaw has another margin
    assert abs(check(show.trajectory(), FMA, 0.0).margin - whole.margin) > FORCE_JUMP_ATOL


def _hover_yaw_show(amplitude: float) -> Choreography:
    seg = Segment(hover((0.0, 0.0, 2.0)), 4, periods=2, name="turn on the spot",
                  yaw=FourierYaw(1.0, 0.0, [0.0], [amplitude]))
    return Choreography([seg], 120)


def test_yaw_demand_matches_the_hover_closed_form_and_an_infeasible_one_is_caught():
    # Hover with alpha = A sin(W t): w = (0, 0, alpha'), thrust g, tau_z / m = (Iz / m) alpha''
    # = k (f1 - f2 + f3 - f4) (eq. 11), f1 = f3, f2 = f4: f_{1,2} = g/4 +- (Iz/m) alpha'' / (4 k).
    # Rotor 1 or 2 reaches f_min at A* W^2 (Iz/m) / (4k) = g/4 - f_min.
    w = math.pi  # 4 beats per period at 120 bpm
    jz = FMA.inertia[2] / FMA.mass
    a_star = (G / 4 - FMA.f_min) * 4 * FMA.k / (jz * w**2)
    amp = 0.5 * a_star
    rep = run_show(_hover_yaw_show(amp), FMA)
    expected = G / 4 - jz * amp * w**2 / (4 * FMA.k) - FMA.f_min
    assert rep.show.motor_margin == pytest.approx(expected, abs=CLOSED_FORM_ATOL)
    assert rep.show.thrust_margin == pytest.approx(G - FMA.thrust_min, abs=CLOSED_FORM_ATOL)
    assert run_show(_hover_yaw_show(a_star * (1 - YAW_THRESHOLD_STEP)), FMA).feasible
    bad = run_show(_hover_yaw_show(a_star * (1 + YAW_THRESHOLD_STEP)), FMA)
    assert not bad.feasible and bad.show.thrust_feasible and not bad.show.motors_feasible
    assert bad.show.binding.bound == "min"
    # in a show: the same eight, swinging its heading fast (4th harmonic, 1 rad), is caught on
    # the segment while the path with the show's constant yaw passes
    c = (0.0, 0.0, 2.0)
    eight = build("figure_eight", size=1.2, omega=1.0, direction=(0, 1, 0), centre=c)
    calm = Choreography([Segment(eight, 8, periods=1, name="eight")], 120)
    wild = Choreography([Segment(eight, 8, periods=1, name="eight",
                                 yaw=FourierYaw(1.0, 0.0, [0.0] * 4, [0.0, 0.0, 0.0, 1.0]))], 120)
    assert run_show(calm, FMA).feasible
    rep = run_show(wild, FMA)
    assert not rep.feasible and [r.item.name for r in rep.infeasible] == ["eight"]
    assert rep.show.thrust_feasible and not rep.show.motors_feasible


def test_infeasible_turning_segment_is_repaired_with_its_yaw():
    # sway at 2.5 m, pi rad/s is infeasible by thrust (eq. 22) whatever the yaw; the repair in
    # place must certify its answer with the segment's own (swinging) yaw
    c = (0.0, 0.0, 2.0)
    yaw = FourierYaw(1.0, 0.3, [0.0], [0.2])
    show = Choreography([Segment(build("side_to_side", amplitude=2.5, omega=1.0, centre=c), 4,
                                 periods=2, name="sway", yaw=yaw),
                         Segment(build("circle", radius=0.8, omega=1.0, centre=c), 4, beats=8,
                                 name="circle")], 120, transition_beats=6)
    rep = run_show(show, FMA, repair=True, margin=REPAIR_MARGIN)
    assert rep.original is not None and not rep.original.feasible
    assert rep.feasible, str(rep)
    assert rep.choreography.segments[0].yaw is yaw  # the yaw is the choreographer's: kept
    seg = rep.segments()[0]
    assert check(seg.item.trajectory, FMA, seg.item.yaw).feasible


def test_load_show_reads_segment_yaw():
    t = _table()
    t["segments"][0]["yaw"] = 0.3
    t["segments"][1]["yaw"] = {"a0": 0.3, "a": [0.0], "b": [0.2]}
    show = load_show(t, "x.toml")
    assert show.segments[0].yaw == 0.3
    y = show.segments[1].yaw
    assert isinstance(y, FourierYaw) and y.omega == pytest.approx(math.pi) and y.b.tolist() == [0.2]
    assert np.all(yaw_jumps(show.yaw_trajectory()) <= YAW_JOIN_RTOL)
    t["segments"][1]["yaw"] = {"omega": math.pi, "a0": 0.3, "a": [0.0], "b": [0.2]}
    assert load_show(t, "x.toml").segments[1].yaw.omega == pytest.approx(math.pi)


@pytest.mark.parametrize("yaw, match", [
    ({"omega": 2.0, "a": [0.1], "b": [0.0]}, r"show\.segments\[1\]\.yaw\.omega.*disagrees with the tempo"),
    ({"period": 1.0, "a": [0.1], "b": [0.0]}, r"show\.segments\[1\]\.yaw\.period.*disagrees"),
    ({"a0": 0.3, "c": [0.1]}, r"show\.segments\[1\]\.yaw\.c"),
    ({"a": [0.1, 0.2], "b": [0.0]}, r"show\.segments\[1\]\.yaw\.b"),
    ("north", r"show\.segments\[1\]\.yaw.*number"),
    (True, r"show\.segments\[1\]\.yaw.*number"),
])
def test_load_show_segment_yaw_errors_name_the_key_path(yaw, match):
    t = _table()
    t["segments"][1]["yaw"] = yaw
    with pytest.raises(ProblemFileError, match=match):
        load_show(t, "x.toml")


def test_shipped_turning_show_is_feasible_and_turns():
    problem = quadopt.load_problem(ROOT / "problems" / "show_turning.toml")
    show = problem.show
    rep = run_show(problem)
    assert rep.feasible, str(rep)
    assert show.segments[1].yaw == pytest.approx(math.pi / 2)
    assert isinstance(show.segments[2].yaw, FourierYaw)
    yaw = show.yaw_trajectory()
    t = np.linspace(show.t0, show.t0 + show.duration, 401)
    assert np.max(np.abs(yaw.derivatives(t, 1)[1])) > 0.5  # rad/s: it does turn
    assert np.all(yaw_jumps(yaw) <= YAW_JOIN_RTOL)
    assert "circle, quarter turn: 1.571 rad" in str(rep)
