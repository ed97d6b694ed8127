"""Figures of a show: rotor forces over the whole show with the segment boundaries marked, and the
path of the show in 3-D with segments and transitions told apart.

The forces come from :func:`quadopt.nominal_inputs` and the verdicts from the show report
(:func:`quadopt.shows.run_show`, certified by the checker): nothing is computed here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle
from quadopt.plot.figures import _mark, new_figure, plot_path, plot_rotor_forces
from quadopt.plot.style import BINDING_COLOR, INTENT_COLOR, style_context
from quadopt.shows import Choreography, ShowItemKind, ShowReport, run_show

__all__ = ["plot_show", "plot_show_path", "plot_show_report"]

#: Display samples per second of show for the force curves (verdicts come from the checker).
SHOW_SAMPLES_PER_SECOND = 200
#: Segment colours in the 3-D view (Okabe-Ito, after the rotor colours); transitions stay gray.
SEGMENT_COLORS = ("#0072B2", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#D55E00")
#: Transitions are shaded in this gray behind the force curves; the lead-in and lead-out (rising
#: from and settling to hover) in a lighter one, each labelled.
TRANSITION_SHADE = "0.90"
LEAD_SHADE = "0.95"
#: Beats per bar on the beat axis (common time, 4/4).
BEATS_PER_BAR = 4


def _report_of(show: Any, vehicle: Vehicle | None) -> ShowReport:
    if isinstance(show, ShowReport):
        return show
    if isinstance(show, Choreography):
        if vehicle is None:
            raise InvalidInput("vehicle", None, "a Vehicle to check the show for")
        return run_show(show, vehicle)
    raise InvalidInput("show", show, "a Choreography or a ShowReport")


def plot_show(show: Any, vehicle: Vehicle | None = None, ax: Any = None, *, title: str | None = None,
              beats: bool = True):
    """The four rotor forces over the whole show in their band [f_min, f_max] (eq. 12).

    Segment boundaries are vertical lines labelled with the segment names; transitions, the
    lead-in and the lead-out are shaded and labelled; the limit lines are labelled with their
    values. With ``beats`` a second axis on top counts beats (a major tick per bar of
    ``BEATS_PER_BAR`` beats) beside the seconds below, and the minor ticks fall on the beats. An
    infeasible part's worst bound is circled.

    Parameters
    ----------
    show : ShowReport or Choreography
        A Choreography is checked first (``vehicle`` then required).
    vehicle : Vehicle, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    rep = _report_of(show, vehicle)
    chor, veh = rep.choreography, rep.vehicle
    traj = chor.trajectory()
    if ax is None:
        ax = new_figure((9.0, 3.4)).add_subplot()
    samples = int(np.clip(chor.duration * SHOW_SAMPLES_PER_SECOND, 400, 20000))
    plot_rotor_forces(traj, veh, chor.yaw_trajectory(), rep.show, ax, samples=samples, mark=False)
    with style_context():
        bottom, top = ax.get_ylim()
        for r in rep.items:
            it = r.item
            mid = 0.5 * (it.t0 + it.t_end)
            if it.kind != ShowItemKind.SEGMENT:
                lead = it.kind in (ShowItemKind.LEAD_IN, ShowItemKind.LEAD_OUT)
                ax.axvspan(it.t0, it.t_end, color=LEAD_SHADE if lead else TRANSITION_SHADE, lw=0,
                           zorder=0, label=str(it.kind))
                ax.text(mid, bottom, str(it.kind) if lead else "trans.", ha="center", va="bottom",
                        fontsize=7, color="0.4" if r.feasible else BINDING_COLOR)
            else:
                ax.text(mid, top, it.name, ha="center", va="top", fontsize=8,
                        color="black" if r.feasible else BINDING_COLOR)
            ax.axvline(it.t0, color="0.35", lw=0.8, zorder=1)
            if not r.feasible:
                worst = r.report.binding
                _mark(ax, worst, f"{worst.quantity} {worst.bound}: {worst.margin:+.2f}")
        ax.axvline(chor.segment_boundaries()[-1], color="0.35", lw=0.8, zorder=1)
        for y, name in ((veh.f_max, "f_max"), (veh.f_min, "f_min")):
            ax.annotate(f"{name} = {y:.2f} m/s$^2$", (1.0, y), xycoords=("axes fraction", "data"),
                        xytext=(-4, 2 if name == "f_max" else -9), textcoords="offset points",
                        ha="right", fontsize=7, color="0.3")
        if beats:
            _beat_axis(ax, chor)
        verdict = "FEASIBLE" if rep.feasible else "INFEASIBLE"
        head = f"{title}: " if title else ""
        ax.set_title(f"{head}{verdict} at {chor.bpm:g} bpm (margin {rep.margin:+.2f} m/s$^2$)",
                     color="black" if rep.feasible else BINDING_COLOR, pad=30 if beats else 14)
    return ax


