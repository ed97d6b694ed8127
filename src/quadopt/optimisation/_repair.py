"""Repair: the nearest primitive the vehicle can fly to a choreographer's intent.

The choreographer writes a primitive (eq. 2) the vehicle cannot fly. :func:`repair` returns the
closest primitive it can fly, in the L2 sense over one period, keeping what was fixed: the tempo
``"omega"`` (set by the music; the default), the centre ``"a0"``, or the ``"shape"`` (then only one
common scale of the oscillation may change).

Two stages, as designed:

1. **Thrust-only projection, convex** (cvxpy/Clarabel). For a fixed omega the acceleration is
   linear in the coefficients (eq. 2), so the upper collective-thrust bound of eq. (13),
   ``||s_ddot + g e3|| <= 4 f_max``, is a second-order cone in them. The lower bound
   ``||s_ddot + g e3|| >= 4 f_min`` is not convex; it is replaced by the stronger, linear
   ``z_ddot + g >= 4 f_min`` (which implies it). The objective is the Parseval distance, so the
   projection is exact for the sampled problem.
2. **Single rotors, nonlinear** (CasADi: an SQP with dense QPs by DAQP, IPOPT as its fallback)
   from that warm start: the rotor forces of eq. (12) through the one copy of the physics
   (:func:`quadopt.dynamics.casadi_rigid_body`) at sample phases. The checker certifies the result
   over the whole interval; where it (or, before it, a dense grid showing a certain violation)
   disagrees, the worst times are added to the samples and the NLP is solved again, until the
   checker accepts.

The result is never called feasible unless :func:`quadopt.check` accepts it (against the limits
shrunk by ``margin``). A certified pure scaling of the intent is computed alongside, so a repair is
never farther from the intent than the best such scaling found.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Iterable

import numpy as np

from quadopt._validate import finite_float
from quadopt.checking._feasibility import FeasibilityReport
from quadopt.errors import InvalidInput
from quadopt.limits import within_limit
from quadopt.optimisation._bracket import Checker
from quadopt.optimisation._coefficients import _base_phases, parseval_distance
from quadopt.optimisation._inputs import FIXABLE, _certification_vehicle, _envelope, _fixed, _weights
from quadopt.optimisation._projection import ThrustProjection, _clarabel_projection, thrust_projection
from quadopt.optimisation._refinement import _Outcome, _solve_refined
from quadopt.optimisation._repair_result import STATUSES, RepairResult, RepairStatus
from quadopt.optimisation._rotor_nlp import _NlpFamily
from quadopt.optimisation._scaling import _best_scale, _largest_feasible, _scaling_guard
from quadopt.optimisation._settings import RepairSettings, repair_settings
from quadopt.optimisation._solvers import Status
from quadopt.physics.envelope import Envelope
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.trajectories.fourier import FourierPrimitive, as_yaw

__all__ = ["FIXABLE", "OMEGA_BOUNDS", "STATUSES", "RepairResult", "RepairStatus", "ThrustProjection",
           "parseval_distance", "repair", "thrust_projection"]

#: When omega is free it moves within these factors of the intent's omega: at most twice as slow
#: or twice as fast (a tempo change a choreographer can still set to the music, half/double time).
OMEGA_BOUNDS = (0.5, 2.0)


@dataclasses.dataclass(eq=False)
class _Request:
    """One repair question, validated: what is asked, against what, and what may move; and the
    effort spent on it so far (the checker counts its own calls)."""

    intent: FourierPrimitive
    vehicle: Vehicle  # as given: the solvers are built for its geometry
    veh: Vehicle  # the certification vehicle, ``vehicle.shrunk(margin)``
    fixed: tuple[str, ...]
    margin: float
    yaw: Any
    weights: np.ndarray  # (2N, 3)
    omega_range: tuple[float, float]  # rad/s
    omega_free: bool
    shape: bool  # one common scale of the oscillation only
    settings: RepairSettings
    checker: Checker
    start: float  # perf_counter at the call
    iterations: int = 0  # optimiser iterations (Clarabel, IPOPT)
    solves: int = 0  # optimiser solves
    first: FeasibilityReport | None = None  # the checker's report on the intent

    def result(self, prim: FourierPrimitive, rep: FeasibilityReport, status: RepairStatus, reason: str,
               refinements: int = 0, scale: float | None = None) -> RepairResult:
        return RepairResult(self.intent, prim, rep, parseval_distance(self.intent, prim), status, reason,
                            self.iterations, refinements, time.perf_counter() - self.start, self.veh,
                            self.fixed, self.margin, scale, self.checker.calls, self.solves, self.first)

    def hover(self) -> FeasibilityReport:
        return self.checker(self.intent.scaled(0.0))


def _omega_factors(omega_bounds: Any) -> tuple[float, float]:
    """``omega_bounds`` as two factors (low, high) of the intent's omega, low <= 1 <= high."""
    expected = "(low, high): two factors of the intent's omega with 0 < low <= 1 <= high"
    if isinstance(omega_bounds, (str, bytes)) or not hasattr(omega_bounds, "__len__") \
            or len(omega_bounds) != 2:
        raise InvalidInput("omega_bounds", omega_bounds, expected)
    lo_f = finite_float("omega_bounds[0]", omega_bounds[0], positive=True)
    hi_f = finite_float("omega_bounds[1]", omega_bounds[1], positive=True)
    if not lo_f <= 1.0 <= hi_f:
        raise InvalidInput("omega_bounds", omega_bounds, expected)
    return lo_f, hi_f


