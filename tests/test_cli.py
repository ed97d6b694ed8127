"""The quadopt command end to end: every shipped problem file, bad files, figures, CSV, JSON, the
repair round trip, the demo, and the console script itself."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import quadopt as q
from quadopt.cli import main
from quadopt.problem import load_problem

ROOT = Path(__file__).parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
#: The command each task runs, and extra arguments that keep the run short.
COMMAND = {"check": "check", "boundary": "boundary", "map": "map", "repair": "repair", "show": "show"}
#: Table I thrust boundary of the side-to-side motion (eq. 22): A W^2 = sqrt(24^2 - 9.81^2) m/s^2.
THRUST_BOUND = math.sqrt(24.0**2 - 9.81**2)
#: The boundary engineer certifies the thrust curve on the safe side of eq. (22) to ~1e-9 relative;
#: the CLI's JSON carries it unchanged.
RTOL_THRUST_CURVE = 1e-6
#: Fig. 1 margin from the checker (rotor 1 lower limit, 2.212 m/s^2), to the printed precision.
FIG1_MARGIN, ATOL_PRINTED = 2.212, 5e-4
#: The CSV writes floats with repr (exact round trip); the values are recomputed at the same times.
RTOL_CSV = 1e-14


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def expected_code(path: Path) -> int:
    """0 for feasible or done, 1 for an infeasible check/show, from the checker itself."""
    p = load_problem(path)
    if p.task == "check":
        return 0 if q.check(p.primitive, p.vehicle, p.yaw).feasible else 1
    if p.task == "show":
        from quadopt.shows import run_show

        return 0 if run_show(p.show, p.vehicle).feasible else 1
    return 0  # boundary, map: done; repair: the shipped repairs all succeed

def circle_thrust_limit_with_drag(vehicle: q.Vehicle, w: float) -> float:
    """Largest circle radius (m) the collective thrust allows at w (rad/s) with linear rotor drag.

    On a circle of radius A the acceleration (A w^2) and velocity (A w) are horizontal and
    perpendicular, so ``alpha = s_ddot + g e3 + d_xy s_dot`` has ``|alpha|^2 = A^2 w^2 (w^2 + d_xy^2)
    + g^2`` and ``z_b . s_dot = d_xy A^2 w^2 / |alpha|``; the thrust ``|alpha| + (d_z - d_xy) z_b . s_dot``
    (docs/flyable.md) is constant and increasing in A: solved for ``4 f_max``.
    """
    from scipy.optimize import brentq

    d_xy, d_z = vehicle.drag_force

    def thrust(a: float) -> float:
        norm = math.sqrt(a * a * w * w * (w * w + d_xy * d_xy) + 9.81**2)
        return norm + (d_z - d_xy) * d_xy * a * a * w * w / norm - vehicle.thrust_max

    return brentq(thrust, 0.0, 10.0 * vehicle.thrust_max / w**2, xtol=1e-15, rtol=1e-14)



@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.name)
def test_every_shipped_file_end_to_end(capsys, tmp_path, path):
    task = load_problem(path).task
    args = [COMMAND[task], path, "--json"]
    if task in ("boundary", "map", "check"):
        args += ["--csv", tmp_path / "out.csv"]
    if task in ("boundary", "map", "check"):
        args += ["-o", tmp_path / "fig.png"]
    if task == "repair":
        args += ["-o", tmp_path / "repaired.toml", "--figure", tmp_path / "fig.png"]
    code, out, err = run(capsys, *args)
    assert code == expected_code(path), err
    doc = json.loads(out)
    assert doc["command"] == COMMAND[task] and doc["file"] == str(path)
    for f in tmp_path.iterdir():
        assert f.stat().st_size > 0, f
    if task != "show":
        assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if task == "check":
        assert doc["report"]["feasible"] == (code == 0)
        assert len(doc["report"]["bounds"]) == 10
    if task == "map":
        fmap = np.array(doc["map"])
        assert fmap.shape == (len(doc["amplitudes"]), len(doc["omegas"]))
        assert set(np.unique(fmap)) <= {0, 1, 2}
        # every cell above the thrust boundary of eq. (22)/(32) is dark gray, and amplitude 0 is hover
        a, w = np.meshgrid(doc["amplitudes"], doc["omegas"], indexing="ij")
        beyond = a * w**2 > THRUST_BOUND * (1 + 1e-9)
        assert np.all(fmap[beyond] == 2)
        assert np.all(fmap[0] == 0)
        with (tmp_path / "out.csv").open(newline="") as fh:
            rows = list(csv.reader(fh))
        assert rows[0] == ["amplitude_m", "omega_rad_s", "class"] and len(rows) == fmap.size + 1
    if task == "boundary":
        w = np.array(doc["omegas"])
        # eq. (22)/(32) for the file's vehicle (Table I: THRUST_BOUND); with rotor drag the
        # circle's closed form below
        problem = load_problem(path)
        if problem.vehicle.has_drag:
            assert problem.primitive.a[0, 0] != 0.0 and problem.primitive.b[0, 1] != 0.0  # a circle
            want = [circle_thrust_limit_with_drag(problem.vehicle, x) for x in w]
        else:
            want = math.sqrt(problem.vehicle.thrust_max**2 - 9.81**2) / w**2
        np.testing.assert_allclose(doc["thrust_limit"], want, rtol=RTOL_THRUST_CURVE)
        assert np.all(np.array(doc["motor_limit"]) <= np.array(doc["thrust_limit"]))
    if task == "repair":
        assert doc["result"]["feasible"]
        again = load_problem(tmp_path / "repaired.toml")
        assert again.task == "check"
        rep = q.check(again.primitive, again.vehicle, again.yaw)
        assert rep.feasible
        assert rep.margin >= doc["result"]["margin"] - 1e-9  # the file keeps the certified slack


def test_check_table_is_readable(capsys):
    code, out, err = run(capsys, "check", ROOT / "problems/fig1_check.toml")
    assert code == 0 and err == ""
    lines = out.splitlines()
    verdict = [ln for ln in lines if ln.startswith("verdict:")]
    assert verdict and "FEASIBLE" in verdict[0] and "rotor 1 min" in verdict[0]
    assert float(verdict[0].split("margin ")[1].split()[0]) == pytest.approx(FIG1_MARGIN,
                                                                            abs=ATOL_PRINTED)
    rows = [ln for ln in lines if ln.strip().startswith(("thrust ", "rotor "))]
    assert len(rows) == 10 and sum("<- tightest" in r for r in rows) == 1


def test_infeasible_check_exits_1_and_marks_violations(capsys, tmp_path):
    fast = tmp_path / "fast.toml"
    fast.write_text((ROOT / "problems/repair_fig1_fast.toml").read_text()
                    .replace('task = "repair"', 'task = "check"').replace("[repair]", "[check]")
                    .replace('fixed = ["omega"]', "").replace("margin = 0.0", ""))
    code, out, _ = run(capsys, "check", fast)
    assert code == 1
    assert "INFEASIBLE" in out and out.count("VIOLATED") >= 1


def test_check_csv_has_the_nominal_inputs(capsys, tmp_path):
    out_csv = tmp_path / "inputs.csv"
    code, _, _ = run(capsys, "check", ROOT / "problems/fig1_check.toml", "--csv", out_csv)
    assert code == 0
    data = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    p = q.figure1()
    ni = q.nominal_inputs(p, q.Vehicle.preset("fma2011"), data[:, 0])
    np.testing.assert_allclose(data[:, 5:9], ni.motor_forces, rtol=RTOL_CSV)
    np.testing.assert_allclose(data[:, 1:4], p.derivatives(data[:, 0], 0)[0], rtol=RTOL_CSV)


@pytest.mark.parametrize("ext, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_figure_format_follows_extension(capsys, tmp_path, ext, magic):
    out = tmp_path / f"fig{ext}"
    code, _, _ = run(capsys, "plot", ROOT / "problems/fig1_check.toml", "-o", out)
    assert code == 0
    assert out.read_bytes()[: len(magic)] == magic


def test_plot_of_a_repair_file(capsys, tmp_path):
    out = tmp_path / "rep.png"
    code, stdout, _ = run(capsys, "plot", ROOT / "problems/repair_side_to_side.toml", "-o", out)
    assert code == 0 and out.stat().st_size > 0 and str(out) in stdout


BAD_FILES = [
    ('task = "check"\n[vehicle]\npreset = "fma2011"\n[primitive]\nomega = 1.0\na = [[1, 2]]\n',
     "primitive.a[0]", "expected a list of 3 numbers"),
    ('task = "check"\nvehicle = "fma2011"\n[primitive]\nbuilder = "circle"\nradius = 1.0\nomega = 1\n'
     "speed = 2\n", "primitive.speed", "unknown key"),
    ('task = "check"\n[primitive]\nbuilder = "figure1"\n', "vehicle", "missing"),
    ('task = "check"\nvehicle = "fma2011"\n[primitive]\nbuilder = "figure1"\nperiod = "slow"\n',
     "primitive.period", "expected a number > 0"),
]


@pytest.mark.parametrize("text, key, words", BAD_FILES, ids=[b[1] for b in BAD_FILES])
def test_bad_file_exits_2_with_one_line(capsys, tmp_path, text, key, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, out, err = run(capsys, "check", path)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert str(path) in err and key in err and words in err


def test_wrong_task_for_command(capsys):
    code, _, err = run(capsys, "map", ROOT / "problems/fig1_check.toml")
    assert code == 2 and "task = 'check'" in err and "quadopt map" in err


def test_bad_figure_extension(capsys, tmp_path):
    code, _, err = run(capsys, "check", ROOT / "problems/fig1_check.toml", "-o", tmp_path / "f.jpg")
    assert code == 2 and ".png" in err and len(err.strip().splitlines()) == 1


def test_missing_file_and_bad_usage(capsys, tmp_path):
    code, _, err = run(capsys, "check", tmp_path / "nothere.toml")
    assert code == 2 and "cannot read the file" in err
    code, _, err = run(capsys, "frobnicate")
    assert code == 2 and "invalid choice" in err


@pytest.mark.parametrize("command", ["check", "boundary", "map", "repair", "plot", "show", "tempo", "beats",
                                     "demo"])
def test_help_has_an_example(capsys, command):
    code, out, _ = run(capsys, command, "--help")
    assert code == 0 and "example:" in out and f"quadopt {command}" in out


def test_progress_bar_goes_to_stderr(capsys):
    code, out, err = run(capsys, "boundary", ROOT / "problems/boundary_side_to_side.toml", "--progress")
    assert code == 0
    assert "boundary [" in err and "19/19" in err
    assert "omega [rad/s]" in out


def test_demo_into_a_folder(capsys, tmp_path):
    out_dir = tmp_path / "demo"
    code, out, err = run(capsys, "demo", "-o", out_dir, "--no-progress")
    assert code == 0, out + err
    names = {p.name for p in out_dir.iterdir()}
    assert {"fig1_check.png", "fig4_side_to_side.png", "fig5_circle.png", "fig6_circle_k_inf.png",
            "fig1_fast_repair.png", "fig1_fast_repaired.toml", "summary.md"} <= names
    for p in out_dir.iterdir():
        assert p.stat().st_size > 0
    assert str(out_dir.resolve()) in out
    summary = (out_dir / "summary.md").read_text()
    assert "FEASIBLE" in summary and "Fig. 5" in summary and "Not run" not in summary
    repaired = load_problem(out_dir / "fig1_fast_repaired.toml")
    assert repaired.primitive.period == pytest.approx(4.0, rel=1e-12)
    assert q.check(repaired.primitive, repaired.vehicle).feasible


def test_console_script_and_module_entry_points(tmp_path):
    exe = shutil.which("quadopt", path=str(Path(sys.executable).parent))
    assert exe is not None, "the console script `quadopt` is not installed next to this python"
    res = subprocess.run([exe, "check", str(ROOT / "problems/fig1_check.toml"), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["report"]["feasible"] is True
    res = subprocess.run([sys.executable, "-m", "quadopt", "check", str(tmp_path / "none.toml")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "cannot read the file" in res.stderr


def test_show_export_reports_what_the_vehicle_would_fly(capsys, tmp_path):
    out = tmp_path / "cf.csv"
    code, text, _ = run(capsys, "show", str(ROOT / "problems" / "show_three_primitives.toml"), "-o", str(out))
    assert code == 0 and out.stat().st_size > 0
    assert "as flown (read back from the file): FEASIBLE" in text
    assert "largest position error" in text and "upload" in text
    code, text, _ = run(capsys, "show", str(ROOT / "problems" / "show_three_primitives.toml"), "-o", str(out),
                        "--json")
    doc = json.loads(text)
    assert doc["export"]["report"]["feasible"] is True
    assert doc["export"]["max_error"] <= doc["export"]["tolerance"]


def test_show_honours_the_files_top_level_yaw(capsys, tmp_path):
    src = (ROOT / "problems" / "show_three_primitives.toml").read_text()
    turned = tmp_path / "turned.toml"
    turned.write_text("yaw = 1.4\n" + src)
    _, plain, _ = run(capsys, "show", str(ROOT / "problems" / "show_three_primitives.toml"), "--json")
    _, yawed, _ = run(capsys, "show", str(turned), "--json")
    m_plain, m_yawed = (json.loads(doc)["report"]["margin"] for doc in (plain, yawed))
    chor = q.run_show(load_problem(turned))
    assert chor.choreography.yaw == pytest.approx(1.4)
    assert m_yawed == pytest.approx(chor.margin, abs=1e-12)
    assert abs(m_yawed - m_plain) > 1e-3  # the yaw changes the rotor forces (k = 0.016 m)


def test_tempo_answers_what_may_i_do_at_120_bpm(capsys):
    # --envelope none: the paper's answer, the rotor limits alone (the default is the show envelope)
    code, text, _ = run(capsys, "tempo", "120", "--json", "--envelope", "none")
    assert code == 0
    doc = json.loads(text)
    assert doc["bpm"] == 120 and {a["name"] for a in doc["answers"]} >= {"side_to_side", "circle"}
    side = next(a for a in doc["answers"] if a["name"] == "side_to_side")
    # 120 bpm at 4 beats per period is omega = pi rad/s; the size is certified by the checker
    assert side["omega_rad_s"] == pytest.approx(math.pi)
    assert q.check(q.side_to_side(side["max_size_m"] * (1 - 1e-6), math.pi), "fma2011").feasible
    assert not q.check(q.side_to_side(side["max_size_m"] * (1 + 1e-4), math.pi), "fma2011").feasible
    code, text, _ = run(capsys, "tempo", "120", "--envelope", "none")
    assert code == 0 and "side_to_side" in text and "certified" in text
    code, _, err = run(capsys, "tempo", "120", "--vehicle", "nope")
    assert code == 2 and "--vehicle" in err


#: max_size_at_tempo's certificate: the checker accepts the answer and rejects it times (1 + 1e-6)
#: (BoundarySettings.rtol_certify), so the answer lies within this below the true largest size.
RTOL_TEMPO_CERTIFY = 1e-6
#: A W^2 evaluated in floating point: a few ulps.
RTOL_ROUNDOFF = 1e-12


def test_tempo_defaults_to_the_show_envelope(capsys):
    """`quadopt tempo 120` on the Crazyflie is a show designer's question: its default envelope is
    the preset's and Skybrush's show limits, so the side-to-side sway is bound by the 4 m/s^2
    acceleration limit, not by the rotors (1.66 m at 5.2 m/s, 16 m/s^2 and 59 deg of tilt before).

    Closed form: x = A cos(W t) has |x''| <= A W^2, reached at the turning points; 120 bpm at 4
    beats per period is a 2 s period, W = pi rad/s, so A W^2 = 4 m/s^2 gives A = 4 / pi^2 m. Its
    peak speed A W = 4 / pi = 1.27 m/s is under 8 m/s, its tilt atan(4 / g) = 22 deg, and its body
    rates are far below the gyro's 2000 deg/s: the acceleration binds alone."""
    code, text, _ = run(capsys, "tempo", "120", "--vehicle", "crazyflie2", "--json")
    assert code == 0
    doc = json.loads(text)
    env = q.Envelope.preset("crazyflie2").merged(q.Envelope.show_defaults()).motion()
    assert doc["envelope"] == dataclasses.asdict(env)
    side = next(a for a in doc["answers"] if a["name"] == "side_to_side")
    exact = 4.0 / math.pi**2
    assert side["omega_rad_s"] == pytest.approx(math.pi)
    assert exact * (1 - RTOL_TEMPO_CERTIFY) <= side["max_size_m"] <= exact
    assert side["binding"] == "envelope: acceleration max 4"
    # independent of the checker's rows: the sampled acceleration of the answer, at its peak t = 0
    t = np.linspace(0.0, 2.0, 20001)
    accel = q.side_to_side(side["max_size_m"], math.pi).derivatives(t, 2)[2, :, 0]
    assert np.abs(accel).max() <= 4.0 * (1 + RTOL_ROUNDOFF)
    assert not q.check(q.side_to_side(exact * (1 + 1e-4), math.pi), "crazyflie2", envelope=env).feasible
    # the paper's envelope-free answer is far larger (the rotors bind), and says so
    code, text, _ = run(capsys, "tempo", "120", "--vehicle", "crazyflie2", "--json", "--envelope", "none")
    free = next(a for a in json.loads(text)["answers"] if a["name"] == "side_to_side")
    # 1.62 m with rotor drag in the physics (A W^2 = 16 m/s^2): the rotors bind there, not 4 m/s^2
    assert json.loads(text)["envelope"] is None and free["max_size_m"] > 3 * exact
    assert not free["binding"].startswith("envelope")
    code, text, _ = run(capsys, "tempo", "120", "--vehicle", "crazyflie2")
    assert code == 0 and "acceleration max 4" in text


