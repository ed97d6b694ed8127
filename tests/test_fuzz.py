"""Fuzzing the ways in (issue 12): problem files, API arguments and command-line flags.

Whatever hypothesis throws at quadopt, it must answer with a result or with quadopt's own error:
on the command line exit 0, 1 or 2, and for 2 exactly one line on stderr that names the file (and,
for a file's content, the key path), no traceback, no "internal error", no file left behind, and
never a NaN in what it prints. Time is bounded by subprocess timeouts, never by timed asserts.
CI runs hypothesis derandomised (tests/conftest.py), so a red run is reproducible.
"""

from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quadopt as q
from quadopt.cli import main
from quadopt.errors import ProblemFileError, QuadoptError
from quadopt.problem import dump_toml, load_problem

ROOT = Path(__file__).parent.parent
PROBLEMS = {p.name: tomllib.loads(p.read_text(encoding="utf-8")) for p in (ROOT / "problems").glob("*.toml")}
ALL_NAMES = tuple(sorted(PROBLEMS))
CHECKS = sorted(n for n, d in PROBLEMS.items() if d["task"] == "check")
#: A bad-input process must finish within this (s): what it guards against is a hang, not speed.
TIMEOUT_S = 120
FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

#: Values a user might type where a number, a list or a table is expected.
nasty = st.one_of(
    st.sampled_from(["120", "0.5", "", "inf", "nan", "1e308", "x", "\r\n", "\x00", "é"]),
    st.booleans(),
    st.sampled_from([0, -1, 1e308, -1e308, 5e-324, 1e-320, 2**63, 10**30, math.inf, -math.inf]),
    st.floats(allow_nan=False),
    st.integers(),
    st.lists(st.floats(allow_nan=False), max_size=4),
    st.lists(st.lists(st.floats(-1e9, 1e9), max_size=4), max_size=3),
    st.just({}), st.just({"x": 1}), st.just([[]]),
)


