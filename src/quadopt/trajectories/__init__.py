"""Trajectories: the flat outputs (position and yaw) as functions of time, with exact derivatives.

Fourier motion primitives (the paper's eq. 2), polynomial and piecewise paths, and yaw profiles.
The lowest layer: it imports nothing else of quadopt but validation and errors.
"""

from quadopt.trajectories.fourier import (
                                          ConstantYaw,
                                          FourierPrimitive,
                                          FourierYaw,
                                          Trajectory,
                                          as_yaw,
                                          circle,
                                          figure1,
                                          fourier_basis,
                                          hover,
                                          side_to_side,
)

__all__ = ["ConstantYaw", "FourierPrimitive", "FourierYaw", "Trajectory", "as_yaw", "circle", "figure1",
           "fourier_basis", "hover", "side_to_side"]

# a primitive at a changing tempo: composed with a monotone time warp (issue 16)
from quadopt.trajectories.warp import PolynomialWarp, WarpedTrajectory, WarpedYaw  # noqa: E402

__all__ += ["PolynomialWarp", "WarpedTrajectory", "WarpedYaw"]
