"""The proof loop of :func:`quadopt.checking._enclosure.certify`, compiled (``_certify.c``).

A check spends most of its time not in the kernels but in the Python around them: a proof of a
few hundred samples is a hundred small numpy calls per level of refinement. Here the same loop --
the same cells, closing rule, Newton points, ladder of cuts and bisection -- runs in one C call,
which calls the compiled point kernel (:mod:`quadopt.physics._kernel`'s ``quadopt_rows_4``) and
interval kernel (``quadopt_enclose``) through function pointers. No physics is written in the C
file: the rows and their enclosures are the kernels', generated from
:mod:`quadopt.physics.dynamics`; the path and the yaw are the trigonometric series of
:mod:`quadopt.trajectories.fourier`, passed as their derivative matrices.

Used for Fourier primitives with a constant or Fourier yaw and no safety envelope, whenever both
kernels of the vehicle's variant are available; everything else, and ``QUADOPT_PROOF=python``,
takes the numpy loop. The library is built once per machine and verified like the kernels
(:func:`quadopt.physics._kernel_cache.compiled_library`: checksum, symbols, a known answer).
"""

from __future__ import annotations

import ctypes
import logging
import math
import os
import shutil
import subprocess
import threading
from pathlib import Path
from typing import Any

import numpy as np

from quadopt._cache import cache_dir
from quadopt.checking import _enclosure as enc
from quadopt.physics import _kernel
from quadopt.physics._kernel_cache import KernelUnavailable, compiled_library
from quadopt.physics.dynamics import first_path_order, root_limits
from quadopt.physics.signals import _limits, path_order
from quadopt.trajectories.fourier import FourierPrimitive, FourierYaw

log = logging.getLogger("quadopt.physics._kernel")

_SOURCE = Path(__file__).with_name("_certify.c")
#: The margin order of the proof's point evaluations (``_extrema``'s ``evaluate``).
POINT_ORDER = 4

_P = ctypes.POINTER(ctypes.c_double)


class _Grid(ctypes.Structure):
    """``Grid`` of ``_certify.c``: samples allocated by the C side (freed by ``quadopt_free``)."""

    _fields_ = [("n", ctypes.c_long), ("t", _P), ("sig", _P)]


class _Problem(ctypes.Structure):
    """``Problem`` of ``_certify.c``, field for field."""

    _fields_ = [("rows", ctypes.c_void_p), ("enclose", ctypes.c_void_p), ("n_rows", ctypes.c_long),
                ("lag", ctypes.c_long), ("root_min_pos", ctypes.c_long),
                ("nh", ctypes.c_long), ("rates", _P), ("path_m", _P), ("path_cols", ctypes.c_long),
                ("yaw_kind", ctypes.c_long), ("yaw0", ctypes.c_double), ("ynh", ctypes.c_long),
                ("yrates", _P), ("yaw_m", _P), ("yaw_cols", ctypes.c_long),
                ("p_lo", ctypes.c_long), ("p_hi", ctypes.c_long), ("p_yaw", ctypes.c_long),
                ("params", _P), ("limits", _P),
                ("e_lo", ctypes.c_long), ("e_hi", ctypes.c_long), ("e_yaw", ctypes.c_long),
                ("acc_bounds", _P), ("yaw_bounds", _P), ("iparams", _P),
                ("n_guarded", ctypes.c_long), ("n_out", ctypes.c_long),
                ("cert_tol", ctypes.c_double), ("valid_floor", ctypes.c_double),
                ("radius_rtol", ctypes.c_double),
                ("max_levels", ctypes.c_long), ("block", ctypes.c_long), ("max_ladder", ctypes.c_long)]


