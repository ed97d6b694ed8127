"""A compiled evaluator of the same physics: :func:`quadopt.dynamics.rigid_body`, traced once with
CasADi SX symbols, emitted as C by CasADi's code generator, compiled with the system C compiler and
called through ctypes over whole sample arrays.

It is the same expression graph as the numeric and the symbolic paths (nothing is re-derived), and
it is optional: without a C compiler, or with ``QUADOPT_BACKEND=numpy``, the checker uses the
numpy jets. The shared libraries are cached in ``$QUADOPT_CACHE`` (default
``$XDG_CACHE_HOME/quadopt`` or ``~/.cache/quadopt``), keyed by a hash of their source.
"""

from __future__ import annotations

import ctypes
import logging
import math
import os
import shutil
import subprocess
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from quadopt.physics._kernel_cache import KernelUnavailable, cached_source, compiled_library
from quadopt.physics.jet import Jet

log = logging.getLogger(__name__)

#: Above this many samples the evaluation is split over two threads (ctypes releases the GIL).
PARALLEL_MIN_SAMPLES = 20000
_N_PARAMS = 3 + 16  # inertia / mass, then the mixer row by row


class _Kernel:
    """One compiled order K: inputs (n, 3(K+1)) acceleration derivatives, (n, K+1) yaw derivatives;
    output (n, 6(K-1)): for k = 0..K-2 the k-th derivative of [thrust, f1, f2, f3, f4, cos_roll]."""

    def __init__(self, order: int, lib: ctypes.CDLL):
        self.order = order
        self.n_in = 3 * (order + 1)
        self.n_yaw = order + 1
        self.n_out = 6 * (order - 1)
        self._fn = lib[f"quadopt_eval_{order}"]
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 4

    def __call__(self, d: np.ndarray, y: np.ndarray, params: np.ndarray,
                 parallel: bool = True) -> np.ndarray:
        n = d.shape[0]
        d = np.ascontiguousarray(d, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        params = np.ascontiguousarray(params, dtype=float)
        out = np.empty((n, self.n_out))
        if parallel and n >= PARALLEL_MIN_SAMPLES and (os.cpu_count() or 1) > 1:
            half = n // 2
            with ThreadPoolExecutor(2) as pool:
                list(pool.map(lambda s: self._run(d[s], y[s], params, out[s]),
                              (slice(0, half), slice(half, n))))
        else:
            self._run(d, y, params, out)
        return out

    def _run(self, d, y, params, out) -> None:
        if self._fn(d.shape[0], d.ctypes.data, y.ctypes.data, params.ctypes.data, out.ctypes.data):
            raise RuntimeError(f"quadopt: the compiled evaluator of order {self.order} failed")


def _source(orders: tuple[int, ...]) -> str:
    import casadi as ca

    from quadopt.physics.dynamics import SINGULAR_EPS, rigid_body

    class _SymbolicVehicle:
        mass = 1.0

        def __init__(self, p):
            self.inertia = [p[0], p[1], p[2]]
            self.mixer = [[p[3 + 4 * i + j] for j in range(4)] for i in range(4)]

    parts = []
    wrappers = []
    for order in orders:
        d = ca.SX.sym("d", 3 * (order + 1))
        y = ca.SX.sym("y", order + 1)
        p = ca.SX.sym("p", _N_PARAMS)
        acc = tuple(Jet.from_derivatives([d[3 * k + i] for k in range(order + 1)]) for i in range(3))
        yaw = Jet.from_derivatives([y[k] for k in range(order + 1)])
        rb = rigid_body(acc, yaw, _SymbolicVehicle(p),  # type: ignore[arg-type]
                        guard=lambda x: ca.fmax(x, SINGULAR_EPS**2))
        outs = []
        for k in range(order - 1):
            fk = math.factorial(k)
            outs += [rb.thrust.c[k] * fk] + [m.c[k] * fk for m in rb.motors] + [rb.cos_roll.c[k] * fk]
        name = f"quadopt_rb_{order}"
        f = ca.Function(name, [d, y, p], [ca.vertcat(*outs)])
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False, "prefix": f"{name}_"})
        gen.add(f)
        parts.append(gen.dump())
        wrappers.append(f"""
int quadopt_eval_{order}(long n, const double* d, const double* y, const double* p, double* out) {{
  const casadi_real* arg[{max(f.sz_arg(), 3)}];
  casadi_real* res[{max(f.sz_res(), 1)}];
  casadi_int iw[{max(f.sz_iw(), 1)}];
  casadi_real w[{max(f.sz_w(), 1)}];
  for (long i = 0; i < n; ++i) {{
    arg[0] = d + i * {3 * (order + 1)}; arg[1] = y + i * {order + 1}; arg[2] = p;
    res[0] = out + i * {6 * (order - 1)};
    if ({name}(arg, res, iw, w, 0)) return 1;
  }}
  return 0;
}}
""")
    return "\n".join(parts) + "\n" + "\n".join(wrappers)


