"""Shows: primitives in sequence on a beat grid, their reports, the named library and the exports."""

from quadopt.shows._choreography import (
                                         Choreography,
                                         PiecewiseTrajectory,
                                         PiecewiseYaw,
                                         PolynomialPiece,
                                         Segment,
                                         ShowReport,
                                         lengthen_transitions,
                                         load_show,
                                         repair_segments,
                                         run_show,
)

__all__ = ["Choreography", "PiecewiseTrajectory", "PiecewiseYaw", "PolynomialPiece", "Segment", "ShowReport",
           "lengthen_transitions", "load_show", "repair_segments", "run_show"]
