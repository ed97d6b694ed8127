"""Figures of simulated flights: intended vs flown path, rotor commands against their limits, and the
paper's Fig. 7 (the 1 % saturation onsets as boxes over the predicted regions)."""

from __future__ import annotations

from typing import Any

import numpy as np

from quadopt.plot.style import (
    INFEASIBLE_MOTOR_GRAY,
    INFEASIBLE_THRUST_GRAY,
    INTENT_COLOR,
    LIMIT_COLOR,
    REPAIR_COLOR,
    ROTOR_COLORS,
    style_context,
)

__all__ = ["plot_flight", "plot_saturation_map"]

#: The paper's Fig. 7 draws its experimental onsets as blue boxes.
ONSET_COLOR = "#0072B2"


def _shade_saturated(ax: Any, t: np.ndarray, saturated: np.ndarray) -> None:
    """Shade the holds [t_k, t_k+1] during which some command was clipped."""
    if not saturated.any():
        return
    edges = np.diff(np.concatenate([[0], saturated.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for i, (a, b) in enumerate(zip(starts, stops)):
        ax.axvspan(t[a], t[b], color=LIMIT_COLOR, alpha=0.18, lw=0,
                   label="saturated" if i == 0 else None)


def plot_flight(result: Any, *, title: str | None = None):
    """A flight from :func:`quadopt.fly`: path, rotor commands and tracking error.

    Left: the intended path (gray, dashed) and the flown one, seen from above and from the side.
    Right: every rotor's commanded speed (rad/s) against the simulator's limits, the stretches
    where some command was clipped shaded; below it the tracking error in mm.

    Returns
    -------
    matplotlib Figure
    """
    from quadopt.plot.figures import new_figure

    r = result
    fig = new_figure((10.0, 5.6))
    with style_context():
        grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.5))
        top, side = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[1, 0])
        for ax, (i, j), name in ((top, (0, 1), "from above"), (side, (0, 2), "from the side")):
            ax.plot(r.reference_position[:, i], r.reference_position[:, j], "--", color=INTENT_COLOR,
                    label="intended")
            ax.plot(r.position[:, i], r.position[:, j], color=REPAIR_COLOR, lw=1.2, label="flown")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]" if j == 1 else "z [m]")
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(name)
        top.legend(loc="best")
        cmd = fig.add_subplot(grid[0, 1])
        t = r.t[:-1]
        for i in range(4):
            cmd.plot(t, r.commands[:, i], color=ROTOR_COLORS[i], lw=1.0, label=f"rotor {i + 1}")
        for lim in (r.rotor_speed_min, r.rotor_speed_max):
            cmd.axhline(lim, color=LIMIT_COLOR, lw=1.0, ls=":")
        _shade_saturated(cmd, r.t, r.saturated)
        cmd.set_ylabel("command [rad/s]")
        cmd.set_title(f"rotor commands: saturated {100 * r.saturation:.2f} % of the time")
        cmd.legend(loc="upper right", ncol=5, fontsize=7.5)
        err = fig.add_subplot(grid[1, 1], sharex=cmd)
        err.plot(r.t, 1e3 * r.tracking_error, color=REPAIR_COLOR, lw=1.0)
        _shade_saturated(err, r.t, r.saturated)
        err.set_xlabel("t [s]")
        err.set_ylabel("tracking error [mm]")
        err.set_title(f"RMS after the first period {1e3 * r.tracking_rms:.3f} mm")
        if title:
            fig.suptitle(title)
    return fig


def plot_saturation_map(smap: Any, curves: Any = None, ax: Any = None, *, title: str | None = None):
    """The paper's Fig. 7 in simulation: onset boxes over the gray predicted infeasible regions.

    Parameters
    ----------
    smap : quadopt.flight.SaturationMap
    curves : (omegas, paper, lag) arrays, optional
        Denser predicted boundaries (m) to draw the regions with; the map's own tempos otherwise.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
        Dark gray: infeasible in the paper's model; light gray: feasible there but not with the
        vehicle's motor lag; each box spans the last amplitude below 1 % saturation to the first above.
    """
    from matplotlib.patches import Patch, Rectangle

    if curves is None:
        curves = (smap.omegas, smap.paper_boundary, smap.lag_boundary)
    w, paper, lag = (np.asarray(c, dtype=float) for c in curves)
    if ax is None:
        from quadopt.plot.figures import new_figure

        ax = new_figure((6.0, 4.0)).add_subplot()
    onsets = smap.onsets
    top = 1.15 * max(float(np.nanmax(paper)), max(o.bracket[1] for o in onsets if np.isfinite(o.onset))
                     if any(np.isfinite(o.onset) for o in onsets) else 0.0)
    with style_context():
        ax.fill_between(w, paper, top, color=INFEASIBLE_THRUST_GRAY, lw=0)
        ax.fill_between(w, lag, paper, color=INFEASIBLE_MOTOR_GRAY, lw=0)
        width = 0.025 * (float(np.ptp(w)) or float(w[0]))
        for o in onsets:
            if not np.isfinite(o.onset):
                continue
            lo, hi = o.bracket
            height = max(hi - lo, 0.004 * top)
            ax.add_patch(Rectangle((o.omega - width / 2, o.onset - height / 2), width, height,
                                   facecolor=ONSET_COLOR, edgecolor="black", lw=0.6, zorder=4))
        ax.set_xlim(w.min() - 2 * width, w.max() + 2 * width)
        ax.set_ylim(0.0, top)
        ax.set_xlabel(r"$\Omega$ [rad/s]")
        ax.set_ylabel("amplitude A [m]")
        ax.legend(handles=[Patch(color=INFEASIBLE_THRUST_GRAY, label="infeasible (paper's model)"),
                           Patch(color=INFEASIBLE_MOTOR_GRAY, label="infeasible with motor lag"),
                           Patch(facecolor=ONSET_COLOR, edgecolor="black",
                                 label=f"simulated: saturated {100 * smap.threshold:g} % of the time")],
                  loc="upper right")
        ax.set_title(title or "Fig. 7 in simulation")
    return ax