def _request(intent: Any, vehicle: Any, fixed: Any, margin: Any, yaw: Any, weights: Any,
             omega_bounds: Any, settings: Any, start: float, envelope: Any = None) -> _Request:
    """Validate the arguments of :func:`repair`."""
    if not isinstance(intent, FourierPrimitive):
        raise InvalidInput("intent", intent, "a FourierPrimitive")
    vehicle = as_vehicle(vehicle)  # a Vehicle or a preset name
    fx = _fixed(fixed)
    margin = finite_float("margin", margin, nonnegative=True)
    veh = _certification_vehicle(vehicle, margin)
    yaw = as_yaw(yaw)
    w = _weights(weights, intent.n_harmonics)
    within_limit("intent.a", intent.n_harmonics, "repair_harmonics")
    cfg = repair_settings(settings)
    bounds_given = omega_bounds is not None
    lo_f, hi_f = _omega_factors(OMEGA_BOUNDS if omega_bounds is None else omega_bounds)
    # "shape": only one common scale changes, so the tempo stays too, unless the caller says how
    # far it may move (omega_bounds): then the scale and the tempo within those bounds
    omega_free = "omega" not in fx and ("shape" not in fx or bounds_given)
    if omega_free and yaw.constant is None:
        raise InvalidInput("yaw", yaw, 'a constant yaw when omega is free (fix "omega" for a varying yaw)')
    return _Request(intent, vehicle, veh, fx, margin, yaw, w, (lo_f * intent.omega, hi_f * intent.omega),
                    omega_free, "shape" in fx, cfg, Checker(veh, yaw, _envelope(envelope)), start)


