"""Optimisation: largest feasible amplitudes, boundaries, maps, convex thrust limits and repair.

Every result is certified by :func:`quadopt.checking.check`. CasADi and cvxpy are imported on first
use inside the solvers, so importing this package stays cheap.
"""

from quadopt.optimisation._boundary import (
                                            Boundary,
                                            feasibility_map,
                                            max_amplitude,
                                            thrust_limit_convex,
                                            trace_boundary,
)
from quadopt.optimisation._repair import RepairResult, parseval_distance, repair, thrust_projection

__all__ = ["Boundary", "RepairResult", "feasibility_map", "max_amplitude", "parseval_distance", "repair",
           "thrust_limit_convex", "thrust_projection", "trace_boundary"]
