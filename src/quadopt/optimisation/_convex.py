"""The collective-thrust limit as a second-order cone program: :func:`thrust_limit_convex`
(cvxpy/Clarabel), exact for the paper's eq. (22)/(32), certified by the checker."""

from __future__ import annotations

import math

import numpy as np

from quadopt.errors import InvalidInput, SolverFailed
from quadopt.optimisation._amplitude import _bracket_by_search, _cap, _refine, _worst_times
from quadopt.optimisation._context import _margin, _ok, _Problem, _sample_times
from quadopt.optimisation._inputs import Limit, _shape_at, _vehicle
from quadopt.optimisation._settings import BoundarySettings, boundary_settings
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["thrust_limit_convex"]


def _drag_free(v: Vehicle) -> Vehicle:
    """``v``, refused if it has rotor drag: the cone is eq. (17)'s ||s_ddot + g e3||, and the drag
    adds d_xy s_dot and more."""
    if v.has_drag:
        raise InvalidInput("vehicle", v.name, "a vehicle without rotor drag (rotor_drag = false): the "
                           "cone program is the drag-free thrust; max_amplitude(..., limit='thrust') "
                           "certifies any vehicle")
    return v


def thrust_limit_convex(shape: FourierPrimitive, vehicle: Vehicle | str, omega: float | None = None, *,
                        margin: float | None = None, settings: BoundarySettings | None = None) -> float:
    """The amplitude at which the collective thrust first reaches 4 f_max, by cvxpy/Clarabel.

    For fixed omega, ``|| A s_ddot(t_j) + g e3 || <= 4 f_max`` is a second-order cone constraint in
    the coefficients (here in the single scale A), so the sampled problem is solved exactly; the
    checker's worst times are then added until the checker agrees to ``settings.rtol_certify``.

    Parameters
    ----------
    shape : FourierPrimitive
        The unit shape: A multiplies every a_k, b_k (k >= 1) and keeps a0 (eq. 2).
    vehicle : Vehicle or str
        A vehicle or a preset name.
    omega : float, optional
        rad/s; replaces the shape's omega.
    margin : float, optional
        A reserve for feedback, m/s^2 per rotor, as for :func:`max_amplitude`: the limit is that of
        ``vehicle.with_margin(margin)``, whose rotor band ``[f_min + m, f_max - m]`` makes the
        collective limit ``4 (f_max - m)`` (eq. 13). A reserve given as a fraction of the band:
        pass ``vehicle.with_margin(fraction=...)``.
    settings : BoundarySettings, optional
        Tuning knobs; none of them changes what is certified.

    Returns
    -------
    float
        A, m (inf if the shape has no acceleration). Certified for the upper thrust bound of
        eq. (13)/(18) only (the lower bound 4 f_min is not convex; :func:`max_amplitude` with
        ``limit="thrust"`` includes it). Equals eq. (22)/(32) for side-to-side and circle,
        ``sqrt((4 f_max)^2 - g^2) / W^2`` with f_max per rotor; with a margin m,
        ``sqrt((4 (f_max - m))^2 - g^2) / W^2``.
    """
    import cvxpy as cp

    from quadopt.optimisation._solvers import cvxpy_status

    prim = _shape_at(shape, omega)
    v = _drag_free(_vehicle(vehicle, margin))
    cfg = boundary_settings(settings)
    if not math.isfinite(_cap(prim, v, cfg)):
        return math.inf
    uniform = _sample_times(prim, cfg.nlp_samples_per_feature, cfg.nlp_samples_per_feature, False)
    n_extra, rtol = cfg.nlp_extra_samples, cfg.rtol_certify
    n = uniform.size + n_extra
    acc = cp.Parameter((3, n))
    amp = cp.Variable(nonneg=True)
    gravity = np.tile([[0.0], [0.0], [G]], (1, n))
    problem = cp.Problem(cp.Maximize(amp), [cp.norm(amp * acc + gravity, 2, axis=0) <= v.thrust_max])
    extra: list[float] = []
    pb = _Problem(v, 0.0, Limit.THRUST_MAX, cfg)
    lo, m_lo, hi, m_hi = 0.0, math.nan, math.inf, math.nan
    for _ in range(cfg.max_rounds):
        slots = np.full(n_extra, uniform[0])
        if extra:
            slots[: len(extra)] = prim.t0 + prim.duration * np.asarray(extra)
        acc.value = prim.derivatives(np.concatenate([uniform, slots]), 2)[2].T
        problem.solve(solver=cp.CLARABEL, **dict(cfg.clarabel_options))
        status = cvxpy_status(problem.status)
        if not status.ok:
            raise SolverFailed(f"Clarabel: thrust limit not solved ({problem.status}, mapped to "
                               f"{status.value})")
        a_s = float(amp.value)
        below, above = a_s * (1 - 0.45 * rtol), a_s * (1 + 0.45 * rtol)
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
        extra = (extra + _worst_times(rep, prim, pb.limit))[-n_extra:]
    br = _bracket_by_search(pb, prim, lo, m_lo, hi, m_hi, _cap(prim, v, cfg), extra)
    return _refine(pb, prim, br).lo
