"""One look for every quadopt figure: colours, sizes and the paper's grays.

Every figure function draws inside :func:`style_context`, so a figure looks the same whether it is
made by the command line, the demo or a notebook, and the user's own rcParams are left alone.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

__all__ = [
    "FEASIBLE_COLOR", "INFEASIBLE_MOTOR_GRAY", "INFEASIBLE_THRUST_GRAY", "INTENT_COLOR", "LIMIT_COLOR",
    "REPAIR_COLOR", "ROTOR_COLORS", "THRUST_COLOR", "BINDING_COLOR", "motor_limit_labels", "style_context",
]

#: Rotor forces f1..f4 (paper numbering), colour-blind-safe (Okabe-Ito).
ROTOR_COLORS = ("#0072B2", "#E69F00", "#009E73", "#CC79A7")
THRUST_COLOR = "#333333"
#: The paper's Figs. 4-6: dark gray = infeasible by collective thrust, light gray = by single rotors.
INFEASIBLE_THRUST_GRAY = "0.40"
INFEASIBLE_MOTOR_GRAY = "0.78"
FEASIBLE_COLOR = "white"
#: Shading of the forbidden force range outside [f_min, f_max].
LIMIT_COLOR = "#D55E00"
BINDING_COLOR = "#D55E00"
INTENT_COLOR = "#999999"
REPAIR_COLOR = "#0072B2"

_RC = {
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "savefig.bbox": "tight",
    "font.size": 9.5,
    "axes.titlesize": 10.5,
    "axes.labelsize": 9.5,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.alpha": 0.25,
    "grid.linewidth": 0.6,
    "legend.frameon": False,
    "legend.fontsize": 8.5,
    "lines.linewidth": 1.6,
}


@contextlib.contextmanager
def style_context() -> Iterator[None]:
    """Matplotlib rcParams of quadopt's figures, restored on exit."""
    import matplotlib as mpl

    with mpl.rc_context(_RC):
        yield


def motor_limit_labels(vehicle: Any) -> tuple[str, str]:
    """Legend labels of a boundary's single-rotor curve and of its paper's model's, for a vehicle
    whose physics goes beyond the paper's (:meth:`quadopt.Vehicle.paper_model`): what the first
    includes, what the second removes, and that both keep the vehicle's yaw convention."""
    terms = vehicle.beyond_paper(values=True)
    removed = "".join("no " + t + ", " for t in vehicle.beyond_paper()).removesuffix(", ")
    own = "single-rotor limit, " + " + ".join(terms) if terms else "single-rotor limit (eq. 12)"
    kept = f"{vehicle.yaw_convention} yaw"
    return own, f"single-rotor limit, paper's model ({removed + '; ' if removed else ''}{kept})"
