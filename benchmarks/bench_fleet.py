"""Benchmark of the fleet issue: 100 drones x 2 minutes, every check and every pair.

Measured in one run, as whole calls a user waits for:
- ``run_fleet`` serially: every drone's every item certified by the checker, and the certified
  separation of all 4950 pairs (the separation also timed on its own);
- ``run_fleet`` on a local process pool (``--workers``; the machine's cores);
- the baseline: the naive all-pairs sampled distance at 100 Hz (every pair at every sample),
  with the closest approach it reports beside the certified one.

Writes ``benchmarks/results/fleet.md``. Run: ``.venv/bin/python benchmarks/bench_fleet.py``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from _common import machine  # noqa: E402

from quadopt import Vehicle  # noqa: E402
from quadopt.shows import Choreography, Segment  # noqa: E402
from quadopt.shows._separation import Track, certify_separation  # noqa: E402
from quadopt.shows.fleet import Drone, Fleet, run_fleet  # noqa: E402
from quadopt.shows.library import build  # noqa: E402

DRONES = 100
SPACING = 1.2  # m between neighbours of the 10 x 10 grid
BPM = 120
SHOW_BEATS = 240  # 2 minutes at 120 bpm
RATE = 100.0  # Hz of the naive baseline


def show() -> Choreography:
    """Sway, circle, figure eight in turn, 8 beats each with 4-beat transitions, for 2 minutes."""
    moves = [("side_to_side", {"amplitude": 0.25, "direction": (1, 0, 0)}),
             ("circle", {"radius": 0.3}), ("figure_eight", {"size": 0.4, "direction": (0, 1, 0)})]
    segments, beats = [], 4 + 4  # lead-in and lead-out
    while beats + 8 + 4 <= SHOW_BEATS:
        name, kw = moves[len(segments) % 3]
        segments.append(Segment(build(name, omega=1.0, centre=(0, 0, 1.5), **kw), 4, beats=8,
                                name=name))
        beats += 12
    return Choreography(tuple(segments), BPM, transition_beats=4, lead_in_beats=4, lead_out_beats=4)


def fleet() -> Fleet:
    c = show()
    side = int(math.isqrt(DRONES))
    return Fleet(tuple(Drone(f"cf{i:03d}", c, position=(SPACING * (i % side), SPACING * (i // side), 0),
                             phase=math.pi * ((i + i // side) % 2), takeoff_beats=8, landing_beats=8)
                       for i in range(DRONES)))


def naive(tracks, rate=RATE):
    """Every pair at every sample: the smallest distance seen, and the work in distances."""
    t0, t1 = min(tr.t0 for tr in tracks), max(tr.t_end for tr in tracks)
    t = np.arange(t0, t1 + 1e-12, 1.0 / rate)
    best, ii, jj = math.inf, *np.triu_indices(len(tracks), 1)
    for c in range(0, t.size, 200):
        pos = np.stack([tr.state(t[c:c + 200])[0] for tr in tracks])  # (N, T, 3)
        d = np.linalg.norm(pos[ii] - pos[jj], axis=2)
        best = min(best, float(d.min()))
    return best, t.size * ii.size


def main() -> None:
    cf = Vehicle.preset("crazyflie2")
    f = fleet()
    items = sum(len(d.items()) for d in f.drones)
    lines = ["# Fleet: 100 drones x 2 minutes", "", f"Machine: {machine()}", "",
             f"{DRONES} drones on a {SPACING} m grid, one {SHOW_BEATS}-beat show at {BPM} bpm "
             f"(phase 0 or pi by checkerboard), take-off and landing 8 beats each: {items} items "
             f"to certify, {DRONES * (DRONES - 1) // 2} pairs.", ""]
    t = time.perf_counter()
    serial = run_fleet(f, cf)
    t_serial = time.perf_counter() - t
    tracks = [Track(d.name, tuple(it.trajectory for it in d.items())) for d in f.drones]
    t = time.perf_counter()
    sep = certify_separation(tracks, f.radii)
    t_sep = time.perf_counter() - t
    workers = os.cpu_count() or 1
    t = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        parallel = run_fleet(f, cf, executor=pool)
    t_pool = time.perf_counter() - t
    assert parallel.as_dict() == serial.as_dict()
    t = time.perf_counter()
    best, work = naive(tracks)
    t_naive = time.perf_counter() - t
    c = sep.closest
    lines += [
        "| what | wall time | result |", "|---|---:|---|",
        f"| run_fleet, serial (every item + every pair) | {t_serial:.1f} s | "
        f"{'feasible' if serial.feasible else 'INFEASIBLE'} |",
        f"| run_fleet, {workers} local processes | {t_pool:.1f} s | same report (asserted) |",
        f"| certified separation alone | {t_sep:.2f} s | closest {c.distance:.6f} m ({c.names[0]}, "
        f"{c.names[1]}, t = {c.time:.3f} s), clearance {c.clearance:.6f}, {sep.cells} pair-cells, "
        f"{100 * sep.screened:.1f} % of pair-windows screened out |",
        f"| baseline: naive all-pairs sampled at {RATE:g} Hz | {t_naive:.2f} s | closest "
        f"{best:.6f} m, {work:.3g} distances, no certificate |", ""]
    load = os.getloadavg()
    lines.append(f"Load average during the run: {load[0]:.1f} (1 min), {load[1]:.1f} (5 min) on "
                 f"{workers} cores: other jobs shared the machine, so the process-pool row measures "
                 f"overhead here, not the speed-up of an idle machine.")
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "results" / "fleet.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
