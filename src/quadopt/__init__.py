"""quadopt: can this vehicle fly this motion, and if not, what is the nearest motion it can fly?

Implements and extends Schoellig, Hehn, Lupashin, D'Andrea, "Feasibility of Motion Primitives for
Choreographed Quadrocopter Flight", ACC 2011.
"""

from .check import BoundMargin, FeasibilityReport, check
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
