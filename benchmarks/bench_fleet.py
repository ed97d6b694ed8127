"""Benchmark of the fleet issue: 100 drones x 2 minutes, every check and every pair.

Measured in one run, as whole calls a user waits for:
- ``run_fleet`` serially: every drone's every item certified by the checker, and the certified
  separation of all 4950 pairs (the separation also timed on its own);
- ``run_fleet`` on a local process pool (``quadopt.shows.fleet.local_pool``, what ``--workers``
  uses: warmed workers; the machine's cores), beside the serial run, with the CPU time of each
  (this process and its workers) as well as the wall time: on a shared machine the wall time
  says how much of the CPU the run was given, the CPU time what the pool cost;
- the same pool with each worker in a session of its own (``os.setsid``): under the scheduler's
  autogroups a session's processes share one part of the CPU, so this row says whether the pool
  is limited by the pool or by the share its session is given (a measurement, not an option);
- the baseline: the naive all-pairs sampled distance at 100 Hz (every pair at every sample),
  with the closest approach it reports beside the certified one.

Writes ``benchmarks/results/fleet.md``. Run: ``.venv/bin/python benchmarks/bench_fleet.py
[--drones N]`` (default 100).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from _common import machine  # noqa: E402

from quadopt import Vehicle  # noqa: E402
from quadopt.shows import Choreography, Segment  # noqa: E402
from quadopt.shows._separation import Track, certify_separation  # noqa: E402
from quadopt.shows.fleet import Drone, Fleet, local_pool, run_fleet, warm_worker  # noqa: E402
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


def fleet(drones: int = DRONES) -> Fleet:
    c = show()
    side = int(math.isqrt(drones))
    return Fleet(tuple(Drone(f"cf{i:03d}", c, position=(SPACING * (i % side), SPACING * (i // side), 0),
                             phase=math.pi * ((i + i // side) % 2), takeoff_beats=8, landing_beats=8)
                       for i in range(drones)))


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the pool's workers), user + sys."""
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def _timed(run):
    """(result, wall s, CPU s) of ``run()``; the CPU time counts the workers once they are joined."""
    c, t = _cpu(), time.perf_counter()
    out = run()
    return out, time.perf_counter() - t, _cpu() - c


def _autogroups() -> str:
    """Whether the scheduler shares the CPU between sessions rather than processes."""
    try:
        on = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return "unknown"
    return "on" if on else "off"


def _own_session_worker(vehicle) -> None:
    """A pool worker in a session of its own, then warmed: with the scheduler's autogroups each
    session gets its own share of the CPU, so this row measures what the pool does when its
    workers are not confined to the share of the session that started them."""
    os.setsid()
    warm_worker(vehicle)


def _own_session_pool(workers: int, vehicle):
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, initializer=_own_session_worker,
                               initargs=(vehicle.name,))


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
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drones", type=int, default=DRONES, help=f"drones (default {DRONES})")
    n = ap.parse_args().drones
    cf = Vehicle.preset("crazyflie2")
    f = fleet(n)
    items = sum(len(d.items()) for d in f.drones)
    lines = [f"# Fleet: {n} drones x 2 minutes", "", f"Machine: {machine()}", "",
             f"{n} drones on a {SPACING} m grid, one {SHOW_BEATS}-beat show at {BPM} bpm "
             f"(phase 0 or pi by checkerboard), take-off and landing 8 beats each: {items} items "
             f"to certify, {n * (n - 1) // 2} pairs.", ""]
    load0 = os.getloadavg()
    serial, t_serial, c_serial = _timed(lambda: run_fleet(f, cf))
    tracks = [Track(d.name, tuple(it.trajectory for it in d.items())) for d in f.drones]
    t = time.perf_counter()
    sep = certify_separation(tracks, f.radii)
    t_sep = time.perf_counter() - t
    workers = os.cpu_count() or 1

    def pooled():
        with local_pool(workers, cf) as pool:
            return run_fleet(f, cf, executor=pool)

    parallel, t_pool, c_pool = _timed(pooled)
    assert parallel.as_dict() == serial.as_dict()

    def own_sessions():
        with _own_session_pool(workers, cf) as pool:
            return run_fleet(f, cf, executor=pool)

    apart, t_apart, c_apart = _timed(own_sessions)
    assert apart.as_dict() == serial.as_dict()
    t = time.perf_counter()
    best, work = naive(tracks)
    t_naive = time.perf_counter() - t
    c = sep.closest
    lines += [
        "| what | wall time | CPU time | CPU / wall | result |", "|---|---:|---:|---:|---|",
        f"| run_fleet, serial (every item + every pair) | {t_serial:.1f} s | {c_serial:.1f} s | "
        f"{c_serial / t_serial:.2f} | {'feasible' if serial.feasible else 'INFEASIBLE'} |",
        f"| run_fleet, local_pool({workers}) (warmed workers; separation here meanwhile) | "
        f"{t_pool:.1f} s | {c_pool:.1f} s | {c_pool / t_pool:.2f} | same report (asserted) |",
        f"| run_fleet, {workers} workers each in a session of its own (os.setsid: an autogroup each) | "
        f"{t_apart:.1f} s | {c_apart:.1f} s | {c_apart / t_apart:.2f} | same report (asserted) |",
        f"| certified separation alone | {t_sep:.2f} s | | | closest {c.distance:.6f} m ({c.names[0]}, "
        f"{c.names[1]}, t = {c.time:.3f} s), clearance {c.clearance:.6f}, {sep.cells} pair-cells, "
        f"{100 * sep.screened:.1f} % of pair-windows screened out |",
        f"| baseline: naive all-pairs sampled at {RATE:g} Hz | {t_naive:.2f} s | | | closest "
        f"{best:.6f} m, {work:.3g} distances, no certificate |", ""]
    load = os.getloadavg()
    lines.append(
        f"Load average: {load0[0]:.1f} at the start, {load[0]:.1f} (1 min) and {load[1]:.1f} (5 min) "
        f"at the end, on {workers} cores; the scheduler's autogroups are {_autogroups()}. With "
        f"autogroups the CPU is shared between sessions, not processes: every busy session gets "
        f"about cores / sessions, and a pool's workers (one session with the parent) share that "
        f"one part. CPU / wall is the number of cores the run was given; the pool pays where it "
        f"is above the serial run's and its CPU time stays the serial one's (its overhead).")
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "results" / "fleet.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
