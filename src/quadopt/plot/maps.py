"""Feasibility maps drawn the paper's way (Figs. 4-6): amplitude in m against frequency in rad/s."""

from __future__ import annotations

from typing import Any

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.plot.style import (
    FEASIBLE_COLOR,
    INFEASIBLE_MOTOR_GRAY,
    INFEASIBLE_THRUST_GRAY,
    motor_limit_labels,
    style_context,
)

__all__ = ["plot_feasibility_map"]


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around grid points (half-way between neighbours), for ``pcolormesh``."""
    if x.size == 1:
        half = 0.5 * abs(x[0]) if x[0] else 0.5
        return np.array([x[0] - half, x[0] + half])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])


def plot_feasibility_map(amplitudes: Any, omegas: Any, fmap: Any, boundary: Any = None, ax: Any = None,
                         title: str | None = None, paper_boundary: Any = None, vehicle: Any = None):
    """Draw a map from :func:`quadopt.feasibility_map`: white feasible, light gray infeasible by single
    rotors (eq. 12), dark gray infeasible by collective thrust (eq. 18).

    Parameters
    ----------
    amplitudes : (M,) array, m
    omegas : (W,) array, rad/s
    fmap : (M, W) int array
        0 feasible, 1 single rotors, 2 collective thrust.
    boundary : quadopt.Boundary, optional
        Its thrust (solid) and single-rotor (dashed) curves are drawn over the map.
    ax : matplotlib Axes, optional
        A new figure (outside pyplot) when omitted.
    title : str, optional
    paper_boundary : quadopt.Boundary, optional
        For a vehicle with motor lag or rotor drag: the boundary of its paper's model
        (:meth:`quadopt.Vehicle.paper_model`: neither term, the yaw convention kept), drawn dotted
        beside the flight-realistic one of ``boundary``.
    vehicle : quadopt.Vehicle, optional
        The map's vehicle: the legend says what its curve includes and the paper's removes.

    Returns
    -------
    matplotlib Axes
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    amps = np.asarray(amplitudes, dtype=float)
    w = np.asarray(omegas, dtype=float)
    m = np.asarray(fmap)
    if amps.ndim != 1 or w.ndim != 1 or m.shape != (amps.size, w.size):
        raise InvalidInput("fmap", fmap, f"an array of shape (len(amplitudes), len(omegas)) = "
                                         f"({amps.size}, {w.size}), got {m.shape}")
    if not np.all(np.isin(m, (0, 1, 2))):
        raise InvalidInput("fmap", fmap, "entries 0 (feasible), 1 (single rotors) or 2 (thrust)")
    if ax is None:
        from quadopt.plot.figures import new_figure

        ax = new_figure((6.0, 4.0)).add_subplot()
    own_label, paper_label = ("single-rotor limit (eq. 12)", "single-rotor limit, paper's model")
    if vehicle is not None:
        own_label, paper_label = motor_limit_labels(vehicle)
    cmap = ListedColormap([FEASIBLE_COLOR, INFEASIBLE_MOTOR_GRAY, INFEASIBLE_THRUST_GRAY])
    norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N)
    with style_context():
        ax.pcolormesh(_edges(w), _edges(amps), m, cmap=cmap, norm=norm, shading="flat",
                      rasterized=True)
        handles = [Patch(color=INFEASIBLE_THRUST_GRAY, label="infeasible: collective thrust"),
                   Patch(color=INFEASIBLE_MOTOR_GRAY, label="infeasible: single rotors")]
        if boundary is not None:
            bw = np.asarray(boundary.omegas, dtype=float)
            (lt,) = ax.plot(bw, boundary.thrust_limit, color="black", lw=1.2, label="thrust limit (eq. 18)")
            (lm,) = ax.plot(bw, boundary.motor_limit, color="black", lw=1.2, ls="--", label=own_label)
            handles += [lt, lm]
        if paper_boundary is not None:
            (lp,) = ax.plot(np.asarray(paper_boundary.omegas, dtype=float), paper_boundary.motor_limit,
                            color="black", lw=1.0, ls=":", label=paper_label)
            handles.append(lp)
        ax.set_xlim(_edges(w)[0], _edges(w)[-1])
        ax.set_ylim(max(0.0, _edges(amps)[0]), _edges(amps)[-1])
        ax.set_xlabel(r"frequency $\Omega$ [rad/s]")
        ax.set_ylabel("amplitude $A$ [m]")
        ax.grid(False)
        ax.legend(handles=handles, loc="upper right", frameon=True, framealpha=0.9)
        if title:
            ax.set_title(title)
    return ax
