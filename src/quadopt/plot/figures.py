"""Figures of one primitive: its 3-D path (Fig. 1), rotor forces and thrust against their limits,
the feasibility boundaries over frequency, and an intent beside its repair.

Every function returns matplotlib objects built without :mod:`matplotlib.pyplot` (no global figure
registry, no GUI backend needed); pass ``ax=`` to draw into an axes of your own. The nominal inputs
come from :func:`quadopt.nominal_inputs` and the verdicts from :func:`quadopt.check`: the figures
compute nothing of their own.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.errors import InvalidInput
from quadopt.physics.dynamics import nominal_inputs
from quadopt.physics.vehicle import Vehicle
from quadopt.plot.style import (
    BINDING_COLOR,
    INFEASIBLE_MOTOR_GRAY,
    INFEASIBLE_THRUST_GRAY,
    INTENT_COLOR,
    LIMIT_COLOR,
    REPAIR_COLOR,
    ROTOR_COLORS,
    THRUST_COLOR,
    motor_limit_labels,
    style_context,
)

__all__ = [
    "FIGURE_FORMATS", "new_figure", "plot_boundary", "plot_check", "plot_path", "plot_repair",
    "plot_rotor_forces", "plot_thrust", "save_figure", "sample_times",
]

#: File types :func:`save_figure` writes, by extension.
FIGURE_FORMATS = (".png", ".svg", ".pdf")
#: Samples per shortest time scale of the path for smooth curves (display only; verdicts come
#: from the checker, which finds the true extrema between samples).
SAMPLES_PER_FEATURE_PLOT = 80
MIN_SAMPLES, MAX_SAMPLES = 400, 6000


def new_figure(figsize: tuple[float, float] = (7.0, 4.0)):
    """A matplotlib Figure outside pyplot's registry (safe in loops, tests and servers)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write ``fig`` to ``path``; the format follows the extension (.png, .svg, .pdf)."""
    path = Path(path)
    if path.suffix.lower() not in FIGURE_FORMATS:
        raise InvalidInput("figure path", str(path), "a file name ending in " + ", ".join(FIGURE_FORMATS))
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def sample_times(trajectory: Any, samples: int | None = None) -> np.ndarray:
    """Evenly spaced display times over the trajectory's interval, s."""
    if samples is None:
        scale = float(getattr(trajectory, "time_scale", trajectory.duration))
        n = int(trajectory.duration / max(scale, 1e-9) * SAMPLES_PER_FEATURE_PLOT)
        samples = int(np.clip(n, MIN_SAMPLES, MAX_SAMPLES))
    return np.linspace(trajectory.t0, trajectory.t0 + trajectory.duration, samples)


def _axes3d(ax: Any):
    if ax is None:
        fig = new_figure((5.0, 4.4))
        ax = fig.add_subplot(projection="3d")
    return ax


