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

The bounds hold to floating-point round-off (the values are of order 1, the bounds are not
inflated for round-off).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from quadopt.errors import InvalidInput
from quadopt.trajectories.fourier import FourierPrimitive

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


# -- rigorous derivative bounds -----------------------------------------------------------------------
def derivative_bound(piece: Any, order: int) -> float:
    """A bound on ``||d^order p / dt^order||`` over a smooth piece's whole interval (m/s^order).

    Parameters
    ----------
    piece : FourierPrimitive, PolynomialPiece (coefficients in local time), or a held point
        (anything with ``coefficients`` of one row).
    order : int, >= 0

    Notes
    -----
    Fourier, eq. (2): each axis ``sum_k (k W)^r sqrt(a_k^2 + b_k^2)``. A polynomial in local time
    ``tau in [0, D]``, in the unit variable ``s = tau / D`` with coefficients ``c_j D^j``: each axis
    ``D^-r sum_j j!/(j-r)! |c_j D^j|``. The Euclidean norm is at most the norm of the axis bounds.
    """
    if isinstance(piece, FourierPrimitive):
        k = np.arange(1, piece.n_harmonics + 1, dtype=float)
        amp = np.hypot(piece.a, piece.b)  # (N, 3)
        axis = ((k * piece.omega) ** order) @ amp if k.size else np.zeros(3)
        return float(np.linalg.norm(axis))
    coef = getattr(piece, "coefficients", None)
    if coef is None:
        raise InvalidInput("piece", piece, "a FourierPrimitive or a polynomial piece (a bound on its "
                           "derivatives is needed to certify separation)")
    coef = np.asarray(coef, dtype=float)
    if coef.ndim == 1:
        coef = coef[:, None]
    d = float(piece.duration)
    j = np.arange(coef.shape[0])
    if order >= coef.shape[0]:
        return 0.0
    falling = np.array([math.perm(int(i), order) for i in j[order:]], dtype=float)
    unit = np.abs(coef[order:]) * (d ** j[order:])[:, None]
    axis = (falling @ unit) / d**order
    return float(np.linalg.norm(axis))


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

    def state(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration (T, 3 each; m, m/s, m/s^2) and a jerk bound (T,)
        over the piece that holds each time (0 where the drone waits)."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((3, t.size, 3))
        jerk = np.zeros(t.size)
        idx = self._index(t)
        first, last = self._ends  # type: ignore[attr-defined]
        out[0, idx < 0] = first
        out[0, idx >= len(self.pieces)] = last
        for i in np.unique(idx):
            if 0 <= i < len(self.pieces):
                sel = idx == i
                out[:, sel] = self.pieces[i].derivatives(t[sel], 2)
                jerk[sel] = self._jerk[i]  # type: ignore[attr-defined]
        return out[0], out[1], out[2], jerk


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
    t0 = min(tr.t0 for tr in tracks)
    t1 = max(tr.t_end for tr in tracks)
    step = min(tr.time_scale for tr in tracks) / CELLS_PER_FEATURE
    n = max(1, int(math.ceil((t1 - t0) / step)))
    joins = np.concatenate([tr.joins for tr in tracks])
    t = np.unique(np.concatenate([np.linspace(t0, t1, n + 1), joins]))
    # joins a hair from a grid point would make slivers: harmless, but drop exact near-duplicates
    keep = np.append(True, np.diff(t) > 1e-12 * max(1.0, abs(t1)))
    return t[keep]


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
        for n in np.unique(drone):
            sel = drone == n
            p[sel], v[sel], a[sel], j[sel] = self.tracks[n].state(t[sel])
        return p, v, a, j


def _cell_bounds(w, lo, hi, si, sj):
    """Lower bound of ||e|| on each cell, and the value at its midpoint."""
    h = 0.5 * (hi - lo)
    e = (si[0] - sj[0]) * w
    de = (si[1] - sj[1]) * w
    dde = np.linalg.norm((si[2] - sj[2]) * w, axis=1) + np.max(w) * h * (si[3] + sj[3])
    lower = _segment_distance(e, de, h) - 0.5 * h * h * dde
    return lower, np.linalg.norm(e, axis=1)


def _screen(tracks, t, w):
    """Per window, the pairs whose rigorous boxes come within the threshold; also an upper bound
    on the closest approach from the window's own midpoint samples."""
    n = len(tracks)
    lo, hi = t[:-1], t[1:]
    mid, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    boxes_lo = np.empty((n, lo.size, 3))
    boxes_hi = np.empty_like(boxes_lo)
    states = (np.empty_like(boxes_lo), np.empty_like(boxes_lo), np.empty_like(boxes_lo),
              np.empty((n, lo.size)))
    for k, tr in enumerate(tracks):
        p, v, a, jerk = tr.state(mid)
        spread = (h[:, None] * np.abs(v)
                  + 0.5 * (h * h)[:, None] * (np.linalg.norm(a, axis=1) + h * jerk)[:, None])
        boxes_lo[k], boxes_hi[k] = p - spread, p + spread
        states[0][k], states[1][k], states[2][k], states[3][k] = p, v, a, jerk
    n_win = int(math.ceil(lo.size / WINDOW_CELLS))
    pad = n_win * WINDOW_CELLS - lo.size
    blo = np.pad(boxes_lo, ((0, 0), (0, pad), (0, 0)), mode="edge").reshape(n, n_win, WINDOW_CELLS, 3)
    bhi = np.pad(boxes_hi, ((0, 0), (0, pad), (0, 0)), mode="edge").reshape(n, n_win, WINDOW_CELLS, 3)
    wlo, whi = blo.min(axis=2) * w, bhi.max(axis=2) * w  # (n, n_win, 3), scaled
    ii, jj = np.triu_indices(n, 1)
    # a box lower bound for every pair-window, in chunks of pairs so memory stays bounded
    lb = np.empty((ii.size, n_win))
    for c in range(0, ii.size, 4096):
        a, b = ii[c:c + 4096], jj[c:c + 4096]
        gap = np.maximum(0.0, np.maximum(wlo[b] - whi[a], wlo[a] - whi[b]))
        lb[c:c + 4096] = np.linalg.norm(gap, axis=2)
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
    n_pairs, n_win = keep.shape
    pw_pair, pw_win = np.nonzero(keep)
    cells = pw_win[:, None] * WINDOW_CELLS + np.arange(WINDOW_CELLS)[None, :]
    pair = np.repeat(pw_pair, WINDOW_CELLS)
    cell = cells.ravel()
    ok = cell < t.size - 1
    pair, cell = pair[ok], cell[ok]
    lo, hi = t[cell], t[cell + 1]
    si = tuple(m[ii[pair], cell] for m in mids)
    sj = tuple(m[jj[pair], cell] for m in mids)
    states = _States(tracks)
    best = np.full(n_pairs, math.inf)
    best_t = np.zeros(n_pairs)
    best_cell = np.zeros((n_pairs, 2))
    # every pair-window the screen let go is bounded below by its box distance, >= this
    lower_bound, certified, effort = screen_bound, True, 0
    for depth in range(MAX_DEPTH + 1):
        effort += pair.size
        lower, val = _cell_bounds(w, lo, hi, si, sj)
        if val.size:
            first = _first_per_group(pair, val)
            better = val[first] < best[pair[first]]
            g = first[better]
            best[pair[g]], best_t[pair[g]] = val[g], 0.5 * (lo[g] + hi[g])
            best_cell[pair[g]] = np.column_stack([lo[g], hi[g]])
        u = float(np.min(best))
        violated = best < 1.0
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
            lower_bound = min(lower_bound, float(np.min(lower[~need])))
        if not np.any(need):
            break
        if depth == MAX_DEPTH or effort + 2 * int(np.sum(need)) > MAX_CELLS:
            certified = not np.any(certify)
            lower_bound = min(lower_bound, float(np.min(lower[need])))
            break
        pair, lo, hi = pair[need], lo[need], hi[need]
        mid = 0.5 * (lo + hi)
        pair = np.concatenate([pair, pair])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        tm = 0.5 * (lo + hi)
        si, sj = states(ii[pair], tm), states(jj[pair], tm)
    # polish the closest pair and every violation on the exact squared separation
    polished = {}
    for k in set(np.flatnonzero(best < 1.0).tolist()) | {int(np.argmin(best))}:
        tk, vk = _polish(tracks, w, ii[k], jj[k], best_t[k], *best_cell[k])
        polished[k] = _approach(tracks, w, ii[k], jj[k], tk if vk <= best[k] else best_t[k])
    closest = min(polished.values(), key=lambda a: a.clearance)
    lower_bound = min(lower_bound, closest.clearance)
    violations = tuple(sorted((a for a in polished.values() if not a.ok), key=lambda a: a.clearance))
    return SeparationReport(r, closest, float(lower_bound), violations, certified, t0, t1, n_pairs,
                            float(1.0 - keep.mean()), int(effort))
