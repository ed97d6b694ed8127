"""Motion primitives: truncated Fourier series of the position, eq. (2) of the paper.

A trajectory, for quadopt, is anything that gives the position and its time derivatives of any
order over a finite interval (the :class:`~quadopt.trajectories.Trajectory` protocol).
:class:`FourierPrimitive` is the paper's primitive; :mod:`quadopt.trajectories.piecewise` adds
polynomial pieces and sequences of pieces.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from quadopt._validate import finite_array, finite_float, finite_range
from quadopt.errors import InvalidInput
from quadopt.trajectories.protocols import (
    BOUND_RTOL,
    RESOLUTION_ULPS,
    TrajectoryBase,
    YawBase,
    is_yaw,
    resolvable,
)

#: Samples per shortest time scale that a plain dense evaluation of a path uses (plots, exports).
SAMPLES_PER_FEATURE = 64
#: Fundamental frequencies a primitive may have, rad/s: periods from 6.3 microseconds to 73 days.
#: Beyond them the period, or the powers omega^r of the derivatives, over- or underflow in double
#: precision long before anything physical is reached (omega = 1e-320 has an infinite period).
OMEGA_RANGE = (1e-6, 1e6)
#: Largest coefficient magnitude of a primitive, m: 1000 km, far beyond any flying room.
COEFFICIENT_MAX = 1e6
#: Largest yaw coefficient, rad: beyond 2^53 rad (9e15) the cosine and sine of the yaw, which set
#: the attitude (eq. 3), carry no correct digit in double precision.
YAW_COEFFICIENT_MAX = 1e15
#: Orders 0..FLAT_ORDERS of the position come from one matrix product in ``derivatives_flat``
#: (the checker's enclosures read orders 2..8).
FLAT_ORDERS = 8
def _omega(field: str, value: Any) -> float:
    lo, hi = OMEGA_RANGE
    return finite_range(field, value, lo, hi, "rad/s (periods from 6.3 us to 73 days)")


def _coefficients(field: str, coef: np.ndarray, largest: float = COEFFICIENT_MAX) -> None:
    """Refuse coefficients beyond COEFFICIENT_MAX. With omega <= OMEGA_RANGE[1] the r-th derivative
    of harmonic k is then at most 1e6 (1e6 k)^r, finite in double precision for every derivative
    the checker takes (r <= 6) and any N that fits in memory (1e300 needs k > 1e40)."""
    if coef.size and np.max(np.abs(coef)) > largest:
        raise InvalidInput(field, coef, f"coefficients of magnitude <= {largest:g}")


def fourier_basis(phase: Any, n_harmonics: int, order: int) -> np.ndarray:
    """d^order/dphase^order of [cos(k phase), sin(k phase)], k = 1..n_harmonics.

    Returns an array (T, 2N): columns 0..N-1 the cosines, N..2N-1 the sines. With
    ``phase = omega t`` the time derivative is ``omega**order`` times this, so the same numeric
    basis serves a fixed and a symbolic (optimised) omega: eq. (2) is linear in the coefficients.
    """
    phase = np.atleast_1d(np.asarray(phase, dtype=float))
    k = np.arange(1, n_harmonics + 1, dtype=float)
    arg = np.outer(phase, k) + order * (math.pi / 2)  # d^r cos(x) = cos(x + r pi/2)
    gain = k**order
    return np.hstack([gain * np.cos(arg), gain * np.sin(arg)])


def fourier_derivative_bound(omega: float, amplitude: np.ndarray, order: int, constant: Any = 0.0):
    """``sum_k (k omega)^order amplitude_k`` over rows k = 1..N (plus ``constant`` at order 0),
    rounded up: the bound of the order-th derivative of a Fourier series with these amplitudes."""
    wk = omega * np.arange(1, amplitude.shape[0] + 1, dtype=float)
    wk = wk.reshape((-1,) + (1,) * (amplitude.ndim - 1))
    total = np.sum(wk**order * amplitude, axis=0) + (constant if order == 0 else 0.0)
    return total * (1.0 + BOUND_RTOL)


def series_blocks(omega: float, a: np.ndarray, b: np.ndarray, lo: int, hi: int) -> list[np.ndarray]:
    """(2N, d) matrices M_r, r = lo..hi, of a series with cosine and sine coefficients a, b (N, d):
    ``[cos(k W t) | sin(k W t)] @ M_r`` is its r-th derivative at t.

    d^r/dt^r cos(x) = cos(x + r pi/2), so order r maps (a, b) to (a, b), (b, -a), (-a, -b),
    (-b, a) for r = 0, 1, 2, 3 (mod 4), each scaled by (k W)^r.
    """
    wk = (omega * np.arange(1, a.shape[0] + 1))[:, None]
    blocks = []
    for r in range(lo, hi + 1):
        ar, br = a * wk**r, b * wk**r
        top, bottom = [(ar, br), (br, -ar), (-ar, -br), (-br, ar)][r % 4]
        blocks.append(np.vstack([top, bottom]))
    return blocks


@dataclasses.dataclass(frozen=True, eq=False)
class FourierPrimitive(TrajectoryBase):
    """A periodic motion primitive, eq. (2): ``s(t) = a0 + sum_k a_k cos(k W t) + b_k sin(k W t)``.

    Parameters
    ----------
    omega : float
        Fundamental angular frequency W, rad/s, > 0. The period is ``T = 2 pi / W``.
    a0 : (3,) array, m
        Centre of the motion.
    a, b : (N, 3) arrays, m
        Cosine and sine coefficients of harmonics 1..N (row k-1 is harmonic k). N = 0 is hover.
    t0 : float, s
        Start of the interval.
    duration : float, s, optional
        Length of the interval; one period when omitted.
    """

    omega: float
    a0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    t0: float = 0.0
    duration: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "omega", _omega("FourierPrimitive.omega", self.omega))
        set_(self, "a0", finite_array("FourierPrimitive.a0", self.a0, (3,)))
        if np.max(np.abs(self.a0)) > COEFFICIENT_MAX:
            raise InvalidInput("FourierPrimitive.a0", self.a0, f"|a0| <= {COEFFICIENT_MAX:g} m")
        set_(self, "a", finite_array("FourierPrimitive.a", self.a, (None, 3)))
        set_(self, "b", finite_array("FourierPrimitive.b", self.b, (None, 3)))
        if self.a.shape != self.b.shape:
            raise InvalidInput("FourierPrimitive.b", self.b,
                               f"the same shape as a {self.a.shape}, got {self.b.shape}")
        _coefficients("FourierPrimitive.a", self.a)
        _coefficients("FourierPrimitive.b", self.b)
        set_(self, "t0", finite_float("FourierPrimitive.t0", self.t0))
        if self.duration is None:
            set_(self, "duration", self.period)
        else:
            set_(self, "duration", finite_float("FourierPrimitive.duration", self.duration,
                                                positive=True))
        if not resolvable(self.t0, self.duration):  # nothing checked must never pass as feasible
            field = "t0" if abs(self.t0) >= self.duration else "duration"
            raise InvalidInput(f"FourierPrimitive.{field}", getattr(self, field),
                               f"an interval floating point resolves: t0 = {self.t0:.6g} s and duration "
                               f"= {self.duration:.3g} s leave fewer than {RESOLUTION_ULPS} doubles "
                               f"between t0 and t0 + duration")

    # -- the parameters a choreographer reads -------------------------------------------------
    @property
    def n_harmonics(self) -> int:
        """N, the number of harmonics."""
        return int(self.a.shape[0])

    @property
    def period(self) -> float:
        """T = 2 pi / omega, s."""
        return 2.0 * math.pi / self.omega

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def time_scale(self) -> float:
        """Period of the highest harmonic that is present, s."""
        scale = self.__dict__.get("_time_scale")  # the primitive is frozen: computed once
        if scale is None:
            active = np.flatnonzero(np.any(self.a != 0, axis=1) | np.any(self.b != 0, axis=1))
            top = int(active[-1]) + 1 if active.size else 1
            scale = self.__dict__["_time_scale"] = self.period / top
        return scale

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return ()

    # -- evaluation -----------------------------------------------------------------------------
    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Exact derivatives 0..max_order of the position at times ``t``.

        Returns an array of shape (max_order + 1, T, 3) in m, m/s, m/s^2, ...
        """
        flat = self.derivatives_flat(t, 0, max_order)  # (T, 3 (K+1))
        return flat.reshape(flat.shape[0], max_order + 1, 3).transpose(1, 0, 2)

    def derivatives_flat(self, t: Any, lo: int, hi: int) -> np.ndarray:
        """Derivatives of orders lo..hi side by side: (T, 3 (hi - lo + 1)) array, one matrix product.

        Column ``3 (r - lo) + i`` is the r-th derivative of coordinate i; this is the layout the
        compiled evaluator reads, so no copy is needed on the hot path.
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        if self.n_harmonics == 0:
            out = np.zeros((t.size, 3 * (hi - lo + 1)))
        else:
            arg = t[:, None] * self._harmonic_rates()
            basis = np.concatenate((np.cos(arg), np.sin(arg)), axis=1)
            # one product with every order up to FLAT_ORDERS (a fixed width): the same numbers
            # whatever lo and hi (BLAS rounds a column differently in products of other shapes)
            out = (basis @ self._derivative_matrix(hi))[:, 3 * lo:3 * (hi + 1)]
        if lo == 0:
            out[:, :3] += self.a0
        return out

    def _harmonic_rates(self) -> np.ndarray:
        """(N,) k W, rad/s (cached: the primitive is frozen)."""
        rates = self.__dict__.get("_rates")
        if rates is None:
            rates = self.omega * np.arange(1, self.n_harmonics + 1)
            self.__dict__["_rates"] = rates
        return rates

    def _derivative_matrix(self, hi: int) -> np.ndarray:
        """(2N, 3 (R + 1)) the blocks of orders 0..R side by side, R = max(hi, FLAT_ORDERS)."""
        top = max(hi, FLAT_ORDERS)
        cache = self.__dict__.setdefault("_flat", {})  # the primitive is frozen: safe to keep
        if top not in cache:
            cache[top] = np.hstack(self._derivative_blocks(0, top))
        return cache[top]

    def _derivative_blocks(self, lo: int, hi: int) -> list[np.ndarray]:
        """(2N, 3) matrices M_r, r = lo..hi, with ``[cos(k W t) | sin(k W t)] @ M_r`` = r-th derivative.

        d^r/dt^r cos(x) = cos(x + r pi/2), so order r maps (a, b) to (a, b), (b, -a), (-a, -b),
        (-b, a) for r = 0, 1, 2, 3 (mod 4), each scaled by (k W)^r.
        """
        return series_blocks(self.omega, self.a, self.b, lo, hi)

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> np.ndarray:
        """A bound of ``|x^(order)(t)|`` valid at every time, per coordinate: (3,) array, m/s^order.

        ``sum_k (k W)^order sqrt(a_k^2 + b_k^2)`` (plus ``|a0|`` for order 0), since each harmonic is
        ``sqrt(a_k^2 + b_k^2) cos(k W t - phi_k)``; the window ``[t0, t1]`` is not needed. The
        checker's enclosures over a cell rest on it (:mod:`quadopt.checking._enclosure`).
        """
        cache = self.__dict__.setdefault("_bounds", {})  # the primitive is frozen: safe to keep
        if order not in cache:
            bound = fourier_derivative_bound(self.omega, np.hypot(self.a, self.b), order, np.abs(self.a0))
            bound.setflags(write=False)  # shared by every caller
            cache[order] = bound
        return cache[order]

    def derivative(self, t: Any, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative of the position: (T, 3) for array t, (3,) for scalar t."""
        if int(order) != order or order < 0:
            raise InvalidInput("order", order, "an integer >= 0")
        scalar = np.ndim(t) == 0
        d = self.derivatives(t, int(order))[int(order)]
        return d[0] if scalar else d

    def position(self, t: Any) -> np.ndarray:
        return self.derivative(t, 0)

    # -- shaping ----------------------------------------------------------------------------------
    def scaled(self, amplitude: float) -> "FourierPrimitive":
        """"amplitude times shape": every oscillating coefficient times ``amplitude``, a0 kept."""
        amplitude = finite_float("amplitude", amplitude)
        return dataclasses.replace(self, a=self.a * amplitude, b=self.b * amplitude)

    def with_omega(self, omega: float, *, keep_periods: bool = True) -> "FourierPrimitive":
        """The same shape at another tempo; the duration keeps its number of periods."""
        omega = _omega("omega", omega)
        duration = self.duration * self.omega / omega if keep_periods else self.duration
        return dataclasses.replace(self, omega=omega, duration=duration)

    def with_interval(self, t0: float, duration: float) -> "FourierPrimitive":
        return dataclasses.replace(self, t0=t0, duration=duration)

    def __repr__(self) -> str:
        return (f"FourierPrimitive(omega={self.omega:g}, N={self.n_harmonics}, "
                f"a0={self.a0.tolist()}, t0={self.t0:g}, duration={self.duration:g})")