# -- issue 10: a reserve on every command, and both boundaries for a lagging vehicle -------------------
def test_margin_option_narrows_every_limit(capsys):
    fig1 = ROOT / "problems" / "fig1_check.toml"
    _, plain, _ = run(capsys, "check", fig1, "--json")
    code, reserved, _ = run(capsys, "check", fig1, "--json", "--margin", "0.5")
    m0, m1 = (json.loads(d)["report"]["margin"] for d in (plain, reserved))
    assert code == 0
    assert m1 == pytest.approx(m0 - 0.5, abs=1e-9)  # Fig. 1 is bound by a rotor: 0.5 m/s^2 less
    code, _, err = run(capsys, "check", fig1, "--margin", "3.0")  # 4 (f_min + 3) > g: no band
    assert code == 2 and "margin" in err and err.count("\n") == 1


def test_vehicle_option_flies_the_file_on_a_preset(capsys, tmp_path):
    """--vehicle replaces the file's [vehicle] by a preset (the file's margin still narrows it):
    the verdict is the checker's on that preset; a show or an unknown preset is refused in one line."""
    fig1 = ROOT / "problems" / "fig1_check.toml"
    code, out, _ = run(capsys, "check", fig1, "--json", "--vehicle", "crazyflie2")
    cf2 = q.Vehicle.preset("crazyflie2")
    ref = q.check(load_problem(fig1).primitive, cf2)
    assert code == 0 and json.loads(out)["report"]["margin"] == pytest.approx(ref.margin, rel=1e-12)
    code, out, _ = run(capsys, "check", fig1, "--vehicle", "crazyflie2")
    assert "vehicle crazyflie2: " in out and "motor lag tau = 72 ms, rotor drag; yaw 0 rad (heading)" in out
    assert "rotor 2 command max  " in out  # the wider rows keep the table's columns
    reserved = tmp_path / "reserved.toml"
    reserved.write_text("margin = 0.25\n" + fig1.read_text())
    assert load_problem(reserved, vehicle="crazyflie2").vehicle == cf2.with_margin(0.25)
    code, _, err = run(capsys, "check", fig1, "--vehicle", "nope")
    assert code == 2 and "--vehicle" in err
    code, _, err = run(capsys, "plot", ROOT / "problems" / "show_turning.toml", "--vehicle", "crazyflie2",
                       "-o", tmp_path / "s.png")
    assert code == 2 and "--vehicle" in err and err.count("\n") == 1 and not (tmp_path / "s.png").exists()


