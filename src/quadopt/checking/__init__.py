"""Checking: is a trajectory feasible over its whole interval? The certified verdict."""

from quadopt.checking._envelope import Envelope, EnvelopeMargin, binding_limit
from quadopt.checking._feasibility import (
    BoundMargin,
    FeasibilityReport,
    MarginRows,
    check,
    margin_rows,
    margin_signals,
)
from quadopt.checking._many import check_many

__all__ = ["BoundMargin", "Envelope", "EnvelopeMargin", "FeasibilityReport", "MarginRows",
           "binding_limit", "check", "check_many", "margin_rows", "margin_signals"]