def repair(intent: FourierPrimitive, vehicle: Vehicle, fixed: Iterable[str] = ("omega",),
           margin: float = 0.0, yaw: Any = 0.0, weights: dict | None = None, *,
           omega_bounds: tuple[float, float] | None = None,
           settings: RepairSettings | None = None, envelope: Envelope | None = None) -> RepairResult:
    """The nearest primitive to ``intent`` that ``vehicle`` can fly, keeping what is ``fixed``.

    Parameters
    ----------
    intent : FourierPrimitive
        What the choreographer wants (eq. 2). The repair keeps its number of harmonics, its
        interval (the number of periods when omega moves) and its centre.
    vehicle : Vehicle
    fixed : iterable of {"omega", "a0", "shape"}
        ``"omega"``: keep the tempo (default). ``"a0"``: keep the centre (always kept: the centre
        never enters the limits, eqs. 12-18 use only the derivatives). ``"shape"``: only one common
        scale ``c`` in [0, 1] of the oscillation may change (``intent.scaled(c)``), and the
        tempo is kept (as with ``max_amplitude``) unless ``omega_bounds`` is given. Without
        ``"omega"`` (and without ``"shape"``) the tempo moves within ``omega_bounds`` times the
        intent's.
    margin : float, m/s^2
        Slack kept from every rotor limit: the result is certified against
        ``vehicle.shrunk(margin)`` (real vehicles saturate before the model does, Fig. 7).
    yaw : float or FourierYaw
        Euler yaw alpha, rad, as for :func:`quadopt.check` (kept; a varying yaw needs a fixed omega).
    weights : dict, optional
        Multipliers of the Parseval terms: "a", "b" (a number or an array broadcastable to (N, 3)),
        "x", "y", "z" (per axis). ``distance`` stays the unweighted RMS.
    omega_bounds : (float, float), optional
        Factors of the intent's omega between which a free omega moves (default
        :data:`OMEGA_BOUNDS`, 0.5 and 2). Given with ``fixed=("shape",)``, it frees the tempo.
    settings : RepairSettings, optional
        Tuning knobs (defaults: ``RepairSettings()``); none of them changes what is certified.
    envelope : Envelope, optional
        A safety envelope (:class:`quadopt.Envelope`) the result must stay inside too: its rows
        join the rotor NLP's (:func:`quadopt.optimisation._constraints.envelope_limits_at`), every
        candidate and every pure scaling is certified by ``check(..., envelope=...)``, and the
        report names the binding limit. Altitude and arena limits apply where the intent is (its
        centre a0 is kept).

    Returns
    -------
    RepairResult

    Notes
    -----
    Objective (Parseval, over one period of the time-normalised paths):
    ``mean |s - s'|^2 = |a0 - a0'|^2 + 1/2 sum_k |a_k - a_k'|^2 + |b_k - b_k'|^2``.
    Stage 1 (omega fixed, coefficients free): :func:`thrust_projection` with Clarabel. Stage 2:
    an SQP (IPOPT as its fallback, ``settings.rotor_solvers``) with eqs. (12)-(13) at sample
    phases through :func:`quadopt.dynamics.casadi_rigid_body`, refined with the checker's worst
    times until :func:`quadopt.check` certifies. With
    ``"shape"`` and ``"omega"`` fixed, the scale is the largest the checker accepts (a scan, then
    the bracketing search on the certified margin), which is the shape's maximum amplitude.
    With the coefficients free the best pure scaling is computed too and returned if it is nearer.
    """
    req = _request(intent, vehicle, fixed, margin, yaw, weights, omega_bounds, settings, time.perf_counter(),
                   envelope)
    first = req.first = req.checker(req.intent)
    if first.feasible:
        return req.result(req.intent, first, RepairStatus.ALREADY_FEASIBLE,
                          "the checker accepts the intent as it is: nothing to repair")
    if req.intent.n_harmonics == 0:
        # nothing oscillates, so no coefficient and no tempo can change what the vehicle does
        return req.result(req.intent, first, RepairStatus.IMPOSSIBLE,
                          "the intent has no harmonics (N = 0, a hover): there is nothing to repair, "
                          f"and it fails: {first.singular or first.binding.describe()}")
    if req.shape and not req.omega_free:
        return _scale_at_tempo(req, first)
    # The best pure scaling: the start when only the scale and the tempo move, else a guard,
    # searched after IPOPT (see _scaling_guard).
    best = _best_scale(req.intent, req.checker, False, req.settings) if req.shape else (None, None)
    if req.omega_free:
        slow = _slower_tempo(req)
        if slow is not None:
            return slow
    nlp, x0, stage1 = _rotor_start(req, best[0])
    out = _solve_refined(req.intent, req.checker, nlp, x0, req.weights, req.omega_range, req.settings)
    req.iterations += out.iterations
    req.solves += out.solves
    return _conclude(req, first, out, _describe(out, stage1, req.settings), best)


def _scale_at_tempo(req: _Request, first: FeasibilityReport) -> RepairResult:
    """Shape and tempo fixed: the largest scale the checker accepts (the shape's max amplitude)."""
    c_best, scaled_rep = _best_scale(req.intent, req.checker, True, req.settings)
    if c_best is None:
        hover = req.hover()
        return req.result(req.intent, first, RepairStatus.IMPOSSIBLE,
                          f"no scale of the oscillation in [0, 1] passes the checker ("
                          f"{req.checker.calls - 1} scales tried, omega and shape fixed); even hover "
                          f"(scale 0) fails: {hover.singular or hover.binding.describe()}")
    return req.result(req.intent.scaled(c_best), scaled_rep, RepairStatus.REPAIRED,
                      f"largest certified scale of the oscillation at omega = {req.intent.omega:g} rad/s",
                      scale=c_best)


def _slower_tempo(req: _Request) -> RepairResult | None:
    """Distance 0 if the unchanged shape flies at some tempo in range: the fastest such tempo up to
    the intent's (the nearest in tempo, since the intent itself fails); None if none does."""
    intent, lo = req.intent, req.omega_range[0]
    w_best, rep = _largest_feasible(intent.with_omega, lo, intent.omega, req.checker,
                                    req.settings.scale_scan, req.settings.scale_xtol)
    if w_best is None:
        return None
    return req.result(intent.with_omega(w_best), rep, RepairStatus.REPAIRED,
                      f"the unchanged shape flies at omega = {w_best:.6g} rad/s (intent "
                      f"{intent.omega:g} rad/s; the fastest certified tempo in "
                      f"[{lo:.4g}, {intent.omega:g}] rad/s)")


