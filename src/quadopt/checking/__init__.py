"""Checking: is a trajectory feasible over its whole interval? The certified verdict."""

from quadopt.checking._feasibility import BoundMargin, FeasibilityReport, check, margin_signals

__all__ = ["BoundMargin", "FeasibilityReport", "check", "margin_signals"]
