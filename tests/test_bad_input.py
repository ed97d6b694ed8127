"""Bad input that used to get through (issue 12, second half), each case as a user meets it.

Every case must end in a :class:`quadopt.InvalidInput` (or a ``ProblemFileError`` for files) that
names the field and says what was expected: never a bare numpy/cvxpy/Python exception, never a
silent conversion of a string or a boolean into a number, never a NaN further down.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import quadopt as q
from quadopt import InvalidInput
from quadopt.errors import ProblemFileError
from quadopt.physics.dynamics import nominal_inputs
from quadopt.trajectories.fourier import OMEGA_RANGE

VEHICLE = q.Vehicle.preset("fma2011")
GOOD = dict(omega=2.0, a0=[0.0, 0.0, 1.0], a=[[0.5, 0.0, 0.0]], b=[[0.0, 0.3, 0.0]])
GOOD_VEHICLE = dict(mass=0.468, arm_length=0.17, inertia=(0.0023, 0.0023, 0.0046), k=0.016,
                    f_min=0.17, f_max=6.0)
#: The rotor limit of side-to-side at high omega is set by the snap: A omega^4 I/(m L) against the
#: rotor band, so A_max omega^4 is a constant of the vehicle (1549.09 m/s^4 for Table I). The
#: constant holds to the checker's certification tolerance across five decades of omega.
RTOL_SNAP_LAW = 1e-5


def _names(err: pytest.ExceptionInfo, field: str) -> str:
    e = err.value
    assert isinstance(e, InvalidInput), repr(e)
    assert e.field == field, str(e)
    assert "expected" in str(e), str(e)
    return str(e)


# -- numbers must be numbers ------------------------------------------------------------------------
@pytest.mark.parametrize("name,bad", [("omega", "2.0"), ("t0", "1"), ("duration", "3"), ("omega", b"2"),
                                      ("omega", True), ("t0", False), ("a0", [0.0, 0.0, "1"]),
                                      ("a0", [0.0, 0.0, True]), ("a", [["0.5", 0.0, 0.0]]),
                                      ("b", np.array([[True, False, False]])), ("a0", "abc")])
def test_primitive_refuses_numeric_strings_and_booleans(name, bad):
    with pytest.raises(InvalidInput) as err:
        q.FourierPrimitive(**dict(GOOD, **{name: bad}))
    assert repr(bad)[:20] in _names(err, f"FourierPrimitive.{name}")


@pytest.mark.parametrize("name,bad", [("mass", "0.5"), ("arm_length", b"0.17"), ("k", "inf"),
                                      ("f_max", True), ("inertia", "x"), ("inertia", ["1", 1, 1]),
                                      ("inertia", [True, 1.0, 1.0])])
def test_vehicle_refuses_strings_and_booleans(name, bad):
    with pytest.raises(InvalidInput) as err:
        q.Vehicle(**dict(GOOD_VEHICLE, **{name: bad}))
    _names(err, f"Vehicle.{name}")


def test_vehicle_still_takes_one_inertia_for_every_axis():
    v = q.Vehicle(**dict(GOOD_VEHICLE, inertia=0.003))
    assert v.inertia.tolist() == [0.003] * 3


def test_yaw_refuses_a_numeric_string():
    with pytest.raises(InvalidInput) as err:
        q.check(q.figure1(), VEHICLE, "0.5")
    _names(err, "yaw")


def test_numpy_numbers_are_still_numbers():
    p = q.FourierPrimitive(np.float32(2.0), np.array([0, 0, 1], dtype=np.int64), np.ones((1, 3)),
                           np.zeros((1, 3)), t0=np.int32(1), duration=np.array(3.0))
    assert (p.omega, p.t0, p.duration) == (2.0, 1.0, 3.0)


def test_huge_integers_are_invalid_not_overflow():
    with pytest.raises(InvalidInput):
        q.FourierPrimitive(**dict(GOOD, t0=10**400))
    with pytest.raises(InvalidInput):
        q.FourierPrimitive(**dict(GOOD, a0=[0, 0, 10**400]))


# -- omega and derivatives within double precision ------------------------------------------------------
@pytest.mark.parametrize("omega", [1e-320, 5e-324, 1e-7, 2e6, 1e308])
def test_omega_outside_its_range_is_refused_with_the_range(omega):
    with pytest.raises(InvalidInput) as err:
        q.FourierPrimitive(**dict(GOOD, omega=omega))
    msg = _names(err, "FourierPrimitive.omega")
    assert f"[{OMEGA_RANGE[0]:g}, {OMEGA_RANGE[1]:g}]" in msg and "rad/s" in msg


@pytest.mark.parametrize("omega", [1e-320, 1e308])
def test_with_omega_and_yaw_refuse_too(omega):
    with pytest.raises(InvalidInput):
        q.figure1().with_omega(omega)
    with pytest.raises(InvalidInput) as err:
        q.FourierYaw(omega, 0.0, [0.1], [0.0])
    _names(err, "FourierYaw.omega")


def test_coefficients_whose_derivatives_would_overflow_are_refused():
    for name in ("a", "b"):
        with pytest.raises(InvalidInput) as err:
            q.FourierPrimitive(**dict(GOOD, **{name: [[1e308, 0.0, 0.0]]}))
        assert "1e+06" in _names(err, f"FourierPrimitive.{name}")
    with pytest.raises(InvalidInput) as err:
        q.FourierYaw(1.0, 0.0, [1e16], [0.0])
    _names(err, "FourierYaw.a")
    # at the edges of both ranges the sixth derivative the checker takes stays finite
    p = q.FourierPrimitive(1e6, [0, 0, 0], [[1e6, 0, 0]], [[0, 0, 0]])
    assert np.all(np.isfinite(p.derivatives(np.linspace(0, p.period, 7), 6)))


def test_long_and_short_hover_keep_a_valid_omega():
    for duration in (1e8, 1e-8):
        h = q.hover([0, 0, 1], duration)
        assert h.duration == duration and OMEGA_RANGE[0] <= h.omega <= OMEGA_RANGE[1]


@pytest.mark.parametrize("omega", [1e3, 5e4, 1e5, 1e6])
def test_max_amplitude_follows_the_snap_law_at_high_omega(omega):
    """It returned 0 or 8e-23 from 5e4 rad/s on (an absolute bracket tolerance of 1e-15 m)."""
    amp = q.max_amplitude(q.side_to_side(1.0, omega), VEHICLE)
    ref = q.max_amplitude(q.side_to_side(1.0, 1e3), VEHICLE) * 1e3**4
    assert amp * omega**4 == pytest.approx(ref, rel=RTOL_SNAP_LAW)
    assert q.check(q.side_to_side(amp, omega), VEHICLE).feasible
    assert not q.check(q.side_to_side(amp * 1.01, omega), VEHICLE).feasible


# -- bare exceptions from the API ---------------------------------------------------------------------
def test_nominal_inputs_names_the_path_and_the_times():
    with pytest.raises(InvalidInput) as err:
        nominal_inputs(None, VEHICLE, [0.0])
    _names(err, "trajectory")
    for bad in ("x", ["x"], [0.0, "1"], [True]):
        with pytest.raises(InvalidInput) as err:
            nominal_inputs(q.figure1(), VEHICLE, bad)
        _names(err, "t")
    assert nominal_inputs(q.figure1(), VEHICLE, 0.5).thrust.shape == (1,)


def test_loads_problem_of_bytes_and_load_problem_of_none():
    with pytest.raises(InvalidInput) as err:
        q.loads_problem(b'task = "check"')
    _names(err, "loads_problem.text")
    with pytest.raises(InvalidInput) as err:
        q.load_problem(None)
    _names(err, "load_problem.path")


# -- problem files that are not text ---------------------------------------------------------------------
FIG1 = os.path.join(os.path.dirname(__file__), "..", "problems", "fig1_check.toml")


def _file_error(path) -> str:
    with pytest.raises(ProblemFileError) as err:
        q.load_problem(path)
    msg = str(err.value)
    assert msg.startswith(str(path)) and "\n" not in msg, msg
    return msg


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    with open(FIG1, encoding="utf-8") as fh:
        text = fh.read()
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert q.load_problem(p).task == "check"


@pytest.mark.parametrize("raw,says", [
    (b"\xff\xfet\x00a\x00s\x00k\x00", "UTF-16"),
    (b'task = "check"\ntitle = "\xe9t\xe9"\n', "not UTF-8"),
    (bytes(range(256)) * 4, "UTF-8"),
    (b"a = " + b"[" * 10_000 + b"]" * 10_000, "nested too deeply"),
    (b"\x00\x01\x02garbage", "not valid TOML"),
])
def test_files_that_are_not_utf8_toml(tmp_path, raw, says):
    p = tmp_path / "bad.toml"
    p.write_bytes(raw)
    assert says in _file_error(p)


def test_devices_fifos_and_folders_are_refused_not_read(tmp_path):
    assert "device" in _file_error("/dev/zero")
    assert "directory" in _file_error(tmp_path)
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    assert "FIFO" in _file_error(fifo)  # opening it would wait for a writer forever


def test_repair_n0_and_malformed_omega_bounds():
    spin = q.FourierYaw(2 * math.pi, 0.0, [30.0], [0.0])  # a hover that spins faster than it can
    intent = q.hover([0, 0, 1], 1.0)
    out = q.repair(intent, VEHICLE, yaw=spin)
    assert out.status == "impossible" and "N = 0" in out.reason and not out.feasible
    p = q.figure1().with_omega(2.0)
    for bad in [(1.0,), 5, (0.5, 2.0, 3.0), "ab", None]:
        if bad is None:
            continue
        with pytest.raises(InvalidInput) as err:
            q.repair(p, VEHICLE, fixed=(), omega_bounds=bad)
        assert err.value.field.startswith("omega_bounds"), str(err.value)


# -- memory and time: limits a user can raise ---------------------------------------------------------
def _harmonics(n: int) -> q.FourierPrimitive:
    k = np.arange(1, n + 1)[:, None]
    return q.FourierPrimitive(2.0, [0, 0, 1], np.full((n, 3), 0.01) / k**3, np.zeros((n, 3)))


def test_check_refuses_beyond_its_harmonics_limit_naming_the_setting():
    limit = q.get_limits().check_harmonics
    with pytest.raises(q.LimitExceeded) as err:
        q.check(_harmonics(limit + 1), VEHICLE)
    msg = str(err.value)
    assert "check_harmonics" in msg and "QUADOPT_CHECK_HARMONICS" in msg and str(limit) in msg
    assert isinstance(err.value, InvalidInput)


def test_repair_refuses_beyond_its_limit_and_set_limits_raises_it():
    limit = q.get_limits().repair_harmonics
    big = _harmonics(limit + 1).scaled(1e3)
    with pytest.raises(q.LimitExceeded) as err:
        q.repair(big, VEHICLE)
    assert "repair_harmonics" in str(err.value) and "set_limits" in str(err.value)
    old = q.set_limits(check_harmonics=4)
    try:
        with pytest.raises(q.LimitExceeded):
            q.check(_harmonics(5), VEHICLE)
        q.set_limits(check_harmonics=5)
        assert q.check(_harmonics(5), VEHICLE).feasible
    finally:
        q.set_limits(**{f: getattr(old, f) for f in ("check_harmonics", "repair_harmonics",
                                                     "check_samples")})
    with pytest.raises(InvalidInput):
        q.set_limits(check_harmonics="5")
    with pytest.raises(InvalidInput):
        q.set_limits(memory=5)


def test_a_long_path_that_is_not_certified_says_which_limit_and_how_to_raise_it():
    """2,000 periods of Fig. 1 need more samples than the grid allows; the old reason blamed
    fast-changing rotor forces."""
    p = q.figure1().with_omega(1.0)
    rep = q.check(p.with_interval(0.0, 2000 * p.period), VEHICLE)
    assert not rep.feasible
    assert "check_samples" in rep.singular and "QUADOPT_CHECK_SAMPLES" in rep.singular
    assert "one period" in rep.singular and "change faster" not in rep.singular
    old = q.set_limits(check_samples=800_000)
    try:
        assert q.check(p.with_interval(0.0, 2000 * p.period), VEHICLE).feasible
    finally:
        q.set_limits(check_samples=old.check_samples)


@pytest.mark.parametrize("name,bad", [("k", 5e-324), ("arm_length", 1e-300), ("mass", 1e300),
                                      ("inertia", [1e-300, 1.0, 1.0]), ("f_max", 1e300)])
def test_vehicle_values_whose_mixer_or_torques_would_overflow_are_refused(name, bad):
    """Found by the fuzz suite: k = 5e-324 made the mixer overflow to inf."""
    with pytest.raises(InvalidInput) as err:
        q.Vehicle(**dict(GOOD_VEHICLE, **{name: bad}))
    assert "[" in _names(err, f"Vehicle.{name}")  # states the range
