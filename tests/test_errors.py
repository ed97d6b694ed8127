"""Bad input gets a clear error (issue 2, item 6), and singular paths get a verdict, not a NaN.

Every bad value raises :class:`quadopt.InvalidInput`, a ``ValueError`` subclass whose message names
the field, shows the value and says what was expected. A primitive that asks for free fall, or turns
the thrust vector where the attitude (eq. 3 with a given Euler yaw) is undefined, is reported
infeasible by ``check`` with the reason in ``report.singular``, with every number finite.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import quadopt
from quadopt import FourierPrimitive, FourierYaw, InvalidInput, QuadoptError, Vehicle, check
from quadopt.physics.dynamics import nominal_inputs

G = 9.81  # the paper's gravity (Sec. III-A)
NAN, INF = math.nan, math.inf

GOOD_PRIMITIVE = dict(omega=2.0, a0=[0.0, 0.0, 1.0], a=[[0.5, 0.0, 0.0]], b=[[0.0, 0.3, 0.0]])
GOOD_VEHICLE = dict(mass=0.468, arm_length=0.17, inertia=(0.0023, 0.0023, 0.0046), k=0.016,
                    f_min=0.17, f_max=6.0)


def assert_names(err: pytest.ExceptionInfo, field: str, value: object) -> None:
    """The error is an InvalidInput/ValueError naming ``field``, showing ``value`` and what was expected."""
    e = err.value
    assert isinstance(e, InvalidInput) and isinstance(e, ValueError) and isinstance(e, QuadoptError)
    msg = str(e)
    assert e.field == field, msg
    assert field in msg, msg
    assert "expected" in msg and e.expected, msg
    # the value as given, or as the array it was converted to; long reprs are shortened
    shown = [repr(value)]
    if isinstance(value, (list, tuple, np.ndarray)):
        shown.append(repr(np.asarray(value, dtype=float)))
    assert any(text in msg if len(text) <= 77 else text[:40] in msg for text in shown), msg


# -- FourierPrimitive ------------------------------------------------------------------------------
PRIMITIVE_CASES = [
    ("omega", 0.0), ("omega", -1.0), ("omega", NAN), ("omega", INF), ("omega", "fast"), ("omega", True),
    ("a0", [0.0, NAN, 0.0]), ("a0", [INF, 0.0, 0.0]), ("a0", [0.0, 0.0]), ("a0", [[0.0, 0.0, 0.0]]),
    ("a0", "centre"),
    ("a", [[NAN, 0.0, 0.0]]), ("a", [[0.0, -INF, 0.0]]), ("a", [[0.5, 0.0]]), ("a", [0.5, 0.0, 0.0]),
    ("b", [[0.0, NAN, 0.0]]), ("b", [[0.0, 0.3]]), ("b", [[0.0, 0.3, 0.0], [0.0, 0.0, 0.0]]),
    ("t0", NAN), ("t0", INF),
    ("duration", 0.0), ("duration", -2.0), ("duration", NAN), ("duration", INF),
]


@pytest.mark.parametrize("name,bad", PRIMITIVE_CASES, ids=[f"{n}={v!r}" for n, v in PRIMITIVE_CASES])
def test_primitive_rejects(name, bad):
    kwargs = dict(GOOD_PRIMITIVE, **{name: bad})
    with pytest.raises(InvalidInput) as err:
        FourierPrimitive(**kwargs)
    assert_names(err, f"FourierPrimitive.{name}", bad)


def test_primitive_shape_mismatch_says_which_shapes():
    with pytest.raises(InvalidInput) as err:
        FourierPrimitive(1.0, [0, 0, 0], [[1, 0, 0], [0, 1, 0]], [[0, 0, 0]])
    assert err.value.field == "FourierPrimitive.b"
    assert "(2, 3)" in str(err.value) and "(1, 3)" in str(err.value)


@pytest.mark.parametrize("order", [-1, 1.5, 2.000001])
def test_derivative_order_must_be_a_natural_number(order):
    with pytest.raises(InvalidInput) as err:
        quadopt.figure1().derivative(0.0, order)
    assert_names(err, "order", order)


@pytest.mark.parametrize("amp", [NAN, INF])
def test_scaled_rejects_non_finite(amp):
    with pytest.raises(InvalidInput) as err:
        quadopt.figure1().scaled(amp)
    assert_names(err, "amplitude", amp)


@pytest.mark.parametrize("omega", [0.0, -3.0, NAN, INF])
def test_with_omega_rejects(omega):
    with pytest.raises(InvalidInput) as err:
        quadopt.figure1().with_omega(omega)
    assert_names(err, "omega", omega)


@pytest.mark.parametrize("builder,field,args", [
    (quadopt.side_to_side, "side_to_side.amplitude", (-0.5, 2.0)),
    (quadopt.side_to_side, "side_to_side.amplitude", (NAN, 2.0)),
    (quadopt.side_to_side, "FourierPrimitive.omega", (0.5, 0.0)),
    (quadopt.side_to_side, "FourierPrimitive.omega", (0.5, -1.0)),
    (quadopt.circle, "circle.radius", (-1.0, 2.0)),
    (quadopt.circle, "circle.radius", (INF, 2.0)),
    (quadopt.circle, "FourierPrimitive.omega", (1.0, NAN)),
])
def test_builders_reject(builder, field, args):
    with pytest.raises(InvalidInput) as err:
        builder(*args)
    bad = args[0] if "omega" not in field else args[1]
    assert_names(err, field, bad)


# -- yaw ---------------------------------------------------------------------------------------------
YAW_CASES = [
    ("omega", 0.0), ("omega", -1.0), ("omega", NAN),
    ("a0", NAN), ("a0", INF),
    ("a", np.array([NAN])), ("a", np.array([[0.1]])),
    ("b", np.array([INF])), ("b", np.array([0.1, 0.2])),
]


@pytest.mark.parametrize("name,bad", YAW_CASES, ids=[f"{n}={v!r}" for n, v in YAW_CASES])
def test_fourier_yaw_rejects(name, bad):
    kwargs = dict(omega=1.0, a0=0.0, a=np.array([0.1]), b=np.array([0.0]), **{})
    kwargs[name] = bad
    with pytest.raises(InvalidInput) as err:
        FourierYaw(**kwargs)
    assert_names(err, f"FourierYaw.{name}", bad)


@pytest.mark.parametrize("yaw", [NAN, INF, -INF, "north"])
def test_constant_yaw_rejects_non_finite_in_check_and_nominal_inputs(yaw):
    p, v = quadopt.figure1(), Vehicle.preset("fma2011")
    with pytest.raises(InvalidInput) as err:
        check(p, v, yaw=yaw)
    assert_names(err, "yaw", yaw)
    with pytest.raises(InvalidInput) as err:
        nominal_inputs(p, v, [0.0], yaw=yaw)
    assert_names(err, "yaw", yaw)


# -- Vehicle -----------------------------------------------------------------------------------------
VEHICLE_CASES = [
    ("mass", 0.0), ("mass", -0.5), ("mass", NAN), ("mass", INF),
    ("arm_length", 0.0), ("arm_length", -0.17), ("arm_length", NAN),
    ("inertia", (0.0, 0.0023, 0.0046)), ("inertia", (0.0023, -0.0023, 0.0046)),
    ("inertia", (0.0023, 0.0023, NAN)), ("inertia", (0.0023, 0.0023)), ("inertia", -1.0),
    ("k", 0.0), ("k", -0.016), ("k", NAN), ("k", -INF),
    ("f_min", -0.1), ("f_min", NAN),
    ("f_max", NAN), ("f_max", INF), ("f_max", 0.0),
    ("configuration", "h"),
]


@pytest.mark.parametrize("name,bad", VEHICLE_CASES, ids=[f"{n}={v!r}" for n, v in VEHICLE_CASES])
def test_vehicle_rejects(name, bad):
    with pytest.raises(InvalidInput) as err:
        Vehicle(**dict(GOOD_VEHICLE, **{name: bad}))
    assert_names(err, f"Vehicle.{name}", bad)


def test_vehicle_f_min_above_f_max():
    with pytest.raises(InvalidInput) as err:
        Vehicle(**dict(GOOD_VEHICLE, f_min=5.0, f_max=4.0))
    assert_names(err, "Vehicle.f_min", 5.0)
    assert "f_max" in str(err.value)


@pytest.mark.parametrize("f_max", [2.0, G / 4, 1e-3])
def test_vehicle_that_cannot_lift_itself(f_max):
    """4 f_max <= g: the vehicle cannot hover (equality included)."""
    with pytest.raises(InvalidInput) as err:
        Vehicle(**dict(GOOD_VEHICLE, f_min=0.0, f_max=f_max))
    assert_names(err, "Vehicle.f_max", f_max)
    assert "hover" in str(err.value)


@pytest.mark.parametrize("f_min", [2.5, G / 4, 5.9])
def test_vehicle_that_cannot_come_down(f_min):
    """4 f_min >= g: the vehicle cannot hover or land (equality included)."""
    with pytest.raises(InvalidInput) as err:
        Vehicle(**dict(GOOD_VEHICLE, f_min=f_min, f_max=6.0))
    assert_names(err, "Vehicle.f_min", f_min)
    assert "hover" in str(err.value)


def test_vehicle_just_able_to_hover_is_accepted():
    eps = 1e-9
    Vehicle(**dict(GOOD_VEHICLE, f_min=0.0, f_max=G / 4 + eps))
    Vehicle(**dict(GOOD_VEHICLE, f_min=G / 4 - eps, f_max=6.0))
    Vehicle(**dict(GOOD_VEHICLE, k=INF))


@pytest.mark.parametrize("name", ["nope", "FMA2011", ""])
def test_unknown_preset(name):
    with pytest.raises(InvalidInput) as err:
        Vehicle.preset(name)
    assert_names(err, "Vehicle.preset", name)
    assert "fma2011" in str(err.value) and "crazyflie2" in str(err.value)


@pytest.mark.parametrize("margin", [-0.1, NAN, 3.0])
def test_shrunk_rejects(margin):
    with pytest.raises(InvalidInput) as err:
        Vehicle.preset("fma2011").shrunk(margin)
    assert_names(err, "margin", margin)


# -- singular paths: a verdict with a reason, never NaN, never a crash ---------------------------------
W = 2.0  # rad/s


def vertical(c: float, lateral: float = 0.0, t0: float = 0.0) -> FourierPrimitive:
    """z = c g / W^2 cos(W t) (so z_ddot = -c g cos(W t)), y = lateral / W^2 cos(W t).

    c = 1: the thrust touches zero at t = 0 (free fall). c > 1: it passes through zero and the
    thrust vector turns over. lateral != 0 with c = 1: at t = 0 the thrust points along -y, the
    heading's lateral axis for alpha = 0, so the roll reaches 90 degrees.
    """
    return FourierPrimitive(W, [0.0, 0.0, 2.0], [[0.0, lateral / W**2, c * G / W**2]], [[0.0, 0.0, 0.0]],
                            t0=t0)


FMIN0 = Vehicle(**dict(GOOD_VEHICLE, f_min=0.0, name="fma2011_fmin0"))
SINGULAR_CASES = {
    # name: (primitive, word expected in report.singular)
    "free fall on a grid point": (vertical(1.0), "free fall"),
    "free fall between grid points": (vertical(1.0, t0=0.1234567), "free fall"),
    "thrust through zero": (vertical(1.2), "free fall"),
    "thrust through zero, shifted": (vertical(1.2, t0=0.1234567), "free fall"),
    "roll 90 on a grid point": (vertical(1.0, lateral=10.0), "roll"),
    "roll 90 between grid points": (vertical(1.0, lateral=10.0, t0=0.0777), "roll"),
    "roll through 90": (vertical(1.2, lateral=10.0, t0=0.0777), "roll"),
}


def assert_report_finite(report) -> None:
    for b in report.bounds:
        for x in (b.limit, b.margin, b.time, b.value):
            assert math.isfinite(x), f"{b}"
    for x in (report.margin, report.thrust_margin, report.motor_margin, report.t0, report.t_end):
        assert math.isfinite(x)
    text = str(report)
    assert "nan" not in text.lower() and "inf " not in text.lower(), text
    d = report.as_dict()
    assert math.isfinite(d["margin"])


@pytest.mark.parametrize("vehicle", [Vehicle.preset("fma2011"), FMIN0], ids=lambda v: v.name)
@pytest.mark.parametrize("case", sorted(SINGULAR_CASES))
def test_singular_path_is_infeasible_with_a_reason(case, vehicle):
    p, word = SINGULAR_CASES[case]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning from a division by zero is a crash here
        report = check(p, vehicle)
    assert not report.feasible, str(report)
    assert report.singular is not None and word in report.singular, str(report)
    assert_report_finite(report)
    assert report.singular in str(report)


@pytest.mark.parametrize("case", ["free fall on a grid point", "roll 90 on a grid point"])
def test_nominal_inputs_at_a_singular_time_are_finite(case):
    """dynamics.rigid_body's guard is documented to make singular points give finite numbers."""
    p, _ = SINGULAR_CASES[case]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ni = nominal_inputs(p, Vehicle.preset("fma2011"), np.array([0.0, 0.4]))
    for field in ("thrust", "attitude", "body_rates", "angular_acceleration", "motor_forces", "cos_roll"):
        assert np.all(np.isfinite(getattr(ni, field))), field


def test_regular_path_has_no_singular_reason():
    report = check(vertical(0.5), Vehicle.preset("fma2011"))
    assert report.singular is None
    assert_report_finite(report)
