"""One small interface over the back-ends: IPOPT and an SQP (CasADi's ``sqpmethod`` with the dense
active-set QP solver DAQP) through CasADi, Clarabel directly and through cvxpy.

Each back-end's native status is mapped onto :class:`Status`, the way cvxpy maps its solvers'
statuses onto one shared set. An "almost solved" is never reported as solved.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import time
from typing import Any, Callable, Hashable

import numpy as np

from quadopt.physics.vehicle import G


class Status(enum.Enum):
    """What an optimiser achieved (before certification by the checker)."""

    SOLVED = "solved"
    ALMOST_SOLVED = "almost_solved"  # tolerances not met: never treated as solved
    INFEASIBLE = "infeasible"
    MAX_ITERATIONS = "max_iterations"
    FAILED = "failed"

    @property
    def ok(self) -> bool:
        return self is Status.SOLVED


_IPOPT = {
    "Solve_Succeeded": Status.SOLVED,
    "Solved_To_Acceptable_Level": Status.ALMOST_SOLVED,
    "Feasible_Point_Found": Status.ALMOST_SOLVED,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": Status.MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": Status.MAX_ITERATIONS,
}

_CVXPY = {
    "optimal": Status.SOLVED,
    "optimal_inaccurate": Status.ALMOST_SOLVED,
    "infeasible": Status.INFEASIBLE,
    "infeasible_inaccurate": Status.INFEASIBLE,
    "user_limit": Status.MAX_ITERATIONS,
}


_CLARABEL = {
    "Solved": Status.SOLVED,
    "AlmostSolved": Status.ALMOST_SOLVED,
    "PrimalInfeasible": Status.INFEASIBLE,
    "AlmostPrimalInfeasible": Status.INFEASIBLE,
    "MaxIterations": Status.MAX_ITERATIONS,
    "MaxTime": Status.MAX_ITERATIONS,
}


#: CasADi's ``sqpmethod`` (``solver.stats()["return_status"]``); anything else (a failed QP, a line
#: search that stalls, "Search_Direction_Becomes_Too_Small" short of the tolerances) is a failure,
#: and the rotor stage falls back to IPOPT.
_SQP = {
    "Solve_Succeeded": Status.SOLVED,
    "Maximum_Iterations_Exceeded": Status.MAX_ITERATIONS,
}


def clarabel_status(status: str) -> Status:
    """Map Clarabel's own ``SolverStatus`` (its name, ``str(solution.status)``) onto :class:`Status`,
    as cvxpy's ``clarabel_conif.py`` does for cvxpy's statuses."""
    return _CLARABEL.get(status, Status.FAILED)


def ipopt_status(return_status: str) -> Status:
    """Map IPOPT's ``return_status`` (from ``solver.stats()``) onto :class:`Status`."""
    return _IPOPT.get(return_status, Status.FAILED)


def sqp_status(return_status: str) -> Status:
    """Map ``sqpmethod``'s ``return_status`` onto :class:`Status`."""
    return _SQP.get(return_status, Status.FAILED)


def cvxpy_status(status: str | None) -> Status:
    """Map a cvxpy problem status onto :class:`Status`."""
    return _CVXPY.get(status or "", Status.FAILED)


#: IPOPT defaults: silent, tight enough that the checker's certification is the only loop left.
IPOPT_DEFAULTS: dict[str, Any] = {
    "print_time": 0,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-10,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.max_iter": 500,
}


@dataclasses.dataclass(frozen=True)
class NlpResult:
    """The outcome of one NLP solve.

    Attributes
    ----------
    x : (n,) array
        The last iterate (meaningful only when ``status`` is SOLVED; kept for diagnosis otherwise).
    objective : float
    status : Status
    native_status : str
        IPOPT's own words.
    iterations : int
    solve_time : float, s
    lam_g : (m,) array
        Constraint multipliers.
    """

    x: np.ndarray
    objective: float
    status: Status
    native_status: str
    iterations: int
    solve_time: float
    lam_g: np.ndarray


def make_ipopt(x: Any, f: Any, g: Any, params: Any = None, options: dict[str, Any] | None = None):
    """Build an IPOPT ``nlpsol`` for ``min f(x, p) s.t. lbg <= g(x, p) <= ubg`` (CasADi SX/MX)."""
    import casadi as ca

    nlp = {"x": x, "f": f, "g": g}
    if params is not None:
        nlp["p"] = params
    return ca.nlpsol("quadopt_nlp", "ipopt", nlp, {**IPOPT_DEFAULTS, **(options or {})})


