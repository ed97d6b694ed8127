"""The collective-thrust limit as a second-order cone program: :func:`thrust_limit_convex`
(cvxpy/Clarabel), exact for the paper's eq. (22)/(32), certified by the checker."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from quadopt.errors import SolverFailed
from quadopt.optimisation._amplitude import _bracket_by_search, _cap, _refine, _worst_times
from quadopt.optimisation._context import (
    MAX_ROUNDS,
    NLP_EXTRA_SAMPLES,
    NLP_SAMPLES_PER_FEATURE,
    RTOL_CERTIFY,
    _margin,
    _ok,
    _Problem,
    _sample_times,
)
from quadopt.optimisation._inputs import _shape_at, _vehicle
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["thrust_limit_convex"]

#: Clarabel tolerances: tighter than its 1e-8 defaults so the checker has little left to do (1e-10
#: ends "optimal_inaccurate" on these problems).
CLARABEL_OPTIONS: dict[str, Any] = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}


def thrust_limit_convex(shape: FourierPrimitive, vehicle: Vehicle | str, omega: float | None = None) -> float:
    """The amplitude at which the collective thrust first reaches 4 f_max, by cvxpy/Clarabel.

    For fixed omega, ``|| A s_ddot(t_j) + g e3 || <= f_max`` is a second-order cone constraint in
    the coefficients (here in the single scale A), so the sampled problem is solved exactly; the
    checker's worst times are then added until the checker agrees to RTOL_CERTIFY.

    Returns
    -------
    float
        A, m (inf if the shape has no acceleration). Certified for the upper thrust bound of
        eq. (13)/(18) only (the lower bound 4 f_min is not convex; :func:`max_amplitude` with
        ``limit="thrust"`` includes it). Equals eq. (22)/(32), ``sqrt(f_max^2 - g^2) / W^2``, for
        side-to-side and circle.
    """
    import cvxpy as cp

    from quadopt.optimisation._solvers import cvxpy_status

    prim = _shape_at(shape, omega)
    v = _vehicle(vehicle)
    if not math.isfinite(_cap(prim, v)):
        return math.inf
    uniform = _sample_times(prim, NLP_SAMPLES_PER_FEATURE, NLP_SAMPLES_PER_FEATURE, False)
    n = uniform.size + NLP_EXTRA_SAMPLES
    acc = cp.Parameter((3, n))
    amp = cp.Variable(nonneg=True)
    gravity = np.tile([[0.0], [0.0], [G]], (1, n))
    problem = cp.Problem(cp.Maximize(amp), [cp.norm(amp * acc + gravity, 2, axis=0) <= v.thrust_max])
    extra: list[float] = []
    pb = _Problem(v, 0.0, "thrust_max")
    lo, m_lo, hi, m_hi = 0.0, math.nan, math.inf, math.nan
    for _ in range(MAX_ROUNDS):
        slots = np.full(NLP_EXTRA_SAMPLES, uniform[0])
        if extra:
            slots[: len(extra)] = prim.t0 + prim.duration * np.asarray(extra)
        acc.value = prim.derivatives(np.concatenate([uniform, slots]), 2)[2].T
        problem.solve(solver=cp.CLARABEL, **CLARABEL_OPTIONS)
        status = cvxpy_status(problem.status)
        if not status.ok:
            raise SolverFailed(f"Clarabel: thrust limit not solved ({problem.status}, mapped to "
                               f"{status.value})")
        a_s = float(amp.value)
        below, above = a_s * (1 - 0.45 * RTOL_CERTIFY), a_s * (1 + 0.45 * RTOL_CERTIFY)
        rep = pb.check(prim, below)
        if _ok(rep, pb.limit):
            lo, m_lo = below, _margin(rep, pb.limit)
            rep = pb.check(prim, above)
            if not _ok(rep, pb.limit):
                hi, m_hi = above, _margin(rep, pb.limit)
            else:  # the cone solver's own tolerance: finish with the checker
                lo, m_lo = above, _margin(rep, pb.limit)
            break
        hi, m_hi = below, _margin(rep, pb.limit)
        extra = (extra + _worst_times(rep, prim, pb.limit))[-NLP_EXTRA_SAMPLES:]
    br = _bracket_by_search(pb, prim, lo, m_lo, hi, m_hi, _cap(prim, v), extra)
    return _refine(pb, prim, br).lo
