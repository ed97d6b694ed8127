"""The optimisers' tuning knobs, as frozen settings objects: one place to read and to change them.

:class:`BoundarySettings` serves :func:`max_amplitude`, :func:`thrust_limit_convex`,
:func:`trace_boundary` and :func:`feasibility_map`; :class:`RepairSettings` serves :func:`repair`.
The defaults are what the benchmarks were tuned on; how they were chosen (what else was tried and
what it cost) is in ``benchmarks/results/tuning.md``. None of them decides feasibility: every
answer is certified by the checker whatever the knobs, they only change how fast it is found (and,
for the repair, how near the intent a local optimiser ends).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from quadopt.errors import InvalidInput

__all__ = ["BoundarySettings", "RepairSettings"]

Options = tuple[tuple[str, Any], ...]  # solver options as (name, value) pairs: hashable, a cache key


def _is_count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v)


def _is_options(v: Any) -> bool:
    return isinstance(v, tuple) and all(isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str)
                                        for p in v)


def _is_sizes(v: Any) -> bool:
    return (isinstance(v, tuple) and bool(v) and all(_is_count(s) and s > 0 for s in v)
            and list(v) == sorted(v))


#: Every kind of settings field: the test its value must pass and what the message expects.
KINDS = {
    "count": (lambda v: _is_count(v) and v > 0, "an integer > 0"),
    "positive": (lambda v: _is_number(v) and v > 0, "a number > 0"),
    "nonnegative": (lambda v: _is_number(v) and v >= 0, "a number >= 0"),
    "options": (_is_options, "a tuple of (name, value) pairs"),
    "sizes": (_is_sizes, "an increasing tuple of integers > 0"),
    "flag": (lambda v: True, ""),  # any truth value, as ``if settings.warm_start`` reads it
    "methods": (lambda v: isinstance(v, tuple) and bool(v) and all(m in ("sqp", "ipopt") for m in v),
                'a non-empty tuple of "sqp" and "ipopt", in the order tried'),
}
#: The kind of a field by its annotation; a field's ``metadata={"kind": ...}`` overrides it.
KIND_OF_TYPE = {"int": "count", "float": "positive", "Options": "options", "tuple[int, ...]": "sizes",
                "bool": "flag", "tuple[str, ...]": "methods"}


def _nonnegative(default: float) -> Any:
    return dataclasses.field(default=default, metadata={"kind": "nonnegative"})


class _Settings:
    """Checks every field of a settings dataclass against its kind (:data:`KINDS`), in field order."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            test, expected = KINDS[f.metadata.get("kind", KIND_OF_TYPE[f.type])]
            value = getattr(self, f.name)
            if not test(value):
                raise InvalidInput(f"{type(self).__name__}.{f.name}", value, expected)


