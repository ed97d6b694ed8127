"""Long shows: more than one upload is never a silent success; split parts round-trip through the
Crazyflie reader and, flown in sequence, are the fitted show."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quadopt import Vehicle
from quadopt.cli import main
from quadopt.problem import load_problem
from quadopt.shows import Choreography, Segment
from quadopt.shows.export import CRAZYFLIE_MAX_PIECES, fit_crazyflie, read_crazyflie_csv
from quadopt.shows.library import build
from quadopt.shows.uploads import PIECES_PER_PART, export_uploads, split_fit

FMA = Vehicle.preset("fma2011")
ROOT = Path(__file__).resolve().parents[1]
#: The CSV is written with repr (shortest exact round trip): read back, coefficients are identical.
EXACT = 0.0
#: Flown path against the show, m: the fit's 1 mm tolerance (the dense check may see a peak the
#: fit's 64-point grid missed by 1 %, as in test_export).
TOLERANCE = 1e-3


def _long_show() -> Choreography:
    c = (0.0, 0.0, 2.0)
    base = [Segment(build("side_to_side", amplitude=0.8, omega=1.0, centre=c), 4, periods=2),
            Segment(build("circle", radius=0.8, omega=1.0, centre=c), 4, beats=8),
            Segment(build("figure_eight", size=1.2, omega=1.0, direction=(0, 1, 0), centre=c), 8,
                    periods=1)]
    return Choreography([base[i % 3] for i in range(6)], 120, transition_beats=4, lead_in_beats=4,
                        lead_out_beats=4)


def test_a_long_show_is_split_and_every_part_round_trips(tmp_path):
    show = _long_show()
    fit = fit_crazyflie(show)
    assert fit.n_pieces > CRAZYFLIE_MAX_PIECES
    plan = export_uploads(show, tmp_path / "long.csv", FMA)
    assert len(plan.parts) == -(-fit.n_pieces // PIECES_PER_PART) >= 3
    fitted = fit.trajectory.pieces()
    k = 0
    for part in plan.parts:
        assert part.n_pieces <= PIECES_PER_PART
        back = read_crazyflie_csv(part.path, t0=part.t0)  # the Crazyflie reader, at its start time
        for p in back.pieces():
            q = fitted[k]
            assert p.t0 == pytest.approx(q.t0, abs=1e-9) and p.duration == q.duration
            assert np.max(np.abs(p.coefficients - q.coefficients)) == EXACT
            assert np.max(np.abs(p.yaw - q.yaw)) == EXACT
            k += 1
        # parts join where the previous ends, and the memory halves alternate
        assert part.trajectory_id == 1 + part.index % 2
        assert part.piece_offset == (part.index % 2) * PIECES_PER_PART
    assert k == len(fitted)
    for a, b in zip(plan.parts[:-1], plan.parts[1:]):
        assert b.t0 == pytest.approx(a.t0 + a.duration, abs=1e-9)
    t = np.linspace(show.t0, show.t0 + show.duration, 40001)
    err = np.linalg.norm(plan.flown.derivatives(t, 0)[0] - show.trajectory().derivatives(t, 0)[0], axis=1)
    assert np.max(err) <= TOLERANCE * 1.01
    assert plan.report is not None and plan.feasible
    doc = json.loads(plan.plan_path.read_text())
    assert [p["path"] for p in doc["parts"]] == [p.path.name for p in plan.parts]
    assert any("start_trajectory(1, relative=False)" in s for s in doc["how_to_fly"])


def test_split_fit_rejects_parts_larger_than_the_memory():
    fit = fit_crazyflie(_long_show())
    with pytest.raises(Exception, match="pieces_per_part"):
        split_fit(fit, CRAZYFLIE_MAX_PIECES + 1)
    parts = split_fit(fit, CRAZYFLIE_MAX_PIECES)
    assert sum(len(p.trajectory) for p in parts) == fit.n_pieces


def _long_file(tmp_path) -> Path:
    text = (ROOT / "problems" / "show_three_primitives.toml").read_text()
    extra = text[text.index("[[show.segments]]"):]
    f = tmp_path / "long.toml"
    f.write_text(text + "\n" + extra)  # six segments: some 45 pieces at 1 mm
    return f


def test_cli_refuses_a_show_longer_than_one_upload_with_exit_2_and_writes_nothing(tmp_path, capsys):
    f = _long_file(tmp_path)
    out = tmp_path / "long.csv"
    code = main(["show", str(f), "-o", str(out), "--csv", str(tmp_path / "samples.csv")])
    err = capsys.readouterr().err
    assert code == 2
    assert "Crazyflie holds 31" in err and "--split" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == [f]  # no partial output


def test_cli_split_writes_the_parts_and_how_to_fly_them(tmp_path, capsys):
    f = _long_file(tmp_path)
    code = main(["show", str(f), "-o", str(tmp_path / "long.csv"), "--split"])
    out = capsys.readouterr().out
    assert code == 0, out
    parts = sorted(tmp_path.glob("long.part*.csv"))
    assert len(parts) >= 3 and (tmp_path / "long.uploads.json").exists()
    assert "start_trajectory(2, relative=False)" in out
    assert not (tmp_path / "long.csv").exists()


def test_cli_a_looser_tolerance_can_make_a_show_fit_one_upload(tmp_path, capsys):
    f = _long_file(tmp_path)
    code = main(["show", str(f), "-o", str(tmp_path / "long.csv"), "--tolerance", "0.05"])
    out = capsys.readouterr().out
    show = load_problem(f).show
    assert fit_crazyflie(show).n_pieces > CRAZYFLIE_MAX_PIECES  # the premise: too long at 1 mm
    assert fit_crazyflie(show, tolerance=0.05).n_pieces <= CRAZYFLIE_MAX_PIECES
    assert code == 0, out
    assert "fits one upload" in out


def test_uncertified_parts_say_so_in_a_comment_the_readers_skip(tmp_path):
    # issue 14 item 9 for long shows: a part of an uncertified show is marked like a single file
    show = _long_show()
    plan = export_uploads(show, tmp_path / "given.csv", FMA, uncertified="the show's report is INFEASIBLE")
    assert plan.uncertified == "the show's report is INFEASIBLE"
    narrow = FMA.with_margin(fraction=0.3)  # a band this narrow: the show's moves saturate it
    tight = export_uploads(show, tmp_path / "flown.csv", narrow)
    assert tight.feasible is False and tight.uncertified.startswith("as flown (the parts read back)")
    ok = export_uploads(show, tmp_path / "ok.csv", FMA)
    assert ok.feasible and ok.uncertified is None
    for p in ok.parts:
        assert "UNCERTIFIED" not in p.path.read_text()
    for marked in (plan, tight):
        for part, clean in zip(marked.parts, ok.parts):
            assert "# UNCERTIFIED" in part.path.read_text()
            back, ref = read_crazyflie_csv(part.path, t0=part.t0), read_crazyflie_csv(clean.path, t0=clean.t0)
            for p, q in zip(back.pieces(), ref.pieces()):  # the same polynomials, only marked
                assert np.max(np.abs(p.coefficients - q.coefficients)) == EXACT
