"""What the printed eq. (9) would do to the circle's single-rotor boundary (Figs. 5-6).

quadopt computes body rates from R itself ([w]x = R^T R_dot). This script recomputes the rotor
forces of the circle with the body rates of the paper's printed eq. (9) applied to the Euler-angle
rates of the same attitude (finite differences of the ZYX angles), finds the single-rotor boundary
of both by bisection on dense samples, and reports the relative difference per omega. Writes
``benchmarks/results/eq9_effect.md``. Run: ``.venv/bin/python benchmarks/eq9_effect.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import quadopt as q

SAMPLES = 2001  # per period
FD_STEP = 1e-5  # s, central differences of the Euler angles and of the eq. (9) rates
BISECTION_RTOL = 1e-7
OMEGAS = (3.0, 4.0, 6.0, 8.0, 12.0, 16.0)


def euler(p, v, t):
    return np.unwrap(q.nominal_inputs(p, v, t).euler, axis=0)  # (T, 3): alpha, beta, gamma


def eq9_rates(p, v, t):
    """Body rates by the printed eq. (9) from the Euler rates of quadopt's attitude."""
    e0 = euler(p, v, t)
    de = (euler(p, v, t + FD_STEP) - euler(p, v, t - FD_STEP)) / (2 * FD_STEP)
    _, b, g = e0.T
    da, db, dg = de.T
    return np.column_stack([np.cos(b) * np.cos(g) * dg - np.sin(g) * db,
                            np.cos(b) * np.sin(g) * dg + np.cos(g) * db,
                            -np.sin(b) * dg + da])


def eq9_motors(p, v, t):
    w = eq9_rates(p, v, t)
    w_dot = (eq9_rates(p, v, t + FD_STEP) - eq9_rates(p, v, t - FD_STEP)) / (2 * FD_STEP)
    j = np.asarray(v.inertia) / v.mass
    torque = j * w_dot + np.cross(w, j * w)
    f = q.nominal_inputs(p, v, t).thrust
    return np.column_stack([f, torque]) @ np.asarray(v.mixer).T


def motors_ok(motors, v):
    return bool(np.all(motors >= v.f_min) and np.all(motors <= v.f_max))


def boundary(v, omega, motors_fn):
    t = np.linspace(0, 2 * np.pi / omega, SAMPLES)
    lo, hi = 0.0, np.sqrt(v.thrust_max**2 - q.G**2) / omega**2
    while hi - lo > BISECTION_RTOL * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if motors_ok(motors_fn(q.circle(mid, omega), v, t), v) else (lo, mid)
    return lo


def main() -> None:
    rows = []
    for name in ("fma2011", "fma2011_k_inf"):
        v = q.Vehicle.preset(name)
        for w in OMEGAS:
            exact = boundary(v, w, lambda p, v, t: q.nominal_inputs(p, v, t).motor_forces)
            printed = boundary(v, w, eq9_motors)
            rows.append(f"| {name} | {w:g} | {exact:.5f} | {printed:.5f} | {printed / exact - 1:+.1%} |")
    text = "\n".join([
        "# Circle single-rotor boundary: exact body rates vs the printed eq. (9)", "",
        f"Bisection on {SAMPLES} samples per period (both columns alike), amplitude in m.", "",
        "| vehicle | omega [rad/s] | exact (R^T R_dot) | printed eq. (9) | difference |",
        "|---|---:|---:|---:|---:|", *rows, ""])
    out = Path(__file__).parent / "results" / "eq9_effect.md"
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
