"""Stage 1 of the repair: the convex thrust-only projection (Clarabel; cvxpy and IPOPT cross-check it).

For a fixed omega the acceleration is linear in the coefficients (eq. 2), so the upper
collective-thrust bound of eq. (13), ``||s_ddot + g e3|| <= 4 f_max``, is a second-order cone in
them; the lower bound is replaced by the stronger, linear ``z_ddot + g >= 4 f_min``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.optimisation._coefficients import _base_phases, _with_coefficients
from quadopt.optimisation._inputs import _certification_vehicle, _weights
from quadopt.optimisation._repair_result import ThrustProjection
from quadopt.optimisation._settings import RepairSettings, repair_settings
from quadopt.optimisation._solvers import (
    SOLVERS,
    Status,
    clarabel_status,
    cvxpy_status,
    make_ipopt,
    solve_ipopt,
)
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.fourier import FourierPrimitive, fourier_basis

__all__ = ["thrust_projection"]


def _thrust_socp(n: int, samples: int):
    """A parametrised cvxpy problem (DPP), built once per (N, S) and kept in the one solver cache:
    cvxpy's canonicalisation is then reused for every intent."""
    return SOLVERS.get(("cvxpy thrust projection", n, samples), lambda: _build_socp(n, samples))


def _build_socp(n: int, samples: int):
    import cvxpy as cp

    coef = cp.Variable((2 * n, 3))
    basis2 = cp.Parameter((samples, 2 * n))  # omega^2 * d^2/dphase^2 basis: coef -> acceleration
    sqrt_w = cp.Parameter((2 * n, 3), nonneg=True)
    w_target = cp.Parameter((2 * n, 3))  # sqrt_w * target as one (a product of parameters is not DPP)
    f_hi = cp.Parameter(nonneg=True)
    f_lo = cp.Parameter(nonneg=True)
    acc = basis2 @ coef
    lift = acc + np.tile([0.0, 0.0, G], (samples, 1))
    cons = [cp.norm(lift, 2, axis=1) <= f_hi,  # eq. (17) in conic form: ||s_ddot + g e3|| <= 4 f_max
            lift[:, 2] >= f_lo]  # implies ||s_ddot + g e3|| >= 4 f_min (conservative)
    # Parseval: mean square over a period = 1/2 sum of squared coefficient differences.
    objective = cp.Minimize(0.5 * cp.sum_squares(cp.multiply(sqrt_w, coef) - w_target))
    return cp.Problem(objective, cons), (coef, basis2, w_target, sqrt_w, f_hi, f_lo)


class _Csc:
    """A dense matrix in compressed sparse columns, as Clarabel's Python binding reads a
    ``scipy.sparse.csc_matrix`` (``shape``, ``indptr``, ``indices``, ``data``,
    ``has_canonical_format``): built directly, it keeps scipy (0.3-0.5 s to import) out of a repair.
    The tests compare it with scipy's and the program's answer with cvxpy's."""

    has_canonical_format = True  # sorted row indices, no duplicates: nonzero() gives them so

    def __init__(self, dense: np.ndarray):
        cols, rows = np.nonzero(dense.T)  # column by column, rows ascending within each
        self.shape = dense.shape
        self.indices = rows.astype(np.int64)
        self.data = np.ascontiguousarray(dense.T[cols, rows], dtype=float)
        self.indptr = np.concatenate([[0], np.cumsum(np.count_nonzero(dense, axis=0))]).astype(np.int64)
        self.nnz = self.data.size


def _clarabel_projection(intent: FourierPrimitive, vehicle: Vehicle, phases: np.ndarray,
                         w: np.ndarray):
    """The thrust-only projection through Clarabel's own API: the cone program written directly
    in Clarabel's standard form, so that the repair never imports cvxpy (about 0.8 s of a cold
    process). :func:`_cvxpy_projection` states the same problem in cvxpy; the tests compare them.

    Standard form: ``min 1/2 x'Px + q'x  s.t.  Ax + s = b, s in K``, with x the coefficients
    (axis by axis: [c_x; c_y; c_z], each [a_1..a_N; b_1..b_N]); per sample j, ``s = b - A x`` is
    ``z_ddot_j + g - 4 f_min`` in the nonnegative cone, and ``(4 f_max, s_ddot_j + g e3)`` in the
    second-order cone of dimension 4 (eq. 17).
    """
    import clarabel

    n, s = intent.n_harmonics, len(phases)
    basis2 = intent.omega**2 * fourier_basis(phases, n, 2)  # (S, 2N): coef -> acceleration
    wv = w.T.ravel()  # (6N,), the layout of x
    target = np.vstack([intent.a, intent.b]).T.ravel()
    zeros = np.zeros_like(basis2)

    def axis(i: int) -> np.ndarray:  # the (S, 6N) map from x to the i-th acceleration component
        return np.hstack([basis2 if k == i else zeros for k in range(3)])

    soc_a = np.zeros((4 * s, 6 * n))
    soc_b = np.zeros(4 * s)
    soc_b[0::4] = vehicle.thrust_max
    for i in range(3):
        soc_a[i + 1::4] = -axis(i)
    soc_b[3::4] = G
    a = _Csc(np.vstack([-axis(2), soc_a]))
    b = np.concatenate([np.full(s, G - vehicle.thrust_min), soc_b])
    cones = [clarabel.NonnegativeConeT(s)] + [clarabel.SecondOrderConeT(4)] * s
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    start = time.perf_counter()
    solver = clarabel.DefaultSolver(_Csc(np.diag(wv)), -wv * target, a, b, cones, settings)
    sol = solver.solve()
    elapsed = time.perf_counter() - start
    native = str(sol.status)
    status = clarabel_status(native)
    x = np.asarray(sol.x, dtype=float)
    value = x.reshape(3, 2 * n).T if x.size == 6 * n and np.all(np.isfinite(x)) else None
    obj = float(sol.obj_val) + 0.5 * float(np.sum(wv * target**2)) if status.ok else math.nan
    return value, status, obj, int(sol.iterations), elapsed, native


