"""Stage 2 of the repair, the solvers: IPOPT on the single-rotor limits (12) at sample phases that
are parameters, through the one copy of the physics; built once per problem family and size."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt.optimisation._solvers import make_ipopt
from quadopt.physics.vehicle import Vehicle


def _symbolic_derivatives(coef: Any, omega: Any, phases: Any, n: int, order: int):
    """As :func:`quadopt.constraints.fourier_derivatives`, with the phases a CasADi symbol, so that
    one solver serves every refinement of the samples: (3, S).

    The basis is :func:`quadopt.primitive.fourier_basis` written in CasADi operations
    (``d^r cos(x) = cos(x + r pi/2)``); the test suite checks the two agree.
    """
    import casadi as ca

    k = ca.DM(np.arange(1, n + 1, dtype=float)).T  # (1, N)
    arg = ca.mtimes(phases, k) + order * (math.pi / 2)  # (S, N)
    gain = ca.diag(ca.DM(np.arange(1, n + 1, dtype=float) ** order))
    basis = ca.horzcat(ca.mtimes(ca.cos(arg), gain), ca.mtimes(ca.sin(arg), gain))
    return (omega**order * ca.mtimes(basis, coef)).T


@dataclasses.dataclass(frozen=True)
class _Nlp:
    solver: Any
    slots: int
    n: int
    mode: str  # "coef" (coefficients free) or "scale" (one common scale)
    omega_free: bool
    varying_yaw: bool


#: IPOPT for the rotor stage. A quasi-Newton Hessian: the exact one costs ~50 us per sample per
#: iteration in CasADi's virtual machine (about 5000 instructions of the rigid body), and the
#: limited-memory one reaches the same optima in about as many iterations (benchmarks/bench_repair.py).
#: The tolerances are looser than IPOPT_DEFAULTS: the checker, not IPOPT, decides feasibility, and
#: the sampled bounds are backed off by BACKOFF > constr_viol_tol. tol 1e-6 (was 1e-8) saves ~7 %
#: of the iterations on benchmarks/bench_repair.py's intents at the same distances (4 digits);
#: IPOPT's "acceptable" levels saved a little more but report Solved_To_Acceptable_Level, which is
#: "repaired_suboptimal", so they stay off.
#: "expand" turns the MX graph into SX, whose virtual machine evaluates the rigid body about a third
#: faster here (Fig. 1 at T = 4 s: 0.56 -> 0.39 s).
NLP_OPTIONS = {"expand": True, "ipopt.mu_strategy": "adaptive",
               "ipopt.hessian_approximation": "limited-memory",
               "ipopt.tol": 1e-6, "ipopt.constr_viol_tol": 1e-9}
WARM_START = True
#: Re-solves after a refinement start from the last primal-dual point.
WARM_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
                "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.mu_init": 1e-6}


def _geometry_key(v: Vehicle) -> tuple:
    return (v.mass, v.arm_length, tuple(v.inertia.tolist()), v.k, v.configuration)


_NLP_CACHE: dict[tuple, _Nlp] = {}


def _rotor_nlp(vehicle: Vehicle, n: int, slots: int, mode: str, omega_free: bool,
               yaw_value: float | None, warm: bool = False) -> _Nlp:
    """IPOPT on the sampled limits (12)-(13), built once per vehicle geometry, N, slot count, mode
    and constant yaw (the limits themselves are bounds, passed per solve).

    Parameters p: phases (slots), target coefficients (2N x 3), weights (2N x 3), the intent's
    omega, the tie weight, and for a varying yaw its (alpha, alpha', alpha'') per slot.
    """
    key = (_geometry_key(vehicle), n, slots, mode, omega_free, yaw_value, warm)
    hit = _NLP_CACHE.get(key)
    if hit is not None:
        return hit
    import casadi as ca

    from quadopt.physics.dynamics import casadi_rigid_body

    phases = ca.MX.sym("phases", slots)
    target = ca.MX.sym("target", 2 * n, 3)
    w = ca.MX.sym("w", 2 * n, 3)
    omega0 = ca.MX.sym("omega0")
    tie = ca.MX.sym("tie")
    params = [phases, ca.vec(target), ca.vec(w), omega0, tie]
    xs = []
    if mode == "coef":
        cvar = ca.MX.sym("coef", 2 * n, 3)
        coef = cvar
        xs.append(ca.vec(cvar))
        objective = 0.5 * ca.sum1(ca.vec(w * (coef - target) ** 2))
    else:
        scale = ca.MX.sym("scale")
        coef = scale * target
        xs.append(scale)
        objective = 0.5 * (1 - scale) ** 2 * ca.sum1(ca.vec(w * target**2))
    if omega_free:
        omega = ca.MX.sym("omega")
        xs.append(omega)
        objective = objective + tie * ((omega - omega0) / omega0) ** 2
    else:
        omega = omega0
    acc, jerk, snap = (_symbolic_derivatives(coef, omega, phases, n, r) for r in (2, 3, 4))
    if yaw_value is None:
        yaw_d = ca.MX.sym("yaw", 3, slots)
        params.append(ca.vec(yaw_d))
        out = casadi_rigid_body(vehicle, yaw=None).map(slots)(acc, jerk, snap, yaw_d)
    else:
        out = casadi_rigid_body(vehicle, yaw=yaw_value).map(slots)(acc, jerk, snap)
    # Rotors only, slot by slot: the rotor forces sum to the thrust (the mixer inverts eq. 8,
    # sum f_i = f), so 4 f_min <= f <= 4 f_max (eq. 13) follows from eq. (12) at every sample, and
    # the thrust rows would only make every IPOPT iteration dearer (its cost grows with the rows).
    g = ca.vec(out[1])
    solver = make_ipopt(ca.vertcat(*xs), objective, g, params=ca.vertcat(*params),
                        options={**NLP_OPTIONS, **(WARM_OPTIONS if warm else {})})
    nlp = _Nlp(solver, slots, n, mode, omega_free, yaw_value is None)
    _NLP_CACHE[key] = nlp
    return nlp


@dataclasses.dataclass(frozen=True, eq=False)
class _NlpFamily:
    """The solvers of one repair problem, one per sample count (built on first use, cached)."""

    vehicle: Vehicle
    n: int
    mode: str
    omega_free: bool
    yaw_value: float | None

    def __call__(self, slots: int, warm: bool = False) -> _Nlp:
        return _rotor_nlp(self.vehicle, self.n, slots, self.mode, self.omega_free, self.yaw_value,
                          warm)


def _bounds(vehicle: Vehicle, active: np.ndarray, backoff: float):
    """lbg, ubg for the rotor rows of :func:`_rotor_nlp`: inactive slots are unbounded."""
    slots = active.size
    lb_m = np.repeat(np.where(active, vehicle.f_min + backoff, -np.inf), 4)
    ub_m = np.repeat(np.where(active, vehicle.f_max - backoff, np.inf), 4)
    return lb_m, ub_m, slots

