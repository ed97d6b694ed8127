"""Newton's method where a row turns: every row's located minima exact to rounding, all rows at once.

After the proof (:mod:`._enclosure`) every row -- the ten proven slacks, the singularity monitors,
the lag's command rows and the safety envelope -- is polished from every grid cell where its slope
turns from - to + (all of them, no cap). Newton's step ``-s'/s''`` uses the exact first and second
derivatives from the jets. The iterations of all rows share their evaluations: one kernel call per
iteration for every (row, cell) pair still moving, instead of one per row, so the cost of a check
hardly grows with the number of rows (18 with motor lag, more with an envelope).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

#: Newton iterations at most per row and cell (quadratic convergence at a simple minimum; a row's
#: steps stop once all of them are below NEWTON_TOL of the interval).
NEWTON_ITERATIONS = 12
NEWTON_TOL = 1e-12


def _absorb(values: np.ndarray, rows: np.ndarray, times: np.ndarray, best_v: np.ndarray,
            best_t: np.ndarray) -> None:
    """Lower ``best_v[r]`` (and move ``best_t[r]``) to the smallest of ``values`` over the pairs
    of each row r, picked as an ``argmin`` over the row's pairs picks: the first of equal values,
    and a NaN before anything (which then changes nothing)."""
    if values.size == 0:
        return
    nan = np.isnan(values)
    # by row, then NaN first, then by value; stable, so ties keep the pairs' order
    order = np.lexsort((np.where(nan, -np.inf, values), ~nan, rows))
    ranked = rows[order]
    first = np.empty(order.size, bool)
    first[0] = True
    np.not_equal(ranked[1:], ranked[:-1], out=first[1:])
    pick = order[first]
    r, v = rows[pick], values[pick]
    better = v < best_v[r]
    best_v[r[better]], best_t[r[better]] = v[better], times[pick][better]


def polish_rows(evaluate: Callable[[np.ndarray], list], t: np.ndarray, sig: list, rows: Any,
                best_v: np.ndarray, best_t: np.ndarray, effort: Any, t0: float, t1: float) -> None:
    """Newton on every (row, cell) pair where the row's slope turns from - to + on the grid.

    Parameters
    ----------
    evaluate : callable
        ``times -> [values, first, second derivatives]``, each (R, n).
    t : (n,) sorted array, s
        The grid; ``sig`` its ``evaluate`` output.
    rows : iterable of int
        The rows to polish.
    best_v, best_t : (R,) arrays
        Smallest value found of every row and where; lowered in place.
    effort
        Its ``newton`` counts the (row, point) pairs evaluated.
    t0, t1 : float
        The piece, s (the steps stop below ``NEWTON_TOL (t1 - t0)``).

    Notes
    -----
    Row by row this is the iteration of one row alone (the same starts, steps, clipping and stop
    rule; a row stops when all of its steps are small, then its last points are not evaluated
    again); only the evaluations are shared.
    """
    d = sig[1]
    rows = np.asarray(list(rows), dtype=int)
    turn = (d[rows, :-1] < 0) & (d[rows, 1:] > 0)
    which, cells = np.nonzero(turn)
    if cells.size == 0:
        return
    row = rows[which]
    lo, hi = t[cells], t[cells + 1]
    tc = _start(lo, hi, d[row, cells], d[row, cells + 1], sig[2][row, cells], sig[2][row, cells + 1])
    moving = np.ones(row.size, bool)  # pairs of rows that have not stopped
    tol = NEWTON_TOL * (t1 - t0)
    for _ in range(NEWTON_ITERATIONS):
        s = _at(evaluate, tc[moving], row[moving])
        effort.newton += int(np.count_nonzero(moving))
        r_m, t_m = row[moving], tc[moving]
        _absorb(s[0], r_m, t_m, best_v, best_t)
        g1, g2 = s[1], s[2]
        step = np.divide(g1, g2, out=np.zeros_like(g1), where=g2 > 0)
        # a row stops when every one of its steps is small
        big = np.zeros(best_v.size, bool)
        big[r_m[~(np.abs(step) <= tol)]] = True  # a NaN step keeps its row going, as before
        idx = np.flatnonzero(moving)
        tc[idx] = np.where(big[r_m], np.clip(t_m - step, lo[idx], hi[idx]), t_m)
        moving[idx] = big[r_m]
        if not np.any(moving):
            return
    s = _at(evaluate, tc[moving], row[moving])
    _absorb(s[0], row[moving], tc[moving], best_v, best_t)


#: Newton steps on the cubic Hermite interpolant of the slope before the first evaluation.
START_STEPS = 2


def _start(lo: np.ndarray, hi: np.ndarray, g0: np.ndarray, g1: np.ndarray, c0: np.ndarray,
           c1: np.ndarray) -> np.ndarray:
    """Where the slope's cubic Hermite interpolant over each cell (slopes g0 < 0 < g1 and curvatures
    c0, c1 at its ends, exact from the jets) vanishes: within O(h^4) of the minimum, so that Newton on
    the true row needs two evaluations instead of four from the midpoint. Found by Newton on the
    cubic from the secant's root (no evaluation of the physics); the midpoint where that fails."""
    w = hi - lo
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a, b = w * c0, w * c1
        # the interpolant k0 + k1 u + k2 u^2 + k3 u^3 on u in [0, 1]
        k2 = 3 * (g1 - g0) - 2 * a - b
        k3 = 2 * (g0 - g1) + a + b
        u = g0 / (g0 - g1)  # the secant's root, in (0, 1)
        for _ in range(START_STEPS):
            h = g0 + u * (a + u * (k2 + u * k3))
            dh = a + u * (2 * k2 + 3 * u * k3)
            u = np.clip(np.where(dh > 0, u - h / dh, u), 0.0, 1.0)
    tc = lo + u * w
    return np.where(np.isfinite(tc), np.clip(tc, lo, hi), 0.5 * (lo + hi))


def _at(evaluate: Callable[[np.ndarray], list], times: np.ndarray, rows: np.ndarray) -> list:
    """Each pair's row of the values and two derivatives, from one evaluation at the distinct
    times."""
    u, inv = np.unique(times, return_inverse=True)
    s = evaluate(u)
    return [x[rows, inv] for x in s[:3]]
