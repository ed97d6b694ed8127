"""A compiled evaluator of the same physics: :func:`quadopt.physics.dynamics.rigid_body` (and, for
a vehicle with motor lag, :func:`~quadopt.physics.dynamics.command_jets`), traced once with CasADi
SX symbols, emitted as C by CasADi's code generator, compiled with the system C compiler and
called through ctypes over whole sample arrays.

It is the same expression graph as the numeric and the symbolic paths (nothing is re-derived), and
it is optional: without a C compiler, or with ``QUADOPT_BACKEND=numpy``, the numpy jets are used
(:mod:`quadopt.physics.signals` picks the back-end; nothing else calls this module). The shared
libraries are cached in :func:`quadopt._cache.cache_dir`, keyed by a hash of their source, one
per variant (yaw convention, with or without the command terms), and verified before use
(:mod:`quadopt.physics._kernel_cache`).
"""

from __future__ import annotations

import ctypes
import dataclasses
import logging
import math
import os
import shutil
import subprocess
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from quadopt._cache import cache_dir
from quadopt.physics._kernel_cache import KernelUnavailable, cached_source, compiled_library, native_flags
from quadopt.physics._kernel_lanes import LANES, lanes_header, lanes_source
from quadopt.physics._kernel_params import (  # noqa: F401  (vehicle_params, interval_params: public here)
    _IntervalVehicle,
    _iv_n_params,
    _SymbolicVehicle,
    interval_params,
    vehicle_params,
)
from quadopt.physics._kernel_rows import row_count, rows_wrapper
from quadopt.physics.dynamics import SINGULAR_EPS, command_jets, path_jets, rigid_body
from quadopt.physics.jet import Jet

log = logging.getLogger(__name__)

#: Above this many samples the evaluation is split over two threads (ctypes releases the GIL).
PARALLEL_MIN_SAMPLES = 20000
#: Margin orders K compiled: the outputs are the signals and their derivatives 0..K-2.
ORDERS = (2, 3, 4)


@dataclasses.dataclass(frozen=True)
class Layout:
    """The columns of one derivative level of the evaluated signals (compiled and numpy alike).

    Columns: ``thrust`` (m/s^2), ``motors`` f1..f4 (m/s^2), ``cos_roll`` (the attitude monitor),
    and with motor lag ``commands`` u_i = f_i + (tau/2) f_i' (m/s^2) and ``roots`` sqrt(f_i).
    """

    lag: bool = False

    thrust = 0
    motors = slice(1, 5)
    cos_roll = 5
    commands = slice(6, 10)
    roots = slice(10, 14)

    @property
    def width(self) -> int:
        return 14 if self.lag else 6

    def pack(self, thrust, motors, cos_roll, commands=None, roots=None) -> list:
        """One level's values in column order."""
        out = [thrust, *motors, cos_roll]
        if self.lag:
            out += [*commands, *roots]
        return out


@dataclasses.dataclass(frozen=True)
class Variant:
    """What a compiled library is specialised to: the yaw convention, the command terms and the
    rotor drag."""

    yaw_convention: str = "euler_zyx"
    lag: bool = False
    drag: bool = False

    @property
    def extra(self) -> int:
        """Extra path derivatives the command terms need (f_i' needs the 5th)."""
        return 1 if self.lag else 0

    @property
    def first(self) -> int:
        """The lowest path derivative read: the velocity with rotor drag, else the acceleration."""
        return 1 if self.drag else 2

    @property
    def n_params(self) -> int:
        # inertia / mass, the mixer row by row[, tau][, d_xy, d_z, drag moment (3)]
        return 3 + 16 + self.extra + (5 if self.drag else 0)