def plot_path(trajectory: Any, ax: Any = None, *, color: str = REPAIR_COLOR, label: str | None = None,
              arrows: int = 6, title: str | None = None, samples: int | None = None):
    """The 3-D path with its start (dot) and direction of travel (arrows), as in the paper's Fig. 1.

    Parameters
    ----------
    trajectory : Trajectory
        Position in m over its interval.
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Drawn into a new figure when omitted.
    arrows : int
        Number of direction arrows along the path.

    Returns
    -------
    Axes3D
    """
    ax = _axes3d(ax)
    t = sample_times(trajectory, samples)
    d = trajectory.derivatives(t, 1)
    p, v = d[0], d[1]
    with style_context():
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=color, label=label, lw=1.8)
        ax.scatter(*p[0], color=color, s=36, depthshade=False, edgecolor="black", zorder=5)
        ax.text(*p[0], "  start", fontsize=8)
        if arrows > 0:
            idx = np.linspace(0, t.size - 1, arrows + 1, dtype=int)[:-1] + t.size // (2 * arrows)
            speed = np.linalg.norm(v[idx], axis=1, keepdims=True)
            span = max(float(np.ptp(p, axis=0).max()), 1e-6)
            u = np.divide(v[idx], speed, out=np.zeros_like(v[idx]), where=speed > 0) * 0.08 * span
            ax.quiver(p[idx, 0], p[idx, 1], p[idx, 2], u[:, 0], u[:, 1], u[:, 2], color=color,
                      arrow_length_ratio=0.6, linewidth=1.2)
        from matplotlib.ticker import MaxNLocator

        # equal scale on the three axes, but a flat or straight path keeps a readable box
        lo, hi = p.min(axis=0), p.max(axis=0)
        if ax.has_data() and getattr(ax, "_quadopt_box", None) is not None:
            lo, hi = np.minimum(lo, ax._quadopt_box[0]), np.maximum(hi, ax._quadopt_box[1])
        ax._quadopt_box = (lo, hi)
        span = max(float((hi - lo).max()), 0.1)
        ranges = np.maximum(hi - lo, 0.3 * span)
        mid = 0.5 * (lo + hi)
        for setter, m, r in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, ranges):
            setter(m - 0.5 * r, m + 0.5 * r)
        ax.set_box_aspect(tuple(ranges))
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(4))
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        if title:
            ax.set_title(title)
    return ax


def _report(trajectory: Any, vehicle: Vehicle, yaw: Any, report: FeasibilityReport | None):
    return report if report is not None else check(trajectory, vehicle, yaw)


def _limit_band(ax: Any, lo: float, hi: float, data: np.ndarray) -> None:
    """Shade the forbidden ranges below ``lo`` and above ``hi`` and set the y-range to show both."""
    top = max(hi, float(np.max(data))) if data.size else hi
    bot = min(lo, float(np.min(data))) if data.size else lo
    pad = 0.08 * (top - bot + 1e-9)
    ymin, ymax = bot - pad, top + pad
    far = 100.0 * (top - bot + 1.0)  # the shading outlasts any later change of the y-range
    ax.axhspan(hi, hi + far, color=LIMIT_COLOR, alpha=0.10, lw=0)
    ax.axhspan(lo - far, lo, color=LIMIT_COLOR, alpha=0.10, lw=0)
    for y in (lo, hi):
        ax.axhline(y, color=LIMIT_COLOR, lw=0.9, ls="--")
    ax.set_ylim(ymin, ymax)


def _mark(ax: Any, bound: Any, text: str) -> None:
    ax.plot([bound.time], [bound.value], marker="o", ms=7, mfc="none", mec=BINDING_COLOR, mew=1.8,
            zorder=6)
    ax.annotate(text, (bound.time, bound.value), xytext=(6, 6), textcoords="offset points",
                fontsize=8, color=BINDING_COLOR)


def plot_rotor_forces(trajectory: Any, vehicle: Vehicle, yaw: Any = 0.0,
                      report: FeasibilityReport | None = None, ax: Any = None, *,
                      title: str | None = None, samples: int | None = None,
                      linestyle: str = "-", alpha: float = 1.0, mark: bool = True):
    """The four rotor forces f1..f4 over time inside the band [f_min, f_max] (eq. 12).

    The forbidden ranges are shaded; the rotor bound with the least slack (from the checker, which
    finds the true extremum between samples) is circled and labelled.

    Returns
    -------
    matplotlib.axes.Axes
    """
    if ax is None:
        ax = new_figure((6.4, 3.2)).add_subplot()
    t = sample_times(trajectory, samples)
    f = nominal_inputs(trajectory, vehicle, t, yaw).motor_forces
    with style_context():
        for i in range(4):
            ax.plot(t, f[:, i], color=ROTOR_COLORS[i], ls=linestyle, alpha=alpha, label=f"$f_{i + 1}$")
        _limit_band(ax, vehicle.f_min, vehicle.f_max, f)
        if mark:
            rep = _report(trajectory, vehicle, yaw, report)
            worst = min((b for b in rep.bounds if b.quantity != "thrust"), key=lambda b: b.margin)
            _mark(ax, worst, f"{worst.quantity} {worst.bound}: {worst.margin:+.2f}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("rotor force $f_i$ [m/s$^2$]")
        ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, handlelength=1.2)
        ax.set_xlim(t[0], t[-1])
        if title:
            ax.set_title(title)
    return ax


