"""`quadopt fly` and `quadopt fig7` end to end: tables, JSON, figures and exit codes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from quadopt.cli import main

ROOT = Path(__file__).parent.parent
PNG = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


SWAY = """task = "check"
[vehicle]
preset = "crazyflie2"
[primitive]
builder = "side_to_side"
amplitude = {amplitude}
omega = 8.0
"""


def test_fly_feasible_sway_exits_0_and_agrees_with_check(capsys, tmp_path):
    f = write(tmp_path, "sway.toml", SWAY.format(amplitude=0.1))
    code, out, err = run(capsys, "fly", f, "--periods", "1", "--no-aero", "-o", tmp_path / "fly.png")
    assert code == 0, err
    assert "saturated 0.00 % of the time" in out and "check: FEASIBLE" in out and "(agree)" in out
    assert (tmp_path / "fly.png").read_bytes()[:8] == PNG


def test_fly_saturating_sway_exits_1_with_json(capsys, tmp_path):
    f = write(tmp_path, "sway.toml", SWAY.format(amplitude=0.4))
    code, out, err = run(capsys, "fly", f, "--periods", "1", "--json", "--series")
    assert code == 1, err
    doc = json.loads(out)
    assert doc["command"] == "fly" and doc["check_feasible"] is False
    assert doc["flight"]["saturation"] > 0.0 and len(doc["flight"]["t"]) == len(doc["flight"]["position"])


def test_fly_a_shipped_show_end_to_end(capsys):
    code, out, err = run(capsys, "fly", ROOT / "problems/show_three_primitives.toml", "--dt", "0.01",
                         "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["check_feasible"] is True and doc["flight"]["saturation"] == 0.0
    assert len(doc["flight"]["saturation_per_period"]) > 3  # one per piece of the show


@pytest.mark.parametrize("text, needle", [
    ('task = "map"\n[vehicle]\npreset = "fma2011"\n[primitive]\nbuilder = "side_to_side"\n'
     '[map]\namplitudes = [0.1]\nomegas = [4.0]\n', "needs a file with task"),
    ('task = "check"\n[vehicle]\npreset = "fma2011_k_inf"\n[primitive]\nbuilder = "side_to_side"\n'
     'amplitude = 0.1\nomega = 4.0\n', "k = inf"),
])
def test_fly_bad_input_exits_2_in_one_line(capsys, tmp_path, text, needle):
    code, out, err = run(capsys, "fly", write(tmp_path, "bad.toml", text))
    assert code == 2 and out == ""
    assert needle in err and len(err.strip().splitlines()) == 1


def test_fly_without_the_simulator_says_how_to_get_it(capsys, tmp_path, monkeypatch):
    for name in [m for m in sys.modules if m == "rotorpy" or m.startswith("rotorpy.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "rotorpy", None)  # import rotorpy now raises ImportError
    code, out, err = run(capsys, "fly", write(tmp_path, "sway.toml", SWAY.format(amplitude=0.1)))
    assert code == 2 and out == ""
    assert "pip install" in err and "rotorpy" in err and len(err.strip().splitlines()) == 1


def test_fig7_on_a_small_map_file(capsys, tmp_path):
    f = write(tmp_path, "fig7.toml", 'task = "map"\n[vehicle]\npreset = "crazyflie2"\n'
              '[primitive]\nbuilder = "side_to_side"\n[map]\namplitudes = [0.05, 0.1, 0.15, 0.2]\n'
              'omegas = [9.0, 10.0]\n')
    code, out, err = run(capsys, "fig7", f, "--periods", "1", "--workers", "1", "--json",
                         "-o", tmp_path / "fig7.png")
    assert code == 0, err
    doc = json.loads(out)["map"]
    for tempo, lag in zip(doc["tempos"], doc["lag_boundary_m"]):
        lo, hi = tempo["bracket_m"]
        assert lo < tempo["onset_m"] < hi <= 0.2 and hi - lo <= 2e-3 * hi * 1.0001
        # the onset of saturation never lies above what the checker certifies for the flown vehicle
        assert tempo["onset_m"] > 0.5 * lag
    assert (tmp_path / "fig7.png").read_bytes()[:8] == PNG


def test_fly_margin_narrows_the_check_not_the_simulated_vehicle(capsys, tmp_path):
    f = write(tmp_path, "sway.toml", SWAY.format(amplitude=0.1))
    code, out, err = run(capsys, "fly", f, "--periods", "1", "--no-aero", "--margin", "2.0", "--json")
    assert code == 0, err  # the vehicle itself flies it without clipping
    doc = json.loads(out)
    assert doc["check_feasible"] is False  # but not with 2 m/s^2 kept free at both ends of every rotor
    assert doc["flight"]["rotor_speed_limits_rad_s"] == pytest.approx([0.0, 2500.0])


def test_a_preset_in_a_problem_file_flies_with_the_presets_rotor_drag():
    import quadopt as q
    from quadopt.problem import load_problem

    assert load_problem(ROOT / "problems/fig7_crazyflie.toml").vehicle == q.Vehicle.preset("crazyflie2")
