"""Physics: the vehicle and the map from a path's derivatives to its nominal inputs.

``jet`` (truncated Taylor arithmetic), ``vehicle`` (parameters and presets), ``dynamics`` (the one
copy of the rigid-body expressions: thrust, attitude, body rates, torques, rotor forces, motor
commands), ``envelope`` (the safety envelope's limits and their rows on the same jets),
``_kernel`` (the compiled evaluator generated from the same expression graph) and
``signals`` (the one entry to the kernel or its numpy fallback, for many samples).
"""

from quadopt.physics.dynamics import NominalInputs, command_jets, nominal_inputs
from quadopt.physics.envelope import Envelope, envelope_jets
from quadopt.physics.signals import Signals, rotor_forces, signals
from quadopt.physics.vehicle import YAW_CONVENTIONS, G, Vehicle, as_vehicle

__all__ = ["Envelope", "G", "NominalInputs", "Signals", "Vehicle", "YAW_CONVENTIONS", "as_vehicle",
           "command_jets", "envelope_jets", "nominal_inputs", "rotor_forces", "signals"]