def plot_thrust(trajectory: Any, vehicle: Vehicle, yaw: Any = 0.0,
                report: FeasibilityReport | None = None, ax: Any = None, *,
                title: str | None = None, samples: int | None = None):
    """Collective thrust f = ||s_ddot + g e3|| (eq. 17) over time inside [4 f_min, 4 f_max] (eq. 13)."""
    if ax is None:
        ax = new_figure((6.4, 2.6)).add_subplot()
    t = sample_times(trajectory, samples)
    thrust = nominal_inputs(trajectory, vehicle, t, yaw).thrust
    with style_context():
        ax.plot(t, thrust, color=THRUST_COLOR, label="f")
        _limit_band(ax, vehicle.thrust_min, vehicle.thrust_max, thrust)
        rep = _report(trajectory, vehicle, yaw, report)
        worst = min((b for b in rep.bounds if b.quantity == "thrust"), key=lambda b: b.margin)
        _mark(ax, worst, f"thrust {worst.bound}: {worst.margin:+.2f}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("thrust $f$ [m/s$^2$]")
        ax.set_xlim(t[0], t[-1])
        if title:
            ax.set_title(title)
    return ax


def _verdict(report: FeasibilityReport) -> str:
    if report.feasible:
        return f"FEASIBLE (margin {report.margin:+.2f} m/s$^2$)"
    b = report.binding
    return f"INFEASIBLE: {b.quantity} {b.bound} by {-b.margin:.2f} m/s$^2$ at t = {b.time:.2f} s"


def plot_check(trajectory: Any, vehicle: Vehicle, yaw: Any = 0.0,
               report: FeasibilityReport | None = None, *, title: str | None = None):
    """One figure for one check: the 3-D path, the rotor forces and the thrust, with the verdict.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rep = _report(trajectory, vehicle, yaw, report)
    with style_context():
        fig = new_figure((10.0, 4.8))
        fig.get_layout_engine().set(wspace=0.10)  # room for the 3-D z label, which layout ignores
        grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.45), height_ratios=(1.5, 1.0))
        plot_path(trajectory, fig.add_subplot(grid[:, 0], projection="3d"))
        ax_f = fig.add_subplot(grid[0, 1])
        plot_rotor_forces(trajectory, vehicle, yaw, rep, ax_f)
        ax_f.set_xlabel("")
        ax_t = fig.add_subplot(grid[1, 1], sharex=ax_f)
        plot_thrust(trajectory, vehicle, yaw, rep, ax_t)
        head = f"{title}: " if title else ""
        fig.suptitle(f"{head}{_verdict(rep)} on {vehicle.name}", fontsize=11,
                     color="black" if rep.feasible else BINDING_COLOR)
    return fig


def plot_boundary(boundary: Any, ax: Any = None, *, title: str | None = None, paper_boundary: Any = None,
                  amplitude_max: float | None = None, vehicle: Vehicle | None = None):
    """The largest feasible amplitude against frequency: collective thrust and single rotors.

    Parameters
    ----------
    boundary : quadopt.boundary.Boundary
        ``omegas`` (rad/s), ``thrust_limit`` and ``motor_limit`` (m).
    paper_boundary : quadopt.boundary.Boundary, optional
        For a vehicle with motor lag or rotor drag, the boundary of its paper's model
        (:meth:`quadopt.Vehicle.paper_model`: neither term, the yaw convention kept): its
        single-rotor curve is drawn dotted beside the flight-realistic one.
    vehicle : quadopt.Vehicle, optional
        The boundary's vehicle: the legend says what its curve includes and the paper's removes.

    Notes
    -----
    Shaded like the paper's Figs. 4-6: above the thrust curve (eqs. 22, 32) dark gray, between
    the two curves (single rotors, eq. 12) light gray.
    """
    if ax is None:
        ax = new_figure((6.0, 4.0)).add_subplot()
    w = np.asarray(boundary.omegas, dtype=float)
    thrust = np.asarray(boundary.thrust_limit, dtype=float)
    motor = np.asarray(boundary.motor_limit, dtype=float)
    top = amplitude_max if amplitude_max is not None else float(np.nanmax(
        np.where(np.isfinite(motor), motor, np.nan))) * 1.6
    top = top if math.isfinite(top) and top > 0 else 1.0
    with style_context():
        ax.fill_between(w, np.minimum(thrust, top), top, color=INFEASIBLE_THRUST_GRAY, lw=0,
                        label="infeasible: collective thrust")
        ax.fill_between(w, np.minimum(motor, top), np.minimum(thrust, top), color=INFEASIBLE_MOTOR_GRAY,
                        lw=0, label="infeasible: single rotors")
        ax.plot(w, np.minimum(thrust, top), color="black", lw=1.2)
        own_label, paper_label = (None, "single-rotor limit, paper's model")
        if vehicle is not None and not vehicle.is_paper_model:
            own_label, paper_label = motor_limit_labels(vehicle)
        ax.plot(w, np.minimum(motor, top), color="black", lw=1.2, ls="--", label=own_label)
        if paper_boundary is not None:
            ax.plot(np.asarray(paper_boundary.omegas, dtype=float),
                    np.minimum(np.asarray(paper_boundary.motor_limit, dtype=float), top), color="black",
                    lw=1.0, ls=":", label=paper_label)
        ax.set_xlim(w[0], w[-1])
        ax.set_ylim(0, top)
        ax.set_xlabel(r"frequency $\Omega$ [rad/s]")
        ax.set_ylabel("amplitude $A$ [m]")
        ax.legend(loc="upper right", frameon=True, framealpha=0.9)  # readable over the dark gray
        ax.grid(False)
        if title:
            ax.set_title(title)
    return ax


def plot_repair(intent: Any, repaired: Any, vehicle: Vehicle, yaw: Any = 0.0, *,
                title: str | None = None, intent_report: FeasibilityReport | None = None,
                repaired_report: FeasibilityReport | None = None):
    """The intent beside its repair: both paths in 3-D, and the rotor forces of each in their band.

    Returns
    -------
    matplotlib.figure.Figure
    """
    r0 = _report(intent, vehicle, yaw, intent_report)
    r1 = _report(repaired, vehicle, yaw, repaired_report)
    with style_context():
        fig = new_figure((10.5, 5.0))
        fig.get_layout_engine().set(wspace=0.10)
        grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.45))
        ax3 = fig.add_subplot(grid[:, 0], projection="3d")
        plot_path(intent, ax3, color=INTENT_COLOR, label="intent", arrows=0)
        plot_path(repaired, ax3, color=REPAIR_COLOR, label="repair")
        ax3.legend(loc="upper left")
        ax_i = fig.add_subplot(grid[0, 1])
        plot_rotor_forces(intent, vehicle, yaw, r0, ax_i, title="intent: " + _verdict(r0))
        ax_i.set_xlabel("")
        ax_r = fig.add_subplot(grid[1, 1], sharex=ax_i)
        plot_rotor_forces(repaired, vehicle, yaw, r1, ax_r, title="repair: " + _verdict(r1))
        lo = min(ax_i.get_ylim()[0], ax_r.get_ylim()[0])
        hi = max(ax_i.get_ylim()[1], ax_r.get_ylim()[1])
        for ax in (ax_i, ax_r):
            ax.set_ylim(lo, hi)
        if title:
            fig.suptitle(title, fontsize=11)
    return fig
