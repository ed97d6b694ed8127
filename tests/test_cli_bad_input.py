"""The command line on bad input (issue 12): exit 2, one line on stderr naming the file and the key
path, no traceback, and no file left behind; outputs appear only whole and only on success."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from quadopt.cli import main

ROOT = Path(__file__).parent.parent
FIG1 = ROOT / "problems" / "fig1_check.toml"
SHOW = ROOT / "problems" / "show_three_primitives.toml"
#: A bad-input run must answer well within this (s); a hang (a FIFO read) is what it guards against.
TIMEOUT_S = 60


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line(code: int, err: str, *needles: str) -> str:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err, err
    for n in needles:
        assert n in lines[0], err
    return lines[0]


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


BOUNDARY = """task = "boundary"
vehicle = "fma2011"
[primitive]
builder = "side_to_side"
[boundary]
omegas = {start = 1.0, stop = STOP, num = 3}
"""


@pytest.mark.parametrize("stop", ["1e308", "2e6"])
def test_omegas_beyond_the_range_name_the_key(capsys, tmp_path, stop):
    p = write(tmp_path, "b.toml", BOUNDARY.replace("STOP", stop))
    assert_one_line(*run(capsys, "boundary", p)[::2], str(p), "boundary.omegas", "rad/s")


def test_a_huge_coefficient_with_a_figure_names_the_key_and_writes_nothing(capsys, tmp_path):
    p = write(tmp_path, "c.toml", 'task = "check"\nvehicle = "fma2011"\n[primitive]\nomega = 1.0\n'
                                  'a = [[1e308, 0, 0]]\n')
    code, _, err = run(capsys, "check", p, "-o", tmp_path / "fig.png")
    assert_one_line(code, err, str(p), "primitive.a")
    assert not (tmp_path / "fig.png").exists()


def test_repair_margin_too_large_names_the_key(capsys, tmp_path):
    p = write(tmp_path, "m.toml", 'task = "repair"\nvehicle = "fma2011"\n[primitive]\n'
                                  'builder = "side_to_side"\namplitude = 3.0\nomega = 6.0\n'
                                  '[repair]\nmargin = 7\n')
    assert_one_line(*run(capsys, "repair", p)[::2], str(p), "repair.margin", "2.283")


@pytest.mark.parametrize("bpm", ["1e308", "1e-300"])
def test_tempo_out_of_range_is_one_line_about_the_tempo(capsys, bpm):
    line = assert_one_line(*run(capsys, "tempo", bpm)[::2], "tempo", "bpm")
    assert "yaw" not in line


@pytest.mark.parametrize("argv,leftover", [
    (["check", FIG1, "--csv", "d.csv", "-o", "f.xyz"], ["d.csv", "f.xyz"]),
    (["check", FIG1, "--csv", "d.csv", "-o", "d.csv"], ["d.csv"]),
    (["repair", FIG1, "-o", "r.png"], ["r.png"]),
    (["repair", FIG1, "-o", "r.toml", "--figure", "f.xyz"], ["r.toml", "f.xyz"]),
    (["plot", FIG1, "-o", "fig.bmpx"], ["fig.bmpx"]),
    (["map", ROOT / "problems" / "fig4_side_to_side.toml", "--csv", "m.csv", "-o", "m.bmpx"],
     ["m.csv", "m.bmpx"]),
])
def test_bad_output_options_are_refused_before_any_work(capsys, tmp_path, monkeypatch, argv, leftover):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv)
    assert_one_line(code, err)
    assert sorted(os.listdir(tmp_path)) == [], os.listdir(tmp_path)
    assert out == ""  # refused before the check ran


def test_repair_onto_its_own_input_is_refused(capsys, tmp_path):
    p = tmp_path / "intent.toml"
    p.write_bytes(FIG1.read_bytes())
    before = p.read_bytes()
    assert_one_line(*run(capsys, "repair", p, "-o", p)[::2], "input file")
    assert p.read_bytes() == before


def test_outputs_appear_whole_and_leave_no_temporary_files(capsys, tmp_path):
    code, _, err = run(capsys, "check", FIG1, "--csv", tmp_path / "d.csv", "-o", tmp_path / "f.svg")
    assert code == 0, err
    assert sorted(os.listdir(tmp_path)) == ["d.csv", "f.svg"]
    assert (tmp_path / "d.csv").read_text().startswith("t_s,")


def _show_with(tmp_path: Path, old: str, new: str) -> Path:
    text = SHOW.read_text(encoding="utf-8")
    assert old in text
    return write(tmp_path, "show.toml", text.replace(old, new, 1))


def test_a_show_tempo_beyond_the_range_names_the_segment(capsys, tmp_path):
    p = _show_with(tmp_path, "bpm = 120", "bpm = 1e308")
    code, _, err = run(capsys, "show", p, "--csv", tmp_path / "s.csv")
    assert_one_line(code, err, str(p), "show.segments[0]")
    assert not (tmp_path / "s.csv").exists()


def test_a_utf8_bom_is_accepted_by_the_command(capsys, tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + FIG1.read_bytes())
    code, out, err = run(capsys, "check", p)
    assert code == 0 and "FEASIBLE" in out, err


@pytest.mark.parametrize("raw,says", [
    (FIG1.read_text(encoding="utf-8").encode("utf-16"), "UTF-16"),
    (b'task = "check"\ntitle = "caf\xe9"\n', "not UTF-8"),
    (bytes(range(256)) * 10, "not UTF-8"),
    (b'task = "check"\na = ' + b"[" * 10_000 + b"]" * 10_000, "nested too deeply"),
])
def test_files_that_are_not_utf8_toml_are_one_line(capsys, tmp_path, raw, says):
    p = tmp_path / "bad.toml"
    p.write_bytes(raw)
    assert_one_line(*run(capsys, "check", p)[::2], str(p), says)


def _cli(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT / "src"))
    return subprocess.run([sys.executable, "-m", "quadopt", *argv], capture_output=True, text=True,
                          timeout=TIMEOUT_S, cwd=cwd, env=env)


def test_devices_and_fifos_are_refused_without_hanging(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for path, says in ((fifo, "FIFO"), ("/dev/zero", "device"), (tmp_path, "directory")):
        r = _cli("check", str(path), cwd=tmp_path)
        assert_one_line(r.returncode, r.stderr, str(path), says)


@pytest.mark.parametrize("old,new,key", [
    ("periods = 2", "periods = 1e308", "show.segments[0].periods"),  # OverflowError before
    ('library = "side_to_side"', 'library = ["side_to_side"]', "show.segments[0].primitive.library"),
])
def test_show_values_that_crashed_name_their_key(capsys, tmp_path, old, new, key):
    p = _show_with(tmp_path, old, new)
    assert_one_line(*run(capsys, "show", p)[::2], str(p), key)


# -- show -o and demo -o: validated first, staged, put in place only on success ----------------------
FLEET = ROOT / "problems" / "show_fleet_canon.toml"


def _half_written_then(error: Exception):
    """A writer that leaves half a file at its path and then fails, as a full disk would."""
    def writer(*args, **kwargs):
        path = next(Path(a) for a in list(args) + list(kwargs.values()) if isinstance(a, (str, Path)))
        path.write_text("half a fi", encoding="utf-8")
        raise error
    return writer


@pytest.mark.parametrize("bad", ["folder", "input"])
def test_show_with_a_bad_crazyflie_output_writes_not_even_the_samples(capsys, tmp_path, bad):
    (tmp_path / "a_folder").mkdir()
    target = {"folder": tmp_path / "a_folder", "input": SHOW}[bad]
    code, out, err = run(capsys, "show", SHOW, "--csv", tmp_path / "s.csv", "-o", target)
    assert_one_line(code, err, "-o")
    assert sorted(os.listdir(tmp_path)) == ["a_folder"] and out == ""  # refused before the check


def test_show_interrupted_while_writing_the_crazyflie_file_leaves_no_file(capsys, tmp_path, monkeypatch):
    import quadopt.shows.export as export

    monkeypatch.setattr(export, "write_crazyflie_csv", _half_written_then(OSError(28, "No space left")))
    code, _, err = run(capsys, "show", SHOW, "--csv", tmp_path / "s.csv", "-o", tmp_path / "cf.csv")
    assert_one_line(code, err, "No space left")
    assert os.listdir(tmp_path) == []  # neither output, nor a temporary file


def test_show_writes_its_crazyflie_file_whole_and_nothing_else(capsys, tmp_path):
    code, out, err = run(capsys, "show", SHOW, "-o", tmp_path / "cf.csv")
    assert code == 0, err
    assert os.listdir(tmp_path) == ["cf.csv"]
    assert f"Crazyflie trajectory {tmp_path / 'cf.csv'}" in out  # the final path, not the staged one


def test_fleet_into_a_file_is_refused_before_any_work(capsys, tmp_path):
    target = write(tmp_path, "not_a_folder", "keep me")
    code, out, err = run(capsys, "show", FLEET, "-o", target)
    assert_one_line(code, err, "not a folder")
    assert target.read_text() == "keep me" and os.listdir(tmp_path) == ["not_a_folder"] and out == ""


def test_fleet_interrupted_while_exporting_leaves_no_folder(capsys, tmp_path, monkeypatch):
    import quadopt.shows.export as export

    monkeypatch.setattr(export, "export_crazyflie", _half_written_then(OSError(28, "No space left")))
    code, _, err = run(capsys, "show", FLEET, "-o", tmp_path / "crew" / "files")
    assert_one_line(code, err, "No space left")
    assert os.listdir(tmp_path) == []  # not the folder, not its parent, no temporary folder


def test_demo_into_a_file_is_refused_before_any_work(capsys, tmp_path):
    target = write(tmp_path, "not_a_folder", "keep me")
    code, out, err = run(capsys, "demo", "-o", target, "--no-progress")
    assert_one_line(code, err, "not a folder")
    assert target.read_text() == "keep me" and out == ""


def test_demo_that_fails_midway_leaves_no_file(capsys, tmp_path, monkeypatch):
    import quadopt.demo as demo

    def broken(run, table1):  # after Fig. 1 was written: the maps fail
        raise OSError(28, "No space left")
    monkeypatch.setattr(demo, "_maps_step", broken)
    code, _, err = run(capsys, "demo", "-o", tmp_path / "out" / "demo", "--no-progress")
    assert_one_line(code, err, "No space left")
    assert os.listdir(tmp_path) == []
    with pytest.raises(OSError, match="No space left"):  # the Python API stages its files too
        demo.run_demo(tmp_path / "api")
    assert os.listdir(tmp_path) == []


def test_demo_that_reports_a_failure_exits_2_and_leaves_no_file(capsys, tmp_path, monkeypatch):
    import quadopt.demo as demo

    def skipped(run, table1):
        run.skip("Figs. 4-6", "not available here", "skipped, ")
        return []
    monkeypatch.setattr(demo, "_maps_step", skipped)
    monkeypatch.setattr(demo, "_repair_step", lambda run, table1: [])
    code, out, _ = run(capsys, "demo", "-o", tmp_path / "demo", "--no-progress")
    assert code == 2 and "skipped, not available here" in out
    assert os.listdir(tmp_path) == []
