"""Rigorous bounds for the separation certificate: derivative bounds of the smooth pieces and the
floating-point error of their evaluation, every step rounded up.

Unit roundoff u = 2^-53 (IEEE 754 doubles, round to nearest): ``+ - * / sqrt`` are correctly
rounded, so k roundings grow a value by at most ``(1 + u)^k - 1 <= gamma_k = k u / (1 - k u)``
(Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM 2002, eq. 3.2);
:func:`_up` rounds a non-negative result of k roundings up past that. ``hypot`` and the library's
sin and cos are not correctly rounded: ``hypot`` is taken within 2 ulps, sin and cos within
``TRIG_ABS`` (:mod:`quadopt.physics.interval`, the checker's proof uses the same).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.physics.interval import TRIG_ABS
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["U", "TINY", "derivative_bound", "value_errors"]

#: Unit roundoff of doubles, and an allowance for results in the subnormal range.
U = 2.0**-53
TINY = 1e-300


def _up(x: Any, ops: int) -> Any:
    """``x >= 0`` computed with ``ops`` roundings, rounded up: ``x (1 + 4 ops u) + TINY`` exceeds
    ``x (1 + u)^ops`` (and its own rounding) for every ops u < 1/4."""
    return x * (1.0 + 4.0 * ops * U) + TINY


def _gamma(n: int) -> float:
    """Higham's ``gamma_n = n u / (1 - n u)``, rounded up: the relative error of n roundings."""
    return _up(n * U / (1.0 - n * U), 4)


def _poly_span(piece: Any) -> float:
    """A bound on ``|tau|`` for every local time the piece is evaluated at: its duration, and the
    rounding of ``tau = t - t0`` and of the times near its ends."""
    d = float(piece.duration)
    return _up(d + 4.0 * U * (abs(float(piece.t0)) + d), 4)


def _axis_bounds(piece: Any, order: int) -> np.ndarray:
    """Per axis, a rounded-up bound on ``|d^order p / dt^order|`` over the piece (3,): see
    :func:`derivative_bound`; for a polynomial over ``|tau| <= _poly_span`` (either side of 0)."""
    if isinstance(piece, FourierPrimitive):
        n = piece.n_harmonics
        if n == 0:
            return np.zeros(3)
        gain = np.ones(n)
        wk = np.arange(1, n + 1, dtype=float) * piece.omega
        for _ in range(order):  # (k W)^order by products: each correctly rounded
            gain = gain * wk
        return _up(gain @ np.hypot(piece.a, piece.b), n + order + 8)  # hypot: within 1 ulp
    coef = getattr(piece, "coefficients", None)
    if coef is None:
        raise InvalidInput("piece", piece, "a FourierPrimitive or a polynomial piece (a bound on its "
                           "derivatives is needed to certify separation)")
    coef = np.asarray(coef, dtype=float)
    if coef.ndim == 1:
        coef = coef[:, None]
    span, rows = _poly_span(piece), coef.shape[0]
    total, power = np.zeros(coef.shape[1]), 1.0  # power = span^(j - order)
    for j in range(order, rows):
        total = total + np.abs(coef[j]) * (float(math.perm(j, order)) * power)  # perm: exact
        power = power * span
    return _up(total, 3 * rows + 4)


def _norm_up(v: np.ndarray, axis: int = -1) -> np.ndarray:
    """The Euclidean norm of 3-vectors, rounded up (three squares, two sums, a square root)."""
    return _up(np.linalg.norm(v, axis=axis), 8)


def value_errors(piece: Any) -> np.ndarray:
    """Per axis, a bound on the floating-point error of the piece's position, velocity and
    acceleration as ``piece.derivatives`` computes them, at any time of the piece: (3, 3), rows
    for orders 0, 1, 2, in m, m/s, m/s^2.

    Notes
    -----
    A polynomial is evaluated by Horner's rule in ``tau = t - t0`` on the coefficients times
    ``j!/(j - r)!``: error at most ``gamma_(2n+2) sum_j |c'_j| |tau|^j`` (Higham eq. 5.3), plus the
    rounding of tau (``u |tau|``) times the next derivative's bound. A Fourier series (eq. 2) is
    ``[cos(kWt) | sin(kWt)] @ M_r``: the library's sin and cos within ``TRIG_ABS``, their argument
    ``t (W k)`` within ``2 u |kWt|`` (their slope is at most 1), ``M_r`` (a power and a product)
    and the product's 2N terms within ``gamma_(2N+8)``, all times ``sum_k (kW)^r (|a_k| + |b_k|)``;
    the centre a0 adds one rounding of the position.
    """
    out = np.zeros((3, 3))
    if isinstance(piece, FourierPrimitive):
        n = piece.n_harmonics
        if n:
            wk = np.arange(1, n + 1, dtype=float) * piece.omega
            t_max = max(abs(float(piece.t0)), abs(float(piece.t0 + piece.duration)))
            arg = _up(t_max * float(wk[-1]), 4)
            rel = _up(TRIG_ABS + 2.02 * U * arg + _gamma(2 * n + 8), 4)
            gain = np.ones(n)
            amp = np.abs(piece.a) + np.abs(piece.b)  # (N, 3)
            for r in range(3):
                out[r] = _up(gain @ amp, n + 8)
                gain = gain * wk
            out[0] += np.abs(piece.a0)  # the sum a0 + series is rounded once more
            out[0] = out[0] * rel + 2.0 * U * out[0]
            out[1:] = out[1:] * rel
        else:
            out[0] = 2.0 * U * np.abs(piece.a0)
        return _up(out, 4)
    span = _poly_span(piece)
    rows = np.asarray(piece.coefficients).shape[0]
    g = _gamma(2 * rows + 4)
    for r in range(3):
        nxt = _axis_bounds(piece, r + 1) if r + 1 < rows else np.zeros(3)
        out[r] = _up(g * _axis_bounds(piece, r) + 2.0 * U * span * nxt, 6)
    return out


def derivative_bound(piece: Any, order: int) -> float:
    """A bound on ``||d^order p / dt^order||`` over a smooth piece's whole interval (m/s^order).

    Parameters
    ----------
    piece : FourierPrimitive, PolynomialPiece (coefficients in local time), or a held point
        (anything with ``coefficients`` of one row).
    order : int, >= 0

    Notes
    -----
    Fourier, eq. (2): each axis ``sum_k (kW)^r sqrt(a_k^2 + b_k^2)``. A polynomial in local time
    ``tau in [0, D]``: each axis ``sum_j j!/(j-r)! |c_j| D^(j-r)``. The Euclidean norm is at most
    the norm of the axis bounds. Every step is rounded up (:func:`_up`), and a polynomial's D is
    widened by the rounding of the times it is evaluated at (:func:`_poly_span`).
    """
    return float(_norm_up(_axis_bounds(piece, order)))