def test_problem_file_margin_narrows_the_vehicle(tmp_path):
    from quadopt.errors import ProblemFileError
    from quadopt.problem import loads_problem

    text = (ROOT / "problems" / "fig1_check.toml").read_text()
    p = loads_problem("margin = 0.25\n" + text)
    assert p.margin == 0.25 and p.vehicle == q.Vehicle.preset("fma2011").with_margin(0.25)
    with pytest.raises(ProblemFileError, match="margin"):
        loads_problem("margin = 2.5\n" + text)
    line = 'preset = "fma2011"  # Table I'
    assert line in text
    lag = loads_problem(text.replace(line, line + '\ntau = 0.05\nyaw_convention = "heading"\nk_eta = 1e-5'))
    assert (lag.vehicle.tau, lag.vehicle.yaw_convention, lag.vehicle.k_eta) == (0.05, "heading", 1e-5)
    with pytest.raises(ProblemFileError, match="yaw_convention"):
        loads_problem(text.replace(line, line + '\nyaw_convention = "xyz"'))


def test_boundary_of_a_lagging_vehicle_gives_both_curves(capsys, tmp_path):
    code, out, _ = run(capsys, "boundary", ROOT / "problems" / "crazyflie_circle_lag.toml", "--json",
                       "-o", tmp_path / "b.png")
    doc = json.loads(out)
    lag, paper = np.array(doc["motor_limit"]), np.array(doc["paper_motor_limit"])
    assert code == 0 and np.all(lag < paper)
    # the gap grows with the tempo: the command is f + (tau/2) f', and f' grows with omega
    ratio = lag / paper
    assert ratio[-1] < ratio[0] - 0.1


