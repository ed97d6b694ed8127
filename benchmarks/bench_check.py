"""Benchmark: latency of `check` for N = 3 primitives and throughput of rotor-force evaluation,
each beside the issue's naive baseline measured in the same run.

Baseline: numpy `nominal_inputs` at a fixed 2001 samples per period, no refinement (a sampled
test: its margin is an upper bound of the truth, and can call an infeasible primitive feasible).
Writes ``benchmarks/results/check.md``. Run: ``.venv/bin/python benchmarks/bench_check.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _common import machine, median_time

import quadopt as q
from quadopt.physics import _kernel
from quadopt.physics.signals import rotor_forces

BASELINE_SAMPLES = 2001  # per period
REPEATS = 200
THROUGHPUT_SAMPLES = 2_000_000
VEHICLE = q.Vehicle.preset("fma2011")


def naive_margin(p, vehicle):
    t = np.linspace(p.t0, p.t0 + p.duration, BASELINE_SAMPLES)
    n = q.nominal_inputs(p, vehicle, t)
    return min(vehicle.thrust_max - n.thrust.max(), n.thrust.min() - vehicle.thrust_min,
               vehicle.f_max - n.motor_forces.max(), n.motor_forces.min() - vehicle.f_min)


def main() -> None:
    rng = np.random.default_rng(3)
    cases = {
        "Fig. 1 (N = 3, T = 10 s, feasible)": q.figure1(),
        "Fig. 1 sped up to T = 4 s": q.figure1().with_omega(2 * np.pi / 4),
        "random N = 3, T = 2 s": q.FourierPrimitive(np.pi, [0, 0, 2], 0.08 * rng.normal(size=(3, 3)),
                                                   0.08 * rng.normal(size=(3, 3))),
    }
    rows = []
    for name, p in cases.items():
        ours = median_time(lambda: q.check(p, VEHICLE), REPEATS)
        base = median_time(lambda: naive_margin(p, VEHICLE), REPEATS)
        r = q.check(p, VEHICLE)
        m_naive = naive_margin(p, VEHICLE)
        rows.append(f"| check: {name} | {ours * 1e3:.3f} ms | {base * 1e3:.3f} ms | "
                    f"{base / ours:.1f}x | certified margin {r.margin:+.9f}; naive {m_naive:+.9f} "
                    f"(naive overstates by {m_naive - r.margin:.2e} m/s^2) |")

    p = q.figure1()
    t = np.linspace(0.0, p.period, THROUGHPUT_SAMPLES)
    kern = _kernel.kernel(2, _kernel.variant_of(VEHICLE))
    ours = median_time(lambda: rotor_forces(p, VEHICLE, t), 5)
    tb = np.linspace(0.0, p.period, BASELINE_SAMPLES)
    chunks = THROUGHPUT_SAMPLES // BASELINE_SAMPLES
    base = median_time(lambda: [q.nominal_inputs(p, VEHICLE, tb) for _ in range(chunks)], 3)
    big_numpy = median_time(lambda: q.nominal_inputs(p, VEHICLE, t), 3)
    err = np.max(np.abs(rotor_forces(p, VEHICLE, t[:50000]) -
                        q.nominal_inputs(p, VEHICLE, t[:50000]).motor_forces))
    n_base = chunks * BASELINE_SAMPLES
    rows.append(f"| rotor forces, {THROUGHPUT_SAMPLES:,} samples ({'compiled' if kern else 'numpy'}) | "
                f"{THROUGHPUT_SAMPLES / ours / 1e6:.1f} M samples/s | {n_base / base / 1e6:.2f} M samples/s "
                f"(2001-sample calls) | "
                f"{n_base / base and (THROUGHPUT_SAMPLES / ours) / (n_base / base):.0f}x | "
                f"numpy jets on one array: {THROUGHPUT_SAMPLES / big_numpy / 1e6:.2f} M samples/s; "
                f"max difference {err:.1e} m/s^2 |")
    text = "\n".join([
        "# Checker benchmark (issue 2)", "",
        f"Machine: {machine()}. Medians of {REPEATS} calls (throughput: of 3-5 runs).", "",
        "Baseline: numpy `nominal_inputs` at a fixed 2001 samples per period, no refinement.", "",
        "| task | quadopt | baseline | speed-up | accuracy |", "|---|---:|---:|---:|---|", *rows, ""])
    out = Path(__file__).parent / "results" / "check.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
