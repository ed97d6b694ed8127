"""Physics: the vehicle and the map from a path's derivatives to its nominal inputs.

``jet`` (truncated Taylor arithmetic), ``vehicle`` (parameters and presets), ``dynamics`` (the one
copy of the rigid-body expressions: thrust, attitude, body rates, torques, rotor forces) and the
compiled kernel generated from the same expression graph.
"""

from quadopt.physics.dynamics import NominalInputs, nominal_inputs, rotor_forces
from quadopt.physics.vehicle import G, Vehicle, as_vehicle

__all__ = ["G", "NominalInputs", "Vehicle", "as_vehicle", "nominal_inputs", "rotor_forces"]
