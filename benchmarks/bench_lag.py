"""Benchmark: the cost of motor lag (issue 10), and what it changes, in one run.

Costs: :func:`quadopt.check` and a 200-point :func:`quadopt.trace_boundary` for vehicles with
motor lag (the command limits, order 5 of the path) beside the same vehicles without it (tau = 0,
rotor drag as the vehicle has it: the lag term alone) and beside their paper's model
(:meth:`quadopt.Vehicle.paper_model`: no lag, no rotor drag), measured in turn in this process
(paired medians; the compiled kernels built first). Effects: the lag-aware single-rotor boundary
over the one without lag, per tempo, for the Crazyflie (rotorpy's tau = 72 ms, heading yaw, rotor
drag) and Table I's vehicle given a 50 ms motor, and heading vs Z-Y-X Euler yaw on the Crazyflie's
circle. Writes ``benchmarks/results/lag.md``.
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


def paired_medians(fns, repeats):
    """Median times of functions measured in turn, so that a shared machine's load falls on all
    alike."""
    times = [[] for _ in fns]
    for _ in range(repeats):
        for fn, out in zip(fns, times):
            t = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t)
    return [statistics.median(t) for t in times]


def _row(what, times, unit, scale):
    """A table row: with lag, tau = 0, the paper's model ("the same" when it is tau = 0), ratios."""
    t_lag, t_nolag = times[:2]
    t_paper = times[2] if len(times) > 2 else t_nolag
    paper = f"{t_paper * scale:.2f} {unit}" if len(times) > 2 else "(= tau = 0)"
    return (f"| {what} | {t_lag * scale:.2f} {unit} | {t_nolag * scale:.2f} {unit} | {paper} | "
            f"{t_lag / t_nolag:.2f}x | {t_lag / t_paper:.2f}x |")


def main() -> None:
    rows = [f"machine: {machine()}", "",
            "Each vehicle as it is, without its lag (tau = 0, rotor drag kept: the lag term alone) and its "
            "paper's model (`Vehicle.paper_model()`: no lag, no rotor drag), timed in turn in one process, "
            f"medians of {CHECK_REPEATS} (check) and {REPEATS} (boundary) rounds:", "",
            "| what | with lag | tau = 0 | paper's model | lag / tau = 0 | lag / paper's model |",
            "|---|---:|---:|---:|---:|---:|"]
    for name, (shape, veh) in CASES.items():
        variants = [veh, veh.replace(tau=0.0)]
        if veh.paper_model() != variants[1]:
            variants.append(veh.paper_model())
        prim = shape.with_omega(8.0).scaled(0.5 * q.max_amplitude(shape.with_omega(8.0), veh))
        for v in variants:
            q.check(prim, v)  # kernels built, caches warm
        t = paired_medians([lambda v=v: q.check(prim, v) for v in variants], CHECK_REPEATS)
        rows.append(_row(f"check, {name} at 8 rad/s", t, "ms", 1e3))
        for v in variants:
            q.trace_boundary(shape, v, OMEGAS[:3])
        t = paired_medians([lambda v=v: q.trace_boundary(shape, v, OMEGAS) for v in variants], REPEATS)
        rows.append(_row(f"200-point boundary, {name}", t, "s", 1.0))
    rows += ["", "Single-rotor boundary with motor lag over the same vehicle's without "
             "(tau = 0, all else kept; certified amplitudes):", "",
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
