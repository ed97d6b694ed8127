"""Certified minimum separation between every pair of drones over a whole show.

A sampled distance check can pass two drones whose paths cross between samples. Here the scaled
separation of a pair i, j,

    e(t) = W (p_i(t) - p_j(t)),   W = diag(1 / r_x, 1 / r_y, 1 / r_z),

is kept at ``||e|| >= 1`` everywhere: with equal radii r it is a minimum distance r; with the radii
(0.12, 0.12, 0.3) m it is Crazyswarm's downwash ellipsoid (crazyflie-firmware
``collision_avoidance.h``, ``ellipsoidRadii``; Hoenig et al., "Trajectory Planning for Quadrotor
Swarms", IEEE T-RO 2018: robots i and j collide when ``||E^-1 (p_i - p_j)|| < 1``).

The certificate is a grid and refine, like the checker's, with a rigorous bound on every cell.
On a cell of half width h around its midpoint m, Taylor's theorem gives

    ||e(m + u)|| >= min_{|u| <= h} ||e(m) + u e'(m)|| - h^2 / 2 * max_cell ||e''||,

the first term the distance from the origin to a segment (closed form), the second bounded from
the pair's accelerations at m and a bound on each drone's jerk over its piece (closed form for a
Fourier series and for a polynomial). Cells whose bound falls below the limit (or below the best
value seen, while the closest approach is being located) are split; a crossing between samples
is therefore never missed. A screen first drops every pair whose two boxes (rigorous, per time
window) are farther apart than the limit and than the closest approach seen, so that a crew of a
hundred costs a few pairs per window, not all of them. The closest approach is then polished by
Newton's method on the smooth squared separation.

Rounding: every floating-point step of a lower bound is rounded outward, so "the separation is at
least d" is proven, not just computed. The states at a cell's centre carry an error bound from how
they were evaluated (:func:`value_errors`: Horner's rule in local time for a polynomial, the
library's sin and cos within ``TRIG_ABS`` and the argument's rounding for a Fourier series; Higham,
*Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM 2002, eqs. 3.2 and 5.3); the
segment distance is lowered by the error of its own evaluation and of its minimiser; every radius,
remainder and derivative bound is rounded up (:func:`_up`: ``(1 + 4 k u)`` after k roundings of
unit roundoff u = 2^-53, which exceeds their compound error ``(1 + u)^k - 1``), and the last
subtraction is rounded down by one ulp (``np.nextafter``). A cell's half width is the larger
distance from the centre where its states were taken to its ends, rounded up; the grid keeps every
join of every track, so no cell straddles one.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.shows._separation_bounds import TINY, U, _norm_up, _up, derivative_bound, value_errors

__all__ = ["Track", "PairApproach", "SeparationReport", "certify_separation", "derivative_bound",
           "DOWNWASH_RADII"]

#: Crazyswarm's collision ellipsoid, m (crazyflie-firmware ``collision_avoidance.h``
#: ``ellipsoidRadii``; Hoenig et al., IEEE T-RO 2018): taller than wide because of the downwash.
DOWNWASH_RADII = (0.12, 0.12, 0.3)
#: Grid cells per shortest time scale of any drone's path before refinement.
CELLS_PER_FEATURE = 8
#: Cells per screening window: one box per drone per window.
WINDOW_CELLS = 16
#: The closest approach is located to this, in units of the scaled separation (1 = touching):
#: for the downwash ellipsoid about 1e-9 m.
LOCATE_TOL = 1e-8
#: Halvings of a cell at most; a cell still undecided then is reported as not certified.
MAX_DEPTH = 40
#: Newton iterations on the squared separation at the closest approach.
NEWTON_ITERATIONS = 12
#: The error of evaluating the segment distance ``||e + u de||`` and its minimiser u, relative to
#: ``|e| + h |de|``: two dot products, a division, ``e + u de`` and a norm, each a few roundings
#: (the minimiser's error moves the value by at most ``|de| |du| <= gamma_8 |e|``).
SEGMENT_RTOL = 32 * U


@dataclasses.dataclass(frozen=True, eq=False)
class Track:
    """One drone's position over the fleet's time span: its pieces, held still outside them.

    Parameters
    ----------
    name : str
    pieces : sequence of smooth pieces
        Back to back in global time (``t0``, ``duration``, ``derivatives``), e.g. the pieces of a
        :class:`~quadopt.shows.PiecewiseTrajectory`.

    Notes
    -----
    Before its first piece the drone is taken to wait at its first point, after its last at its
    last point (on the floor, or hovering): the fleet's span is the union of every drone's.
    """

    name: str
    pieces: tuple[Any, ...]

    def __post_init__(self) -> None:
        pieces = tuple(self.pieces)
        if not pieces:
            raise InvalidInput(f"Track({self.name!r}).pieces", pieces, "at least one piece")
        object.__setattr__(self, "pieces", pieces)
        starts = np.array([float(p.t0) for p in pieces])
        object.__setattr__(self, "_starts", starts)
        object.__setattr__(self, "_jerk", np.array([derivative_bound(p, 3) for p in pieces]))
        object.__setattr__(self, "_errors", np.array([value_errors(p) for p in pieces]))
        first = pieces[0].derivatives(np.array([starts[0]]), 0)[0, 0]
        last_p = pieces[-1]
        last = last_p.derivatives(np.array([float(last_p.t0 + last_p.duration)]), 0)[0, 0]
        object.__setattr__(self, "_ends", (first, last))

    @property
    def t0(self) -> float:
        return float(self._starts[0])  # type: ignore[attr-defined]

    @property
    def t_end(self) -> float:
        p = self.pieces[-1]
        return float(p.t0 + p.duration)

    @property
    def joins(self) -> np.ndarray:
        """Start and end times of every piece, s (the grid never straddles one)."""
        return np.append(self._starts, self.t_end)  # type: ignore[attr-defined]

    @property
    def time_scale(self) -> float:
        return min(float(p.time_scale) for p in self.pieces)

    def _index(self, t: np.ndarray) -> np.ndarray:
        """Piece index of each time (-1 before the first, len after the last)."""
        idx = np.searchsorted(self._starts, t, side="right") - 1  # type: ignore[attr-defined]
        idx[t > self.t_end] = len(self.pieces)
        return idx

    def state(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """Position, velocity, acceleration (T, 3 each; m, m/s, m/s^2), a jerk bound (T,) over the
        piece that holds each time (0 where the drone waits), and a bound on the floating-point
        error of each of the three (3, T, 3; :func:`value_errors`)."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((3, t.size, 3))
        err = np.zeros((3, t.size, 3))
        jerk = np.zeros(t.size)
        idx = self._index(t)
        first, last = self._ends  # type: ignore[attr-defined]
        errors = self._errors  # type: ignore[attr-defined]
        out[0, idx < 0], err[0, idx < 0] = first, errors[0, 0]  # waiting: the end points held
        out[0, idx >= len(self.pieces)], err[0, idx >= len(self.pieces)] = last, errors[-1, 0]
        for i in np.unique(idx):
            if 0 <= i < len(self.pieces):
                sel = idx == i
                out[:, sel] = self.pieces[i].derivatives(t[sel], 2)
                jerk[sel] = self._jerk[i]  # type: ignore[attr-defined]
                err[:, sel] = errors[i][:, None, :]
        return out[0], out[1], out[2], jerk, err