#: What `quadopt repair` has no use for: plotting, the cvxpy modelling layer (and the scipy it
#: pulls in), the parallel and simulator extras, audio. Each costs a cold process 0.1-0.8 s.
UNUSED_BY_REPAIR = ("matplotlib", "cvxpy", "scipy", "dask", "rotorpy", "librosa", "soundfile",
                    "pandas", "sympy")


def test_cli_repair_imports_nothing_it_does_not_use():
    code = ("import contextlib, io, sys\n"
            "from quadopt.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    code = main(['repair', 'problems/repair_fig1_fast.toml'])\n"
            "assert code == 0 and 'verdict: FEASIBLE' in out.getvalue(), out.getvalue()\n"
            f"loaded = sorted({{m.split('.')[0] for m in sys.modules}} & set({UNUSED_BY_REPAIR!r}))\n"
            "print(' '.join(loaded))\n")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    env["PYTHONPATH"] = str(ROOT / "src")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == []


#: The CLI's paper curve and the reference are the same certified computation on the same vehicle
#: value (deterministic solvers and bisection), so they agree to rounding.
RTOL_SAME_COMPUTATION = 1e-12
#: The rotor drag moves the Crazyflie circle's boundary by 0.2-0.3 % (benchmarks/results/fly.md),
#: a thousand times the boundary's certification tolerance (rtol_certify = 1e-6).
RTOL_DRAG_VISIBLE = 1e-3


