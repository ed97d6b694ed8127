"""Benchmark: the proven checker (issue 12) beside the checker it replaced, in the same run.

Baseline: the checker of commit ``BASELINE_COMMIT`` (a grid, Hermite estimates and Newton on the
four worst cells per bound: no proof), loaded from git under another module name, so that both run
on the same physics, kernel and machine. Cases: the README's ordinary paths and the issue's
reproducer (seven near-equal minima of rotor 1 within 1.4e-8 m/s^2 of f_min). Writes
``benchmarks/results/proof.md``. Run: ``.venv/bin/python benchmarks/bench_proof.py``.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
from _common import machine, median_time

import quadopt as q

BASELINE_COMMIT = "1e66ad0"  # main just before the proof: the same APIs, the old search
REPEATS = 20
VEHICLE = q.Vehicle.preset("fma2011")


def baseline_check():
    """``check`` of BASELINE_COMMIT, or None when git cannot show it."""
    root = Path(__file__).resolve().parent.parent
    try:
        src = subprocess.run(["git", "show", f"{BASELINE_COMMIT}:src/quadopt/checking/_feasibility.py"],
                             cwd=root, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    spec = importlib.util.spec_from_loader("quadopt_baseline_feasibility", loader=None)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    exec(compile(src, f"{BASELINE_COMMIT}:_feasibility.py", "exec"), module.__dict__)
    return module.check


def cases():
    rng = np.random.default_rng(3)
    w = 8 / 7
    period = 2 * math.pi / w
    a = np.zeros((10, 3))
    a[6, 0], a[0, 0], a[9, 1] = 0.30513213229178926, 1e-6, 1e-13
    return {
        "Fig. 1 (N = 3, T = 10 s, feasible)": (q.figure1(), 0.0),
        "Fig. 1 sped up to T = 4 s (infeasible)": (q.figure1().with_omega(2 * np.pi / 4), 0.0),
        "random N = 3, T = 2 s": (q.FourierPrimitive(np.pi, [0, 0, 2], 0.08 * rng.normal(size=(3, 3)),
                                                     0.08 * rng.normal(size=(3, 3))), 0.0),
        "circle A = 0.5 m, 4 rad/s, Fourier yaw": (q.circle(0.5, 4.0), q.FourierYaw(4.0, 0.1, [0.3], [0.2])),
        "issue 12 reproducer (N = 10)": (q.FourierPrimitive(w, [0, 0, 3], a, np.zeros((10, 3)),
                                                            t0=13 / 60 * period, duration=period), 0.0),
    }


def main() -> None:
    old = baseline_check()
    rows = []
    for name, (p, yaw) in cases().items():
        ours = median_time(lambda: q.check(p, VEHICLE, yaw), REPEATS)
        r = q.check(p, VEHICLE, yaw)
        e = r.effort
        gap = max(b.margin - b.lower for b in r.bounds)
        if old is not None:
            base = median_time(lambda: old(p, VEHICLE, yaw), REPEATS)
            rb = old(p, VEHICLE, yaw)
            verdict = "FEASIBLE" if rb.feasible else "infeasible"
            base_cell = f"{base * 1e3:.2f} ms | {ours / base:.1f}x | {rb.margin:+.3e} ({verdict})"
        else:
            base_cell = "n/a | n/a | n/a"
        rows.append(f"| {name} | {ours * 1e3:.2f} ms | {base_cell} | {r.margin:+.3e} "
                    f"({'FEASIBLE' if r.feasible else 'infeasible'}); margin - proven bound <= {gap:.1e} | "
                    f"{e.samples} / {e.cells} / {e.newton_iterations} / {e.enclosure_splits} / "
                    f"{e.enclosures} |")
    text = "\n".join([
        "# Proven checker beside the checker it replaced (issue 12)", "",
        f"Machine: {machine()}. Medians of {REPEATS} calls, both checkers in one process.", "",
        f"Baseline: `check` of commit {BASELINE_COMMIT} (grid + Newton on 4 cells per bound, no proof).", "",
        "| path | proven | baseline | cost ratio | baseline verdict | proven verdict | "
        "effort: samples / cells / Newton / splits / enclosures |",
        "|---|---:|---:|---:|---|---|---|", *rows, ""])
    out = Path(__file__).parent / "results" / "proof.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