def _source_recipe(orders: tuple[int, ...]) -> list[str]:
    """What the evaluator's source is made of: the modules that write its expressions (this one
    holds the C wrapper), CasADi's version and the orders (tracing the graph only to name the
    cached library cost 40-70 ms per process)."""
    import casadi as ca

    from quadopt.physics import dynamics, jet, vehicle

    parts = [Path(m.__file__).read_text(encoding="utf-8")  # type: ignore[arg-type]
             for m in (dynamics, jet, vehicle)]
    return [*parts, Path(__file__).read_text(encoding="utf-8"), ca.__version__, repr(orders)]


def _cache_dir() -> Path:
    env = os.environ.get("QUADOPT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "quadopt"


def _build(orders: tuple[int, ...]) -> ctypes.CDLL | None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        log.warning("quadopt: no C compiler found (set CC); the checker uses numpy")
        return None
    src = cached_source(_cache_dir(), "quadopt_rb", _source_recipe(orders), lambda: _source(orders))
    symbols = [f"quadopt_eval_{k}" for k in orders]
    return compiled_library(src, cc, _cache_dir(), symbols, _known_answer)


#: A constant acceleration a e1 with no jerk, snap or yaw needs no torque: the thrust is
#: sqrt(a^2 + g^2) and each rotor carries a quarter of it (eqs. 8, 11). The cached evaluator must
#: give this to rounding before it is trusted.
_KNOWN_ACCELERATION = 3.0
RTOL_KNOWN_ANSWER = 1e-12


def _known_answer(lib: ctypes.CDLL) -> bool:
    from quadopt.physics.vehicle import G

    kern = _Kernel(2, lib)
    d = np.zeros((1, kern.n_in))
    d[0, 0] = _KNOWN_ACCELERATION  # rigid_body adds g e3 itself
    params = np.zeros(_N_PARAMS)
    params[:3] = 1.0  # inertia / mass
    params[3:] = np.array([[0.25, 0.0, -2.94, 15.6], [0.25, 2.94, 0.0, -15.6],
                           [0.25, 0.0, 2.94, 15.6], [0.25, -2.94, 0.0, -15.6]]).ravel()
    out = kern(d, np.zeros((1, kern.n_yaw)), params, parallel=False)[0]
    thrust = np.hypot(_KNOWN_ACCELERATION, G)
    want = np.array([thrust] + [thrust / 4] * 4)
    return bool(np.all(np.isfinite(out)) and np.allclose(out[:5], want, rtol=RTOL_KNOWN_ANSWER, atol=0))


_LOCK = threading.Lock()
_KERNELS: dict[int, _Kernel] | None = None
_ORDERS = (2, 3, 4)


def kernel(order: int) -> _Kernel | None:
    """The compiled evaluator of this order, or None when unavailable (numpy is used instead)."""
    global _KERNELS
    if os.environ.get("QUADOPT_BACKEND", "").lower() == "numpy" or order not in _ORDERS:
        return None
    if _KERNELS is None:
        with _LOCK:
            if _KERNELS is None:
                try:
                    lib = _build(_ORDERS)
                except (OSError, subprocess.SubprocessError, KernelUnavailable) as e:
                    # said once per process (the result is kept): the numpy path is slower, not wrong
                    log.warning("quadopt: the compiled evaluator is unavailable (%s); the checker "
                                "uses numpy", e)
                    lib = None
                _KERNELS = {} if lib is None else {k: _Kernel(k, lib) for k in _ORDERS}
    return _KERNELS.get(order)


def vehicle_params(vehicle) -> np.ndarray:
    return np.concatenate([np.asarray(vehicle.inertia, dtype=float) / vehicle.mass,
                           np.asarray(vehicle.mixer, dtype=float).ravel()])


def acceleration_derivatives(trajectory, t: np.ndarray, order: int) -> np.ndarray:
    """Derivatives 2..order+2 of the position, (T, 3 (order + 1)), in the kernel's input layout."""
    return trajectory.derivatives_flat(t, 2, order + 2)
