"""Stage 2 of the repair, the solvers: an SQP (dense QPs by DAQP) or IPOPT on the single-rotor limits
(12) at sample phases that are parameters, through the one copy of the physics; built once per
problem family, size and method."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from quadopt.optimisation._settings import DEFAULT_REPAIR, RepairSettings
from quadopt.optimisation._solvers import (
    SOLVERS,
    Status,
    ipopt_status,
    make_ipopt,
    make_sqp,
    sqp_status,
    vehicle_key,
)
from quadopt.physics.vehicle import G, Vehicle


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
class _Method:
    """One way to solve the rotor stage's NLP: its name in words, how a solver is built, how its
    native status maps onto :class:`Status`."""

    name: str
    make: Callable[..., Any]
    status: Callable[[str], Status]


#: The rotor stage's methods by their :attr:`RepairSettings.rotor_solvers` name.
METHODS = {"sqp": _Method("SQP (DAQP)", make_sqp, sqp_status),
           "ipopt": _Method("IPOPT", make_ipopt, ipopt_status)}


@dataclasses.dataclass(frozen=True)
class _Nlp:
    solver: Any
    slots: int
    n: int
    mode: str  # "coef" (coefficients free) or "scale" (one common scale)
    omega_free: bool
    varying_yaw: bool
    method: _Method = METHODS["ipopt"]


def _method_options(settings: RepairSettings, method: str, warm: bool) -> tuple:
    if method == "sqp":
        return settings.sqp_options
    return settings.nlp_options + (settings.warm_options if warm else ())


def _rotor_nlp(vehicle: Vehicle, n: int, slots: int, mode: str, omega_free: bool,
               yaw_value: float | None, warm: bool = False,
               settings: RepairSettings = DEFAULT_REPAIR, method: str = "ipopt",
               envelope: Any = None) -> _Nlp:
    """The NLP on the sampled limits (12)-(13) solved by ``method`` (a key of :data:`METHODS`),
    built once per vehicle geometry, N, slot count, mode, constant yaw and envelope (the limits
    themselves are bounds, passed per solve).

    Parameters p: phases (slots), target coefficients (2N x 3), weights (2N x 3), the intent's
    omega, the tie weight, for a varying yaw its (alpha, alpha', alpha'') per slot, and with an
    envelope the centre a0 (3,). With an envelope its rows follow the rotor rows (R per slot).
    """
    options = _method_options(settings, method, warm)
    key = ("rotor", method, vehicle_key(vehicle, limits=False), n, slots, mode, omega_free, yaw_value,
           options)
    if envelope is not None:
        key += (envelope,)
    return SOLVERS.get(key, lambda: _made(vehicle, n, slots, mode, omega_free, yaw_value, dict(options),
                                          METHODS[method], envelope))


def _made(vehicle: Vehicle, n: int, slots: int, mode: str, omega_free: bool, yaw_value: float | None,
          options: dict[str, Any], method: _Method, envelope: Any = None) -> _Nlp:
    """The solver of :func:`_build`; the SQP without an envelope compiled to C and kept on disk
    (:mod:`quadopt.optimisation._compiled`), so that a new process loads it instead of building
    the graph, and its iterations run compiled. The graph solver when no compiled one can be had."""
    graph: list[_Nlp] = []

    def build() -> _Nlp:
        if not graph:
            graph.append(_build(vehicle, n, slots, mode, omega_free, yaw_value, options, method, envelope))
        return graph[0]

    if method is METHODS["sqp"] and envelope is None:
        from quadopt.optimisation import _compiled
        from quadopt.optimisation._solvers import sqp_options

        args = (repr(vehicle_key(vehicle, limits=False)), n, slots, mode, omega_free, repr(yaw_value),
                sorted(options.items()))
        hover = np.asarray(vehicle.mixer, dtype=float)[:, 0] * G  # eq. (8) at zero torque
        info = _compiled.meta(n, slots, mode, omega_free, yaw_value is None, hover, vehicle.has_lag)
        solver = _compiled.cached_solver(
            _compiled.recipe(args, __file__), lambda: build().solver, info, sqp_options(options, graph=False),
            (_graph_sqp, (vehicle, n, slots, mode, omega_free, yaw_value, options)))
        if solver is not None:
            return _Nlp(solver, slots, n, mode, omega_free, yaw_value is None, method)
    return build()


def _graph_sqp(vehicle: Vehicle, n: int, slots: int, mode: str, omega_free: bool, yaw_value: float | None,
               options: dict[str, Any]) -> Any:
    """The SQP on CasADi's graph, as the background builder of compiled solvers builds it."""
    return _build(vehicle, n, slots, mode, omega_free, yaw_value, options, METHODS["sqp"]).solver


def _one_sample(vehicle: Vehicle, yaw_value: float | None):
    """:func:`quadopt.dynamics.casadi_rigid_body` of one sample (with the command terms), traced
    once per geometry and yaw: the tracing is half of a solver's build, and a repair builds one
    solver per sample count."""
    from quadopt.physics.dynamics import casadi_rigid_body

    key = ("rigid body", vehicle_key(vehicle, limits=False), yaw_value)
    return SOLVERS.get(key, lambda: casadi_rigid_body(vehicle, yaw=yaw_value, commands=True))


def _build(vehicle: Vehicle, n: int, slots: int, mode: str, omega_free: bool, yaw_value: float | None,
           options: dict[str, Any], method: _Method, envelope: Any = None) -> _Nlp:
    import casadi as ca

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
    lag = vehicle.has_lag
    first = 1 if vehicle.has_drag else 2  # rotor drag reads the velocity too
    derivs = [_symbolic_derivatives(coef, omega, phases, n, r) for r in range(first, 6 if lag else 5)]
    if yaw_value is None:
        yaw_d = ca.MX.sym("yaw", 4 if lag else 3, slots)
        params.append(ca.vec(yaw_d))
        out = _one_sample(vehicle, None).map(slots)(*derivs, yaw_d)
    else:
        out = _one_sample(vehicle, yaw_value).map(slots)(*derivs)
    # Rotors only, slot by slot: the rotor forces sum to the thrust (the mixer inverts eq. 8,
    # sum f_i = f), so 4 f_min <= f <= 4 f_max (eq. 13) follows from eq. (12) at every sample, and
    # the thrust rows would only make every IPOPT iteration dearer (its cost grows with the rows).
    # With motor lag, the command rows u_i / sqrt(f_i) in [sqrt(f_min), sqrt(f_max)] follow: the
    # ratio (omega_cmd in units of sqrt(m/k_eta)) keeps the limits as bounds, passed per solve.
    g = ca.vec(out[1])
    if lag:
        g = ca.vertcat(g, ca.vec(out[3] / out[4]))
    if envelope is not None:  # the envelope's rows, through the jets the checker certifies
        from quadopt.optimisation._constraints import envelope_limits_at

        a0 = ca.MX.sym("a0", 3)
        params.append(a0)
        low = [_symbolic_derivatives(coef, omega, phases, n, r) for r in (0, 1)]
        low[0] = low[0] + ca.repmat(a0, 1, slots)
        g_env, _, _ = envelope_limits_at(vehicle, envelope, low + derivs[:3],
                                         yaw_value if yaw_value is not None else yaw_d)
        g = ca.vertcat(g, g_env)
    solver = method.make(ca.vertcat(*xs), objective, g, params=ca.vertcat(*params), options=options)
    return _Nlp(solver, slots, n, mode, omega_free, yaw_value is None, method)


@dataclasses.dataclass(frozen=True, eq=False)
class _NlpFamily:
    """The solvers of one repair problem, one per sample count (built on first use, cached)."""

    vehicle: Vehicle
    n: int
    mode: str
    omega_free: bool
    yaw_value: float | None
    settings: RepairSettings = DEFAULT_REPAIR
    envelope: Any = None

    def __call__(self, slots: int, warm: bool = False, method: str = "ipopt") -> _Nlp:
        return _rotor_nlp(self.vehicle, self.n, slots, self.mode, self.omega_free, self.yaw_value,
                          warm, self.settings, method, self.envelope)


def _bounds(vehicle: Vehicle, active: np.ndarray, backoff: float):
    """lbg, ubg for the rotor rows of :func:`_rotor_nlp` (and the command rows of a vehicle with
    motor lag, on the backed-off band): inactive slots are unbounded."""
    slots = active.size
    lo, hi = vehicle.f_min + backoff, vehicle.f_max - backoff
    lb_m = np.repeat(np.where(active, lo, -np.inf), 4)
    ub_m = np.repeat(np.where(active, hi, np.inf), 4)
    if vehicle.has_lag:
        lb_m = np.concatenate([lb_m, np.repeat(np.where(active, np.sqrt(max(lo, 0.0)), -np.inf), 4)])
        ub_m = np.concatenate([ub_m, np.repeat(np.where(active, np.sqrt(hi), np.inf), 4)])
    return lb_m, ub_m, slots