#: sqpmethod defaults: silent, and a failed QP or line search returns (then mapped to FAILED)
#: instead of raising, so that the caller can fall back to IPOPT.
SQP_DEFAULTS: dict[str, Any] = {
    "print_time": False,
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
    "error_on_fail": False,
}


def sqp_options(options: dict[str, Any] | None, graph: bool = True) -> dict[str, Any]:
    """sqpmethod's options: :data:`SQP_DEFAULTS` and ``options``, nested options (which arrive as
    (name, value) pairs, hashable, a cache key) as the dicts CasADi wants; without ``expand`` for
    a solver on compiled functions (``graph=False``: there is no graph to expand)."""
    opts = {k: dict(v) if k.endswith("_options") else v for k, v in (options or {}).items()}
    if not graph:
        opts.pop("expand", None)
    return {**SQP_DEFAULTS, **opts}


def make_sqp(x: Any, f: Any, g: Any, params: Any = None, options: dict[str, Any] | None = None):
    """Build CasADi's ``sqpmethod`` for the same problem as :func:`make_ipopt`; ``options`` are
    sqpmethod's (``qpsol``, ``hessian_approximation``, ``tol_pr``, ``tol_du``, ...)."""
    import casadi as ca

    nlp = {"x": x, "f": f, "g": g}
    if params is not None:
        nlp["p"] = params
    return ca.nlpsol("quadopt_sqp", "sqpmethod", nlp, sqp_options(options))


def solve_ipopt(solver: Any, x0: Any, lbx: Any = -np.inf, ubx: Any = np.inf, lbg: Any = -np.inf,
                ubg: Any = np.inf, p: Any = None, lam_g0: Any = None,
                status: Callable[[str], Status] = ipopt_status) -> NlpResult:
    """Run a solver from :func:`make_ipopt` (or :func:`make_sqp`, with ``status=sqp_status``) and
    map its status."""
    args = {"x0": x0, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    if p is not None:
        args["p"] = p
    if lam_g0 is not None:
        args["lam_g0"] = lam_g0
    start = time.perf_counter()
    sol = solver(**args)
    elapsed = time.perf_counter() - start
    stats = solver.stats()
    native = str(stats.get("return_status", "unknown"))
    return NlpResult(
        x=np.asarray(sol["x"], dtype=float).ravel(), objective=float(sol["f"]),
        status=status(native), native_status=native,
        iterations=int(stats.get("iter_count", 0)), solve_time=elapsed,
        lam_g=np.asarray(sol["lam_g"], dtype=float).ravel())


class SolverCache:
    """Built solvers by key, at most ``maxsize`` of them: the least recently used is dropped first.

    Building an IPOPT solver costs 0.1-5 s (CasADi's graph, its expansion, IPOPT's set-up), a solve
    about a millisecond, so every optimiser keeps what it built here; the bound keeps a long
    session (a show of many tempi and harmonic counts) from holding every solver it ever built.
    """

    def __init__(self, maxsize: int):
        if not isinstance(maxsize, int) or maxsize < 1:
            raise ValueError(f"maxsize = {maxsize!r}: expected an integer >= 1")
        self.maxsize = maxsize
        self.hits = 0
        self.misses = 0
        self._items: collections.OrderedDict[Hashable, Any] = collections.OrderedDict()

    def get(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """The solver of ``key``, built by ``build()`` on a miss."""
        if key in self._items:
            self.hits += 1
            self._items.move_to_end(key)
            return self._items[key]
        self.misses += 1
        value = build()
        self._items[key] = value
        if len(self._items) > self.maxsize:
            self._items.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items

    def clear(self) -> None:
        self._items.clear()


#: The one cache of built solvers (amplitude NLPs, the rotor stage, the cvxpy cone program). 64
#: covers the sizes of a boundary sweep (a few), a repair's slot tiers (up to 9 per problem family)
#: and several families; a CasADi solver of the rotor stage holds a few MB at N = 12.
SOLVERS = SolverCache(maxsize=64)


def vehicle_key(vehicle: Any, limits: bool = True) -> Any:
    """What of a vehicle a built solver depends on: every field (vehicles compare and hash by
    value: geometry, motor lag, yaw convention) but its name, and the rotor limits only if they
    are built into the solver's bounds (``limits``) rather than passed per solve."""
    v = vehicle.replace(name="")
    return v if limits else v.replace(f_min=0.0, f_max=G)