def _rotor_start(req: _Request, c_best: float | None):
    """The rotor stage's solver family and start: one common scale (from the best pure scaling), or
    the coefficients from the convex thrust-only projection. Returns (family, x0, stage-1 words)."""
    intent = req.intent
    yaw_value = req.yaw.constant
    if req.shape:  # omega free, one common scale
        nlp = _NlpFamily(req.vehicle, intent.n_harmonics, "scale", True, yaw_value, req.settings,
                         req.checker.envelope)
        return nlp, np.array([1.0 if c_best is None else c_best, intent.omega]), ""
    coef0 = np.vstack([intent.a, intent.b])
    base = _base_phases(intent, req.yaw, req.omega_free, req.settings)
    proj, st1, _, it1, _, native1 = _clarabel_projection(intent, req.veh, base, req.weights)
    req.iterations += it1
    req.solves += 1
    warm = proj if (proj is not None and st1 in (Status.SOLVED, Status.ALMOST_SOLVED)) else coef0
    nlp = _NlpFamily(req.vehicle, intent.n_harmonics, "coef", req.omega_free, yaw_value, req.settings,
                     req.checker.envelope)
    x0 = warm.T.ravel()
    if req.omega_free:
        x0 = np.concatenate([x0, [intent.omega]])
    return nlp, x0, f"Clarabel thrust-only projection: {native1}"


def _describe(out: _Outcome, stage1: str, settings: RepairSettings) -> str:
    """What the optimisers did, in words."""
    backed_off = out.backoff > 2 * settings.backoff
    return (f"{out.native} after {out.refinements} refinement(s) of the samples"
            + (f" (bounds backed off {out.backoff:.3g} m/s^2" if backed_off else "")
            + ("; then moved back towards the intent as far as the checker allows)" if out.polished
               else ")" if backed_off else "")
            + (f"; {stage1}" if stage1 else ""))


def _conclude(req: _Request, first: FeasibilityReport, out: _Outcome, what: str,
              best: tuple[float | None, FeasibilityReport | None]) -> RepairResult:
    """The answer from the rotor stage's outcome: certified, else the best pure scaling, else why not.
    A repair is never farther from the intent than the best certified pure scaling found."""
    intent = req.intent
    c_best, scaled_rep = best
    if out.report is not None and out.report.feasible:
        d_opt = parseval_distance(intent, out.primitive)
        if not req.shape:
            c_best, scaled_rep = _scaling_guard(intent, req.checker, d_opt, req.settings)
        if c_best is not None and parseval_distance(intent, intent.scaled(c_best)) < d_opt:
            return req.result(intent.scaled(c_best), scaled_rep, RepairStatus.REPAIRED_SUBOPTIMAL,
                              f"the best pure scaling (c = {c_best:.6g}) is nearer than IPOPT's "
                              f"certified answer ({what})", out.refinements, c_best)
        status = RepairStatus.REPAIRED if out.status.ok else RepairStatus.REPAIRED_SUBOPTIMAL
        return req.result(out.primitive, out.report, status,
                          f"certified by the checker over the whole interval; {what}",
                          out.refinements, out.scale)
    if not req.shape:
        c_best, scaled_rep = _best_scale(intent, req.checker, False, req.settings)
    if c_best is not None:
        return req.result(intent.scaled(c_best), scaled_rep, RepairStatus.REPAIRED_SUBOPTIMAL,
                          f"IPOPT found no certified answer ({what}); returned the best pure scaling "
                          f"c = {c_best:.6g}", out.refinements, c_best)
    hover = req.hover()
    if out.status is Status.INFEASIBLE and not hover.feasible:
        return req.result(intent, first, RepairStatus.IMPOSSIBLE,
                          f"IPOPT finds the sampled limits locally infeasible and even hover fails: "
                          f"{hover.singular or hover.binding.describe()}", out.refinements)
    prim = out.primitive if out.primitive is not None else intent
    rep = out.report if out.report is not None else first
    return req.result(prim, rep, RepairStatus.NOT_CERTIFIED, f"no certified answer: {what}",
                      out.refinements, out.scale)
