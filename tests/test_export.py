"""Export: the Crazyflie piecewise-polynomial CSV (fit, write, read back, check what is flown) and
the sampled CSV of the nominal inputs."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

import quadopt
from quadopt import FourierYaw, Vehicle, check, hover, side_to_side
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import G
from quadopt.shows import Choreography, Segment
from quadopt.shows.export import (
    CRAZYFLIE_HEADER,
    CRAZYFLIE_MAX_PIECES,
    SAMPLE_COLUMNS,
    SAMPLE_HEADER,
    export_crazyflie,
    fit_crazyflie,
    flown_yaw,
    read_crazyflie_csv,
    sample_show,
    write_samples_csv,
)
from quadopt.shows.library import build
from quadopt.trajectories.piecewise import PiecewiseTrajectory, PolynomialPiece

FMA = Vehicle.preset("fma2011")
#: The fit's position tolerance asked for in these tests, m.
TOLERANCE = 1e-3
#: Samples per second for an independent measure of the flown error (denser than the fit's own).
VERIFY_RATE = 2000.0
#: The dense independent measure may find a peak the fit's grid (64 per piece) missed by this
#: factor at most (one smooth error bump per piece).
GRID_SLACK = 1.01
#: A polynomial of degree <= 7 is reproduced exactly by the degree-7 Hermite fit (round-off).
EXACT_ATOL = 1e-9
#: Derivatives 0..3 of the fit agree across knots (Hermite conditions through jerk), relative.
KNOT_RTOL = 1e-7
#: Rotor margins of the flown file against the show: the fit is within 1 mm in position, but
#: rotor forces depend on snap, which a degree-7 fit matches only approximately.
FLOWN_MARGIN_ATOL = 0.1
#: Closed forms of side-to-side (eqs. 25-29) against the sampled CSV (written with repr: exact).
CLOSED_FORM_ATOL = 1e-9
#: The fit's yaw tolerance asked for in these tests, rad (1 mrad, the default).
YAW_TOLERANCE = 1e-3
ROOT = Path(__file__).resolve().parents[1]


def _show(segments=3, lead=4) -> Choreography:
    c = (0.0, 0.0, 2.0)
    base = [Segment(build("side_to_side", amplitude=0.8, omega=1.0, centre=c), 4, periods=2, name="sway"),
            Segment(build("circle", radius=0.8, omega=1.0, centre=c), 4, beats=8, name="circle"),
            Segment(build("figure_eight", size=1.2, omega=1.0, direction=(0, 1, 0), centre=c), 8,
                    periods=1, name="eight")]
    segs = [base[i % 3] for i in range(segments)]
    return Choreography(segs, 120, transition_beats=4, lead_in_beats=lead, lead_out_beats=lead)


def _independent_error(source, flown) -> float:
    t = np.linspace(source.t0, source.t0 + source.duration, int(source.duration * VERIFY_RATE) + 1)
    return float(np.max(np.linalg.norm(source.derivatives(t, 0)[0] - flown.derivatives(t, 0)[0], axis=1)))


def test_crazyflie_round_trip_within_tolerance_and_checked(tmp_path):
    show = _show()
    out = export_crazyflie(show, tmp_path / "show.csv", FMA, tolerance=TOLERANCE)
    with (tmp_path / "show.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == CRAZYFLIE_HEADER
    assert rows[0][:3] == ["Duration", "x^0", "x^1"] and rows[0][-1] == "yaw^7" and len(rows[0]) == 33
    assert len(rows) - 1 == out.n_pieces
    durations = np.array([float(r[0]) for r in rows[1:]])
    assert durations.sum() == pytest.approx(show.duration, abs=1e-9)
    # the largest error the export reports is within tolerance, and an independent dense
    # evaluation of the polynomials read back agrees with it
    assert out.within_tolerance and out.max_error <= TOLERANCE
    indep = _independent_error(show.trajectory(), read_crazyflie_csv(tmp_path / "show.csv"))
    assert indep <= out.max_error * GRID_SLACK and indep <= TOLERANCE * GRID_SLACK
    # what the vehicle flies passes the checker, with margins near the show's own
    assert out.report is not None and out.report.feasible
    ref = check(show.trajectory(), FMA)
    assert out.report.margin == pytest.approx(ref.margin, abs=FLOWN_MARGIN_ATOL)
    assert out.n_pieces <= CRAZYFLIE_MAX_PIECES and out.uploads == 1
    assert "fits one upload" in str(out)
    assert out.as_dict()["max_error"] == out.max_error


def test_fit_is_continuous_through_jerk_at_every_knot():
    fit = fit_crazyflie(_show(), tolerance=TOLERANCE)
    pieces = fit.trajectory.pieces()
    assert all(p.degree == 7 for p in pieces)
    for left, right in zip(pieces[:-1], pieces[1:]):
        a = left.derivatives(right.t0, 3)[:, 0]
        b = right.derivatives(right.t0, 3)[:, 0]
        assert np.all(np.abs(a - b) <= KNOT_RTOL * np.maximum(1.0, np.abs(a)))


def test_low_degree_polynomial_is_exact_in_one_piece(tmp_path):
    c = np.zeros((6, 3))
    c[:, 0] = [0.1, 0.2, -0.3, 0.05, 0.01, -0.002]
    c[0, 2] = 1.5
    piece = PolynomialPiece(c, 0.0, 3.0)
    out = export_crazyflie(PiecewiseTrajectory((piece,)), tmp_path / "p.csv", yaw=0.3)
    assert out.n_pieces == 1 and out.max_error <= EXACT_ATOL
    back = read_crazyflie_csv(tmp_path / "p.csv")
    p = back.pieces()[0]
    assert np.allclose(p.coefficients[:6], c, atol=EXACT_ATOL)
    assert np.allclose(p.coefficients[6:], 0.0, atol=EXACT_ATOL)
    assert p.yaw[0] == 0.3 and np.all(p.yaw[1:] == 0)


def test_long_show_needs_more_than_one_upload(tmp_path):
    show = _show(segments=6)
    out = export_crazyflie(show, tmp_path / "long.csv", tolerance=TOLERANCE)
    assert out.n_pieces > CRAZYFLIE_MAX_PIECES
    assert out.uploads == math.ceil(out.n_pieces / CRAZYFLIE_MAX_PIECES) >= 2
    assert f"needs {out.uploads} uploads" in str(out)


def test_tighter_tolerance_means_more_pieces():
    loose = fit_crazyflie(_show(), tolerance=1e-2)
    tight = fit_crazyflie(_show(), tolerance=1e-4)
    assert tight.n_pieces > loose.n_pieces
    assert tight.max_error <= 1e-4 and loose.max_error <= 1e-2


def test_bad_files_are_rejected(tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text("Duration,x^0\n1,2\n")
    with pytest.raises(InvalidInput, match="header"):
        read_crazyflie_csv(f)
    f.write_text(",".join(CRAZYFLIE_HEADER) + "\n" + ",".join(["1"] * 5) + "\n")
    with pytest.raises(InvalidInput, match="line 2"):
        read_crazyflie_csv(f)
    f.write_text(",".join(CRAZYFLIE_HEADER) + "\n" + ",".join(["-1"] + ["0"] * 32) + "\n")
    with pytest.raises(InvalidInput, match="duration"):
        read_crazyflie_csv(f)


def test_sampled_csv_matches_the_side_to_side_closed_form(tmp_path):
    a, w = 0.6, 4.0
    prim = side_to_side(a, w).with_interval(0.0, 2 * math.pi / w)
    path = write_samples_csv(prim, FMA, tmp_path / "s.csv", rate=50.0)
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == SAMPLE_HEADER  # every column with its unit, then beat and item
    data = np.array([r[:len(SAMPLE_COLUMNS)] for r in rows[1:]], dtype=float)
    col = {n: data[:, i] for i, n in enumerate(SAMPLE_COLUMNS)}
    t = col["t"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(prim.duration) and np.allclose(np.diff(t)[:-1], 1 / 50)
    assert np.allclose(col["x"], a * np.cos(w * t), atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["vx"], -a * w * np.sin(w * t), atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["ax"], -a * w**2 * np.cos(w * t), atol=CLOSED_FORM_ATOL)
    # eqs. (25)-(29): f = g / cos(beta) = sqrt(g^2 + (A W^2 cos W t)^2), f2 = f4 = f / 4
    assert np.allclose(col["thrust"], np.hypot(G, a * w**2 * np.cos(w * t)), atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["f2"], col["thrust"] / 4, atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["f4"], col["thrust"] / 4, atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["f1"] + col["f2"] + col["f3"] + col["f4"], col["thrust"], atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["yaw"], 0.0) and np.allclose(col["wx"], 0.0, atol=CLOSED_FORM_ATOL)


def test_sample_show_covers_the_whole_show():
    show = _show()
    data = sample_show(show, FMA, rate=20.0)
    assert data.shape == (int(show.duration * 20) + 1, len(SAMPLE_COLUMNS))
    assert data[-1, 0] == pytest.approx(show.duration)
    assert np.all((data[:, 15:] >= FMA.f_min) & (data[:, 15:] <= FMA.f_max))  # the show is feasible


# -- yaw in the exports -------------------------------------------------------------------------------------
def _turning_show() -> Choreography:
    return quadopt.load_problem(ROOT / "problems" / "show_turning.toml").show


def _independent_yaw_error(source_yaw, flown_yaw_, t0, duration) -> float:
    t = np.linspace(t0, t0 + duration, int(duration * VERIFY_RATE) + 1)
    return float(np.max(np.abs(source_yaw.derivatives(t, 0)[0] - flown_yaw_.derivatives(t, 0)[0])))


def test_turning_show_yaw_round_trips_and_the_flown_show_passes_with_its_yaw(tmp_path):
    show = _turning_show()
    out = export_crazyflie(show, tmp_path / "turn.csv", FMA, tolerance=TOLERANCE,
                           yaw_tolerance=YAW_TOLERANCE)
    with (tmp_path / "turn.csv").open() as fh:
        rows = np.array(list(csv.reader(fh))[1:], dtype=float)
    yaw_cols = rows[:, 1 + 24:]
    assert np.ptp(yaw_cols[:, 0]) > 1.0 and np.any(yaw_cols[:, 1:] != 0)  # the file turns
    # the yaw read back is within its tolerance, by the export's measure and a dense one
    assert out.within_tolerance and out.max_yaw_error <= YAW_TOLERANCE
    back = read_crazyflie_csv(tmp_path / "turn.csv")
    fy = flown_yaw(back)
    assert fy.breakpoints == back.breakpoints
    indep = _independent_yaw_error(show.yaw_trajectory(), fy, show.t0, show.duration)
    assert indep <= out.max_yaw_error * GRID_SLACK and indep <= YAW_TOLERANCE * GRID_SLACK
    assert _independent_error(show.trajectory(), back) <= TOLERANCE * GRID_SLACK
    # what the vehicle flies, yaw included, passes the checker, near the show's own margin
    assert out.report is not None and out.report.feasible
    again = check(back, FMA, fy)
    assert again.margin == pytest.approx(out.report.margin, abs=CLOSED_FORM_ATOL)
    ref = check(show.trajectory(), FMA, show.yaw_trajectory())
    assert out.report.margin == pytest.approx(ref.margin, abs=FLOWN_MARGIN_ATOL)
    # and the yaw is what decides it: flown without its yaw, the margin moves by more than that
    assert abs(check(back, FMA, 0.0).margin - out.report.margin) > FLOWN_MARGIN_ATOL
    d = out.as_dict()
    assert d["max_yaw_error"] == out.max_yaw_error and d["yaw_tolerance"] == YAW_TOLERANCE
    assert "mrad" in str(out)


def test_yaw_fit_is_continuous_through_its_3rd_derivative_at_every_knot():
    fit = fit_crazyflie(_turning_show(), tolerance=TOLERANCE, yaw_tolerance=YAW_TOLERANCE)
    assert fit.max_yaw_error <= YAW_TOLERANCE
    pieces = fit.trajectory.pieces()
    assert all(p.yaw.size == 8 for p in pieces)
    for left, right in zip(pieces[:-1], pieces[1:]):
        a = left.yaw_derivatives(right.t0, 3)[:, 0]
        b = right.yaw_derivatives(right.t0, 3)[:, 0]
        assert np.all(np.abs(a - b) <= KNOT_RTOL * np.maximum(1.0, np.abs(a)))


def test_tighter_yaw_tolerance_means_more_pieces():
    show = _turning_show()
    loose = fit_crazyflie(show, tolerance=1e-2, yaw_tolerance=1e-2)
    tight = fit_crazyflie(show, tolerance=1e-2, yaw_tolerance=1e-6)
    assert tight.n_pieces > loose.n_pieces
    assert tight.max_yaw_error <= 1e-6 and tight.max_error <= 1e-2
    with pytest.raises(InvalidInput, match="yaw_tolerance"):
        fit_crazyflie(show, yaw_tolerance=0.0)


def _hover_yaw(amplitude: float) -> Choreography:
    # hover at 2 m while alpha = A sin(W t), W = pi rad/s (4 beats per period at 120 bpm)
    return Choreography([Segment(hover((0.0, 0.0, 2.0)), 4, periods=2, name="turn on the spot",
                                 yaw=FourierYaw(1.0, 0.0, [0.0], [amplitude]))], 120)


def test_sampled_csv_carries_the_yaw_and_matches_the_hover_closed_form(tmp_path):
    # Hover with alpha = A sin(W t): w = (0, 0, alpha'), thrust g, and from eq. (11)
    # tau_z / m = (Iz / m) alpha'' = k (f1 - f2 + f3 - f4) with f1 = f3, f2 = f4:
    # f_{1,3} = g/4 + (Iz/m) alpha'' / (4 k), f_{2,4} = g/4 - (Iz/m) alpha'' / (4 k).
    a, w = 0.5, math.pi
    show = _hover_yaw(a)
    path = write_samples_csv(show, FMA, tmp_path / "s.csv", rate=50.0)
    with path.open() as fh:
        rows = list(csv.reader(fh))
    data = np.array([r[:len(SAMPLE_COLUMNS)] for r in rows[1:]], dtype=float)
    col = {n: data[:, i] for i, n in enumerate(SAMPLE_COLUMNS)}
    t = col["t"]
    jz = FMA.inertia[2] / FMA.mass
    alpha_ddot = -a * w**2 * np.sin(w * t)
    assert np.allclose(col["yaw"], a * np.sin(w * t), atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["wz"], a * w * np.cos(w * t), atol=CLOSED_FORM_ATOL)
    assert np.allclose(col["thrust"], G, atol=CLOSED_FORM_ATOL)
    for f, sign in (("f1", 1), ("f2", -1), ("f3", 1), ("f4", -1)):
        assert np.allclose(col[f], G / 4 + sign * jz * alpha_ddot / (4 * FMA.k), atol=CLOSED_FORM_ATOL)


def test_infeasible_yaw_demand_is_caught_in_the_flown_file(tmp_path):
    # the rotor floor f_min is reached at A* W^2 (Iz/m) / (4k) = g/4 - f_min (closed form above)
    w = math.pi
    a_star = (G / 4 - FMA.f_min) * 4 * FMA.k / (FMA.inertia[2] / FMA.mass * w**2)
    ok = export_crazyflie(_hover_yaw(0.9 * a_star), tmp_path / "ok.csv", FMA)
    bad = export_crazyflie(_hover_yaw(1.1 * a_star), tmp_path / "bad.csv", FMA)
    assert ok.feasible and ok.within_tolerance
    assert bad.feasible is False and bad.within_tolerance
    assert bad.report.thrust_feasible and bad.report.binding.bound == "min"