def test_the_paper_curve_is_the_paper_model_without_lag_and_drag(capsys):
    """`quadopt boundary`'s dotted curve is the paper's model: no motor lag AND no rotor drag (the
    yaw convention kept), not the vehicle with only its lag removed."""
    code, out, _ = run(capsys, "boundary", ROOT / "problems" / "crazyflie_circle_lag.toml", "--json")
    doc = json.loads(out)
    assert code == 0
    problem = load_problem(ROOT / "problems" / "crazyflie_circle_lag.toml")
    cf2, omegas = problem.vehicle, np.array(doc["omegas"])
    assert cf2 == q.Vehicle.preset("crazyflie2") and cf2.has_drag and cf2.has_lag
    bare = q.trace_boundary(problem.primitive, cf2.replace(tau=0.0, rotor_drag=False), omegas).motor_limit
    np.testing.assert_allclose(doc["paper_motor_limit"], bare, rtol=RTOL_SAME_COMPUTATION)
    drag_kept = q.trace_boundary(problem.primitive, cf2.replace(tau=0.0), omegas).motor_limit
    assert np.all(np.abs(drag_kept / bare - 1.0) > RTOL_DRAG_VISIBLE)
    code, out, _ = run(capsys, "boundary", ROOT / "problems" / "crazyflie_circle_lag.toml")
    assert "paper's model of the vehicle (no motor lag, no rotor drag; heading yaw kept)" in out


# -- issue 15: --tolerance is named as the flag, with its range --------------------------------------
@pytest.mark.parametrize("value", ["-1", "0", "nan", "inf", "1e9", "1e-7"])
@pytest.mark.parametrize("extra", [("--repair",), ("-o", "out.csv"), ("--repair", "-o", "out.csv")])
def test_a_bad_tolerance_names_the_flag_and_its_range(capsys, tmp_path, value, extra):
    # an infeasible show, so that --repair would reach the repair's own fit_tolerance check
    src = (ROOT / "problems" / "show_three_primitives.toml").read_text()
    f = tmp_path / "wide.toml"
    f.write_text(src.replace("amplitude = 0.8", "amplitude = 3.0"))
    argv = [a if a != "out.csv" else str(tmp_path / a) for a in extra]
    code, out, err = run(capsys, "show", f, "--tolerance", value, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"quadopt: error: --tolerance {float(value):g}: ")
    assert "fit_tolerance" not in err and "[1e-06, 0.1] m" in err
    assert not (tmp_path / "out.csv").exists()