@dataclasses.dataclass(frozen=True)
class BoundarySettings(_Settings):
    """Knobs of the amplitude searches (largest amplitude, boundaries over omega, maps).

    Attributes
    ----------
    rtol_certify : float
        Relative accuracy of every certified amplitude: the checker accepts the returned A and
        rejects A (1 + rtol_certify).
    nlp_samples_per_feature : int
        Uniform samples per shortest time scale of the primitive in the NLP. Few keep each IPOPT
        solve cheap; the checker's worst times added after each round make the answer exact.
    nlp_extra_samples : int
        Extra sample slots of the NLP for the checker's worst times (one NLP is built per size).
    max_rounds : int
        Rounds of "solve, certify, add the violating times" before falling back to bracketing.
    scan_amplitudes : int
        Amplitudes screened below a candidate answer to make sure it is the first boundary above
        zero (the feasible amplitudes of a general shape need not form one interval).
    grow : float
        Step factor of the upward search when a solver stopped short of the boundary.
    ipopt_options : tuple of (str, value)
        IPOPT options on top of :data:`quadopt.optimisation._solvers.IPOPT_DEFAULTS`: the adaptive
        barrier update and a small initial barrier parameter, since the start is the neighbour's
        answer.
    clarabel_options : tuple of (str, value)
        Clarabel tolerances of the cone program, tighter than its defaults so that the checker has
        little left to do (1e-10 ends "optimal_inaccurate" on these problems).
    screen_samples_per_feature : int
        Samples per shortest time scale of the screening grid (maps, first-boundary scan): a sample
        value is a true value, so a negative sampled margin is a certain violation.
    screen_safety : float
        A sampled minimum overestimates the true one by at most max|m''| h^2 / 8 (h the spacing);
        m'' is estimated from second differences, and this factor covers the estimate's own error
        (the fourth-order Taylor term) with room to spare.
    screen_refine : int
        The map screens the cells its first screen left unsure again on a grid this many times
        denser (the sampling-error bound shrinks with its square) before the checker decides.
    screen_singular : float
        Below this thrust (m/s^2) or cos(roll) on a screening sample the cell goes to the checker:
        the attitude is nearly undefined there and second differences mean nothing.
    track_iterations : int
        Newton steps at most of the continuation's corrector (on the amplitude and the tracked
        times of the bounds' minima together).
    track_rtol : float
        The corrector has converged when its amplitude step is below this fraction of A: far below
        ``rtol_certify``, so that A (1 -/+ 0.45 rtol_certify) brackets the root of the tracked margins.
    slope_step : float
        Relative step in A of the finite-difference slope of the tracked margins: their second
        derivative in A is of order |m| / A^2, so the slope is off by ~slope_step relative (roundoff
        ~1e-9), which only slows Newton's last step, never its answer.
    track_rounds : int
        Rounds of "correct, certify, add the checker's worst times" before the NLP takes over.
    track_max_times : int
        Times tracked at most: the bounds' minima and the newest of those the checker added.
    track_same : float
        Two tracked times of one bound closer than this (fraction of the interval) are one minimum.
    predictor_points : int
        Omegas whose certified answers the predictor extrapolates (in omega, on A W^2).
    """

    rtol_certify: float = 1e-6
    nlp_samples_per_feature: int = 16
    nlp_extra_samples: int = 24
    max_rounds: int = 12
    scan_amplitudes: int = 16
    grow: float = 2.0
    ipopt_options: Options = (("ipopt.mu_strategy", "adaptive"), ("ipopt.mu_init", 1e-4),
                              ("ipopt.warm_start_init_point", "yes"))
    clarabel_options: Options = (("tol_gap_abs", 1e-9), ("tol_gap_rel", 1e-9), ("tol_feas", 1e-9))
    screen_samples_per_feature: int = 64
    screen_safety: float = 4.0
    screen_refine: int = 8
    screen_singular: float = 1e-2
    track_iterations: int = 12
    track_rtol: float = 1e-11
    slope_step: float = 1e-7
    track_rounds: int = 3
    track_max_times: int = 32
    track_same: float = 1e-6
    predictor_points: int = 3

    @property
    def track_max_step(self) -> float:
        """Largest step of a tracked time per Newton step, in shortest time scales of the primitive:
        the spacing of the NLP's samples, within which the quadratic model of a margin is trusted."""
        return 1.0 / self.nlp_samples_per_feature


