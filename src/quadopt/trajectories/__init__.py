"""Trajectories: the flat outputs (position and yaw) as functions of time, with exact derivatives.

Fourier motion primitives (the paper's eq. 2), polynomial and piecewise paths, and yaw profiles,
with the contracts every layer above calls (:class:`Trajectory`, :class:`Yaw`).
The lowest layer: it imports nothing else of quadopt but validation and errors.
"""

from quadopt.trajectories.builders import (
    BUILDERS,
    Builder,
    build,
    circle,
    figure1,
    figure_eight,
    helix,
    hover,
    side_to_side,
    vertical_bounce,
)
from quadopt.trajectories.fourier import ConstantYaw, FourierPrimitive, FourierYaw, as_yaw, fourier_basis
from quadopt.trajectories.piecewise import (
    PiecewiseTrajectory,
    PiecewiseYaw,
    PolynomialPiece,
    PolynomialYaw,
    SegmentYaw,
    hermite_piece,
    transition,
    yaw_transition,
)
from quadopt.trajectories.protocols import Trajectory, TrajectoryBase, Yaw, YawBase

__all__ = ["BUILDERS", "Builder", "build", "figure_eight", "helix", "vertical_bounce",
           "ConstantYaw", "FourierPrimitive", "FourierYaw", "PiecewiseTrajectory", "PiecewiseYaw",
           "PolynomialPiece", "PolynomialYaw", "SegmentYaw", "Trajectory", "TrajectoryBase", "Yaw", "YawBase",
           "as_yaw", "circle", "figure1", "fourier_basis", "hermite_piece", "hover", "side_to_side",
           "transition", "yaw_transition"]

# a primitive at a changing tempo: composed with a monotone time warp (issue 16)
from quadopt.trajectories.warp import PolynomialWarp, WarpedTrajectory, WarpedYaw  # noqa: E402

__all__ += ["PolynomialWarp", "WarpedTrajectory", "WarpedYaw"]
