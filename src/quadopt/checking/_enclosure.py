"""The proof behind a verdict: a rigorous lower bound of every row over every cell.

The rows are every slack the report gives -- thrust (eq. 13), rotor forces (eq. 12), with motor
lag the command limits, the safety envelope's limits -- and the two singularity monitors. The
checker's grid gives, at each of its times, every row s with its first two derivatives, exact
from the jets. Between two grid times a and b = a + 2h, Taylor's theorem with
the Lagrange remainder, expanded from the nearer end (distance u <= h), gives

    s(a + u) >= s(a) + s'(a) u + s''(a) u^2 / 2 - M h^3 / 6,     M >= max |s'''| over [a, b],

and the same from b. The minimum of each quadratic over [0, h] is exact (closed form), so the
cell's lower bound L is rigorous once M is. M comes from interval arithmetic: the path's
derivatives over the cell are enclosed (Taylor about the cell's centre, with the path's own bound
of a higher derivative: ``derivative_bound``, for a Fourier series ``sum_k (k W)^r |c_k|``), and
:func:`quadopt.physics.dynamics.rigid_body` -- the one copy of the physics -- runs on those
intervals (:class:`quadopt.physics.interval.Interval`, outward rounded), compiled by
:mod:`quadopt.physics._kernel` (one library per yaw convention and motor lag) or in numpy; the
envelope's rows are :func:`quadopt.physics.envelope.envelope_jets` on numpy intervals. A cell whose
enclosure holds a zero thrust or a zero cos(roll) gets M = inf (no proof there), and so do a
rotor's command rows where its force's enclosure reaches 0.

A row's cell is *closed* when ``L >= best - CERT_TOL``, where ``best`` is the smallest value found
at any point evaluated (a true value), or, for a monitor, when L clears its floor. Every cell that
is not closed -- all of them, no cap -- is refined: its Newton points (the minimisers of the two
quadratic models) are evaluated, which lowers ``best``, and it is bisected, which shrinks h and so
the remainder as h^3. When every cell of every row is closed, the true minimum lies in
``[best - CERT_TOL, best]``: a violation larger than CERT_TOL cannot be missed. A cell that cannot
be split further (floating point cannot resolve its times) or an exhausted budget leaves the piece
"not certified".

What rests on floating point: the point values of the rows and their two derivatives (double
precision jets, errors near 1e-13 m/s^2 on ordinary paths, four orders below CERT_TOL), the path's
derivatives at the cell centres, the vehicle's and the envelope's constants as doubles, and the
library's sin and cos (widened by a few ulps, see :mod:`quadopt.physics.interval`). The enclosures
themselves are outward rounded (docs/proof.md).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from quadopt.physics import _kernel
from quadopt.physics.dynamics import SINGULAR_EPS, first_path_order, root_limits
from quadopt.physics.enclosures import ENCLOSURE_ORDER, REMAINDER_ORDER, enclose_slacks, enclosure_order
from quadopt.physics.jet import Jet

#: A slack's minimum is certified to this, m/s^2: no violation larger than it is missed.
CERT_TOL = 1e-9
#: Bisection levels at most (each halves the open cells; 60 halvings take a cell below any ulp).
MAX_LEVELS = 60
#: Samples at most per smooth piece, grid and refinement (then "not certified"); the user's
#: ``quadopt.limits`` ``check_samples`` raises it.
MAX_REFINE_POINTS = 50_000
#: Grid cells per enclosure at the start: the interval evaluation costs about twenty point
#: evaluations, and most cells sit far from any minimum, where a block's bound suffices.
BLOCK = 8
#: Rungs at most of the geometric ladder of cuts around a Newton point (2^40: any cell).
MAX_LADDER = 40
#: Relative widening of the radii of the path's derivative enclosures: the rounding of
#: ``|x^(r+1)| h + B h^2 / 2`` (a few operations).
RADIUS_RTOL = 1e-12
#: The enclosure is a proof only where thrust and cos(roll) stay clear of the guard of the squared
#: norms (SINGULAR_EPS): twice it leaves room for the rounding of the square root.
VALID_FLOOR = 2 * SINGULAR_EPS


class NoDerivativeBound(Exception):
    """The path or the yaw knows no ``derivative_bound`` (None): its cells cannot be enclosed."""


@dataclasses.dataclass
class Effort:
    """Work done by the proof on one piece (summed over pieces by the checker)."""

    samples: int = 0
    cells: int = 0
    newton: int = 0
    splits: int = 0
    enclosures: int = 0


def _bound(obj: Any, order: int, a: float, b: float) -> Any:
    bound = obj.derivative_bound(order, a, b)
    if bound is None:
        raise NoDerivativeBound(type(obj).__name__)
    return np.asarray(bound, dtype=float)


def derivative_bounds(piece: Any, yaw: Any, a: float, b: float, order: int = ENCLOSURE_ORDER,
                      low: int = 2) -> tuple[np.ndarray, np.ndarray | None]:
    """The bounds ``B_r`` the enclosures take from the path (orders low+2..K+4, flat in the
    kernel's column layout; K = ``order``) and the yaw (orders 2..K+2; None for a yaw of 0) on
    [a, b]."""
    acc = np.concatenate([_bound(piece, r, a, b) for r in range(low + 2, order + 5)])
    if yaw.constant == 0.0:  # the paper's yaw: the physics drops its terms
        return acc, None
    return acc, np.array([float(_bound(yaw, r, a, b)) for r in range(2, order + 3)])


def derivative_enclosures(piece: Any, yaw: Any, a: float, b: float, lo: np.ndarray, hi: np.ndarray,
                          bounds: tuple | None = None, order: int = ENCLOSURE_ORDER, low: int = 2):
    """Intervals (centre, radius) holding the path's derivatives low..K+2 and the yaw's 0..K over
    each cell [lo, hi] (K = ``order``).

    ``x^(r)(t) in x^(r)(m) +- (|x^(r+1)(m)| h + B_(r+2) h^2 / 2)`` for t within h of the centre m
    (Taylor with remainder; ``B_(r+2)`` the path's ``derivative_bound``). Returns
    ``(acc_mid, acc_rad, yaw_mid, yaw_rad)`` in the layout of
    :func:`quadopt.physics.enclosures.enclose_slacks` when ``low`` is 2 (the yaw pair is None for a
    yaw of 0); ``low = 0`` puts the position and the velocity first (the envelope's rows).
    """
    k = order
    acc_bounds, y_bounds = derivative_bounds(piece, yaw, a, b, k, low) if bounds is None else bounds
    m = 0.5 * (lo + hi)
    h = np.nextafter(np.maximum(hi - m, m - lo), np.inf)[:, None]
    d = piece.derivatives_flat(m, low, k + 3)  # orders low..K+3 (the Trajectory protocol)
    acc_rad = (np.abs(d[:, 3:]) * h + acc_bounds * (0.5 * h * h)) * (1.0 + RADIUS_RTOL)
    width = 3 * (k + 3 - low)
    if y_bounds is None:
        return d[:, :width], acc_rad, None, None
    y = yaw.derivatives(m, k + 1).T  # (n, K + 2)
    yaw_rad = (np.abs(y[:, 1:]) * h + y_bounds * (0.5 * h * h)) * (1.0 + RADIUS_RTOL)
    return d[:, :width], acc_rad, y[:, :k + 1], yaw_rad


@dataclasses.dataclass(frozen=True)
class Plan:
    """What the enclosures of one piece need: the jet order, the lowest path derivative enclosed
    (0 when the envelope's rows need the position), the path's and yaw's derivative bounds and the
    envelope (None without one)."""

    order: int
    low: int
    bounds: tuple
    envelope: Any = None


def plan(piece: Any, yaw: Any, vehicle: Any, a: float, b: float, envelope: Any = None) -> Plan:
    """The :class:`Plan` of the piece [a, b]; raises NoDerivativeBound for a path or yaw without
    ``derivative_bound``."""
    k = enclosure_order(vehicle)
    env = envelope if envelope is not None and not envelope.empty else None
    low = 0 if env is not None else first_path_order(vehicle)
    return Plan(k, low, derivative_bounds(piece, yaw, a, b, k, low), env)


def remainder_bounds(piece: Any, yaw: Any, vehicle: Any, a: float, b: float, lo: np.ndarray,
                     hi: np.ndarray, bounds: tuple | Plan | None = None) -> np.ndarray:
    """``M``: (rows, n) bounds of the third derivative of every row the checker proves over each
    cell, m/s^5 (the rows' units per s^3); inf where the enclosure proves nothing.

    Rows, in :class:`quadopt.checking.MarginRows` order: the bounds of
    :func:`quadopt.physics.dynamics.limit_slacks` (with the command rows under motor lag), the two
    singularity monitors, then the envelope's rows when the plan has an envelope.
    """
    first = first_path_order(vehicle)
    p = bounds if isinstance(bounds, Plan) else Plan(enclosure_order(vehicle), first, bounds)
    if p.bounds is None:
        p = plan(piece, yaw, vehicle, a, b, p.envelope)
    mid, rad, y_mid, y_rad = derivative_enclosures(piece, yaw, a, b, lo, hi, p.bounds, p.order, p.low)
    off = 3 * (first - p.low)  # the physics reads from the acceleration (the velocity with drag)
    enc = (mid[:, off:], rad[:, off:], y_mid, y_rad)
    variant = _kernel.variant_of(vehicle)
    kern = _kernel.interval_kernel(variant)
    e_lo, e_hi = kern(*enc, vehicle) if kern is not None else enclose_slacks(*enc, vehicle)
    n_guarded = 6 if variant.lag else 2
    with np.errstate(invalid="ignore"):
        # the attitude is defined over the whole cell: thrust and cos(roll) clear of the guard
        valid = (e_lo[0] > VALID_FLOOR) & (e_lo[1] > VALID_FLOOR)
        m = np.maximum(np.abs(e_lo[n_guarded:]), np.abs(e_hi[n_guarded:]))
        m[~(np.isfinite(e_lo[n_guarded:]) & np.isfinite(e_hi[n_guarded:])
            & (e_lo[n_guarded:] <= e_hi[n_guarded:]))] = np.inf
        if variant.lag:  # sqrt(f_i) is smooth only where f_i stays clear of 0 over the cell
            root_min = root_limits(vehicle)[0]
            for i in range(4):
                bad = ~(e_lo[2 + i] > VALID_FLOOR)
                m[10 + 2 * i, bad] = np.inf
                if root_min > 0:  # with f_min = 0 the lower command row is u_i alone
                    m[11 + 2 * i, bad] = np.inf
    if p.envelope is not None:
        m = np.vstack([m, envelope_remainders(mid, rad, y_mid, y_rad, vehicle, p.envelope)])
    m[:, ~valid] = np.inf
    return m


def envelope_remainders(mid: np.ndarray, rad: np.ndarray, y_mid: np.ndarray | None,
                        y_rad: np.ndarray | None, vehicle: Any, envelope: Any) -> np.ndarray:
    """(rows, n) bounds of the third derivative of every envelope row over each cell: the rows of
    :func:`quadopt.physics.envelope.envelope_jets`, the same function the point rows come from,
    on numpy intervals of the path's derivatives 0.. (``mid``, ``rad`` with ``low = 0``); inf
    where an enclosure is not finite."""
    from quadopt.physics.envelope import envelope_jets
    from quadopt.physics.interval import Interval

    n = mid.shape[0]
    top = min(mid.shape[1] // 3 - 1, 6)  # a body rate's third derivative holds the path's sixth
    pos = tuple(Jet.from_derivatives([Interval(mid[:, 3 * j + i], rad[:, 3 * j + i])
                                      for j in range(top + 1)]) for i in range(3))
    yaw: Any = 0.0
    if y_mid is not None and y_rad is not None:
        yaw = Jet.from_derivatives([Interval(y_mid[:, j], y_rad[:, j]) for j in range(top - 1)])
    elif envelope.yaw_rate is not None:  # a yaw of 0: its rate row is a constant
        yaw = Jet.from_derivatives([Interval(np.zeros(n), np.zeros(n))] * (top - 1))
    r = REMAINDER_ORDER
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        rows = envelope_jets(pos, yaw, vehicle, envelope, guard=lambda x: x.at_least(SINGULAR_EPS**2))
        out = [row.c[r] * math.factorial(r) if len(row.c) > r else Interval(np.zeros(n), np.zeros(n))
               for row in rows]
        lo = np.vstack([np.broadcast_to(o.lo, (n,)) for o in out])
        hi = np.vstack([np.broadcast_to(o.hi, (n,)) for o in out])
        m = np.maximum(np.abs(lo), np.abs(hi))
    m[~(np.isfinite(lo) & np.isfinite(hi) & (lo <= hi))] = np.inf
    return m


def _quad_min(p: np.ndarray, g: np.ndarray, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Exact ``min over u in [0, h]`` of ``p + g u + c u^2 / 2``: an end, or ``p - g^2 / (2c)`` when
    the vertex ``u = -g / c`` lies inside."""
    v = np.minimum(p, p + h * (g + (0.5 * h) * c))
    inner = (c > 0) & (g < 0) & (-g < c * h)
    vertex = p - np.divide(g * g, 2.0 * c, out=np.zeros_like(p), where=inner)
    return np.where(inner, np.minimum(v, vertex), v)


def _lower(ends: tuple, m: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Cell lower bounds (rows, n) from the Taylor data at both ends and the remainder bound."""
    pa, ga, ca, pb, gb, cb = ends
    q = np.minimum(_quad_min(pa, ga, ca, h), _quad_min(pb, -gb, cb, h))
    with np.errstate(invalid="ignore"):
        return q - m * (h * h * h / 6.0)


def _model_minimisers(ends: tuple, ta: np.ndarray, tb: np.ndarray, owner: np.ndarray):
    """Where the quadratic model of every (slack, cell) pair given is lowest (the lower of the two
    ends' models; an end itself when the model falls toward it), and the cell of each."""
    pa, ga, ca, pb, gb, cb = ends
    h = 0.5 * (tb - ta)
    with np.errstate(divide="ignore", invalid="ignore"):
        ua = np.clip(np.where(ca > 0, -ga / ca, np.where(ga < 0, h, 0.0)), 0.0, h)
        ub = np.clip(np.where(cb > 0, gb / cb, np.where(gb > 0, h, 0.0)), 0.0, h)
    qa = pa + ga * ua + 0.5 * ca * ua * ua
    qb = pb - gb * ub + 0.5 * cb * ub * ub
    pts = np.where(qa <= qb, ta + ua, tb - ub)
    return np.nan_to_num(pts, nan=0.5 * (ta + tb)), owner


def tolerance(best: np.ndarray) -> np.ndarray:
    """How far below the smallest value found a slack's proven bound may lie, m/s^2:
    ``CERT_TOL max(1, |best|)`` (a violation of 65 m/s^2 is not located to 1e-9)."""
    return CERT_TOL * np.maximum(1.0, np.abs(np.nan_to_num(best, nan=0.0, neginf=0.0, posinf=0.0)))


Evaluate = Callable[[np.ndarray], list]
Enclose = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _block_bounds(enclose: Enclose, ta: np.ndarray, tb: np.ndarray) -> tuple[np.ndarray, int]:
    """Remainder bounds of cells from enclosures over blocks of ``BLOCK`` consecutive cells
    (valid for each: a sub-cell of the block); returns them and the number of enclosures."""
    starts = np.arange(0, ta.size, BLOCK)
    ends = np.minimum(starts + BLOCK, ta.size) - 1
    m = enclose(ta[starts], tb[ends])
    return np.repeat(m, ends - starts + 1, axis=1), starts.size


class _Cells:
    """Cells still to prove: ends, Taylor data at both ends (rows, n), remainder bounds, whether
    each bound was enclosed over the cell itself (else inherited from a block or a parent), and
    which slacks are still open on it."""

    def __init__(self, ta, tb, ends, m, own, active):
        self.ta, self.tb, self.ends, self.m, self.own, self.active = ta, tb, ends, m, own, active

    def half_widths(self) -> np.ndarray:
        return np.nextafter(0.5 * (self.tb - self.ta), np.inf)

    def take(self, sel: np.ndarray) -> "_Cells":
        return _Cells(self.ta[sel], self.tb[sel], tuple(e[:, sel] for e in self.ends), self.m[:, sel],
                      self.own[sel], self.active[:, sel])


def _cuts(cells: _Cells, open_: np.ndarray, centres: np.ndarray, owner: np.ndarray, tol: np.ndarray):
    """Where to cut the open cells: their midpoints, and around each Newton point a geometric
    ladder ``c +- delta 2^j``, with ``delta`` the half-width whose remainder is CERT_TOL / 2 (so the
    cell holding the minimum closes, and the cells further out, where the slack has risen, are
    only as small as they need to be)."""
    ratio = np.max(np.where(open_, cells.m / tol[:, None], 0.0), axis=0)
    width = (cells.tb - cells.ta)[owner]
    with np.errstate(divide="ignore", invalid="ignore"):
        # the C library's cbrt and log2, as the compiled loop (_certify.c) calls them: numpy's SIMD
        # cube root differs from it in the last bit on some CPUs, and so would every cut after it
        delta = np.array([math.cbrt(x) for x in (3.0 / ratio[owner]).tolist()], dtype=float)
    delta = np.where(delta > 0, delta, width)  # no proof there yet (M = inf): bisect only
    steps = np.minimum(np.ceil(np.array([math.log2(x) for x in np.maximum(width / delta, 1.0).tolist()],
                                        dtype=float)), MAX_LADDER)
    j = np.arange(MAX_LADDER + 1)
    off = delta[:, None] * 2.0 ** j[None, :]
    keep = j[None, :] <= steps[:, None]
    pts = np.concatenate([(centres[:, None] - off)[keep], (centres[:, None] + off)[keep],
                          0.5 * (cells.ta + cells.tb)])
    own = np.concatenate([np.broadcast_to(owner[:, None], off.shape)[keep]] * 2
                         + [np.arange(cells.ta.size)])
    inside = (pts > cells.ta[own]) & (pts < cells.tb[own])
    return pts[inside], own[inside]


def _split(cells: _Cells, pts: np.ndarray, own: np.ndarray, absorb: Callable, rows: int):
    """Cut the cells at the given interior points (cell ``own[i]`` at ``pts[i]``); the new times
    are evaluated (which lowers ``best``). None when floating point cannot place them."""
    n_old = cells.ta.size
    owner = np.concatenate([np.arange(n_old), own])
    starts = np.concatenate([cells.ta, pts])
    order = np.lexsort((starts, owner))
    owner, starts = owner[order], starts[order]
    keep = np.r_[True, (owner[1:] != owner[:-1]) | (starts[1:] > starts[:-1])]
    owner, starts = owner[keep], starts[keep]
    first = np.r_[True, owner[1:] != owner[:-1]]
    tail = np.r_[owner[1:] != owner[:-1], True]
    stops = np.where(tail, cells.tb[owner], np.r_[starts[1:], 0.0])
    if not np.all(starts < stops) or np.all(first):  # no cut floating point can place
        return None
    s = absorb(starts[~first])
    n = owner.size
    left = [np.empty((rows, n)) for _ in range(3)]
    right = [np.empty((rows, n)) for _ in range(3)]
    nxt = np.flatnonzero(~tail) + 1
    for i in range(3):
        left[i][:, first] = cells.ends[i][:, owner[first]]
        left[i][:, ~first] = s[i][:rows]
        right[i][:, ~tail] = left[i][:, nxt]
        right[i][:, tail] = cells.ends[3 + i][:, owner[tail]]
    # a piece of a cell inherits its bound (valid: a sub-cell) but not as its own, so that the
    # next level encloses it anew wherever it is still open: a bound enclosed over the parent may
    # be far looser than the piece's own, and would otherwise only close through h^3
    return _Cells(starts, stops, tuple(left) + tuple(right), cells.m[:, owner].copy(),
                  np.zeros(n, bool), cells.active[:, owner])


# long: one refinement loop whose state (best values, cells, lower bounds, effort) every step
# updates; its body is 65 lines, the rest its docstring, and pieces would pass all of it around
def certify(evaluate: Evaluate, enclose: Enclose, t: np.ndarray, sig: list, rows: int,
            budget: int = MAX_REFINE_POINTS, floors: np.ndarray | None = None):
    """Lower bounds of slack rows 0..rows-1 over [t[0], t[-1]], refined until each is within
    CERT_TOL of the smallest value found (or, where ``floors`` says so, proven above its floor).

    Parameters
    ----------
    evaluate : callable
        ``times -> [values, first, second derivatives]``, each (R >= rows, n): true values.
    enclose : callable
        ``(lo, hi) -> M``, (rows, n) bounds of the third derivatives over cells.
    t : (n,) sorted array, s
        The grid; ``sig`` its ``evaluate`` output.
    rows : int
    budget : int
        Samples (grid included) at most before the piece is left "not certified".
    floors : (rows,) array, optional
        A row's cell is also closed when its bound reaches this (the singularity monitors need
        only to be proven clear of their limit); +inf (the default) for rows whose minimum itself
        is reported; -inf for rows not to be proven at all (closed at once, their ``lower`` then
        means nothing).

    Returns
    -------
    best_v, best_t : (R,) arrays
        Smallest value seen of every row (rows beyond ``rows`` too) and where.
    lower : (rows,) array
        Certified lower bounds (-inf where nothing is proven).
    resolved : bool
    effort : Effort
    """
    p, g, c = sig
    eff = Effort(samples=t.size, cells=t.size - 1)
    idx = np.argmin(p, axis=1)
    best_v, best_t = p[np.arange(p.shape[0]), idx].copy(), t[idx].copy()
    ends = (p[:rows, :-1], g[:rows, :-1], c[:rows, :-1], p[:rows, 1:], g[:rows, 1:], c[:rows, 1:])
    m, eff.enclosures = _block_bounds(enclose, t[:-1], t[1:])
    cells = _Cells(t[:-1], t[1:], ends, m, np.zeros(t.size - 1, bool), np.ones((rows, t.size - 1), bool))
    lower = np.full(rows, np.inf)
    floor = np.full((rows, 1), np.inf) if floors is None else np.asarray(floors, float)[:rows, None]

    def absorb(times: np.ndarray) -> list:
        s = evaluate(times)
        eff.samples += times.size
        j = np.argmin(s[0], axis=1)
        v = s[0][np.arange(s[0].shape[0]), j]
        better = v < best_v
        best_v[better], best_t[better] = v[better], times[j][better]
        return s

    unproven = np.isneginf(floor)  # rows closed as they come (sampled only: the caller says so)

    def opened(cl: _Cells, low: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):  # NaN (no proof) stays open
            return cl.active & ~((low >= (best_v[:rows] - tolerance(best_v[:rows]))[:, None])
                                 | (low >= floor) | unproven)

    for level in range(MAX_LEVELS + 1):
        h = cells.half_widths()
        low = _lower(cells.ends, cells.m, h)
        open_ = opened(cells, low)
        # an inherited bound may be loose, and one that proved nothing (inf) may prove something
        # on a smaller cell: enclose those anew
        redo = np.any(open_, axis=0) & (~cells.own | ~np.all(np.isfinite(cells.m), axis=0))
        if np.any(redo):
            cells.m[:, redo] = np.minimum(cells.m[:, redo], enclose(cells.ta[redo], cells.tb[redo]))
            eff.enclosures += int(np.count_nonzero(redo))
            cells.own[redo] = True
            low[:, redo] = _lower(tuple(e[:, redo] for e in cells.ends), cells.m[:, redo], h[redo])
            open_ = opened(cells, low)
        centres = owner = np.zeros(0)
        if np.any(open_):  # the Newton points of every open pair lower ``best`` first
            r_i, c_i = np.nonzero(open_)
            centres, owner = _model_minimisers(tuple(e[r_i, c_i] for e in cells.ends), cells.ta[c_i],
                                               cells.tb[c_i], c_i)
            inner = (centres > cells.ta[owner]) & (centres < cells.tb[owner])
            if np.any(inner):
                pts = np.unique(centres[inner])
                eff.newton += pts.size
                absorb(pts)
                open_ = opened(cells, low)
        lower = np.minimum(lower, np.min(np.where(cells.active & ~open_, low, np.inf), axis=1))
        split = np.any(open_, axis=0)
        if not np.any(split):
            return best_v, best_t, lower, True, eff
        renumber = np.cumsum(split) - 1
        on = split[owner.astype(int)] if owner.size else np.zeros(0, bool)
        centres, owner = centres[on], renumber[owner[on].astype(int)]
        cells = cells.take(split)
        cells.active = open_[:, split]
        if level == MAX_LEVELS or eff.samples > budget:
            break
        pts, own = _cuts(cells, cells.active, centres, owner, tolerance(best_v[:rows]))
        new = _split(cells, pts, own, absorb, rows)
        if new is None:  # floating point cannot split these times
            break
        eff.splits += new.ta.size - cells.ta.size
        eff.cells += new.ta.size - cells.ta.size
        cells = new
    low = _lower(cells.ends, cells.m, cells.half_widths())  # what is left open still bounds
    lower = np.minimum(lower, np.min(np.where(cells.active, np.where(np.isnan(low), -np.inf, low), np.inf),
                                     axis=1))
    return best_v, best_t, lower, False, eff
