"""quadopt: can this vehicle fly this motion, and if not, what is the nearest motion it can fly?

Implements and extends Schoellig, Hehn, Lupashin, D'Andrea, "Feasibility of Motion Primitives for
Choreographed Quadrocopter Flight", ACC 2011.
"""

from .feasibility import BoundMargin, FeasibilityReport, check
from .dynamics import NominalInputs, nominal_inputs
from .errors import InvalidInput, ProblemFileError, QuadoptError, SolverFailed
from .primitive import (ConstantYaw, FourierPrimitive, FourierYaw, Trajectory, circle, figure1, hover,
                        side_to_side)
from .vehicle import G, Vehicle

__all__ = [
    "BoundMargin", "ConstantYaw", "FeasibilityReport", "FourierPrimitive", "FourierYaw", "G",
    "InvalidInput", "NominalInputs", "ProblemFileError", "QuadoptError", "SolverFailed", "Trajectory",
    "Vehicle", "check", "circle", "figure1", "hover", "nominal_inputs", "side_to_side",
]
__version__ = "0.1.0"

# The optimisers, figures and choreography pull in CasADi, cvxpy and matplotlib: import them on
# first use so that `import quadopt` and the checker stay quick.
_LAZY = {
    "max_amplitude": "boundary", "trace_boundary": "boundary", "feasibility_map": "boundary",
    "Boundary": "boundary", "thrust_limit_convex": "boundary",
    "repair": "repairing", "RepairResult": "repairing", "thrust_projection": "repairing",
    "Choreography": "choreography", "Segment": "choreography", "PolynomialPiece": "choreography",
    "PiecewiseTrajectory": "choreography", "run_show": "choreography", "load_show": "choreography",
    "ShowReport": "choreography",
    "load_problem": "problem", "loads_problem": "problem", "Problem": "problem",
}
__all__ += sorted(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'quadopt' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{module}", __name__), name)
