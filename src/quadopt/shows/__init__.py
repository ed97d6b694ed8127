"""Shows: primitives in sequence on a beat grid (the model), their reports, the operations that check
and repair them, the named library and the exports.

The piecewise path and yaw types a show is made of live one layer down, in
:mod:`quadopt.trajectories.piecewise`, and are re-exported here; the ``[show]`` table of a problem
file is read by the front, :func:`quadopt.problem.load_show`.
"""

from quadopt.shows._character import MotionCharacter, character, character_change
from quadopt.shows._model import Choreography, Segment, ShowItem, ShowItemKind
from quadopt.shows._operations import lengthen_transitions, repair_segments, run_show, show_envelope
from quadopt.shows._report import ItemChange, ItemReport, RepairMode, SegmentRepair, ShowReport
from quadopt.shows._show_repair import lengthen_items, repair_show, reserved_envelope
from quadopt.trajectories.piecewise import PiecewiseTrajectory, PiecewiseYaw, PolynomialPiece

__all__ = ["Choreography", "ItemChange", "ItemReport", "MotionCharacter", "PiecewiseTrajectory",
           "PiecewiseYaw", "PolynomialPiece", "RepairMode", "Segment", "SegmentRepair", "ShowItem",
           "ShowItemKind", "ShowReport", "character", "character_change", "lengthen_items",
           "lengthen_transitions", "repair_segments", "repair_show", "reserved_envelope", "run_show",
           "show_envelope"]
