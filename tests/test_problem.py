"""Problem files: every shipped file loads to the paper's objects, round trips are exact, and every
malformed file is refused with a message naming the file, the key path and what was expected."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import quadopt as q
from quadopt.errors import ProblemFileError
from quadopt.problem import (
    BoundaryOptions,
    MapOptions,
    RepairOptions,
    load_problem,
    loads_problem,
    parse_grid,
    parse_primitive,
    parse_vehicle,
    parse_yaw,
    problem_to_toml,
)

PROBLEMS = sorted((Path(__file__).parent.parent / "problems").glob("*.toml"))
#: Period of the sped-up Fig. 1 primitive in problems/repair_fig1_fast.toml, s.
FAST_PERIOD = 4.0
#: The thrust boundary of Figs. 4-6 (eqs. 22, 32) must cross the amplitude range of the shipped maps
#: inside their frequency range: sqrt(f_max^2 - g^2) / W^2 for Table I.
THRUST_BOUND = math.sqrt(24.0**2 - 9.81**2)


def _same_primitive(p: q.FourierPrimitive, r: q.FourierPrimitive) -> None:
    # exact: the writer prints floats with repr, which round-trips every bit
    assert p.omega == r.omega and p.t0 == r.t0 and p.duration == r.duration
    np.testing.assert_array_equal(p.a0, r.a0)
    np.testing.assert_array_equal(p.a, r.a)
    np.testing.assert_array_equal(p.b, r.b)


def test_shipped_files_exist_for_every_task():
    tasks = {load_problem(p).task for p in PROBLEMS}
    assert {"check", "boundary", "map", "repair"} <= tasks
    names = {p.name for p in PROBLEMS}
    assert {"fig1_check.toml", "fig4_side_to_side.toml", "fig5_circle.toml",
            "fig6_circle_k_inf.toml"} <= names


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.name)
def test_every_shipped_file_loads(path):
    problem = load_problem(path)
    assert problem.path == str(path)
    assert problem.title, "every shipped file has a title"
    assert isinstance(problem.vehicle, q.Vehicle)
    if problem.task != "show":
        assert isinstance(problem.primitive, q.FourierPrimitive)


def test_fig1_file_is_the_papers_primitive():
    p = load_problem(Path("problems/fig1_check.toml").resolve())
    ref = q.figure1()
    assert p.primitive.omega == pytest.approx(ref.omega, rel=1e-15)
    np.testing.assert_array_equal(p.primitive.a, ref.a)
    np.testing.assert_array_equal(p.primitive.b, ref.b)
    np.testing.assert_array_equal(p.primitive.a0, ref.a0)
    assert p.vehicle.name == "fma2011" and p.vehicle.k == 0.016


@pytest.mark.parametrize("name, shape, k", [
    ("fig4_side_to_side.toml", q.side_to_side(1.0, 1.0), 0.016),
    ("fig5_circle.toml", q.circle(1.0, 1.0), 0.016),
    ("fig6_circle_k_inf.toml", q.circle(1.0, 1.0), math.inf),
])
def test_figure_maps_are_unit_shapes_with_the_boundary_in_range(name, shape, k):
    p = load_problem(Path("problems") / name)
    assert isinstance(p.options, MapOptions) and p.options.boundary
    np.testing.assert_array_equal(p.primitive.a, shape.a)
    np.testing.assert_array_equal(p.primitive.b, shape.b)
    assert p.vehicle.k == k
    # the thrust boundary A = 21.9 / W^2 enters and leaves the plotted amplitudes
    a_at = THRUST_BOUND / p.options.omegas**2
    assert a_at[0] > p.options.amplitudes[-1] > a_at[-1] > p.options.amplitudes[0]


def test_repair_file_is_fig1_sped_up():
    p = load_problem("problems/repair_fig1_fast.toml")
    assert isinstance(p.options, RepairOptions)
    assert p.options.fixed == ("omega",)
    assert p.primitive.period == pytest.approx(FAST_PERIOD, rel=1e-15)
    assert not q.check(p.primitive, p.vehicle).feasible


def test_builders_and_explicit_agree():
    a = parse_primitive({"builder": "circle", "radius": 0.5, "omega": 4.0}, "f.toml")
    b = parse_primitive({"omega": 4.0, "a": [[0.5, 0.0, 0.0]], "b": [[0.0, 0.5, 0.0]]}, "f.toml")
    _same_primitive(a, b)
    c = parse_primitive({"builder": "side_to_side", "amplitude": 0.3, "period": 2 * math.pi / 8.0},
                        "f.toml")
    _same_primitive(c, q.side_to_side(0.3, 8.0))
    h = parse_primitive({"builder": "hover", "position": [1, 2, 3], "duration": 2.5}, "f.toml")
    assert h.n_harmonics == 0 and h.duration == 2.5
    np.testing.assert_array_equal(h.a0, [1.0, 2.0, 3.0])
    # an interval of two periods starting at 1 s
    d = parse_primitive({"builder": "figure1", "t0": 1.0, "duration": 20.0}, "f.toml")
    assert (d.t0, d.duration) == (1.0, 20.0)


def test_shape_mode_defaults_amplitude_and_omega():
    s = parse_primitive({"builder": "side_to_side"}, "f.toml", shape=True)
    _same_primitive(s, q.side_to_side(1.0, 1.0))
    with pytest.raises(ProblemFileError, match=r"primitive\.amplitude: missing"):
        parse_primitive({"builder": "side_to_side", "omega": 2.0}, "f.toml")


def test_vehicle_forms():
    assert parse_vehicle("crazyflie2", "f.toml").name == "crazyflie2"
    v = parse_vehicle({"preset": "fma2011", "f_max": 5.5}, "f.toml")
    assert v.f_max == 5.5 and v.mass == 0.468
    full = {"mass": 0.5, "arm_length": 0.2, "inertia": [0.003, 0.003, 0.005], "k": "inf",
            "f_min": 0.1, "f_max": 5.0, "configuration": "x", "name": "mine"}
    v = parse_vehicle(full, "f.toml")
    assert v.k == math.inf and v.configuration == "x" and v.name == "mine"


def test_vehicle_rotor_drag_keys():
    assert parse_vehicle("crazyflie2", "f.toml").has_drag  # the preset models rotorpy's drag
    off = parse_vehicle({"preset": "crazyflie2", "rotor_drag": False}, "f.toml")
    assert not off.has_drag and off.name == "crazyflie2 (modified)"
    mine = parse_vehicle({"preset": "fma2011", "k_eta": 1e-5, "k_d": 2e-5, "k_z": 1e-5,
                          "rotor_drag": True}, "f.toml")
    assert mine.has_drag and mine.drag_force[0] > 0
    with pytest.raises(ProblemFileError, match=r"vehicle\.rotor_drag: expected true or false"):
        parse_vehicle({"preset": "crazyflie2", "rotor_drag": "yes"}, "f.toml")
    with pytest.raises(ProblemFileError, match=r"vehicle\.k_d"):
        parse_vehicle({"preset": "crazyflie2", "k_d": -1.0}, "f.toml")
    with pytest.raises(ProblemFileError, match=r"k_eta"):  # drag needs rotor speeds
        parse_vehicle({"preset": "fma2011", "k_d": 1e-6, "k_z": 1e-6, "rotor_drag": True}, "f.toml")
    # a modified vehicle with drag is written field by field and reads back with its drag
    v = q.Vehicle.preset("crazyflie2").with_margin(0.1)
    back = loads_problem(problem_to_toml(q.side_to_side(0.1, 5.0), v, 0.0)).vehicle
    assert back == v


def test_yaw_forms():
    assert parse_yaw(0.25, "f.toml") == 0.25
    y = parse_yaw({"period": 2.0, "a0": 0.1, "a": [0.2], "b": [0.0]}, "f.toml")
    assert isinstance(y, q.FourierYaw) and y.omega == pytest.approx(math.pi)


def test_grid_forms():
    np.testing.assert_array_equal(parse_grid({"start": 1.0, "stop": 3.0, "num": 3}, "f", "g"),
                                  [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(parse_grid([0.5, 1.0], "f", "g", positive=True), [0.5, 1.0])


@pytest.mark.parametrize("vehicle, yaw", [
    (q.Vehicle.preset("fma2011"), 0.0),
    (q.Vehicle(0.5, 0.2, (0.003, 0.003, 0.005), math.inf, 0.1, 5.0, "x", "mine"), 0.3),
    (q.Vehicle.preset("crazyflie2"), q.FourierYaw(2.0, 0.1, [0.2, 0.05], [0.0, -0.1])),
])
def test_writer_round_trips_exactly(vehicle, yaw):
    rng = np.random.default_rng(5)
    prim = q.FourierPrimitive(1.2345678901234567, rng.normal(size=3), rng.normal(size=(3, 3)) / 7,
                              rng.normal(size=(3, 3)) / 3, t0=0.25, duration=7.0)
    text = problem_to_toml(prim, vehicle, yaw, title='a "quoted" title', comment="line 1\nline 2")
    back = loads_problem(text)
    _same_primitive(prim, back.primitive)
    for f in ("mass", "arm_length", "k", "f_min", "f_max", "configuration", "name"):
        assert getattr(back.vehicle, f) == getattr(vehicle, f)
    np.testing.assert_array_equal(back.vehicle.inertia, vehicle.inertia)
    assert back.title == 'a "quoted" title'
    if isinstance(yaw, q.FourierYaw):
        np.testing.assert_array_equal(back.yaw.a, yaw.a)
        np.testing.assert_array_equal(back.yaw.b, yaw.b)
    else:
        assert back.yaw == yaw


def test_writer_keeps_task_options():
    text = problem_to_toml(q.side_to_side(1.0, 1.0), q.Vehicle.preset("fma2011"), task="boundary",
                           options={"omegas": {"start": 2.0, "stop": 4.0, "num": 3}})
    p = loads_problem(text)
    assert isinstance(p.options, BoundaryOptions)
    np.testing.assert_array_equal(p.options.omegas, [2.0, 3.0, 4.0])


GOOD = """task = "check"
[vehicle]
preset = "fma2011"
[primitive]
omega = 2.0
a = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]
"""

# (what to change, key path the message must name, words it must contain)
BAD = [
    (GOOD + 'colour = "red"\n', "primitive.colour", "unknown key"),
    ('tasks = "check"\n' + GOOD, "tasks", "unknown key"),
    (GOOD.replace("[0.0, 0.1, 0.0]", "[0.0, 0.1]"), "primitive.a[1]", "3 numbers"),
    (GOOD.replace('[0.0, 0.0, 0.1]]', '[0.0, "x", 0.1]]'), "primitive.a[2][1]", "a number"),
    (GOOD.replace("a = [[", "a = 3\nq = [["), "primitive.a", "list of rows"),
    (GOOD.replace("omega = 2.0", "omega = -2.0"), "primitive.omega", "> 0"),
    (GOOD.replace("omega = 2.0", 'omega = "fast"'), "primitive.omega", "a number"),
    (GOOD.replace("omega = 2.0", ""), "primitive.omega", "missing"),
    (GOOD.replace("omega = 2.0", "omega = 2.0\nperiod = 3.0"), "primitive.period", "not both"),
    (GOOD + "b = [[0.0, 0.0, 0.0]]\n", "primitive.b", "as many rows as a"),
    (GOOD.replace('task = "check"', 'task = "fly"'), "task", "one of"),
    (GOOD.replace('task = "check"\n', ""), "task", "missing"),
    (GOOD.replace('preset = "fma2011"', 'preset = "fma2012"'), "vehicle.preset", "'fma2011'"),
    (GOOD.replace('preset = "fma2011"', 'preset = "fma2011"\nf_min = 7.0'), "vehicle.f_min",
     "<= f_max"),
    (GOOD.replace('preset = "fma2011"', 'mass = 0.5'), "vehicle.", "missing"),
    (GOOD.replace('preset = "fma2011"', 'preset = "fma2011"\ninertia = [1, 2]'), "vehicle.inertia",
     "3 numbers"),
    (GOOD.replace('[vehicle]\npreset = "fma2011"\n', ""), "vehicle", "missing"),
    (GOOD + "[map]\nomegas = [1.0]\n", "map", "task = 'check'"),
    (GOOD + "[check]\nsamples = 3\n", "check.samples", "unknown key"),
    (GOOD + "[check]\nsamples_per_feature = 2\n", "check.samples_per_feature", "integer >= 4"),
    ('yaw = {omega = 1.0, c = [0.1]}\n' + GOOD, "yaw.c", "unknown key"),
    ('yaw = true\n' + GOOD, "yaw", "a number"),
    (GOOD.replace("a = [[", 'builder = "circle"\nradius = 1.0\nomega2 = 1\na = [['), "primitive.",
     "unknown key"),
    (GOOD.replace('task = "check"', 'task = "map"')
     + "[map]\namplitudes = {start = 0.0, stop = 1.0, num = 1}\n" "omegas = [1.0]\n",
     "map.amplitudes.num", "integer >= 2"),
    (GOOD.replace('task = "check"', 'task = "map"') + "[map]\namplitudes = [0.0, 1.0]\n"
     "omegas = {start = 3.0, stop = 2.0, num = 5}\n", "map.omegas.stop", "stop > start"),
    (GOOD.replace('task = "check"', 'task = "map"') + "[map]\namplitudes = [0.0, 1.0]\n"
     "omegas = [0.0, 1.0]\n", "map.omegas", "> 0"),
    (GOOD.replace('task = "check"', 'task = "map"') + "[map]\namplitudes = [0.0, 1.0]\n"
     "omegas = [1.0, 2.0]\nboundary = 1\n", "map.boundary", "true or false"),
    (GOOD.replace('task = "check"', 'task = "boundary"') + "[boundary]\n", "boundary.omegas", "missing"),
    (GOOD.replace('task = "check"', 'task = "repair"') + '[repair]\nfixed = "omega"\n', "repair.fixed",
     "list of parameter names"),
    (GOOD.replace('task = "check"', 'task = "repair"') + '[repair]\nmargin = -1\n', "repair.margin",
     ">= 0"),
]


@pytest.mark.parametrize("text, key, words", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_files_name_file_key_and_expectation(tmp_path, text, key, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ProblemFileError) as info:
        load_problem(path)
    msg = str(info.value)
    assert msg.startswith(str(path) + ": "), msg
    assert key in info.value.key, (key, info.value.key)
    assert words in msg, msg


def test_not_toml_and_missing_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("task = \n")
    with pytest.raises(ProblemFileError, match=r"broken\.toml: not valid TOML"):
        load_problem(bad)
    with pytest.raises(ProblemFileError, match=r"nothere\.toml: cannot read the file"):
        load_problem(tmp_path / "nothere.toml")


def test_problem_file_error_is_a_value_error():
    with pytest.raises(ValueError):
        loads_problem('task = "check"\n')


def test_repair_names_agree_with_the_repair_module():
    import importlib

    from quadopt import problem

    assert problem.REPAIR_FIXABLE == importlib.import_module("quadopt.optimisation._repair").FIXABLE


@pytest.mark.parametrize("text,key,words", [
    ('task = "map"\nvehicle = "fma2011"\n[primitive]\nbuilder = "side_to_side"\namplitude = 0.5\n'
     '[map]\namplitudes = [0.0, 1.0]\nomegas = [4.0, 8.0]\n', "primitive.amplitude", "leave it out"),
    ('task = "repair"\nvehicle = "fma2011"\n[primitive]\nbuilder = "circle"\nradius = 0.5\nomega = 8.0\n'
     '[repair]\nfixed = ["omgea"]\n', "repair.fixed[0]", "expected one of"),
    ('task = "repair"\nvehicle = "fma2011"\n[primitive]\nbuilder = "circle"\nradius = 0.5\nomega = 8.0\n'
     '[repair.weights]\na = 0\n', "repair.weights.a", "> 0"),
    ('task = "repair"\nvehicle = "fma2011"\n[primitive]\nbuilder = "circle"\nradius = 0.5\nomega = 8.0\n'
     '[repair.weights]\nq = 1\n', "repair.weights.q", "unknown weight"),
])
def test_errors_found_by_review_name_file_and_key(tmp_path, text, key, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ProblemFileError) as err:
        load_problem(path)
    message = str(err.value)
    assert str(path) in message and key in message and words in message, message


def test_a_modified_preset_does_not_keep_the_presets_name(tmp_path):
    path = tmp_path / "mod.toml"
    path.write_text('task = "check"\n[vehicle]\npreset = "fma2011"\nf_max = 5.0\n'
                    '[primitive]\nbuilder = "circle"\nradius = 0.5\nomega = 4.0\n')
    v = load_problem(path).vehicle
    assert v.f_max == 5.0 and v.name == "fma2011 (modified)"