# -- the report ------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PairApproach:
    """The closest approach of one pair of drones.

    Attributes
    ----------
    i, j : int
        Drone indices, i < j.
    names : (str, str)
    time : float
        When, s.
    distance : float
        Their distance then, m.
    clearance : float
        The scaled separation ``||W (p_i - p_j)||`` then: 1 touches the ellipsoid (sphere), below 1
        is inside it.
    margin : float
        How far the pair could still close along the line between them before touching, m:
        ``distance (1 - 1 / clearance)``; negative when inside (for a sphere of radius r,
        ``distance - r``).
    """

    i: int
    j: int
    names: tuple[str, str]
    time: float
    distance: float
    clearance: float
    margin: float

    @property
    def ok(self) -> bool:
        return self.clearance >= 1.0

    def describe(self) -> str:
        a, b = self.names
        if self.ok:
            return (f"{a} and {b} closest at t = {self.time:.3f} s: {self.distance:.4f} m apart, "
                    f"{self.margin:.4f} m outside the safety volume")
        return (f"{a} and {b} at t = {self.time:.3f} s: {self.distance:.4f} m apart, "
                f"{-self.margin:.4f} m inside the safety volume")


@dataclasses.dataclass(frozen=True)
class SeparationReport:
    """Certified minimum separation of every pair of drones over the fleet's time span.

    Attributes
    ----------
    radii : (3,) array, m
        The safety ellipsoid's radii (equal radii: a minimum distance).
    closest : PairApproach or None
        The closest pair over the whole show (None with fewer than two drones).
    lower_bound : float
        Certified lower bound on every pair's scaled separation over the whole span
        (``closest.clearance - lower_bound``: how well the closest approach is pinned; about
        ``LOCATE_TOL`` unless a plateau of equal minima was let go).
    violations : tuple of PairApproach
        Every pair that enters the safety volume, each at its own closest approach.
    certified : bool
        Every pair decided (no cell left undecided after ``MAX_DEPTH`` halvings).
    t0, t_end : float, s
    pairs : int
        Pairs of drones.
    screened : float
        Fraction of pair-windows dropped by the box screen without looking at a single cell.
    cells : int
        Pair-cells whose bound was evaluated (the effort).
    """

    radii: np.ndarray
    closest: PairApproach | None
    lower_bound: float
    violations: tuple[PairApproach, ...]
    certified: bool
    t0: float
    t_end: float
    pairs: int
    screened: float
    cells: int

    @property
    def feasible(self) -> bool:
        return self.certified and not self.violations

    @property
    def model(self) -> str:
        r = self.radii
        if np.all(r == r[0]):
            return f"minimum distance {r[0]:.3g} m"
        return f"ellipsoid radii ({r[0]:.3g}, {r[1]:.3g}, {r[2]:.3g}) m"

    def as_dict(self) -> dict[str, Any]:
        return {"feasible": self.feasible, "certified": self.certified, "model": self.model,
                "radii": self.radii.tolist(), "lower_bound": self.lower_bound,
                "closest": None if self.closest is None else dataclasses.asdict(self.closest),
                "violations": [dataclasses.asdict(v) for v in self.violations],
                "t0": self.t0, "t_end": self.t_end, "pairs": self.pairs,
                "screened": self.screened, "cells": self.cells}

    def __str__(self) -> str:
        head = "SEPARATED" if self.feasible else ("NOT CERTIFIED" if not self.violations
                                                 else "TOO CLOSE")
        lines = [f"{head}: {self.pairs} pairs, {self.model}, t = [{self.t0:.3f}, {self.t_end:.3f}] s"]
        for v in sorted(self.violations, key=lambda v: v.clearance)[:10]:
            lines.append("  " + v.describe())
        if len(self.violations) > 10:
            lines.append(f"  ... and {len(self.violations) - 10} more pairs")
        if self.closest is not None and not self.violations:
            lines.append("  " + self.closest.describe())
        if not self.certified:
            lines.append(f"  some cells stayed undecided after {MAX_DEPTH} halvings (a touch)")
        return "\n".join(lines)