# -- yaw: the fourth flat output --------------------------------------------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class FourierYaw(YawBase):
    """A scalar Fourier series of the Euler yaw angle alpha (rad):
    ``alpha(t) = a0 + sum_k a_k cos(k W t) + b_k sin(k W t)``."""

    omega: float
    a0: float = 0.0
    a: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    b: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "omega", _omega("FourierYaw.omega", self.omega))
        set_(self, "a0", finite_range("FourierYaw.a0", self.a0, -YAW_COEFFICIENT_MAX,
                                      YAW_COEFFICIENT_MAX, "rad"))
        set_(self, "a", finite_array("FourierYaw.a", self.a, (None,)))
        set_(self, "b", finite_array("FourierYaw.b", self.b, (None,)))
        if self.a.shape != self.b.shape:
            raise InvalidInput("FourierYaw.b", self.b, f"the same length as a ({self.a.size})")
        _coefficients("FourierYaw.a", self.a, YAW_COEFFICIENT_MAX)
        _coefficients("FourierYaw.b", self.b, YAW_COEFFICIENT_MAX)

    @property
    def time_scale(self) -> float:
        """Shortest time over which the attitude changes character, s: the period of the highest
        harmonic, or 2 pi over the largest yaw rate ``omega sum_k k (|a_k| + |b_k|)`` when the
        yaw winds faster than that (the attitude depends on sin and cos of the yaw)."""
        n = max(1, self.a.size)
        k = np.arange(1, self.a.size + 1)
        rate = self.omega * float(np.sum(k * (np.abs(self.a) + np.abs(self.b))))
        scale = 2 * math.pi / self.omega / n
        return min(scale, 2 * math.pi / rate) if rate > 0 else scale

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> float:
        """A bound of ``|alpha^(order)(t)|`` at every time, rad/s^order (as for a primitive)."""
        cache = self.__dict__.setdefault("_bounds", {})  # the yaw is frozen: safe to keep
        if order not in cache:
            cache[order] = float(fourier_derivative_bound(self.omega, np.hypot(self.a, self.b), order,
                                                          abs(self.a0)))
        return cache[order]

    def series_matrix(self, hi: int) -> np.ndarray:
        """(2N, hi + 1): ``[cos(k W t) | sin(k W t)] @`` it gives the derivatives 0..hi of the
        oscillating part (a0 not included), as :func:`series_blocks`."""
        return np.hstack(series_blocks(self.omega, self.a[:, None], self.b[:, None], 0, hi))

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        """Yaw and its derivatives 0..max_order at ``t``: array (max_order + 1, T), rad, rad/s, ..."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((max_order + 1, t.size))
        out[0] = self.a0
        if self.a.size:
            coef = np.concatenate([self.a, self.b])
            for r in range(max_order + 1):
                out[r] += self.omega**r * (fourier_basis(self.omega * t, self.a.size, r) @ coef)
        return out


@dataclasses.dataclass(frozen=True)
class ConstantYaw(YawBase):
    """A constant Euler yaw angle alpha, rad (the paper's choice is alpha = 0)."""

    value: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", finite_float("yaw", self.value))

    @property
    def time_scale(self) -> float:
        return math.inf

    @property
    def constant(self) -> float:
        """The angle, rad (the :class:`~quadopt.trajectories.Yaw` contract)."""
        return self.value

    def derivative_bound(self, order: int, t0: float | None = None, t1: float | None = None) -> float:
        """``|alpha|`` for order 0, else 0 (rad/s^order)."""
        return abs(self.value) if order == 0 else 0.0

    def derivatives(self, t: Any, max_order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((max_order + 1, t.size))
        out[0] = self.value
        return out


def as_yaw(yaw: Any) -> "FourierYaw | ConstantYaw":
    """Accept a number (constant Euler yaw, rad), a :class:`FourierYaw` or a :class:`ConstantYaw`."""
    if isinstance(yaw, (FourierYaw, ConstantYaw)):
        return yaw
    if type(yaw) in (float, int):  # the common case, without a protocol test that fails slowly
        return ConstantYaw(finite_float("yaw", yaw))
    if is_yaw(yaw):
        return yaw
    return ConstantYaw(finite_float("yaw", yaw))