class _Kernel:
    """One compiled margin order K of one variant: inputs (n, 3 (K + 1 + e)) acceleration
    derivatives and (n, K + 1 + e) yaw derivatives (e = 1 with lag); output (n, (K - 1) width):
    for k = 0..K-2 the k-th derivative of the :class:`Layout` columns."""

    def __init__(self, order: int, variant: Variant, lib: ctypes.CDLL):
        self.order = order
        self.variant = variant
        self.layout = Layout(variant.lag)
        self.n_in = 3 * (order + 1 + variant.extra + 2 - variant.first)
        self.n_yaw = order + 1 + variant.extra
        self.n_out = self.layout.width * (order - 1)
        self._fn = lib[f"quadopt_eval_lanes_{order}"]  # four samples per step; the rest one by one
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 4
        self._scalar = lib[f"quadopt_eval_{order}"]
        self._scalar.restype = ctypes.c_int
        self._scalar.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 4
        self._rows = lib[f"quadopt_rows_{order}"]
        self._rows.restype = ctypes.c_int
        self._rows.argtypes = [ctypes.c_long] * 3 + [ctypes.c_void_p] * 5
        self.n_rows = row_count(variant.lag)

    def rows(self, d: np.ndarray, y: np.ndarray, params: np.ndarray, limits: np.ndarray,
             parallel: bool = True) -> np.ndarray:
        """The checker's margin rows (:func:`quadopt.physics._kernel_rows.rows_wrapper`):
        (K - 1, rows, n), the k-th derivative of each row at each sample."""
        n = d.shape[0]
        d = np.ascontiguousarray(d, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        out = np.empty((self.order - 1, self.n_rows, n))
        ptrs = (address(d), address(y), address(params), address(limits), address(out))

        def run(i0: int, i1: int) -> None:
            if self._rows(i0, i1, n, *ptrs):
                raise RuntimeError(f"quadopt: the compiled evaluator of order {self.order} failed")

        if parallel and n >= PARALLEL_MIN_SAMPLES and _CORES > 1:
            with ThreadPoolExecutor(2) as pool:  # disjoint samples: the halves write apart
                list(pool.map(lambda r: run(*r), ((0, n // 2), (n // 2, n))))
        elif n:
            run(0, n)
        return out

    def __call__(self, d: np.ndarray, y: np.ndarray, params: np.ndarray,
                 parallel: bool = True) -> np.ndarray:
        n = d.shape[0]
        d = np.ascontiguousarray(d, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        params = np.ascontiguousarray(params, dtype=float)
        out = np.empty((n, self.n_out))
        if parallel and n >= PARALLEL_MIN_SAMPLES and _CORES > 1:
            half = n // 2
            with ThreadPoolExecutor(2) as pool:
                list(pool.map(lambda s: self._run(d[s], y[s], params, out[s]),
                              (slice(0, half), slice(half, n))))
        else:
            self._run(d, y, params, out)
        return out

    def _run(self, d, y, params, out) -> None:
        if self._fn(d.shape[0], address(d), address(y), address(params), address(out)):
            raise RuntimeError(f"quadopt: the compiled evaluator of order {self.order} failed")


#: Cores of the machine (read once: the count does not change while a process runs).
_CORES = os.cpu_count() or 1


def address(a: np.ndarray) -> int:
    """The address of a C-contiguous array's first element, for ctypes (a third of the cost of
    ``a.ctypes.data``, which builds a helper object per call; read-only arrays take that way)."""
    if a.flags.writeable and a.size:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    return a.ctypes.data


def _source(variant: Variant, orders: tuple[int, ...] = ORDERS) -> str:
    import casadi as ca

    layout = Layout(variant.lag)
    guard = lambda x: ca.fmax(x, SINGULAR_EPS**2)  # noqa: E731  (the numeric paths' guard)
    parts = []
    wrappers = []
    for order in orders:
        jet_order = order + variant.extra
        n_d = 3 * (jet_order + 3 - variant.first)
        d = ca.SX.sym("d", n_d)
        y = ca.SX.sym("y", jet_order + 1)
        p = ca.SX.sym("p", variant.n_params)
        veh = _SymbolicVehicle(p, variant)
        vel, acc = path_jets(lambda c: d[c], jet_order, variant.first)
        yaw = Jet.from_derivatives([y[k] for k in range(jet_order + 1)])
        rb = rigid_body(acc, yaw, veh, guard=guard, vel=vel)  # type: ignore[arg-type]
        commands = roots = None
        if variant.lag:
            commands, roots = command_jets(rb.motors, veh.tau, guard=guard)
        outs = []
        for k in range(order - 1):
            fk = math.factorial(k)
            outs += [x.c[k] * fk for x in layout.pack(rb.thrust, rb.motors, rb.cos_roll, commands, roots)]
        name = f"quadopt_rb_{order}"
        f = ca.Function(name, [d, y, p], [ca.vertcat(*outs)])
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False, "prefix": f"{name}_"})
        gen.add(f)
        part = gen.dump()
        # the same statements on four samples at once (bit for bit the one-sample kernel's)
        part += lanes_source(part, "casadi_f0", (n_d, jet_order + 1), layout.width * (order - 1),
                             f"quadopt_eval_lanes_{order}", f"quadopt_eval_{order}",
                             name=f"quadopt_rb_{order}_lanes")
        parts.append(part)
        wrappers.append(f"""
int quadopt_eval_{order}(long n, const double* d, const double* y, const double* p, double* out) {{
  const casadi_real* arg[{max(f.sz_arg(), 3)}];
  casadi_real* res[{max(f.sz_res(), 1)}];
  casadi_int iw[{max(f.sz_iw(), 1)}];
  casadi_real w[{max(f.sz_w(), 1)}];
  for (long i = 0; i < n; ++i) {{
    arg[0] = d + i * {n_d}; arg[1] = y + i * {jet_order + 1}; arg[2] = p;
    res[0] = out + i * {layout.width * (order - 1)};
    if ({name}(arg, res, iw, w, 0)) return 1;
  }}
  return 0;
}}
""")
        wrappers.append(rows_wrapper(order, layout, f, n_d, jet_order + 1))
    # no fused multiply-adds (with -march=native the compiler would fuse): each operation rounded on
    # its own, as numpy rounds it, and the four-sample kernel's lanes the same doubles
    return _NO_CONTRACTION + lanes_header() + "\n".join(parts) + "\n" + "\n".join(wrappers)


def _source_recipe(variant: Variant) -> list[str]:
    """What the evaluator's source is made of: the modules that write its expressions (this one
    and ``_kernel_rows`` hold the C wrappers), CasADi's version, the orders and the variant
    (tracing the graph only to name the cached library cost 40-70 ms per process)."""
    import casadi as ca

    from quadopt.physics import _kernel_params, _kernel_rows, dynamics, jet, vehicle

    parts = [Path(m.__file__).read_text(encoding="utf-8")  # type: ignore[arg-type]
             for m in (dynamics, jet, vehicle, _kernel_rows, _kernel_params)]
    return [*parts, Path(__file__).read_text(encoding="utf-8"), ca.__version__, repr(ORDERS),
            repr(variant)]


def _build(variant: Variant) -> ctypes.CDLL | None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        log.warning("quadopt: no C compiler found (set CC); the checker uses numpy")
        return None
    symbols = [f"quadopt_{kind}_{k}" for k in ORDERS for kind in ("eval", "eval_lanes", "rows")]
    src = cached_source(cache_dir(), "quadopt_rb", _source_recipe(variant), lambda: _source(variant))
    return compiled_library(src, cc, cache_dir(), symbols,
                            lambda lib: _known_answer(lib, variant), flags=native_flags(cc, cache_dir()))


#: A constant acceleration a e1 with no jerk, snap or yaw needs no torque: the thrust is
#: sqrt(a^2 + g^2) and each rotor carries a quarter of it (eqs. 8, 11); with motor lag the rotor
#: forces do not change, so each command term is the force and each root its square root. With
#: rotor drag the known case is a constant velocity V e1 instead (a steady flight against the
#: drag): ``alpha = (d_xy V, 0, g)``, thrust ``|alpha| + (d_z - d_xy) d_xy V^2 / |alpha|``
#: (rigid_body, Notes). The cached evaluator must give this to rounding before it is trusted.
_KNOWN_ACCELERATION = 3.0
_KNOWN_DRAG = (0.2, 0.15)  # d_xy, d_z, 1/s
RTOL_KNOWN_ANSWER = 1e-12


def _known_answer(lib: ctypes.CDLL, variant: Variant) -> bool:
    from quadopt.physics.vehicle import G

    kern = _Kernel(2, variant, lib)
    d = np.zeros((1, kern.n_in))
    d[0, 0] = _KNOWN_ACCELERATION  # the velocity with drag, else the acceleration (+ g e3 inside)
    params = np.zeros(variant.n_params)
    params[:3] = 1.0  # inertia / mass
    params[3:19] = np.array([[0.25, 0.0, -2.94, 15.6], [0.25, 2.94, 0.0, -15.6],
                             [0.25, 0.0, 2.94, 15.6], [0.25, -2.94, 0.0, -15.6]]).ravel()
    if variant.lag:
        params[19] = 0.05  # tau, s
    thrust = np.hypot(_KNOWN_ACCELERATION, G)
    if variant.drag:
        d_xy, d_z = _KNOWN_DRAG
        params[19 + variant.extra:] = [d_xy, d_z, 1e-4, 1e-4, 2e-4]  # no rates: no moment
        norm = np.hypot(d_xy * _KNOWN_ACCELERATION, G)
        thrust = norm + (d_z - d_xy) * d_xy * _KNOWN_ACCELERATION**2 / norm
    out = kern(d, np.zeros((1, kern.n_yaw)), params, parallel=False)[0]
    want = [thrust] + [thrust / 4] * 4
    got = list(out[:5])
    if variant.lag:
        want += [thrust / 4] * 4 + [math.sqrt(thrust / 4)] * 4
        got += list(out[kern.layout.commands]) + list(out[kern.layout.roots])
    known = bool(np.all(np.isfinite(out)) and np.allclose(got, want, rtol=RTOL_KNOWN_ANSWER, atol=0))
    # every order's four-sample kernel computes the one-sample kernel's doubles, bit for bit
    rng = np.random.default_rng(7)
    same = True
    for order in ORDERS:
        k = _Kernel(order, variant, lib)
        n = 2 * LANES + 3
        d = rng.normal(size=(n, k.n_in))
        y = 0.3 * rng.normal(size=(n, k.n_yaw))
        d[1, 2] = -G  # free fall at one sample: the guards' lanes
        d, y = np.ascontiguousarray(d), np.ascontiguousarray(y)
        a, b = np.empty((n, k.n_out)), np.empty((n, k.n_out))
        k._fn(n, address(d), address(y), address(params), address(a))
        k._scalar(n, address(d), address(y), address(params), address(b))
        same = same and np.array_equal(a, b, equal_nan=True)
    return known and same


_LOCK = threading.Lock()
_KERNELS: dict[Variant, dict[int, _Kernel]] = {}


def kernel(order: int, variant: Variant = Variant()) -> _Kernel | None:
    """The compiled evaluator of this margin order and variant, or None when unavailable."""
    if os.environ.get("QUADOPT_BACKEND", "").lower() == "numpy" or order not in ORDERS:
        return None
    if variant not in _KERNELS:
        with _LOCK:
            if variant not in _KERNELS:
                try:
                    lib = _build(variant)
                except (OSError, subprocess.SubprocessError, KernelUnavailable) as e:
                    # said once per variant and process (the result is kept): numpy is slower, not wrong
                    log.warning("quadopt: the compiled evaluator is unavailable (%s); the checker "
                                "uses numpy", e)
                    lib = None
                _KERNELS[variant] = {} if lib is None else {k: _Kernel(k, variant, lib) for k in ORDERS}
    return _KERNELS[variant].get(order)


def variant_of(vehicle) -> Variant:
    return Variant(vehicle.yaw_convention, vehicle.has_lag, vehicle.has_drag)


# -- the interval evaluator: the checker's enclosures over cells, compiled ---------------------------
class _IntervalKernel:
    """``(acc_mid, acc_rad, yaw_mid, yaw_rad, vehicle) -> (lo, hi)`` as
    :func:`quadopt.physics.enclosures.enclose_slacks`, from the same expressions traced with
    :class:`~quadopt.physics.interval.Interval` coefficients over CasADi symbols, for one
    :class:`Variant` (yaw convention, motor lag)."""

    def __init__(self, lib: ctypes.CDLL, n_in: int, n_yaw: int, n_out: int, variant: Variant):
        self.n_in, self.n_yaw, self.n_out, self.variant = n_in, n_yaw, n_out, variant
        self._fn = lib["quadopt_enclose_lanes"]  # four cells per step; the rest one by one
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 4
        self._scalar = lib["quadopt_enclose"]
        self._scalar.restype = ctypes.c_int
        self._scalar.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 4

    def __call__(self, acc_mid, acc_rad, yaw_mid, yaw_rad, vehicle, scalar: bool = False):
        n = acc_mid.shape[0]
        if yaw_mid is None:
            yaw_mid = yaw_rad = np.zeros((n, self.n_yaw))
        d = np.ascontiguousarray(np.hstack([acc_mid, acc_rad]), dtype=float)
        y = np.ascontiguousarray(np.hstack([yaw_mid, yaw_rad]), dtype=float)
        out = np.empty((n, 2 * self.n_out))
        # every array held by a name through the call: a temporary's buffer would be freed once
        # its address is read, and another thread's allocation could reuse it mid-call
        params = interval_params(vehicle, self.variant)
        fn = self._scalar if scalar else self._fn
        if fn(n, d.ctypes.data, y.ctypes.data, params.ctypes.data, out.ctypes.data):
            raise RuntimeError("quadopt: the compiled interval evaluator failed")
        return out[:, :self.n_out].T, out[:, self.n_out:].T


def _interval_source(variant: Variant) -> tuple[str, int, int, int]:
    import casadi as ca

    from quadopt.physics.enclosures import ENCLOSURE_ORDER, slack_enclosure_outputs
    from quadopt.physics.interval import Interval

    k = ENCLOSURE_ORDER + variant.extra
    half, yh = 3 * (k + 3 - variant.first), k + 1  # the path's derivatives first..K+2
    d = ca.SX.sym("d", 2 * half)
    y = ca.SX.sym("y", 2 * yh)
    p = ca.SX.sym("p", _iv_n_params(variant))
    vel, acc = path_jets(lambda c: Interval(d[c], d[half + c]), k, variant.first)
    yaw = Jet.from_derivatives([Interval(y[j], y[yh + j]) for j in range(k + 1)])
    out = slack_enclosure_outputs(acc, yaw, _IntervalVehicle(p, variant), vel)
    f = ca.Function("quadopt_iv", [d, y, p], [ca.vertcat(*[o.lo for o in out], *[o.hi for o in out])],
                    {"cse": True})
    gen = ca.CodeGenerator("quadopt_iv.c", {"with_header": False, "prefix": "quadopt_iv_"})
    gen.add(f)
    n_out = len(out)
    wrapper = f"""
const long quadopt_enclose_shape[3] = {{{half}, {yh}, {len(out)}}};
int quadopt_enclose(long n, const double* d, const double* y, const double* p, double* out) {{
  const casadi_real* arg[{max(f.sz_arg(), 3)}];
  casadi_real* res[{max(f.sz_res(), 1)}];
  casadi_int iw[{max(f.sz_iw(), 1)}];
  casadi_real w[{max(f.sz_w(), 1)}];
  for (long i = 0; i < n; ++i) {{
    arg[0] = d + i * {2 * half}; arg[1] = y + i * {2 * yh}; arg[2] = p;
    res[0] = out + i * {2 * n_out};
    if (quadopt_iv(arg, res, iw, w, 0)) return 1;
  }}
  return 0;
}}
"""
    src = gen.dump() + wrapper
    # the same statements on four cells at once (bit for bit the scalar kernel's doubles)
    src += lanes_header() + lanes_source(src, "casadi_f0", (2 * half, 2 * yh), 2 * n_out,
                                         "quadopt_enclose_lanes", "quadopt_enclose")
    return src, half, yh, n_out


def _interval_key(variant: Variant) -> str:
    """What the interval kernel's source is made of: the modules that write its expressions,
    CasADi's version and the variant (tracing the graph only to name the cached library would
    cost a second)."""
    import casadi as ca

    from quadopt.physics import _kernel_lanes, _kernel_params, dynamics, enclosures, interval, jet

    parts = [Path(m.__file__).read_text() for m in (dynamics, enclosures, interval, jet,  # type: ignore[arg-type]
                                                   _kernel_lanes, _kernel_params)]
    return "\n".join(parts + [Path(__file__).read_text(), ca.__version__, repr(variant)])


#: No fused multiply-adds in the interval kernel: the outward widening of physics/interval.py
#: assumes every operation is rounded on its own (GCC honours the optimize pragma, clang STDC).
_NO_CONTRACTION = ("#pragma STDC FP_CONTRACT OFF\n"
                   "#if defined(__GNUC__) && !defined(__clang__)\n"
                   "#pragma GCC optimize (\"fp-contract=off\")\n"
                   "#endif\n")


def _stem(variant: Variant) -> str:
    """The cache name of a variant's interval kernel (the Euler, lag-free one keeps its old name)."""
    if variant == Variant():
        return "quadopt_iv"
    lag, drag = "_lag" if variant.lag else "", "_drag" if variant.drag else ""
    return f"quadopt_iv_{variant.yaw_convention}{lag}{drag}"


def _interval_source_cached(variant: Variant) -> str:
    """The interval kernel's C source, kept in the cache (keyed by what it is made of), so that a
    process traces the expressions only when they change."""
    return cached_source(cache_dir(), _stem(variant) + "_src", [_interval_key(variant)],
                         lambda: _NO_CONTRACTION + _interval_source(variant)[0])


def _interval_known_answer(lib: ctypes.CDLL, variant: Variant) -> bool:
    """Hover, as points: the thrust is g, cos(roll) 1, each rotor force g/4 (with lag) and every
    slack's third derivative 0, each inside its interval, and the intervals only rounding wide."""
    from quadopt.physics.vehicle import G

    n_in, n_yaw, n_out = (ctypes.c_long * 3).in_dll(lib, "quadopt_enclose_shape")
    kern = _IntervalKernel(lib, n_in, n_yaw, n_out, variant)

    class _Hover:
        inertia, mass, f_min, f_max, tau = np.array([1.0, 1.0, 2.0]), 1.0, 0.1, 6.0, 0.05
        drag_force, drag_moment = (0.3, 0.1), np.array([0.01, 0.01, 0.02])  # no effect at rest
        mixer = np.array([[0.25, 0.0, -2.94, 15.6], [0.25, 2.94, 0.0, -15.6],
                          [0.25, 0.0, 2.94, 15.6], [0.25, -2.94, 0.0, -15.6]])

    lo, hi = kern(np.zeros((1, n_in)), np.zeros((1, n_in)), None, None, _Hover())
    guarded = [G, 1.0] + ([G / 4] * 4 if variant.lag else [])
    want = np.r_[guarded, np.zeros(n_out - len(guarded))]
    hover = bool(np.all(np.isfinite(lo) & np.isfinite(hi)) and np.all(lo[:, 0] <= want)
                 and np.all(want <= hi[:, 0]) and np.all(hi[:, 0] - lo[:, 0] <= 1e-12 * (1 + abs(want))))
    # the four-cell kernel computes the scalar one's doubles, bit for bit (NaN where it gives NaN)
    rng = np.random.default_rng(12)
    n = 2 * LANES + 3
    mid, rad = 0.5 * rng.normal(size=(n, n_in)), 0.01 * rng.random((n, n_in))
    y_mid, y_rad = rng.normal(size=(n, n_yaw)), 0.01 * rng.random((n, n_yaw))
    rad[1] = 1e3  # some cells whose enclosures reach the guards (NaN and inf lanes)
    lanes = kern(mid, rad, y_mid, y_rad, _Hover())
    one = kern(mid, rad, y_mid, y_rad, _Hover(), scalar=True)
    same = all(np.array_equal(a, b, equal_nan=True) for a, b in zip(lanes, one))
    return hover and same


_IV_KERNELS: dict[Variant, _IntervalKernel | None] = {}


def interval_kernel(variant: Variant = Variant()) -> _IntervalKernel | None:
    """The compiled interval evaluator of a variant (yaw convention, motor lag), or None (then
    the checker runs the same in numpy).

    Built and verified through :func:`quadopt.physics._kernel_cache.compiled_library` (checksum and
    a known answer), without fused multiply-adds (see ``_NO_CONTRACTION``).
    """
    if os.environ.get("QUADOPT_BACKEND", "").lower() == "numpy":
        return None
    if variant not in _IV_KERNELS:
        with _LOCK:
            if variant not in _IV_KERNELS:
                kern = None
                cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
                try:
                    if cc is not None:
                        lib = compiled_library(_interval_source_cached(variant), cc, cache_dir(),
                                               ["quadopt_enclose", "quadopt_enclose_lanes",
                                                "quadopt_enclose_shape"],
                                               lambda lib: _interval_known_answer(lib, variant),
                                               stem=_stem(variant), flags=native_flags(cc, cache_dir()))
                        shape = (ctypes.c_long * 3).in_dll(lib, "quadopt_enclose_shape")
                        kern = _IntervalKernel(lib, *shape, variant)
                except (KernelUnavailable, OSError, subprocess.SubprocessError) as e:
                    # said once: when the point evaluator is unavailable too, it has said it already
                    say = log.warning if kernel(2) is not None else log.info
                    say("quadopt: compiled interval evaluator unavailable (%s); the checker encloses "
                        "in numpy", e)
                _IV_KERNELS[variant] = kern
    return _IV_KERNELS[variant]