def _beat_axis(ax: Any, chor: Choreography) -> Any:
    """A second x axis on top in beats since the show's start (major ticks on the bars)."""
    from matplotlib.ticker import FixedLocator, MultipleLocator

    ax.xaxis.set_minor_locator(FixedLocator(chor.beat_time(np.arange(chor.n_beats + 1))))
    top = ax.secondary_xaxis("top", functions=(lambda t: (np.asarray(t) - chor.t0) / chor.beat,
                                               lambda b: chor.t0 + np.asarray(b) * chor.beat))
    top.xaxis.set_major_locator(MultipleLocator(BEATS_PER_BAR))
    top.xaxis.set_minor_locator(MultipleLocator(1))
    top.set_xlabel(f"beat at {chor.bpm:g} bpm (a major tick per bar of {BEATS_PER_BAR} beats)", fontsize=8)
    return top


def plot_show_path(show: Any, ax: Any = None, *, title: str | None = None):
    """The show's path in 3-D: segments in colour, transitions (and lead-in/out) in gray.

    Parameters
    ----------
    show : Choreography or ShowReport

    Returns
    -------
    Axes3D
    """
    chor = show.choreography if isinstance(show, ShowReport) else show
    if not isinstance(chor, Choreography):
        raise InvalidInput("show", show, "a Choreography or a ShowReport")
    if ax is None:
        ax = new_figure((5.4, 4.6)).add_subplot(projection="3d")
    # the whole show in gray (start marker, axes, equal scale), then the segments over it
    traj = chor.trajectory()
    plot_path(traj, ax, color=INTENT_COLOR, arrows=0,
              samples=int(np.clip(chor.duration * SHOW_SAMPLES_PER_SECOND, 400, 20000)))
    with style_context():
        for k, it in enumerate(i for i in chor.items() if i.kind == "segment"):
            t = np.linspace(it.t0, it.t_end, max(200, int(it.trajectory.duration * SHOW_SAMPLES_PER_SECOND)))
            p = it.trajectory.derivatives(t, 0)[0]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=SEGMENT_COLORS[k % len(SEGMENT_COLORS)], lw=1.8,
                    label=it.name)
        ax.legend(loc="upper left", fontsize=8)
        if title:
            ax.set_title(title)
    return ax


def plot_show_report(show: Any, vehicle: Vehicle | None = None, *, title: str | None = None):
    """One figure: the show's path beside its rotor forces with the boundaries marked.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rep = _report_of(show, vehicle)
    with style_context():
        fig = new_figure((12.0, 4.2))
        fig.get_layout_engine().set(wspace=0.12)  # room for the 3-D z label, which layout ignores
        grid = fig.add_gridspec(1, 2, width_ratios=(1.0, 2.2))
        plot_show_path(rep, fig.add_subplot(grid[0, 0], projection="3d"))
        plot_show(rep, ax=fig.add_subplot(grid[0, 1]))
        if title:
            fig.suptitle(title, fontsize=11)
    return fig
