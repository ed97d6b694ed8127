"""Benchmark: 200-point boundaries of Figs. 4-6 and a 400 x 400 map, beside a brute-force baseline.

Baseline (the issue's): bisection on the amplitude with dense sampling (``nominal_inputs`` at
2001 samples per period) at every omega, to 1e-6 relative. Ours: :func:`quadopt.trace_boundary`
and :func:`quadopt.feasibility_map` (certified by the checker). Writes
``benchmarks/results/boundary.md``. Run: ``.venv/bin/python benchmarks/bench_boundary.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _common import machine

import quadopt as q

DENSE_SAMPLES = 2001  # per period, the baseline's grid
BISECTION_RTOL = 1e-6
OMEGAS = np.linspace(2.0, 20.0, 200)
MAP_AMPLITUDES = np.linspace(0.0, 1.0, 400)
MAP_OMEGAS = np.linspace(2.0, 20.0, 400)
#: Runs of each quadopt measurement (the median is reported: the machine may be shared); the
#: brute-force baseline runs once (10-20 s each).
REPEATS = 5
FIGS = {
    "Fig. 4 side-to-side": (q.side_to_side(1.0, 1.0), "fma2011"),
    "Fig. 5 circle": (q.circle(1.0, 1.0), "fma2011"),
    "Fig. 6 circle, k = inf": (q.circle(1.0, 1.0), "fma2011_k_inf"),
}


def dense_ok(shape, vehicle, a, limit):
    t = np.linspace(0.0, shape.period, DENSE_SAMPLES)
    n = q.nominal_inputs(shape.scaled(a), vehicle, t)
    if limit == "thrust":
        return bool(np.all(n.thrust <= vehicle.thrust_max) and np.all(n.thrust >= vehicle.thrust_min))
    f = n.motor_forces
    return bool(np.all(f >= vehicle.f_min) and np.all(f <= vehicle.f_max))


def bisect(shape, vehicle, limit, hi):
    lo = 0.0
    while dense_ok(shape, vehicle, hi, limit):
        lo, hi = hi, 2 * hi
    while hi - lo > BISECTION_RTOL * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if dense_ok(shape, vehicle, mid, limit) else (lo, mid)
    return lo


def baseline_boundary(shape, vehicle, omegas):
    thrust, motor = np.empty(omegas.size), np.empty(omegas.size)
    for i, w in enumerate(omegas):
        s = shape.with_omega(float(w))
        start = 2 * 24.0 / w**2
        thrust[i] = bisect(s, vehicle, "thrust", start)
        motor[i] = bisect(s, vehicle, "motors", thrust[i] * (1 + 1e-3))
    return thrust, motor


def timed(fn):
    """(median wall time over REPEATS runs, s; all times; the last result)."""
    times = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), times, out



def main() -> None:
    rows = []
    # warm-up: imports, the NLP build and cvxpy's first compile are not what we measure
    for shape, preset in FIGS.values():
        q.trace_boundary(shape, preset, OMEGAS[:2])
    q.thrust_limit_convex(q.side_to_side(1.0, 8.0), "fma2011")
    for name, (shape, preset) in FIGS.items():
        v = q.Vehicle.preset(preset)
        ours, runs, b = timed(lambda shape=shape, v=v: q.trace_boundary(shape, v, OMEGAS))
        t = time.perf_counter()
        bt, bm = baseline_boundary(shape, v, OMEGAS)
        base = time.perf_counter() - t
        dev = max(np.max(np.abs(b.motor_limit / bm - 1)), np.max(np.abs(b.thrust_limit / bt - 1)))
        # every point: the checker accepts A and rejects A (1 + 1e-6)
        certified = all(q.check(shape.with_omega(float(w)).scaled(a), v).feasible
                        and not q.check(shape.with_omega(float(w)).scaled(a * (1 + 1e-6)), v).feasible
                        for w, a in zip(OMEGAS, b.motor_limit, strict=True))
        rows.append((f"{name}: 200-point boundary", ours, base, runs,
                     f"max rel. diff. to baseline {dev:.1e}; checker accepts every A, rejects A (1 + 1e-6): "
                     f"{certified}"))
        print(rows[-1], flush=True)
    shape, preset = FIGS["Fig. 4 side-to-side"]
    v = q.Vehicle.preset(preset)
    ours, runs, fmap = timed(lambda: q.feasibility_map(shape, v, MAP_AMPLITUDES, MAP_OMEGAS))
    t = time.perf_counter()
    bt, bm = baseline_boundary(shape, v, MAP_OMEGAS)
    base_map = np.where(MAP_AMPLITUDES[:, None] > bt[None, :], 2,
                        np.where(MAP_AMPLITUDES[:, None] > bm[None, :], 1, 0))
    base = time.perf_counter() - t
    differ = int(np.sum(fmap != base_map))
    rows.append(("Fig. 4: 400 x 400 map", ours, base, runs,
                 f"{differ} of {fmap.size} cells differ from the baseline's boundaries"))
    print(rows[-1], flush=True)

    lines = ["# Boundary benchmark (issue 3)", "", f"Machine: {machine()}.", "",
             f"Baseline: bisection to {BISECTION_RTOL:g} relative with dense sampling "
             f"({DENSE_SAMPLES} samples per period, `nominal_inputs`) at every omega. Ours: certified "
             "by `quadopt.check` (accepts A, rejects A (1 + 1e-6)). Omega 2..20 rad/s, A 0..1 m. "
             f"quadopt: median of {REPEATS} runs (all runs in brackets); baseline: one run.", "",
             "| task | quadopt [s] | baseline [s] | speed-up | accuracy |", "|---|---:|---:|---:|---|"]
    for name, ours, base, runs, acc in rows:
        spread = ", ".join(f"{x:.2f}" for x in runs)
        lines.append(f"| {name} | {ours:.2f} ({spread}) | {base:.2f} | {base / ours:.1f}x | {acc} |")
    out = Path(__file__).parent / "results" / "boundary.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
