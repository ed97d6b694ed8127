"""Flight: closed-loop flights in the simulator rotorpy, and the paper's Fig. 7 experiment.

Sits above ``shows/`` in the layers: it flies primitives, paths and shows with rotorpy's
``Multirotor`` as the plant (never re-implementing its step) and quadopt's geometric tracking
controller, which feeds the nominal inputs of ``physics/`` forward.
"""

from quadopt.flight._controller import ControllerKind, GeometricController, Reference, RotorpySE3
from quadopt.flight._fly import FlightResult, fly
from quadopt.flight._plant import INSTALL_HINT, SimulatorMissing, rotorpy_params
from quadopt.flight._saturation import SaturationMap, SaturationOnset, saturation_map, saturation_onset

__all__ = ["ControllerKind", "FlightResult", "GeometricController", "INSTALL_HINT", "Reference",
           "RotorpySE3", "SaturationMap", "SaturationOnset", "SimulatorMissing", "fly", "rotorpy_params",
           "saturation_map", "saturation_onset"]