def _leaves(doc, path=()):
    """Key paths of every value in a TOML document (tables and list items included)."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        out.append(path + (k,))
        out += _leaves(v, path + (k,))
    return out


def _set(doc, path, value):
    for k in path[:-1]:
        doc = doc[k]
    doc[path[-1]] = value


def _delete(doc, path):
    for k in path[:-1]:
        doc = doc[k]
    del doc[path[-1]]


@st.composite
def mutated_problems(draw, names=ALL_NAMES):
    """A shipped problem file with one to three of its values replaced, removed, or a key added."""
    name = draw(st.sampled_from(names))
    doc = copy.deepcopy(PROBLEMS[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = _leaves(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        try:
            if action == "replace":
                _set(doc, path, copy.deepcopy(draw(nasty)))  # st.just values are shared
            elif action == "delete" and isinstance(path[-1], str):
                _delete(doc, path)
            elif action == "add":
                _set(doc, path[:-1] + ("unknown_key",), 1) if isinstance(path[-1], str) else None
        except (KeyError, IndexError, TypeError):
            pass
    return name, doc


def _write(tmp_path: Path, doc) -> Path | None:
    try:
        text = dump_toml(doc)
        tomllib.loads(text)
    except (QuadoptError, tomllib.TOMLDecodeError, ValueError):
        return None  # not expressible as TOML (e.g. a list of mixed tables): nothing to test
    p = tmp_path / "fuzz.toml"
    p.write_text(text, encoding="utf-8")
    return p


def assert_clean_failure(code: int, err: str, *names: object) -> None:
    """Exit 0/1/2, no traceback; for 2 one line naming one of ``names`` (the file or an option's value)."""
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        wanted = [str(n) for n in names if n is not None]
        assert not wanted or any(w in lines[0] for w in wanted), err


# -- problem files --------------------------------------------------------------------------------
@FUZZ
@given(mutated_problems())
def test_every_mutated_problem_file_loads_or_names_the_file_and_key(tmp_path_factory, case):
    _, doc = case
    p = _write(tmp_path_factory.mktemp("f"), doc)
    if p is None:
        return
    try:
        load_problem(p)
    except ProblemFileError as e:
        msg = str(e)
        assert msg.startswith(str(p)) and "\n" not in msg, msg
        assert msg.count(": ") >= 2 or "cannot read" in msg, msg  # file: key: what was expected
    except RecursionError:  # pragma: no cover - must never happen
        pytest.fail("RecursionError escaped")


@FUZZ
@given(mutated_problems(names=tuple(CHECKS)))
def test_every_mutated_check_file_runs_cleanly_on_the_command_line(tmp_path_factory, capsys, case):
    """The check task end to end: exit 0/1/2, one line naming the file, no NaN printed."""
    _, doc = case
    tmp = tmp_path_factory.mktemp("c")
    p = _write(tmp, doc)
    if p is None:
        return
    code = main(["check", str(p), "--csv", str(tmp / "d.csv")])
    out, err = capsys.readouterr()
    assert_clean_failure(code, err, p)
    body = out.split("\n", 1)[-1]  # the first line is the file's own title, which may say "nan"
    assert "nan" not in body.lower(), out
    assert (tmp / "d.csv").exists() == (code != 2)


# -- API arguments --------------------------------------------------------------------------------
anything = st.one_of(nasty, st.none(), st.just(b"2.0"), st.just(np.array(["1"])), st.just(object()),
                     st.just(np.nan), st.just(np.array([np.inf, 0, 0])), st.just((1.0,)), st.just(5))

PRIMITIVE = dict(omega=2.0, a0=[0.0, 0.0, 1.0], a=[[0.3, 0.0, 0.0]], b=[[0.0, 0.2, 0.0]], t0=0.0,
                 duration=None)
VEHICLE = dict(mass=0.468, arm_length=0.17, inertia=(0.0023, 0.0023, 0.0046), k=0.016, f_min=0.17,
               f_max=6.0)


def _finite_report(r) -> None:
    for b in r.bounds:
        assert not math.isnan(b.margin) and not math.isnan(b.value) and not math.isnan(b.time)


@FUZZ
@given(st.sampled_from(sorted(PRIMITIVE)), anything)
def test_primitive_arguments_give_a_primitive_or_invalid_input(name, value):
    try:
        p = q.FourierPrimitive(**dict(PRIMITIVE, **{name: value}))
    except q.InvalidInput as e:
        # a's shape is compared with b's: a mismatch is reported on b
        assert e.field in (f"FourierPrimitive.{name}", "FourierPrimitive.b"), str(e)
        return
    assert isinstance(p.omega, float) and math.isfinite(p.period) and math.isfinite(p.duration)
    if p.n_harmonics <= 4 and p.duration <= 100 * p.period:
        _finite_report(q.check(p, "fma2011"))


@FUZZ
@given(st.sampled_from(sorted(VEHICLE)), anything)
def test_vehicle_arguments_give_a_vehicle_or_invalid_input(name, value):
    try:
        v = q.Vehicle(**dict(VEHICLE, **{name: value}))
    except q.InvalidInput as e:
        # f_min <= f_max is one condition on two fields: it is reported on f_min
        related = {"f_min", "f_max"} if name in ("f_min", "f_max") else {name}
        assert e.field in {f"Vehicle.{f}" for f in related}, str(e)
        return
    _finite_report(q.check(q.figure1(), v))


@FUZZ
@given(st.sampled_from(["yaw", "samples_per_feature", "vehicle", "trajectory"]), anything)
def test_check_arguments_give_a_report_or_invalid_input(name, value):
    kwargs = dict(trajectory=q.figure1(), vehicle="fma2011", yaw=0.0, samples_per_feature=32)
    kwargs[name] = value
    try:
        r = q.check(**kwargs)
    except q.InvalidInput:
        return
    _finite_report(r)


# -- command-line flags ---------------------------------------------------------------------------
FIG1 = ROOT / "problems" / "fig1_check.toml"
BAD_FILES = {"missing.toml": None, "utf16.toml": "x".encode("utf-16"), "nul.toml": b"\x00\xff",
             "deep.toml": b"a = " + b"[" * 5000 + b"]" * 5000, "empty.toml": b""}
suffixes = st.sampled_from([".png", ".svg", ".pdf", ".csv", ".toml", ".xyz", "", ".PNG", ".png.bak"])


@st.composite
def command_lines(draw):
    """Argument lists: fast commands on good files, every command on bad files or bad outputs."""
    command = draw(st.sampled_from(["check", "plot", "boundary", "map", "repair", "show", "tempo"]))
    if command == "tempo":
        bpm = draw(st.sampled_from(["1e308", "-5", "0", "nan", "inf", "abc", "1e-300", "1e9"]))
        return [command, bpm], None
    good = command in ("check", "plot")
    file = draw(st.sampled_from(([str(FIG1)] if good else []) + sorted(BAD_FILES)))
    argv = [command, file]
    if command in ("check", "boundary", "map") and draw(st.booleans()):
        argv += ["--csv", "out" + draw(st.sampled_from([".csv", ".txt"]))]
    if draw(st.booleans()):
        flag = "--figure" if command == "repair" and draw(st.booleans()) else "-o"
        argv += [flag, "fig" + draw(suffixes)]
    if command in ("check", "boundary", "map", "repair", "show") and draw(st.booleans()):
        argv.append("--json")
    return argv, file


@FUZZ
@given(command_lines())
def test_command_lines_exit_cleanly_and_leave_nothing_on_failure(tmp_path_factory, capsys, case):
    argv, file = case
    tmp = tmp_path_factory.mktemp("cli")
    for name, raw in BAD_FILES.items():
        if raw is not None:
            (tmp / name).write_bytes(raw)
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        code = main(argv)
    finally:
        os.chdir(cwd)
    out, err = capsys.readouterr()
    outputs = [a for a in argv if a.startswith(("out", "fig"))]
    assert_clean_failure(code, err, *([file, *outputs] if file in BAD_FILES else []))
    left = sorted(p.name for p in tmp.iterdir() if p.name not in BAD_FILES)
    if code == 2:
        assert left == [], (argv, left, err)
    assert not any(n.startswith(".") and ".tmp" in n for n in left), left  # no staged leftovers
    assert "nan" not in out.lower() or "--json" not in argv, out


# -- whole processes, with a time limit ---------------------------------------------------------------
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutated_problems(names=tuple(CHECKS)))
def test_mutated_files_in_a_real_process_end_in_time_without_traceback(tmp_path_factory, case):
    _, doc = case
    tmp = tmp_path_factory.mktemp("p")
    p = _write(tmp, doc)
    if p is None:
        return
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT / "src"))
    r = subprocess.run([sys.executable, "-m", "quadopt", "check", str(p), "-o", str(tmp / "f.png")],
                       capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    assert_clean_failure(r.returncode, r.stderr, p)
    assert (tmp / "f.png").exists() == (r.returncode != 2)