def _ptr(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(_P)


_LOCK = threading.Lock()
_LIB: list = []  # [CDLL or None], once per process


def _known_answer(lib: ctypes.CDLL) -> bool:
    """The side-to-side motion x = A cos(W t) of the paper's vehicle (eq. 17): the thrust is
    ``sqrt((A W^2 cos(W t))^2 + g^2)``, largest ``sqrt(A^2 W^4 + g^2)`` at t = 0 and smallest g at
    a quarter period. The compiled grid, proof and polish must locate both to CERT_TOL, prove them,
    and close every row (this runs every part of the library: Newton points, cuts, splits)."""
    from quadopt.physics.vehicle import G, as_vehicle
    from quadopt.trajectories.fourier import as_yaw

    vehicle = as_vehicle("fma2011")
    amp, omega = 0.5, 2.0
    path = FourierPrimitive(omega, [0.0, 0.0, 1.0], [[amp, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    yaw = as_yaw(0.0)
    a, b = path.t0, path.t0 + path.period
    how = enc.plan(path, yaw, vehicle, a, b)
    run = Compiled.build(lib, path, yaw, vehicle, how, 12)
    if run is None:
        return False
    t, sig, resolved = run.grid(a, b, 32)
    floors = np.full(12, np.inf)
    floors[10:] = -np.inf  # the monitors: not needed here
    best_v, best_t, lower, proven, eff = run.certify(t, sig, 10_000, floors)
    run.polish(t, sig, range(10), best_v, best_t, eff, a, b)
    want = np.array([vehicle.thrust_max - math.hypot(amp * omega**2, G), G - vehicle.thrust_min])
    tol = enc.CERT_TOL * np.maximum(1.0, np.abs(want))
    return bool(resolved and proven and eff.splits > 0 and eff.newton > 0
                and np.all(np.abs(best_v[:2] - want) <= tol) and np.all(np.abs(lower[:2] - want) <= 2 * tol)
                and np.all(lower[:10] <= best_v[:10]))


def library() -> ctypes.CDLL | None:
    """The compiled proof loop, or None (the numpy loop is used; said once)."""
    if os.environ.get("QUADOPT_BACKEND", "").lower() == "numpy" or \
            os.environ.get("QUADOPT_PROOF", "").lower() == "python":
        return None
    if not _LIB:
        with _LOCK:
            if not _LIB:
                lib = None
                cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
                if cc is not None and _kernel.kernel(POINT_ORDER) is not None:
                    try:
                        lib = compiled_library(_SOURCE.read_text(encoding="utf-8"), cc, cache_dir(),
                                               ["quadopt_certify"], _known_answer, stem="quadopt_certify")
                    except (KernelUnavailable, OSError, subprocess.SubprocessError) as e:
                        log.warning("quadopt: the compiled proof loop is unavailable (%s); the checker "
                                    "proves in numpy", e)
                _LIB.append(lib)
    return _LIB[0]


def _setup(lib: ctypes.CDLL) -> tuple:
    fn = lib.quadopt_certify
    fn.restype = ctypes.c_long
    fn.argtypes = [ctypes.POINTER(_Problem), ctypes.c_long, _P, _P, ctypes.c_long, _P, _P, _P, _P,
                   ctypes.POINTER(ctypes.c_long)]
    pol = lib.quadopt_polish
    pol.restype = ctypes.c_long
    pol.argtypes = [ctypes.POINTER(_Problem), ctypes.c_long, _P, _P, ctypes.c_long,
                    ctypes.POINTER(ctypes.c_long), _P, _P, ctypes.c_double, ctypes.c_double,
                    ctypes.c_long, ctypes.c_double, ctypes.c_long]
    grid = lib.quadopt_grid
    grid.restype = ctypes.c_long
    grid.argtypes = [ctypes.POINTER(_Problem), ctypes.c_long, _P, ctypes.c_long, ctypes.c_long,
                     ctypes.c_long, ctypes.c_double, ctypes.c_double, ctypes.POINTER(_Grid)]
    free = lib.quadopt_free
    free.restype = None
    free.argtypes = [ctypes.POINTER(_Grid)]
    return fn, pol, grid, free


def _fourier(piece: Any, yaw: Any) -> bool:
    """A Fourier primitive with a constant or Fourier yaw: what the C loop sums itself."""
    return isinstance(piece, FourierPrimitive) and (yaw.constant is not None or isinstance(yaw, FourierYaw))


def supported(piece: Any, yaw: Any, how: enc.Plan) -> bool:
    """Whether the compiled loop serves this piece: a Fourier primitive, a constant or Fourier
    yaw, no envelope."""
    return _fourier(piece, yaw) and how.envelope is None


def prepare(piece: Any, yaw: Any, vehicle: Any, how: enc.Plan, rows: int) -> "Compiled | None":
    """The compiled proof of one piece (:class:`Compiled`), or None when the compiled loop does not
    serve it (then the caller runs the numpy loop)."""
    if not supported(piece, yaw, how):
        return None
    lib = library()
    if lib is None:
        return None
    return Compiled.build(lib, piece, yaw, vehicle, how, rows)


def serves(piece: Any, yaw: Any, vehicle: Any) -> bool:
    """Whether :func:`quadopt.check` of this piece (no envelope) runs compiled from its grid on:
    then nothing is gained by evaluating its grid in a batch (``check_many``)."""
    if not _fourier(piece, yaw) or library() is None:
        return False
    variant = _kernel.variant_of(vehicle)
    return _kernel.kernel(POINT_ORDER, variant) is not None and _kernel.interval_kernel(variant) is not None


def _check_status(status: int) -> int:
    if status == -1:
        raise MemoryError("quadopt: the compiled proof loop ran out of memory")
    if status < 0:
        raise RuntimeError("quadopt: the compiled proof loop failed (a kernel returned an error)")
    return status


class Compiled:
    """One piece's compiled proof: the ``Problem`` and every array its addresses point to (held
    here for as long as the struct is used)."""

    def __init__(self, lib, prob, keep, rows):
        self._certify, self._polish, self._grid, self._free = _setup(lib)
        self.prob, self._keep, self.rows = prob, keep, rows

    @classmethod
    def build(cls, lib, piece, yaw, vehicle, how, rows) -> "Compiled | None":
        variant = _kernel.variant_of(vehicle)
        point = _kernel.kernel(POINT_ORDER, variant)
        interval = _kernel.interval_kernel(variant)
        k, low = how.order, how.low
        first = first_path_order(vehicle)
        jet = path_order(vehicle, POINT_ORDER)
        n_guarded = 6 if variant.lag else 2
        if (point is None or interval is None or rows != point.n_rows or low != first
                or interval.n_out != n_guarded + rows
                or interval.n_in != 3 * (k + 3 - low) or interval.n_yaw != k + 1
                or point.n_in != 3 * (jet + 3 - first)):
            return None
        top = max(jet + 2, k + 3)
        path_m = np.ascontiguousarray(piece._derivative_matrix(top), dtype=float)
        rates = np.ascontiguousarray(piece._harmonic_rates(), dtype=float)
        acc_bounds = np.ascontiguousarray(how.bounds[0], dtype=float)
        yaw_bounds = None if how.bounds[1] is None else np.ascontiguousarray(how.bounds[1], dtype=float)
        if yaw.constant is not None:
            kind, yaw0, yrates, yaw_m = (0 if yaw.constant == 0.0 else 1), float(yaw.constant), None, None
            ynh, ycols = 0, 0
            if kind == 0 and yaw_bounds is not None:
                return None
        else:
            kind, yaw0 = 2, float(yaw.a0)
            yrates = np.ascontiguousarray(yaw.omega * np.arange(1, yaw.a.size + 1), dtype=float)
            yaw_m = np.ascontiguousarray(yaw.series_matrix(k + 1), dtype=float)
            ynh, ycols = yaw.a.size, k + 2
        params = np.ascontiguousarray(_kernel.vehicle_params(vehicle), dtype=float)
        limits = np.ascontiguousarray(_limits(vehicle), dtype=float)
        iparams = _kernel.interval_params(vehicle, variant)
        keep = (path_m, rates, acc_bounds, yaw_bounds, yrates, yaw_m, params, limits, iparams)
        prob = _Problem(
            rows=ctypes.cast(point._rows, ctypes.c_void_p).value,
            enclose=ctypes.cast(interval._fn, ctypes.c_void_p).value,
            n_rows=rows, lag=int(variant.lag),
            root_min_pos=int(variant.lag and root_limits(vehicle)[0] > 0),
            nh=rates.size, rates=_ptr(rates), path_m=_ptr(path_m), path_cols=path_m.shape[1],
            yaw_kind=kind, yaw0=yaw0, ynh=ynh, yrates=_ptr(yrates), yaw_m=_ptr(yaw_m), yaw_cols=ycols,
            p_lo=first, p_hi=jet + 2, p_yaw=jet, params=_ptr(params), limits=_ptr(limits),
            e_lo=low, e_hi=k + 2, e_yaw=k, acc_bounds=_ptr(acc_bounds), yaw_bounds=_ptr(yaw_bounds),
            iparams=_ptr(iparams), n_guarded=n_guarded, n_out=interval.n_out,
            cert_tol=enc.CERT_TOL, valid_floor=enc.VALID_FLOOR, radius_rtol=enc.RADIUS_RTOL,
            max_levels=enc.MAX_LEVELS, block=enc.BLOCK, max_ladder=enc.MAX_LADDER)
        return cls(lib, prob, keep, rows)

    def grid(self, t0: float, t1: float, cells: int) -> tuple[np.ndarray, list, bool]:
        """As :func:`quadopt.checking._grid._adaptive_grid` with the checker's rows: the sample
        times, their rows and two derivatives [(R, n)] * 3, and whether the grid resolved."""
        from quadopt.checking import _grid as g
        from quadopt.limits import get_limits

        max_samples = get_limits().check_samples
        cells = min(cells, max_samples // 2)
        t, times = g.grid_times(t0, t1, cells, max_samples)
        t = np.ascontiguousarray(t, dtype=float)
        out = _Grid()
        status = _check_status(self._grid(ctypes.byref(self.prob), t.size, _ptr(t),
                                          int(times.size > t.size), max_samples, g.MAX_SPLITS,
                                          g.HERMITE_ATOL, g.HERMITE_RTOL, ctypes.byref(out)))
        try:
            n = out.n
            times = np.ctypeslib.as_array(out.t, shape=(n,)).copy()
            sig = np.ctypeslib.as_array(out.sig, shape=(3, self.rows, n)).copy()
        finally:
            self._free(ctypes.byref(out))
        return times, list(sig), bool(status == 1)

    def certify(self, t: np.ndarray, sig: list, budget: int, floors: np.ndarray):
        """As :func:`quadopt.checking._enclosure.certify`: best_v, best_t, lower, resolved, effort."""
        rows = self.rows
        t = np.ascontiguousarray(t, dtype=float)
        s = np.ascontiguousarray(np.stack([x[:rows] for x in sig[:3]]), dtype=float)
        fl = np.ascontiguousarray(np.broadcast_to(np.asarray(floors, float)[:rows], (rows,)), dtype=float)
        idx = np.argmin(s[0], axis=1)
        best_v = np.ascontiguousarray(s[0][np.arange(rows), idx], dtype=float)
        best_t = np.ascontiguousarray(t[idx], dtype=float)
        lower = np.empty(rows)
        effort = (ctypes.c_long * 5)()
        status = _check_status(self._certify(ctypes.byref(self.prob), t.size, _ptr(t), _ptr(s),
                                             int(budget), _ptr(fl), _ptr(best_v), _ptr(best_t),
                                             _ptr(lower), effort))
        eff = enc.Effort(samples=effort[0], cells=effort[1], newton=effort[2], splits=effort[3],
                         enclosures=effort[4])
        return best_v, best_t, lower, bool(status == 1), eff

    def polish(self, t: np.ndarray, sig: list, rows: Any, best_v: np.ndarray, best_t: np.ndarray,
               effort: Any, t0: float, t1: float) -> None:
        """As :func:`quadopt.checking._newton.polish_rows` (best_v, best_t lowered in place)."""
        from quadopt.checking._newton import NEWTON_ITERATIONS, NEWTON_TOL, START_STEPS

        t = np.ascontiguousarray(t, dtype=float)
        s = np.ascontiguousarray(np.stack([x[:self.rows] for x in sig[:3]]), dtype=float)
        which = np.ascontiguousarray(np.asarray(list(rows), dtype=np.dtype(ctypes.c_long)))
        bv = np.ascontiguousarray(best_v[:self.rows], dtype=float)
        bt = np.ascontiguousarray(best_t[:self.rows], dtype=float)
        n = _check_status(self._polish(ctypes.byref(self.prob), t.size, _ptr(t), _ptr(s), which.size,
                                       which.ctypes.data_as(ctypes.POINTER(ctypes.c_long)), _ptr(bv),
                                       _ptr(bt), float(t0), float(t1), NEWTON_ITERATIONS, NEWTON_TOL,
                                       START_STEPS))
        best_v[:self.rows], best_t[:self.rows] = bv, bt
        effort.newton += n
