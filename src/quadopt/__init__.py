"""quadopt: can this vehicle fly this motion, and if not, what is the nearest motion it can fly?

Implements and extends Schoellig, Hehn, Lupashin, D'Andrea, "Feasibility of Motion Primitives for
Choreographed Quadrocopter Flight", ACC 2011.
"""

from quadopt.checking._envelope import Envelope
from quadopt.checking._feasibility import BoundMargin, FeasibilityReport, check
from quadopt.checking._many import check_many
from quadopt.errors import InvalidInput, ProblemFileError, QuadoptError, SolverFailed
from quadopt.limits import LimitExceeded, Limits, get_limits, set_limits
from quadopt.physics.dynamics import NominalInputs, nominal_inputs
from quadopt.physics.signals import rotor_forces
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.builders import circle, figure1, hover, side_to_side
from quadopt.trajectories.fourier import ConstantYaw, FourierPrimitive, FourierYaw
from quadopt.trajectories.protocols import Trajectory, Yaw

__all__ = [
    "BoundMargin", "ConstantYaw", "Envelope", "FeasibilityReport", "FourierPrimitive", "FourierYaw", "G",
    "InvalidInput", "LimitExceeded", "Limits", "NominalInputs", "ProblemFileError", "QuadoptError",
    "SolverFailed", "Trajectory", "Vehicle", "Yaw", "check", "check_many", "circle", "figure1",
    "get_limits", "hover", "nominal_inputs", "rotor_forces", "set_limits", "side_to_side",
]
__version__ = "0.1.0"

# The optimisers, figures, choreography and simulator pull in CasADi, cvxpy and matplotlib: import them on
# first use so that `import quadopt` and the checker stay quick.
_LAZY = {
    "max_amplitude": "optimisation", "trace_boundary": "optimisation", "feasibility_map": "optimisation",
    "Boundary": "optimisation", "thrust_limit_convex": "optimisation",
    "repair": "optimisation", "RepairResult": "optimisation", "thrust_projection": "optimisation",
    "RepairStatus": "optimisation", "RepairSettings": "optimisation", "BoundarySettings": "optimisation",
    "Limit": "optimisation",
    "Choreography": "shows", "Segment": "shows", "PolynomialPiece": "shows",
    "PiecewiseTrajectory": "shows", "run_show": "shows", "load_show": "problem",
    "ShowReport": "shows",
    "Drone": "shows.fleet", "Fleet": "shows.fleet", "FleetReport": "shows.fleet",
    "run_fleet": "shows.fleet", "export_fleet": "shows.fleet",
    "fly": "flight", "FlightResult": "flight", "saturation_map": "flight", "SaturationMap": "flight",
    "load_problem": "problem", "loads_problem": "problem", "Problem": "problem",
}
#: Modules reachable as attributes (``quadopt.library.what_at_tempo``), imported on first use.
_LAZY_MODULES = {"library": "shows.library", "export": "shows.export", "plot": "plot"}
__all__ += sorted(_LAZY)


def __getattr__(name: str):
    import importlib

    if name in _LAZY_MODULES:
        return importlib.import_module(f"{__name__}.{_LAZY_MODULES[name]}")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'quadopt' has no attribute {name!r}")

    return getattr(importlib.import_module(f".{module}", __name__), name)
