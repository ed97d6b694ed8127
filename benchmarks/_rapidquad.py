"""The peer baseline: RapidQuad's recursive thrust-feasibility test, written from the paper.

Mueller, Hehn and D'Andrea, "A computationally efficient motion primitive for quadrocopter
trajectory generation", IEEE T-RO 31(6), 2015, Sec. V (input feasibility), thrust part only: on
a section of a polynomial segment, each axis's acceleration (with gravity) is bounded by its
values at the section's ends and at the roots of the jerk inside it; the thrust's square is then
bounded above by the sum over the axes of the larger squared bound, and below by the sum of the
squared distances of each axis's range from zero. A section whose upper bound is within the thrust
limit and whose lower bound is above the minimum is feasible; one whose lower bound exceeds the
maximum (or whose upper bound is below the minimum) is infeasible; otherwise it is halved, until a
minimum section length, below which the test answers "indeterminable". It is not a package (the
authors' C++ and Python code is not used here); this is a transcription for a baseline.

Limits as in quadopt: collective thrust per mass in [thrust_min, thrust_max] m/s^2 (eq. 18 of
Schoellig et al. 2011). Polynomial coefficients in ascending powers of local time, (D + 1, 3).
"""

from __future__ import annotations

import enum
import math

import numpy as np

G = 9.81  # m/s^2, as quadopt.physics.vehicle.G
#: The paper's minimum section length (its experiments use 2 ms); below it: indeterminable.
MIN_SECTION = 2e-3


class Verdict(enum.Enum):
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    INDETERMINABLE = "indeterminable"


def _poly_deriv(c: list[float]) -> list[float]:
    return [j * c[j] for j in range(1, len(c))]


def _polyval(c: list[float], t: float) -> float:
    acc = 0.0
    for x in reversed(c):
        acc = acc * t + x
    return acc


def _real_roots(c: list[float]) -> list[float]:
    """Real roots of an ascending-power polynomial (closed form up to degree 2, as for a quintic
    position whose jerk is quadratic; numpy for higher degrees)."""
    while c and c[-1] == 0.0:
        c = c[:-1]
    if len(c) <= 1:
        return []
    if len(c) == 2:
        return [-c[0] / c[1]]
    if len(c) == 3:
        c0, b, a = c
        disc = b * b - 4 * a * c0
        if disc < 0:
            return []
        q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
        out = [q / a]
        if q != 0.0:
            out.append(c0 / q)
        return out
    r = np.roots(c[::-1])
    return [float(x.real) for x in r if abs(x.imag) < 1e-12]


class Segment:
    """One polynomial segment prepared for the test: per axis the acceleration and its extrema."""

    def __init__(self, coefficients: np.ndarray, duration: float):
        self.duration = float(duration)
        self.acc = []
        self.roots = []
        for axis in range(3):
            c = [float(x) for x in coefficients[:, axis]]
            acc = _poly_deriv(_poly_deriv(c)) or [0.0]
            if axis == 2:
                acc[0] += G
            self.acc.append(acc)
            self.roots.append(sorted(_real_roots(_poly_deriv(acc))))

    def _axis_range(self, axis: int, t0: float, t1: float) -> tuple[float, float]:
        acc = self.acc[axis]
        lo = hi = _polyval(acc, t0)
        v = _polyval(acc, t1)
        lo, hi = min(lo, v), max(hi, v)
        for r in self.roots[axis]:
            if t0 < r < t1:
                v = _polyval(acc, r)
                lo, hi = min(lo, v), max(hi, v)
        return lo, hi

    def section(self, t0: float, t1: float, f_min: float, f_max: float) -> Verdict:
        upper = lower = 0.0
        for axis in range(3):
            lo, hi = self._axis_range(axis, t0, t1)
            upper += max(lo * lo, hi * hi)
            if lo > 0.0 or hi < 0.0:
                lower += min(lo * lo, hi * hi)
        if upper <= f_max * f_max and lower >= f_min * f_min:
            return Verdict.FEASIBLE
        if lower > f_max * f_max or upper < f_min * f_min:
            return Verdict.INFEASIBLE
        if t1 - t0 < MIN_SECTION:
            return Verdict.INDETERMINABLE
        mid = 0.5 * (t0 + t1)
        first = self.section(t0, mid, f_min, f_max)
        if first is Verdict.INFEASIBLE:
            return first
        second = self.section(mid, t1, f_min, f_max)
        if second is Verdict.INFEASIBLE or first is Verdict.FEASIBLE:
            return second
        return first  # indeterminable, and the second half is not infeasible


def thrust_test(segment: Segment, thrust_min: float, thrust_max: float) -> Verdict:
    """RapidQuad's verdict on the whole segment for collective thrust in [thrust_min, thrust_max]."""
    return segment.section(0.0, segment.duration, thrust_min, thrust_max)