def _cvxpy_projection(intent: FourierPrimitive, vehicle: Vehicle, phases: np.ndarray, w: np.ndarray):
    """The same cone program stated in cvxpy (solved by Clarabel): the readable reference."""
    import cvxpy as cp

    n = intent.n_harmonics
    prob, (coef, basis2, w_target, sqrt_w, f_hi, f_lo) = _thrust_socp(n, len(phases))
    basis2.value = intent.omega**2 * fourier_basis(phases, n, 2)
    sqrt_w.value = np.sqrt(w)
    w_target.value = sqrt_w.value * np.vstack([intent.a, intent.b])
    f_hi.value = vehicle.thrust_max
    f_lo.value = vehicle.thrust_min
    start = time.perf_counter()
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as e:
        return None, Status.FAILED, math.nan, 0, time.perf_counter() - start, str(e)
    elapsed = time.perf_counter() - start
    status = cvxpy_status(prob.status)
    iters = int(getattr(prob.solver_stats, "num_iters", 0) or 0)
    value = None if coef.value is None else np.array(coef.value)
    obj = float(prob.value) if status.ok else math.nan
    return value, status, obj, iters, elapsed, str(prob.status)


def _ipopt_thrust_projection(intent: FourierPrimitive, vehicle: Vehicle, phases: np.ndarray,
                             w: np.ndarray):
    """The same sampled convex problem through IPOPT and the one copy of the physics."""
    import casadi as ca

    from quadopt.optimisation._constraints import fourier_derivatives, sampled_limits

    n = intent.n_harmonics
    c0 = np.vstack([intent.a, intent.b])
    coef = ca.MX.sym("coef", 2 * n, 3)
    lim = sampled_limits(vehicle, coef, intent.omega, phases, n, 0.0)
    acc = fourier_derivatives(coef, intent.omega, phases, n, 2)
    g = ca.vertcat(ca.vec(lim.thrust), ca.vec(acc[2, :]) + G)
    s = len(phases)
    lbg = np.concatenate([np.full(s, -np.inf), np.full(s, vehicle.thrust_min)])
    ubg = np.concatenate([np.full(s, vehicle.thrust_max), np.full(s, np.inf)])
    f = 0.5 * ca.sum1(ca.vec(ca.DM(w) * (coef - ca.DM(c0)) ** 2))
    solver = make_ipopt(ca.vec(coef), f, g)
    res = solve_ipopt(solver, c0.T.ravel(), lbg=lbg, ubg=ubg)
    return res.x.reshape(3, 2 * n).T, res


def thrust_projection(intent: FourierPrimitive, vehicle: Vehicle, *, margin: float = 0.0,
                      weights: dict | None = None, backend: str = "clarabel",
                      phases: np.ndarray | None = None,
                      settings: RepairSettings | None = None) -> ThrustProjection:
    """Stage 1 of :func:`repair`: the nearest primitive whose sampled collective thrust is within
    the limits (omega fixed).

    Parameters
    ----------
    intent : FourierPrimitive
    vehicle : Vehicle
    margin : float, m/s^2
        Shrinks each rotor's [f_min, f_max] by this much (the thrust limits by four times it).
    weights : dict, optional
        As for :func:`repair`.
    backend : {"clarabel", "cvxpy", "ipopt"}
        "clarabel": Clarabel's own API on the cone program in standard form (what :func:`repair`
        uses: no cvxpy import); "cvxpy": the same program stated in cvxpy, solved by Clarabel;
        "ipopt": the same sampled problem through :func:`quadopt.dynamics.casadi_rigid_body` (a
        cross-check of the conic form).
    phases : (S,) array, optional
        Sample phases omega t, rad; by default ``settings.samples_per_harmonic`` N (at least
        ``settings.min_samples``) evenly over a period.
    settings : RepairSettings, optional

    Notes
    -----
    ``min 1/2 sum_k w |c_k - c_k'|^2`` s.t. ``||s_ddot(phi_j) + g e3|| <= 4 f_max`` (eq. 13, a
    second-order cone: s_ddot is linear in the coefficients, eq. 2) and ``z_ddot + g >= 4 f_min``
    (linear; implies the lower bound of eq. 13).
    """
    if not isinstance(intent, FourierPrimitive):
        raise InvalidInput("intent", intent, "a FourierPrimitive")
    veh = _certification_vehicle(vehicle, margin)
    w = _weights(weights, intent.n_harmonics)
    if phases is None:
        phases = _base_phases(intent, 0.0, omega_free=True, settings=repair_settings(settings))
    phases = np.asarray(phases, dtype=float)
    if backend in ("clarabel", "cvxpy"):
        solve = _clarabel_projection if backend == "clarabel" else _cvxpy_projection
        coef, status, obj, iters, elapsed, _ = solve(intent, veh, phases, w)
        if coef is None:
            coef = np.vstack([intent.a, intent.b])
    elif backend == "ipopt":
        coef, res = _ipopt_thrust_projection(intent, veh, phases, w)
        status, obj, iters, elapsed = res.status, res.objective, res.iterations, res.solve_time
    else:
        raise InvalidInput("backend", backend, "'clarabel', 'cvxpy' or 'ipopt'")
    return ThrustProjection(_with_coefficients(intent, coef), status, obj, iters, elapsed, backend)

