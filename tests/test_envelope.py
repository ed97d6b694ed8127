"""The safety envelope: every limit on both sides of its closed-form extremum, with the extremum
between the samples a sampled check would take; the binding limit; presets and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadopt import Envelope, FourierPrimitive, FourierYaw, Vehicle, check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import G

FMA = Vehicle.preset("fma2011")
A, W = 0.3, 4.0  # m, rad/s: a gentle sway (every rotor limit far away)
T = 2 * math.pi / W
#: A sampled check at 64 samples per period misses a cosine peak that lies half a step from every
#: sample by 1 - cos(pi / 64) = 1.2e-3 of its size; the limits below sit this close to the peak.
EPS = 1e-4
#: The certified margin against the closed form, relative to the limit (Newton on exact derivatives).
RTOL_MARGIN = 1e-9
SAMPLES_PER_PERIOD = 64
PHASE = W * T / (2 * SAMPLES_PER_PERIOD)  # puts every peak half a sample step from the grid


def _sway(direction, centre=(0.0, 0.0, 1.5)) -> FourierPrimitive:
    """``centre + A cos(W t - PHASE) direction`` over one period."""
    d = np.asarray(direction, dtype=float)
    return FourierPrimitive(W, centre, [A * math.cos(PHASE) * d], [A * math.sin(PHASE) * d])


def _body_rate_peak() -> float:
    """Side-to-side along x (gamma = 0): w_y = beta', beta = atan(-A W^2 cos(phase) / g) (eq. 25),
    maximised by a dense brute force over the phase (the closed form of its derivative)."""
    ph = np.linspace(0.0, 2 * math.pi, 2_000_001)
    k = A * W**2 / G
    rate = k * W * np.sin(ph) / (1 + (k * np.cos(ph)) ** 2)
    return float(np.max(np.abs(rate)))


# (field, path, yaw, extremum, kind): "max" limits hold at extremum * (1 + EPS), fail at (1 - EPS);
# "min" limits (floor, arena minimum) hold at extremum - EPS, fail at extremum + EPS
CASES = [
    ("horizontal_speed", _sway((1, 0, 0)), 0.0, A * W, "max", "horizontal speed"),
    ("climb_speed", _sway((0, 0, 1)), 0.0, A * W, "max", "vertical speed"),
    ("descent_speed", _sway((0, 0, 1)), 0.0, A * W, "max", "vertical speed"),
    ("acceleration", _sway((1, 0, 0)), 0.0, A * W**2, "max", "acceleration"),
    ("tilt", _sway((1, 0, 0)), 0.0, math.atan(A * W**2 / G), "max", "tilt"),
    ("body_rate", _sway((1, 0, 0)), 0.0, _body_rate_peak(), "max", "body rate y"),
    ("yaw_rate", _sway((1, 0, 0)), FourierYaw(W, 0.0, [0.4 * math.cos(PHASE)], [0.4 * math.sin(PHASE)]),
     0.4 * W, "max", "yaw rate"),
    ("ceiling", _sway((0, 0, 1)), 0.0, 1.5 + A, "max", "altitude"),
    ("floor", _sway((0, 0, 1)), 0.0, 1.5 - A, "min", "altitude"),
]


def _sampled_peak(field, path, yaw):
    """What a sampled check at 64 samples per period would see."""
    t = np.arange(SAMPLES_PER_PERIOD) * T / SAMPLES_PER_PERIOD
    d = path.derivatives(t, 2)
    if field == "horizontal_speed":
        return np.max(np.hypot(d[1][:, 0], d[1][:, 1]))
    if field in ("climb_speed", "descent_speed"):
        return np.max(d[1][:, 2]) if field == "climb_speed" else np.max(-d[1][:, 2])
    if field == "acceleration":
        return np.max(np.linalg.norm(d[2], axis=1))
    if field == "yaw_rate":
        return np.max(np.abs(yaw.derivatives(t, 1)[1]))
    if field == "ceiling":
        return np.max(d[0][:, 2])
    if field == "floor":
        return np.min(d[0][:, 2])
    return None  # tilt and body rates: through the attitude, not sampled here


@pytest.mark.parametrize("field, path, yaw, extremum, kind, quantity", CASES,
                         ids=[c[0] for c in CASES])
def test_each_limit_on_both_sides_of_its_extremum_between_samples(field, path, yaw, extremum,
                                                                  kind, quantity):
    if kind == "max":
        inside, outside = extremum * (1 + EPS), extremum * (1 - EPS)
    else:
        inside, outside = extremum - EPS, extremum + EPS
    sampled = _sampled_peak(field, path, yaw)
    if sampled is not None:  # the premise: a sampled check would call the tight limit met
        assert (sampled < outside) if kind == "max" else (sampled > outside)
    ok = check(path, FMA, yaw, envelope=Envelope(**{field: inside}))
    bad = check(path, FMA, yaw, envelope=Envelope(**{field: outside}))
    # a body-rate limit holds on every axis: the sway turns about y only
    m_ok = next(m for m in ok.envelope if m.quantity == quantity)
    m_bad = next(m for m in bad.envelope if m.quantity == quantity)
    assert m_ok.ok and ok.feasible and ok.envelope_feasible
    assert not m_bad.ok and not bad.feasible and not bad.envelope_feasible
    # the margin is the closed form's, in the limit's own unit
    limit = -outside if field == "descent_speed" else outside
    expected = (outside - extremum) if kind == "max" else (extremum - outside)
    assert m_bad.margin == pytest.approx(expected, abs=RTOL_MARGIN * max(1.0, abs(limit)) + 1e-10)
    assert m_bad.value == pytest.approx(-extremum if field == "descent_speed" else extremum,
                                        rel=1e-9)
    assert bad.envelope_binding == m_bad and quantity in str(bad)


def test_the_arena_box_on_every_side():
    path = _sway((1, 1, 0), centre=(0.2, -0.1, 1.5))  # x in 0.2 +- A, y in -0.1 +- A
    env = Envelope(arena=(0.2 - A - EPS, 0.2 + A + EPS, -0.1 - A - EPS, -0.1 + A + EPS))
    assert check(path, FMA, envelope=env).envelope_feasible
    tight = Envelope(arena=(0.2 - A + EPS, 0.2 + A + EPS, -0.1 - A - EPS, -0.1 + A + EPS))
    rep = check(path, FMA, envelope=tight)
    (bad,) = [m for m in rep.envelope if not m.ok]
    assert (bad.quantity, bad.bound) == ("x", "min") and bad.margin == pytest.approx(-EPS, abs=1e-10)


def test_the_binding_limit_is_named_and_an_empty_envelope_changes_nothing():
    path = _sway((1, 0, 0))
    plain = check(path, FMA)
    same = check(path, FMA, envelope=Envelope())
    assert same.as_dict() == plain.as_dict() and plain.envelope == ()
    rep = check(path, FMA, envelope=Envelope(horizontal_speed=10 * A * W, acceleration=1.01 * A * W**2))
    assert rep.envelope_binding.quantity == "acceleration"
    # the rotor verdict is untouched (the extra rows may split a cell more: the same minima)
    for b, b0 in zip(rep.bounds, plain.bounds):
        assert b.margin == pytest.approx(b0.margin, abs=1e-12) and b.time == pytest.approx(b0.time, abs=1e-9)


def test_presets_cite_the_crazyflie_gyro_and_skybrush_defaults():
    assert Envelope.preset("crazyflie2").body_rate == pytest.approx(math.radians(2000))
    assert Envelope.preset("fma2011").empty
    show = Envelope.show_defaults(ground=0.0)
    assert (show.horizontal_speed, show.climb_speed, show.acceleration) == (8.0, 3.0, 4.0)
    assert show.floor > 0.0  # the floor plus a clearance, always there in a show
    merged = show.merged(Envelope(floor=0.5, horizontal_speed=2.0))
    assert merged.floor == 0.5 and merged.horizontal_speed == 2.0 and merged.acceleration == 4.0


@pytest.mark.parametrize("kwargs, field", [
    ({"horizontal_speed": -1.0}, "horizontal_speed"), ({"tilt": 2.0}, "tilt"),
    ({"floor": 2.0, "ceiling": 1.0}, "ceiling"), ({"arena": (1, 0, 0, 1)}, "arena"),
    ({"body_rate": "fast"}, "body_rate"),
])
def test_bad_limits_are_refused_naming_the_field(kwargs, field):
    with pytest.raises(InvalidInput, match=field):
        Envelope(**kwargs)


_FILE = """task = "check"
[vehicle]
preset = "crazyflie2"
[primitive]
builder = "circle"
radius = 0.5
omega = 3.0
[envelope]
defaults = ["vehicle"]
{extra}
"""


def test_the_envelope_table_of_a_problem_file_through_the_cli(tmp_path, capsys):
    from quadopt.cli import main
    from quadopt.problem import load_problem

    f = tmp_path / "p.toml"
    f.write_text(_FILE.format(extra="horizontal_speed = 1.6\nfloor = -0.2"))
    p = load_problem(f)
    assert p.envelope.body_rate == pytest.approx(math.radians(2000))  # the vehicle's cited default
    assert p.envelope.horizontal_speed == 1.6 and p.envelope.floor == -0.2
    assert main(["check", str(f)]) == 0
    assert "envelope binding: horizontal speed" in capsys.readouterr().out
    f.write_text(_FILE.format(extra="horizontal_speed = 1.4"))  # the circle flies at 1.5 m/s
    assert main(["check", str(f)]) == 1
    assert "horizontal speed 1.5 m/s passes its max 1.4 m/s" in capsys.readouterr().out
    f.write_text(_FILE.format(extra="top_speed = 1.4"))
    assert main(["check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "envelope.top_speed" in err and len(err.strip().splitlines()) == 1
    f.write_text(_FILE.format(extra="arena = [1, 0, 0]"))
    assert main(["check", str(f)]) == 2
    assert "envelope.arena" in capsys.readouterr().err


#: Central differences with step H of a smooth row: error ~ x''' H^2 / 6 relative ~1e-7 here.
FD_STEP = 1e-5
FD_RTOL = 1e-5


def test_row_derivatives_match_finite_differences():
    from quadopt.checking._envelope import envelope_rows
    from quadopt.trajectories.fourier import as_yaw

    rng = np.random.default_rng(7)
    p = FourierPrimitive(3.0, [0.1, -0.2, 1.5], 0.2 * rng.normal(size=(2, 3)), 0.2 * rng.normal(size=(2, 3)))
    yaw = as_yaw(FourierYaw(3.0, 0.3, [0.2, 0.05], [0.1, -0.1]))
    env = Envelope(horizontal_speed=5, climb_speed=2, descent_speed=2, acceleration=9, tilt=1.2,
                   body_rate=30, yaw_rate=5, floor=0.0, ceiling=3.0, arena=(-2, 2, -2, 2))
    t = np.linspace(0.1, 2.0, 7)
    rows = envelope_rows(p, FMA, t, yaw, 4, env)
    assert rows[0].shape == (len(env.limits()), t.size)
    hi = envelope_rows(p, FMA, t + FD_STEP, yaw, 4, env)
    lo = envelope_rows(p, FMA, t - FD_STEP, yaw, 4, env)
    for k in (0, 1):
        fd = (hi[k] - lo[k]) / (2 * FD_STEP)
        np.testing.assert_allclose(rows[k + 1], fd, rtol=FD_RTOL, atol=FD_RTOL * np.max(np.abs(fd)))