# -- the search ------------------------------------------------------------------------------------
def _grid(tracks: Sequence[Track]) -> np.ndarray:
    """The base grid: uniform, and every join of every track (a cell never straddles one)."""
    t0 = min(tr.t0 for tr in tracks)
    t1 = max(tr.t_end for tr in tracks)
    step = min(tr.time_scale for tr in tracks) / CELLS_PER_FEATURE
    n = max(1, int(math.ceil((t1 - t0) / step)))
    joins = np.unique(np.concatenate([tr.joins for tr in tracks]))
    uniform = np.linspace(t0, t1, n + 1)
    # a uniform point a hair from a join would make a sliver: drop the point, never the join
    k = np.clip(np.searchsorted(joins, uniform), 1, joins.size - 1) if joins.size > 1 else None
    if k is not None:
        near = np.minimum(np.abs(uniform - joins[k - 1]), np.abs(uniform - joins[k]))
        uniform = uniform[near > 1e-12 * max(1.0, abs(t1))]
    return np.unique(np.concatenate([uniform, joins]))


def _half_width(lo: np.ndarray, hi: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """The largest distance from ``mid`` (where a cell's states were taken) to its ends, rounded up."""
    return np.nextafter(np.maximum(hi - mid, mid - lo), np.inf)


def _outward(x: np.ndarray, side: int) -> np.ndarray:
    """``x``, computed with two roundings, moved outward (down for side -1, up for +1) past them."""
    return x + side * (4.0 * U * np.abs(x) + TINY)


def _segment_distance(e: np.ndarray, de: np.ndarray, h: np.ndarray) -> np.ndarray:
    """min over |u| <= h of ||e + u de|| (rows)."""
    dd = np.einsum("ij,ij->i", de, de)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(dd > 0, -np.einsum("ij,ij->i", e, de) / dd, 0.0)
    u = np.clip(u, -h, h)
    return np.linalg.norm(e + u[:, None] * de, axis=1)


class _States:
    """Drone states on demand at arbitrary (drone, time) pairs."""

    def __init__(self, tracks: Sequence[Track]):
        self.tracks = tracks

    def __call__(self, drone: np.ndarray, t: np.ndarray):
        p = np.empty((t.size, 3))
        v, a = np.empty_like(p), np.empty_like(p)
        j = np.empty(t.size)
        err = np.empty((3, t.size, 3))
        for n in np.unique(drone):
            sel = drone == n
            p[sel], v[sel], a[sel], j[sel], err[:, sel] = self.tracks[n].state(t[sel])
        return p, v, a, j, err


def _radius(ei: np.ndarray, ej: np.ndarray, x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """How far the computed ``x = (q_i - q_j) w`` (rows) may lie from the exact one, as a norm:
    the states' own errors, and the subtraction, the product and the rounded ``w = 1 / r``."""
    return _norm_up(_up((ei + ej) * w, 2) + 4.0 * U * np.abs(x), axis=1)


def _cell_bounds(w, lo, hi, si, sj):
    """Rigorous lower bound of ||e|| on each cell, and the (computed) value at its centre.

    Taylor about the centre m where the states were taken: ``||e(m + u)|| >= min_|u|<=h ||e(m) +
    u e'(m)|| - h^2 / 2 max ||e''||``; the exact e(m), e'(m) lie within ``_radius`` of the computed
    ones, the segment distance within ``SEGMENT_RTOL (|e| + h |e'|)`` of its computed value, and
    ``max ||e''|| <= ||e''(m)|| + h max(w) (J_i + J_j)``. Every term is rounded up, the result down.
    """
    h = _half_width(lo, hi, 0.5 * (lo + hi))
    e = (si[0] - sj[0]) * w
    de = (si[1] - sj[1]) * w
    dd = (si[2] - sj[2]) * w
    norm_e, norm_de = np.linalg.norm(e, axis=1), np.linalg.norm(de, axis=1)
    dde = _up(_norm_up(dd, axis=1) + _radius(si[4][2], sj[4][2], dd, w)
              + _up(np.max(w) * h * (si[3] + sj[3]), 4), 4)
    slack = _up(SEGMENT_RTOL * (norm_e + h * norm_de) + _radius(si[4][0], sj[4][0], e, w)
                + h * _radius(si[4][1], sj[4][1], de, w) + 0.5 * h * h * dde, 8)
    lower = np.nextafter(_segment_distance(e, de, h) - slack, -np.inf)
    return lower, norm_e


def _screen(tracks, t, w):
    """Per window, the pairs whose rigorous boxes come within the threshold; also an upper bound
    on the closest approach from the window's own midpoint samples."""
    n = len(tracks)
    lo, hi = t[:-1], t[1:]
    mid = 0.5 * (lo + hi)
    h = _half_width(lo, hi, mid)
    boxes_lo = np.empty((n, lo.size, 3))
    boxes_hi = np.empty_like(boxes_lo)
    states = (np.empty_like(boxes_lo), np.empty_like(boxes_lo), np.empty_like(boxes_lo),
              np.empty((n, lo.size)), np.empty((3, n, lo.size, 3)))
    for k, tr in enumerate(tracks):
        p, v, a, jerk, err = tr.state(mid)
        # |p(s) - p(m)| <= h |v| + h^2 / 2 max |a| on the cell, with the computed values' errors
        acc = _norm_up(a, axis=1) + _norm_up(err[2], axis=1) + _up(h * jerk, 2)
        spread = _up(err[0] + h[:, None] * (np.abs(v) + err[1])
                     + 0.5 * (h * h)[:, None] * acc[:, None], 8)
        boxes_lo[k], boxes_hi[k] = _outward(p - spread, -1), _outward(p + spread, 1)
        states[0][k], states[1][k], states[2][k], states[3][k] = p, v, a, jerk
        states[4][:, k] = err
    n_win = int(math.ceil(lo.size / WINDOW_CELLS))
    pad = n_win * WINDOW_CELLS - lo.size
    blo = np.pad(boxes_lo, ((0, 0), (0, pad), (0, 0)), mode="edge").reshape(n, n_win, WINDOW_CELLS, 3)
    bhi = np.pad(boxes_hi, ((0, 0), (0, pad), (0, 0)), mode="edge").reshape(n, n_win, WINDOW_CELLS, 3)
    # scaled (n, n_win, 3), rounded outward: the product and the rounded w = 1 / r
    wlo, whi = _outward(blo.min(axis=2) * w, -1), _outward(bhi.max(axis=2) * w, 1)
    ii, jj = np.triu_indices(n, 1)
    # a box lower bound for every pair-window, in chunks of pairs so memory stays bounded
    lb = np.empty((ii.size, n_win))
    for c in range(0, ii.size, 4096):
        a, b = ii[c:c + 4096], jj[c:c + 4096]
        gap = np.maximum(0.0, np.maximum(_outward(wlo[b] - whi[a], -1), _outward(wlo[a] - whi[b], -1)))
        lb[c:c + 4096] = np.linalg.norm(gap, axis=2) * (1.0 - 32.0 * U)  # rounded down
    # an upper bound from one sample per pair-window: the window of each pair with the
    # smallest box bound (true values, so any of them bounds the closest approach)
    best = np.argmin(lb, axis=1)
    centre = np.minimum(best * WINDOW_CELLS + WINDOW_CELLS // 2, lo.size - 1)
    pos = states[0]
    upper = float(np.min(np.linalg.norm((pos[ii, centre] - pos[jj, centre]) * w, axis=1)))
    keep = lb < max(1.0, upper)
    return ii, jj, keep, states, max(1.0, upper)


#: Cells kept per halving while locating the closest approach (certification keeps every cell
#: below the limit): a pair that flies in parallel has a whole plateau of equal minima, and one
#: of them is enough; the lower bound of every cell let go is kept in ``lower_bound``.
LOCATE_CELLS = 64
#: Pair-cells evaluated at most; past it the report says not certified rather than run out of memory.
MAX_CELLS = 20_000_000


def _first_per_group(group: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Index of the smallest value of each group (groups in increasing order)."""
    order = np.lexsort((value, group))
    g = group[order]
    return order[np.append(True, g[1:] != g[:-1])]


def _polish(tracks, w, i, j, t, lo, hi):
    """Newton on s(t) = ||W (p_i - p_j)||^2 from t inside [lo, hi]; returns the best (t, ||e||)."""
    best_t, best_v = t, math.inf
    for _ in range(NEWTON_ITERATIONS + 1):
        si = tracks[i].state(np.array([t]))
        sj = tracks[j].state(np.array([t]))
        e, de, dde = ((si[k][0] - sj[k][0]) * w for k in range(3))
        v = float(np.linalg.norm(e))
        if v < best_v:
            best_t, best_v = t, v
        g1, g2 = 2.0 * e @ de, 2.0 * (de @ de + e @ dde)
        if g2 <= 0:
            break
        step = g1 / g2
        t_new = min(max(t - step, lo), hi)
        if abs(t_new - t) <= 1e-13 * max(1.0, abs(t)):
            break
        t = t_new
    return best_t, best_v


def _approach(tracks, w, i, j, t) -> PairApproach:
    d = tracks[i].state(np.array([t]))[0][0] - tracks[j].state(np.array([t]))[0][0]
    dist = float(np.linalg.norm(d))
    clear = float(np.linalg.norm(d * w))
    margin = dist * (1.0 - 1.0 / clear) if clear > 0 else -math.inf
    return PairApproach(int(i), int(j), (tracks[i].name, tracks[j].name), float(t), dist, clear,
                        float(margin))


def _pick(mids: tuple, drones: np.ndarray, cell: np.ndarray) -> tuple:
    """The screen's states (and their errors) of the given drones at the given base cells."""
    return tuple(m[drones, cell] for m in mids[:4]) + (mids[4][:, drones, cell],)


@dataclasses.dataclass
class _Search:
    """What the refinement carries: each pair's best value, its time and cell; the bound on what
    was let go; whether every cell was decided; and the pair-cells evaluated."""

    best: np.ndarray
    best_t: np.ndarray
    best_cell: np.ndarray
    lower_bound: float
    certified: bool = True
    effort: int = 0


def _refine(tracks, w, ii, jj, pair, lo, hi, si, sj, lower_bound: float) -> _Search:
    """Grid and refine every pair-cell the screen kept: certify ``||e|| >= 1`` or find where it is
    not, and locate each pair's closest approach to ``LOCATE_TOL``."""
    n_pairs = int(ii.size)
    states = _States(tracks)
    found = _Search(np.full(n_pairs, math.inf), np.zeros(n_pairs), np.zeros((n_pairs, 2)), lower_bound)
    for depth in range(MAX_DEPTH + 1):
        found.effort += pair.size
        lower, val = _cell_bounds(w, lo, hi, si, sj)
        if val.size:
            first = _first_per_group(pair, val)
            better = val[first] < found.best[pair[first]]
            g = first[better]
            found.best[pair[g]], found.best_t[pair[g]] = val[g], 0.5 * (lo[g] + hi[g])
            found.best_cell[pair[g]] = np.column_stack([lo[g], hi[g]])
        u = float(np.min(found.best))
        violated = found.best < 1.0
        certify = (lower < 1.0) & ~violated[pair]
        locate = lower < u - LOCATE_TOL
        if np.any(locate & ~certify):
            # keep only the most promising cells for locating; remember what is let go
            idx = np.flatnonzero(locate & ~certify)
            if idx.size > LOCATE_CELLS:
                order = idx[np.argsort(lower[idx])]
                locate[order[LOCATE_CELLS:]] = False
        need = certify | locate
        if not np.all(need):  # a cell let go is bounded below by its own bound
            found.lower_bound = min(found.lower_bound, float(np.min(lower[~need])))
        if not np.any(need):
            break
        if depth == MAX_DEPTH or found.effort + 2 * int(np.sum(need)) > MAX_CELLS:
            found.certified = not np.any(certify)
            found.lower_bound = min(found.lower_bound, float(np.min(lower[need])))
            break
        pair, lo, hi = pair[need], lo[need], hi[need]
        mid = 0.5 * (lo + hi)
        pair = np.concatenate([pair, pair])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        tm = 0.5 * (lo + hi)  # the centre _cell_bounds measures its half width from
        si, sj = states(ii[pair], tm), states(jj[pair], tm)
    return found


def certify_separation(tracks: Sequence[Track], radii: Any = DOWNWASH_RADII) -> SeparationReport:
    """The certified minimum separation of every pair of ``tracks`` over their whole span.

    Parameters
    ----------
    tracks : sequence of Track
        One per drone.
    radii : float or (3,) array, m
        Safety ellipsoid radii (a number: a sphere, i.e. a minimum distance). Default: Crazyswarm's
        downwash ellipsoid :data:`DOWNWASH_RADII`.

    Returns
    -------
    SeparationReport
        Its ``lower_bound`` is proven, every rounding included (module notes).
    """
    r = np.broadcast_to(np.asarray(radii, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise InvalidInput("radii", radii, "positive finite radii, m (one number or three)")
    w = 1.0 / r
    tracks = list(tracks)
    if not tracks:
        raise InvalidInput("tracks", tracks, "at least one drone")
    t = _grid(tracks)
    t0, t1 = float(t[0]), float(t[-1])
    if len(tracks) < 2:
        return SeparationReport(r, None, math.inf, (), True, t0, t1, 0, 1.0, 0)
    ii, jj, keep, mids, screen_bound = _screen(tracks, t, w)
    pw_pair, pw_win = np.nonzero(keep)
    cells = pw_win[:, None] * WINDOW_CELLS + np.arange(WINDOW_CELLS)[None, :]
    pair = np.repeat(pw_pair, WINDOW_CELLS)
    cell = cells.ravel()
    ok = cell < t.size - 1
    pair, cell = pair[ok], cell[ok]
    # every pair-window the screen let go is bounded below by its box distance, >= screen_bound
    found = _refine(tracks, w, ii, jj, pair, t[cell], t[cell + 1], _pick(mids, ii[pair], cell),
                    _pick(mids, jj[pair], cell), screen_bound)
    best = found.best
    # polish the closest pair and every violation on the exact squared separation
    polished = {}
    for k in set(np.flatnonzero(best < 1.0).tolist()) | {int(np.argmin(best))}:
        tk, vk = _polish(tracks, w, ii[k], jj[k], found.best_t[k], *found.best_cell[k])
        polished[k] = _approach(tracks, w, ii[k], jj[k], tk if vk <= best[k] else found.best_t[k])
    closest = min(polished.values(), key=lambda a: a.clearance)
    lower_bound = min(found.lower_bound, closest.clearance)
    violations = tuple(sorted((a for a in polished.values() if not a.ok), key=lambda a: a.clearance))
    return SeparationReport(r, closest, float(lower_bound), violations, found.certified, t0, t1,
                            int(keep.shape[0]), float(1.0 - keep.mean()), int(found.effort))
