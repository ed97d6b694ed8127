"""Benchmark: the cost of motor lag (issue 10), and what it changes, in one run.

Costs: :func:`quadopt.check` and a 200-point :func:`quadopt.trace_boundary` for vehicles with
motor lag (the command limits, order 5 of the path) beside the same vehicles with tau = 0 (the
paper's model), measured alternately in this process (paired medians; the compiled kernels built
first). Effects: the lag-aware single-rotor boundary over the paper's, per tempo, for the
Crazyflie (rotorpy's tau = 72 ms, heading yaw) and Table I's vehicle given a 50 ms motor, and
heading vs Z-Y-X Euler yaw on the Crazyflie's circle. Writes ``benchmarks/results/lag.md``.
Run: ``.venv/bin/python benchmarks/bench_lag.py``.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
from _common import machine

import quadopt as q

#: Paired runs (lag, paper's, alternately) of each measurement; the medians are reported.
REPEATS = 3
CHECK_REPEATS = 41
OMEGAS = np.linspace(2.0, 20.0, 200)
EFFECT_OMEGAS = (2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0, 20.0)
CF2 = q.Vehicle.preset("crazyflie2")
FMA_LAG = q.Vehicle.preset("fma2011").replace(tau=0.05, name="fma2011, tau = 50 ms")
CASES = {
    "Crazyflie circle": (q.circle(1.0, 1.0), CF2),
    "Crazyflie side-to-side": (q.side_to_side(1.0, 1.0), CF2),
    "Table I side-to-side, tau = 50 ms": (q.side_to_side(1.0, 1.0), FMA_LAG),
}


def paired_medians(fn_a, fn_b, repeats):
    """Median times of two functions measured alternately, so that a shared machine's load falls
    on both alike."""
    ta, tb = [], []
    for _ in range(repeats):
        for fn, out in ((fn_a, ta), (fn_b, tb)):
            t = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t)
    return statistics.median(ta), statistics.median(tb)


def main() -> None:
    rows = [f"machine: {machine()}", "",
            "| what | with lag | paper's model (tau = 0) | ratio |", "|---|---|---|---|"]
    for name, (shape, veh) in CASES.items():
        paper = veh.replace(tau=0.0)
        prim = shape.with_omega(8.0).scaled(0.5 * q.max_amplitude(shape.with_omega(8.0), veh))
        q.check(prim, veh), q.check(prim, paper)  # kernels built, caches warm
        t_lag, t_paper = paired_medians(lambda: q.check(prim, veh), lambda: q.check(prim, paper),
                                        CHECK_REPEATS)
        rows.append(f"| check, {name} at 8 rad/s | {t_lag * 1e3:.2f} ms | {t_paper * 1e3:.2f} ms | "
                    f"{t_lag / t_paper:.2f}x |")
        q.trace_boundary(shape, veh, OMEGAS[:3]), q.trace_boundary(shape, paper, OMEGAS[:3])
        t_lag, t_paper = paired_medians(lambda: q.trace_boundary(shape, veh, OMEGAS),
                                        lambda: q.trace_boundary(shape, paper, OMEGAS), REPEATS)
        rows.append(f"| 200-point boundary, {name} | {t_lag:.2f} s | {t_paper:.2f} s | "
                    f"{t_lag / t_paper:.2f}x |")
    rows += ["", "Single-rotor boundary with motor lag over the paper's model's (certified amplitudes):", "",
             "| omega [rad/s] | " + " | ".join(CASES) + " |", "|---|" + "---|" * len(CASES)]
    ratios = {}
    for name, (shape, veh) in CASES.items():
        lag = q.trace_boundary(shape, veh, EFFECT_OMEGAS).motor_limit
        paper = q.trace_boundary(shape, veh.replace(tau=0.0), EFFECT_OMEGAS).motor_limit
        ratios[name] = lag / paper
    for i, w in enumerate(EFFECT_OMEGAS):
        rows.append(f"| {w:g} (tau W = {CF2.tau * w:.2f} / {FMA_LAG.tau * w:.2f}) | "
                    + " | ".join(f"{ratios[n][i]:.3f}" for n in CASES) + " |")
    shape = q.circle(1.0, 1.0)
    euler = CF2.replace(yaw_convention="euler_zyx")
    h = q.trace_boundary(shape, CF2.replace(tau=0.0), EFFECT_OMEGAS).motor_limit
    e = q.trace_boundary(shape, euler.replace(tau=0.0), EFFECT_OMEGAS).motor_limit
    rows += ["", "Crazyflie circle, tau = 0: heading yaw boundary over Z-Y-X Euler yaw boundary: "
             + ", ".join(f"{w:g} rad/s {r:.3f}" for w, r in zip(EFFECT_OMEGAS, h / e))]
    text = "\n".join(rows)
    print(text)
    out = Path(__file__).parent / "results" / "lag.md"
    out.write_text("# Motor lag: cost and effect (benchmarks/bench_lag.py)\n\n" + text + "\n")


if __name__ == "__main__":
    main()
