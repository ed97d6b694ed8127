"""Benchmark of the flight issue: what a user waits for in the simulator.

1. One simulator step: rotorpy's ``Multirotor.step`` alone with a constant command (the baseline:
   nothing quadopt can make faster, since flights use the simulator's own step) against a step of
   ``quadopt.fly`` (rotorpy's step plus quadopt's controller and bookkeeping).
2. The 8-tempo sweep of ``problems/fig7_crazyflie.toml`` as a whole process, as a user runs it:
   ``quadopt fig7 FILE --json`` on every core (the default) and on one (``--workers 1``, the
   baseline), with the onsets it finds beside the certified boundaries.

3. What the rotor drag of the physics changes (``Vehicle.rotor_drag``, on in the preset): the
   certified boundary with it over the boundary without it, per tempo, and the same sweep flown
   with the drag left out of the physics and of the controller's feedforward (the previous
   release), beside the sweep of 2.

Writes ``benchmarks/results/fly.md``. Run: ``.venv/bin/python benchmarks/bench_fly.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from _common import machine  # noqa: E402

import quadopt as q  # noqa: E402
from quadopt.flight import fly, saturation_map  # noqa: E402
from quadopt.flight._plant import make_plant  # noqa: E402

FILE = ROOT / "problems" / "fig7_crazyflie.toml"
STEPS = 2000


def bare_step_ms(vehicle: q.Vehicle) -> float:
    w = q.nominal_inputs(q.hover(), vehicle, [0.0]).rotor_speeds[0]
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
             "wind": np.zeros(3), "rotor_speeds": w.copy()}
    plant = make_plant(vehicle, state, aero=True)
    cmd = {"cmd_motor_speeds": w}
    t = time.perf_counter()
    for _ in range(STEPS):
        state = plant.step(state, cmd, 0.002)
    return 1e3 * (time.perf_counter() - t) / STEPS


def fly_step_ms(vehicle: q.Vehicle) -> float:
    motion = q.side_to_side(0.1, 8.0)
    periods = max(1, round(STEPS * 0.002 / motion.period))
    t = time.perf_counter()
    r = fly(motion, vehicle, periods=periods, dt=0.002)
    return 1e3 * (time.perf_counter() - t) / r.commands.shape[0]


def sweep(workers: int | None) -> tuple[float, dict]:
    cmd = [sys.executable, "-m", "quadopt", "fig7", str(FILE), "--json", "--no-progress"]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    t = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return time.perf_counter() - t, json.loads(out)["map"]


def drag_effect(v: q.Vehicle, omegas: list[float]) -> list[str]:
    """Certified single-rotor boundary with the rotor drag over the boundary without it."""
    rows = ["", "Rotor drag in the physics: certified boundary with it / without it (crazyflie2, tau 72 ms):",
            "", "| omega (rad/s) | side-to-side | circle |", "|---:|---:|---:|"]
    plain = v.replace(rotor_drag=False)
    for w in omegas:
        r = [q.max_amplitude(b(1.0, w), v, omega=w) / q.max_amplitude(b(1.0, w), plain, omega=w)
             for b in (q.side_to_side, q.circle)]
        rows.append(f"| {w:.0f} | {r[0]:.4f} | {r[1]:.4f} |")
    return rows


def main() -> None:
    v = q.Vehicle.preset("crazyflie2")
    rows = [f"# Flights in rotorpy\n\nMachine: {machine()}; rotorpy {_rotorpy_version()}.\n",
            "| what | time |", "|---|---:|"]
    bare, ours = bare_step_ms(v), fly_step_ms(v)
    rows.append(f"| rotorpy `Multirotor.step` alone, constant command (baseline) | {bare:.2f} ms/step |")
    rows.append(f"| `quadopt.fly` step: rotorpy's step + quadopt's controller | {ours:.2f} ms/step |")
    t_all, doc = sweep(None)
    t_one, _ = sweep(1)
    flights = sum(len(x["flights"]) for x in doc["tempos"])
    rows.append(f"| `quadopt fig7` 8 tempos, {flights} flights, every core (whole process) | {t_all:.1f} s |")
    rows.append(f"| the same on one core, `--workers 1` (baseline) | {t_one:.1f} s |")
    # the previous release: no rotor drag in the physics, so none in the boundary or the feedforward
    t_old = time.perf_counter()
    old = saturation_map(q.side_to_side(1.0, 1.0), v.replace(rotor_drag=False), doc["omegas"],
                         np.linspace(0.0, 2.0, 21)[1:])
    t_old = time.perf_counter() - t_old
    rows.append(f"| the same sweep without rotor drag in the physics (previous release, in-process) | "
                f"{t_old:.1f} s |")
    rows += ["", "Onsets (1 % of the time saturated) beside the certified single-rotor boundaries; the last "
             "column is the previous release (rotor drag neither in the boundary nor fed forward):", "",
             "| omega (rad/s) | onset (m) | lag-aware bound (m) | onset / bound | paper's-model bound (m) | "
             "onset / paper | without drag: onset / bound |", "|---:|---:|---:|---:|---:|---:|---:|"]
    for x, lag, paper, o, ob in zip(doc["tempos"], doc["lag_boundary_m"], doc["paper_boundary_m"],
                                    old.onset, old.lag_boundary):
        rows.append(f"| {x['omega']:.0f} | {x['onset_m']:.4f} | {lag:.4f} | {x['onset_m'] / lag:.4f} | "
                    f"{paper:.4f} | {x['onset_m'] / paper:.3f} | {o / ob:.4f} |")
    rows += drag_effect(v, doc["omegas"])
    text = "\n".join(rows) + "\n"
    out = ROOT / "benchmarks" / "results" / "fly.md"
    out.write_text(text)
    print(text)


def _rotorpy_version() -> str:
    from importlib.metadata import version

    return version("rotorpy")


if __name__ == "__main__":
    main()