@dataclasses.dataclass(frozen=True)
class RepairSettings(_Settings):
    """Knobs of :func:`repair`.

    Attributes
    ----------
    samples_per_harmonic, min_samples : int
        Base samples per period of the highest harmonic, and at least ``min_samples`` per period.
        With a constant yaw the limits depend on the phase only, so the optimiser may slide the
        whole pattern to put its peaks between samples: refinement therefore adds the checker's
        worst times and backs every sampled bound off by the violation the checker found.
    max_refinements : int
        Re-solves with refined samples before the repair gives up as "not_certified".
    add_per_refinement : int
        Sample times added per re-solve (the worst violated bounds first).
    grid_per_harmonic : int
        Grid points per period and harmonic on which every local minimum of a rotor's slack is
        looked for (rotor forces carry harmonics well above N: they are nonlinear).
    near_active : float, m/s^2
        Local minima of a rotor's slack below this on that grid are proposed as samples.
    screen_refinements : bool
        After a solve, the grid of ``grid_per_harmonic`` first: where a rotor's slack on it is
        negative (a certain violation), its local minima are added as samples and the violation
        it shows backs the bounds off, without a checker call; the checker is asked only when the
        grid shows none (and on the last round), so it certifies every answer as before. Off by
        default: it saves 1-4 checks per repair, but on 5 of 12 benchmark intents its answers
        were farther from the intent (by up to 1.6 %; benchmarks/results/tuning.md).
    points_only_refinements : int
        Re-solves that only add samples before the bounds are also backed off (a pattern that does
        not slide is certified by added samples alone, at no cost in distance).
    slot_tiers : int
        Samples the checker may add: ``add_per_refinement * 2**(slot_tiers - 1)``.
    active_fraction : float
        IPOPT carries a sample's rotor rows only where some rotor's slack (at the warm start or a
        later solution of the same repair) is below this fraction of f_max - f_min; once in, a
        sample stays in, and the checker's added times are always in. Far samples cannot bind, and
        IPOPT's cost per iteration grows with its rows. ``inf`` keeps every sample.
    slot_sizes : tuple of int
        Solver sizes (sample slots); beyond the last, doubling. The spare slots are unbounded.
    polish_min : float, m/s^2
        A certified answer with more slack than this after backing off is moved back towards the
        intent along a line, as far as the checker allows.
    polish_margin : float, m/s^2
        The polish stops once the checker accepts a point this close to a limit (or the line
        parameter is known to ``scale_xtol``): its last steps would otherwise move the answer by
        ~1e-10 of the distance, each a full check. With ``screen_refinements``, a point whose
        grid (``grid_per_harmonic``) shows a negative rotor slack is rejected without the checker.
    backoff : float, m/s^2
        The optimiser works on limits shrunk by this much more than ``margin``, so that an optimum
        on a sampled bound (IPOPT's constraint tolerance is 1e-9) still passes the checker.
    backoff_growth : float
        After a failed certification the backoff grows by this factor times the checker's
        violation (> 1: the peak between samples moves when the bounds move).
    max_backoff : float
        The backoff may use at most this fraction of the hover's slack to the rotor limits.
    phase_tol : float, rad
        A refinement phase this close to an existing sample is the same sample.
    scale_scan : int
        Scales (or tempi) scanned evenly before the boundary of a pure scaling is searched: a
        feasible pocket narrower than 1 / scale_scan between two infeasible grid points is missed.
    scale_xtol : float
        Tolerance of the bracketing search on a scale (relative to max(1, scale)) or on the polish.
    omega_tie : float
        With omega free, ties in distance are broken towards the intent's tempo by this weight
        (relative to the intent's mean square oscillation) on ((omega - omega0) / omega0)^2; small
        enough to move the distance by ~1e-6 of it.
    nlp_options : tuple of (str, value)
        IPOPT for the rotor stage: a quasi-Newton Hessian (the exact one costs ~50 us per sample
        per iteration in CasADi's virtual machine for about as many iterations); tolerances looser
        than IPOPT's defaults, since the checker, not IPOPT, decides feasibility and the sampled
        bounds are backed off by ``backoff`` > constr_viol_tol; no "expand" of the MX graph into
        SX: the expansion is most of a cold repair's solver builds, and warm repairs measured no
        slower without it (benchmarks/results/tuning.md).
    warm_start : bool
        Re-solves after a refinement start from the last primal-dual point, with ``warm_options``.
    warm_options : tuple of (str, value)
    rotor_solvers : tuple of {"sqp", "ipopt"}
        The rotor stage's methods, in the order tried on each solve: the next one starts from the
        same point when one does not end "solved". ``"sqp"``: CasADi's ``sqpmethod`` with the
        dense active-set QP solver DAQP and a BFGS Hessian (the problem has 6N + 1 variables and
        a few hundred rows: dense QPs fit, and the objective's Hessian is the identity BFGS starts
        from); ``"ipopt"``: IPOPT with ``nlp_options``. ``("ipopt",)`` is the path before the SQP.
    sqp_options : tuple of (str, value)
        ``sqpmethod`` options: tolerances as IPOPT's (``tol_du`` as its ``tol``, ``tol_pr`` as its
        ``constr_viol_tol``), no expansion for the same reason as ``nlp_options``.
    """

    samples_per_harmonic: int = 12
    min_samples: int = 24
    max_refinements: int = 10
    add_per_refinement: int = 10
    grid_per_harmonic: int = 64
    near_active: float = _nonnegative(0.0)
    screen_refinements: bool = False
    points_only_refinements: int = 3
    slot_tiers: int = 4
    active_fraction: float = 0.1
    slot_sizes: tuple[int, ...] = (8, 12, 16, 24, 32, 48, 64, 96, 128)
    polish_min: float = 1e-6
    polish_margin: float = _nonnegative(1e-8)
    backoff: float = 1e-7
    backoff_growth: float = 1.5
    max_backoff: float = 0.5
    phase_tol: float = 1e-9
    scale_scan: int = 16
    scale_xtol: float = 1e-10
    omega_tie: float = 1e-6
    nlp_options: Options = (("expand", False), ("ipopt.mu_strategy", "adaptive"),
                            ("ipopt.hessian_approximation", "limited-memory"),
                            ("ipopt.tol", 1e-6), ("ipopt.constr_viol_tol", 1e-9))
    warm_start: bool = True
    warm_options: Options = (("ipopt.warm_start_init_point", "yes"),
                             ("ipopt.warm_start_bound_push", 1e-9),
                             ("ipopt.warm_start_mult_bound_push", 1e-9), ("ipopt.mu_init", 1e-6))
    rotor_solvers: tuple[str, ...] = ("sqp", "ipopt")
    sqp_options: Options = (("expand", False), ("qpsol", "daqp"),
                            ("qpsol_options", (("error_on_fail", False),)),
                            ("hessian_approximation", "limited-memory"), ("tol_du", 1e-6),
                            ("tol_pr", 1e-9), ("max_iter", 100))


DEFAULT_BOUNDARY = BoundarySettings()
DEFAULT_REPAIR = RepairSettings()


def boundary_settings(settings: Any) -> BoundarySettings:
    if settings is None:
        return DEFAULT_BOUNDARY
    if not isinstance(settings, BoundarySettings):
        raise InvalidInput("settings", settings, "a quadopt.BoundarySettings or None")
    return settings


def repair_settings(settings: Any) -> RepairSettings:
    if settings is None:
        return DEFAULT_REPAIR
    if not isinstance(settings, RepairSettings):
        raise InvalidInput("settings", settings, "a quadopt.RepairSettings or None")
    return settings
