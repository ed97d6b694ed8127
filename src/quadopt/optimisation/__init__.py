"""Optimisation: largest feasible amplitudes, boundaries, maps, convex thrust limits and repair.

Every result is certified by :func:`quadopt.checking.check`. CasADi and cvxpy are imported on first
use inside the solvers, so importing this package stays cheap.

Private modules, by algorithm (the public names are re-exported here, ``scipy.optimize`` style):

- ``_amplitude``: :func:`max_amplitude`, the first boundary above zero (NLP, checker, bracket);
- ``_convex``: :func:`thrust_limit_convex`, the thrust limit as a cone program;
- ``_continuation``: :func:`trace_boundary` and :class:`Boundary`, continuation in omega;
- ``_maps``: :func:`feasibility_map`, with the sampled ``_screen``;
- ``_context``: the per-question context the four share (vehicle, yaw, limit, checker, NLP);
- ``_repair``: :func:`repair`, with its stages ``_projection`` (convex, thrust only),
  ``_rotor_nlp`` and ``_refinement`` (IPOPT on the rotors, refined by the checker), ``_scaling``
  (pure scalings), ``_coefficients`` (the Parseval distance) and ``_repair_result``;
- ``_bracket``: the one bracketing search on the checker's margin that all of them end with;
- ``_settings``: the tuning knobs, :class:`BoundarySettings` and :class:`RepairSettings`;
- ``_inputs`` (validation, :class:`Limit`), ``_constraints`` (the sampled limits), ``_solvers``
  (back-ends and the one bounded cache of built solvers).
"""

from quadopt.optimisation._amplitude import max_amplitude
from quadopt.optimisation._continuation import Boundary, trace_boundary
from quadopt.optimisation._convex import thrust_limit_convex
from quadopt.optimisation._inputs import Limit
from quadopt.optimisation._maps import feasibility_map
from quadopt.optimisation._repair import (
           RepairResult,
           RepairStatus,
           parseval_distance,
           repair,
           thrust_projection,
)
from quadopt.optimisation._settings import BoundarySettings, RepairSettings

__all__ = ["Boundary", "BoundarySettings", "Limit", "RepairResult", "RepairSettings", "RepairStatus",
           "feasibility_map", "max_amplitude", "parseval_distance", "repair", "thrust_limit_convex",
           "thrust_projection", "trace_boundary"]
