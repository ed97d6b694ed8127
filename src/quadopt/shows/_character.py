"""The character of a motion as a choreographer sees it: the shape of the path and its direction.

The nearest primitive in the RMS sense (Parseval) need not be "the same move, smaller": a circle
may come back as a straight sway. :func:`character` describes a Fourier primitive (eq. 2) by its
dominant harmonic k (the largest ``||[a_k b_k]||``): that harmonic traces an ellipse
``a_k cos(k W t) + b_k sin(k W t)`` whose axes are the singular values ``s1 >= s2`` of the 3 x 2
matrix ``[a_k b_k]``, whose plane and sense of travel are given by ``a_k x b_k``, and whose long
axis is the first left singular vector. :func:`character_change` says in words what changed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["ASPECT_TOL", "AXIS_TOL_DEG", "MIX_TOL", "MotionCharacter", "character", "character_change"]

#: Aspect ratios (short axis / long axis of the dominant ellipse) that differ by more than this are
#: a different shape: 0.1 tells a circle (1) from a 0.41 x 0.33 m ellipse (0.8) and a line (0).
ASPECT_TOL = 0.1
#: An aspect below this is a line (a back-and-forth sway), above ``1 - LINE_ASPECT`` a circle.
LINE_ASPECT = 0.1
#: A long axis turned by more than this, degrees, is a different direction (only meaningful when
#: the path is not round: aspect below ``1 - LINE_ASPECT``).
AXIS_TOL_DEG = 10.0
#: Harmonic content (each harmonic's share of the oscillation's energy, summing to 1) that moves by
#: more than this in total (L1) is a different figure (a figure eight is two harmonics).
MIX_TOL = 0.2
#: Oscillations smaller than this, m, have no shape to speak of (hover).
STILL = 1e-9


@dataclasses.dataclass(frozen=True)
class MotionCharacter:
    """What a choreographer recognises in a primitive.

    Attributes
    ----------
    harmonic : int
        The dominant harmonic k (0 for hover).
    axes : (2,) tuple of float, m
        Long and short semi-axes of the dominant harmonic's ellipse.
    aspect : float
        ``axes[1] / axes[0]``: 1 a circle, 0 a straight line.
    axis : (3,) array
        Unit long axis (sign fixed so its largest component is positive).
    normal : (3,) array
        Unit ``a_k x b_k``: the plane of the ellipse and, by its sign, the sense of travel (zero for
        a line).
    mix : (N,) array
        Each harmonic's share of ``sum_k ||a_k||^2 + ||b_k||^2``.
    """

    harmonic: int
    axes: tuple[float, float]
    aspect: float
    axis: np.ndarray
    normal: np.ndarray
    mix: np.ndarray

    @property
    def shape(self) -> str:
        """"hover", "line", "circle" or "ellipse", from the aspect ratio."""
        if self.harmonic == 0:
            return "hover"
        if self.aspect < LINE_ASPECT:
            return "line"
        return "circle" if self.aspect > 1.0 - LINE_ASPECT else "ellipse"

    def describe(self) -> str:
        if self.harmonic == 0:
            return "hover"
        size = (f"{2 * self.axes[0]:.3g} m" if self.shape in ("line", "circle")
                else f"{2 * self.axes[0]:.3g} x {2 * self.axes[1]:.3g} m")
        return f"{self.shape} {size} (harmonic {self.harmonic}, aspect {self.aspect:.2f})"


def character(primitive: FourierPrimitive) -> MotionCharacter:
    """The :class:`MotionCharacter` of a primitive's oscillation (its centre a0 plays no part)."""
    a, b = primitive.a, primitive.b
    energy = np.sum(a**2, axis=1) + np.sum(b**2, axis=1)
    total = float(np.sum(energy))
    if primitive.n_harmonics == 0 or math.sqrt(total) < STILL:
        zero = np.zeros(3)
        return MotionCharacter(0, (0.0, 0.0), 0.0, zero, zero, np.zeros(primitive.n_harmonics))
    k = int(np.argmax(energy))
    m = np.column_stack([a[k], b[k]])  # (3, 2): the ellipse a cos + b sin
    u, s, _ = np.linalg.svd(m, full_matrices=False)
    axis = u[:, 0] * (1.0 if u[np.argmax(np.abs(u[:, 0])), 0] > 0 else -1.0)
    n = np.cross(a[k], b[k])
    norm = float(np.linalg.norm(n))
    normal = n / norm if norm > STILL**2 else np.zeros(3)
    return MotionCharacter(k + 1, (float(s[0]), float(s[1])), float(s[1] / s[0]), axis, normal,
                           energy / total)


def character_change(before: FourierPrimitive, after: FourierPrimitive) -> str | None:
    """What changed in the character of the motion, in words, or None if it is the same move.

    A change of size alone (one common scale) is not a change of character.
    """
    c0, c1 = character(before), character(after)
    if c0.harmonic == 0:
        return None if c1.harmonic == 0 else f"hover became {_a(c1.shape)} {c1.describe()}"
    if c1.harmonic == 0:
        return f"{c0.describe()} became hover"
    changes = []
    if c1.harmonic != c0.harmonic or float(np.sum(np.abs(c0.mix - c1.mix))) > MIX_TOL:
        changes.append(f"harmonic content changed (dominant harmonic {c0.harmonic} -> {c1.harmonic})")
    if abs(c1.aspect - c0.aspect) > ASPECT_TOL or c0.shape != c1.shape:
        changes.append(f"{c0.describe()} became {_a(c1.shape)} {c1.describe()}")
    elif c0.aspect < 1.0 - LINE_ASPECT:
        turned = math.degrees(math.acos(min(1.0, abs(float(c0.axis @ c1.axis)))))
        if turned > AXIS_TOL_DEG:
            changes.append(f"its long axis turned by {turned:.0f} degrees")
    if c0.shape != "line" and c1.shape != "line" and float(c0.normal @ c1.normal) < 0:
        changes.append("its direction of travel reversed")
    return "; ".join(changes) if changes else None


def _a(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"
