"""Figures draw the library's numbers: rotor forces and thrust from nominal_inputs, the binding point
from the checker, limit bands from the vehicle; files in the format of their extension."""

from __future__ import annotations

import numpy as np
import pytest

import quadopt as q
from quadopt.errors import InvalidInput
from quadopt.plot import (
    new_figure,
    plot_boundary,
    plot_check,
    plot_path,
    plot_repair,
    plot_rotor_forces,
    plot_thrust,
    sample_times,
    save_figure,
)

VEHICLE = q.Vehicle.preset("fma2011")
#: Curves are drawn from the same nominal_inputs call: equal to the last bit up to float copies.
RTOL_DRAWN = 1e-15


def test_rotor_forces_are_the_nominal_inputs_and_the_binding_point_is_the_checkers():
    prim = q.side_to_side(0.32, 8.0)  # infeasible by rotors 1 and 3 only (Fig. 4's light gray)
    ax = plot_rotor_forces(prim, VEHICLE)
    t = sample_times(prim)
    ref = q.nominal_inputs(prim, VEHICLE, t).motor_forces
    lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("$f_")]
    assert [ln.get_label() for ln in lines] == ["$f_1$", "$f_2$", "$f_3$", "$f_4$"]
    for i, ln in enumerate(lines):
        np.testing.assert_allclose(ln.get_ydata(), ref[:, i], rtol=RTOL_DRAWN)
    worst = min((b for b in q.check(prim, VEHICLE).bounds if b.quantity != "thrust"),
                key=lambda b: b.margin)
    marks = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert len(marks) == 1
    assert marks[0].get_xdata()[0] == worst.time and marks[0].get_ydata()[0] == worst.value
    limits = {round(ln.get_ydata()[0], 12) for ln in ax.get_lines() if ln.get_linestyle() == "--"}
    assert limits == {VEHICLE.f_min, VEHICLE.f_max}
    lo, hi = ax.get_ylim()
    assert lo < min(VEHICLE.f_min, ref.min()) and hi > max(VEHICLE.f_max, ref.max())


def test_thrust_curve_is_eq_17():
    prim = q.circle(0.5, 4.0)
    ax = plot_thrust(prim, VEHICLE)
    curve = ax.get_lines()[0].get_ydata()
    # eq. (31): constant thrust sqrt(A^2 W^4 + g^2) on the circle
    np.testing.assert_allclose(curve, np.hypot(0.5 * 4.0**2, q.G), rtol=1e-12)


def test_path_starts_at_t0_position():
    prim = q.figure1()
    ax = plot_path(prim)
    x, y, z = ax.get_lines()[0].get_data_3d()
    np.testing.assert_allclose([x[0], y[0], z[0]], prim.derivative(0.0), rtol=1e-15)


def test_boundary_figure_draws_both_curves():
    class B:  # the Boundary contract: omegas, thrust_limit, motor_limit
        omegas = np.array([4.0, 8.0])
        thrust_limit = np.array([1.369, 0.342])
        motor_limit = np.array([1.345, 0.305])
    ax = plot_boundary(B(), amplitude_max=2.0)
    ys = [ln.get_ydata() for ln in ax.get_lines()]
    np.testing.assert_array_equal(ys[0], B.thrust_limit)
    np.testing.assert_array_equal(ys[1], B.motor_limit)
    assert ax.get_ylim() == (0.0, 2.0)


def test_boundary_and_map_legends_say_what_the_paper_curve_removes():
    """The dotted curve of a vehicle with lag and drag is its paper's model: both legends name the
    terms it leaves out and the yaw convention it keeps, and the dashed curve the terms it has."""
    from quadopt.plot.maps import plot_feasibility_map

    class B:
        omegas = np.array([4.0, 8.0])
        thrust_limit = np.array([1.0, 0.3])
        motor_limit = np.array([0.9, 0.2])

    class P(B):
        motor_limit = np.array([0.95, 0.25])

    cf2 = q.Vehicle.preset("crazyflie2")
    own = "single-rotor limit, motor lag tau = 72 ms + rotor drag"
    paper = "single-rotor limit, paper's model (no motor lag, no rotor drag; heading yaw)"
    ax = plot_boundary(B(), paper_boundary=P(), vehicle=cf2)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert own in labels and paper in labels
    dotted = [ln for ln in ax.get_lines() if ln.get_label() == paper]
    np.testing.assert_array_equal(dotted[0].get_ydata(), P.motor_limit)
    ax = plot_feasibility_map([0.1, 0.5], [4.0, 8.0], np.zeros((2, 2), dtype=int), B(),
                              paper_boundary=P(), vehicle=cf2)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert own in labels and paper in labels


@pytest.mark.parametrize("ext, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_save_by_extension(tmp_path, ext, magic):
    fig = plot_check(q.figure1(), VEHICLE, title="Fig. 1")
    path = save_figure(fig, tmp_path / "sub" / f"f{ext}")
    assert path.read_bytes()[: len(magic)] == magic


def test_save_rejects_unknown_extension(tmp_path):
    with pytest.raises(InvalidInput, match=r"\.png, \.svg, \.pdf"):
        save_figure(new_figure(), tmp_path / "f.gif")


def test_repair_figure_shares_the_force_axis():
    fig = plot_repair(q.side_to_side(0.32, 8.0), q.side_to_side(0.29, 8.0), VEHICLE)
    force_axes = [ax for ax in fig.axes if ax.get_ylabel().startswith("rotor force")]
    assert len(force_axes) == 2
    assert force_axes[0].get_ylim() == force_axes[1].get_ylim()
    assert "INFEASIBLE" in force_axes[0].get_title() and "FEASIBLE" in force_axes[1].get_title()
