"""The repair's coefficient space: the Parseval distance, coefficient matrices and sample phases."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt.optimisation._settings import DEFAULT_REPAIR, RepairSettings
from quadopt.trajectories.fourier import FourierPrimitive


def parseval_distance(p: FourierPrimitive, q: FourierPrimitive) -> float:
    """RMS of ``s_p - s_q`` over one period, m, on the time-normalised paths (Parseval):
    ``sqrt(|a0 - a0'|^2 + 1/2 sum_k |a_k - a_k'|^2 + |b_k - b_k'|^2)``."""
    d0 = np.sum((p.a0 - q.a0) ** 2)
    dk = 0.5 * (np.sum((p.a - q.a) ** 2) + np.sum((p.b - q.b) ** 2))
    return float(math.sqrt(d0 + dk))


def _with_coefficients(intent: FourierPrimitive, coef: np.ndarray,
                       omega: float | None = None) -> FourierPrimitive:
    n = intent.n_harmonics
    p = dataclasses.replace(intent, a=coef[:n], b=coef[n:])
    return p if omega is None or omega == intent.omega else p.with_omega(omega)


def _base_phases(intent: FourierPrimitive, yaw: Any, omega_free: bool,
                 settings: RepairSettings = DEFAULT_REPAIR) -> np.ndarray:
    """Sample phases omega t: one period for a constant yaw (the limits depend on the phase
    only), the checked interval for a varying yaw (they depend on the time too)."""
    n = max(settings.min_samples, settings.samples_per_harmonic * intent.n_harmonics)
    if omega_free or yaw.constant is not None:
        return np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    periods = max(1, math.ceil(intent.duration / intent.period - 1e-9))
    t = intent.t0 + np.linspace(0.0, intent.duration, n * periods + 1)
    return intent.omega * t

